"""The small pure pieces that make the methods differ inside the shared loop (paper
Algorithms 1-4): the behaviour policy of an iteration, the importance ratios that
correct for it (eq. 11 as printed, the public code's, self-normalised, per-decision),
the learning signal (reward-to-go, baseline, eq. 12 importance weighting, the public
code's IW, RWR-1/2/3), the loss normaliser and PRPG's bookkeeping. Which piece acts is
chosen by the traced kinds of :class:`irljax.methods.MethodParams`.
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
from flax import struct

from irljax.methods import (
    RATIO_PER_DECISION,
    RATIO_REFERENCE,
    RATIO_SELF_NORMALIZED,
    RELAX_MIXTURE,
    RELAX_NETWORK,
    RELAX_UNIFORM,
    WEIGHT_IW,
    WEIGHT_IW_REFERENCE,
    WEIGHT_RWR1,
    WEIGHT_RWR2,
    MethodParams,
)
from irljax.rollout import (
    CURRENT,
    MIXTURE,
    RELAXED_NET,
    REUSED,
    UNIFORM,
    discounted_reward_to_go,
)


# -- the behaviour policy -----------------------------------------------------
@struct.dataclass
class Behaviour:
    """What samples an iteration's batch.

    code: rollout.CURRENT / UNIFORM / RELAXED_NET / REUSED / MIXTURE (int32 []).
    net: parameters of the Gaussian network used for non-uniform episodes.
    uniform_episodes: [m] bool, episodes whose actions are Uniform(A).
    """

    code: jax.Array
    net: Any
    uniform_episodes: jax.Array


def choose_behaviour(
    key, method: MethodParams, current, relaxed_net, old, episodes_seen, scores, psi, m: int
) -> Behaviour:
    """Algorithm 3's behaviour policy for one iteration.

    Relaxed (eq. 9) while ``episodes_seen < k``: Uniform(A) (paper), a fresh network
    (public code) or the defensive mixture (``corrected``); otherwise PRPG's reuse of the
    old policy (Algorithm 4: pick old with softmax(nu * scores), reuse with prob psi);
    otherwise the current policy.
    """
    k_choose, k_psi, k_mix = jax.random.split(key, 3)
    relax = episodes_seen < method.relaxed_episodes
    p_old = reuse_probability(scores, method.reuse_temperature)
    use_old = (
        (method.reuse_prob > 0)
        & jax.random.bernoulli(k_choose, p_old)
        & jax.random.bernoulli(k_psi, psi)
        & ~relax
    )
    kind = method.relax_kind
    use_uniform = relax & (kind == RELAX_UNIFORM)
    use_net = relax & (kind == RELAX_NETWORK)
    use_mix = relax & (kind == RELAX_MIXTURE)
    code = jnp.select(
        [use_uniform, use_net, use_mix, use_old], [UNIFORM, RELAXED_NET, MIXTURE, REUSED], CURRENT
    ).astype(jnp.int32)
    net = jax.tree.map(
        lambda cur, rel, o: jnp.where(use_net, rel, jnp.where(use_old, o, cur)),
        current,
        relaxed_net,
        old,
    )
    mixed = jax.random.bernoulli(k_mix, method.relax_mix, (m,))
    uniform_episodes = use_uniform | (use_mix & mixed)
    return Behaviour(code=code, net=net, uniform_episodes=uniform_episodes)


def behaviour_log_ratio(
    logp_target: jax.Array,
    logp_net: jax.Array,
    log_uniform: jax.Array,
    mask: jax.Array,
    behaviour: Behaviour,
    method: MethodParams,
) -> tuple[jax.Array, jax.Array]:
    """Per-step log densities of the behaviour and the cumulative log ratio
    ``log pi_theta(a_0..a_t) / b(a_0..a_t)`` of every prefix.

    For the per-step behaviours (uniform, a network, the reused policy) ``b`` is a
    product over steps, so the cumulative log ratio is a cumulative sum. For the
    defensive mixture (RELAX_MIXTURE) the episode's component is drawn once, so the
    prefix density is ``eps * U(a_0..a_t) + (1 - eps) * pi_theta(a_0..a_t)`` (see
    :func:`mixture_log_ratio`). An on-policy batch (CURRENT) needs no ratio at all:
    :func:`importance_ratio` sets it to 1, for every ratio kind.

    Args:
      logp_target: [m, T] log pi_theta(a_t|s_t) at sampling time.
      logp_net: [m, T] log density under the behaviour network.
      log_uniform: [m, T] log density of Uniform(A) at each action (log 0 stand-in
        outside the box: :func:`irljax.rollout.log_uniform_steps`).
    Returns:
      (logp_behaviour [m, T] per step, log_prefix_ratio [m, T]).
    """
    uni = behaviour.uniform_episodes[:, None]
    logp_beh = jnp.where(uni, log_uniform, logp_net)
    prefix = jnp.cumsum((logp_target - logp_beh) * mask, axis=-1)
    mix = mixture_log_ratio(logp_target, log_uniform, mask, method.relax_mix)
    prefix = jnp.where(behaviour.code == MIXTURE, mix, prefix)
    return jax.lax.stop_gradient(logp_beh), jax.lax.stop_gradient(prefix)


def importance_ratio(
    logp_target: jax.Array,
    logp_net: jax.Array,
    log_uniform: jax.Array,
    mask: jax.Array,
    behaviour: Behaviour,
    method: MethodParams,
) -> jax.Array:
    """The [m, T] ratios an iteration's learning signal uses: exactly 1 for an on-policy
    batch (CURRENT; the one place that case is handled: the reference kind's per-step
    standardisation would turn equal densities into 0, and a ratio_clip below 1 would
    truncate them), else :func:`per_decision_ratio` of the behaviour's densities
    (:func:`behaviour_log_ratio`)."""
    logp_beh, prefix = behaviour_log_ratio(
        logp_target, logp_net, log_uniform, mask, behaviour, method
    )
    ratio = per_decision_ratio(logp_target, logp_beh, mask, method, log_prefix=prefix)
    return jnp.where(behaviour.code == CURRENT, 1.0, ratio)


def mixture_log_ratio(logp_target, log_uniform, mask, eps) -> jax.Array:
    """Cumulative log ratio of pi_theta to the defensive mixture behaviour.

    The ``corrected`` profile's relaxation: each relaxed episode follows Uniform(A) with
    probability eps and pi_theta otherwise (defensive importance sampling, Hesterberg
    1995, at the episode level; the episode-level analogue of the epsilon-greedy spirit
    of the paper's Remark 1). Its prefix density covers pi_theta's support, so the
    per-decision estimator is unbiased, and the cumulative ratio
    ``w_t = 1 / ((1 - eps) + eps * U_{0:t} / pi_{0:t})`` is bounded by 1 / (1 - eps) at
    every t, independent of the horizon (a per-step mixture's product is bounded only by
    (1 - eps)^-t). Uniform episodes keep the exploration; episodes drawn from pi_theta
    keep the gradient (effective sample size about (1 - eps) m instead of about 1 for
    eq. 11 with a uniform behaviour, as measured in RESULTS.md).

    Args: logp_target, log_uniform (per action, see :func:`behaviour_log_ratio`), mask:
      [m, T]; eps scalar in [0, 1).
    Returns: [m, T] log w_t.
    """
    cum_p = jnp.cumsum(logp_target * mask, axis=-1)
    cum_u = jnp.cumsum(log_uniform * mask, axis=-1)
    log_b = jnp.logaddexp(jnp.log(eps) + cum_u, jnp.log1p(-eps) + cum_p)
    return cum_p - log_b


# -- importance ratios (paper eq. 11 and alternatives) -------------------------
def per_decision_ratio(
    logp_target: jax.Array,
    logp_behaviour: jax.Array,
    mask: jax.Array,
    method: MethodParams,
    log_prefix: jax.Array | None = None,
) -> jax.Array:
    """Cumulative importance ratios ``c_t = pi_theta(a_0..a_t) / b(a_0..a_t)``.

    ``RATIO_TRUNCATED`` and ``RATIO_PER_DECISION`` use ``c_t = exp(min(log_prefix_t,
    log ratio_clip))`` in log space, so products over 100 steps neither under- nor
    overflow and, with a finite clip, the weights are bounded in [0, ratio_clip] (Theorem
    1 asks for bounded weights; truncation adds bias). The two kinds differ in how
    :func:`learning_signal` uses ``c_t``: eq. 11 as printed multiplies the whole
    reward-to-go from t by c_t, which is biased (rewards after t are scored under the
    behaviour's later actions); the per-decision kind weights each reward by its own
    c_t' (Precup, Sutton & Singh 2000), unbiased when the behaviour's support covers
    pi_theta's and the ratio is not truncated. Note that Uniform(A) does NOT cover a
    Gaussian's support (actions outside the box have pi > 0 and b = 0), so even the
    per-decision estimator is biased with the paper's uniform relaxation; the
    ``corrected`` profile therefore relaxes with a defensive mixture.
    ``RATIO_REFERENCE`` reproduces the public code: ``c_t = c_{t-1} (p_t + eps) / (q_t +
    eps)``, then standardised across the batch and shifted to min 0 at every step.
    ``RATIO_SELF_NORMALIZED`` (an option beyond the paper) is per-decision weighted
    importance sampling: the cumulative ratios are normalised across the m episodes at
    every step (mean 1, bounded by m; consistent, not unbiased).

    Args:
      logp_target, logp_behaviour, mask: [m, T] per-step log densities and mask.
      log_prefix: [m, T] cumulative log ratio (default: cumsum of the per-step log
        ratios; :func:`behaviour_log_ratio` gives it for the mixture behaviour).
    Returns:
      [m, T] ratios (not differentiated).
    """
    if log_prefix is None:
        log_prefix = jnp.cumsum((logp_target - logp_behaviour) * mask, axis=-1)
    log_clip = jnp.log(method.ratio_clip)
    truncated = jnp.exp(jnp.minimum(log_prefix, log_clip))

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
    sn = logp_target.shape[0] * jax.nn.softmax(log_prefix, axis=0)
    ratio = jnp.select(
        [method.ratio_kind == RATIO_REFERENCE, method.ratio_kind == RATIO_SELF_NORMALIZED],
        [ref.T, sn],
        truncated,
    )
    return jax.lax.stop_gradient(ratio)


def effective_sample_size(ratio: jax.Array, mask: jax.Array) -> jax.Array:
    """Kish's ESS of the ratios across episodes, ``(sum_i c)^2 / sum_i c^2`` per step,
    averaged over the steps where some episode is running. ratio, mask: [m, T]."""
    c = ratio * mask
    num = jnp.square(c.sum(0))
    den = jnp.maximum(jnp.square(c).sum(0), 1e-30)
    alive = mask.sum(0) > 0
    ess = jnp.where(alive, num / den, 0.0)
    return ess.sum() / jnp.maximum(alive.sum(), 1)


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


def reference_weights(rtg_time_mean: jax.Array, invert=1.0) -> jax.Array:
    """The public code's IW: ``zscore(max_j m_j - m_i)`` shifted to min 0, where m_i is
    the time-mean of the discounted reward-to-go. With negative rewards the BEST
    episode gets weight 0 (the opposite of the paper's text); kept as published.
    ``invert`` 0 gives its Hopper setting (IW_INV False): ``zscore(m_i)`` shifted to 0."""
    w = jnp.where(invert > 0.5, rtg_time_mean.max() - rtg_time_mean, rtg_time_mean)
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


def learning_signal(
    rewards: jax.Array,
    mask: jax.Array,
    ratio: jax.Array,
    u: jax.Array,
    exploration: jax.Array,
    method: MethodParams,
) -> tuple[jax.Array, jax.Array]:
    """The coefficient ``A_{i,t}`` of ``grad log pi(a_t|s_t)`` in the surrogate.

    With ``G_t`` the discounted reward-to-go and ``b_t = mean_i G_{i,t}`` the optional
    time-dependent baseline:

    * eq. 11 as printed (and the reference / self-normalised kinds):
      ``c_t (G_t - b_t)``;
    * per-decision (RATIO_PER_DECISION): ``sum_{t' >= t} gamma^{t'-t} c_t' r_t' - c_t b_t``
      (each reward weighted by its own cumulative ratio);
    * times the episode weight ``w_i`` (eqs. 12, 13; 1 without IW), or replaced by the
      RWR return transform ``lambda(r_i)`` (Table III; no ratio, no baseline).

    Args:
      rewards, mask, ratio: [m, T]; u, exploration: scalars.
    Returns:
      (coefficients [m, T] without gradient, episode weights [m]).
    """
    rtg = discounted_reward_to_go(rewards, mask, method.gamma)
    returns = rtg[:, 0]
    kind = method.weight_kind
    iw = importance_weights(returns, u, method.w_lo, method.w_hi)
    rtg_mean = (rtg * mask).sum(-1) / jnp.maximum(mask.sum(-1), 1.0)
    w = jnp.select(
        [kind == WEIGHT_IW, kind == WEIGHT_IW_REFERENCE],
        [iw, reference_weights(rtg_mean, method.iw_invert)],
        jnp.ones_like(returns),
    )
    b = method.baseline * (rtg * mask).sum(0) / jnp.maximum(mask.sum(0), 1.0)  # [T]
    printed = ratio * (rtg - b)
    weighted_rtg = discounted_reward_to_go(ratio * rewards, mask, method.gamma)
    per_decision = weighted_rtg - ratio * b
    adv = jnp.where(method.ratio_kind == RATIO_PER_DECISION, per_decision, printed)
    is_rwr = kind >= WEIGHT_RWR1
    lam = rwr_transform(returns, kind, exploration)
    coef = jnp.where(is_rwr, lam[:, None] * jnp.ones_like(rtg), w[:, None] * adv) * mask
    return jax.lax.stop_gradient(coef), jnp.where(is_rwr, lam, w)


def loss_normaliser(mask: jax.Array, method: MethodParams) -> jax.Array:
    """Divisor of each step's term in the surrogate, [m, T].

    The mean over all valid steps of the batch (rllab's VPG, the public code's
    ``weighted_mean``), except under the public code's IW, whose loss is the mean over
    episodes of each episode's mean over its own steps (``reinforce.py``: ``t_loss =
    sum_t(...) / sum_t mask``, ``loss = -mean(weights * t_loss)``).
    """
    m = mask.shape[0]
    total = jnp.maximum(mask.sum(), 1.0)
    per_episode = m * jnp.maximum(mask.sum(-1, keepdims=True), 1.0)
    per_episode = jnp.broadcast_to(per_episode, mask.shape)
    return jnp.where(method.weight_kind == WEIGHT_IW_REFERENCE, per_episode, total)


# -- policy reuse (PRPG, Algorithm 4) ---------------------------------------
def reuse_probability(scores: jax.Array, temperature: jax.Array) -> jax.Array:
    """Probability of selecting the old policy: softmax(nu * score)[0]. scores: [2] (old, new)."""
    return jax.nn.softmax(temperature * scores)[0]


def update_score(score, used, batch_return):
    """Running mean of Algorithm 4, lines 16-17 / 21-22."""
    return (score * used + batch_return) / (used + 1.0), used + 1.0


def update_scores(scores, used, batch_score, code):
    """Algorithm 4's bookkeeping: the reused (old) policy's score when ``code`` is
    REUSED, else the current policy's. scores, used: [2] (old, current)."""
    reused = code == REUSED
    s_old, u_old = update_score(scores[0], used[0], batch_score)
    s_new, u_new = update_score(scores[1], used[1], batch_score)
    new_scores = jnp.where(reused, jnp.stack([s_old, scores[1]]), jnp.stack([scores[0], s_new]))
    new_used = jnp.where(reused, jnp.stack([u_old, used[1]]), jnp.stack([used[0], u_new]))
    return new_scores, new_used
