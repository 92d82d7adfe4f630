"""Diagnostics of rwr1 in the drifting nav-III stream (issue 12; the record is
benchmarks/results/sequence-cpu/rwr1-drift.md). Reduced CPU configuration of that folder's
README: nav-III, 10 changes, 20 iterations a segment, m = 20, H = 30, pretraining 30.

  python benchmarks/rwr1_drift.py run [--profiles corrected] [--trigger detect] [--drift 0]
      [--horizon 50] [--method-lr 0.001] [--freeze-puddles] [--normalise-rwr1]
  python benchmarks/rwr1_drift.py layouts    # start/goal inside puddles along the drift
  python benchmarks/rwr1_drift.py frozen     # a fresh policy's batch at chosen iterations

``run`` drives one stream per method (seed ``--seed-index``) with the sweep's envs, keys
and pretrained policies, and prints where each first goes non-finite, the largest
RWR-1 beta (``mean_weight_max``: the best episode's lambda is beta) and gradient norm.
"""

from __future__ import annotations

import argparse
import pathlib

import jax
import jax.numpy as jnp
import numpy as np

from envs.point import puddle_hit
from irljax import estimators as E
from irljax.cli import _suite_from_args
from irljax.policy import distribution
from irljax.rollout import rollout
from irljax.sequence_plan import SequenceSpec, plan_sequence, run_keys, sequence_params
from irljax.sequence_run import _pretrain
from irljax.stream import env_at, make_stream, make_stream_params
from irljax.train import TrainConfig, init_policy, make_env, policy_network

PH = {"ph_lambda": 8.0, "ph_delta": 0.3}


def _suite(a, profiles, methods=None):
    ns = argparse.Namespace(
        changes=1,
        seeds=a.seed_index + 1,
        iterations=a.iters,
        pretrain_iterations=a.pre,
        profiles=profiles,
        batch_episodes=None,
        methods=methods,
        seed=None,
    )
    return _suite_from_args("nav-III", ns)


def cmd_run(a):
    if a.normalise_rwr1:  # RWR's weighted regression: the weights' scale cancels
        plain = E.rwr_transform

        def normalised(returns, kind, exploration):
            lam = plain(returns, kind, exploration)
            return jnp.where(kind == E.WEIGHT_RWR1, lam / lam.mean(), lam)

        E.rwr_transform = normalised  # learning_signal looks it up when traced
    suite = _suite(a, a.profiles, a.methods)
    spec = SequenceSpec(
        kind="stream",
        n_changes=a.n,
        drift=bool(a.drift),
        triggers=(a.trigger,),
        ph=tuple(PH.items()),
    )
    out = pathlib.Path(a.out) / f"{a.profiles}-h{a.horizon}-p{a.pre}-n{a.n}-i{a.iters}"
    plan = plan_sequence(suite, spec, out, config_overrides={"horizon": a.horizon})
    envs = jax.tree.map(np.asarray, sequence_params(plan.suite, plan.n_envs, plan.env_overrides))
    theta, _ = _pretrain(plan, envs, False)
    stream = jax.jit(make_stream(plan.cfg, plan.period, plan.n_envs))
    sp = make_stream_params(a.trigger, bool(a.drift), **PH)
    idx = plan.index
    keys = run_keys(plan.suite, idx["sequence"], idx["seed"])
    for r in np.nonzero(idx["seed"] == a.seed_index)[0]:
        v = plan.variants[idx["method"][r]]
        env_seq = jax.tree.map(lambda x, r=r: x[idx["ps"][r]], envs)
        if a.freeze_puddles:  # puddles hold layout 0's places, only the goal drifts
            c = env_seq.puddle_centers
            env_seq = env_seq.replace(puddle_centers=np.broadcast_to(c[:1], c.shape).copy())
        init = jax.tree.map(lambda x, r=r: x[idx["ps"][r]], theta)
        meth = jax.tree.map(lambda x, r=r: x[idx["method"][r]], plan.methods)
        if a.method_lr is not None:
            meth = meth.replace(lr=jnp.float32(a.method_lr))
        m = stream(keys[r], env_seq, init, meth, sp).metrics
        fin, beta, grad = (np.asarray(x) for x in (m.finite, m.mean_weight_max, m.grad_norm))
        first = int(np.argmin(fin)) if not fin.all() else -1
        print(
            f"{v.profile:11s} {v.label:10s} drift={a.drift} {a.trigger:9s} "
            f"first non-finite {first:4d}  max weight {np.nanmax(beta):.3g}  "
            f"max grad norm {np.nanmax(grad):.3g}  iterations with weight > 100: "
            f"{np.nonzero(beta > 100)[0][:8].tolist()}",
            flush=True,
        )


def _layout_seq(a, row):
    suite = _suite(a, "public-code,corrected")
    envs = sequence_params(suite, a.n + 1)  # the same layouts under both profiles
    return jax.tree.map(lambda x: x[row], envs)


def cmd_layouts(a):
    seq = _layout_seq(a, 0)
    env = make_env("nav-III")
    grid = np.stack(np.meshgrid(*[np.linspace(-0.1, 0.1, 21)] * 2), -1).reshape(-1, 2)
    projections = [("as sampled, linear", None)]
    if hasattr(env, "project_params"):
        projections.append(("projected", env.project_params))
    for name, project in projections:
        at = jax.jit(lambda t, project=project: env_at(seq, t, a.iters, jnp.float32(1.0), project))
        start = goal = enclosed = 0
        step, prev = 0.0, None
        for t in range((a.n + 1) * a.iters):
            e = at(jnp.int32(t))
            start += bool(puddle_hit(e.start, e))
            goal += bool(puddle_hit(e.goal, e))
            enclosed += bool(np.all(np.asarray(puddle_hit(jnp.asarray(e.start + grid), e))))
            c = np.asarray(e.puddle_centers)
            if prev is not None and t % a.iters:
                step = max(step, float(np.abs(c - prev).max()))
            prev = c
        print(
            f"{name}: start inside a puddle {start}, goal inside a puddle {goal}, start "
            f"enclosed (every move rejected) {enclosed} of {(a.n + 1) * a.iters} iterations; "
            f"largest puddle step within a segment {step:.3f}"
        )


def cmd_frozen(a):
    env = make_env("nav-III")
    cfg = TrainConfig(env="nav-III", horizon=a.horizon)
    net = policy_network(cfg, env)
    seq = _layout_seq(a, 0)
    theta = init_policy(cfg, jax.random.key(0))
    for ctrl in (0.0, 0.01):  # public-code nav-III has no control cost, corrected 0.01
        for t in a.at:
            e = env_at(seq, jnp.int32(t), a.iters, jnp.float32(1.0)).replace(
                ctrl_cost=jnp.float32(ctrl)
            )
            b = rollout(
                env,
                lambda p, o: distribution(net, p, o, 0.0),
                jax.random.key(t),
                e,
                theta,
                False,
                20,
                a.horizon,
                0.0,
            )
            ret = np.asarray(b.rewards.sum(-1))
            moved = float(np.abs(np.asarray(b.obs) - np.asarray(e.start)).max())
            print(
                f"ctrl_cost {ctrl}: t={t:3d} returns {ret.mean():8.4f} +- {ret.std():.3g}, "
                f"RWR-1 beta {1 / (ret.std() + 1e-6):.3g}, farthest from the start {moved:.3g}"
            )


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("what", choices=("run", "layouts", "frozen"))
    p.add_argument("--profiles", default="public-code")
    p.add_argument("--methods", default="rwr1,rwr2,pretrained")
    p.add_argument("--trigger", default="blind")
    p.add_argument("--drift", type=int, default=1)
    p.add_argument("--n", type=int, default=10)
    p.add_argument("--iters", type=int, default=20)
    p.add_argument("--horizon", type=int, default=30)
    p.add_argument("--pre", type=int, default=30)
    p.add_argument("--seed-index", type=int, default=0)
    p.add_argument("--method-lr", type=float, help="the adapting methods' lr (not pretraining's)")
    p.add_argument("--freeze-puddles", action="store_true")
    p.add_argument("--normalise-rwr1", action="store_true")
    p.add_argument("--at", type=int, nargs="*", default=[30, 31, 145, 148])
    p.add_argument("--out", default="/tmp/rwr1-drift")
    a = p.parse_args()
    {"run": cmd_run, "layouts": cmd_layouts, "frozen": cmd_frozen}[a.what](a)


if __name__ == "__main__":
    main()
