"""Would one ``jax.jit`` around the planning's change sampling give the same env params?
(issue 13: planning samples each suite's changes eagerly, about 40 small XLA compiles.)

    python benchmarks/jit_change_params.py [--suites nav-I,nav-II,nav-III]

For each suite: :func:`irljax.plan.change_params` as the sweep runs it (eager vmap) and
the same function under ``jax.jit``, both in one fresh process (so both compile: run it
with ``IRLJAX_NO_CACHE=1`` or without a persistent cache), their seconds and whether every
leaf of (prev, new) is bit-identical. Prints one line per suite.
"""

from __future__ import annotations

import argparse
import time

import jax
import numpy as np

from irljax import plan as PL
from irljax.suites import get_suite
from irljax.train import make_env


def check(name: str) -> tuple[bool, float, float]:
    suite = get_suite(name)
    t = time.time()
    eager = jax.block_until_ready(PL.change_params(suite))
    t_eager = time.time() - t
    env = make_env(suite.env)

    def sample(base):
        keys = jax.vmap(lambda c: jax.random.fold_in(base, c))(jax.numpy.arange(suite.changes))
        return jax.vmap(env.sample_change)(keys)

    t = time.time()
    base = jax.random.fold_in(jax.random.key(suite.seed), 0)  # as change_params draws it
    jitted = jax.block_until_ready(jax.jit(sample)(base))
    t_jit = time.time() - t
    same = all(
        np.array_equal(np.asarray(a), np.asarray(b))
        for a, b in zip(jax.tree.leaves(eager), jax.tree.leaves(jitted), strict=True)
    )
    return same, t_eager, t_jit


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--suites", default="nav-I,nav-II,nav-III")
    a = ap.parse_args()
    print(f"jax {jax.__version__} on {jax.devices()[0].device_kind}")
    for name in a.suites.split(","):
        same, te, tj = check(name)
        print(f"{name}: bit-identical {same}, eager {te:.2f} s, jit {tj:.2f} s")


if __name__ == "__main__":
    main()
