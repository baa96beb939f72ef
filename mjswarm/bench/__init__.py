"""The score table: every named task (``mjswarm.tasks``) x every policy, by each task's protocol.

``mjswarm-bench --out DIR`` evaluates each (task, policy) part (``parts.py``, resumable), then writes
``DIR/scores.json`` (marl-eval's layout, the summary and the metadata: ``scores.py``) and ``DIR/scores.md``
(``report.py``). Policies: ``policies.py``.
"""

from mjswarm.bench.run import run_bench

__all__ = ["run_bench"]
