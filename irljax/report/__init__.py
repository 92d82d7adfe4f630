"""Tables and figures from sweep results, in the format of the paper's Section IV.

Input: a results root holding one folder per suite, ``<root>/<suite>/runs.parquet`` or
``runs.csv`` (tidy, one row per suite x profile x method x change x seed x iteration,
written by :mod:`irljax.sweep`) and ``<root>/<suite>/summary.json``. Output
(:func:`write_report`): ``tables.md`` and the PNG figures fig5-fig10 (+ fig_variants).

The package, one job per module:

- :mod:`~irljax.report.paper`: the paper's numbers (Tables I-V) and the method names;
- :mod:`~irljax.report.load`: reading runs and summaries, old schemas included;
- :mod:`~irljax.report.stats`: mean +- s.e. as the paper, bootstrap CIs, paired
  differences, IQM and probability of improvement (Agarwal et al. 2021);
- :mod:`~irljax.report.tables`: the paper's tables per profile, markdown;
- :mod:`~irljax.report.compare`: ordering, step-size control and IQM tables;
- :mod:`~irljax.report.figures`: the learning-curve figures.

Command line: ``python -m irljax.report ROOT [--out DIR]``.
"""

from __future__ import annotations

import argparse
import os
import pathlib
from collections.abc import Sequence

from irljax.cli_options import ALSO_HELP
from irljax.report import compare, figures, load, paper, stats, tables
from irljax.report.load import (
    ResultsError,
    load_merged,
    load_results,
    load_summaries,
    parse_also,
)
from irljax.report.paper import GROUPS, PAPER, PROFILES
from irljax.report.render_pages import report_links
from irljax.report.stats import (
    bootstrap_ci,
    cell_stats,
    iqm,
    mean_se,
    probability_of_improvement,
    run_scores,
    seed_mean_curves,
)

__all__ = [
    "GROUPS",
    "PAPER",
    "PROFILES",
    "ResultsError",
    "bootstrap_ci",
    "build_tables",
    "cell_stats",
    "compare",
    "figures",
    "iqm",
    "load",
    "load_results",
    "load_summaries",
    "main",
    "mean_se",
    "paper",
    "probability_of_improvement",
    "run_scores",
    "seed_mean_curves",
    "stats",
    "tables",
    "write_report",
]


def build_tables(df, summaries: dict[str, dict] | None = None, curves=None) -> dict[str, str]:
    """{key: markdown section} for every table whose suites/methods exist in ``df``, in the
    paper's order (Table II right after Table I), then the comparisons."""
    summaries = summaries or {}
    df = stats.tidy(df)
    runs = stats.run_scores(df)  # once: each table below would recompute it
    changes = stats.change_scores(df, runs)
    cells = stats.cell_stats(df, runs)
    curves = stats.seed_mean_curves(df) if curves is None else curves
    out = tables.score_sections(df, cells, summaries)
    t2 = tables.table2(df, summaries, curves) if "table1" in out else None
    if t2:
        out = {"table1": out.pop("table1"), "table2": t2, **out}
    extra = {
        "ordering": compare.ordering_section(df, cells, changes),
        "step_size": compare.step_size_section(df, cells, summaries, changes),
        "rliable": compare.rliable_section(df, cells, runs=runs),
    }
    out.update({k: v for k, v in extra.items() if v})
    for group, suites in GROUPS.items():
        final = tables.final_table(df, suites)
        if final:
            out[f"final_{group}"] = final
    return out


def _atomic_write_text(path: pathlib.Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def write_report(
    root: str | os.PathLike,
    out: str | os.PathLike | None = None,
    also: Sequence[tuple[pathlib.Path, str | None]] = (),
    timings: dict[str, float] | None = None,
    drawers=None,
) -> dict[str, pathlib.Path]:
    """Write ``tables.md`` and the figures (PNG) for the results under ``root`` into
    ``out`` (default ``root``). Returns {"tables": path, "fig5": path, ...}; figures and
    tables whose data are absent are skipped. Nothing is written into the runs folders
    unless ``out`` is one of them.

    ``also``: (folder, tag or None) pairs, other sweeps of the same suites and changes
    merged in (:func:`irljax.report.load.load_merged`: e.g. a method run on its own);
    the report's header lists which folder each method came from and its overrides.
    A suite several folders hold counts the runs of all (``runs``, ``diverged``), adds
    their wall seconds and lists their devices; its rates are the first folder's.

    ``timings`` (a dict), if given, gets the wall seconds of ``report load`` (reading
    the runs and summaries), ``report tables`` (the statistics and tables.md) and
    ``report figures`` (drawing them, or with ``drawers`` waiting for them after the
    tables).

    ``drawers`` (:class:`irljax.figure_workers.Drawers`): draw the figures in its worker
    processes while this one builds the tables (the same files)."""
    import time

    timings = {} if timings is None else timings
    t0 = time.time()
    root = pathlib.Path(root)
    df, merged = load_merged(root, also, with_sources=True)
    summaries = load_summaries(root)
    if also:
        summaries = tables.merge_summaries(df, [summaries, *(load_summaries(f) for f, _ in also)])
    out_dir = pathlib.Path(out) if out is not None else root
    if out_dir.exists() and not out_dir.is_dir():
        raise NotADirectoryError(f"report output {out_dir} is a file, not a folder")
    out_dir.mkdir(parents=True, exist_ok=True)
    t1 = time.time()
    curves = stats.seed_mean_curves(df)
    figures_done = figures.start_figures(curves, summaries, out_dir, drawers)
    sections = build_tables(df, summaries, curves)
    t2 = time.time()
    paths = figures_done()
    t3 = time.time()

    known = {s for g in GROUPS.values() for s in g}
    other = sorted(set(df["suite"].unique()) - known)
    body = [tables.header(root, df, summaries), ""]
    if also:
        body += [tables.sources_lines(merged), ""]
    if other:
        body += [f"Suites not in any paper table (ignored here): {', '.join(other)}.", ""]
    body += [t + "\n" for t in sections.values()]
    body += report_links(root, out_dir)  # `irljax render` output, where present
    if paths:
        body.append("## Figures\n")
        body += [f"![{n}]({p.name})" for n, p in paths.items()]
    tpath = out_dir / "tables.md"
    _atomic_write_text(tpath, "\n".join(body).rstrip() + "\n")
    timings["report load"] = t1 - t0
    timings["report tables"] = t2 - t1 + time.time() - t3
    timings["report figures"] = t3 - t2
    return {"tables": tpath, **paths}


def main(argv: Sequence[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description="Tables and figures from irljax sweep results.")
    ap.add_argument("root", help="results root (holds <suite>/runs.csv or runs.parquet)")
    ap.add_argument("--out", default=None, help="output folder (default: the root)")
    ap.add_argument("--also", action="append", default=[], metavar="DIR[@TAG]", help=ALSO_HELP)
    args = ap.parse_args(argv)
    try:
        also = [parse_also(a, need_tag=False) for a in args.also]
        paths = write_report(args.root, args.out, also)
    except (OSError, ValueError) as e:
        ap.exit(2, f"irljax report: error: {e}\n")
    for name, p in paths.items():
        print(f"{name}: {p}")
