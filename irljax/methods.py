"""Adaptation methods as numbers: every method of the paper is one ``MethodParams``.

The shared training loop (:mod:`irljax.train`) is built from three small pure
pieces, each selected by a traced integer so that one compiled program serves
every method (and ``vmap`` can run different methods side by side):

* the behaviour policy (current / uniform relaxation / a fresh relaxed network /
  the reused old policy), chosen per iteration by :func:`choose_behaviour`;
* the per-decision importance ratio correcting for the behaviour policy
  (:func:`per_decision_ratio`, paper eq. 11);
* the episode weight or return transform (:func:`episode_signal`: paper eq. 12
  importance weighting, the public code's variant, RWR-1/2/3).
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
from flax import struct

# -- kinds (traced ints) ----------------------------------------------------
RELAX_UNIFORM, RELAX_NETWORK = 0, 1
RATIO_TRUNCATED, RATIO_REFERENCE, RATIO_SELF_NORMALIZED = 0, 1, 2
WEIGHT_NONE, WEIGHT_IW, WEIGHT_IW_REFERENCE, WEIGHT_RWR1, WEIGHT_RWR2, WEIGHT_RWR3 = range(6)


@struct.dataclass
class MethodParams:
    """Every number that defines an adaptation method. All leaves are traced.

    Attributes:
      init_from_pretrained: 1.0 starts from theta*_{t-1}, 0.0 from a fresh init.
      relaxed_episodes: k, the number of burn-in episodes with a relaxed behaviour
        policy (paper eq. 9; 0 = no relaxation).
      relax_kind: RELAX_UNIFORM (paper: Uniform(A)) or RELAX_NETWORK (public code:
        a freshly initialised Gaussian MLP).
      ratio_kind: RATIO_TRUNCATED (paper eq. 11 in log space, truncated at
        ``ratio_clip``) or RATIO_REFERENCE (public code: smoothed, per-step batch
        standardised, shifted to min 0) or RATIO_SELF_NORMALIZED (not in the paper:
        per-decision weighted importance sampling, bounded by m).
      ratio_clip: upper bound on the per-decision product (inf = unbiased).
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
)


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


def make_method(name: str, suite_kind: str = "navigation", **overrides) -> MethodParams:
    """Build the ``MethodParams`` of a named method; keyword overrides replace numbers.

    Raises:
      ValueError: unknown method or unknown override key (listing the valid ones).
    """
    table = method_overrides(suite_kind)
    if name not in table:
        raise ValueError(f"unknown method {name!r}; valid methods: {', '.join(table)}")
    fields = {f.name for f in dataclasses.fields(MethodParams)}
    bad = sorted(set(overrides) - fields)
    if bad:
        raise ValueError(
            f"unknown method parameter(s) {bad}; valid parameters: {', '.join(sorted(fields))}"
        )
    values = {**BASE, **table[name], **overrides}
    return MethodParams(
        **{
            k: jnp.asarray(v, jnp.int32 if k in _INT_FIELDS else jnp.float32)
            for k, v in values.items()
        }
    )


def stack_methods(methods: list[MethodParams]) -> MethodParams:
    """Stack methods along a new leading axis (for vmap)."""
    return jax.tree.map(lambda *xs: jnp.stack(xs), *methods)


# -- policy relaxation ------------------------------------------------------
def per_decision_ratio(
    logp_target: jax.Array,
    logp_behaviour: jax.Array,
    mask: jax.Array,
    method: MethodParams,
) -> jax.Array:
    """Per-decision importance ratios ``prod_{t' <= t} pi(a_t'|s_t') / pi_r(a_t'|s_t')``.

    Paper eq. 11. ``RATIO_TRUNCATED`` (the default) sums log-ratios over time and
    truncates the product at ``ratio_clip`` in log space: ``c_t = exp(min(sum_{t'<=t}
    log rho_t', log ratio_clip))``, so products over 100 steps neither under- nor
    overflow and the weights are bounded in [0, ratio_clip]; with ``ratio_clip=inf``
    it is the unbiased ordinary per-decision estimator. ``RATIO_REFERENCE``
    reproduces the public code: ``c_t = c_{t-1} (p_t + eps) / (q_t + eps)``, then
    standardised across the batch and shifted to min 0 at every step.
    ``RATIO_SELF_NORMALIZED`` (an option beyond the paper) is per-decision weighted
    importance sampling: the cumulative ratios are normalised across the m episodes at
    every step (mean 1, bounded by m; consistent, not unbiased), so relaxed episodes keep
    a usable weight even when pi_theta is far from uniform.

    Args:
      logp_target, logp_behaviour, mask: [m, T].
    Returns:
      [m, T] ratios (not differentiated).
    """
    lr = (logp_target - logp_behaviour) * mask
    log_clip = jnp.log(method.ratio_clip)
    truncated = jnp.exp(jnp.minimum(jnp.cumsum(lr, axis=-1), log_clip))

    eps = method.ratio_smooth

    def ref_step(c, x):
        lp, lq, m = x
        c = c * (jnp.exp(lp) * m + eps) / (jnp.exp(lq) * m + eps)
        c = (c - c.mean()) / (c.std() + 1e-8)
        c = c - c.min()
        return c, c

    xs = (logp_target.T, logp_behaviour.T, mask.T)
    _, ref = jax.lax.scan(ref_step, jnp.ones(logp_target.shape[0]), xs)
    # Self-normalised: c_{i,t} = m * softmax_i(sum_{t'<=t} log rho_{i,t'}) over episodes.
    cum = jnp.cumsum(lr, axis=-1)
    sn = logp_target.shape[0] * jax.nn.softmax(cum, axis=0)
    ratio = jnp.select(
        [method.ratio_kind == RATIO_REFERENCE, method.ratio_kind == RATIO_SELF_NORMALIZED],
        [ref.T, sn],
        truncated,
    )
    return jax.lax.stop_gradient(ratio)


# -- importance weighting and return transforms -----------------------------
def importance_weights(returns: jax.Array, u: jax.Array, w_lo, w_hi) -> jax.Array:
    """Paper eq. 12, adapted to negative returns (SPEC section 2).

    ``w_i = (r_i - min_j r_j + u) / rho`` with ``rho`` making the batch mean 1, then
    clipped to ``[w_lo, w_hi]``. Higher return -> higher weight; as ``u`` grows the
    weights tend to 1 (uniform weighting).

    Args:
      returns: [m] episode returns r(tau_i). u: smoothness constant (scalar).
    """
    raw = returns - returns.min() + u
    w = raw / jnp.maximum(raw.mean(), 1e-12)
    return jnp.clip(w, w_lo, w_hi)


def reference_weights(rtg_time_mean: jax.Array) -> jax.Array:
    """The public code's IW: ``zscore(max_j m_j - m_i)`` shifted to min 0, where m_i is
    the time-mean of the discounted reward-to-go. With negative rewards the BEST
    episode gets weight 0 (the opposite of the paper's text); kept as published."""
    w = rtg_time_mean.max() - rtg_time_mean
    w = (w - w.mean()) / (w.std() + 1e-8)
    return w - w.min()


def rwr_transform(returns: jax.Array, kind: jax.Array, exploration: jax.Array) -> jax.Array:
    """Return transforms lambda(r) of the RWR baselines (Table III).

    RWR-1: ``beta * exp(beta * (r - max r))`` with adaptive ``beta = 1 / std(r)``
      (the paper prints exp(-beta r); a higher return must get a higher weight; the
      shift by max r is a positive constant factor, for numerical range).
    RWR-2: ``eps * r`` with eps the exploration degree (mean std of the policy).
    RWR-3: ``r - min r``.
    """
    beta = 1.0 / (returns.std() + 1e-6)
    rwr1 = beta * jnp.exp(beta * (returns - returns.max()))
    rwr2 = exploration * returns
    rwr3 = returns - returns.min()
    return jnp.select([kind == WEIGHT_RWR1, kind == WEIGHT_RWR2], [rwr1, rwr2], rwr3)


def episode_signal(
    reward_to_go: jax.Array,
    mask: jax.Array,
    returns: jax.Array,
    u: jax.Array,
    exploration: jax.Array,
    method: MethodParams,
) -> tuple[jax.Array, jax.Array]:
    """The per-step learning signal ``A_{i,t}`` multiplying ``grad log pi(a_t|s_t)``.

    For WEIGHT_NONE / IW kinds: ``w_i * (G_{i,t} - b_t)`` (eq. 13, with the optional
    time-dependent baseline ``b_t``); for RWR kinds the return transform
    ``lambda(r_i)`` replaces the reward-to-go (no baseline: lambda >= 0 by design).

    Args:
      reward_to_go, mask: [m, T]; returns: [m] discounted returns; u: scalar.
    Returns:
      (signal [m, T], weights [m]) where weights are the episode weights used.
    """
    kind = method.weight_kind
    ones = jnp.ones_like(returns)
    iw = importance_weights(returns, u, method.w_lo, method.w_hi)
    rtg_mean = (reward_to_go * mask).sum(-1) / jnp.maximum(mask.sum(-1), 1.0)
    ref = reference_weights(rtg_mean)
    w = jnp.select([kind == WEIGHT_IW, kind == WEIGHT_IW_REFERENCE], [iw, ref], ones)
    is_rwr = kind >= WEIGHT_RWR1
    lam = rwr_transform(returns, kind, exploration)
    b = (reward_to_go * mask).sum(0) / jnp.maximum(mask.sum(0), 1.0)  # [T]
    adv = reward_to_go - method.baseline * b
    signal = jnp.where(is_rwr, lam[:, None] * jnp.ones_like(reward_to_go), w[:, None] * adv)
    return jax.lax.stop_gradient(signal), jnp.where(is_rwr, lam, w)


# -- policy reuse (PRPG, Algorithm 4) ---------------------------------------
def reuse_probability(scores: jax.Array, temperature: jax.Array) -> jax.Array:
    """Probability of selecting the old policy: softmax(nu * score)[0]. scores: [2] (old, new)."""
    return jax.nn.softmax(temperature * scores)[0]


def update_score(score, used, batch_return):
    """Running mean of Algorithm 4, lines 16-17 / 21-22."""
    return (score * used + batch_return) / (used + 1.0), used + 1.0
