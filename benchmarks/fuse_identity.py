"""Two checks behind ``irljax.fuse`` (issue 13), at the real horizon and batch:

1. Type I in Type III's program: the nav-I suite's pretraining and adaptation (every
   profile, one chunk of all runs) computed by the 0-puddle program and by the
   3-puddle program with inactive puddles (``envs.point.pad_puddles``), same keys.
2. Batch size: the nav-III suite's adaptation in chunks of 16 (the CPU auto size), 32
   (two suites' chunks concatenated along the run axis) and 7.

    python benchmarks/fuse_identity.py [--iterations 5] [--out results.json]

Prints (and writes) the largest absolute difference of every output.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time

import jax
import numpy as np

from irljax import sweep
from irljax.plan import adapt_keys, pretrain_keys
from irljax.sharding import _broadcast, _chunked, _take, put_sharded
from irljax.suites import get_suite
from irljax.train import init_policy_shapes


def _max_diff(a, b) -> float:
    leaves = zip(jax.tree.leaves(a), jax.tree.leaves(b), strict=True)
    return max(float(np.max(np.abs(np.float64(x) - np.float64(y)), initial=0.0)) for x, y in leaves)


def _pretrain_all(ready, programs):
    plan = ready.plan
    s = plan.suite
    rows = np.arange(len(s.profiles) * s.changes)
    args = (
        pretrain_keys(s)[rows % s.changes],
        _take(ready.prev, rows),
        _broadcast(init_policy_shapes(plan.pre_cfg), rows.size),
        _take(plan.scratch, rows // s.changes),
    )
    theta, met = programs.pretrain(*put_sharded(args, plan.mesh))
    return jax.tree.map(np.asarray, theta), np.asarray(met.avg_return)


def _adapt(ready, programs, theta, chunk):
    plan, idx = ready.plan, ready.plan.index
    keys = adapt_keys(plan.suite, idx["change"], idx["seed"])

    def args_for(sel):
        pc = idx["pc"][sel]
        return (
            keys[sel],
            _take(ready.new, pc),
            _take(theta, pc),
            _take(plan.methods, idx["method"][sel]),
        )

    def fn(*args):
        return jax.tree.map(np.asarray, programs.adapt(*args)[1])

    outs, _, seconds = _chunked(fn, plan.mesh, idx["method"].size, chunk, args_for)
    return jax.tree.map(lambda *xs: np.concatenate(xs), *outs), seconds


def main() -> None:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--iterations", type=int, default=5)
    p.add_argument("--out")
    a = p.parse_args()
    kw = dict(
        changes=2, seeds=1, iterations=a.iterations, pretrain_iterations=a.iterations, lr_grid=()
    )
    res = {"config": {**kw, "horizon": 100, "batch_episodes": 20}, "jax": jax.__version__}
    with tempfile.TemporaryDirectory() as d:
        nav1 = sweep._prepare(
            get_suite("nav-I", **kw), f"{d}/1", None, None, None, None, None, None
        )
        nav3 = sweep._prepare(
            get_suite("nav-III", **kw), f"{d}/3", None, None, None, None, None, None
        )
    n = nav1.plan.index["method"].size
    out = {}
    for env in ("nav-I", "nav-III"):
        ready, programs = nav1.embedded(env), sweep.programs_for(nav1.plan, env)
        theta, curves = _pretrain_all(ready, programs)
        met, _ = _adapt(ready, programs, theta, n)
        out[env] = (theta, curves, met)
    a1, a3 = out["nav-I"], out["nav-III"]
    res["type_I_in_type_III_program"] = {
        "runs": int(n),
        "pretrained_params_max_abs_diff": _max_diff(a1[0], a3[0]),
        "pretrain_curves_max_abs_diff": _max_diff(a1[1], a3[1]),
        "adaptation_metrics_max_abs_diff": _max_diff(a1[2], a3[2]),
    }
    print("Type I in Type III's program:", res["type_I_in_type_III_program"], flush=True)
    programs = sweep.programs_for(nav3.plan)
    theta, _ = _pretrain_all(nav3, programs)
    by_chunk = {}
    for chunk in (16, 32, 7):
        t0 = time.time()
        met, _ = _adapt(nav3, programs, theta, chunk)
        by_chunk[chunk] = (met.avg_return, time.time() - t0)
    res["batch_size"] = {
        f"chunk_{c}_vs_16_avg_return_max_abs_diff": _max_diff(by_chunk[c][0], by_chunk[16][0])
        for c in (32, 7)
    }
    print("nav-III adaptation by chunk size:", res["batch_size"], flush=True)
    if a.out:
        with open(a.out, "w") as f:
            json.dump(res, f, indent=2)


if __name__ == "__main__":
    main()
