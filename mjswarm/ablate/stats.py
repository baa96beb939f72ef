"""Confidence intervals over seeds x episodes: a seed-clustered bootstrap of means and gaps.

The implementation lives in ``mjswarm.stats``, the project's one statistics module; these names stay here so
that the ablation code and its callers keep importing them from ``mjswarm.ablate.stats``.
"""

from __future__ import annotations

from mjswarm.stats import Estimate, Samples, estimate, gap

__all__ = ["Estimate", "Samples", "estimate", "gap"]
