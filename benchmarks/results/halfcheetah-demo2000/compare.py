"""The authors' HalfCheetah demo trial (v_goal 1.0 -> 0.4, one seed) three ways, over the
adaptation windows 0-29, 0-99 and 90-99 (RESULTS 3.1, session 29): our port pretrained
2000 iterations (this folder's run, change 0), the same change and keys pretrained 80
(change 0 of ../demo-change/halfcheetah) and the mean over that run's 10 pretrainings,
and the authors' stored demo curves (../authors-demo-curves/curves.csv.gz, their first
N iterations). Scores as `benchmarks/paired.py` makes them (irljax.report).

    python benchmarks/results/halfcheetah-demo2000/compare.py > benchmarks/results/halfcheetah-demo2000/compare.md
"""

import pathlib

import pandas as pd

from irljax.report import stats
from irljax.report.load import load_merged

ms = stats.mean_se_text
D = pathlib.Path("benchmarks/results")
P2000, P80 = D / "halfcheetah-demo2000/halfcheetah", D / "demo-change/halfcheetah"
DEMO = D / "authors-demo-curves/curves.csv.gz"
WINDOWS = ((0, 30), (0, 100), (90, 100))


def one(s: pd.DataFrame, col: str | None, minus: str | None = None) -> str:
    """Change 0's score of ``col`` (minus ``minus``'s), or "-" where that run is absent."""
    if col is None or col not in s or (minus is not None and minus not in s):
        return "-"
    return f"{s.loc[0, col] - (s.loc[0, minus] if minus else 0.0):+.2f}"


def main() -> None:
    df = load_merged(P2000, [(P80, "p80")], same_runs=False)
    demo = pd.read_csv(DEMO)
    demo = demo[demo["domain"] == "cheetah"]
    print("| iterations | score | ours, 2000 pretraining (change 0) | ours, 80 (change 0) "
          "| ours, 80 (10 pretrainings) | the authors' demo (2000) |")  # fmt: skip
    print("|---|---|---|---|---|---|")
    for lo, hi in WINDOWS:
        s = stats.window_scores(df, lo, hi)
        d = demo[(demo["iteration"] >= lo) & (demo["iteration"] < hi)]
        d = d.groupby("method")["return"].mean()
        rows = {
            "Random": ("random", None, d["random"]),
            "Pretrained": ("pretrained", "pretrained@p80", d["pretrained"]),
            "Proposed": ("proposed", "proposed@p80", d["proposed"]),
        }
        for name, (a, b, dv) in rows.items():
            ten = ms(s[b].dropna()) if b else "-"
            print(f"| {lo}-{hi - 1} | {name} | {one(s, a)} | {one(s, b)} | {ten} | {dv:+.2f} |")
        gap80 = (s["proposed@p80"] - s["pretrained@p80"]).dropna()
        print(
            f"| {lo}-{hi - 1} | Proposed - Pretrained | {one(s, 'proposed', 'pretrained')} "
            f"| {one(s, 'proposed@p80', 'pretrained@p80')} | {ms(gap80)} "
            f"| {d['proposed'] - d['pretrained']:+.2f} |"
        )
        print(
            f"| {lo}-{hi - 1} | Pretrained - Random | {one(s, 'pretrained', 'random')} "
            f"| - | - | {d['pretrained'] - d['random']:+.2f} |"
        )
    print()
    print(
        "One run per cell in the first, second and last columns (one change x one seed, "
        "no s.e.); the third: mean +- s.e. over the 10 pretrainings (keys) of the same "
        "change. Profile `public-code`; 100 adaptation iterations in ours, 2000 in the demo."
    )


if __name__ == "__main__":
    main()
