"""Tables and figures from sweep results, in the format of the paper's Section IV.

Input: a results root holding one folder per suite, ``<root>/<suite>/runs.csv`` (tidy,
one row per method x change x seed x iteration, written by :mod:`irljax.sweep`) and
``<root>/<suite>/summary.json``. Output (:func:`write_report`): ``tables.md`` with
Tables I-V, the Fig. 8 ablation and the paper-vs-reference-code table, each beside
the paper's numbers, and the PNG figures fig5-fig10 (+ fig_variants).

Statistics (SPEC section 5), all pure functions of a DataFrame:

- run score = mean ``avg_return`` over all iterations of one (method, change, seed);
- change score = mean over seeds of the run scores;
- table cell = mean +- standard error over changes, s.e. = std(ddof=1) / sqrt(n)
  (0 for n = 1). Diverged runs (``diverged_run`` True, or a non-finite return) are
  left out of every mean and curve, and counted in the cell ("(2 diverged)");
- time to convergence (paper, footnote 3): on each change's seed-mean curve r[n], the
  first iteration n >= 10 with r[n] - r[n-10] < 1e-2, J when it never holds; mean +-
  s.e. over changes, in iterations and in seconds = iterations x single-run latency;
- curves: mean over changes of the seed-mean curves, with a 95% bootstrap CI of that
  mean (changes resampled, 1000 resamples, fixed seed).

Command line: ``python -m irljax.report ROOT [--out DIR]``.
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import os
import pathlib
from collections.abc import Sequence

import numpy as np
import pandas as pd

RUN_KEYS = ("suite", "method", "change", "seed")
PM = "+-"

# -- the paper's numbers --------------------------------------------------------------
# Reference data, copied from the paper (Wang, Li & Chen, IEEE TNNLS 2020, Tables I-V;
# SPEC section 5). These are the PAPER's results, not ours.
PAPER: dict = {
    "source": "Wang, Li & Chen, IEEE TNNLS 2020, Tables I-V (mean +- s.e. over 20 runs)",
    "changes": 20,
    "seeds": 5,
    # average return over all iterations, (mean, s.e.) over 20 changes
    "score": {
        "nav-I": {
            "random": (-61.89, 0.26),
            "pretrained": (-24.47, 0.78),
            "prpg": (-63.78, 1.01),
            "proposed": (-14.32, 0.43),
            "rwr1": (-24.45, 0.90),
            "rwr2": (-48.28, 1.81),
            "rwr3": (-30.84, 1.13),
        },
        "nav-II": {
            "random": (-52.18, 0.54),
            "pretrained": (-27.06, 1.00),
            "prpg": (-48.62, 0.95),
            "proposed": (-21.92, 0.87),
            "rwr1": (-26.56, 0.72),
            "rwr2": (-35.15, 1.63),
            "rwr3": (-28.92, 1.32),
        },
        "nav-III": {
            "random": (-66.89, 0.75),
            "pretrained": (-43.49, 3.54),
            "prpg": (-68.05, 0.85),
            "proposed": (-22.35, 0.66),
            "rwr1": (-37.47, 2.66),
            "rwr2": (-76.42, 4.43),
            "rwr3": (-53.64, 4.52),
        },
        "reacher-I": {
            "random": (-16.06, 0.28),
            "pretrained": (-12.31, 1.06),
            "prpg": (-15.86, 0.39),
            "proposed": (-6.14, 0.44),
        },
        "reacher-II": {
            "random": (-70.11, 1.99),
            "pretrained": (-27.72, 0.99),
            "prpg": (-69.30, 2.70),
            "proposed": (-14.62, 0.59),
        },
        "reacher-III": {
            "random": (-74.76, 3.75),
            "pretrained": (-31.25, 1.46),
            "prpg": (-82.30, 5.26),
            "proposed": (-13.76, 0.30),
        },
        # Table V prints no PRPG result for Swimmer and Hopper.
        "swimmer": {
            "random": (-101.04, 2.06),
            "pretrained": (-100.71, 1.13),
            "proposed": (-94.29, 1.60),
        },
        "hopper": {
            "random": (-83.06, 1.10),
            "pretrained": (-64.54, 4.97),  # printed "-64.541"
            "proposed": (-44.04, 3.56),
        },
        "halfcheetah": {
            "random": (-120.15, 12.03),
            "pretrained": (-47.23, 5.29),
            "prpg": (-116.41, 10.66),
            "proposed": (-39.46, 4.88),
        },
    },
    # Table II: running time (seconds) for convergence
    "convergence_seconds": {
        "nav-I": {"random": 1049, "pretrained": 683, "prpg": 1136, "proposed": 195},
        "nav-II": {"random": 1135, "pretrained": 1168, "prpg": 1318, "proposed": 571},
        "nav-III": {"random": 3023, "pretrained": 1011, "prpg": 1248, "proposed": 353},
    },
    "convergence_hardware": "Python 3.6, Intel i7-6950X, NVIDIA Titan Xp",
    # adaptation iterations per suite where the paper states them
    "iterations": {
        "nav-I": 100,
        "nav-II": 500,
        "nav-III": 100,
        "reacher-I": 500,
        "reacher-II": 500,
        "reacher-III": 500,
    },
}

GROUPS: dict[str, dict[str, str]] = {
    "navigation": {"nav-I": "Type I", "nav-II": "Type II", "nav-III": "Type III"},
    "reacher": {"reacher-I": "Type I", "reacher-II": "Type II", "reacher-III": "Type III"},
    "locomotion": {"swimmer": "Swimmer", "hopper": "Hopper", "halfcheetah": "HalfCheetah"},
}

METHOD_LABELS = {
    "random": "Random",
    "pretrained": "Pretrained",
    "prpg": "PRPG",
    "proposed": "Proposed",
    "pr": "PR",
    "iw": "IW",
    "rwr1": "RWR-1",
    "rwr2": "RWR-2",
    "rwr3": "RWR-3",
    "proposed-ref": "Proposed (reference code)",
    "pr-ref": "PR (reference code)",
    "iw-ref": "IW (reference code)",
}
ABLATION_LABELS = {
    "pretrained": "None (= Pretrained)",
    "pr": "PR",
    "iw": "IW",
    "proposed": "PR+IW (= Proposed)",
}
MAIN_METHODS = ("random", "pretrained", "prpg", "proposed")
RWR_METHODS = ("rwr1", "rwr2", "rwr3", "proposed")
ABLATION_METHODS = ("pretrained", "pr", "iw", "proposed")
VARIANT_METHODS = ("proposed", "proposed-ref", "pr", "pr-ref", "iw", "iw-ref")

_COLOURS = {
    "random": "tab:gray",
    "pretrained": "tab:blue",
    "prpg": "tab:green",
    "proposed": "tab:red",
    "pr": "tab:orange",
    "iw": "tab:purple",
    "rwr1": "tab:brown",
    "rwr2": "tab:pink",
    "rwr3": "tab:olive",
}


def _colour(method: str) -> str:
    return _COLOURS.get(method.removesuffix("-ref"), "black")


# -- loading --------------------------------------------------------------------------
def _run_files(d: pathlib.Path) -> list[pathlib.Path]:
    """The full ``runs.csv`` of a suite folder, else its per-change partial files
    (``runs_changes_*.csv`` from ``irljax run --change I``)."""
    if (d / "runs.csv").is_file():
        return [d / "runs.csv"]
    return sorted(p for p in d.glob("runs_changes_*.csv") if p.is_file())


def _results_dirs(root: pathlib.Path) -> list[pathlib.Path]:
    dirs = [root] if _run_files(root) else []
    dirs += (
        sorted(p for p in root.iterdir() if p.is_dir() and _run_files(p)) if root.is_dir() else []
    )
    return dirs


def load_results(root: str | os.PathLike) -> pd.DataFrame:
    """Concatenate every ``<root>/*/runs.csv`` (and ``<root>/runs.csv``) into one DataFrame.

    Raises FileNotFoundError when there is none, ValueError when two folders hold the same
    suite (their runs would be silently mixed).
    """
    root = pathlib.Path(root)
    if not root.is_dir():
        raise FileNotFoundError(f"results root {root} does not exist or is not a folder")
    dirs = _results_dirs(root)
    if not dirs:
        raise FileNotFoundError(
            f"no runs.csv in {root} or its sub-folders (<root>/<suite>/runs.csv); "
            "run a sweep first, or point at the folder that holds the suite folders"
        )
    frames, seen = [], {}
    keys = ["suite", "method", "change", "seed", "iteration"]
    for d in dirs:
        parts = [pd.read_csv(f) for f in _run_files(d)]
        for f, part in zip(_run_files(d), parts, strict=True):
            missing = {*keys, "avg_return"} - set(part)
            if missing:
                raise ValueError(f"{f} lacks column(s) {sorted(missing)}")
        df = pd.concat(parts, ignore_index=True).drop_duplicates(subset=keys)
        for s in df["suite"].unique():
            if s in seen:
                raise ValueError(
                    f"suite {s!r} appears in both {seen[s]} and {d}; move one of them away"
                )
            seen[s] = d
        frames.append(df)
    df = pd.concat(frames, ignore_index=True)
    for col in ("finite", "diverged_run"):
        if col not in df:
            df[col] = col == "finite"
        elif df[col].dtype != bool:
            df[col] = df[col].astype(str).str.lower().isin(("true", "1", "1.0"))
    return df


def load_summaries(root: str | os.PathLike) -> dict[str, dict]:
    """``summary.json`` of every suite folder under ``root``, keyed by suite name."""
    out = {}
    for d in _results_dirs(pathlib.Path(root)):
        candidates = [d / "summary.json", *sorted(d.glob("summary_changes_*.json"))]
        p = next((c for c in candidates if c.is_file()), None)
        if p is not None:
            try:
                s = json.loads(p.read_text())
            except json.JSONDecodeError:
                continue
            out[s.get("suite", d.name)] = s
    return out


# -- statistics -----------------------------------------------------------------------
def mean_se(values) -> tuple[float, float]:
    """(mean, standard error) of a 1-D sample; s.e. = std(ddof=1)/sqrt(n), 0 for n = 1."""
    x = np.asarray(values, dtype=float).ravel()
    if x.size == 0:
        return math.nan, math.nan
    if x.size == 1:
        return float(x[0]), 0.0
    return float(x.mean()), float(x.std(ddof=1) / math.sqrt(x.size))


def _bad_run_mask(df: pd.DataFrame) -> pd.Series:
    """Per row: does the row's run diverge (flagged, or any non-finite return)?"""
    bad = ~np.isfinite(df["avg_return"].to_numpy(dtype=float))
    if "diverged_run" in df:
        bad |= df["diverged_run"].to_numpy(dtype=bool)
    keys = [df[k] for k in RUN_KEYS]
    return pd.Series(bad, index=df.index).groupby(keys).transform("any")


def run_scores(df: pd.DataFrame) -> pd.DataFrame:
    """One row per run: suite, method, change, seed, score (mean over iterations), diverged."""
    d = df.assign(_bad=_bad_run_mask(df))
    out = d.groupby(list(RUN_KEYS), sort=True).agg(
        score=("avg_return", "mean"), diverged=("_bad", "any"), iterations=("iteration", "size")
    )
    out = out.reset_index()
    out.loc[out["diverged"], "score"] = np.nan
    return out


def change_scores(df: pd.DataFrame) -> pd.DataFrame:
    """One row per (suite, method, change): score = mean over the change's non-diverged seeds."""
    runs = run_scores(df)
    ok = runs[~runs["diverged"]]
    return (
        ok.groupby(["suite", "method", "change"], sort=True)
        .agg(score=("score", "mean"), seeds=("seed", "size"))
        .reset_index()
    )


def cell_stats(df: pd.DataFrame) -> pd.DataFrame:
    """Table cells, indexed (suite, method): mean, se over changes; n_changes, n_runs,
    n_diverged (runs left out). A cell whose runs all diverged has mean NaN."""
    runs = run_scores(df)
    per_change = change_scores(df)
    rows = {}
    for (suite, method), g in runs.groupby(["suite", "method"], sort=True):
        pc = per_change[(per_change["suite"] == suite) & (per_change["method"] == method)]
        m, s = mean_se(pc["score"])
        rows[(suite, method)] = {
            "mean": m,
            "se": s,
            "n_changes": len(pc),
            "n_runs": len(g),
            "n_diverged": int(g["diverged"].sum()),
        }
    out = pd.DataFrame.from_dict(rows, orient="index")
    if len(out):
        out.index = pd.MultiIndex.from_tuples(out.index, names=["suite", "method"])
    return out


def seed_mean_curves(df: pd.DataFrame) -> dict[tuple[str, str], np.ndarray]:
    """{(suite, method): [changes, J]} per-iteration mean over each change's non-diverged
    seeds. Changes whose seeds all diverged are left out (the array may have 0 rows)."""
    ok = df[~_bad_run_mask(df)]
    out = {}
    for (suite, method), g in df.groupby(["suite", "method"], sort=True):
        J = int(g["iteration"].max()) + 1
        sub = ok[(ok["suite"] == suite) & (ok["method"] == method)]
        if len(sub) == 0:
            out[(suite, method)] = np.zeros((0, J))
            continue
        table = sub.groupby(["change", "iteration"])["avg_return"].mean().unstack("iteration")
        out[(suite, method)] = table.reindex(columns=range(J)).to_numpy(dtype=float)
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


def convergence_stats(
    curves: dict[tuple[str, str], np.ndarray], window: int = 10, tol: float = 1e-2
) -> pd.DataFrame:
    """Indexed (suite, method): iter_mean, iter_se over changes, n_changes,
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
        out.index = pd.MultiIndex.from_tuples(out.index, names=["suite", "method"])
    return out


def bootstrap_ci(
    curves, n_resamples: int = 1000, level: float = 0.95, seed: int = 0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean over changes of ``curves`` [changes, J] and its bootstrap CI (percentile
    method, changes resampled with replacement). Returns (mean, lo, hi), each [J]."""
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


# -- formatting -----------------------------------------------------------------------
def format_cell(mean: float, se: float, n_diverged: int = 0, digits: int = 2) -> str:
    """ "-14.32 +- 0.43", with " (2 diverged)" when runs were left out; "-" when no value."""
    text = (
        "-" if mean is None or not np.isfinite(mean) else f"{mean:.{digits}f} {PM} {se:.{digits}f}"
    )
    if n_diverged:
        text += f" ({n_diverged} diverged)"
    return text


def _paper_score(suite: str, method: str) -> str:
    v = PAPER["score"].get(suite, {}).get(method)
    return "-" if v is None else f"{v[0]:.2f} {PM} {v[1]:.2f}"


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def _best(values: dict, lower: bool = False) -> set:
    finite = {k: v for k, v in values.items() if v is not None and np.isfinite(v)}
    if not finite:
        return set()
    target = min(finite.values()) if lower else max(finite.values())
    return {k for k, v in finite.items() if v == target}


def score_table(
    cells: pd.DataFrame,
    suites: dict[str, str],
    methods: Sequence[str],
    labels: dict[str, str] | None = None,
) -> str:
    """Markdown: one row per method, per suite an "ours" and a "paper" column.
    The highest of our means in each column is bold."""
    labels = {**METHOD_LABELS, **(labels or {})}

    def get(suite, method):
        if (suite, method) in cells.index:
            return cells.loc[(suite, method)]
        return None

    header = ["Method"]
    for col in suites.values():
        header += [f"{col} (ours)", f"{col} (paper)"]
    best = {
        s: _best({m: (get(s, m)["mean"] if get(s, m) is not None else None) for m in methods})
        for s in suites
    }
    rows = []
    for m in methods:
        row = [labels.get(m, m)]
        for s in suites:
            c = get(s, m)
            text = "-" if c is None else format_cell(c["mean"], c["se"], int(c["n_diverged"]))
            if m in best[s]:
                text = f"**{text}**"
            row += [text, _paper_score(s, m)]
        rows.append(row)
    return markdown_table(header, rows)


def _fmt_seconds(mean: float, se: float) -> str:
    """Three significant digits of the mean; the s.e. to the same decimal place."""
    mag = math.floor(math.log10(abs(mean))) if mean else 0
    d = int(min(max(2 - mag, 0), 6))
    return f"{mean:.{d}f} {PM} {se:.{d}f}"


def convergence_table(
    conv: pd.DataFrame,
    summaries: dict[str, dict],
    suites: dict[str, str],
    methods: Sequence[str] = MAIN_METHODS,
) -> str:
    """Table II layout: one row per suite; per method iterations, seconds, paper seconds.
    The lowest (fastest) of ours in each row is bold."""
    header = ["Task"]
    for m in methods:
        lab = METHOD_LABELS.get(m, m)
        header += [f"{lab} iterations", f"{lab} s", f"{lab} s (paper)"]
    rows = []
    for s, col in suites.items():
        spi = summaries.get(s, {}).get("seconds_per_iteration_single_run")
        its = {m: conv.loc[(s, m)] if (s, m) in conv.index else None for m in methods}
        best = _best(
            {m: (c["iter_mean"] if c is not None else None) for m, c in its.items()}, lower=True
        )
        row = [col]
        for m in methods:
            c = its[m]
            if c is None or not np.isfinite(c["iter_mean"]):
                it_txt = sec_txt = "-"
            else:
                it_txt = f"{c['iter_mean']:.1f} {PM} {c['iter_se']:.1f}"
                sec_txt = (
                    "-" if spi is None else _fmt_seconds(c["iter_mean"] * spi, c["iter_se"] * spi)
                )
                if m in best:
                    it_txt = f"**{it_txt}**"
                    sec_txt = f"**{sec_txt}**" if sec_txt != "-" else sec_txt
                if c["n_not_converged"]:
                    it_txt += f" ({int(c['n_not_converged'])}/{int(c['n_changes'])} never)"
            paper = PAPER["convergence_seconds"].get(s, {}).get(m)
            row += [it_txt, sec_txt, "-" if paper is None else f"{paper:g}"]
        rows.append(row)
    return markdown_table(header, rows)


def reduced_note(config: dict[str, tuple[int, int, int]], suites: Sequence[str]) -> str:
    """A note when the data are smaller than the paper's protocol (20 changes x 5 seeds,
    and the paper's iteration counts where it states them); "" otherwise."""
    present = [s for s in suites if s in config]
    reduced = []
    for s in present:
        c, k, j = config[s]
        paper_j = PAPER["iterations"].get(s)
        if c < PAPER["changes"] or k < PAPER["seeds"] or (paper_j is not None and j < paper_j):
            reduced.append(s)
    if not reduced:
        return ""
    found = ", ".join(
        f"{s}: {config[s][0]} changes x {config[s][1]} seeds x {config[s][2]} iterations"
        for s in present
    )
    want = ", ".join(f"{s} {PAPER['iterations'][s]}" for s in present if s in PAPER["iterations"])
    return (
        f"> **Reduced configuration** ({found}). The paper uses {PAPER['changes']} changes x "
        f"{PAPER['seeds']} seeds"
        + (f" and iterations {want}" if want else "")
        + "; our numbers are not directly comparable with the paper's."
    )


# -- the report -----------------------------------------------------------------------
_TABLES = [
    # key, title, group, methods, labels, note
    (
        "table1",
        "Table I: average return over all iterations, 2-D navigation",
        "navigation",
        MAIN_METHODS,
        None,
        "",
    ),
    (
        "table3",
        "Table III: average return over all iterations, RWR methods vs the proposed method, 2-D navigation",
        "navigation",
        RWR_METHODS,
        None,
        "",
    ),
    (
        "ablation",
        "Fig. 8 ablation as a table: average return over all iterations, 2-D navigation",
        "navigation",
        ABLATION_METHODS,
        ABLATION_LABELS,
        "The paper shows the ablation only as a figure; its None and PR+IW columns are "
        "Table I's Pretrained and Proposed.",
    ),
    (
        "variants",
        "Paper as written vs code as published: average return over all iterations, 2-D navigation",
        "navigation",
        VARIANT_METHODS,
        None,
        '"reference code" = the behaviour of the authors\' public code (SPEC section 6). '
        "The paper reports no numbers for it; its Proposed column is Table I's.",
    ),
    (
        "table4",
        "Table IV: average return over all iterations, Reacher",
        "reacher",
        MAIN_METHODS,
        None,
        "",
    ),
    (
        "table5",
        "Table V: average return over all iterations, Swimmer / Hopper / HalfCheetah",
        "locomotion",
        MAIN_METHODS,
        None,
        "The paper prints no PRPG result for Swimmer and Hopper.",
    ),
    (
        "ablation_reacher",
        "Ablation (not in the paper): average return over all iterations, Reacher",
        "reacher",
        ABLATION_METHODS,
        ABLATION_LABELS,
        "The paper has no MuJoCo ablation; its None and PR+IW columns are Table IV's "
        "Pretrained and Proposed.",
    ),
    (
        "ablation_locomotion",
        "Ablation (not in the paper): average return over all iterations, Swimmer / Hopper / HalfCheetah",
        "locomotion",
        ABLATION_METHODS,
        ABLATION_LABELS,
        "The paper has no MuJoCo ablation; its None and PR+IW columns are Table V's "
        "Pretrained and Proposed.",
    ),
]

_FIGURES = [
    # name, group, methods, x axis, title
    (
        "fig5",
        "navigation",
        MAIN_METHODS,
        "iteration",
        "Fig. 5: average return per iteration, 2-D navigation",
    ),
    (
        "fig6",
        "navigation",
        MAIN_METHODS,
        "seconds",
        "Fig. 6: average return vs running time, 2-D navigation",
    ),
    (
        "fig7",
        "navigation",
        RWR_METHODS,
        "iteration",
        "Fig. 7: proposed method vs RWR, 2-D navigation",
    ),
    ("fig8", "navigation", ABLATION_METHODS, "iteration", "Fig. 8: ablation, 2-D navigation"),
    (
        "fig_variants",
        "navigation",
        VARIANT_METHODS,
        "iteration",
        "Paper as written (solid) vs reference code (dashed), 2-D navigation",
    ),
    ("fig9", "reacher", MAIN_METHODS, "iteration", "Fig. 9: average return per iteration, Reacher"),
    (
        "fig10",
        "locomotion",
        MAIN_METHODS,
        "iteration",
        "Fig. 10: average return per iteration, Swimmer / Hopper / HalfCheetah",
    ),
]


def _defining(methods: Sequence[str]) -> tuple[str, ...]:
    """The methods whose presence makes a table/figure worth emitting: the reference-code
    variants for the variants table, the non-Table-I methods for RWR and the ablation."""
    refs = tuple(m for m in methods if m.endswith("-ref"))
    extra = tuple(m for m in methods if m not in MAIN_METHODS)
    return refs or extra or tuple(methods)


def _has_any(present, suites, methods) -> bool:
    """Does ``present`` (an index or dict of (suite, method)) hold any defining method?"""
    return any((s, m) in present for s in suites for m in _defining(methods))


def build_tables(
    df: pd.DataFrame, summaries: dict[str, dict] | None = None, curves=None
) -> dict[str, str]:
    """{key: markdown section} for every table whose suites/methods exist in ``df``."""
    summaries = summaries or {}
    cells = cell_stats(df)
    config = configuration(df)
    out = {}
    for key, title, group, methods, labels, note in _TABLES:
        suites = GROUPS[group]
        if not _has_any(cells.index, suites, methods):
            continue
        parts = [f"## {title}", ""]
        rn = reduced_note(config, suites)
        if rn:
            parts += [rn, ""]
        parts.append(score_table(cells, suites, methods, labels))
        parts += ["", _score_note(note)]
        out[key] = "\n".join(parts)
        if key == "table1":
            out["table2"] = _table2(df, summaries, curves, config)
    if "table2" in out and out["table2"] is None:
        del out["table2"]
    for group, suites in GROUPS.items():
        final = final_table(df, suites)
        if final:
            out[f"final_{group}"] = final
    # keep the paper's order: Table II right after Table I
    order = ["table1", "table2"] + [k for k in out if k not in ("table1", "table2")]
    return {k: out[k] for k in order if k in out}


def final_table(df: pd.DataFrame, suites: dict[str, str], last: int = 10) -> str | None:
    """Not in the paper: the mean return of the LAST ``last`` iterations (where each
    method ends up), every method present, mean +- s.e. over changes."""
    suites = {s: c for s, c in suites.items() if s in set(df["suite"])}
    if not suites:
        return None
    j = df.groupby("suite")["iteration"].transform("max")
    cells = cell_stats(df[df["iteration"] > j - last])
    methods = [m for m in METHOD_LABELS if any((s, m) in cells.index for s in suites)]
    methods += sorted({m for s, m in cells.index if s in suites} - set(methods))
    best = {
        s: _best({m: cells.loc[(s, m)]["mean"] if (s, m) in cells.index else None for m in methods})
        for s in suites
    }
    rows = []
    for m in methods:
        row = [METHOD_LABELS.get(m, m)]
        for s in suites:
            if (s, m) not in cells.index:
                row.append("-")
                continue
            c = cells.loc[(s, m)]
            text = format_cell(c["mean"], c["se"], int(c["n_diverged"]))
            row.append(f"**{text}**" if m in best[s] else text)
        rows.append(row)
    title = ", ".join(suites.values())
    return "\n".join(
        [
            f"## Final performance (not in the paper): mean return of the last {last} iterations, {title}",
            "",
            markdown_table(["Method", *suites.values()], rows),
            "",
            "Mean over seeds per change of the last iterations' average return, then mean +- "
            "s.e. over changes; shows where each method ends up, which the paper's "
            "all-iteration average mixes with how fast it gets there.",
        ]
    )


def _score_note(extra: str) -> str:
    text = (
        "Ours: mean over seeds per change, then mean +- standard error over changes; "
        "diverged runs are left out and counted. Bold: our best (highest) in each column. "
        f"Paper: {PAPER['source']}."
    )
    return text + (" " + extra if extra else "")


def _table2(df, summaries, curves, config) -> str | None:
    suites = GROUPS["navigation"]
    if curves is None:
        curves = seed_mean_curves(df)
    curves = {k: v for k, v in curves.items() if k[0] in suites and k[1] in MAIN_METHODS}
    if not curves:
        return None
    conv = convergence_stats(curves)
    parts = ["## Table II: time to convergence, 2-D navigation", ""]
    rn = reduced_note(config, suites)
    if rn:
        parts += [rn, ""]
    parts.append(convergence_table(conv, summaries, suites))
    lat = []
    for s in suites:
        sm = summaries.get(s, {})
        spi = sm.get("seconds_per_iteration_single_run")
        if s in config and spi is not None:
            lat.append(
                f"{s} {spi * 1e3:.3g} ms/iteration on {sm.get('device_kind', '?')} ({sm.get('platform', '?')})"
            )
    parts += [
        "",
        "Convergence (paper, footnote 3): on each change's seed-mean curve r[n], the first "
        "iteration n >= 10 with r[n] - r[n-10] < 1e-2 (J, the number of iterations, if never); "
        f"mean {PM} s.e. over changes. Seconds are iterations x the single-run latency "
        "measured on that machine (one jitted run, not the batched sweep): "
        + ("; ".join(lat) if lat else "no latency recorded")
        + ". The latency is measured once per suite, so seconds rank as iterations do. "
        '"(k/n never)": k of n changes never met the criterion and count as J. '
        f"Bold: our fastest per row. Paper seconds: {PAPER['convergence_hardware']}, not comparable hardware.",
    ]
    return "\n".join(parts)


def _runs_table(config, summaries) -> str:
    rows = []
    for s, (c, k, j) in config.items():
        sm = summaries.get(s, {})

        def num(key, fmt, sm=sm):
            v = sm.get(key)
            return "-" if v is None else format(v, fmt)

        rows.append(
            [
                s,
                f"{c} x {k} x {j}",
                num("runs", "d"),
                num("diverged_runs", "d"),
                num("wall_seconds", ".1f"),
                num("env_steps_per_second", ".3g"),
                "-"
                if sm.get("seconds_per_iteration_single_run") is None
                else f"{sm['seconds_per_iteration_single_run'] * 1e3:.3g}",
                f"{sm.get('device_kind', '-')} ({sm.get('platform', '-')})",
            ]
        )
    return markdown_table(
        [
            "Suite",
            "changes x seeds x iterations",
            "runs",
            "diverged",
            "wall s",
            "env-steps/s",
            "ms/iteration (single run)",
            "device",
        ],
        rows,
    )


def _header(root, config, summaries) -> str:
    now = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    devices = sorted(
        {f"{sm.get('device_kind', '?')} ({sm.get('platform', '?')})" for sm in summaries.values()}
    )
    from irljax import __version__ as version

    return "\n".join(
        [
            "# irljax results",
            "",
            f"Generated {now} from `{pathlib.Path(root).resolve()}` by irljax {version}.",
            f"Device: {', '.join(devices) if devices else 'unknown (no summary.json)'}.",
            "",
            _runs_table(config, summaries),
        ]
    )


def _atomic_write_text(path: pathlib.Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def plot_figure(
    curves: dict[tuple[str, str], np.ndarray],
    suites: dict[str, str],
    methods: Sequence[str],
    path: str | os.PathLike,
    title: str = "",
    x: str = "iteration",
    seconds_per_iteration: dict[str, float] | None = None,
    labels: dict[str, str] | None = None,
) -> bool:
    """One panel per suite present: mean over changes per iteration with its shaded 95%
    bootstrap CI, one line per method. ``x="seconds"`` plots against iteration x single-run
    latency. Writes a PNG atomically; returns False (writing nothing) when there is no data."""
    from matplotlib.figure import Figure

    labels = {**METHOD_LABELS, **(labels or {})}
    spi = seconds_per_iteration or {}
    panels = [
        s
        for s in suites
        if any((s, m) in curves and len(curves[(s, m)]) for m in methods)
        and (x == "iteration" or spi.get(s) is not None)
    ]
    if not panels:
        return False
    fig = Figure(figsize=(max(4.6 * len(panels), 6.0), 4.0), dpi=120, layout="constrained")
    axes = fig.subplots(1, len(panels), squeeze=False)[0]
    handles = {}
    for ax, s in zip(axes, panels, strict=True):
        for m in methods:
            c = curves.get((s, m))
            if c is None or len(c) == 0:
                continue
            mean, lo, hi = bootstrap_ci(c)
            t = np.arange(mean.size, dtype=float)
            if x == "seconds":
                t = t * spi[s]
            ls = "--" if m.endswith("-ref") else "-"
            (line,) = ax.plot(t, mean, ls, color=_colour(m), lw=1.8, label=labels.get(m, m))
            ax.fill_between(t, lo, hi, color=_colour(m), alpha=0.2, lw=0)
            handles.setdefault(labels.get(m, m), line)
        n = max(len(curves.get((s, m), [])) for m in methods)
        ax.set_title(f"{suites[s]} ({s}, {n} changes)", fontsize=10)
        ax.set_xlabel(
            "iteration" if x == "iteration" else "time (s) = iteration x single-run latency"
        )
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("average return")
    fig.legend(
        list(handles.values()),
        list(handles.keys()),
        loc="outside lower center",
        ncols=min(len(handles), 6),
        fontsize=9,
    )
    if title:
        fig.suptitle(f"{title}\nshaded: 95% bootstrap CI of the mean over changes", fontsize=10)
    path = pathlib.Path(path)
    tmp = path.with_name(path.name + ".tmp")
    fig.savefig(tmp, format="png")
    os.replace(tmp, path)
    return True


def write_report(
    root: str | os.PathLike, out_dir: str | os.PathLike | None = None
) -> dict[str, pathlib.Path]:
    """Write ``tables.md`` and the figures (PNG) for the results under ``root`` into
    ``out_dir`` (default ``root``). Returns {"tables": path, "fig5": path, ...}; figures
    and tables whose data are absent are skipped."""
    root = pathlib.Path(root)
    out_dir = pathlib.Path(out_dir) if out_dir is not None else root
    out_dir.mkdir(parents=True, exist_ok=True)
    df = load_results(root)
    summaries = load_summaries(root)
    config = configuration(df)
    curves = seed_mean_curves(df)
    tables = build_tables(df, summaries, curves)

    paths: dict[str, pathlib.Path] = {}
    spi = {
        s: sm.get("seconds_per_iteration_single_run")
        for s, sm in summaries.items()
        if sm.get("seconds_per_iteration_single_run") is not None
    }
    for name, group, methods, x, title in _FIGURES:
        p = out_dir / f"{name}.png"
        labels = ABLATION_LABELS if methods == ABLATION_METHODS else None
        nonempty = {k for k, v in curves.items() if len(v)}
        if _has_any(nonempty, GROUPS[group], methods) and plot_figure(
            curves, GROUPS[group], methods, p, title, x, spi, labels
        ):
            paths[name] = p

    other = sorted(set(config) - {s for g in GROUPS.values() for s in g})
    body = [_header(root, config, summaries), ""]
    if other:
        body += [f"Suites not in any paper table (ignored here): {', '.join(other)}.", ""]
    body += [t + "\n" for t in tables.values()]
    if paths:
        body.append("## Figures\n")
        body += [f"![{n}]({p.name})" for n, p in paths.items()]
    tpath = out_dir / "tables.md"
    _atomic_write_text(tpath, "\n".join(body).rstrip() + "\n")
    return {"tables": tpath, **paths}


def main(argv: Sequence[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description="Tables and figures from irljax sweep results.")
    ap.add_argument("root", help="results root (holds <suite>/runs.csv)")
    ap.add_argument("--out", default=None, help="output folder (default: the root)")
    args = ap.parse_args(argv)
    for name, p in write_report(args.root, args.out).items():
        print(f"{name}: {p}")


if __name__ == "__main__":
    main()
