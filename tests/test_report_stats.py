"""IQM, probability of improvement, stratified bootstrap and paired differences against
hand-computed values (Agarwal et al. 2021 definitions)."""

import math

import numpy as np
import pandas as pd
import pytest

from irljax.report import stats


def test_iqm_hand_values():
    # 8 scores, sorted -100, 1, 2, 3, 4, 5, 6, 100: trim floor(8/4) = 2 from each end
    # -> mean of 2, 3, 4, 5
    assert stats.iqm([1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 100.0, -100.0]) == pytest.approx(3.5)
    # pooled over tasks (a [runs, tasks] array): values 0..11, cut 3 each end -> 3..8
    assert stats.iqm(np.arange(12.0).reshape(4, 3)) == pytest.approx(5.5)
    # a ragged list of tasks pools the same way: 5 values, cut 1 each end -> (2 + 3 + 4) / 3
    assert stats.iqm([[1.0, 3.0], [2.0, 4.0, 50.0]]) == pytest.approx(3.0)
    # n < 4 cuts nothing: the mean
    assert stats.iqm([1.0, 2.0, 6.0]) == pytest.approx(3.0)
    assert math.isnan(stats.iqm([]))


def test_probability_of_improvement_hand_values():
    # task 1: x = {1, 3}, y = {2, 2}: pairs (1,2) (1,2) lose, (3,2) (3,2) win -> 2/4
    # task 2: x = {5}, y = {5, 4}: tie (1/2) and win (1) -> 1.5/2 = 0.75
    x = [[1.0, 3.0], [5.0]]
    y = [[2.0, 2.0], [5.0, 4.0]]
    assert stats.probability_of_improvement(x, y) == pytest.approx((0.5 + 0.75) / 2)
    # swapping: P(Y > X) = 1 - P(X > Y) per task
    assert stats.probability_of_improvement(y, x) == pytest.approx(1 - (0.5 + 0.75) / 2)
    with pytest.raises(ValueError, match="tasks"):
        stats.probability_of_improvement(x, y[:1])


def test_stratified_bootstrap_resamples_within_tasks():
    # two tasks far apart: a stratified resample keeps 2 runs from each task, so the
    # pooled IQM always mixes both tasks and stays between them
    x = [np.array([0.0, 1.0]), np.array([100.0, 101.0])]
    pt, lo, hi = stats.iqm_ci(x, n_resamples=500)
    assert pt == pytest.approx(50.5)  # middle two of {0, 1, 100, 101}
    assert 0.0 <= lo <= pt <= hi <= 101.0
    # the resampled IQM is the mean of the middle two of {a, a', b, b'}: between
    # max(task 1) = 1 and min(task 2) = 100 the middle two are one of each task
    assert lo >= 50.0 and hi <= 51.0
    # one run per task: no spread
    assert stats.iqm_ci([[3.0], [5.0]]) == (4.0, 4.0, 4.0)
    # probability of improvement: X always beats Y -> [1, 1]
    p = stats.probability_of_improvement_ci([[2.0, 3.0]], [[0.0, 1.0]], n_resamples=200)
    assert p == (1.0, 1.0, 1.0)
    # reproducible with a fixed seed
    a = [np.random.default_rng(0).normal(size=5) for _ in range(3)]
    assert stats.iqm_ci(a, seed=3) == stats.iqm_ci(a, seed=3)


def test_paired_difference_removes_the_change_effect():
    # the change offset (0, -10, -20) is shared by both methods: it cancels
    rows = []
    for c, off in enumerate((0.0, -10.0, -20.0)):
        rows.append(dict(profile="paper", suite="nav-I", method="a", change=c, score=off + 3 + c))
        rows.append(dict(profile="paper", suite="nav-I", method="b", change=c, score=off))
    df = pd.DataFrame(rows)
    m, se, n = stats.paired_difference(df, "paper", "nav-I", "a", "b")
    # differences 3, 4, 5: mean 4, s.e. = 1 / sqrt(3)
    assert (m, n) == (pytest.approx(4.0), 3)
    assert se == pytest.approx(1.0 / math.sqrt(3.0))
    assert math.isnan(stats.paired_difference(df, "paper", "nav-I", "a", "zzz")[0])


def test_verdict_of_a_difference_that_prints_as_zero_is_a_tie():
    from irljax.report.compare import verdict

    assert verdict(1.2e-6, 0.0) == "tie"  # the same runs, one file rounded to 1e-4
    assert verdict(1.2e-6, 4e-7) == "tie"  # ... over several runs
    assert verdict(0.004, 0.01) == "tie" and verdict(0.04, 0.001) == "holds"
    assert verdict(0.3, 0.0) == "holds" and verdict(-0.3, 0.0) == "fails"  # one change
    assert verdict(0.3, 0.1) == "holds" and verdict(0.1, 0.1) == "tie"
    assert verdict(float("nan"), 0.1) == "-"


def test_window_scores_average_only_the_window():
    """Iterations lo..hi-1 per run, seed-mean per change: a run rising by 1 an iteration
    scores the mean of its window's iterations; hi None runs to the end."""
    rows = [
        dict(profile="paper", suite="nav-I", method=m, change=c, seed=s, iteration=i,
             avg_return=float(i + 10 * c + (5 if m == "a" else 0)), behaviour_return=0.0,
             finite=True, diverged_run=False)
        for m in ("a", "b") for c in (0, 1) for s in (0, 1) for i in range(10)
    ]  # fmt: skip
    df = pd.DataFrame(rows)
    w = stats.window_scores(df, 2, 5)  # iterations 2, 3, 4: mean 3
    assert w.loc[0, "b"] == pytest.approx(3.0) and w.loc[1, "a"] == pytest.approx(18.0)
    assert stats.window_scores(df, 8).loc[0, "b"] == pytest.approx(8.5)
    assert stats.window_scores(df).loc[1, "b"] == pytest.approx(14.5)


def test_mean_se_text_is_signed_mean_and_se():
    """Two decimals, the mean signed, s.e. = std(ddof=1)/sqrt(n); one value has s.e. 0."""
    assert stats.mean_se_text([1.0, 2.0, 3.0]) == "+2.00 +- 0.58"
    assert stats.mean_se_text([-4.0]) == "-4.00 +- 0.00"
