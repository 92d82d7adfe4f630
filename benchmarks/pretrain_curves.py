"""The pretraining curves of a suite folder (its ``pretrain`` checkpoint): per profile and
change, the return of the first iteration, the mean of the last 10, the lowest, and the
first iteration whose return is not finite. A pretrained policy that is not finite makes
every run that starts from it count as diverged; this says where pretraining broke.

    python benchmarks/pretrain_curves.py RESULTS/reacher-III
    python benchmarks/pretrain_curves.py RESULTS/reacher-III --out curves.md

Rows no run used (other changes under ``--change``, a sweep of Random alone) have no
curve and are listed as not trained.
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib

import numpy as np

from irljax.store import CheckpointError, load_tree


def load_curves(folder: pathlib.Path) -> tuple[list[str], int, np.ndarray]:
    """A suite folder's profiles, number of changes and pretraining returns [profiles x
    changes, iterations] (its ``pretrain`` checkpoint; rows are profile-major, as the sweep
    stores them), checked against its manifest."""
    manifest = json.loads((folder / "manifest.json").read_text())
    suite = manifest["suite"]
    profiles, changes = list(suite["profiles"]), int(suite["changes"])
    curves = np.asarray(load_tree(folder / "pretrain", "pretrained policies")["avg_return"])
    if curves.shape[0] != len(profiles) * changes:
        raise ValueError(
            f"{folder}: {curves.shape[0]} pretraining curves, the manifest's "
            f"{len(profiles)} profiles x {changes} changes want {len(profiles) * changes}"
        )
    return profiles, changes, curves


def curve_rows(folder: pathlib.Path) -> list[dict]:
    """One dict per (profile, change) of the folder's pretraining."""
    profiles, changes, curves = load_curves(folder)
    out = []
    for row, curve in enumerate(curves):
        fin = np.isfinite(curve)
        r = {"profile": profiles[row // changes], "change": row % changes}
        if not fin.any():
            out.append({**r, "trained": False})
            continue
        first_bad = None if fin.all() else int(np.argmin(fin))
        out.append({
            **r,
            "trained": True,
            "first": float(curve[0]),
            "last10": float(np.mean(curve[-10:])),  # NaN where it diverged
            "lowest": float(np.nanmin(curve)),
            "first_nonfinite_iteration": first_bad,
        })  # fmt: skip
    return out


def _num(x) -> str:
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.1f}"


def table(rows: list[dict], folder: pathlib.Path) -> str:
    lines = [
        f"Pretraining curves of `{folder}` (`python benchmarks/pretrain_curves.py`):",
        "",
        "| profile | change | first iteration | last 10 (mean) | lowest | first non-finite |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        if not r["trained"]:
            lines.append(f"| {r['profile']} | {r['change']} | not trained | | | |")
            continue
        bad = r["first_nonfinite_iteration"]
        lines.append(
            f"| {r['profile']} | {r['change']} | {_num(r['first'])} | {_num(r['last10'])} | "
            f"{_num(r['lowest'])} | {'-' if bad is None else bad} |"
        )
    trained = [r for r in rows if r["trained"]]
    bad = [r for r in trained if r["first_nonfinite_iteration"] is not None]
    lines += ["", f"{len(bad)} of {len(trained)} pretrained policies are not finite."]
    return "\n".join(lines) + "\n"


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("suite_dir")
    ap.add_argument("--out", default=None, help="also write the table to this file")
    a = ap.parse_args(argv)
    folder = pathlib.Path(a.suite_dir)
    try:
        text = table(curve_rows(folder), folder)
    except (OSError, ValueError, KeyError, TypeError, CheckpointError) as e:
        ap.exit(2, f"pretrain_curves: error: {folder}: {type(e).__name__}: {e}\n")
    print(text, end="")
    if a.out:
        pathlib.Path(a.out).write_text(text)


if __name__ == "__main__":
    main()
