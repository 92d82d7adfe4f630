"""Per-change diagnostics of a suite folder: each change's seed-mean score per method and,
for one method, the within-run spread of its last iterations (0 = stuck, deterministic).

    python benchmarks/per_change.py RESULTS/nav-II --methods pretrained,random --last 10
"""

from __future__ import annotations

import argparse
import pathlib

import pandas as pd


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("suite_dir")
    ap.add_argument("--methods", default="pretrained,random")
    ap.add_argument("--last", type=int, default=10)
    a = ap.parse_args()
    df = pd.read_csv(pathlib.Path(a.suite_dir) / "runs.csv")
    methods = a.methods.split(",")
    df = df[df["method"].isin(methods)]
    score = df.groupby(["method", "change"])["avg_return"].mean().unstack()
    print("seed-mean score over all iterations, per change:")
    print(score.round(1).to_string())
    tail = df[df["iteration"] > df["iteration"].max() - a.last]
    spread = (
        tail.groupby(["method", "change", "seed"])["avg_return"]
        .std()
        .groupby(["method", "change"])
        .mean()
    )
    spread = spread.unstack()
    print(f"\nmean within-run std of the last {a.last} iterations' returns:")
    print(spread.round(2).to_string())
    print("\nchanges with zero spread:", {m: int((spread.loc[m] == 0).sum()) for m in spread.index})


if __name__ == "__main__":
    main()
