"""Speed benchmark: a suite as one vmapped program vs the same runs as separate jitted calls.

    python benchmarks/speed.py --suites nav-I,nav-II,nav-III --out speed.json [--changes 20 --seeds 5]

For each suite it records (on whatever device JAX uses):
* ``sweep_wall_s``: wall time of ``run_suite`` into a fresh folder (pretraining,
  compilation, every chunk, checkpoints and tidy results included);
* ``single_run_s``: wall time of one run as its own jitted call (after compiling);
* ``sequential_estimate_s``: ``runs x single_run_s + one compile`` - what running the
  same runs one after another would cost (measured on ``--sequential-samples`` runs
  and extrapolated; the estimate is labelled as such);
* ``speedup``: sequential_estimate_s / sweep_wall_s.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import platform
import tempfile
import time

import jax
import numpy as np

from irljax.suites import get_suite
from irljax.sweep import (
    adapt_keys,
    change_params,
    load_tree,
    method_table,
    run_suite,
    train_config,
)
from irljax.train import make_adapt


def measure(suite, samples: int, chunk_size=None) -> dict:
    with tempfile.TemporaryDirectory() as d:
        t0 = time.time()
        res = run_suite(
            suite, f"{d}/{suite.name}", chunk_size=chunk_size, progress=False, measure_latency=False
        )
        sweep_wall = time.time() - t0
        theta = load_tree(pathlib.Path(d) / suite.name / "pretrain", "pretrain")["params"]
    cfg = train_config(suite)
    methods, _ = method_table(suite)
    _, new = change_params(suite)
    one = jax.jit(make_adapt(cfg))
    idx = np.arange(samples)
    keys = adapt_keys(suite, idx % suite.changes, idx % suite.seeds)

    def args(i):
        c = i % suite.changes
        return (
            keys[i],
            jax.tree.map(lambda x: x[c], new),
            jax.tree.map(lambda x: x[c], theta),
            jax.tree.map(lambda x: x[i % len(suite.methods)], methods),
        )

    t0 = time.time()
    jax.block_until_ready(one(*args(0)))
    compile_s = time.time() - t0
    t0 = time.time()
    for i in range(samples):
        jax.block_until_ready(one(*args(i)))
    single = (time.time() - t0) / samples
    n_runs = res.summary["runs"]
    seq = single * n_runs + compile_s
    steps = n_runs * suite.iterations * suite.batch_episodes * 100
    return {
        "suite": suite.name,
        "runs": n_runs,
        "iterations": suite.iterations,
        "changes": suite.changes,
        "seeds": suite.seeds,
        "sweep_wall_s": sweep_wall,
        "sweep_env_steps_per_s": steps / sweep_wall,
        "sweep_summary": res.summary,
        "single_run_compile_s": compile_s,
        "single_run_s": single,
        "sequential_samples": samples,
        "sequential_estimate_s": seq,
        "speedup": seq / sweep_wall,
        # the sweep's wall includes pretraining and two compiles; the adaptation phase
        # alone (its compile included) against the same runs done one by one:
        "sweep_pretrain_s": res.summary["pretrain_seconds_this_session"],
        "sweep_adapt_compute_s": res.summary["compute_seconds_this_session"],
        "speedup_adaptation_only": seq / max(res.summary["compute_seconds_this_session"], 1e-9),
    }


def main() -> None:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--suites", default="nav-I,nav-II,nav-III")
    p.add_argument("--changes", type=int, default=20)
    p.add_argument("--seeds", type=int, default=5)
    p.add_argument("--iterations", type=int, help="override every suite's iterations (reduced run)")
    p.add_argument("--sequential-samples", type=int, default=3)
    p.add_argument("--chunk-size", type=int)
    p.add_argument("--out", default="benchmarks/speed_results.json")
    a = p.parse_args()
    dev = jax.devices()[0]
    rows = []
    t_all = time.time()
    for name in a.suites.split(","):
        ov = {"changes": a.changes, "seeds": a.seeds}
        if a.iterations:
            ov["iterations"] = a.iterations
        s = get_suite(name, **ov)
        r = measure(s, a.sequential_samples, a.chunk_size)
        rows.append(r)
        print(
            f"{name}: {r['runs']} runs x {r['iterations']} it: sweep {r['sweep_wall_s']:.1f}s "
            f"({r['sweep_env_steps_per_s']:.3g} env-steps/s), sequential est. "
            f"{r['sequential_estimate_s']:.0f}s, speedup x{r['speedup']:.1f}",
            flush=True,
        )
    out = {
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "device": f"{dev.platform} {dev.device_kind}",
        "devices": len(jax.devices()),
        "host": platform.node(),
        "jax": jax.__version__,
        "total_sweep_wall_s": sum(r["sweep_wall_s"] for r in rows),
        "total_wall_s": time.time() - t_all,
        "suites": rows,
    }
    with open(a.out, "w") as f:
        json.dump(out, f, indent=2, default=str)
    print(f"total sweep wall {out['total_sweep_wall_s']:.1f}s on {out['device']}; wrote {a.out}")


if __name__ == "__main__":
    main()
