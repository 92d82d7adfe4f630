"""Statistics of sweep results, all pure functions of the tidy DataFrame (load.py).

The paper's statistics (SPEC section 5):

- run score = mean ``avg_return`` (the target policy's return) over all iterations of
  one (suite, profile, method, change, seed); ``behaviour_return`` is averaged the same way;
- change score = mean over seeds of the run scores;
- table cell = mean +- standard error over changes, s.e. = std(ddof=1) / sqrt(n)
  (0 for n = 1). Diverged runs (``diverged_run`` True, or a non-finite return) are
  left out of every mean and curve, and counted;
- time to convergence (paper, footnote 3): on each change's seed-mean curve r[n], the
  first iteration n >= 10 with r[n] - r[n-10] < 1e-2, J when it never holds;
- curves: mean over changes of the seed-mean curves, with a 95% bootstrap CI of that
  mean (changes resampled, 1000 resamples, fixed seed);
- paired differences: per change, the change score of one method minus another's, then
  mean +- s.e. over the changes that have both (the change-to-change variation that both
  methods share drops out).

The RL-benchmark statistics of Agarwal et al. (2021), "Deep reinforcement learning at
the edge of the statistical precipice", NeurIPS (the ``rliable`` library): IQM,
stratified bootstrap CIs and probability of improvement, with each change a task and its
seeds the runs. They are written here on numpy/scipy because rliable 1.2.0 caps
``arch < 8`` and arch 7.2 fails to import under pandas 3 (``deprecate_kwarg() missing
1 required positional argument``, measured 2026-12 with our pins); the definitions
follow rliable's ``metrics.aggregate_iqm``, ``metrics.probability_of_improvement`` and
``library.StratifiedBootstrap`` (percentile intervals).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pandas as pd
import scipy.stats

RUN_KEYS = ("suite", "profile", "method", "change", "seed")
CELL_KEYS = ["profile", "suite", "method"]


def tidy(df: pd.DataFrame) -> pd.DataFrame:
    """``df`` with the columns that old files lack filled in (:func:`load.normalise`);
    ``df`` itself when nothing is missing."""
    if {"profile", "behaviour_return", "finite", "diverged_run"} <= set(df.columns):
        return df
    from irljax.report.load import normalise

    return normalise(df)


def mean_se(values) -> tuple[float, float]:
    """(mean, standard error) of a 1-D sample; s.e. = std(ddof=1)/sqrt(n), 0 for n = 1."""
    x = np.asarray(values, dtype=float).ravel()
    if x.size == 0:
        return math.nan, math.nan
    if x.size == 1:
        return float(x[0]), 0.0
    return float(x.mean()), float(x.std(ddof=1) / math.sqrt(x.size))


def mean_se_text(values) -> str:
    """``"+m +- se"`` (signed, 2 decimals) of :func:`mean_se`: a paired difference or a
    score as the result scripts under ``benchmarks/results`` print it."""
    m, se = mean_se(values)
    return f"{m:+.2f} +- {se:.2f}"


def bad_run_mask(df: pd.DataFrame) -> pd.Series:
    """Per row: does the row's run diverge (flagged, or any non-finite return)?"""
    df = tidy(df)
    bad = ~np.isfinite(df["avg_return"].to_numpy(dtype=float))
    if "diverged_run" in df:
        bad |= df["diverged_run"].to_numpy(dtype=bool)
    keys = [df[k] for k in RUN_KEYS]
    return pd.Series(bad, index=df.index).groupby(keys).transform("any")


def run_scores(df: pd.DataFrame) -> pd.DataFrame:
    """One row per run: RUN_KEYS, score and behaviour (means over iterations; NaN for a
    diverged run), diverged, iterations."""
    df = tidy(df)
    d = df.assign(_bad=bad_run_mask(df))
    out = d.groupby(list(RUN_KEYS), sort=True).agg(
        score=("avg_return", "mean"),
        behaviour=("behaviour_return", "mean"),
        diverged=("_bad", "any"),
        iterations=("iteration", "size"),
    )
    out = out.reset_index()
    out.loc[out["diverged"], ["score", "behaviour"]] = np.nan
    return out


def change_scores(df: pd.DataFrame, runs: pd.DataFrame | None = None) -> pd.DataFrame:
    """One row per (suite, profile, method, change): score and behaviour = means over the
    change's non-diverged seeds; seeds = how many."""
    runs = run_scores(df) if runs is None else runs
    ok = runs[~runs["diverged"]]
    return (
        ok.groupby(["suite", "profile", "method", "change"], sort=True)
        .agg(score=("score", "mean"), behaviour=("behaviour", "mean"), seeds=("seed", "size"))
        .reset_index()
    )


def window_scores(df: pd.DataFrame, lo: int = 0, hi: int | None = None) -> pd.DataFrame:
    """[change x method] :func:`change_scores` scores over iterations ``lo .. hi - 1``
    (``hi`` None: to the end), as ``benchmarks/paired.py --from-iteration / --to-iteration``
    scores a window."""
    w = df[df["iteration"] >= lo]
    if hi is not None:
        w = w[w["iteration"] < hi]
    return change_scores(w).pivot_table(index="change", columns="method", values="score")


def cell_stats(df: pd.DataFrame, runs: pd.DataFrame | None = None) -> pd.DataFrame:
    """Table cells, indexed (profile, suite, method): mean, se of the score over changes;
    b_mean, b_se of the behaviour batch's return; behaviour_differs (any iteration whose
    behaviour return differs from the target's); n_changes, n_runs, n_diverged (runs
    left out). A cell whose runs all diverged has mean NaN. ``runs``: :func:`run_scores`
    of ``df`` where the caller has it."""
    df = tidy(df)
    runs = run_scores(df) if runs is None else runs
    per_change = change_scores(df, runs).groupby(CELL_KEYS)
    differs = (
        (df["behaviour_return"] - df["avg_return"]).abs().gt(1e-9 * (1 + df["avg_return"].abs()))
    )
    differs = differs.groupby([df[k] for k in CELL_KEYS]).any()
    rows = {}
    for key, g in runs.groupby(CELL_KEYS, sort=True):
        pc = per_change.get_group(key) if key in per_change.groups else None
        m, s = mean_se([] if pc is None else pc["score"])
        bm, bs = mean_se([] if pc is None else pc["behaviour"])
        rows[key] = {
            "mean": m,
            "se": s,
            "b_mean": bm,
            "b_se": bs,
            "behaviour_differs": bool(differs.get(key, False)),
            "n_changes": 0 if pc is None else len(pc),
            "n_runs": len(g),
            "n_diverged": int(g["diverged"].sum()),
        }
    out = pd.DataFrame.from_dict(rows, orient="index")
    if len(out):
        out.index = pd.MultiIndex.from_tuples(out.index, names=CELL_KEYS)
    return out


def seed_mean_curves(df: pd.DataFrame) -> dict[tuple[str, str, str], np.ndarray]:
    """{(profile, suite, method): [changes, J]} per-iteration mean over each change's
    non-diverged seeds. Changes whose seeds all diverged are left out (0 rows possible)."""
    df = tidy(df)
    ok = df[~bad_run_mask(df)]
    # one groupby for every cell (a group's mean depends on its rows alone, in their
    # order: the numbers of a groupby per cell), not a copy of each cell's rows
    means = ok.groupby([*CELL_KEYS, "change", "iteration"], sort=True)["avg_return"].mean()
    have = set(means.index.droplevel(["change", "iteration"]).unique())
    out = {}
    for key, last in df.groupby(CELL_KEYS, sort=True)["iteration"].max().items():
        J = int(last) + 1
        if key not in have:
            out[key] = np.zeros((0, J))
            continue
        table = means.xs(key, level=CELL_KEYS).unstack("iteration")
        out[key] = table.reindex(columns=range(J)).to_numpy(dtype=float)
    return out


def convergence_iteration(curve, window: int = 10, tol: float = 1e-2) -> int:
    """The paper's criterion (footnote 3): first iteration n >= window with
    r[n] - r[n - window] < tol; len(curve) (= J) when it never holds.

    Iterations count from 0, so n is also the number of policy updates made before the
    batch of iteration n. A falling curve counts as converged (its gain is below tol).
    """
    r = np.asarray(curve, dtype=float)
    if r.size <= window:
        return int(r.size)
    gain = r[window:] - r[:-window]
    hit = np.flatnonzero(gain < tol)
    return int(hit[0] + window) if hit.size else int(r.size)


def convergence_stats(curves: dict, window: int = 10, tol: float = 1e-2) -> pd.DataFrame:
    """Indexed like ``curves``' keys: iter_mean, iter_se over changes, n_changes,
    n_not_converged (changes that never met the criterion, counted as J), J."""
    rows = {}
    for key, c in curves.items():
        its = [convergence_iteration(row, window, tol) for row in c]
        m, s = mean_se(its)
        J = c.shape[1]
        rows[key] = {
            "iter_mean": m,
            "iter_se": s,
            "n_changes": len(its),
            "n_not_converged": sum(i >= J for i in its),
            "J": J,
        }
    out = pd.DataFrame.from_dict(rows, orient="index")
    if len(out):
        out.index = pd.MultiIndex.from_tuples(out.index)
    return out


def bootstrap_ci(
    curves, n_resamples: int = 1000, level: float = 0.95, seed: int = 0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean over changes of ``curves`` [changes, J] and its bootstrap CI (percentile
    method, changes resampled with replacement). Returns (mean, lo, hi), each [J];
    lo = hi = mean for one change (no spread to resample)."""
    c = np.asarray(curves, dtype=float)
    if c.ndim == 1:
        c = c[None]
    n = c.shape[0]
    if n == 0:
        nan = np.full(c.shape[1], np.nan)
        return nan, nan, nan
    mean = c.mean(axis=0)
    if n == 1:
        return mean, mean.copy(), mean.copy()
    rng = np.random.default_rng(seed)
    # A resample of n changes is a multinomial count vector; its mean curve is counts @ c / n.
    counts = rng.multinomial(n, np.full(n, 1.0 / n), size=n_resamples)
    means = counts @ c / n  # [n_resamples, J]
    alpha = (1.0 - level) / 2
    lo, hi = np.quantile(means, [alpha, 1.0 - alpha], axis=0)
    return mean, lo, hi


def configuration(df: pd.DataFrame) -> dict[str, tuple[int, int, int]]:
    """{suite: (changes, seeds, iterations)} found in the data."""
    out = {}
    for suite, g in df.groupby("suite", sort=True):
        out[suite] = (
            int(g["change"].nunique()),
            int(g["seed"].nunique()),
            int(g["iteration"].max()) + 1,
        )
    return out


def paired_difference(
    changes: pd.DataFrame, profile: str, suite: str, a: str, b: str
) -> tuple[float, float, int]:
    """Score of method ``a`` minus method ``b``, paired by change (``changes`` from
    :func:`change_scores`): (mean, s.e. over changes, number of changes with both)."""
    sub = changes[(changes["profile"] == profile) & (changes["suite"] == suite)]
    wide = sub.pivot_table(index="change", columns="method", values="score")
    if a not in wide or b not in wide:
        return math.nan, math.nan, 0
    d = (wide[a] - wide[b]).dropna()
    m, s = mean_se(d)
    return m, s, len(d)


# -- Agarwal et al. (2021) ----------------------------------------------------------------
def iqm(scores) -> float:
    """Interquartile mean: the mean of the middle 50% of the pooled scores, cutting
    floor(n/4) from each end (``scipy.stats.trim_mean(x, 0.25)``, rliable's
    ``aggregate_iqm``). Agarwal et al. 2021, section 4.2."""
    parts = [np.asarray(s, dtype=float).ravel() for s in _strata(scores)]
    x = np.concatenate(parts) if parts else np.zeros(0)
    return float(scipy.stats.trim_mean(x, 0.25)) if x.size else math.nan


def probability_of_improvement(x, y) -> float:
    """P(X > Y) of Agarwal et al. 2021 (section 4.3, rliable's
    ``probability_of_improvement``): per task, the Mann-Whitney U of X's runs against Y's
    divided by n_x n_y, i.e. the fraction of run pairs with x > y, ties counting 1/2;
    then the mean over tasks. ``x``, ``y``: sequences (one per task) of run scores, or
    [runs, tasks] arrays."""
    xs, ys = _strata(x), _strata(y)
    if len(xs) != len(ys):
        raise ValueError(f"x has {len(xs)} tasks, y has {len(ys)}")
    per_task = [_pairwise_win(a[None], b[None])[0] for a, b in zip(xs, ys, strict=True)]
    return float(np.mean(per_task)) if per_task else math.nan


def _pairwise_win(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """[reps, n], [reps, m] -> [reps]: fraction of pairs with a > b, ties 1/2."""
    diff = a[:, :, None] - b[:, None, :]
    return ((diff > 0) + 0.5 * (diff == 0)).mean(axis=(1, 2))


def _strata(scores) -> list[np.ndarray]:
    """A [runs, tasks] array or a sequence of per-task run arrays -> list of 1-D arrays."""
    if isinstance(scores, np.ndarray) and scores.ndim == 2:
        return [scores[:, j] for j in range(scores.shape[1])]
    if isinstance(scores, np.ndarray) and scores.ndim == 1:
        return [scores]
    return [np.asarray(s, dtype=float).ravel() for s in scores]


def _resample(strata: list[np.ndarray], rng, n_resamples: int) -> list[np.ndarray]:
    """Stratified bootstrap draws: per task, [n_resamples, runs of the task] drawn with
    replacement from that task's runs."""
    return [a[rng.integers(0, a.size, size=(n_resamples, a.size))] for a in strata]


def _interval(point: float, values: np.ndarray, level: float) -> tuple[float, float, float]:
    alpha = (1.0 - level) / 2
    lo, hi = np.quantile(values, [alpha, 1.0 - alpha])
    return point, float(lo), float(hi)


def iqm_ci(
    scores, n_resamples: int = 2000, level: float = 0.95, seed: int = 0
) -> tuple[float, float, float]:
    """(IQM, lo, hi): :func:`iqm` with a stratified bootstrap percentile CI (Agarwal et
    al. 2021, section 4.1; rliable's ``StratifiedBootstrap``): each resample draws, within
    every task, as many runs as the task has, with replacement. A task with one run adds
    no spread; NaNs when there are no scores."""
    strata = [a for a in _strata(scores) if a.size]
    if not strata:
        return math.nan, math.nan, math.nan
    rng = np.random.default_rng(seed)
    pooled = np.concatenate(_resample(strata, rng, n_resamples), axis=1)
    return _interval(iqm(strata), scipy.stats.trim_mean(pooled, 0.25, axis=1), level)


def probability_of_improvement_ci(
    x, y, n_resamples: int = 2000, level: float = 0.95, seed: int = 0
) -> tuple[float, float, float]:
    """(P(X > Y), lo, hi) with a stratified bootstrap percentile CI: X's and Y's runs are
    resampled independently within each task (as rliable does for a pair of algorithms).
    ``x``, ``y``: per-task run scores over the same tasks."""
    xs, ys = _strata(x), _strata(y)
    keep = [(a, b) for a, b in zip(xs, ys, strict=True) if a.size and b.size]
    if not keep:
        return math.nan, math.nan, math.nan
    xs, ys = [a for a, _ in keep], [b for _, b in keep]
    rng = np.random.default_rng(seed)
    rx, ry = _resample(xs, rng, n_resamples), _resample(ys, rng, n_resamples)
    values = np.mean([_pairwise_win(a, b) for a, b in zip(rx, ry, strict=True)], axis=0)
    return _interval(probability_of_improvement(xs, ys), values, level)


def runs_by_change(
    runs: pd.DataFrame,
    profile: str,
    suite: str,
    method: str,
    changes: Sequence[int] | None = None,
) -> list[np.ndarray]:
    """Non-diverged run scores (``runs`` from :func:`run_scores`) of one cell, one array
    per change (the tasks), sorted by change, only ``changes`` when given."""
    sub = runs[
        (runs["profile"] == profile)
        & (runs["suite"] == suite)
        & (runs["method"] == method)
        & ~runs["diverged"]
    ]
    if changes is not None:
        sub = sub[sub["change"].isin(list(changes))]
    return [g["score"].to_numpy(dtype=float) for _, g in sub.groupby("change", sort=True)]


def common_changes(
    runs: pd.DataFrame, profile: str, suite: str, methods: Sequence[str]
) -> list[int]:
    """Changes where every one of ``methods`` has a non-diverged run."""
    sub = runs[(runs["profile"] == profile) & (runs["suite"] == suite) & ~runs["diverged"]]
    sets = [set(sub.loc[sub["method"] == m, "change"]) for m in methods]
    return sorted(set.intersection(*sets)) if sets else []
