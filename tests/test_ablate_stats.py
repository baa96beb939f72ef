"""Seed-clustered bootstrap intervals of means and gaps."""

from __future__ import annotations

import numpy as np

from mjswarm.ablate.stats import estimate, gap


def test_interval_covers_the_true_mean_and_shrinks_with_data() -> None:
    rng = np.random.default_rng(0)
    hits = 0
    for r in range(40):
        s = {str(i): list(rng.normal(5.0, 2.0, 10)) for i in range(3)}
        e = estimate(s, reps=500, seed=r)
        assert e.lo <= e.mean <= e.hi and e.n == 30 and e.seeds == 3
        hits += e.lo <= 5.0 <= e.hi
    assert hits >= 32  # nominal 95%; the percentile bootstrap of 3 clusters under-covers a little
    small = estimate({"0": list(rng.normal(0, 1, 10))})
    big = estimate({str(i): list(rng.normal(0, 1, 100)) for i in range(10)})
    assert big.hi - big.lo < (small.hi - small.lo) / 3


def test_seed_clusters_widen_the_interval() -> None:
    rng = np.random.default_rng(1)
    # two policies that differ a lot, each with tight episodes: the spread between seeds must show
    clustered = {"0": list(rng.normal(0, 0.1, 50)), "1": list(rng.normal(10, 0.1, 50))}
    pooled = {"0": clustered["0"] + clustered["1"]}
    assert estimate(clustered).hi - estimate(clustered).lo > 2 * (estimate(pooled).hi - estimate(pooled).lo)


def test_gap_sign_and_degenerate_cases() -> None:
    a = {"0": [10.0, 11.0, 12.0], "1": [9.0, 10.0, 11.0]}
    b = {"0": [1.0, 2.0, 3.0], "1": [2.0, 2.0, 2.0]}
    g = gap(a, b)
    assert g.mean > 0 and g.lo > 0
    one = estimate({"0": [3.0]})
    assert one.mean == 3.0 and np.isnan(one.lo) and one.fmt() == "3.0"
    assert estimate({}).fmt() == "n/a"
