"""The host-side part of a paper-scale navigation bench that does not depend on the
device (issue 13): writing the three suites' run tables (``store.write_tidy``:
runs.csv, runs.parquet) and the report (``irljax.report.write_report``: tables.md and
Figs. 5, 7, 8), on run tables of the paper's size (1700 runs per suite x 100 / 500 / 100
iterations per profile) with synthetic values, so that it runs in seconds on a CPU.

    python benchmarks/host_overhead.py SRC OUT [--profiles public-code] [--repeats 3] [--json F]
        [--figure-processes N]

SRC: a bench results root whose nav-I / nav-II / nav-III hold ``summary.json`` and
``manifest.json`` (e.g. benchmarks/results/speed/h200-2026-12-21/one-cold, the H200
pass's; for --profiles paper,public-code,corrected,modern its four-cold folder), copied
beside the synthetic tables so the report reads them as a sweep's.
OUT: a scratch folder (replaced). Prints (and with --json writes) seconds per phase,
the median over the repeats. ``--figure-processes N``: the report's figures drawn in N
worker processes beside its tables, as ``irljax bench`` at the paper's scale does
(:mod:`irljax.figure_workers`; started before the writes, as bench starts them before its
suites; default 0, in this process).
"""

from __future__ import annotations

import argparse
import json
import pathlib
import shutil
import statistics
import sys
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from irljax import store  # noqa: E402
from irljax.plan import plan_suite  # noqa: E402
from irljax.suites import get_suite  # noqa: E402

ITERATIONS = {"nav-I": 100, "nav-II": 500, "nav-III": 100}


def synthetic(plan, iterations: int, rng) -> dict[str, np.ndarray]:
    """Per-run, per-iteration arrays shaped as a sweep gathers them (learning curves
    with noise; every value finite)."""
    runs = plan.index["method"].size
    t = np.arange(iterations)
    base = -40 + 20 * (1 - np.exp(-t / 20.0))
    ret = base[None] + rng.normal(0, 3, (runs, iterations)) + rng.normal(0, 5, (runs, 1))
    return {
        "avg_return": ret.astype(np.float32),
        "behaviour_return": (ret + rng.normal(0, 1, ret.shape)).astype(np.float32),
        "behaviour": rng.integers(0, 2, ret.shape).astype(np.int8),
        "finite": np.ones(ret.shape, bool),
        "grad_norm": rng.gamma(2, 1, ret.shape).astype(np.float32),
        "ess": rng.uniform(1, 20, ret.shape).astype(np.float32),
    }


def once(
    src: pathlib.Path, out: pathlib.Path, profiles: tuple[str, ...], figure_processes: int = 0
) -> dict[str, float]:
    from irljax.figure_workers import Drawers

    with Drawers(figure_processes) as drawers:
        return _once(src, out, profiles, drawers)


def _once(src, out, profiles, drawers) -> dict[str, float]:
    from irljax.report import write_report

    shutil.rmtree(out, ignore_errors=True)
    times, rng = {}, np.random.default_rng(0)
    for name, iters in ITERATIONS.items():
        suite = get_suite(name, profiles=profiles, iterations=iters, pretrain_iterations=iters)
        (out / name).mkdir(parents=True)
        for f in ("summary.json", "manifest.json"):
            shutil.copy(src / name / f, out / name / f)
        plan = plan_suite(suite, out / name, None, None, None, None, None)
        gathered = synthetic(plan, iters, rng)
        t0 = time.perf_counter()
        store.write_tidy(out / name / "runs.csv", plan, gathered)
        times[f"write {name} ({plan.index['method'].size} runs x {iters})"] = (
            time.perf_counter() - t0
        )
    t0 = time.perf_counter()
    write_report(out, drawers=drawers)
    times["report"] = time.perf_counter() - t0
    times["total"] = sum(times.values())
    return times


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("src", type=pathlib.Path)
    ap.add_argument("out", type=pathlib.Path)
    ap.add_argument(
        "--profiles", default="public-code", help="comma-separated (default public-code)"
    )
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--json", type=pathlib.Path)
    ap.add_argument("--figure-processes", type=int, default=0)
    a = ap.parse_args()
    if a.figure_processes < 0:
        ap.error("--figure-processes must be >= 0")
    for name in ITERATIONS:
        for f in ("summary.json", "manifest.json"):
            if not (a.src / name / f).is_file():
                ap.error(f"{a.src / name / f} is missing (SRC must be a bench results root)")
    if a.repeats < 1:
        ap.error("--repeats must be at least 1")
    profiles = tuple(p for p in a.profiles.split(",") if p)
    runs = [once(a.src, a.out, profiles, a.figure_processes) for _ in range(a.repeats)]
    med = {k: round(statistics.median(r[k] for r in runs), 2) for k in runs[0]}
    rec = {
        "seconds_median": med,
        "profiles": list(profiles),
        "repeats": a.repeats,
        "figure_processes": a.figure_processes,
        "all": runs,
    }
    print(json.dumps(med, indent=1))
    if a.json:
        a.json.write_text(json.dumps(rec, indent=1) + "\n")


if __name__ == "__main__":
    main()
