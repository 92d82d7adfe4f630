"""Markdown comparisons beyond the paper's tables, one block per profile:

- does the paper's ordering hold (Proposed > Pretrained > Random, and PRPG's place),
  stated as paired differences over changes with their s.e.;
- step-size control: Pretrained and IW (every method run as ``<method>@lr=<value>``)
  at each learning rate found, at the profile's own lr and at their best lr;
- IQM with stratified bootstrap CIs and the probability of improvement (Agarwal et al.
  2021), beside the paper's mean +- s.e.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from irljax.report import stats
from irljax.report.load import profile_lr
from irljax.report.paper import (
    GROUPS,
    LR_TAG,
    MAIN_METHODS,
    METHOD_LABELS,
    PAPER,
    base_method,
    label,
    method_lr,
)
from irljax.report.tables import PM, format_cell, markdown_table, profile_heading, profiles_in

Z = 2.0  # a difference counts once it is Z standard errors away from 0
CHAIN = (("proposed", "pretrained"), ("pretrained", "random"))


def verdict(mean: float, se: float, sign: float = 1.0) -> str:
    """ "holds" when ``sign * mean`` exceeds ``Z`` s.e., "fails" when it is below -``Z``
    s.e., "tie" in between (a single change has s.e. 0: the sign decides), and "tie" where
    the difference and its s.e. both print as 0.00 (e.g. the same runs read back from
    files rounded to 1e-4); "-" for NaN."""
    if not np.isfinite(mean):
        return "-"
    m, s = sign * mean, (se if np.isfinite(se) else 0.0)
    if abs(m) < 5e-3 and s < 5e-3:
        return "tie"
    return "holds" if m > Z * s else "fails" if m < -Z * s else "tie"


def diff_text(mean: float, se: float, word: str) -> str:
    return "-" if not np.isfinite(mean) else f"{mean:+.2f} {PM} {se:.2f} ({word})"


def _ranks(means: dict[str, float]) -> dict[str, int]:
    order = sorted((m for m in means if np.isfinite(means[m])), key=lambda m: -means[m])
    return {m: i + 1 for i, m in enumerate(order)}


def ordering_block(
    changes: pd.DataFrame, cells: pd.DataFrame, profile: str, suites: dict[str, str]
) -> str | None:
    """One profile's ordering table over ``suites`` and a verdict line per column."""
    suites = {s: c for s, c in suites.items() if (profile, s, "proposed") in cells.index}
    if not suites:
        return None
    rows = {f"{label(a)} - {label(b)}": [] for a, b in CHAIN}
    rows["PRPG - Random (paper's sign)"] = []
    rows["PRPG's rank of 4, ours / paper"] = []
    lines = []
    for s, col in suites.items():
        words = []
        for a, b in CHAIN:
            m, se, _ = stats.paired_difference(changes, profile, s, a, b)
            w = verdict(m, se)
            words.append((f"{label(a)} > {label(b)}", w))
            rows[f"{label(a)} - {label(b)}"].append(diff_text(m, se, w))
        m, se, _ = stats.paired_difference(changes, profile, s, "prpg", "random")
        paper = PAPER["score"].get(s, {})
        if np.isfinite(m) and "prpg" in paper and "random" in paper:
            sign = 1.0 if paper["prpg"][0] > paper["random"][0] else -1.0
            w = {"holds": "as in paper", "fails": "differs from paper", "tie": "tie"}[
                verdict(m, se, sign)
            ]
            rows["PRPG - Random (paper's sign)"].append(
                f"{m:+.2f} {PM} {se:.2f} ({w}; paper {'+' if sign > 0 else '-'})"
            )
        else:
            rows["PRPG - Random (paper's sign)"].append(diff_text(m, se, "paper prints none"))
        ours = _ranks({
            m: cells.loc[(profile, s, m), "mean"]
            for m in MAIN_METHODS
            if (profile, s, m) in cells.index
        })  # fmt: skip
        theirs = _ranks({m: v[0] for m, v in paper.items() if m in MAIN_METHODS})
        rows["PRPG's rank of 4, ours / paper"].append(
            f"{ours.get('prpg', '-')} / {theirs.get('prpg', '-')}"
        )
        if any(w == "fails" for _, w in words):
            summary = "fails (" + ", ".join(n for n, w in words if w == "fails") + ")"
        elif all(w == "holds" for _, w in words):
            summary = "holds"
        elif all(w == "-" for _, w in words):
            summary = "not measured"
        else:
            summary = "unresolved (" + ", ".join(n for n, w in words if w != "holds") + " within "
            summary += f"{Z:g} s.e.)"
        lines.append(f"- {col}: Proposed > Pretrained > Random {summary}.")
    table = markdown_table(["Comparison", *suites.values()], [[k, *v] for k, v in rows.items()])
    return table + "\n\n" + "\n".join(lines)


def ordering_section(
    df: pd.DataFrame, cells: pd.DataFrame, changes: pd.DataFrame | None = None
) -> str | None:
    """Does the paper's ordering hold, per profile and per column, for every group present."""
    changes = stats.change_scores(df) if changes is None else changes
    blocks = []
    for p in profiles_in(cells):
        for group, suites in GROUPS.items():
            b = ordering_block(changes, cells, p, suites)
            if b:
                blocks.append(f"{profile_heading(p)} ({group})\n\n{b}")
    if not blocks:
        return None
    note = (
        "Paired differences: per change, one method's seed-mean score minus the other's; "
        f"mean {PM} s.e. over the changes that have both. holds / fails: the difference is "
        f"more than {Z:g} s.e. above / below 0 in the paper's direction; tie: within "
        f"{Z:g} s.e. PRPG's place: PRPG - Random against the sign the paper prints in "
        "that column (paper + / -), and PRPG's rank among Random, Pretrained, PRPG and "
        "Proposed (1 = best)."
    )
    return "## Does the paper's ordering hold?\n\n" + "\n\n".join(blocks) + "\n\n" + note


def _lr_entries(pc: pd.DataFrame, suite: str, base: str, own: float | None) -> dict:
    """{lr or None (the profile's lr, value not recorded): method name} of one method."""
    out = {}
    for s, m in pc.index:
        if s == suite and LR_TAG in m and base_method(m) == base:
            out[method_lr(m)] = m
    if (suite, base) in pc.index:
        hit = [x for x in out if own is not None and math.isclose(x, own, rel_tol=1e-9)]
        for x in hit:
            del out[x]
        out[own] = base
    return out


def step_size_block(
    cells: pd.DataFrame, changes: pd.DataFrame, summaries: dict, profile: str
) -> str | None:
    """Every method with ``@lr=`` variants: its score per lr found, at the profile's lr
    and at its best lr, per suite; then IW - Pretrained at the profile's lr and at each
    one's best lr."""
    pc = cells.xs(profile, level="profile")
    variants = [(s, m) for s, m in pc.index if LR_TAG in m]
    if not variants:
        return None
    bases = sorted({base_method(m) for _, m in variants}, key=lambda b: (b != "pretrained", b))
    suites = sorted({s for s, _ in variants})
    entries = {
        (s, b): _lr_entries(pc, s, b, profile_lr(summaries, s, profile))
        for s in suites
        for b in bases
    }
    entries = {k: v for k, v in entries.items() if v}
    lrs = sorted({x for v in entries.values() for x in v if x is not None})
    rows, best_name = [], {}
    for (s, b), by_lr in entries.items():
        mean = {x: pc.loc[(s, n), "mean"] for x, n in by_lr.items()}
        finite = {x: v for x, v in mean.items() if np.isfinite(v)}
        best = max(finite, key=finite.get) if finite else "none"
        best_name[(s, b)] = by_lr.get(best)
        row = [label(b), s]
        for x in lrs:
            c = pc.loc[(s, by_lr[x])] if x in by_lr else None
            text = "-" if c is None else format_cell(c["mean"], c["se"], int(c["n_diverged"]))
            row.append(f"**{text}**" if c is not None and x == best else text)
        own = pc.loc[(s, b)] if (s, b) in pc.index else None
        at_best = pc.loc[(s, by_lr[best])] if best in by_lr else None
        row.append("-" if own is None else format_cell(own["mean"], own["se"]))
        row.append("-" if at_best is None else "profile's" if best is None else f"{best:g}")
        row.append("-" if at_best is None else format_cell(at_best["mean"], at_best["se"]))
        d = (math.nan,) * 3
        if own is not None and at_best is not None:
            d = stats.paired_difference(changes, profile, s, by_lr[best], b)
        row.append("-" if not np.isfinite(d[0]) else f"{d[0]:+.2f} {PM} {d[1]:.2f}")
        rows.append(row)
    header = ["Method", "Task", *[f"lr {x:g}" for x in lrs],
              "at the profile's lr", "best lr", "at best lr", "best - profile's (paired)"]  # fmt: skip
    own_lrs = sorted({x for s in suites if (x := profile_lr(summaries, s, profile)) is not None})
    lines = []
    for s in suites:
        bi, bp = best_name.get((s, "iw")), best_name.get((s, "pretrained"))
        if (s, "iw") not in pc.index or (s, "pretrained") not in pc.index:
            continue
        at_own = stats.paired_difference(changes, profile, s, "iw", "pretrained")
        tuned = (
            stats.paired_difference(changes, profile, s, bi, bp) if bi and bp else (math.nan,) * 3
        )
        lines.append(
            f"- {s}: IW - Pretrained = {diff_text(at_own[0], at_own[1], verdict(*at_own[:2]))} "
            f"at the profile's lr, {diff_text(tuned[0], tuned[1], verdict(*tuned[:2]))} at "
            "each one's best lr."
        )
    own_txt = ", ".join(f"{x:g}" for x in own_lrs) or "not recorded in summary.json"
    text = f"The profile's own lr: {own_txt}.\n\n" + markdown_table(header, rows)
    return text + ("\n\n" + "\n".join(lines) if lines else "")


def step_size_section(
    df: pd.DataFrame, cells: pd.DataFrame, summaries: dict, changes: pd.DataFrame | None = None
) -> str | None:
    changes = stats.change_scores(df) if changes is None else changes
    blocks = [
        f"{profile_heading(p)}\n\n{b}"
        for p in profiles_in(cells)
        if (b := step_size_block(cells, changes, summaries, p))
    ]
    if not blocks:
        return None
    note = (
        "Score: mean over all iterations of the target policy's return, mean over seeds per "
        f"change, then mean {PM} s.e. over changes. Bold: the best lr of the row. "
        "\"best - profile's\": paired over changes. IW's gain over Pretrained at the "
        "profile's lr that vanishes at their best lrs is a larger step, not the weighting "
        "(SPEC section 7: the reference IW weights have a batch mean above 1)."
    )
    return "## Step-size control\n\n" + "\n\n".join(blocks) + "\n\n" + note


def _with_ci(pt: float, lo: float, hi: float, by_change: list[np.ndarray]) -> str:
    """``pt [lo, hi]``; the point alone (marked) where every change has one seed: the
    bootstrap over seeds within a change then has nothing to resample, and a
    zero-width interval would read as certainty."""
    if not np.isfinite(pt):
        return "-"
    if by_change and all(len(a) <= 1 for a in by_change):
        return f"{pt:.2f} (1 seed)"
    return f"{pt:.2f} [{lo:.2f}, {hi:.2f}]"


def rliable_section(
    df: pd.DataFrame, cells: pd.DataFrame, seed: int = 0, runs: pd.DataFrame | None = None
) -> str | None:
    """IQM [95% CI] per method and suite, and P(Proposed > Pretrained), per profile."""
    runs = stats.run_scores(df) if runs is None else runs
    blocks = []
    for p in profiles_in(cells):
        pc = cells.xs(p, level="profile")
        suites = [s for g in GROUPS.values() for s in g if any(k[0] == s for k in pc.index)]
        suites += sorted({s for s, _ in pc.index} - set(suites))
        found = {m for _, m in pc.index if LR_TAG not in m}
        methods = [m for m in METHOD_LABELS if m in found] + sorted(found - set(METHOD_LABELS))
        rows = []
        for m in methods:
            row = [label(m)]
            for s in suites:
                by_change = stats.runs_by_change(runs, p, s, m)
                pt, lo, hi = stats.iqm_ci(by_change, seed=seed)
                row.append(_with_ci(pt, lo, hi, by_change))
            rows.append(row)
        for a, b in CHAIN:
            row = [f"P({label(a)} > {label(b)})"]
            for s in suites:
                common = stats.common_changes(runs, p, s, [a, b])
                x = stats.runs_by_change(runs, p, s, a, common)
                y = stats.runs_by_change(runs, p, s, b, common)
                pt, lo, hi = stats.probability_of_improvement_ci(x, y, seed=seed)
                row.append(_with_ci(pt, lo, hi, x + y))
            rows.append(row)
        blocks.append(f"{profile_heading(p)}\n\n" + markdown_table(["Method", *suites], rows))
    if not blocks:
        return None
    note = (
        'Agarwal et al. (2021), "Deep RL at the edge of the statistical precipice" (the '
        "rliable statistics): IQM = mean of the middle 50% of the run scores (each run's "
        "mean target-policy return over all iterations); P(X > Y) = per change, the "
        "fraction of (X seed, Y seed) pairs where X scores higher (ties 1/2), averaged "
        "over the changes both have. Each change is a task and its seeds are the runs; "
        "[95% CI]: stratified bootstrap over seeds within each change (2000 resamples, "
        "percentile), so it covers seed-to-seed variation on these changes, while the "
        f"mean {PM} s.e. tables cover change-to-change variation. With one seed per change "
        'there is nothing to resample: the point is shown alone, marked "(1 seed)".'
    )
    return "## IQM and probability of improvement\n\n" + "\n\n".join(blocks) + "\n\n" + note
