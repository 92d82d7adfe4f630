"""Adaptation methods as numbers: every method of the paper is one ``MethodParams``.

The shared training loop (:mod:`irljax.train`) is built from three small pure
pieces (in :mod:`irljax.estimators`, re-exported here), each selected by a traced
integer of ``MethodParams`` so that one compiled program serves every method (and
``vmap`` can run different methods side by side):

* the behaviour policy (current / uniform relaxation / a fresh relaxed network /
  a defensive mixture / the reused old policy), chosen per iteration by
  :func:`choose_behaviour`;
* the importance ratio correcting for the behaviour policy
  (:func:`per_decision_ratio`: paper eq. 11 as printed, the public code's,
  self-normalised, or the unbiased per-decision estimator);
* the learning signal (:func:`learning_signal`: reward-to-go, baseline, paper eq. 12
  importance weighting, the public code's variant, RWR-1/2/3), which with the loss
  normalisation (:func:`loss_normaliser`) defines the surrogate the learner ascends.

The base learner's own numbers live here too (optimizer, discount, baseline, mean
head, action scaling, initialisation: :data:`LEARNER_FIELDS`), so the profiles of
SPEC section 8 differ only in numbers and run side by side in one program.
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

# -- kinds (traced ints) ----------------------------------------------------
RELAX_UNIFORM, RELAX_NETWORK, RELAX_MIXTURE = 0, 1, 2
RATIO_TRUNCATED, RATIO_REFERENCE, RATIO_SELF_NORMALIZED, RATIO_PER_DECISION = 0, 1, 2, 3
WEIGHT_NONE, WEIGHT_IW, WEIGHT_IW_REFERENCE, WEIGHT_RWR1, WEIGHT_RWR2, WEIGHT_RWR3 = range(6)


@struct.dataclass
class MethodParams:
    """Every number that defines an adaptation method. All leaves are traced.

    Attributes:
      init_from_pretrained: 1.0 starts from theta*_{t-1}, 0.0 from a fresh init.
      relaxed_episodes: k, the number of burn-in episodes with a relaxed behaviour
        policy (paper eq. 9; 0 = no relaxation).
      relax_kind: RELAX_UNIFORM (paper: Uniform(A)), RELAX_NETWORK (public code:
        a freshly initialised Gaussian MLP) or RELAX_MIXTURE (the ``corrected``
        profile: each relaxed episode is uniform with probability ``relax_mix``, else
        drawn from pi_theta; see :func:`mixture_log_ratio`).
      relax_mix: epsilon of RELAX_MIXTURE.
      ratio_kind: RATIO_TRUNCATED (paper eq. 11 as printed, in log space, truncated
        at ``ratio_clip``), RATIO_REFERENCE (public code: smoothed, per-step batch
        standardised, shifted to min 0), RATIO_SELF_NORMALIZED (not in the paper:
        per-decision weighted importance sampling, bounded by m) or
        RATIO_PER_DECISION (each reward weighted by its own cumulative ratio:
        unbiased when the behaviour covers the target's support).
      ratio_clip: upper bound on the cumulative ratio (inf = no truncation).
      ratio_smooth: epsilon of the reference ratio.
      weight_kind: WEIGHT_NONE, WEIGHT_IW (eq. 12), WEIGHT_IW_REFERENCE, WEIGHT_RWR1/2/3.
      u0, du: smoothness constant of eq. 12 and its increment per iteration.
      w_lo, w_hi: clip bounds of the IW weights (Theorem 1 asks for bounded weights).
      reuse_prob: psi0 of PRPG (Algorithm 4); 0 = no policy reuse.
      reuse_decay: psi <- psi * reuse_decay each iteration.
      reuse_temperature: nu, p_i ~ exp(nu * score_i).
      reuse_score_shift: added to batch-mean returns before they enter the scores.
      baseline: 1.0 subtracts a time-dependent baseline ``b_t = mean_i G_{i,t}`` (over
        the episodes still running at t) from the reward-to-go before weighting, as
        the rllab VPG the paper follows [14] does; 0.0 = none (the public code).
      lr: learning rate. gamma: discount.
      max_kl, cg_damping: TRPO's step bound and damping (TRPO learner only).
      adam: 1.0 scales the REINFORCE step with Adam, 0.0 plain gradient ascent
        (the paper's Algorithm 1 line 11 and the public code's SGD).
      tanh_mean: 1.0 bounds the policy mean with tanh (public code), 0.0 linear.
      normalize_actions: 1.0 the policy acts in [-1, 1]^A mapped onto the env box
        (rllab's ``normalize``), 0.0 raw actions clipped by the env (paper, public code).
      xavier_init: 1.0 Xavier-uniform kernels, zero biases (public code), 0.0 flax's
        lecun-normal. init_log_std: initial log std of a fresh policy.
      active_iterations: iterations n >= this make no update (a run of J iterations
        then returns the policy after ``active_iterations`` updates; how profiles with
        different pretraining lengths share one pretraining program).
      iw_invert: the public code's IW direction (main.py IW_INV): 1.0 weights
        ``max_j m_j - m_i`` (its default, for negative rewards), 0.0 weights ``m_i``
        (its Hopper setting). Used by WEIGHT_IW_REFERENCE only.
      max_grad_norm: REINFORCE only: the surrogate's gradient is rescaled to this
        global norm when it is larger (``optax.clip_by_global_norm``), before the
        step; inf = no bound (the paper, the public code, every profile). Not in
        the paper: a bounded step, for testing whether one-update collapses come from
        large gradients. An adaptation number: pretraining never takes it.
    """

    init_from_pretrained: jax.Array
    relaxed_episodes: jax.Array
    relax_kind: jax.Array
    ratio_kind: jax.Array
    ratio_clip: jax.Array
    ratio_smooth: jax.Array
    weight_kind: jax.Array
    u0: jax.Array
    du: jax.Array
    w_lo: jax.Array
    w_hi: jax.Array
    reuse_prob: jax.Array
    reuse_decay: jax.Array
    reuse_temperature: jax.Array
    reuse_score_shift: jax.Array
    baseline: jax.Array
    lr: jax.Array
    gamma: jax.Array
    max_kl: jax.Array
    cg_damping: jax.Array
    relax_mix: jax.Array
    adam: jax.Array
    tanh_mean: jax.Array
    normalize_actions: jax.Array
    xavier_init: jax.Array
    init_log_std: jax.Array
    active_iterations: jax.Array
    iw_invert: jax.Array
    max_grad_norm: jax.Array


# The base learner's numbers: a profile sets them for every method, and pretraining
# (a plain learner from scratch) takes only these from user overrides.
LEARNER_FIELDS = (
    "lr",
    "gamma",
    "baseline",
    "max_kl",
    "cg_damping",
    "adam",
    "tanh_mean",
    "normalize_actions",
    "xavier_init",
    "init_log_std",
)

_INT_FIELDS = ("relax_kind", "ratio_kind", "weight_kind")

BASE = dict(
    init_from_pretrained=1.0,
    relaxed_episodes=0.0,
    relax_kind=RELAX_UNIFORM,
    ratio_kind=RATIO_TRUNCATED,
    ratio_clip=10.0,
    ratio_smooth=0.1,
    weight_kind=WEIGHT_NONE,
    u0=1.0,
    du=1.0,
    w_lo=0.05,
    w_hi=20.0,
    reuse_prob=0.0,
    reuse_decay=0.8,
    reuse_temperature=0.01,
    reuse_score_shift=200.0,
    baseline=1.0,
    lr=0.01,
    gamma=0.99,
    max_kl=0.01,
    cg_damping=0.01,
    relax_mix=0.5,
    adam=1.0,
    tanh_mean=0.0,
    normalize_actions=1.0,
    xavier_init=0.0,
    init_log_std=0.0,
    active_iterations=float("inf"),
    iw_invert=1.0,
    max_grad_norm=float("inf"),
)
_KIND_RANGES = {
    "relax_kind": (RELAX_UNIFORM, RELAX_MIXTURE),
    "ratio_kind": (RATIO_TRUNCATED, RATIO_PER_DECISION),
    "weight_kind": (WEIGHT_NONE, WEIGHT_RWR3),
}
_FLAG_FIELDS = ("adam", "tanh_mean", "normalize_actions", "xavier_init", "baseline", "iw_invert")


SUITE_KINDS = ("navigation", "mujoco-reacher", "mujoco")


def _proposed(k):
    return dict(relaxed_episodes=k, weight_kind=WEIGHT_IW)


def method_overrides(suite_kind: str = "navigation") -> dict[str, dict]:
    """Method name -> overrides of :data:`BASE`.

    ``suite_kind``: ``navigation``, ``mujoco-reacher`` or ``mujoco`` (locomotion).
    k = 100 burn-in episodes on navigation, 200 on MuJoCo (paper Sec. IV-B/C);
    PRPG decay 0.8 on navigation/Reacher, 0.5 on locomotion (public code).
    """
    if suite_kind not in SUITE_KINDS:
        raise ValueError(f"unknown suite kind {suite_kind!r}; valid: {', '.join(SUITE_KINDS)}")
    k = 100.0 if suite_kind == "navigation" else 200.0
    decay = 0.5 if suite_kind == "mujoco" else 0.8
    ref_k = 40.0 if suite_kind == "navigation" else 0.0  # public code: 1-2 iterations / off
    return {
        "scratch": dict(init_from_pretrained=0.0),  # pretraining on M_{t-1}
        "random": dict(init_from_pretrained=0.0),
        "pretrained": {},
        "prpg": dict(init_from_pretrained=0.0, reuse_prob=1.0, reuse_decay=decay),
        "proposed": _proposed(k),
        # Fig. 8 ablation (None = pretrained)
        "pr": dict(relaxed_episodes=k),
        "iw": dict(weight_kind=WEIGHT_IW),
        "pr+iw": _proposed(k),
        # Table III
        "rwr1": dict(weight_kind=WEIGHT_RWR1),
        "rwr2": dict(weight_kind=WEIGHT_RWR2),
        "rwr3": dict(weight_kind=WEIGHT_RWR3),
        # The authors' public code, as published (SPEC section 6).
        "proposed-ref": dict(
            relaxed_episodes=ref_k,
            relax_kind=RELAX_NETWORK,
            ratio_kind=RATIO_REFERENCE,
            weight_kind=WEIGHT_IW_REFERENCE,
            gamma=0.95,
            baseline=0.0,
        ),
        "pr-ref": dict(
            relaxed_episodes=ref_k,
            relax_kind=RELAX_NETWORK,
            ratio_kind=RATIO_REFERENCE,
            gamma=0.95,
            baseline=0.0,
        ),
        "iw-ref": dict(weight_kind=WEIGHT_IW_REFERENCE, gamma=0.95, baseline=0.0),
        # Beyond the paper: relaxation corrected by self-normalised per-decision ratios.
        "proposed-sn": dict(**_proposed(k), ratio_kind=RATIO_SELF_NORMALIZED),
        "pr-sn": dict(relaxed_episodes=k, ratio_kind=RATIO_SELF_NORMALIZED),
    }


METHODS = tuple(method_overrides())


def validate_values(values: dict) -> None:
    """Clear errors for numbers no method can mean (before anything is compiled)."""
    for k, (lo, hi) in _KIND_RANGES.items():
        v = values[k]
        if isinstance(v, bool) or float(v) != int(float(v)) or not lo <= int(float(v)) <= hi:
            raise ValueError(f"{k} must be an integer in {lo}..{hi}, got {v!r}")
    for k in _FLAG_FIELDS:
        if float(values[k]) not in (0.0, 1.0):
            raise ValueError(f"{k} must be 0 or 1, got {values[k]!r}")
    for k, v in values.items():
        if k not in (
            "ratio_clip",
            "active_iterations",
            "w_hi",
            "max_grad_norm",
        ) and not math.isfinite(float(v)):
            raise ValueError(f"{k} must be a finite number, got {v!r}")
    if not 0.0 <= float(values["relax_mix"]) < 1.0:
        raise ValueError(f"relax_mix must be in [0, 1), got {values['relax_mix']!r}")
    if not 0.0 < float(values["gamma"]) <= 1.0:
        raise ValueError(f"gamma must be in (0, 1], got {values['gamma']!r}")
    for k in ("lr", "ratio_clip", "relaxed_episodes", "active_iterations", "max_kl"):
        if not float(values[k]) >= 0.0:
            raise ValueError(f"{k} must be >= 0, got {values[k]!r}")
    if not float(values["max_grad_norm"]) > 0.0:
        raise ValueError(
            f"max_grad_norm must be > 0 (inf = no bound), got {values['max_grad_norm']!r}"
        )


def uses_pretrained(values: dict) -> bool:
    """Whether a method's numbers use theta*_{t-1}: it starts from it
    (``init_from_pretrained``) or may reuse it as the behaviour policy (PRPG's
    ``reuse_prob``, Algorithm 4). Random and Scratch use neither: their runs need no
    pretraining."""
    return float(values["init_from_pretrained"]) > 0.5 or float(values["reuse_prob"]) > 0.0


def method_values(name: str, suite_kind: str = "navigation", **overrides) -> dict:
    """The numbers of a named method (:data:`BASE` + its table entry + overrides)."""
    table = method_overrides(suite_kind)
    if name not in table:
        raise ValueError(f"unknown method {name!r}; valid methods: {', '.join(table)}")
    fields = {f.name for f in dataclasses.fields(MethodParams)}
    bad = sorted(set(overrides) - fields)
    if bad:
        raise ValueError(
            f"unknown method parameter(s) {bad}; valid parameters: {', '.join(sorted(fields))}"
        )
    for k, v in overrides.items():
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise ValueError(f"method parameter {k} must be a number, got {v!r}")
    return {**BASE, **table[name], **overrides}


def from_values(values: dict) -> MethodParams:
    """``MethodParams`` from a complete dict of numbers (validated)."""
    validate_values(values)
    return MethodParams(**{k: jnp.asarray(v, _dtype(k)) for k, v in values.items()})


def _dtype(field: str):
    """A MethodParams field's dtype: int32 for the kinds, float32 for the numbers."""
    return np.int32 if field in _INT_FIELDS else np.float32


def make_method(name: str, suite_kind: str = "navigation", **overrides) -> MethodParams:
    """Build the ``MethodParams`` of a named method; keyword overrides replace numbers.

    Raises:
      ValueError: unknown method, unknown override key (listing the valid ones), or a
        value no method can mean (a kind out of range, a flag not 0/1, NaN).
    """
    return from_values(method_values(name, suite_kind, **overrides))


def stack_methods(methods: list[MethodParams]) -> MethodParams:
    """Stack methods along a new leading axis (for vmap)."""
    return jax.tree.map(lambda *xs: jnp.stack(xs), *methods)


def stack_values(values: list[dict]) -> MethodParams:
    """``stack_methods([from_values(v) for v in values])``, the same numbers, built on the
    host with one device array per field: a sweep's table of 74 variants was some 14000
    eager conversions (2.5 s on a 2-core CPU), now about 30."""
    if not values:
        raise ValueError("stack_values needs at least one method")
    for v in values:
        validate_values(v)
    keys = set(values[0])
    if any(set(v) != keys for v in values):
        raise ValueError("stack_values: every method needs the same parameters")
    return MethodParams(
        **{k: jnp.asarray(np.asarray([v[k] for v in values], _dtype(k))) for k in keys}
    )


# The estimators live in irljax.estimators; re-exported here (methods = numbers + pieces).
from irljax.estimators import (  # noqa: E402, F401
    Behaviour,
    behaviour_log_ratio,
    choose_behaviour,
    effective_sample_size,
    importance_ratio,
    importance_weights,
    learning_signal,
    loss_normaliser,
    mixture_log_ratio,
    per_decision_ratio,
    reference_weights,
    reuse_probability,
    rwr_transform,
    update_score,
    update_scores,
)
