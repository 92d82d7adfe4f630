"""Where a gradient-norm bound first acts: a run with ``--set max_grad_norm=C`` (folder
BOUNDED) against the same run without it (folder FREE: the same suite, changes, seeds,
pretraining), run by run.

    python benchmarks/grad_bound_reach.py BOUNDED FREE --bound C [--methods a,b] [--tol T]

If the bound is the only factor between the two folders, a run changes exactly one
iteration after its first update whose gradient norm exceeds C (the update at
iteration n makes the policy scored at n + 1), and a run with no such update is the
same at every iteration (to the run table's rounding, ``--tol``). Prints, per run, the
first clipped update and the first differing iteration, then per method the runs
identical, the runs that change where they should, and the runs that break the rule
(exit status 1 when any does), with each method's mean over its last 10 iterations in
both folders.
"""

from __future__ import annotations

import argparse
import pathlib
import sys

import pandas as pd

from irljax.report.load import load_results
from irljax.report.stats import RUN_KEYS

RUN = list(RUN_KEYS)


def reach(bounded: pd.DataFrame, free: pd.DataFrame, bound: float, tol: float) -> pd.DataFrame:
    """One row per run of both tables: ``first_clip`` (first iteration whose update has a
    gradient norm above ``bound``, NA if none), ``first_diff`` (first iteration whose
    return differs by more than ``tol``, NA if none) and ``ok`` (first_diff is
    first_clip + 1, or both are NA)."""
    m = bounded.merge(free, on=[*RUN, "iteration"], suffixes=("", "_free"))
    if m.empty:
        raise ValueError("the two folders share no run (suite, profile, method, change, seed)")
    first_clip = m[m["grad_norm"] > bound].groupby(RUN)["iteration"].min()
    diff = (m["avg_return"] - m["avg_return_free"]).abs() > tol
    first_diff = m[diff].groupby(RUN)["iteration"].min()
    out = pd.DataFrame(index=m.groupby(RUN).size().index)
    out["first_clip"] = first_clip.reindex(out.index).astype("Int64")
    out["first_diff"] = first_diff.reindex(out.index).astype("Int64")
    both_na = out["first_clip"].isna() & out["first_diff"].isna()
    follows = (out["first_diff"] == out["first_clip"] + 1).fillna(False)
    out["ok"] = both_na | follows
    return out.reset_index()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("bounded")
    ap.add_argument("free")
    ap.add_argument("--bound", type=float, required=True, help="the run's max_grad_norm")
    ap.add_argument("--methods", default=None, help="comma-separated (default: all shared)")
    ap.add_argument("--tol", type=float, default=1e-3, help="returns equal within this")
    ap.add_argument("--last", type=int, default=10)
    a = ap.parse_args(argv)
    if not a.bound > 0:
        ap.exit(2, f"grad_bound_reach: error: --bound must be > 0, got {a.bound}\n")
    try:
        b, f = load_results(pathlib.Path(a.bounded)), load_results(pathlib.Path(a.free))
    except (OSError, ValueError) as e:
        ap.exit(2, f"grad_bound_reach: error: {e}\n")
    if a.methods:
        keep = a.methods.split(",")
        b, f = b[b["method"].isin(keep)], f[f["method"].isin(keep)]
    try:
        r = reach(b, f, a.bound, a.tol)
    except ValueError as e:
        ap.exit(2, f"grad_bound_reach: error: {e}\n")
    print(r.to_string(index=False))
    last = {}
    for name, df in (("bounded", b), ("free", f)):
        tail = df[df["iteration"] > df["iteration"].max() - a.last]
        last[name] = tail.groupby(["profile", "method", "change"])["avg_return"].mean()
    above = {
        name: (df["grad_norm"] > a.bound).groupby([df["profile"], df["method"]]).sum()
        for name, df in (("bounded", b), ("free", f))
    }
    print(
        f"\nper method (updates with a gradient norm above {a.bound:g} in each folder; "
        f"the mean over changes and the worst change of the last {a.last} iterations' "
        "mean return):"
    )
    for (p, meth), grp in r.groupby(["profile", "method"]):
        same = int(grp["first_clip"].isna().sum())
        lb, lf = last["bounded"].loc[(p, meth)], last["free"].loc[(p, meth)]
        print(
            f"  {p}/{meth}: {len(grp)} runs, {same} never clipped, "
            f"{int(grp['ok'].sum())} follow the rule, {int((~grp['ok']).sum())} break it; "
            f"updates above the bound: bounded {int(above['bounded'].loc[(p, meth)])}, "
            f"free {int(above['free'].loc[(p, meth)])}; last {a.last}: bounded "
            f"{lb.mean():.2f} (worst {lb.min():.2f}), free {lf.mean():.2f} (worst {lf.min():.2f})"
        )
    return 0 if bool(r["ok"].all()) else 1


if __name__ == "__main__":
    sys.exit(main())
