"""Compile time of a suite's programs, split into trace, lower and XLA compile (issue 13).

    python benchmarks/compile_time.py --suites nav-I,nav-II [--changes 2 --seeds 1
        --iterations 5 --pretrain-iterations 10] [--json out.json]

For each suite and each program (``sweep_pretrain``, ``sweep_adapt``: the suite's
``jit(shard_map(vmap(make_adapt(cfg))))`` at its planned chunk batch) it records the
seconds of ``jit(f).trace(*args)`` (Python tracing to a jaxpr), ``.lower()`` (jaxpr ->
StableHLO), ``.compile()`` (XLA), the number of jaxpr equations (nested ones included)
and the number of StableHLO ops (lines of ``lowered.as_text()`` that assign a value).
Nothing runs; the shapes are those ``run_suite`` would call with. Compile time hardly
depends on iterations or the batch (``lax.scan`` bodies are compiled once); what it
measures is the size of one iteration's program.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import tempfile
import time

import jax
import numpy as np

from irljax.plan import (
    adapt_keys,
    plan_suite,
    pretrain_chunk,
    pretrain_keys,
    pretrain_rows,
    profile_change_params,
)
from irljax.sharding import _broadcast, _take, put_sharded, sharded_vmap
from irljax.suites import get_suite
from irljax.train import init_policy_shapes, make_adapt


def count_eqns(jaxpr) -> int:
    n = 0
    for eqn in jaxpr.eqns:
        n += 1
        for sub in jax.extend.core.jaxprs_in_params(eqn.params):
            n += count_eqns(sub)
    return n


def hlo_ops(text: str) -> int:
    return sum(1 for line in text.splitlines() if " = " in line and "%" in line.split("=")[0])


def measure(fn, args) -> dict:
    jitted = fn if hasattr(fn, "trace") else jax.jit(fn)
    t0 = time.perf_counter()
    traced = jitted.trace(*args)
    t1 = time.perf_counter()
    lowered = traced.lower()
    t2, c2 = time.perf_counter(), time.process_time()
    compiled = lowered.compile()
    t3, c3 = time.perf_counter(), time.process_time()
    text = lowered.as_text()
    optimized = compiled.as_text() or ""
    del compiled
    return {
        "trace_s": round(t1 - t0, 3),
        "lower_s": round(t2 - t1, 3),
        "compile_s": round(t3 - t2, 3),
        # CPU seconds of this process while XLA compiles: steadier than wall on a shared CPU
        "compile_cpu_s": round(c3 - c2, 3),
        "total_s": round(t3 - t0, 3),
        "jaxpr_eqns": count_eqns(traced.jaxpr.jaxpr),
        "hlo_ops": hlo_ops(text),
        "hlo_chars": len(text),
        # kernels XLA emits (CPU and GPU alike, compile time grows with them)
        "fusions": len(re.findall(r" = [^=]*\bfusion\(", optimized)),
    }


def suite_args(suite, out):
    plan = plan_suite(suite, out, None, None, None, None, None)
    prev, new = profile_change_params(suite)
    c = suite.changes
    n_pre = pretrain_chunk(plan)
    needed = pretrain_rows(plan)[:n_pre]
    needed = np.resize(needed, n_pre)
    dummy = init_policy_shapes(plan.cfg)
    pre_args = (
        pretrain_keys(suite)[needed % c],
        _take(prev, needed),
        _broadcast(dummy, n_pre),
        _take(plan.scratch, needed // c),
    )
    sel = np.arange(plan.batch) % plan.index["method"].size
    idx = plan.index
    pc = idx["pc"][sel]
    theta = _broadcast(dummy, len(sel))
    ad_args = (
        adapt_keys(suite, idx["change"][sel], idx["seed"][sel]),
        _take(new, pc),
        theta,
        _take(plan.methods, idx["method"][sel]),
    )
    # the adaptation runs' pretrained policy: pretraining row of the run's (profile, change)
    row = {int(v): i for i, v in reversed(list(enumerate(needed)))}
    gather = np.array([row.get(int(v), 0) for v in pc], dtype=np.int32)
    return (
        plan,
        put_sharded(pre_args, plan.mesh),
        put_sharded(ad_args, plan.mesh),
        put_sharded(gather, plan.mesh),
    )


def joint_program(plan):
    """Pretraining and adaptation as ONE program (issue 13 asks whether that pays): the
    pretraining batch runs, its policies are gathered per adaptation run, and the
    adaptation batch runs from them, all inside one jit; measured against the two
    programs the sweep compiles."""
    pre = jax.vmap(make_adapt(plan.pre_cfg))
    ad = jax.vmap(make_adapt(plan.cfg))

    def joint(pre_args, ad_args, gather):
        params, pre_metrics = pre(*pre_args)
        theta = jax.tree.map(lambda x: x[gather], params)
        key, env, _, method = ad_args
        return pre_metrics, ad(key, env, theta, method)

    return jax.jit(joint)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--suites", default="nav-I,nav-II")
    ap.add_argument("--changes", type=int, default=2)
    ap.add_argument("--seeds", type=int, default=1)
    ap.add_argument("--iterations", type=int, default=5)
    ap.add_argument("--pretrain-iterations", type=int, default=10)
    ap.add_argument(
        "--programs", default="pretrain,adapt", help="of pretrain,adapt,joint (both in one)"
    )
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    jax.config.update("jax_enable_compilation_cache", False)
    rows = []
    for name in a.suites.split(","):
        suite = get_suite(
            name,
            changes=a.changes,
            seeds=a.seeds,
            iterations=a.iterations,
            pretrain_iterations=a.pretrain_iterations,
        )
        with tempfile.TemporaryDirectory() as d:
            plan, pre_args, ad_args, gather = suite_args(suite, os.path.join(d, name))
        progs = {
            "pretrain": (sharded_vmap(make_adapt(plan.pre_cfg), plan.mesh), pre_args),
            "adapt": (sharded_vmap(make_adapt(plan.cfg), plan.mesh), ad_args),
            "joint": (joint_program(plan), (pre_args, ad_args, gather)),
        }
        for prog in a.programs.split(","):
            fn, args = progs[prog]
            jax.clear_caches()
            r = {"suite": name, "program": prog, **measure(fn, args)}
            print(json.dumps(r), flush=True)
            rows.append(r)
    load = os.getloadavg()
    print(f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"rows": rows, "loadavg": load}, f, indent=1)


if __name__ == "__main__":
    main()
