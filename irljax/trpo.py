"""A pure, jittable, vmappable TRPO update step for pytree parameters.

Reference: J. Schulman, S. Levine, P. Moritz, M. Jordan, P. Abbeel, "Trust
Region Policy Optimization", ICML 2015 -- Appendix C ("Efficiently Solving the
Trust-Region Constrained Optimization Problem").

One call of :func:`trpo_step` solves, approximately,

    maximise_theta  L(theta)        subject to   KL(theta) <= max_kl

where ``L = surrogate_fn`` (e.g. ``mean(exp(logp_theta - logp_old) * adv)``)
and ``KL = kl_fn`` (the mean ``KL(pi_old || pi_theta)`` over the sampled
states, which is 0 at the old parameters). Following Appendix C:

1. ``g = grad L(theta_old)`` and the search direction ``s ~= F^{-1} g`` by
   :func:`conjugate_gradient` on damped Fisher-vector products
   ``v -> (H_KL + damping * I) v`` (:func:`fisher_vector_product`; ``H_KL``,
   the Hessian of ``kl_fn`` at ``theta_old``, equals the Fisher information
   there). Products are forward-over-reverse (``jax.jvp`` of ``jax.grad``), or,
   when the policy's Gaussian outputs are given (``policy_outputs``), the
   Gauss-Newton form ``J^T M J v`` (:func:`gauss_newton_fvp`, the same matrix at
   ``theta_old``, 1.4-2.8x cheaper on CPU); ``F`` is never formed.
2. The full step ``beta * s`` with ``beta = sqrt(2 max_kl / (s^T F s))`` meets
   the quadratic model of the constraint with equality.
3. A backtracking line search tries ``ratio**k * beta * s`` for
   ``k = 0 .. ls_steps - 1`` and accepts the first candidate whose exact
   ``kl_fn <= max_kl`` and whose surrogate improves on the old value (and,
   when ``accept_ratio > 0``, whose improvement is at least ``accept_ratio``
   times the linear prediction ``g . step`` -- the acceptance test of the
   public ``modular_rl`` code, which uses 0.1; ``accept_ratio = 0`` is the
   rllab rule). If no candidate is accepted the old parameters are returned.

Everything is written with ``lax.while_loop`` and ``jnp.where``: there is no
Python control flow on traced values, so the step can be ``jax.jit``-ed and
``jax.vmap``-ed (over parameters, data, or the traced hyperparameters
``max_kl``, ``damping``, ``backtrack_ratio``, ``accept_ratio``). Divisions are
guarded so a zero gradient (e.g. all-zero advantages) yields the old
parameters and no NaNs.

Typical use (closures over the batch)::

    def surrogate_fn(p):
        logp = policy_logp(p, obs, act)
        return jnp.mean(jnp.exp(logp - logp_old) * adv)

    def kl_fn(p):
        return jnp.mean(gaussian_kl(old_dist, policy_dist(p, obs)))

    new_params, info = jax.jit(lambda p: trpo_step(p, surrogate_fn, kl_fn, cfg))(params)
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
from flax import struct
from jax import lax
from jax.flatten_util import ravel_pytree

PyTree = Any
Array = jax.Array

__all__ = [
    "TRPOConfig",
    "TRPOInfo",
    "conjugate_gradient",
    "fisher_vector_product",
    "gauss_newton_fvp",
    "trpo_step",
]

# Divisions by quantities at or below this are treated as division by zero.
_TINY = 1e-30


@struct.dataclass
class TRPOConfig:
    """TRPO hyperparameters (a pytree).

    ``max_kl``, ``damping``, ``backtrack_ratio`` and ``accept_ratio`` are pytree
    leaves: they may be traced, so a sweep over them is a ``jax.vmap``.
    ``cg_iters``, ``ls_steps`` and ``cg_residual_tol`` are static (part of the
    tree structure) because they fix loop bounds / are compile-time constants;
    changing them recompiles.

    Attributes:
        max_kl: trust-region radius ``delta`` on the mean KL. Default 1e-2,
            the step size of Schulman et al. 2015's experiments and the
            ``max_kl`` default of joschu/modular_rl. Note: the public code
            released with the paper this benchmark reproduces used 1e-3 --
            pass ``TRPOConfig(max_kl=1e-3)`` to match it.
        damping: multiple of the identity added to the Fisher,
            ``F + damping * I``, in CG *and* in ``s^T F s`` (as in
            modular_rl / rllab). Default 1e-2 (modular_rl's ``cg_damping`` is
            1e-3).
        backtrack_ratio: line-search shrink factor per backtrack (0.5).
        accept_ratio: minimum ratio of actual to expected (linear) surrogate
            improvement; 0 accepts any strict improvement (rllab), 0.1 is the
            ``modular_rl`` value.
        cg_iters: (static) maximum number of conjugate-gradient iterations.
        ls_steps: (static) number of line-search candidates: step fractions
            ``backtrack_ratio**k`` for ``k = 0 .. ls_steps - 1``.
        cg_residual_tol: (static) CG stops early once ``r^T r`` falls below
            this (absolute, as in the public code).
    """

    max_kl: float | Array = 1e-2
    damping: float | Array = 1e-2
    backtrack_ratio: float | Array = 0.5
    accept_ratio: float | Array = 0.0
    cg_iters: int = struct.field(pytree_node=False, default=10)
    ls_steps: int = struct.field(pytree_node=False, default=10)
    cg_residual_tol: float = struct.field(pytree_node=False, default=1e-10)


class TRPOInfo(NamedTuple):
    """Diagnostics of one :func:`trpo_step` (all scalars; batched under vmap).

    Attributes:
        kl: ``kl_fn`` at the returned parameters (``kl_fn(params)``, i.e. ~0,
            when no step was accepted).
        surrogate_old: ``surrogate_fn(params)``.
        improvement: ``surrogate_fn(new_params) - surrogate_fn(params)``
            (0 when no step was accepted).
        expected_improvement: linear prediction ``g . step`` of the improvement
            of the returned step (0 when none accepted).
        step_fraction: accepted fraction of the full step
            (``backtrack_ratio**k``), 0 when none accepted.
        accepted: bool, whether a line-search candidate was accepted.
        num_backtracks: number of rejected candidates before acceptance
            (``ls_steps`` when none accepted).
        grad_norm: ``||g||_2`` of the surrogate gradient.
        full_step_norm: ``||beta * s||_2`` of the full (un-backtracked) step.
    """

    kl: Array
    surrogate_old: Array
    improvement: Array
    expected_improvement: Array
    step_fraction: Array
    accepted: Array
    num_backtracks: Array
    grad_norm: Array
    full_step_norm: Array


def _safe_div(num: Array, den: Array) -> Array:
    """``num / den`` where ``den > _TINY``, else 0 (no NaN/Inf, finite grads)."""
    ok = den > _TINY
    return jnp.where(ok, num / jnp.where(ok, den, 1.0), 0.0)


def _safe_norm(x: Array) -> Array:
    """``||x||_2`` with a finite derivative at ``x = 0``."""
    sq = jnp.vdot(x, x)
    ok = sq > 0
    return jnp.where(ok, jnp.sqrt(jnp.where(ok, sq, 1.0)), 0.0)


def conjugate_gradient(
    matvec: Callable[[Array], Array],
    b: Array,
    iters: int = 10,
    residual_tol: float = 1e-10,
) -> Array:
    """Approximately solve ``A x = b`` for symmetric positive-definite ``A``.

    Standard CG from ``x0 = 0`` (Appendix C; same recursion as the public
    code), at most ``iters`` iterations, stopping once ``r^T r < residual_tol``.
    Implemented with ``lax.while_loop`` (jit/vmap-safe: under vmap each lane
    freezes once it has converged). A zero ``b`` returns zeros; the divisions
    are guarded, so a non-positive curvature ``p^T A p`` stops the update
    instead of producing NaN.

    Args:
        matvec: ``v -> A v`` for flat ``v`` of shape ``(n,)``.
        b: right-hand side, shape ``(n,)``.
        iters: (static) maximum iterations; exact in ``n`` steps in exact
            arithmetic.
        residual_tol: absolute tolerance on the squared residual norm.

    Returns:
        ``x`` of shape ``(n,)`` with ``A x ~= b``.
    """
    b = jnp.asarray(b)
    x0 = jnp.zeros_like(b)
    rdotr0 = jnp.vdot(b, b)

    def cond(carry):
        i, _, _, _, rdotr = carry
        return (i < iters) & (rdotr >= residual_tol)

    def body(carry):
        i, x, r, p, rdotr = carry
        z = matvec(p)
        pz = jnp.vdot(p, z)
        alpha = _safe_div(rdotr, pz)
        x = x + alpha * p
        r = r - alpha * z
        new_rdotr = jnp.vdot(r, r)
        mu = _safe_div(new_rdotr, rdotr)
        p = r + mu * p
        # Non-positive curvature (only possible numerically for SPD A): stop.
        new_rdotr = jnp.where(pz > _TINY, new_rdotr, jnp.zeros_like(new_rdotr))
        return i + 1, x, r, p, new_rdotr

    carry = (jnp.asarray(0, jnp.int32), x0, b, b, rdotr0)
    _, x, _, _, _ = lax.while_loop(cond, body, carry)
    return x


def fisher_vector_product(
    kl_fn: Callable[[PyTree], Array],
    params: PyTree,
    damping: float | Array = 0.0,
) -> Callable[[Array], Array]:
    """Damped Fisher-vector product ``v -> (H v + damping * v)`` on flat vectors.

    ``H`` is the Hessian of ``kl_fn`` at ``params``, which equals the Fisher
    information matrix when ``params`` are the old (data-collecting) policy
    parameters (Schulman et al. 2015, Appendix C). Computed forward-over-
    reverse as ``jax.jvp(jax.grad(kl_fn), (params,), (v,))``; ``H`` is never
    materialised.

    Args:
        kl_fn: ``params -> scalar`` mean KL(pi_old || pi_params).
        params: pytree at which to linearise.
        damping: added multiple of the identity.

    Returns:
        A function mapping flat ``v`` of shape ``(n,)`` (``n`` = total number of
        parameters, ordered as ``ravel_pytree(params)``) to shape ``(n,)``.
    """
    _, unravel = ravel_pytree(params)
    grad_kl = jax.grad(kl_fn)

    def fvp(v: Array) -> Array:
        _, hv = jax.jvp(grad_kl, (params,), (unravel(v),))
        return ravel_pytree(hv)[0] + damping * v

    return fvp


def gauss_newton_fvp(
    policy_outputs: Callable[[PyTree], tuple[Array, Array]],
    sample_weights: Array,
    params: PyTree,
    damping: float | Array = 0.0,
) -> Callable[[Array], Array]:
    """Damped Fisher-vector product in Gauss-Newton form, ``v -> J^T M J v + damping v``.

    For ``KL(theta) = sum_i w_i KL(N(mu_i^old, s_i^old) || N(mu_i(theta), s_i(theta)))``
    (diagonal Gaussians, summed over action dimensions) the Hessian at
    ``theta_old`` is ``J^T M J``: ``J`` the Jacobian of the outputs
    ``(mean, log_std)`` at ``params`` and ``M`` the KL's Hessian in them, which
    at equal distributions is diagonal, ``w_i / sigma_i^2`` for a mean and ``2 w_i``
    for a log std (the second-order term of the chain rule vanishes because the
    KL's gradient in the outputs is 0 there). It equals
    :func:`fisher_vector_product` of that KL only at ``params = theta_old``, the
    point :func:`trpo_step` linearises at. One ``jax.linearize`` of the policy
    serves all products: each is one forward (``J v``) and one transposed
    (``J^T u``) linear pass, instead of a forward pass over a backward one.

    Args:
        policy_outputs: ``params -> (mean [..., A], log_std)`` with ``log_std``
            broadcastable to ``mean`` (e.g. state-independent ``[A]``).
        sample_weights: ``[...]`` (``mean``'s shape without the action axis),
            the weight ``w_i`` of each sample's KL in the mean KL (e.g.
            ``mask / mask.sum()``).
        params: pytree at which to linearise (the old parameters).
        damping: added multiple of the identity.

    Returns:
        ``v -> F v + damping v`` on flat ``v`` ordered as ``ravel_pytree(params)``.
    """
    _, unravel = ravel_pytree(params)

    def outputs(p):
        mean, log_std = policy_outputs(p)
        return mean, jnp.broadcast_to(log_std, mean.shape)

    (mean, log_std), lin = jax.linearize(outputs, params)
    transpose = jax.linear_transpose(lin, params)
    w = jnp.asarray(sample_weights, mean.dtype)[..., None]
    m_mean = w * jnp.exp(-2.0 * log_std)
    m_log_std = jnp.broadcast_to(2.0 * w, mean.shape)

    def fvp(v: Array) -> Array:
        d_mean, d_log_std = lin(unravel(v))
        (g,) = transpose((m_mean * d_mean, m_log_std * d_log_std))
        return ravel_pytree(g)[0] + damping * v

    return fvp


def trpo_step(
    params: PyTree,
    surrogate_fn: Callable[[PyTree], Array],
    kl_fn: Callable[[PyTree], Array],
    config: TRPOConfig | None = None,
    policy_outputs: Callable[[PyTree], tuple[Array, Array]] | None = None,
    sample_weights: Array | None = None,
) -> tuple[PyTree, TRPOInfo]:
    """One TRPO update (Schulman et al. 2015, Appendix C); pure, jit/vmap-safe.

    Args:
        params: current (old) policy parameters, any pytree of float arrays
            (flattened internally with ``ravel_pytree``; ``n`` entries total).
        surrogate_fn: ``params -> scalar`` surrogate objective to MAXIMISE,
            e.g. ``mean(exp(logp_params - logp_old) * advantage)``.
        kl_fn: ``params -> scalar`` mean ``KL(pi_old || pi_params)`` over the
            sampled states; must be 0 (with zero gradient) at ``params``.
        config: :class:`TRPOConfig` (defaults if ``None``). Its float fields
            may be traced (e.g. ``vmap`` over ``max_kl``).
        policy_outputs, sample_weights: optional; when given, ``kl_fn`` must be
            ``sum(sample_weights * gaussian_kl(outputs_old, policy_outputs(p)))``
            and the Fisher-vector products take the Gauss-Newton form
            (:func:`gauss_newton_fvp`: the same matrix, cheaper); otherwise they
            are forward-over-reverse of ``kl_fn`` (:func:`fisher_vector_product`).

    Returns:
        ``(new_params, info)``: ``new_params`` has the structure and dtypes of
        ``params`` and equals it exactly when no line-search candidate was
        accepted; ``info`` is a :class:`TRPOInfo`.

    Cost: ``surrogate_fn`` is differentiated once and evaluated at most
    ``ls_steps`` more times; ``kl_fn`` (or ``policy_outputs``) gets at most
    ``cg_iters + 1`` Fisher-vector products, one evaluation at ``params`` (for ``info.kl`` on
    rejection) and at most ``ls_steps`` line-search evaluations (the line
    search stops at the first accepted candidate).
    """
    cfg = TRPOConfig() if config is None else config
    flat0, unravel = ravel_pytree(params)
    dtype = flat0.dtype
    max_kl = jnp.asarray(cfg.max_kl, dtype)
    damping = jnp.asarray(cfg.damping, dtype)
    ratio = jnp.asarray(cfg.backtrack_ratio, dtype)
    accept_ratio = jnp.asarray(cfg.accept_ratio, dtype)

    surr0, g_tree = jax.value_and_grad(surrogate_fn)(params)
    g = ravel_pytree(g_tree)[0]
    # A non-finite gradient gives no step (and the line search then rejects).
    g = jnp.where(jnp.all(jnp.isfinite(g)), g, jnp.zeros_like(g))
    kl0 = jnp.asarray(kl_fn(params), dtype)

    if policy_outputs is None:
        fvp = fisher_vector_product(kl_fn, params, damping)
    else:
        if sample_weights is None:
            raise ValueError("policy_outputs needs sample_weights")
        fvp = gauss_newton_fvp(policy_outputs, sample_weights, params, damping)
    s = conjugate_gradient(fvp, g, cfg.cg_iters, cfg.cg_residual_tol)
    shs = jnp.vdot(s, fvp(s))  # s^T (F + damping I) s
    shs_ok = shs > _TINY
    beta = jnp.where(shs_ok, jnp.sqrt(2.0 * max_kl / jnp.where(shs_ok, shs, 1.0)), 0.0)
    full_step = beta * s
    full_step = jnp.where(jnp.all(jnp.isfinite(full_step)), full_step, jnp.zeros_like(full_step))
    expected_full = jnp.vdot(g, full_step)

    def evaluate(frac):
        p = unravel(flat0 + frac * full_step)
        return jnp.asarray(surrogate_fn(p), dtype), jnp.asarray(kl_fn(p), dtype)

    def cond(carry):
        k, accepted = carry[0], carry[1]
        return (k < cfg.ls_steps) & jnp.logical_not(accepted)

    def body(carry):
        k, _, _, _, _ = carry
        frac = ratio**k
        surr, kl = evaluate(frac)
        improve = surr - surr0
        expected = frac * expected_full
        ok = (
            jnp.isfinite(surr)
            & jnp.isfinite(kl)
            & (kl <= max_kl)
            & (improve > 0)
            & (improve >= accept_ratio * expected)
        )
        return k + 1, ok, frac, improve, kl

    zero = jnp.zeros((), dtype)
    init = (jnp.asarray(0, jnp.int32), jnp.asarray(False), zero, zero, zero)
    k_end, accepted, frac, improve, kl = lax.while_loop(cond, body, init)

    frac = jnp.where(accepted, frac, zero)
    step = frac * full_step
    new_flat = jnp.where(accepted, flat0 + step, flat0)
    info = TRPOInfo(
        kl=jnp.where(accepted, kl, kl0),
        surrogate_old=jnp.asarray(surr0, dtype),
        improvement=jnp.where(accepted, improve, zero),
        expected_improvement=jnp.vdot(g, step),
        step_fraction=frac,
        accepted=accepted,
        num_backtracks=jnp.where(accepted, k_end - 1, k_end),
        grad_norm=_safe_norm(g),
        full_step_norm=_safe_norm(full_step),
    )
    return unravel(new_flat), info
