"""The project's statistics, in one place: every table, report and score takes its numbers from here.

- ``mean_ci95``: a mean and the half-width of its Student-t 95% interval (the episodes of one evaluation:
  ``mjswarm-eval``, training's final evaluation);
- ``estimate`` / ``gap``: a mean (or a difference of means) with a seed-clustered bootstrap interval (the
  ablation reports): seeds are resampled, then episodes within each drawn seed, because the episodes of one
  seed share a policy and are not independent draws;
- ``iqm``: the interquartile mean, rliable's ``aggregate_iqm`` (``scipy.stats.trim_mean(x, 0.25)`` of all
  values: the lowest and highest ``n // 4`` values dropped);
- ``bootstrap``: the IQM (or mean) with a stratified bootstrap interval over seeds and episodes (Agarwal et al.
  2021, "Deep RL at the edge of the statistical precipice"): each stratum (a task) keeps its place, its runs
  (seeds) are resampled with replacement, and its episodes too (within each drawn run, or one draw shared by
  runs that played the same episodes); percentile intervals, as rliable's default;
- ``normalise``: ``(x - random) / (planner - random)``: 0 is the random policy, 1 the privileged planner.

Every bootstrap is deterministic given its ``seed``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

Samples = dict[str, list[float]]
"""Seed (run) -> per-episode values."""

Statistic = Literal["iqm", "mean"]
"""What ``bootstrap`` estimates."""

# two-sided 95% Student t critical values for df = 1..30 (beyond: normal 1.96)
_T95 = (
    12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228,
    2.201, 2.179, 2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086,
    2.080, 2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048, 2.045, 2.042,
)


def t95(df: int) -> float:
    """Two-sided 95% Student t critical value for ``df`` >= 1 degrees of freedom (1.96 beyond 30)."""
    if df < 1:
        raise ValueError(f"degrees of freedom must be >= 1, got {df}")
    return _T95[df - 1] if df <= len(_T95) else 1.96


def mean_ci95(values: list[float] | np.ndarray) -> tuple[float, float]:
    """Mean and half-width of its 95% confidence interval (Student t); NaN half-width below two values."""
    x = np.asarray(values, dtype=np.float64)
    if x.size == 0:
        return float("nan"), float("nan")
    if x.size == 1:
        return float(x[0]), float("nan")
    return float(x.mean()), float(t95(x.size - 1) * x.std(ddof=1) / math.sqrt(x.size))


# ----------------------------------------------------------------------------- seed-clustered mean (ablations)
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
        return _fmt(self.mean, self.lo, self.hi, digits)


def _fmt(value: float, lo: float, hi: float, digits: int) -> str:
    if not np.isfinite(value):
        return "n/a"
    if not np.isfinite(lo):
        return f"{value:.{digits}f}"
    return f"{value:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"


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


# ----------------------------------------------------------------------------- IQM and the stratified bootstrap
def iqm(values: Sequence[float] | np.ndarray) -> float:
    """Interquartile mean of all values (any shape, flattened): the mean after dropping the ``n // 4`` lowest
    and ``n // 4`` highest, exactly ``scipy.stats.trim_mean(values, 0.25, axis=None)`` (rliable's
    ``aggregate_iqm``). Below four values nothing is dropped (the mean); NaN for no values."""
    x = np.sort(np.asarray(values, dtype=np.float64).ravel())
    if x.size == 0:
        return float("nan")
    cut = x.size // 4
    return float(x[cut: x.size - cut].mean())


def _iqm_rows(a: np.ndarray) -> np.ndarray:
    """``iqm`` of every row of ``a`` [R, K], NaN entries left out (rows of unequal length), vectorised."""
    s = np.sort(a, axis=1)  # NaNs sort last
    n = np.sum(~np.isnan(a), axis=1)
    cut = n // 4
    prefix = np.concatenate([np.zeros((len(a), 1)), np.cumsum(np.nan_to_num(s), axis=1)], axis=1)
    rows = np.arange(len(a))
    kept = n - 2 * cut
    with np.errstate(invalid="ignore", divide="ignore"):
        return (prefix[rows, n - cut] - prefix[rows, cut]) / kept


def _mean_rows(a: np.ndarray) -> np.ndarray:
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.nansum(a, axis=1) / np.sum(~np.isnan(a), axis=1)


_ROWS = {"iqm": _iqm_rows, "mean": _mean_rows}


@dataclass
class Interval:
    """A point estimate with its 95% stratified-bootstrap interval."""

    value: float
    """The statistic on the data themselves."""
    lo: float
    """2.5th percentile of the bootstrap distribution (NaN with fewer than two episodes)."""
    hi: float
    """97.5th percentile of the bootstrap distribution."""
    n: int
    """Episodes behind the estimate, all strata together."""
    runs: int
    """Runs (seeds) behind the estimate, all strata together."""

    def fmt(self, digits: int = 1) -> str:
        """``value [lo, hi]``; ``value`` alone without an interval; ``n/a`` without a value."""
        return _fmt(self.value, self.lo, self.hi, digits)


def _groups(strata: Sequence[Samples]) -> list[list[np.ndarray]]:
    out = [[np.asarray(v, dtype=np.float64).ravel() for v in s.values() if len(v)] for s in strata]
    return [g for g in out if g]


def _layout(groups: list[np.ndarray], per_run: bool) -> np.ndarray:
    """The values a statistic sees, as one row: every episode, or every run's mean episode."""
    if per_run:
        return np.array([g.mean() for g in groups])
    return np.concatenate(groups)


def _resample(groups: list[np.ndarray], rng: np.random.Generator, reps: int, per_run: bool,
              shared: bool) -> np.ndarray:
    """[reps, K] resampled rows of one stratum (NaN-padded where drawn runs differ in length): runs drawn with
    replacement, then episodes with replacement, within each drawn run or (``shared``) one draw for all."""
    g = len(groups)
    sizes = np.array([len(x) for x in groups])
    width = int(sizes.max())
    padded = np.full((g, width), np.nan)
    for i, x in enumerate(groups):
        padded[i, : len(x)] = x
    picks = rng.integers(0, g, (reps, g))  # [rep, slot] -> run
    drawn = sizes[picks]  # [rep, slot] episodes of the run in each slot
    if shared:  # the runs played the same episodes: resample which episodes, once for every run
        idx = np.broadcast_to(rng.integers(0, width, (reps, 1, width)), (reps, g, width))
    else:
        idx = np.floor(rng.random((reps, g, width)) * drawn[..., None]).astype(np.int64)
    vals = padded[picks[..., None], idx]  # [rep, slot, episode]
    vals[np.arange(width)[None, None, :] >= drawn[..., None]] = np.nan
    if per_run:
        return np.nansum(vals, axis=2) / drawn  # [rep, slot]: each drawn run's resampled mean
    return vals.reshape(reps, g * width)


def bootstrap(
    strata: Sequence[Samples],
    statistic: Statistic = "iqm",
    per_run: bool = False,
    reps: int = 2000,
    seed: int = 0,
    confidence: float = 0.95,
    shared_episodes: bool = False,
) -> Interval:
    """``statistic`` of the data with a stratified bootstrap interval over seeds and episodes.

    ``strata``: one ``Samples`` (seed -> per-episode values) per task. ``per_run=False``: the statistic of every
    episode of every stratum pooled (the per-task score: the IQM of all its episodes); ``per_run=True``: of the
    runs' mean episodes (rliable's aggregate over a runs x tasks score matrix, each run one entry). Each
    bootstrap replication resamples, within every stratum separately, its runs with replacement and then
    episodes with replacement: within each drawn run independently, or, with ``shared_episodes`` (the runs of a
    stratum played the same episodes, value i of every run being episode i), one draw of episode indices shared
    by every run of the stratum, so that the same layouts seen by several runs do not count as independent
    evidence. The interval is the percentile interval of ``reps`` replications.
    """
    if not 0 < confidence < 1:
        raise ValueError(f"confidence must lie in (0, 1), got {confidence}")
    if reps < 1:
        raise ValueError(f"reps must be >= 1, got {reps}")
    groups = _groups(strata)
    if shared_episodes and any(len({len(x) for x in gs}) > 1 for gs in groups):
        raise ValueError("shared_episodes needs every run of a stratum to hold the same number of episodes")
    rows = _ROWS[statistic]
    n = sum(len(x) for gs in groups for x in gs)
    runs = sum(len(gs) for gs in groups)
    if n == 0:
        return Interval(float("nan"), float("nan"), float("nan"), 0, 0)
    point = float(rows(np.concatenate([_layout(gs, per_run) for gs in groups])[None, :])[0])
    if n < 2:
        return Interval(point, float("nan"), float("nan"), n, runs)
    rng = np.random.default_rng(seed)
    chunk = max(1, 2_000_000 // max(1, sum(len(gs) * max(len(x) for x in gs) for gs in groups)))  # bound memory
    draws = []
    for start in range(0, reps, chunk):
        r = min(chunk, reps - start)
        draws.append(rows(np.concatenate([_resample(gs, rng, r, per_run, shared_episodes) for gs in groups], axis=1)))
    tail = 100 * (1 - confidence) / 2
    lo, hi = np.percentile(np.concatenate(draws), [tail, 100 - tail])
    return Interval(point, float(lo), float(hi), n, runs)


# ----------------------------------------------------------------------------- normalisation
def normalise(values: Sequence[float] | np.ndarray | float, random: float, planner: float) -> np.ndarray:
    """``(values - random) / (planner - random)``: 0 is the random policy's score, 1 the planner's.

    The references are the two policies' mean scores on the same task. Where they are equal (a task on which
    the planner is no better than random) or not finite, the normalisation is undefined and every value comes
    back NaN: tables show it as n/a instead of dividing by zero.
    """
    x = np.asarray(values, dtype=np.float64)
    span = planner - random
    if not (math.isfinite(random) and math.isfinite(planner)) or span == 0:
        return np.full_like(x, np.nan)
    return (x - random) / span
