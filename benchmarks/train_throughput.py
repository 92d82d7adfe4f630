"""Training-loop throughput vs raw MJX stepping of the same env, batch and device.

    python benchmarks/train_throughput.py --envs reacher-I,hopper --runs 64 --episodes 50 --out t.json

``train``: env-steps/s of ``jit(vmap(adapt))`` over ``runs`` runs of ``episodes`` episodes
(REINFORCE for Reacher, TRPO for locomotion as in the suites), timed after compiling.
``raw``: env-steps/s of random-action stepping with batch ``runs x episodes``
(:mod:`benchmarks.mjx_throughput`). ``overhead`` = raw / train - 1 (target <= 0.3).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import jax

sys.path.insert(0, os.path.dirname(__file__))
import mjx_throughput  # noqa: E402

from irljax import make_adapt, make_method  # noqa: E402
from irljax.suites import get_suite  # noqa: E402
from irljax.sweep import train_config  # noqa: E402
from irljax.train import init_policy  # noqa: E402


def train_rate(name: str, runs: int, episodes: int, iterations: int) -> dict:
    import envs

    suite = get_suite(name, batch_episodes=episodes, iterations=iterations)
    cfg = train_config(suite)
    env = envs.make(name)
    adapt = jax.jit(jax.vmap(make_adapt(cfg), in_axes=(0, 0, None, None)))
    keys = jax.random.split(jax.random.key(0), runs)
    params = jax.vmap(env.sample_params)(jax.random.split(jax.random.key(1), runs))
    theta = init_policy(cfg, jax.random.key(2))
    method = make_method("proposed", suite.suite_kind)
    t0 = time.perf_counter()
    jax.block_until_ready(adapt(keys, params, theta, method))
    compile_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    jax.block_until_ready(adapt(keys, params, theta, method))
    run_s = time.perf_counter() - t0
    steps = runs * episodes * iterations * env.horizon
    return {
        "train_compile_plus_run_s": compile_s,
        "train_run_s": run_s,
        "train_env_steps_per_s": steps / run_s,
        "learner": cfg.learner,
    }


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--envs", default="reacher-I,swimmer,hopper,halfcheetah")
    ap.add_argument("--runs", type=int, default=64)
    ap.add_argument("--episodes", type=int, default=50)
    ap.add_argument("--iterations", type=int, default=5)
    ap.add_argument("--out", default="benchmarks/train_throughput.json")
    a = ap.parse_args()
    rows = []
    for name in a.envs.split(","):
        raw = mjx_throughput.measure(name, a.runs * a.episodes, 100, 2, {})
        tr = train_rate(name, a.runs, a.episodes, a.iterations)
        row = {
            "env": name,
            "batch_envs": a.runs * a.episodes,
            "raw_env_steps_per_s": raw["env_steps_per_s"],
            **tr,
        }
        row["overhead"] = row["raw_env_steps_per_s"] / row["train_env_steps_per_s"] - 1
        rows.append(row)
        print(json.dumps(row), flush=True)
    dev = jax.devices()[0]
    with open(a.out, "w") as f:
        json.dump(
            {
                "device": f"{dev.platform} {dev.device_kind}",
                "date": time.strftime("%Y-%m-%d"),
                "rows": rows,
            },
            f,
            indent=2,
        )


if __name__ == "__main__":
    main()
