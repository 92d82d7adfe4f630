"""Per profile, the mean of the last 10 pretraining returns of a suite folder's pretrained
policies (its ``pretrain`` checkpoint), computed as ``pretrain_final_return_by_profile`` in
summary.json (irljax.plan.pretrain_final_by_profile), beside session 13's HalfCheetah summary:
whether two sweeps pretrained the same policies (RESULTS 3.1, session 27).

    python pretrain_means.py FOLDER [FOLDER ...]   (from the project root: S13 is relative)
"""

import json
import pathlib
import sys

sys.path.insert(0, "benchmarks")  # run from the project root

from pretrain_curves import load_curves  # noqa: E402

from irljax.plan import pretrain_final_by_profile  # noqa: E402

S13 = "benchmarks/results/mujoco-cpu-20changes/mujoco/halfcheetah/summary.json"


def means(folder: pathlib.Path) -> dict[str, float]:
    return pretrain_final_by_profile(*load_curves(folder))


def main() -> None:
    s13 = json.loads(pathlib.Path(S13).read_text())["pretrain_final_return_by_profile"]
    print(f"session 13 ({S13}): {s13}")
    for f in sys.argv[1:]:
        m = means(pathlib.Path(f))
        same = {p: (m[p] == s13[p]) if p in s13 else None for p in m}
        print(f"{f}: {m}; equal to session 13's: {same}")


if __name__ == "__main__":
    main()
