"""Parity with the authors' code: the ``public-code`` profile on the authors' demo changes.

The authors' scripts (navigation_v1/v2/v3.sh in HeyuanMingong/irl_cs) pretrain on one
task and fine-tune every method on another; their repo stores one trial per method
(output/navi_v*/*.npy, summarised in ``benchmarks/parity/authors_demos.json``). Here the
same two tasks run under our ``public-code`` profile with ``--seeds`` seeds (a fresh
pretraining per seed), and each method's mean return over all iterations is compared
with the authors' stored one: within 2 s.e. of our seed mean, or not.

    python benchmarks/parity.py --types I,II,III --seeds 8 --out benchmarks/results/parity
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np

ROOT = pathlib.Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from irljax import methods as M  # noqa: E402
from irljax import profiles as P  # noqa: E402
from irljax.report.paper import AUTHORS_METHOD_FILES  # noqa: E402
from irljax.sweep import env_with_overrides  # noqa: E402
from irljax.train import TrainConfig, init_policy_shapes, make_adapt, make_env  # noqa: E402

# (env, authors' output folder, pretrain task, fine-tune task, iterations), from the
# authors' navigation_v1/v2/v3.sh. Type II/III tasks: small, medium, large puddle centres
# (+ goal for Type III).
DEMOS = {
    "I": ("nav-I", "navi_v1", dict(goal=[0.25, 0.25]), dict(goal=[0.0, -0.25]), 100),
    "II": (
        "nav-II",
        "navi_v2",
        dict(puddle_centers=[[-0.3, 0.2], [0.25, 0.25], [0.1, -0.1]]),
        dict(puddle_centers=[[0.2, -0.2], [-0.35, -0.25], [0.0, 0.2]]),
        500,
    ),
    "III": (
        "nav-III",
        "navi_v3",
        dict(puddle_centers=[[-0.25, 0.25], [0.0, -0.25], [0.25, 0.25]], goal=[0.5, 0.5]),
        dict(puddle_centers=[[0.0, -0.25], [0.25, 0.0], [-0.25, -0.25]], goal=[0.0, -0.5]),
        100,
    ),
}
# our method name -> the authors' output file
METHODS = AUTHORS_METHOD_FILES


def demo_params(t: str):
    env_name, _, pre, new, _ = DEMOS[t]
    env = make_env(env_name)
    prof = P.get_profile("public-code")
    ov = P.env_overrides(prof, env_name)
    base = env.default_params()
    prev = base.replace(**{k: jnp.asarray(v, jnp.float32) for k, v in pre.items()})
    nxt = base.replace(**{k: jnp.asarray(v, jnp.float32) for k, v in new.items()})
    return env_with_overrides(prev, ov), env_with_overrides(nxt, ov)


def run_type(t: str, seeds: int, seed: int = 0, params=None) -> dict:
    """The public-code profile's six methods on one change: ``params`` (prev, new), by
    default the authors' demo of Type ``t``; one fresh pretraining per seed."""
    env_name, _, _, _, iters = DEMOS[t]
    prof = P.get_profile("public-code")
    prev, new = demo_params(t) if params is None else params
    pre_len = P.pretrain_iterations(prof, env_name)
    cfg = TrainConfig(env=env_name, iterations=iters, batch_episodes=20)
    pre_cfg = cfg.replace(iterations=pre_len)
    scratch = M.from_values(P.method_values(prof, env_name, "scratch", "navigation"))
    methods = M.stack_methods(
        [M.from_values(P.method_values(prof, env_name, m, "navigation")) for m in METHODS]
    )
    key = jax.random.key(seed)
    k_pre, k_ad = jax.random.split(key)
    t0 = time.time()
    pretrain = jax.jit(jax.vmap(make_adapt(pre_cfg), in_axes=(0, None, None, None)))
    dummy = init_policy_shapes(cfg)
    theta, pre_met = pretrain(jax.random.split(k_pre, seeds), prev, dummy, scratch)
    adapt = jax.vmap(  # methods x seeds
        jax.vmap(make_adapt(cfg), in_axes=(0, None, 0, None)), in_axes=(None, None, None, 0)
    )
    _, met = jax.jit(adapt)(jax.random.split(k_ad, seeds), new, theta, methods)
    ret = np.asarray(met.avg_return)  # [methods, seeds, J]
    wall = time.time() - t0
    scores = ret.mean(-1)
    return {
        "env": env_name,
        "iterations": iters,
        "pretrain_iterations": pre_len,
        "seeds": seeds,
        "wall_seconds": wall,
        "pretrain_final_return": float(np.asarray(pre_met.avg_return)[:, -10:].mean()),
        "methods": {
            m: {
                "mean": float(scores[i].mean()),
                "se": float(scores[i].std(ddof=1) / np.sqrt(seeds)),
                "per_seed": [round(float(x), 3) for x in scores[i]],
                "curve": [round(float(x), 3) for x in ret[i].mean(0)],
            }
            for i, m in enumerate(METHODS)
        },
    }


def our_change_params(t: str, change: int):
    """Change ``change`` of our sampler (suite seed 0) under the public-code profile."""
    from irljax.suites import get_suite
    from irljax.sweep import change_params

    env_name = DEMOS[t][0]
    prev, new = change_params(get_suite(env_name, changes=change + 1))
    ov = P.env_overrides(P.get_profile("public-code"), env_name)
    pick = lambda tree: jax.tree.map(lambda x: x[change], tree)  # noqa: E731
    return env_with_overrides(pick(prev), ov), env_with_overrides(pick(new), ov)


def compare(ours: dict, authors: dict, theirs_of=None) -> list[dict]:
    """Rows of (ours - theirs); ``theirs_of(key, method) -> their mean`` (default: the
    stored demo of Type ``key``)."""
    if theirs_of is None:

        def theirs_of(key, m):
            return authors["demos"][DEMOS[key][1]][METHODS[m]]["mean"]

    rows = []
    for t, res in ours.items():
        for m in METHODS:
            o = res["methods"][m]
            a = theirs_of(t, m)
            z = (o["mean"] - a) / max(o["se"], 1e-9)
            # Their stored number is ONE trial: compare it with the spread of one of our
            # seeds too (a prediction interval: sd * sqrt(1 + 1/n)).
            n = len(o["per_seed"])
            sd = float(np.std(o["per_seed"], ddof=1))
            z_pred = (o["mean"] - a) / max(sd * np.sqrt(1 + 1 / n), 1e-9)
            rows.append(
                dict(
                    type=t,
                    method=m,
                    ours=o["mean"],
                    se=o["se"],
                    authors_stored=a,
                    z=z,
                    within_2se=bool(abs(z) <= 2),
                    z_one_trial=z_pred,
                    within_2sd_one_trial=bool(abs(z_pred) <= 2),
                )
            )
    return rows


def markdown(rows: list[dict]) -> str:
    out = [
        "| type | method | ours (public-code) | authors (stored, 1 trial) | (ours - theirs) / s.e. "
        "| within 2 s.e. | (ours - theirs) / (sd of one trial) | within 2 sd |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        out.append(
            f"| {r['type']} | {r['method']} | {r['ours']:.2f} +- {r['se']:.2f} | "
            f"{r['authors_stored']:.2f} | {r['z']:+.1f} | {'yes' if r['within_2se'] else 'NO'} | "
            f"{r['z_one_trial']:+.1f} | {'yes' if r['within_2sd_one_trial'] else 'NO'} |"
        )
    return "\n".join(out) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--types", default="I,II,III")
    ap.add_argument("--seeds", type=int, default=8)
    ap.add_argument("--out", default="benchmarks/results/parity")
    ap.add_argument("--authors", default=str(ROOT / "benchmarks/parity/authors_demos.json"))
    ap.add_argument(
        "--our-changes",
        action="store_true",
        help="instead of the demos: the changes of our sampler that the authors' code was "
        "run on (benchmarks/parity/authors_changes.json)",
    )
    a = ap.parse_args(argv)
    types = [t.strip() for t in a.types.split(",") if t.strip()]
    bad = [t for t in types if t not in DEMOS]
    if bad:
        ap.error(f"unknown type(s) {bad}; valid: {', '.join(DEMOS)}")
    if a.seeds < 2:
        ap.error("--seeds must be >= 2 (a standard error needs two)")
    out = pathlib.Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    ours = {}
    if a.our_changes:
        data = json.loads((ROOT / "benchmarks/parity/authors_changes.json").read_text())
        theirs = {}
        for c in data["changes"]:
            if c["type"] not in types or not all(m_ in c.get("methods", {}) for m_ in ("random",)):
                continue
            key = f"{c['type']}-{c['change']}"
            if any(METHODS[m] not in c["methods"] for m in METHODS):
                continue
            ours[key] = run_type(
                c["type"], a.seeds, params=our_change_params(c["type"], c["change"])
            )
            theirs[key] = {m: c["methods"][METHODS[m]]["mean"] for m in METHODS}
            print(f"{key}: {ours[key]['wall_seconds']:.1f}s", flush=True)
        rows = compare(ours, None, lambda k, m: theirs[k][m])
    else:
        authors = json.loads(pathlib.Path(a.authors).read_text())
        for t in types:
            ours[t] = run_type(t, a.seeds)
            print(f"Type {t}: {ours[t]['wall_seconds']:.1f}s", flush=True)
        rows = compare(ours, authors)
    meta = {
        "command": "python benchmarks/parity.py " + " ".join(argv or sys.argv[1:]),
        "device": jax.devices()[0].device_kind,
        "date": time.strftime("%Y-%m-%d"),
    }
    (out / "parity.json").write_text(json.dumps({**meta, "ours": ours, "rows": rows}, indent=1))
    md = markdown(rows)
    (out / "parity.md").write_text(md)
    print(md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
