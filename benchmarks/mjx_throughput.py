"""Raw MJX env-steps/s of each MJX environment: a batch of random environments
(``sample_params``) runs ``horizon`` steps of uniform random actions in one jitted
``vmap``-of-``lax.scan`` program. Compile time is measured separately; the run time is
the best of ``--repeats`` calls. Writes a JSON file.

    python benchmarks/mjx_throughput.py --batch 4096 --horizon 100 --out mjx.json
    python benchmarks/mjx_throughput.py --envs halfcheetah --iterations 1 --ls-iterations 4
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run from a checkout

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402

import envs  # noqa: E402

MJX_ENVS = ["reacher-I", "reacher-II", "reacher-III", "swimmer", "hopper", "halfcheetah"]


def make_program(env, batch: int, horizon: int):
    """A jitted ``key -> (sum of rewards [B], all finite [])`` running B x horizon steps."""

    def episode(key):
        k_p, k_r, k_a = jax.random.split(key, 3)
        params = env.sample_params(k_p)
        _, state = env.reset(k_r, params)
        low, high = env.action_space.low, env.action_space.high

        def body(carry, k):
            state, ret, finite = carry
            a = jax.random.uniform(k, low.shape, minval=low, maxval=high)
            obs, state, r, _, _ = env.step(k, state, a, params)
            return (state, ret + r, finite & jnp.all(jnp.isfinite(obs))), None

        init = (state, jnp.float32(0.0), jnp.bool_(True))
        (_, ret, finite), _ = jax.lax.scan(body, init, jax.random.split(k_a, horizon))
        return ret, finite

    def run(key):
        ret, finite = jax.vmap(episode)(jax.random.split(key, batch))
        return ret, jnp.all(finite)

    return jax.jit(run)


def measure(name: str, batch: int, horizon: int, repeats: int, env_kwargs: dict) -> dict:
    env = envs.make(name, **env_kwargs)
    fn = make_program(env, batch, horizon)
    key = jax.random.key(0)
    t0 = time.perf_counter()
    compiled = fn.lower(key).compile()
    compile_s = time.perf_counter() - t0
    jax.block_until_ready(compiled(key))  # warm-up
    times = []
    for i in range(repeats):
        k = jax.random.key(i + 1)
        t0 = time.perf_counter()
        ret, finite = jax.block_until_ready(compiled(k))
        times.append(time.perf_counter() - t0)
    best = min(times)
    return {
        "env": name,
        "batch": batch,
        "horizon": horizon,
        "n_frames": env.n_frames,
        "solver_iterations": int(env.sys.opt.iterations),
        "ls_iterations": int(env.sys.opt.ls_iterations),
        "compile_s": compile_s,
        "run_s": times,
        "env_steps_per_s": batch * horizon / best,
        "physics_steps_per_s": batch * horizon * env.n_frames / best,
        "mean_return": float(jnp.mean(ret)),
        "finite": bool(finite),
    }


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--batch", type=int, default=1024, help="parallel environments")
    ap.add_argument("--horizon", type=int, default=100, help="steps per environment")
    ap.add_argument("--envs", default=",".join(MJX_ENVS), help="comma-separated env ids")
    ap.add_argument("--repeats", type=int, default=3, help="timed calls (best is reported)")
    ap.add_argument("--iterations", type=int, default=None, help="override opt.iterations")
    ap.add_argument("--ls-iterations", type=int, default=None, help="override opt.ls_iterations")
    ap.add_argument("--out", default="mjx_throughput.json", help="output JSON path")
    args = ap.parse_args(argv)

    env_kwargs = {}
    if args.iterations is not None:
        env_kwargs["solver_iterations"] = args.iterations
    if args.ls_iterations is not None:
        env_kwargs["ls_iterations"] = args.ls_iterations
    names = [n.strip() for n in args.envs.split(",") if n.strip()]
    dev = jax.devices()[0]
    results = []
    for name in names:
        res = measure(name, args.batch, args.horizon, args.repeats, env_kwargs)
        results.append(res)
        print(
            f"{name:12s} {res['env_steps_per_s']:>12,.0f} env-steps/s  "
            f"(compile {res['compile_s']:.1f}s, iters {res['solver_iterations']}/"
            f"{res['ls_iterations']}, finite={res['finite']})",
            flush=True,
        )
    out = {
        "device": f"{dev.platform}:{getattr(dev, 'device_kind', '')}",
        "jax": jax.__version__,
        "python": platform.python_version(),
        "batch": args.batch,
        "horizon": args.horizon,
        "results": results,
    }
    try:
        import mujoco

        out["mujoco"] = mujoco.__version__
    except ImportError:  # pragma: no cover
        pass
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(out, indent=2))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
