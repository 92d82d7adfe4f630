"""Training-loop throughput vs raw MJX stepping of the same env, batch and device.

    python benchmarks/train_throughput.py --envs reacher-I,hopper --runs 64 --episodes 50 --out t.json
    python benchmarks/train_throughput.py --sweep-batch --changes 20 --seeds 1 \\
        --methods random,pretrained,prpg,proposed,proposed-ref --profiles public-code,paper

``--sweep-batch``: the batch is the one the sweep compiles for that suite (every run of
one chunk x m episodes; :func:`irljax.plan.auto_chunk_size`, or ``--chunk-size``), with
the suite's own variants as the method axis (so TRPO's while loops run as they do in the
sweep). Per env:

* ``raw``: env-steps/s of random-action stepping at batch ``runs x episodes``
  (:mod:`mjx_throughput`);
* ``train``: env-steps/s of the sweep's program (``jit(shard_map(vmap(adapt)))``, one
  rollout per iteration: ``target_eval_iterations = 0``), timed after compiling;
* ``rollout`` (envs in ``--split-envs``): the same rollouts (policy forward pass + env
  step, the loop's sampling) without the update, so ``update_share = 1 - rollout_s /
  train_s`` tells where the time goes;
* ``ratio`` = train / raw (target >= 0.7).

Rows are printed and written as they finish, so a run stopped at a time limit keeps them.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import jax
import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
import mjx_throughput  # noqa: E402

from irljax.policy import distribution  # noqa: E402
from irljax.rollout import rollout  # noqa: E402
from irljax.sharding import make_mesh, put_sharded, sharded_vmap  # noqa: E402
from irljax.suites import get_suite  # noqa: E402
from irljax.sweep import auto_chunk_size, method_table, train_config  # noqa: E402
from irljax.train import init_policy, make_adapt, make_env, policy_network  # noqa: E402

SUITE_OF_ENV = {"reacher-I": "reacher-I", "swimmer": "swimmer", "hopper": "hopper"}


def _time(fn, *args) -> tuple[float, float]:
    """(compile + first call seconds, best of two timed calls)."""
    t0 = time.perf_counter()
    jax.block_until_ready(fn(*args))
    first = time.perf_counter() - t0
    best = float("inf")
    for _ in range(2):
        t0 = time.perf_counter()
        jax.block_until_ready(fn(*args))
        best = min(best, time.perf_counter() - t0)
    return first, best


def suite_for(name: str, a) -> object:
    ov = dict(iterations=a.iterations)
    if a.episodes:
        ov["batch_episodes"] = a.episodes
    if a.sweep_batch:
        ov.update(changes=a.changes, seeds=a.seeds)
        if a.methods:
            ov["methods"] = tuple(a.methods.split(","))
        if a.profiles:
            ov["profiles"] = tuple(a.profiles.split(","))
    return get_suite(SUITE_OF_ENV.get(name, name), **ov)


def measure_env(name: str, a) -> dict:
    suite = suite_for(name, a)
    mesh = make_mesh()
    n_dev = mesh.devices.size
    methods, _ = method_table(suite)
    n_var = int(np.shape(methods.lr)[0])
    if a.sweep_batch:
        n_runs = n_var * suite.changes * suite.seeds
        runs = a.chunk_size or auto_chunk_size(suite, n_dev, mesh.devices.flat[0].platform, n_runs)
    else:
        runs = a.runs
    runs = int(np.ceil(runs / n_dev) * n_dev)
    m = suite.batch_episodes
    cfg = train_config(suite, target_eval_iterations=0)
    env = make_env(suite.env)
    horizon = cfg.horizon or env.horizon
    steps = runs * m * horizon * cfg.iterations

    raw = mjx_throughput.measure(suite.env, runs * m, horizon, 2, {})

    keys = jax.random.split(jax.random.key(0), runs)
    params = jax.vmap(env.sample_params)(jax.random.split(jax.random.key(1), runs))
    theta = jax.vmap(lambda k: init_policy(cfg, k))(jax.random.split(jax.random.key(2), runs))
    sel = np.arange(runs) % n_var
    meth = jax.tree.map(lambda x: np.asarray(x)[sel], methods)
    args = put_sharded((keys, params, theta, meth), mesh)
    train = sharded_vmap(make_adapt(cfg), mesh)
    train_first, train_s = _time(train, *args)

    net = policy_network(cfg, env)

    def sample_only(key, env_params, net_params, method):
        def body(carry, k):
            b = rollout(
                env,
                lambda p, o: distribution(net, p, o, method.tanh_mean),
                k,
                env_params,
                net_params,
                False,
                m,
                horizon,
                method.normalize_actions,
            )
            return carry + b.rewards.sum(), None

        total, _ = jax.lax.scan(body, jax.numpy.float32(0.0), jax.random.split(key, cfg.iterations))
        return total

    split = name in a.split_envs.split(",")
    if split:
        roll_first, roll_s = _time(sharded_vmap(sample_only, mesh), *args)
    dev = jax.devices()[0]
    row = {
        "env": name,
        "suite": suite.name,
        "learner": cfg.learner,
        "runs": runs,
        "episodes": m,
        "batch_envs": runs * m,
        "iterations": cfg.iterations,
        "device": f"{dev.platform} {dev.device_kind}",
        "raw_env_steps_per_s": raw["env_steps_per_s"],
        "raw_compile_s": raw["compile_s"],
        "train_env_steps_per_s": steps / train_s,
        "train_run_s": train_s,
        "train_compile_plus_run_s": train_first,
        "ratio": (steps / train_s) / raw["env_steps_per_s"],
    }
    if split:
        row.update(
            rollout_env_steps_per_s=steps / roll_s,
            rollout_run_s=roll_s,
            rollout_compile_plus_run_s=roll_first,
            rollout_ratio=(steps / roll_s) / raw["env_steps_per_s"],
            update_share=max(0.0, 1.0 - roll_s / train_s),
        )
    return row


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--envs", default="reacher-I,swimmer,hopper,halfcheetah")
    ap.add_argument("--runs", type=int, default=64, help="runs (without --sweep-batch)")
    ap.add_argument("--episodes", type=int, default=None, help="m (default: the suite's)")
    ap.add_argument("--iterations", type=int, default=3)
    ap.add_argument("--sweep-batch", action="store_true", help="the sweep's own chunk batch")
    ap.add_argument("--changes", type=int, default=20)
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--methods", default=None)
    ap.add_argument("--profiles", default=None)
    ap.add_argument("--chunk-size", type=int, default=None)
    ap.add_argument(
        "--split-envs", default="", help="envs whose rollouts are also timed alone (comma-sep.)"
    )
    ap.add_argument("--out", default="benchmarks/train_throughput.json")
    a = ap.parse_args(argv)
    dev = jax.devices()[0]
    out = {
        "device": f"{dev.platform} {dev.device_kind}",
        "jax": jax.__version__,
        "date": time.strftime("%Y-%m-%d"),
        "argv": sys.argv[1:] if argv is None else list(argv),
        "rows": [],
    }
    os.makedirs(os.path.dirname(os.path.abspath(a.out)), exist_ok=True)
    for name in a.envs.split(","):
        row = measure_env(name.strip(), a)
        out["rows"].append(row)
        print(json.dumps(row), flush=True)
        with open(a.out + ".tmp", "w") as f:
            json.dump(out, f, indent=2)
        os.replace(a.out + ".tmp", a.out)


if __name__ == "__main__":
    main()
