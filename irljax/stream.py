"""Unannounced changes inside one training run (issue 12): the environment switches every
``period`` iterations along a sequence of env params, or drifts continuously between
them, while one learner keeps learning; whether and when it is told is data.

``make_stream(config, period, n_segments) -> stream(key, env_seq, initial, method, sp)``

built on the shared loop (:func:`irljax.train.make_loop`): ``env_seq`` is an EnvParams
pytree stacked [S] (S = ``n_segments``), the stream runs ``T = S * period`` iterations.
At iteration t the environment is ``env_seq[t // period]`` (``sp.drift == 0``: a switch
every ``period`` iterations) or, with ``sp.drift == 1``, every float leaf interpolated
linearly from ``env_seq[s]`` towards ``env_seq[s + 1]`` over segment s (a goal moving
along a path, puddles drifting; the last segment holds still), then projected onto the
env's valid layouts (``Environment.project_params``: a puddle drifting over the start or
the goal slides around it, as the sampler never puts one there).

Trigger modes (``sp.trigger``, a traced integer, so the three modes vmap together):

* ``ANNOUNCED``: the learner is told at the true change points t = s * period;
* ``BLIND``: never told (the detector still runs, and its alarms are recorded);
* ``DETECT``: a Page-Hinkley test (:mod:`irljax.detect`) on the on-policy batch
  returns raises an alarm; the next iteration starts a new adaptation.

Being told means exactly what a fresh adaptation does (:func:`irljax.train.make_adapt`):
the loop state is re-initialised by ``Loop.init`` from the CURRENT policy (episodes
seen, ``u`` and ``psi`` back to their initial values, a fresh optimizer state, relaxed
net and reuse scores; a method with ``init_from_pretrained == 0`` restarts from a fresh
init) and the reference policy of importance weighting and reuse becomes the current
policy. In ``ANNOUNCED`` mode with switches the stream is therefore, bit for bit, the
sequence of :func:`irljax.sequence.make_sequence` with the same key.

The detector sees the behaviour batch's mean return only in iterations whose batch came
from the current policy (a relaxed or reused batch says nothing about the current
policy's level) and only ``ph_warmup`` iterations or more after a reset.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

from irljax import methods as M
from irljax.detect import PageHinkley, ph_init, ph_update
from irljax.rollout import CURRENT
from irljax.train import Metrics, TrainConfig, make_env, make_loop

TRIGGERS = ("announced", "blind", "detect")
ANNOUNCED, BLIND, DETECT = 0, 1, 2


@struct.dataclass
class StreamParams:
    """The traced numbers of a stream: trigger mode, drift, the detector's settings.

    Attributes:
      trigger: ANNOUNCED / BLIND / DETECT (int32).
      drift: 0.0 switches every ``period`` iterations, 1.0 drifts linearly.
      ph_delta, ph_lambda, ph_memory: Page-Hinkley's tolerated drop per iteration,
        alarm threshold and running-mean memory (:func:`irljax.detect.ph_update`).
      ph_warmup: iterations after a (re)start before the detector is fed.
    """

    trigger: jax.Array
    drift: jax.Array
    ph_delta: jax.Array
    ph_lambda: jax.Array
    ph_memory: jax.Array
    ph_warmup: jax.Array


# Defaults for navigation returns (about -60 random, -5 to -20 adapted, batch-mean noise
# of a few units): a goal change drops an adapted policy's return by 10 or more.
PH_DEFAULTS = dict(ph_delta=1.0, ph_lambda=25.0, ph_memory=20.0, ph_warmup=5.0)


def stream_values(trigger: str = "detect", drift: bool = False, **ph) -> dict:
    """The numbers of a stream, validated (clear errors before anything is compiled)."""
    if trigger not in TRIGGERS:
        raise ValueError(f"unknown trigger {trigger!r}; valid: {', '.join(TRIGGERS)}")
    bad = sorted(set(ph) - set(PH_DEFAULTS))
    if bad:
        raise ValueError(f"unknown detector option(s) {bad}; valid: {', '.join(PH_DEFAULTS)}")
    values = {**PH_DEFAULTS, **ph}
    for k, v in values.items():
        if isinstance(v, bool) or not isinstance(v, int | float) or not v >= 0:
            raise ValueError(f"{k} must be a number >= 0, got {v!r}")
    if not values["ph_memory"] >= 1:
        raise ValueError(
            f"ph_memory must be >= 1 (inf = the classic test), got {values['ph_memory']}"
        )
    return {"trigger": TRIGGERS.index(trigger), "drift": float(bool(drift)), **values}


def make_stream_params(trigger: str = "detect", drift: bool = False, **ph) -> StreamParams:
    v = stream_values(trigger, drift, **ph)
    return StreamParams(
        trigger=jnp.int32(v["trigger"]),
        **{k: jnp.float32(v[k]) for k in ("drift", *PH_DEFAULTS)},
    )


@struct.dataclass
class StreamResult:
    """Each [T]: metrics (per iteration), alarms (the detector fired after this
    iteration's batch), resets (a new adaptation started before this iteration),
    segment (index of the env segment); final_params: the policy at the end."""

    metrics: Metrics
    alarms: jax.Array
    resets: jax.Array
    segment: jax.Array
    final_params: object


def env_at(env_seq, t, period: int, drift, project=None):
    """The environment of iteration ``t``: segment ``t // period``, float leaves moved
    ``drift * (t % period) / period`` of the way to the next segment; ``project`` (the
    env's :meth:`~envs.base.Environment.project_params`) then restores what the sampler
    guarantees (e.g. no puddle over the start or the goal), in drifted layouts only."""
    n_seg = jax.tree.leaves(env_seq)[0].shape[0]
    seg = t // period
    nxt = jnp.minimum(seg + 1, n_seg - 1)
    frac = drift * (t % period).astype(jnp.float32) / period

    def leaf(x):
        a = x[seg]
        if not jnp.issubdtype(x.dtype, jnp.floating):
            return a
        # where, not a + 0 * (b - a): exact in switch mode even for inf leaves
        return jnp.where(frac > 0, a + frac.astype(x.dtype) * (x[nxt] - a), a)

    params = jax.tree.map(leaf, env_seq)
    if project is None:
        return params
    return _select(frac > 0, project(params), params)


def _select(pred, a, b):
    return jax.tree.map(lambda x, y: jnp.where(pred, x, y), a, b)


def make_stream(config: TrainConfig, period: int, n_segments: int):
    """Build ``stream(key, env_seq, initial, method, sp) -> StreamResult``.

    ``config.iterations`` is replaced by ``period * n_segments`` and every iteration
    scores the target policy (``target_eval_iterations = None``: relaxation can start
    again at any iteration). The key is split as :func:`irljax.sequence.make_sequence`
    splits it: ``k_seg, k_det = split(key)``, segment s (or its announced reset) starts
    with ``split(k_seg, S)[s]``; a detected reset at iteration t with
    ``fold_in(k_det, t)``.
    """
    for name, v in (("period", period), ("n_segments", n_segments)):
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise ValueError(f"{name} must be a positive integer, got {v!r}")
    total = period * n_segments
    loop = make_loop(config.replace(iterations=total, target_eval_iterations=None))
    project = make_env(config.env).project_params

    def stream(key, env_seq, initial, method: M.MethodParams, sp: StreamParams):
        got = jax.tree.leaves(env_seq)[0].shape[0]
        if got != n_segments:
            raise ValueError(f"env_seq has {got} segments, the stream was built for {n_segments}")
        k_seg, k_det = jax.random.split(key)
        seg_keys = jax.random.split(k_seg, n_segments)

        def body(carry, t):
            ls, ref, ph, since, alarm_prev = carry
            seg = t // period
            at_change = (t % period == 0) & (t > 0)
            reset = ((sp.trigger == ANNOUNCED) & at_change) | ((sp.trigger == DETECT) & alarm_prev)
            k_reset = jnp.where(
                sp.trigger == ANNOUNCED, seg_keys[seg], jax.random.fold_in(k_det, t)
            )
            # a cond, not a select: unbatched it leaves the step's numerics exactly as in
            # make_adapt (a select of a fresh init changes XLA's fusion, and the last bit);
            # under vmap with a batched trigger it becomes a select
            ls, ref, since, ph = jax.lax.cond(
                reset,
                lambda: (loop.init(k_reset, ls.params, method), ls.params, jnp.int32(0), ph_init()),
                lambda: (ls, ref, since, ph),
            )
            ls, met = loop.step(
                ls, since, env_at(env_seq, t, period, sp.drift, project), ref, method
            )
            feed = (met.behaviour == CURRENT) & (since >= sp.ph_warmup)
            ph_new, alarm = ph_update(
                ph, met.behaviour_return, sp.ph_delta, sp.ph_lambda, sp.ph_memory
            )
            alarm = alarm & feed
            ph = _select(feed, ph_new, ph)
            return (ls, ref, ph, since + 1, alarm), (met, alarm, reset, seg)

        carry0 = (
            loop.init(seg_keys[0], initial, method),
            initial,
            ph_init(),
            jnp.int32(0),
            jnp.bool_(False),
        )
        (ls, *_), (met, alarms, resets, seg) = jax.lax.scan(body, carry0, jnp.arange(total))
        return StreamResult(
            metrics=met, alarms=alarms, resets=resets, segment=seg, final_params=ls.params
        )

    return stream


def detection_summary(alarms, period: int, max_delay: int | None = None) -> dict:
    """Detection delay and false alarms from alarms [..., T] (host side, numpy).

    The true change points are t = s * period, s = 1..S-1. The first alarm in
    ``[s * period, s * period + max_delay)`` (default: up to the next change) detects
    change s with delay ``t - s * period + 1`` (iterations on the new environment up to
    and including the one whose batch raised it; :func:`irljax.detect.expected_delay`
    counts the same way); every other alarm is false.

    Returns: ``delay`` [..., S-1] (NaN = missed), ``detected`` [..., S-1] bool,
    ``false_alarms`` [...] count, ``alarms`` [...] count.
    """
    a = np.asarray(alarms, bool)
    T = a.shape[-1]
    n_seg = T // period
    max_delay = period if max_delay is None else min(int(max_delay), period)
    delay = np.full(a.shape[:-1] + (max(n_seg - 1, 0),), np.nan)
    true_hits = np.zeros(a.shape[:-1], np.int64)
    for s in range(1, n_seg):
        window = a[..., s * period : s * period + max_delay]
        hit = window.any(-1)
        first = window.argmax(-1)
        delay[..., s - 1] = np.where(hit, first + 1, np.nan)
        true_hits += hit
    total = a.sum(-1)
    return {
        "delay": delay,
        "detected": np.isfinite(delay),
        "false_alarms": total - true_hits,
        "alarms": total,
    }


__all__ = [
    "ANNOUNCED",
    "BLIND",
    "DETECT",
    "PH_DEFAULTS",
    "TRIGGERS",
    "PageHinkley",
    "StreamParams",
    "StreamResult",
    "detection_summary",
    "env_at",
    "make_stream",
    "make_stream_params",
    "stream_values",
]
