"""The one statistics module: hand-computed values, coverage on synthetic problems, edge cases."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mjswarm import stats
from mjswarm.stats import bootstrap, iqm, mean_ci95, normalise


def test_mean_ci95_is_the_student_t_interval_and_every_caller_shares_it():
    mean, half = mean_ci95([1.0, 2.0, 3.0])  # sd 1, df 2: t = 4.303
    assert mean == 2.0 and half == pytest.approx(4.303 / math.sqrt(3))
    assert mean_ci95([5.0])[0] == 5.0 and math.isnan(mean_ci95([5.0])[1])
    assert all(math.isnan(v) for v in mean_ci95([]))
    assert stats.t95(1) == 12.706 and stats.t95(30) == 2.042 and stats.t95(31) == 1.96
    from mjswarm.ablate import stats as ablate_stats
    from mjswarm.learn import evaluate

    assert evaluate.mean_ci95 is mean_ci95
    assert ablate_stats.estimate is stats.estimate and ablate_stats.gap is stats.gap


def test_iqm_of_known_arrays():
    assert iqm([1, 2, 3, 4, 5, 6, 7, 8]) == 4.5  # drops 1, 2 and 7, 8
    assert iqm([1, 2, 3, 4, 100]) == 3.0  # n // 4 = 1 from each end: the outlier goes
    assert iqm([[1, 2], [3, 4]]) == 2.5  # any shape, flattened (rliable's runs x tasks matrix)
    assert iqm([7.0]) == 7.0 and iqm([1, 3]) == 2.0  # fewer than four: nothing to drop
    assert math.isnan(iqm([]))
    scipy_stats = pytest.importorskip("scipy.stats")  # not a dependency: the definition it must match
    x = np.random.default_rng(0).normal(size=(7, 11))
    assert iqm(x) == pytest.approx(scipy_stats.trim_mean(x, 0.25, axis=None))


def test_bootstrap_point_values_follow_the_definitions():
    a = {"0": [1.0, 1.0], "1": [3.0, 3.0]}
    b = {"0": [5.0, 5.0], "1": [7.0, 7.0]}
    # per_run: the IQM of the runs x tasks matrix of run means [1, 3, 5, 7] -> mean of 3 and 5
    assert bootstrap([a, b], "iqm", per_run=True).value == 4.0
    assert bootstrap([a, b], "mean", per_run=True).value == 4.0
    pooled = bootstrap([{"0": [1, 2, 3, 4], "1": [5, 6, 7, 8]}], "iqm")
    assert pooled.value == 4.5 and pooled.n == 8 and pooled.runs == 2 and pooled.lo <= 4.5 <= pooled.hi
    one = bootstrap([{"0": [3.0]}])
    assert one.value == 3.0 and math.isnan(one.lo) and one.fmt() == "3.0"
    assert bootstrap([]).fmt() == "n/a"


def test_bootstrap_covers_the_true_value_and_is_deterministic():
    rng = np.random.default_rng(0)
    hits = {"iqm": 0, "mean": 0}
    for r in range(40):
        s = {str(i): list(rng.normal(5.0, 2.0, 20)) for i in range(3)}
        for statistic in hits:  # symmetric: the true IQM is the mean
            iv = bootstrap([s], statistic, reps=500, seed=r)
            assert iv.lo <= iv.value <= iv.hi
            hits[statistic] += iv.lo <= 5.0 <= iv.hi
    assert min(hits.values()) >= 32, hits  # nominal 95%; percentile intervals of 3 runs under-cover a little
    s = {"0": list(rng.normal(size=30)), "1": list(rng.normal(size=30))}
    assert bootstrap([s], seed=3) == bootstrap([s], seed=3)
    assert bootstrap([s], seed=3).lo != bootstrap([s], seed=4).lo


def test_shared_episodes_do_not_count_as_independent_evidence():
    x = list(np.random.default_rng(2).normal(0.0, 1.0, 50))
    copies = {"0": x, "1": x, "2": x}  # three runs that played the same episodes the same way
    alone = bootstrap([{"0": x}], "mean", reps=4000)
    shared = bootstrap([copies], "mean", reps=4000, shared_episodes=True)
    independent = bootstrap([copies], "mean", reps=4000)
    width = {k: v.hi - v.lo for k, v in {"alone": alone, "shared": shared, "independent": independent}.items()}
    assert shared.hi - shared.lo == pytest.approx(width["alone"], rel=0.15)
    assert width["shared"] > 1.4 * width["independent"]  # resampled per run: ~1/sqrt(3) as wide, falsely
    with pytest.raises(ValueError, match="same number of episodes"):
        bootstrap([{"0": [1.0, 2.0], "1": [1.0]}], shared_episodes=True)


def test_normalise_and_its_edge_cases():
    assert list(normalise([0.0, 5.0, 10.0], random=0.0, planner=10.0)) == [0.0, 0.5, 1.0]
    assert normalise(5.0, random=10.0, planner=0.0) == 0.5  # a lower-is-better metric: the span may be negative
    assert np.isnan(normalise([1.0, 2.0], random=3.0, planner=3.0)).all()  # planner == random: undefined, NaN
    assert np.isnan(normalise([1.0], random=float("nan"), planner=3.0)).all()
