"""Gaussian MLP policy (paper eq. 3): two hidden layers of 100 ReLU units, a mean head
and a state-independent learned log standard deviation.

What separates the learners of the profiles (SPEC section 8) is data here, so one
compiled program serves them all: the mean head is linear or tanh-bounded
(``tanh_mean``), and a fresh policy is initialised with flax's lecun-normal kernels or
with the public code's Xavier-uniform kernels and zero biases (``xavier_init``), with
the initial log std ``init_log_std``; all three are traced numbers.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import flax.linen as nn
import jax
import jax.numpy as jnp

LOG_2PI = math.log(2 * math.pi)  # a Python float: nothing touches a JAX backend at import


class GaussianMLP(nn.Module):
    """``obs [..., O] -> (raw mean [..., A], log_std [A])``; see :func:`distribution`."""

    action_size: int
    hidden: Sequence[int] = (100, 100)

    @nn.compact
    def __call__(self, obs: jax.Array) -> tuple[jax.Array, jax.Array]:
        x = obs
        for h in self.hidden:
            x = nn.relu(nn.Dense(h)(x))
        mean = nn.Dense(self.action_size)(x)
        log_std = self.param("log_std", nn.initializers.zeros, (self.action_size,))
        return mean, log_std


def distribution(
    net: GaussianMLP, params, obs: jax.Array, tanh_mean
) -> tuple[jax.Array, jax.Array]:
    """``(mean, log_std)`` of pi_theta(.|obs); ``tanh_mean`` (traced 0/1) bounds the mean
    with tanh as the public code's ``NormalMLPPolicy`` does."""
    raw, log_std = net.apply(params, obs)
    return jnp.where(tanh_mean > 0.5, jnp.tanh(raw), raw), log_std


def init_params(net: GaussianMLP, key: jax.Array, obs_size: int, xavier_init, init_log_std):
    """Fresh policy parameters.

    Args:
      xavier_init: traced 0/1. 1 = Xavier-uniform kernels and zero biases (the public
        code's ``weight_init``); 0 = flax's default (lecun-normal kernels, zero biases).
      init_log_std: traced initial log std (0 = std 1, the paper and the public code).
    """
    k_net, k_xav = jax.random.split(key)
    params = net.init(k_net, jnp.zeros((obs_size,), jnp.float32))
    leaves, treedef = jax.tree_util.tree_flatten_with_path(params)
    keys = jax.random.split(k_xav, len(leaves))
    out = []
    for (path, leaf), k in zip(leaves, list(keys), strict=True):
        name = jax.tree_util.keystr(path)
        if name.endswith("['kernel']"):
            xav = nn.initializers.xavier_uniform()(k, leaf.shape, leaf.dtype)
            leaf = jnp.where(xavier_init > 0.5, xav, leaf)
        elif name.endswith("['log_std']"):
            leaf = jnp.full(leaf.shape, init_log_std, leaf.dtype)
        out.append(leaf)
    return jax.tree_util.tree_unflatten(treedef, out)


def gaussian_logp(mean: jax.Array, log_std: jax.Array, action: jax.Array) -> jax.Array:
    """Log density of a diagonal Gaussian, summed over the last (action) axis."""
    z = (action - mean) * jnp.exp(-log_std)
    return jnp.sum(-0.5 * z**2 - log_std - 0.5 * LOG_2PI, axis=-1)


def gaussian_kl(mean0, log_std0, mean1, log_std1) -> jax.Array:
    """KL(N0 || N1) of diagonal Gaussians, summed over the last axis."""
    var0, var1 = jnp.exp(2 * log_std0), jnp.exp(2 * log_std1)
    kl = log_std1 - log_std0 + (var0 + (mean0 - mean1) ** 2) / (2 * var1) - 0.5
    return jnp.sum(kl, axis=-1)
