"""Confidence intervals over seeds x episodes: a seed-clustered bootstrap of means and gaps.

Episodes of one seed share a policy, so they are not independent draws: resampling seeds
first, then episodes within each drawn seed, keeps that structure in the interval. With a
single seed it reduces to the ordinary episode bootstrap.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

Samples = dict[str, list[float]]
"""Seed -> per-episode values."""


@dataclass
class Estimate:
    """A mean with its 95% bootstrap interval."""

    mean: float
    """Mean over all episodes of all seeds (each seed weighted by its episodes)."""
    lo: float
    """2.5th percentile of the bootstrap distribution."""
    hi: float
    """97.5th percentile of the bootstrap distribution."""
    n: int
    """Episodes behind the estimate."""
    seeds: int
    """Seeds behind the estimate."""

    def fmt(self, digits: int = 1) -> str:
        if not np.isfinite(self.mean):
            return "n/a"
        if not np.isfinite(self.lo):
            return f"{self.mean:.{digits}f}"
        return f"{self.mean:.{digits}f} [{self.lo:.{digits}f}, {self.hi:.{digits}f}]"


def _draws(samples: Samples, rng: np.random.Generator, reps: int) -> np.ndarray:
    """Bootstrap means [reps] of a seed-clustered sample (vectorised over repetitions)."""
    groups = [np.asarray(v, dtype=np.float64) for v in samples.values() if len(v)]
    g = len(groups)
    sizes = np.array([len(x) for x in groups], dtype=np.float64)
    # sums[slot, group, rep]: an independent within-seed resample for every slot a seed can be drawn into
    sums = np.stack([
        np.stack([x[rng.integers(0, len(x), (reps, len(x)))].sum(axis=1) for x in groups]) for _ in range(g)
    ])
    picks = rng.integers(0, g, (reps, g))  # [rep, slot] -> group
    slot = np.arange(g)[None, :]
    total = sums[slot, picks, np.arange(reps)[:, None]].sum(axis=1)
    return total / sizes[picks].sum(axis=1)


def _point(samples: Samples) -> tuple[float, int, int]:
    values = [x for v in samples.values() for x in v]
    seeds = sum(1 for v in samples.values() if len(v))
    return (float(np.mean(values)) if values else float("nan")), len(values), seeds


def estimate(samples: Samples, reps: int = 2000, seed: int = 0) -> Estimate:
    """Mean and 95% seed-clustered bootstrap interval."""
    mean, n, seeds = _point(samples)
    if n < 2:
        return Estimate(mean, float("nan"), float("nan"), n, seeds)
    draws = _draws(samples, np.random.default_rng(seed), reps)
    lo, hi = np.percentile(draws, [2.5, 97.5])
    return Estimate(mean, float(lo), float(hi), n, seeds)


def gap(a: Samples, b: Samples, reps: int = 2000, seed: int = 0) -> Estimate:
    """mean(a) - mean(b) with a 95% interval; a and b are resampled independently."""
    ma, na, sa = _point(a)
    mb, nb, sb = _point(b)
    if na < 2 or nb < 2:
        return Estimate(ma - mb, float("nan"), float("nan"), na + nb, min(sa, sb))
    rng = np.random.default_rng(seed)
    draws = _draws(a, rng, reps) - _draws(b, rng, reps)
    lo, hi = np.percentile(draws, [2.5, 97.5])
    return Estimate(ma - mb, float(lo), float(hi), na + nb, min(sa, sb))
