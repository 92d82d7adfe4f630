"""Proposed - Pretrained per change under 400 against 80 pretraining iterations (the same
6 changes: this folder's run and the first 6 of halfcheetah-adapt100's), and the paired
difference of the two gaps, over iterations 0-29, 0-99 and 90-99 (RESULTS 3.1, session 28).

    python benchmarks/results/halfcheetah-pretrain400/gap_by_pretraining.py   (project root)
"""

import numpy as np
import pandas as pd

D = "benchmarks/results"
RUNS = {400: f"{D}/halfcheetah-pretrain400/halfcheetah/runs.csv.gz",
        80: f"{D}/halfcheetah-adapt100/halfcheetah/runs.csv.gz"}  # fmt: skip


def gap(path: str, lo: int, hi: int) -> pd.Series:
    d = pd.read_csv(path)
    d = d[(d.iteration >= lo) & (d.iteration < hi)]
    s = d.groupby(["method", "change"]).avg_return.mean().unstack(0)
    return s["proposed"] - s["pretrained"]


def ms(x: pd.Series) -> str:
    return f"{x.mean():+.2f} +- {x.std(ddof=1) / np.sqrt(len(x)):.2f}"


def main() -> None:
    print("| iterations | gap, 400 pretraining | gap, 80 (the same changes) | 400 - 80 | n |")
    print("|---|---|---|---|---|")
    for lo, hi in ((0, 30), (0, 100), (90, 100)):
        a = gap(RUNS[400], lo, hi)
        b = gap(RUNS[80], lo, hi).loc[a.index]
        print(f"| {lo}-{hi - 1} | {ms(a)} | {ms(b)} | {ms(a - b)} | {len(a)} |")


if __name__ == "__main__":
    main()
