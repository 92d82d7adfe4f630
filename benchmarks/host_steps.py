"""Two host-side steps of ``irljax bench`` timed alone (issue 13, session 33):

1. planning: from the command's start to its compile phase (``irljax bench`` with the
   compile pool replaced by a stop), a warm compilation cache when run twice;
2. ``Drawers.close``: closing two idle figure workers (it no longer waits for their
   interpreter to shut down).

    python benchmarks/host_steps.py [--repeats 2] [--json F] [-- BENCH OPTIONS]

Default bench options: four profiles at the paper's scale, 2 iterations (planning does
not depend on the iteration count), into a scratch folder.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import shutil
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

DEFAULT = (
    "--scale paper --changes 20 --seeds 5 --iterations 2 --pretrain-iterations 2 "
    "--no-latency --quiet"
)


class _Stop(Exception):
    pass


def planning_seconds(bench_args: list[str]) -> float:
    import irljax.sweep as S
    from irljax import cli

    def stop(*a, **k):
        raise _Stop

    saved, S.Compiling = S.Compiling, stop
    out = tempfile.mkdtemp(prefix="irljax-plan-")
    t = time.time()
    try:
        cli.main(["bench", *bench_args, "--out", out])
    except _Stop:
        pass
    finally:
        S.Compiling = saved
        shutil.rmtree(out, ignore_errors=True)
    return time.time() - t


def close_seconds(idle: float = 6.0) -> float:
    from irljax.figure_workers import Drawers

    d = Drawers(2)
    time.sleep(idle)  # the workers finish their imports
    t = time.time()
    d.close()
    return time.time() - t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--json", type=pathlib.Path)
    ap.add_argument("bench", nargs="*", help="irljax bench options (after --)")
    a = ap.parse_args()
    bench = a.bench or DEFAULT.split()
    out = {
        "bench": bench,
        "planning_s": [round(planning_seconds(bench), 3) for _ in range(a.repeats)],
        "drawers_close_s": round(close_seconds(), 4),
    }
    print(json.dumps(out, indent=1))
    if a.json:
        a.json.write_text(json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main()
