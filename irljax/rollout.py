"""Batched fixed-horizon rollouts: ``lax.scan`` over time, ``vmap`` over episodes.

No gradient flows through the scan: the rollout only records what the gradient
estimators need; log-probabilities for the whole ``[m, T]`` batch are computed
afterwards in one pass (see :mod:`irljax.train`).
"""

from __future__ import annotations

from collections.abc import Callable

import jax
import jax.numpy as jnp
from flax import struct

# Behaviour policies. The three Gaussian ones share one network structure, so a
# rollout selects a parameter set and runs one MLP forward pass per step.
CURRENT, UNIFORM, RELAXED_NET, REUSED = 0, 1, 2, 3


@struct.dataclass
class Batch:
    """m episodes of horizon T.

    obs: [m, T, O] observation before each step; actions: [m, T, A] raw (unclipped)
    sampled actions; rewards: [m, T]; mask: [m, T] 1.0 for steps taken before the
    episode ended (the step that ends it included).
    """

    obs: jax.Array
    actions: jax.Array
    rewards: jax.Array
    mask: jax.Array


def rollout(
    env,
    apply_fn: Callable,
    key: jax.Array,
    env_params,
    net_params,
    use_uniform: jax.Array,
    num_episodes: int,
    horizon: int,
    normalize_actions: bool = True,
) -> Batch:
    """Sample ``num_episodes`` episodes of length ``horizon``.

    Args:
      env: an :class:`envs.base.Environment`.
      apply_fn: ``(net_params, obs) -> (mean, log_std)``.
      net_params: parameters of the Gaussian behaviour network.
      use_uniform: bool scalar; if true actions are drawn from Uniform(action box)
        instead of the network (policy relaxation, paper eq. 9).
      normalize_actions: the policy acts in [-1, 1]^A, mapped affinely onto the env's
        action box (rllab's ``normalize`` wrapper, which the paper's benchmark [14]
        and the public code use); the env clips as usual. ``Batch.actions`` holds
        the policy-space actions.
    """
    env_low = jnp.asarray(env.action_space.low)
    env_high = jnp.asarray(env.action_space.high)
    if normalize_actions:
        low, high = -jnp.ones_like(env_low), jnp.ones_like(env_high)
    else:
        low, high = env_low, env_high

    def to_env(a):
        if not normalize_actions:
            return a
        return env_low + (a + 1.0) * 0.5 * (env_high - env_low)

    act_size = env.action_size

    def one_episode(key):
        k_reset, k_steps = jax.random.split(key)
        obs0, state0 = env.reset(k_reset, env_params)

        def step(carry, k):
            obs, state, alive = carry
            k_act, k_u, k_env = jax.random.split(k, 3)
            mean, log_std = apply_fn(net_params, obs)
            gauss = mean + jnp.exp(log_std) * jax.random.normal(k_act, (act_size,))
            unif = jax.random.uniform(k_u, (act_size,), minval=low, maxval=high)
            action = jnp.where(use_uniform, unif, gauss)
            next_obs, next_state, reward, done, _ = env.step(
                k_env, state, to_env(action), env_params
            )
            # Freeze the episode after it ends so later steps stay finite and masked.
            next_obs = jnp.where(alive, next_obs, obs)
            next_state = jax.tree.map(lambda n, o: jnp.where(alive, n, o), next_state, state)
            out = (obs, action, jnp.where(alive, reward, 0.0), alive.astype(jnp.float32))
            return (next_obs, next_state, alive & ~done), out

        keys = jax.random.split(k_steps, horizon)
        _, (obs, actions, rewards, mask) = jax.lax.scan(step, (obs0, state0, jnp.bool_(True)), keys)
        return obs, actions, rewards, mask

    obs, actions, rewards, mask = jax.vmap(one_episode)(jax.random.split(key, num_episodes))
    return Batch(obs=obs, actions=actions, rewards=rewards, mask=mask)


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
