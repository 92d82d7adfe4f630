"""Batched fixed-horizon rollouts: ``lax.scan`` over time, ``vmap`` over episodes.

No gradient flows through the scan: the rollout only records what the gradient
estimators need, the behaviour network's log-density of each action included (it has
the network's output at every step anyway); the current policy's log-probabilities for
the whole ``[m, T]`` batch are computed afterwards in one pass (see :mod:`irljax.train`).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import jax
import jax.numpy as jnp
from flax import struct

from irljax.policy import gaussian_logp

# Behaviour policies (MIXTURE: some episodes uniform, the rest pi_theta). The Gaussian
# ones share one network structure, so a
# rollout selects a parameter set and runs one MLP forward pass per step.
CURRENT, UNIFORM, RELAXED_NET, REUSED, MIXTURE = 0, 1, 2, 3, 4


@struct.dataclass
class Batch:
    """m episodes of horizon T.

    obs: [m, T, O] observation before each step; actions: [m, T, A] raw (unclipped)
    sampled actions; rewards: [m, T]; mask: [m, T] 1.0 for steps taken before the
    episode ended (the step that ends it included); logp_net: [m, T] log-density of
    each action under the network that sampled the batch (``policy_fn(net_params,
    obs)``: the Gaussian of eq. 3, also for the actions a uniform episode drew; the
    importance ratio's behaviour density, eqs. 10-11), or None for a batch built
    elsewhere (then :func:`irljax.train.batch_signal` evaluates the network again).
    """

    obs: jax.Array
    actions: jax.Array
    rewards: jax.Array
    mask: jax.Array
    logp_net: jax.Array | None = None


def action_box(env, normalize_actions):
    """``(low, high)`` of the policy's action space: [-1, 1]^A when ``normalize_actions``
    (traced 0/1; rllab's ``normalize`` wrapper) else the env's own box (raw actions, as
    the paper and the public code's navigation envs)."""
    env_low = jnp.asarray(env.action_space.low)
    env_high = jnp.asarray(env.action_space.high)
    norm = normalize_actions > 0.5
    return jnp.where(norm, -1.0, env_low), jnp.where(norm, 1.0, env_high)


def to_env_action(env, action, normalize_actions):
    """Map a policy-space action onto the env's box (affinely when normalised)."""
    low = jnp.asarray(env.action_space.low)
    high = jnp.asarray(env.action_space.high)
    mapped = low + (action + 1.0) * 0.5 * (high - low)
    return jnp.where(normalize_actions > 0.5, mapped, action)


def log_uniform_density(env, normalize_actions) -> jax.Array:
    """log of Uniform(A)'s density in the policy's action space (paper eq. 9)."""
    a = env.action_size
    raw = -math.log(env.action_space.volume)
    return jnp.where(normalize_actions > 0.5, -a * math.log(2.0), raw)


def log_uniform_steps(env, actions: jax.Array, normalize_actions) -> jax.Array:
    """log Uniform(A)(a_t) for a batch of actions [..., A] -> [...]: the box's log density
    inside it and -1e30 (a finite stand-in for log 0) outside. Actions sampled from a
    Gaussian almost always leave a small box, where Uniform(A) has no density."""
    low, high = action_box(env, normalize_actions)
    inside = jnp.all((actions >= low) & (actions <= high), axis=-1)
    return jnp.where(inside, log_uniform_density(env, normalize_actions), -1e30)


def rollout(
    env,
    policy_fn: Callable,
    key: jax.Array,
    env_params,
    net_params,
    uniform_episodes: jax.Array,
    num_episodes: int,
    horizon: int,
    normalize_actions=1.0,
    unroll: int = 1,
    draws_ahead: bool = True,
) -> Batch:
    """Sample ``num_episodes`` episodes of length ``horizon``.

    Args:
      env: an :class:`envs.base.Environment`.
      policy_fn: ``(net_params, obs) -> (mean, log_std)``.
      net_params: parameters of the Gaussian behaviour network.
      uniform_episodes: bool, scalar or [num_episodes]: those episodes draw their
        actions from Uniform(A) instead of the network (policy relaxation, eq. 9).
      normalize_actions: traced 0/1; the policy acts in [-1, 1]^A, mapped affinely onto
        the env's box (rllab's ``normalize``), or directly in the env's box (raw). The
        env clips as usual. ``Batch.actions`` holds the policy-space actions.
      unroll: time steps per iteration of the compiled loop (``lax.scan``'s ``unroll``;
        static): fewer, larger loop bodies on an accelerator, the same numbers up to
        float rounding.
      draws_ahead: every step's random draws (the Gaussian noise, the uniform action,
        the env's key) are made before the time loop, in one batched computation, and
        the loop only consumes them (static; True): the same draws (a draw depends on
        its key only), a shorter sequential loop body; the numbers move by float
        rounding only, as XLA fuses the action's arithmetic differently. False: the
        draws inside the loop, as before 2026-12-22 (bit for bit).
    """
    low, high = action_box(env, normalize_actions)
    act_size = env.action_size
    uniform_episodes = jnp.broadcast_to(uniform_episodes, (num_episodes,))

    def one_episode(key, use_uniform):
        k_reset, k_steps = jax.random.split(key)
        obs0, state0 = env.reset(k_reset, env_params)

        def draws(k):
            k_act, k_u, k_env = jax.random.split(k, 3)
            noise = jax.random.normal(k_act, (act_size,))
            unif = jax.random.uniform(k_u, (act_size,), minval=low, maxval=high)
            return noise, unif, k_env

        def step(carry, x):
            obs, state, alive = carry
            if draws_ahead:
                noise, unif, k_env = x
                mean, log_std = policy_fn(net_params, obs)
                gauss = mean + jnp.exp(log_std) * noise
            else:  # the earlier program, op for op
                k_act, k_u, k_env = jax.random.split(x, 3)
                mean, log_std = policy_fn(net_params, obs)
                gauss = mean + jnp.exp(log_std) * jax.random.normal(k_act, (act_size,))
                unif = jax.random.uniform(k_u, (act_size,), minval=low, maxval=high)
            action = jnp.where(use_uniform, unif, gauss)
            logp = gaussian_logp(mean, log_std, action)
            next_obs, next_state, reward, done, _ = env.step(
                k_env, state, to_env_action(env, action, normalize_actions), env_params
            )
            # Freeze the episode after it ends so later steps stay finite and masked.
            next_obs = jnp.where(alive, next_obs, obs)
            next_state = jax.tree.map(lambda n, o: jnp.where(alive, n, o), next_state, state)
            out = (obs, action, jnp.where(alive, reward, 0.0), alive.astype(jnp.float32), logp)
            return (next_obs, next_state, alive & ~done), out

        # every step's random draws at once, outside the sequential loop (the same
        # values: a draw depends on its key only)
        xs = jax.random.split(k_steps, horizon)
        if draws_ahead:
            xs = jax.vmap(draws)(xs)
        _, out = jax.lax.scan(step, (obs0, state0, jnp.bool_(True)), xs, unroll=unroll)
        return out

    keys = jax.random.split(key, num_episodes)
    obs, actions, rewards, mask, logp = jax.vmap(one_episode)(keys, uniform_episodes)
    return Batch(obs=obs, actions=actions, rewards=rewards, mask=mask, logp_net=logp)


def discounted_reward_to_go(rewards: jax.Array, mask: jax.Array, gamma) -> jax.Array:
    """``G_t = sum_{t' >= t} gamma^{t'-t} r_t'`` along the last axis. rewards, mask: [..., T]."""

    def back(g, rm):
        r, m = rm
        g = r * m + gamma * g * m
        return g, g

    r = jnp.moveaxis(rewards, -1, 0)
    m = jnp.moveaxis(mask, -1, 0)
    _, g = jax.lax.scan(back, jnp.zeros(r.shape[1:], r.dtype), (r, m), reverse=True)
    return jnp.moveaxis(g, 0, -1)
