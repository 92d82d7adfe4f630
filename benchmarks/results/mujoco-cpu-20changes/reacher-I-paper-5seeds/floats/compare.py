"""compare.txt: `python compare.py > compare.txt`, run from this folder (files written by
run-floats.sh, copied here): which of code, MuJoCo version and CPU instruction set moves
Reacher I's pretrained policies between session 17's run and today's."""

import pathlib

import numpy as np
import pandas as pd

HERE = pathlib.Path(__file__).resolve().parent
S17 = HERE.parent.parent / "reacher-500-paper/reacher-I/runs.csv.gz"
RUNS = {  # label: file tag
    "commit 8a128af (session 17's code), mujoco 4.2.0, AVX-512": "w17",
    "commit c56584d, mujoco 4.2.0, AVX-512": "cpuw",
    "commit c56584d, mujoco 4.1.0, AVX-512": "m4.1.0",
    "commit c56584d, mujoco 4.0.1 + mjx 3.17.0, AVX-512": "m4.0.1",
    "commit c56584d, mujoco 4.2.0, --xla_cpu_max_isa=AVX2": "avx2",
    "commit c56584d, mujoco 4.2.0, AVX-512, Pretrained alone": "c10pre",
}


def iter0(path):
    df = pd.read_csv(path)
    d = df[(df.method == "pretrained") & (df.iteration == 0) & (df.seed == 0)]
    return d.sort_values("change").avg_return.to_numpy()


ref = iter0(S17)
print("Pretrained's iteration-0 return (seed 0) by change 0-9; last column: max |difference|")
print("from session 17's stored run (reacher-500-paper/reacher-I, 2026-12-18)\n")
print(f"{'session 17 (stored)':58s}", " ".join(f"{v:7.2f}" for v in ref))
for label, tag in RUNS.items():
    r = iter0(HERE / f"runs-{tag}.csv.gz")
    print(f"{label:58s}", " ".join(f"{v:7.2f}" for v in r), f"  {abs(r - ref).max():.2g}")

base = np.load(HERE / "pretrain-curves-cpuw.npz")["avg_return"]
print("\nPretraining curves (500 iterations, 10 changes) against the AVX-512 / mujoco 4.2.0 run:")
print("max |difference| over all, and per change the first iteration differing by > 1e-3\n")
for label, tag in RUNS.items():
    c = np.load(HERE / f"pretrain-curves-{tag}.npz")["avg_return"]
    d = np.abs(c - base)
    first = [int(np.argmax(row > 1e-3)) if (row > 1e-3).any() else "-" for row in d]
    print(f"{label:58s} max {d.max():.3g}; first > 1e-3 by change: {first}")
