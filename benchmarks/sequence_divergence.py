"""Why runs of a long sequence turn non-finite (RESULTS 6, the H100 sequence run).

    python benchmarks/sequence_divergence.py --suite nav-I --profile public-code \
        --methods pretrained,pr,proposed --n-changes 12 --seeds 2 [--set KEY=VALUE ...] \
        [--out FILE.csv]

Replays ``irljax sequence`` change by change in Python, with the same plan, pretrained
policies and random keys as :func:`irljax.sequence.make_sequence` (the same returns to
float32 rounding: tests/test_sequence_divergence.py), and records per run and change
what the sequence tables do not: the first non-finite iteration, the largest gradient
norm, the policy's log std (min, max) and the largest absolute weight of the mean head
after each change. ``--trace CHANGE`` prints every iteration of one change instead.
``--probe`` adds, per run and change, a fresh batch of the adapted policy on that change's
world (m episodes, the run's own action mapping): the fraction of action components
outside the policy's box (clipped by the env, so their noise does not change the
episode), the spread of the episodes' returns, and (navigation) the mean distance to the
goal at the start of the last step.
"""

from __future__ import annotations

import argparse
import pathlib
import tempfile

import jax
import jax.numpy as jnp
import numpy as np
import pandas as pd

from irljax.policy import distribution
from irljax.rollout import action_box, rollout
from irljax.sequence_plan import SequenceSpec, plan_sequence, run_keys, sequence_params
from irljax.sequence_run import _pretrain
from irljax.sharding import _take
from irljax.suites import get_suite
from irljax.train import make_adapt, make_env, policy_network


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--suite", default="nav-I")
    ap.add_argument("--profile", default="public-code")
    ap.add_argument("--methods", default="pretrained,pr,proposed")
    ap.add_argument("--n-changes", type=int, default=12)
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--iterations", type=int, default=None)
    ap.add_argument("--pretrain-iterations", type=int, default=None)
    ap.add_argument("--batch-episodes", type=int, default=None)
    ap.add_argument("--horizon", type=int, default=None)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--out", default=None)
    ap.add_argument(
        "--trace",
        type=int,
        default=None,
        metavar="CHANGE",
        help="also print every iteration's metrics of this change (1-based) and stop there",
    )
    ap.add_argument("--probe", action="store_true", help="also the clipping probe (docstring)")
    a = ap.parse_args(argv)
    kw = dict(profiles=(a.profile,), methods=tuple(a.methods.split(",")), changes=1)
    kw.update(seeds=a.seeds, lr_grid=())
    for k in ("iterations", "pretrain_iterations", "batch_episodes"):
        if getattr(a, k):
            kw[k] = getattr(a, k)
    suite = get_suite(a.suite, **kw)
    overrides = {k: float(v) for k, v in (x.split("=", 1) for x in a.set)} or None
    config = {"horizon": a.horizon} if a.horizon else None
    df = replay(suite, a.n_changes, overrides, config, a.trace, a.probe)
    if df is None:
        return 0
    with pd.option_context("display.width", 200, "display.max_rows", 500):
        print(df.to_string(index=False, float_format=lambda x: f"{x:.3g}"))
    if a.out:
        pathlib.Path(a.out).parent.mkdir(parents=True, exist_ok=True)
        df.to_csv(a.out, index=False)
    return 0


def replay(
    suite, n_changes: int, method_overrides=None, config_overrides=None, trace=None, probe=False
):
    """The per-run, per-change table of ``suite`` run as a sequence of ``n_changes``
    (None when ``trace`` printed a change's iterations instead; ``probe``: the clipping
    probe's columns, see the module docstring)."""
    spec = SequenceSpec(n_changes=n_changes)
    plan = plan_sequence(
        suite,
        spec,
        tempfile.mkdtemp(),
        method_overrides=method_overrides,
        config_overrides=config_overrides,
    )
    envs_ps = jax.tree.map(np.asarray, sequence_params(plan.suite, plan.n_envs, plan.env_overrides))
    theta, _ = _pretrain(plan, envs_ps, progress=False)
    idx = plan.index
    keys = run_keys(plan.suite, idx["sequence"], idx["seed"])
    adapt = jax.jit(jax.vmap(make_adapt(plan.cfg)))
    params = _take(theta, idx["ps"])
    methods = _take(plan.methods, idx["method"])
    envs_run = _take(envs_ps, idx["ps"])
    # make_sequence: k_adapt, k_eval = split(key); one key per change: split(k_adapt, n)
    k_change = jax.vmap(lambda k: jax.random.split(jax.random.split(k)[0], n_changes))(keys)
    labels = [v.label for v in plan.variants]
    probe_fn = _make_probe(plan.cfg) if probe else None
    k_probe = jax.random.split(jax.random.key(12345), n_changes)
    rows = []
    for c in range(n_changes):
        env_c = jax.tree.map(lambda x, c=c: x[:, c + 1], envs_run)  # M_0 was pretraining
        params, met = adapt(k_change[:, c], env_c, params, methods)
        if trace == c + 1:
            _print_trace(met, labels, idx)
            return None
        fin = np.asarray(met.finite)
        gn = np.asarray(met.grad_norm)
        log_std = np.asarray(params["params"]["log_std"])
        head = [k for k in params["params"] if k.startswith("Dense")][-1]
        w = np.abs(np.asarray(params["params"][head]["kernel"])).max(axis=(1, 2))
        extra = {}
        if probe_fn is not None:
            out = probe_fn(k_probe[c], env_c, params, methods)
            extra = {k: np.asarray(v) for k, v in out.items()}
        for r in range(fin.shape[0]):
            bad = np.flatnonzero(~fin[r])
            rows.append(
                dict(
                    method=labels[idx["method"][r]],
                    seed=int(idx["seed"][r]),
                    change=c + 1,
                    avg_return=float(np.asarray(met.avg_return)[r].mean()),
                    first_nonfinite=int(bad[0]) if bad.size else -1,
                    grad_norm_max=float(np.nanmax(gn[r])) if np.isfinite(gn[r]).any() else np.nan,
                    log_std_min=float(log_std[r].min()),
                    log_std_max=float(log_std[r].max()),
                    head_w_max=float(w[r]),
                    **{k: float(v[r]) for k, v in extra.items()},
                )
            )
    return pd.DataFrame(rows)


def _make_probe(cfg):
    """``(key, env_params, net_params, methods) -> dict`` over runs: the clipping probe."""
    env = make_env(cfg.env)
    horizon = cfg.horizon or env.horizon
    net = policy_network(cfg, env)
    m = cfg.batch_episodes

    def one(key, env_params, net_params, method):
        def policy_fn(p, obs):
            return distribution(net, p, obs, method.tanh_mean)

        b = rollout(env, policy_fn, key, env_params, net_params, False, m, horizon,
                    method.normalize_actions)  # fmt: skip
        low, high = action_box(env, method.normalize_actions)
        outside = ((b.actions < low) | (b.actions > high)).astype(jnp.float32)
        alive = b.mask[..., None]
        returns = (b.rewards * b.mask).sum(-1)
        # navigation worlds only (observation = position): the distance to the goal at
        # the last step's start (obs is the observation before each step; an episode
        # that ended early is frozen at its end)
        if hasattr(env_params, "goal"):
            dist = jnp.linalg.norm(b.obs[:, -1, :2] - env_params.goal, axis=-1).mean()
        else:
            dist = jnp.float32(jnp.nan)
        return dict(
            clipped_frac=(outside * alive).sum() / (alive.sum() * outside.shape[-1]),
            return_std=returns.std(),
            final_dist=dist,
        )

    return jax.jit(jax.vmap(one, in_axes=(None, 0, 0, 0)))


def _print_trace(met, labels, idx) -> None:
    fields = ("avg_return", "behaviour_return", "grad_norm", "mean_weight_max", "episode_length")
    rows = []
    for r in range(np.asarray(met.finite).shape[0]):
        for j in range(np.asarray(met.finite).shape[1]):
            row = dict(method=labels[idx["method"][r]], seed=int(idx["seed"][r]), iteration=j)
            row.update({f: float(np.asarray(getattr(met, f))[r, j]) for f in fields})
            row["finite"] = bool(np.asarray(met.finite)[r, j])
            rows.append(row)
    with pd.option_context("display.width", 200, "display.max_rows", 5000):
        print(pd.DataFrame(rows).to_string(index=False, float_format=lambda x: f"{x:.4g}"))


if __name__ == "__main__":
    raise SystemExit(main())
