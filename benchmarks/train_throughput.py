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
* ``ratio`` = train / raw (target >= 0.7);
* ``trpo_parts`` (``--trpo-parts``, TRPO envs): one TRPO step on a random batch of the
  sweep's shape, timed whole and by piece (the surrogate's gradient, one Fisher-vector
  product as :func:`irljax.trpo.fisher_vector_product` computes it, and the same
  product in Gauss-Newton form from one ``jax.linearize`` of the policy, checked equal),
  to show where the update spends its time.

Rows are printed and written as they finish, so a run stopped at a time limit keeps them.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import jax
import jax.numpy as jnp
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


def _first(fn) -> float:
    """Seconds of the first call (compile included)."""
    t0 = time.perf_counter()
    jax.block_until_ready(fn())
    return time.perf_counter() - t0


def _interleaved(fns: dict, rounds: int) -> dict:
    """Best seconds of each zero-argument program over ``rounds`` rounds that call every
    program once in turn: on a shared machine every program sees the same load."""
    best = {k: float("inf") for k in fns}
    for _ in range(rounds):
        for k, fn in fns.items():
            t0 = time.perf_counter()
            jax.block_until_ready(fn())
            best[k] = min(best[k], time.perf_counter() - t0)
    return best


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

    raw_fn = mjx_throughput.make_program(env, runs * m, horizon)
    raw_key = jax.random.key(3)

    keys = jax.random.split(jax.random.key(0), runs)
    params = jax.vmap(env.sample_params)(jax.random.split(jax.random.key(1), runs))
    theta = jax.vmap(lambda k: init_policy(cfg, k))(jax.random.split(jax.random.key(2), runs))
    sel = np.arange(runs) % n_var
    meth = jax.tree.map(lambda x: np.asarray(x)[sel], methods)
    args = put_sharded((keys, params, theta, meth), mesh)
    train = sharded_vmap(make_adapt(cfg), mesh)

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
    fns = {"raw": lambda: raw_fn(raw_key), "train": lambda: train(*args)}
    if split:
        roll = sharded_vmap(sample_only, mesh)
        fns["rollout"] = lambda: roll(*args)
    first = {k: _first(f) for k, f in fns.items()}
    best = _interleaved(fns, a.rounds)
    raw_rate = runs * m * horizon / best["raw"]
    train_s = best["train"]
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
        "raw_env_steps_per_s": raw_rate,
        "raw_compile_plus_run_s": first["raw"],
        "train_env_steps_per_s": steps / train_s,
        "train_run_s": train_s,
        "train_compile_plus_run_s": first["train"],
        "ratio": (steps / train_s) / raw_rate,
        "timing": f"best of {a.rounds} interleaved rounds",
    }
    if split:
        roll_s = best["rollout"]
        row.update(
            rollout_env_steps_per_s=steps / roll_s,
            rollout_run_s=roll_s,
            rollout_compile_plus_run_s=first["rollout"],
            rollout_ratio=(steps / roll_s) / raw_rate,
            update_share=max(0.0, 1.0 - roll_s / train_s),
        )
    return row


def trpo_parts(name: str, runs: int, m: int, horizon: int, repeats: int = 3) -> dict:
    """Milliseconds of the pieces of one vmapped TRPO step (``runs`` runs of ``m x
    horizon`` samples, the suite's policy network and TRPO settings), on random data."""
    from jax.flatten_util import ravel_pytree

    from irljax import trpo
    from irljax.policy import GaussianMLP, gaussian_kl, gaussian_logp, init_params

    env = make_env(name)
    obs_size, act_size = env.obs_size, env.action_size
    net = GaussianMLP(act_size, (100, 100))
    cfg = trpo.TRPOConfig(max_kl=1e-3, damping=1e-2, cg_iters=10, ls_steps=10)

    def problem(key):
        k1, k2, k3, k4 = jax.random.split(key, 4)
        theta = init_params(net, k1, obs_size, 1.0, 0.0)
        obs = jax.random.normal(k2, (m, horizon, obs_size))
        act = jax.random.normal(k3, (m, horizon, act_size))
        coef = jax.random.normal(k4, (m, horizon))
        mean0, log_std0 = distribution(net, theta, obs, 1.0)
        logp0 = gaussian_logp(mean0, log_std0, act)

        def surrogate(p):
            mean, log_std = distribution(net, p, obs, 1.0)
            return jnp.sum(jnp.exp(gaussian_logp(mean, log_std, act) - logp0) * coef)

        def kl(p):
            mean, log_std = distribution(net, p, obs, 1.0)
            return gaussian_kl(mean0, log_std0, mean, log_std).mean()

        return theta, obs, surrogate, kl

    def gauss_newton_fvp(theta, obs):
        (mean, log_std), lin = jax.linearize(lambda p: distribution(net, p, obs, 1.0), theta)
        transpose = jax.linear_transpose(lin, theta)
        _, unravel = ravel_pytree(theta)
        n = mean.shape[0] * mean.shape[1]

        def fvp(v):
            d_mean, d_log_std = lin(unravel(v))
            (g,) = transpose((d_mean * jnp.exp(-2.0 * log_std) / n, 2.0 * d_log_std))
            return ravel_pytree(g)[0] + cfg.damping * v

        return fvp

    def piece(which):
        def f(key):
            theta, obs, surrogate, kl = problem(key)
            v = ravel_pytree(theta)[0]
            if which == "setup":
                return surrogate(theta)
            if which == "grad":
                return ravel_pytree(jax.grad(surrogate)(theta))[0].sum()
            if which == "fvp":
                return trpo.fisher_vector_product(kl, theta, cfg.damping)(v).sum()
            if which == "gn_fvp":
                return gauss_newton_fvp(theta, obs)(v).sum()
            if which == "gn_error":
                a = trpo.fisher_vector_product(kl, theta, cfg.damping)(v)
                return jnp.abs(gauss_newton_fvp(theta, obs)(v) - a).max() / jnp.abs(a).max()
            new, info = trpo.trpo_step(theta, surrogate, kl, cfg)
            return ravel_pytree(new)[0].sum() + info.num_backtracks

        return jax.jit(jax.vmap(f))

    keys = jax.random.split(jax.random.key(0), runs)
    fns = {w: piece(w) for w in ("setup", "grad", "fvp", "gn_fvp", "trpo_step")}
    for f in fns.values():
        jax.block_until_ready(f(keys))
    best = _interleaved({w: (lambda f=f: f(keys)) for w, f in fns.items()}, repeats)
    setup = best["setup"]
    ms = {f"{w}_ms": 1e3 * t for w, t in best.items()}
    # minus the shared setup (random batch + one forward pass)
    net_ms = {f"{w}_net_ms": 1e3 * max(best[w] - setup, 0.0) for w in ("grad", "fvp", "gn_fvp")}
    step_net = max(best["trpo_step"] - setup, 1e-9)
    return {
        **ms,
        **net_ms,
        "trpo_step_net_ms": 1e3 * step_net,
        "fvp_share_of_step": (cfg.cg_iters + 1) * max(best["fvp"] - setup, 0.0) / step_net,
        "gn_fvp_relative_error": float(np.max(np.asarray(piece("gn_error")(keys)))),
        "runs": runs,
        "samples_per_run": m * horizon,
    }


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
    ap.add_argument("--rounds", type=int, default=3, help="interleaved timing rounds")
    ap.add_argument("--trpo-parts", action="store_true", help="time the TRPO step's pieces")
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
        if a.trpo_parts and row["learner"] == "trpo":
            row["trpo_parts"] = trpo_parts(row["suite"], row["runs"], row["episodes"], 100)
        out["rows"].append(row)
        print(json.dumps(row), flush=True)
        with open(a.out + ".tmp", "w") as f:
            json.dump(out, f, indent=2)
        os.replace(a.out + ".tmp", a.out)


if __name__ == "__main__":
    main()
