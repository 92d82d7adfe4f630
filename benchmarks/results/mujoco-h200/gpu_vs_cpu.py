"""The H200 run of Tables IV and V (this folder, session 30) against the CPU runs of the
same configuration (same suite, profile, method, changes, keys and iteration counts):
per (suite, profile, method), the mean and largest |GPU - CPU| of the per-change score
(mean target return over all iterations) over the changes both hold, and the paired
Proposed - Pretrained gap of each. Hopper and HalfCheetah have no CPU run at the GPU's
100 / 100 iterations and are left out.

    python benchmarks/results/mujoco-h200/gpu_vs_cpu.py > benchmarks/results/mujoco-h200/gpu_vs_cpu.md
"""

import pathlib

import numpy as np

from irljax.report import stats
from irljax.report.load import load_merged

ms = stats.mean_se_text
D = pathlib.Path("benchmarks/results")
GPU = D / "mujoco-h200"
C = D / "mujoco-cpu-20changes"
# (GPU suite folder, profile) -> the CPU folders of that configuration (20 changes x 1
# seed, the GPU's iteration counts, no --set / --env-set), methods split over folders
CPU = {
    ("reacher-I", "public-code"): [C / "reacher-500/reacher-I", C / "reacher-500-prpg/reacher-I"],
    ("reacher-II", "public-code"): [
        C / "reacher-500/reacher-II",
        C / "reacher-500-prpg/reacher-II",
    ],
    ("reacher-III", "public-code"): [C / "reacher-500/reacher-III"],
    ("reacher-I", "paper"): [C / "reacher-I-paper-20changes/reacher-I"],
    ("reacher-II", "paper"): [C / "reacher-II-paper-20changes/reacher-II"],
    ("reacher-III", "paper"): [C / "reacher-III-paper-20changes/reacher-III"],
    ("swimmer", "public-code"): [C / "mujoco/swimmer"],
    ("swimmer", "paper"): [C / "mujoco/swimmer"],
}


def main() -> None:
    print("| suite | profile | method | changes | GPU | CPU | mean abs(GPU - CPU) | max abs | "
          "changes within 0.01 |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|")
    gaps = []
    for (suite, profile), folders in CPU.items():
        also = [(f, f"cpu{i}") for i, f in enumerate(folders)]
        df = load_merged(GPU / suite, also, same_runs=False)
        df = df[df["profile"] == profile]
        s = stats.window_scores(df)
        cpu = {}
        for col in s.columns:
            if "@cpu" in col:
                cpu.setdefault(col.split("@")[0], col)
        for method, ccol in cpu.items():
            both = s[[method, ccol]].dropna()
            d = (both[method] - both[ccol]).abs()
            print(
                f"| {suite} | {profile} | {method} | {len(both)} | {ms(both[method])} "
                f"| {ms(both[ccol])} | {d.mean():.3f} | {d.max():.3f} "
                f"| {int((d <= 0.01).sum())} |"
            )
        if "pretrained" in cpu and "proposed" in cpu:
            g = (s["proposed"] - s["pretrained"]).dropna()
            c = (s[cpu["proposed"]] - s[cpu["pretrained"]]).dropna()
            r = np.corrcoef(
                s["proposed"] - s["pretrained"], s[cpu["proposed"]] - s[cpu["pretrained"]]
            )
            gaps.append(f"| {suite} | {profile} | {ms(g)} | {ms(c)} | {r[0, 1]:.3f} |")
    print()
    print("| suite | profile | Proposed - Pretrained, GPU | CPU | correlation over changes |")
    print("|---|---|---|---|---|")
    print("\n".join(gaps))


if __name__ == "__main__":
    main()
