"""Per-change diagnostics of a suite folder: each change's seed-mean score per profile and
method and the within-run spread of the last iterations (0 = stuck, deterministic).
Reads runs.parquet when present, else runs.csv (old files without a profile column are
read as profile "modern").

    python benchmarks/per_change.py RESULTS/nav-II --methods pretrained,random --last 10
    python benchmarks/per_change.py RESULTS/nav-I --profiles paper,public-code
    python benchmarks/per_change.py RESULTS/reacher-III --methods pretrained,proposed \
        --collapse 50

``--collapse DROP`` also lists every one-update collapse: a run whose return falls by
more than DROP from one iteration to the next (iteration, the fall, the gradient norm of
that update where the run table has one), and per profile and method the number of
changes with at least one.
"""

from __future__ import annotations

import argparse
import pathlib

import pandas as pd

from irljax.report.load import load_results

RUN = ["profile", "method", "change", "seed"]


def collapses(df: pd.DataFrame, drop: float) -> pd.DataFrame:
    """Rows of ``df`` (a tidy run table) where a run's return fell by more than ``drop``
    from the previous iteration, with that fall in column ``fall``."""
    df = df.sort_values([*RUN, "iteration"])
    fall = df.groupby(RUN)["avg_return"].diff()
    return df.assign(fall=fall)[fall < -drop]


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("suite_dir")
    ap.add_argument("--methods", default="pretrained,random")
    ap.add_argument("--profiles", default=None, help="comma-separated (default: all found)")
    ap.add_argument("--last", type=int, default=10)
    ap.add_argument("--collapse", type=float, default=None, metavar="DROP")
    a = ap.parse_args(argv)
    try:
        df = load_results(pathlib.Path(a.suite_dir))
    except (OSError, ValueError) as e:
        ap.exit(2, f"per_change: error: {e}\n")
    methods = a.methods.split(",")
    df = df[df["method"].isin(methods)]
    if a.profiles:
        df = df[df["profile"].isin(a.profiles.split(","))]
    if df.empty:
        ap.exit(2, f"per_change: no rows for methods {methods} in {a.suite_dir}\n")
    keys = ["profile", "method"]
    score = df.groupby([*keys, "change"])["avg_return"].mean().unstack()
    print("seed-mean score over all iterations, per change:")
    print(score.round(1).to_string())
    tail = df[df["iteration"] > df["iteration"].max() - a.last]
    spread = (
        tail.groupby([*keys, "change", "seed"])["avg_return"]
        .std()
        .groupby([*keys, "change"])
        .mean()
    )
    spread = spread.unstack()
    print(f"\nmean within-run std of the last {a.last} iterations' returns:")
    print(spread.round(2).to_string())
    zero = {"/".join(k): int((spread.loc[k] == 0).sum()) for k in spread.index}
    print("\nchanges with zero spread:", zero)
    if a.collapse is not None:
        c = collapses(df, a.collapse)
        cols = [*RUN, "iteration", "fall", *(["grad_norm"] if "grad_norm" in c else [])]
        print(f"\none-update collapses (a fall of more than {a.collapse:g}):")
        print(c[cols].round(2).to_string(index=False) if len(c) else "none")
        per = c.groupby(keys)["change"].nunique()
        print("changes with a collapse:", {"/".join(k): int(v) for k, v in per.items()})


if __name__ == "__main__":
    main()
