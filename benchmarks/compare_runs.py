"""Bit-for-bit comparison of two results folders of the same run (issue 13).

    python benchmarks/compare_runs.py A B

Compares runs.csv byte for byte and every array of the pretrained policies and of
every chunk exactly (the csv rounds; the checkpoints hold the full float32 numbers).
Exit status 0 when everything is identical.
"""

from __future__ import annotations

import pathlib
import sys

import numpy as np

from irljax.store import load_tree


def _leaves(tree, prefix=""):
    if isinstance(tree, dict):
        for k in sorted(tree):
            yield from _leaves(tree[k], f"{prefix}/{k}")
    else:
        yield prefix, np.asarray(tree)


def compare(a: pathlib.Path, b: pathlib.Path) -> list[str]:
    bad = []
    for csv in sorted(p.name for p in a.glob("runs*.csv")):
        if (a / csv).read_bytes() != (b / csv).read_bytes():
            bad.append(csv)
    trees = [p.relative_to(a) for p in a.glob("pretrain*")]
    trees += [p.relative_to(a) for p in a.glob("chunks*/chunk_*")]
    for rel in sorted(trees):
        ta, tb = load_tree(a / rel, str(rel)), load_tree(b / rel, str(rel))
        la, lb = dict(_leaves(ta)), dict(_leaves(tb))
        if la.keys() != lb.keys():
            bad.append(f"{rel}: keys differ")
            continue
        for k in la:
            x, y = la[k], lb[k]
            if x.shape != y.shape or x.dtype != y.dtype or x.tobytes() != y.tobytes():
                bad.append(f"{rel}{k}")
    print(f"{a} vs {b}: {len(trees)} checkpoints, {'identical' if not bad else bad}")
    return bad


if __name__ == "__main__":
    sys.exit(1 if compare(pathlib.Path(sys.argv[1]), pathlib.Path(sys.argv[2])) else 0)
