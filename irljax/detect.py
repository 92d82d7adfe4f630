"""Change detection on a stream of returns (issue 12, a first slice): the Page-Hinkley
test (Page 1954; Hinkley 1971), pure and ``lax.scan``-able, for unannounced changes
that should trigger relaxation and importance weighting again.

A drop in the mean return is what an environment change does to an adapted policy.
With ``x_t`` the iteration's mean return, ``m_t`` its running mean and ``delta`` the
tolerated drift, the statistic ``g_t = max(0, g_{t-1} + (m_t - x_t) - delta)`` (a CUSUM
of drops below the running mean) raises an alarm when ``g_t > lam``. After an alarm the
detector restarts. For a step drop of size ``d > delta`` the expected detection delay
is about ``lam / (d - delta)`` iterations (the drift of ``g`` after the change).

``memory`` (optional) bounds the running mean's memory: ``m_t`` then moves by at least
``1 / memory`` of each new sample, so after a learner's slow climb the reference level
follows the plateau instead of the whole history (``memory = inf``: the classic test).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from flax import struct


@struct.dataclass
class PageHinkley:
    """Detector state: n samples since the last restart, their mean, the statistic g."""

    n: jax.Array
    mean: jax.Array
    g: jax.Array


def ph_init() -> PageHinkley:
    return PageHinkley(n=jnp.float32(0.0), mean=jnp.float32(0.0), g=jnp.float32(0.0))


def ph_update(
    state: PageHinkley, x: jax.Array, delta, lam, memory=float("inf")
) -> tuple[PageHinkley, jax.Array]:
    """One observation ``x``; returns (new state, alarm). Restarts after an alarm.

    ``delta``: drops smaller than this per iteration are ignored; ``lam``: the alarm
    threshold (larger = fewer false alarms, longer delays); ``memory``: the running
    mean's horizon (inf = the mean of every sample since the restart). All may be traced.
    """
    n = state.n + 1.0
    mean = state.mean + (x - state.mean) / jnp.minimum(n, memory)
    g = jnp.maximum(0.0, state.g + (mean - x) - delta)
    alarm = g > lam
    fresh = ph_init()
    new = jax.tree.map(lambda f, v: jnp.where(alarm, f, v), fresh, PageHinkley(n=n, mean=mean, g=g))
    return new, alarm


def detect(xs: jax.Array, delta, lam, memory=float("inf")) -> jax.Array:
    """Alarms [T] (bool) of the Page-Hinkley test over a series ``xs`` [T]."""

    def step(s, x):
        return ph_update(s, x, delta, lam, memory)

    _, alarms = jax.lax.scan(step, ph_init(), xs)
    return alarms


def expected_delay(drop, delta, lam) -> float:
    """Iterations from a step drop of size ``drop`` to the alarm, noise-free: the
    smallest k with k * (drop - delta) > lam (the running mean moves little in k steps
    after a long stable stretch)."""
    if drop <= delta:
        return float("inf")
    return float(int(lam // (drop - delta)) + 1)
