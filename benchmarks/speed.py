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

``--fuse nav-I,nav-III`` instead times suites run together (issue 13): ``separate`` (one
``run_suite`` each, their own programs), ``fused`` (``run_suites``: one pretraining and
one adaptation program for both) and ``cache`` (the alternative: one process per suite,
both suites' programs built for the same env so that the persistent compilation cache,
fresh and shared, serves the second). Each mode runs in fresh processes (no in-memory
jit cache carried over), ``--repeats`` times in alternating order, and records the
compile (or cache load) seconds of every program (``jax.monitoring``), the run seconds
(pretraining + adaptation calls minus those compiles) and the wall.
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import pathlib
import platform
import subprocess
import sys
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
        # compile_workers=0: each program compiles inside its phase, as these fields
        # were defined (the adaptation phase's seconds include its compile)
        res = run_suite(
            suite,
            f"{d}/{suite.name}",
            chunk_size=chunk_size,
            progress=False,
            measure_latency=False,
            compile_workers=0,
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


PROGRAMS = ("jit(sweep_pretrain)", "jit(sweep_adapt)", "jit(single_run)")


def _fuse_worker(mode: str, names: list[str], ov: dict, out: str) -> dict:
    """One mode of ``--fuse`` in this process: the suites' runs, and per program the
    seconds of its compiles (a persistent-cache hit counts its load)."""
    from jax import monitoring

    from irljax import sweep

    compiles = collections.defaultdict(list)
    compile_cpu = collections.defaultdict(list)
    started = {}
    hits = []
    event = "/jax/core/compile/backend_compile_duration"

    def enter(ev, value, **kw):  # JAX records the start of every compile as a scalar
        if ev == event and kw.get("fun_name") in PROGRAMS:
            started[kw["fun_name"]] = time.process_time()

    def hear(ev, duration, **kw):
        name = kw.get("fun_name", "")
        if ev == event and name in PROGRAMS:
            compiles[name].append(duration)
            # CPU seconds of this process while compiling (nothing else runs then: each
            # chunk is fetched before the next call), steadier than wall on a shared CPU
            compile_cpu[name].append(time.process_time() - started.pop(name))
        if ev == "/jax/compilation_cache/cache_retrieval_time_sec":
            hits.append(duration)

    monitoring.register_scalar_listener(enter)
    monitoring.register_event_duration_secs_listener(hear)
    suites = [get_suite(n, **ov) for n in names]
    outs = [pathlib.Path(out) / n for n in names]
    t0, c0 = time.time(), time.process_time()
    if mode == "separate":
        res = [
            run_suite(s, o, progress=False, measure_latency=False, compile_workers=0)
            for s, o in zip(suites, outs, strict=True)
        ]
    elif mode == "fused":
        res = sweep.run_suites(
            suites, outs, progress=False, measure_latency=False, compile_workers=0
        )
    else:  # "cache:ENV": this process's one suite through ENV's programs
        env = mode.split(":", 1)[1]
        ready = [
            sweep._prepare(s, o, None, None, None, None, None, None)
            for s, o in zip(suites, outs, strict=True)
        ]
        res = [sweep._execute(r, sweep.programs_for(r.plan, env), False, False) for r in ready]
    wall, cpu = time.time() - t0, time.process_time() - c0
    sweep_compile = sum(sum(v) for k, v in compiles.items() if k != "jit(single_run)")
    calls = sum(
        r.summary["pretrain_seconds_this_session"] + r.summary["compute_seconds_this_session"]
        for r in res
    )
    return {
        "wall_s": wall,
        "compiles": {k: len(v) for k, v in compiles.items()},
        "compile_s": {k: sum(v) for k, v in compiles.items()},
        "cpu_s": cpu,
        "compile_cpu_s": {k: sum(v) for k, v in compile_cpu.items()},
        "persistent_cache_hits": len(hits),
        "run_s": calls - sweep_compile,
        "runs": sum(r.summary["runs"] for r in res),
    }


def measure_fuse(names: list[str], ov: dict, repeats: int) -> dict:
    """``--fuse``: each mode in fresh processes, alternating the order over repeats."""
    from irljax.fuse import program_env
    from irljax.sweep import plan_suite

    with tempfile.TemporaryDirectory() as d:
        plans = [
            plan_suite(get_suite(n, **ov), f"{d}/{n}", None, None, {}, None, None) for n in names
        ]
    env, why = program_env(plans)
    if env is None:
        raise SystemExit(f"--fuse: {why}")
    modes = ["separate", "fused", "cache"]
    rows = []
    for rep in range(repeats):
        for mode in modes if rep % 2 == 0 else modes[::-1]:
            with tempfile.TemporaryDirectory() as d:
                penv = dict(os.environ, IRLJAX_NO_CACHE="1")
                penv.pop("JAX_COMPILATION_CACHE_DIR", None)
                jobs = (
                    [(mode, names)] if mode != "cache" else [(f"cache:{env}", [n]) for n in names]
                )
                if mode == "cache":  # a fresh cache shared by the two processes
                    penv["JAX_COMPILATION_CACHE_DIR"] = f"{d}/xla-cache"
                    penv["JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS"] = "0"
                parts = []
                t0 = time.time()
                for m, ns in jobs:
                    cmd = [sys.executable, __file__, "--fuse-worker", m, "--fuse", ",".join(ns),
                           "--out", f"{d}/runs", "--changes", str(ov["changes"]),
                           "--seeds", str(ov["seeds"])]  # fmt: skip
                    if "iterations" in ov:
                        cmd += ["--iterations", str(ov["iterations"])]
                    done = subprocess.run(cmd, env=penv, check=True, capture_output=True, text=True)
                    parts.append(json.loads(done.stdout.strip().splitlines()[-1]))
                row = {"mode": mode, "repeat": rep, "process_wall_s": time.time() - t0}
                row["load_average_1min_after"] = os.getloadavg()[0]  # a shared CPU: others' jobs
                row["processes"] = parts
                for k in ("wall_s", "run_s", "runs", "persistent_cache_hits", "cpu_s"):
                    row[k] = sum(p[k] for p in parts)
                for k in ("compiles", "compile_s", "compile_cpu_s"):
                    agg = collections.Counter()
                    for p in parts:
                        agg.update(p[k])
                    row[k] = dict(agg)
                for k in ("compile_s", "compile_cpu_s"):
                    row["program_" + k] = sum(
                        v for n, v in row[k].items() if n != "jit(single_run)"
                    )
                row["other_cpu_s"] = row["cpu_s"] - row["program_compile_cpu_s"]
                rows.append(row)
                print(
                    f"{mode:8s} (repeat {rep}): wall {row['wall_s']:.1f}s, programs compiled "
                    f"{row['compiles']} in {row['program_compile_s']:.1f}s "
                    f"({row['program_compile_cpu_s']:.1f} CPU-s), cache hits "
                    f"{row['persistent_cache_hits']}, run {row['run_s']:.1f}s; CPU "
                    f"{row['cpu_s']:.1f}s, of which not compiling {row['other_cpu_s']:.1f}s",
                    flush=True,
                )
    return {"suites": names, "program_env": env, "rows": rows}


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
    p.add_argument(
        "--fuse",
        help="comma-separated suites to time run together: separate vs fused vs cache",
    )
    p.add_argument("--repeats", type=int, default=1, help="--fuse: repeats of every mode")
    p.add_argument("--fuse-worker", help=argparse.SUPPRESS)  # one mode, in a subprocess
    a = p.parse_args()
    if a.fuse:
        ov = {"changes": a.changes, "seeds": a.seeds}
        if a.iterations:
            ov["iterations"] = a.iterations
        names = a.fuse.split(",")
        if a.fuse_worker:
            print(json.dumps(_fuse_worker(a.fuse_worker, names, ov, a.out)))
            return
        t0 = time.time()
        res = measure_fuse(names, ov, a.repeats)
        dev = jax.devices()[0]
        res.update(
            date=time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
            device=f"{dev.platform} {dev.device_kind}",
            host=platform.node(),
            jax=jax.__version__,
            config=ov,
            total_wall_s=time.time() - t0,
        )
        with open(a.out, "w") as f:
            json.dump(res, f, indent=2, default=str)
        print(f"wrote {a.out}")
        return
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
