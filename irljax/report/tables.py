"""Markdown tables: the paper's Tables I-V and the Fig. 8 ablation per profile beside the
paper's numbers, Table II (time to convergence), final performance, and the run header.

Every function takes statistics (stats.py) and returns markdown text; nothing here reads
or writes files. The comparison tables (ordering, step size, IQM) are in compare.py.
"""

from __future__ import annotations

import datetime
import math
import pathlib
from collections.abc import Sequence

import numpy as np
import pandas as pd

from irljax.report import stats
from irljax.report.paper import (
    ABLATION_LABELS,
    ABLATION_METHODS,
    AUTHORS_DEMO,
    GROUPS,
    LR_TAG,
    MAIN_METHODS,
    METHOD_LABELS,
    OPTIONAL_SUITES,
    PAPER,
    PROFILE_LABELS,
    PROFILES,
    RWR_METHODS,
    VARIANT_METHODS,
    authors_demo_score,
    label,
    paper_score,
)

PM = "+-"

# key, title, group, methods, labels, note
TABLES = [
    ("table1", "Table I: average return over all iterations, 2-D navigation", "navigation",
     MAIN_METHODS, None, ""),
    ("table3", "Table III: average return over all iterations, RWR methods vs the proposed "
     "method, 2-D navigation", "navigation", RWR_METHODS, None, ""),
    ("ablation", "Fig. 8 ablation as a table: average return over all iterations, 2-D "
     "navigation", "navigation", ABLATION_METHODS, ABLATION_LABELS,
     "The paper shows the ablation only as a figure; its None and PR+IW columns are "
     "Table I's Pretrained and Proposed."),
    ("variants", "Paper as written vs code as published: average return over all "
     "iterations, 2-D navigation", "navigation", VARIANT_METHODS, None,
     '"reference code" = the behaviour of the authors\' public code (SPEC section 6). '
     "The paper reports no numbers for it; its Proposed column is Table I's."),
    ("table4", "Table IV: average return over all iterations, Reacher", "reacher",
     MAIN_METHODS, None, "Proposed (reference code): the authors' IW, no relaxation, "
     "under the profile's learner (shown where run)."),
    ("table5", "Table V: average return over all iterations, Swimmer / Hopper / "
     "HalfCheetah", "locomotion", MAIN_METHODS, None,
     "The paper prints no PRPG result for Swimmer and Hopper. Proposed (reference "
     "code): the authors' IW, no relaxation, under the profile's learner (shown where "
     "run). Hopper (released reward): the authors' released max(0, 2.15 - ...) with "
     "fall termination; returns are positive, so the paper's negative Hopper numbers "
     "are not comparable with it."),
    ("ablation_reacher", "Ablation (not in the paper): average return over all "
     "iterations, Reacher", "reacher", ABLATION_METHODS, ABLATION_LABELS,
     "The paper has no MuJoCo ablation; its None and PR+IW columns are Table IV's "
     "Pretrained and Proposed." + " " + "{aliases}"),
    ("ablation_locomotion", "Ablation (not in the paper): average return over all "
     "iterations, Swimmer / Hopper / HalfCheetah", "locomotion", ABLATION_METHODS,
     ABLATION_LABELS, "The paper has no MuJoCo ablation; its None and PR+IW columns are "
     "Table V's Pretrained and Proposed." + " " + "{aliases}"),
]  # fmt: skip
# Rows a table shows only where some profile ran them (MuJoCo: the authors' mechanism
# under another learner).
OPTIONAL_ROWS = {"table4": ("proposed-ref",), "table5": ("proposed-ref",)}
# MuJoCo suites run a method whose numbers equal an earlier one's once
# (irljax.suites.Suite.aliases): under public-code the authors never relax there.
ALIAS_NOTE = (
    "Under `public-code` the authors never relax on MuJoCo, so PR has Pretrained's "
    "numbers and IW Proposed's: each pair runs once and the PR / IW cells of that "
    "profile are empty."
)


def format_cell(mean: float, se: float, n_diverged: int = 0, digits: int = 2) -> str:
    """ "-14.32 +- 0.43", with " (2 diverged)" when runs were left out; "-" when no value."""
    ok = mean is not None and np.isfinite(mean)
    text = f"{mean:.{digits}f} {PM} {se:.{digits}f}" if ok else "-"
    if n_diverged:
        text += f" ({n_diverged} diverged)"
    return text


def paper_cell(suite: str, method: str) -> str:
    v = paper_score(suite, method)
    return "-" if v is None else f"{v[0]:.2f} {PM} {v[1]:.2f}"


def demo_cell(suite: str, method: str) -> str:
    v = authors_demo_score(suite, method)
    return "-" if v is None else f"{v:.2f}"


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def best_keys(values: dict, lower: bool = False) -> set:
    """Keys of the highest (``lower``: lowest) finite value."""
    finite = {k: v for k, v in values.items() if v is not None and np.isfinite(v)}
    if not finite:
        return set()
    target = min(finite.values()) if lower else max(finite.values())
    return {k for k, v in finite.items() if v == target}


def profiles_in(df_or_cells) -> list[str]:
    """Profiles present, in the order of paper.PROFILES, unknown ones after (sorted)."""
    if isinstance(df_or_cells, pd.DataFrame) and "profile" in df_or_cells:
        found = set(df_or_cells["profile"].unique())
    else:
        found = set(df_or_cells.index.get_level_values("profile"))
    return [p for p in PROFILES if p in found] + sorted(found - set(PROFILES))


def profile_heading(profile: str) -> str:
    return f"### Profile `{profile}`" + (
        f": {PROFILE_LABELS[profile]}" if profile in PROFILE_LABELS else ""
    )


def score_table(
    cells: pd.DataFrame,
    suites: dict[str, str],
    methods: Sequence[str],
    labels: dict[str, str] | None = None,
) -> str:
    """Markdown: one row per method; per suite an "ours" and a "paper" column, an
    "authors' demo" column where the authors' repository stores a demo curve of one of
    the methods (paper.AUTHORS_DEMO), and a "behaviour batch" column beside ours where
    some method's behaviour batch return differs from its target policy's (relaxed or
    reused iterations). ``cells``: one profile's cell_stats, indexed (suite, method).
    Bold: our highest mean per column."""

    def get(suite, method):
        return cells.loc[(suite, method)] if (suite, method) in cells.index else None

    behaviour = {
        s: any(get(s, m) is not None and bool(get(s, m)["behaviour_differs"]) for m in methods)
        for s in suites
    }
    demo = {s: any(authors_demo_score(s, m) is not None for m in methods) for s in suites}
    header = ["Method"]
    for s, col in suites.items():
        header += [f"{col} (ours)"]
        header += [f"{col} behaviour batch"] if behaviour[s] else []
        header += [f"{col} (paper)"]
        header += [f"{col} (authors' demo)"] if demo[s] else []
    best = {s: best_keys({m: get(s, m)["mean"] for m in methods if get(s, m) is not None})
            for s in suites}  # fmt: skip
    rows = []
    for m in methods:
        row = [label(m, labels)]
        for s in suites:
            c = get(s, m)
            text = "-" if c is None else format_cell(c["mean"], c["se"], int(c["n_diverged"]))
            row.append(f"**{text}**" if m in best[s] else text)
            if behaviour[s]:
                if c is None:
                    row.append("-")
                else:
                    row.append(
                        format_cell(c["b_mean"], c["b_se"]) if c["behaviour_differs"] else "="
                    )
            row.append(paper_cell(s, m))
            if demo[s]:
                row.append(demo_cell(s, m))
        rows.append(row)
    return markdown_table(header, rows)


def score_note(extra: str = "") -> str:
    text = (
        "Ours: the target (current) policy's return, mean over seeds per change, then mean "
        f"{PM} standard error over changes; diverged runs are left out and counted. "
        '"behaviour batch": the same statistic of the batch actually sampled ("=" where it '
        "equals the target's). Bold: our best (highest) in each column. "
        f"Paper: {PAPER['source']}. Authors' demo: {AUTHORS_DEMO['source']} (not a "
        "mean over changes; benchmarks/results/authors-demo-curves/)."
    )
    return text + (" " + extra if extra else "")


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
    ``conv``: one profile's convergence_stats, indexed (suite, method). Bold: fastest."""
    header = ["Task"]
    for m in methods:
        lab = METHOD_LABELS.get(m, m)
        header += [f"{lab} iterations", f"{lab} s", f"{lab} s (paper)"]
    rows = []
    for s, col in suites.items():
        spi = summaries.get(s, {}).get("seconds_per_iteration_single_run")
        its = {m: conv.loc[(s, m)] if (s, m) in conv.index else None for m in methods}
        best = best_keys({m: c["iter_mean"] for m, c in its.items() if c is not None}, True)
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


def pretrain_text(sm: dict) -> str:
    """The pretraining length a summary records: "500", or per profile where they differ
    ("public-code 500, paper 200"); "-" where it records none."""
    n = sm.get("pretrain_iterations")
    if isinstance(n, int) and not isinstance(n, bool):
        return str(n)
    if not isinstance(n, dict) or not n:
        return "-"
    if len(set(n.values())) == 1:
        return str(next(iter(n.values())))
    return ", ".join(f"{p} {v}" for p, v in n.items())


def short_pretraining(sm: dict) -> dict[str, tuple[int, int]]:
    """{profile: (pretraining iterations run, the profile's own length)} where the run
    pretrained for fewer iterations than its profile states (the authors' scripts' for
    ``public-code`` and ``paper``)."""
    used, own = sm.get("pretrain_iterations"), sm.get("pretrain_iterations_own")
    if not isinstance(used, dict) or not isinstance(own, dict):
        return {}
    return {p: (n, own[p]) for p, n in used.items() if p in own and n < own[p]}


def _short_text(suite: str, short: dict[str, tuple[int, int]]) -> str:
    if len(set(short.values())) == 1:
        n, o = next(iter(short.values()))
        who = ", ".join(f"`{p}`" for p in short)
        return f"{suite} pretrained {n} iterations ({o} in {who})"
    return f"{suite} pretrained " + ", ".join(
        f"{n} iterations under `{p}` (its own: {o})" for p, (n, o) in short.items()
    )


def reduced_note(
    config: dict[str, tuple[int, int, int]],
    suites: Sequence[str],
    summaries: dict[str, dict] | None = None,
) -> str:
    """A note when the data are smaller than the paper's protocol (20 changes x 5 seeds,
    the paper's iteration counts where it states them, and each profile's pretraining
    length: a shorter pretraining moves Pretrained and Proposed, RESULTS 3); "" otherwise."""
    summaries = summaries or {}
    present = [s for s in suites if s in config]
    reduced = []
    short = {s: short_pretraining(summaries.get(s, {})) for s in present}
    for s in present:
        c, k, j = config[s]
        paper_j = PAPER["iterations"].get(s)
        if (
            c < PAPER["changes"]
            or k < PAPER["seeds"]
            or (paper_j is not None and j < paper_j)
            or short[s]
        ):
            reduced.append(s)
    if not reduced:
        return ""
    found = ", ".join(
        f"{s}: {config[s][0]} changes x {config[s][1]} seeds x {config[s][2]} iterations"
        for s in present
    )
    want = ", ".join(f"{s} {PAPER['iterations'][s]}" for s in present if s in PAPER["iterations"])
    pre = "; ".join(_short_text(s, short[s]) for s in present if short[s])
    return (
        f"> **Reduced configuration** ({found}"
        + (f"; {pre}" if pre else "")
        + f"). The paper uses {PAPER['changes']} changes x {PAPER['seeds']} seeds"
        + (f" and iterations {want}" if want else "")
        + "; our numbers are not directly comparable with the paper's."
    )


def _defining(methods: Sequence[str]) -> tuple[str, ...]:
    """The methods whose presence makes a table worth emitting: the reference-code
    variants for the variants table, the non-Table-I methods for RWR and the ablation."""
    refs = tuple(m for m in methods if m.endswith("-ref"))
    extra = tuple(m for m in methods if m not in MAIN_METHODS)
    return refs or extra or tuple(methods)


def has_any(present, suites, methods) -> bool:
    """Does ``present`` (a collection of (suite, method)) hold any defining method?"""
    return any((s, m) in present for s in suites for m in _defining(methods))


def _section(title: str, note: str, blocks: list[tuple[str, str]], reduced: str) -> str:
    parts = [f"## {title}", ""] + ([reduced, ""] if reduced else [])
    for profile, body in blocks:
        parts += [profile_heading(profile), "", body, ""]
    return "\n".join(parts + [note]).rstrip()


def score_sections(
    df: pd.DataFrame, cells: pd.DataFrame, summaries: dict[str, dict] | None = None
) -> dict[str, str]:
    """{key: markdown} for every score table (paper's Tables I, III, IV, V, the ablations,
    the variants) whose methods exist, one block per profile; ``summaries`` (by suite)
    name a pretraining shorter than the profile's in the reduced-configuration note."""
    config = stats.configuration(df)
    present = set(df["suite"].unique())
    out = {}
    for key, title, group, methods, labels, note in TABLES:
        suites = {
            s: c for s, c in GROUPS[group].items() if s not in OPTIONAL_SUITES or s in present
        }
        note = note.replace("{aliases}", ALIAS_NOTE)
        blocks = []
        for p in profiles_in(cells):
            pc = cells.xs(p, level="profile")
            if has_any(set(pc.index), suites, methods):
                extra = tuple(
                    m for m in OPTIONAL_ROWS.get(key, ()) if any((s, m) in pc.index for s in suites)
                )
                blocks.append((p, score_table(pc, suites, (*methods, *extra), labels)))
        if blocks:
            out[key] = _section(
                title, score_note(note), blocks, reduced_note(config, suites, summaries)
            )
    return out


def table2(df: pd.DataFrame, summaries: dict[str, dict], curves: dict) -> str | None:
    """Table II (time to convergence, navigation), one block per profile; None without data."""
    suites = GROUPS["navigation"]
    conv_all = stats.convergence_stats(
        {k: v for k, v in curves.items() if k[1] in suites and k[2] in MAIN_METHODS}
    )
    if not len(conv_all):
        return None
    blocks = [
        (p, convergence_table(conv_all.xs(p, level=0), summaries, suites))
        for p in profiles_in(pd.DataFrame({"profile": conv_all.index.get_level_values(0)}))
    ]
    lat = []
    config = stats.configuration(df)
    for s in suites:
        sm = summaries.get(s, {})
        spi = sm.get("seconds_per_iteration_single_run")
        if s in config and spi is not None:
            lat.append(
                f"{s} {spi * 1e3:.3g} ms/iteration on {sm.get('device_kind', '?')} "
                f"({sm.get('platform', '?')})"
            )
    note = (
        "Convergence (paper, footnote 3): on each change's seed-mean curve r[n], the first "
        "iteration n >= 10 with r[n] - r[n-10] < 1e-2 (J, the number of iterations, if never); "
        f"mean {PM} s.e. over changes. Seconds are iterations x the single-run latency "
        "measured on that machine (one jitted run, not the batched sweep): "
        + ("; ".join(lat) if lat else "no latency recorded")
        + ". The latency is measured once per suite, so seconds rank as iterations do. "
        '"(k/n never)": k of n changes never met the criterion and count as J. '
        f"Bold: our fastest per row. Paper seconds: {PAPER['convergence_hardware']}, "
        "not comparable hardware."
    )
    return _section(
        "Table II: time to convergence, 2-D navigation",
        note,
        blocks,
        reduced_note(config, suites, summaries),
    )


def final_table(df: pd.DataFrame, suites: dict[str, str], last: int = 10) -> str | None:
    """Not in the paper: the mean return of the LAST ``last`` iterations (where each
    method ends up), every base method present, mean +- s.e. over changes, per profile."""
    present = set(df["suite"].unique())  # once: a set of every row's name costs seconds
    suites = {s: c for s, c in suites.items() if s in present}
    if not suites:
        return None
    j = df.groupby("suite")["iteration"].transform("max")
    tail = df[(df["iteration"] > j - last) & ~df["method"].str.contains(LR_TAG, regex=False)]
    cells = stats.cell_stats(tail)
    blocks = []
    for p in profiles_in(cells):
        pc = cells.xs(p, level="profile")
        found = {m for s, m in pc.index if s in suites}
        methods = [m for m in METHOD_LABELS if m in found] + sorted(found - set(METHOD_LABELS))
        best = {s: best_keys({m: pc.loc[(s, m)]["mean"] for m in methods if (s, m) in pc.index})
                for s in suites}  # fmt: skip
        rows = []
        for m in methods:
            row = [label(m)]
            for s in suites:
                if (s, m) not in pc.index:
                    row.append("-")
                    continue
                c = pc.loc[(s, m)]
                text = format_cell(c["mean"], c["se"], int(c["n_diverged"]))
                row.append(f"**{text}**" if m in best[s] else text)
            rows.append(row)
        blocks.append((p, markdown_table(["Method", *suites.values()], rows)))
    note = (
        "Mean over seeds per change of the last iterations' target-policy return, then mean "
        f"{PM} s.e. over changes; shows where each method ends up, which the paper's "
        "all-iteration average mixes with how fast it gets there."
    )
    title = ", ".join(suites.values())
    return _section(
        f"Final performance (not in the paper): mean return of the last {last} iterations, {title}",
        note,
        blocks,
        "",
    )


def runs_table(config: dict, summaries: dict[str, dict]) -> str:
    rows = []
    for s, (c, k, j) in config.items():
        sm = summaries.get(s, {})

        def num(key, fmt, sm=sm):
            v = sm.get(key)
            return "-" if v is None else format(v, fmt)

        spi = sm.get("seconds_per_iteration_single_run")
        rows.append([
            s, f"{c} x {k} x {j}", num("runs", "d"), num("diverged_runs", "d"),
            num("wall_seconds_all_sessions" if "wall_seconds_all_sessions" in sm
                else "wall_seconds", ".1f"), num("env_steps_per_second", ".3g"),
            "-" if spi is None else f"{spi * 1e3:.3g}",
            pretrain_text(sm),
            f"{sm.get('device_kind', '-')} ({sm.get('platform', '-')})",
        ])  # fmt: skip
    header = ["Suite", "changes x seeds x iterations", "runs", "diverged", "wall s (all sessions)",
              "env-steps/s", "ms/iteration (single run)", "pretraining iterations",
              "device"]  # fmt: skip
    return markdown_table(header, rows)


def header(root, df: pd.DataFrame, summaries: dict[str, dict]) -> str:
    from irljax import __version__ as version

    now = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    devices = sorted(
        {f"{sm.get('device_kind', '?')} ({sm.get('platform', '?')})" for sm in summaries.values()}
    )
    profiles = ", ".join(f"`{p}`" for p in profiles_in(df))
    return "\n".join([
        "# irljax results",
        "",
        f"Generated {now} from `{pathlib.Path(root).resolve()}` by irljax {version}.",
        f"Device: {', '.join(devices) if devices else 'unknown (no summary.json)'}.",
        *software_lines(summaries),
        f"Profiles: {profiles} (SPEC section 8; files without a profile column are read "
        "as `modern`).",
        *overrides_lines(summaries),
        *pretraining_lines(summaries),
        "",
        runs_table(stats.configuration(df), summaries),
    ])  # fmt: skip


def sources_lines(merged) -> str:
    """Where each suite's methods came from, for a report merged from several folders
    (``merged``: :class:`irljax.report.load.Merged`), with each folder's overrides: a
    row built from two sweeps must say so, and under which settings each ran."""
    lines = ["**Merged from** (`--also`):"]
    for i, folder in enumerate(merged.folders):
        mine = [k for k, j in merged.source.items() if j == i]
        for suite in sorted({k[0] for k in mine}):
            methods = sorted({m for s, _, m in mine if s == suite})
            ov = merged.overrides.get((i, suite))
            text = "unknown (no manifest.json)" if ov is None else overrides_text(ov) or "none"
            lines.append(f"- {suite}: {', '.join(methods)} from `{folder}`; overrides {text}")
    return "\n".join(lines)


def merge_summaries(df: pd.DataFrame, per_folder: list[dict]) -> dict[str, dict]:
    """One summary per suite for a merged report (``per_folder``: each folder's
    :func:`irljax.report.load.load_summaries`, the root first): a suite several folders
    hold counts the runs and diverged runs of the merged table, adds the folders' wall
    seconds, lists their devices and sessions; its rates are the first folder's, its
    pretraining length the first folder's that pretrained."""
    out: dict[str, dict] = {}
    for suite in sorted(set(df["suite"].unique())):
        held = [sm[suite] for sm in per_folder if suite in sm]
        if not held:
            continue
        sm = dict(held[0])
        if len(held) > 1:
            runs = df[df["suite"] == suite].drop_duplicates(["profile", "method", "change", "seed"])
            sm["runs"] = len(runs)
            sm["diverged_runs"] = int(runs["diverged_run"].sum())
            walls = [h.get("wall_seconds_all_sessions", h.get("wall_seconds")) for h in held]
            sm.pop("wall_seconds_all_sessions", None)
            sm["wall_seconds"] = sum(walls) if None not in walls else None
            for k in ("device_kind", "platform"):
                sm[k] = ", ".join(dict.fromkeys(str(h.get(k, "?")) for h in held))
            sm["sessions"] = [x for h in held for x in h.get("sessions", [])]
            # the pretraining length of the first folder that pretrained (a root of Random
            # alone pretrained nothing; its merged Pretrained rows did)
            for k in ("pretrain_iterations", "pretrain_iterations_own"):
                sm[k] = next((h[k] for h in held if h.get(k)), sm.get(k))
        out[suite] = sm
    return out


def overrides_text(ov: dict) -> str:
    """``--set`` / ``--env-set`` numbers as markdown: "`k=v`, ..." ("" for none)."""
    return ", ".join(
        f"`{k}={v:g}`" if isinstance(v, int | float) else f"`{k}={v}`"
        for k, v in sorted(ov.items())
    )


def iteration_span(its) -> str:
    """``"3"`` or ``"3-7"``: the first to the last of the iterations ``its`` (the first
    non-finite pretraining returns of :func:`irljax.plan.pretrain_nonfinite`'s list)."""
    lo, hi = min(its), max(its)
    return f"{lo}" + (f"-{hi}" if hi != lo else "")


def pretraining_lines(summaries: dict[str, dict]) -> list[str]:
    """One line per suite whose pretraining diverged (``summary.json``'s
    ``pretrain_nonfinite``; older summaries: the count alone): its "diverged" runs are
    the pretrained policies' failure, not the adaptation methods'."""
    out = []
    for suite, sm in sorted(summaries.items()):
        bad = sm.get("pretrain_nonfinite")
        n = len(bad) if isinstance(bad, list) else int(sm.get("pretrain_nonfinite_policies") or 0)
        if not n:
            continue
        where = ""
        if isinstance(bad, list):
            by_prof: dict[str, list[int]] = {}
            for b in bad:
                by_prof.setdefault(str(b.get("profile")), []).append(
                    int(b.get("first_nonfinite_iteration", -1))
                )
            where = (
                " ("
                + "; ".join(
                    f"`{p}`: {len(its)}, first non-finite return at iteration {iteration_span(its)}"
                    for p, its in by_prof.items()
                )
                + ")"
            )
        out += [
            "",
            f"**Pretraining diverged** ({suite}): {n} pretrained "
            f"polic{'y is' if n == 1 else 'ies are'} not finite{where}; every run that starts "
            "from one counts as diverged.",
        ]
    return out


def software_text(sw: dict) -> str:
    """``{"python": "3.11.9", "jax": "0.10.2", ...}`` as "python 3.11.9, jax 0.10.2, ..."
    (packages not installed left out)."""
    return ", ".join(f"{k} {v}" for k, v in sw.items() if v != "absent")


def software_lines(summaries: dict[str, dict]) -> list[str]:
    """The package versions and CPU the runs were computed with (each session's in
    ``summary.json``; sessions from before they were recorded have none): one line when
    every recorded session ran the same, else one listing each set with the suites that
    ran under it, since float rounding can differ between them (RESULTS 3); either says
    how many sessions recorded nothing (e.g. a folder merged by ``--also``)."""
    seen: dict[str, set[str]] = {}
    unknown: set[str] = set()
    n_unknown = 0
    for suite, sm in sorted(summaries.items()):
        for sess in sm.get("sessions") or []:
            if sess.get("software"):
                seen.setdefault(software_text(sess["software"]), set()).add(suite)
            else:
                n_unknown += 1
                unknown.add(suite)
    if not seen:
        return []
    rest = (
        f" ({n_unknown} session{'s' if n_unknown > 1 else ''} of {', '.join(sorted(unknown))} "
        "recorded none)"
        if n_unknown
        else ""
    )
    if len(seen) == 1:
        return [f"Software: {next(iter(seen))}{rest}."]
    return [
        "**Software differs between sessions** (float rounding may differ): "
        + "; ".join(f"{t} ({', '.join(sorted(suites))})" for t, suites in seen.items())
        + f"{rest}."
    ]


def overrides_lines(summaries: dict[str, dict]) -> list[str]:
    """One line per suite run with user overrides (``--set`` / ``--env-set``): its numbers
    are not the profiles' alone, and the tables below must not read as if they were."""
    out = []
    for suite, sm in sorted(summaries.items()):
        ov = sm.get("overrides") or {}
        if ov:
            out += [
                "",
                f"**Overrides** ({suite}, `--set` / `--env-set`): {overrides_text(ov)}; these runs are "
                "not the profiles' own.",
            ]
    return out
