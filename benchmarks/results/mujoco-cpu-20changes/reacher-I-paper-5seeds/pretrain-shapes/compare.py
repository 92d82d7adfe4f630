"""compare.txt: `python compare.py > compare.txt` from the repository root, after
run-pretrain-shapes.sh (writes /tmp/p1c/c4, /tmp/p1c/c10) and the 5-seed run (/tmp/rp1)."""

import pathlib

import numpy as np
import pandas as pd

from irljax.store import load_tree

a = np.asarray(load_tree(pathlib.Path("/tmp/p1c/c4/pretrain"), "p")["avg_return"])
b = np.asarray(load_tree(pathlib.Path("/tmp/p1c/c10/pretrain"), "p")["avg_return"])
print("pretraining returns, changes 0-3: 4-change sweep vs 10-change sweep (this code)")
for c in range(4):
    print(f"change {c}: max |difference| over 500 iterations {np.nanmax(np.abs(a[c] - b[c])):.2e}")
r = pd.read_parquet("/tmp/rp1/reacher-I/runs.parquet")
s = pd.read_csv("benchmarks/results/mujoco-cpu-20changes/reacher-500-paper/reacher-I/runs.csv.gz")
t = pd.read_parquet("/tmp/p1c/c10/runs.parquet")
print(
    "Pretrained, seed 0, iteration 0 return by change: this 5-seed run / the 10-change "
    "sweep (this code) / session 17"
)


def first(d, c):
    sel = (d.method == "pretrained") & (d.change == c) & (d.seed == 0) & (d.iteration == 0)
    return float(d[sel].avg_return.iloc[0])


for c in range(4):
    print(f"change {c}: {first(r, c):.2f} / {first(t, c):.2f} / {first(s, c):.2f}")
