"""Base learners as small pure units in optax's style: ``Learner(init, step)``.

``init(params) -> state``; ``step(params, state, objective, method) -> (params, state,
info)``. The ``objective`` holds the surrogate to MAXIMISE and the mean KL from the
sampling policy (both functions of the parameters); ``method`` supplies the traced
numbers (learning rate, Adam vs plain gradient ascent, TRPO's step bound), so one
compiled program serves every profile and method.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import optax

from irljax import trpo

LEARNERS = ("reinforce", "trpo")


class Objective(NamedTuple):
    """surrogate: ``params -> scalar`` to maximise; kl: ``params -> scalar`` mean
    KL(pi_old || pi_params) over the batch's valid steps. Optional, for TRPO's cheaper
    Gauss-Newton Fisher-vector products (:func:`irljax.trpo.gauss_newton_fvp`):
    outputs: ``params -> (mean [m, T, A], log_std)`` of the policy on the batch and
    weights ``[m, T]`` with ``kl(p) = sum(weights * gaussian_kl(outputs_old,
    outputs(p)))``; without them TRPO differentiates ``kl`` twice."""

    surrogate: Callable[[Any], jax.Array]
    kl: Callable[[Any], jax.Array]
    outputs: Callable[[Any], tuple[jax.Array, jax.Array]] | None = None
    weights: jax.Array | None = None


class StepInfo(NamedTuple):
    grad_norm: jax.Array


class Learner(NamedTuple):
    init: Callable[[Any], Any]
    step: Callable[..., tuple[Any, Any, StepInfo]]


def global_norm(tree) -> jax.Array:
    return jnp.sqrt(sum(jnp.sum(jnp.square(x)) for x in jax.tree.leaves(tree)))


def reinforce() -> Learner:
    """REINFORCE / VPG (paper eq. 5, Algorithm 1 line 11): ``theta += lr * g`` with
    ``g`` the surrogate's gradient, or Adam's rescaling of it when ``method.adam`` is 1
    (rllab's VPG uses Adam; the paper's line 11 and the public code's ``torch.optim.SGD``
    are plain ascent). The Adam moments are tracked in both cases (cheap) so the choice
    stays a traced number. ``method.max_grad_norm`` (inf in every profile) bounds the
    gradient's global norm before the step (``optax.clip_by_global_norm``); the
    reported ``grad_norm`` is the norm before the bound."""
    adam = optax.scale_by_adam()

    def step(params, state, objective: Objective, method):
        raw = jax.grad(lambda p: -objective.surrogate(p))(params)
        clip = optax.clip_by_global_norm(method.max_grad_norm)
        grads, _ = clip.update(raw, clip.init(raw))
        adam_updates, state = adam.update(grads, state, params)
        use_adam = method.adam > 0.5
        params = jax.tree.map(
            lambda p, a, g: p - method.lr * jnp.where(use_adam, a, g), params, adam_updates, grads
        )
        return params, state, StepInfo(grad_norm=global_norm(raw))

    return Learner(init=adam.init, step=step)


def trpo_learner(cg_iters: int = 10, ls_steps: int = 10) -> Learner:
    """TRPO (Schulman et al. 2015; paper Sec. IV-C) via :func:`irljax.trpo.trpo_step`:
    KL bound ``method.max_kl``, damping ``method.cg_damping``; stateless."""

    def step(params, state, objective: Objective, method):
        config = trpo.TRPOConfig(
            max_kl=method.max_kl, damping=method.cg_damping, cg_iters=cg_iters, ls_steps=ls_steps
        )
        params, info = trpo.trpo_step(
            params, objective.surrogate, objective.kl, config, objective.outputs, objective.weights
        )
        return params, state, StepInfo(grad_norm=info.grad_norm)

    return Learner(init=lambda params: optax.EmptyState(), step=step)


def make_learner(name: str, cg_iters: int = 10, ls_steps: int = 10) -> Learner:
    if name == "reinforce":
        return reinforce()
    if name == "trpo":
        return trpo_learner(cg_iters, ls_steps)
    raise ValueError(f"unknown learner {name!r}; valid: {', '.join(LEARNERS)}")
