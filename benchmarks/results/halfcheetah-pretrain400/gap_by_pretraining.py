"""Proposed - Pretrained per change under 400 against 80 pretraining iterations (the same
6 changes: this folder's run and the first 6 of halfcheetah-adapt100's), and the paired
difference of the two gaps, over iterations 0-29, 0-99 and 90-99 (RESULTS 3.1, session 28).
Scores as `benchmarks/paired.py` makes them (irljax.report: per change, seed-mean score
over the window, diverged runs left out).

    python benchmarks/results/halfcheetah-pretrain400/gap_by_pretraining.py   (project root)
"""

import pathlib

from irljax.report import stats
from irljax.report.load import load_merged

ms = stats.mean_se_text
D = pathlib.Path("benchmarks/results")
P400, P80 = D / "halfcheetah-pretrain400/halfcheetah", D / "halfcheetah-adapt100/halfcheetah"


def main() -> None:
    df = load_merged(P400, [(P80, "p80")], same_runs=False)
    print("| iterations | gap, 400 pretraining | gap, 80 (the same changes) | 400 - 80 | n |")
    print("|---|---|---|---|---|")
    for lo, hi in ((0, 30), (0, 100), (90, 100)):
        s = stats.window_scores(df, lo, hi)
        a = (s["proposed"] - s["pretrained"]).dropna()  # the 400 run's 6 changes
        b = (s["proposed@p80"] - s["pretrained@p80"]).loc[a.index]
        print(f"| {lo}-{hi - 1} | {ms(a)} | {ms(b)} | {ms(a - b)} | {len(a)} |")


if __name__ == "__main__":
    main()
