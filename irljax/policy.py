"""Gaussian MLP policy (paper eq. 3): two hidden layers of 100 ReLU units, a linear
mean head and a state-independent learned log standard deviation."""

from __future__ import annotations

from collections.abc import Sequence

import flax.linen as nn
import jax
import jax.numpy as jnp

LOG_2PI = float(jnp.log(2 * jnp.pi))


class GaussianMLP(nn.Module):
    """``obs [..., O] -> (mean [..., A], log_std [A])``."""

    action_size: int
    hidden: Sequence[int] = (100, 100)
    init_log_std: float = 0.0
    tanh_mean: bool = False

    @nn.compact
    def __call__(self, obs: jax.Array) -> tuple[jax.Array, jax.Array]:
        x = obs
        for h in self.hidden:
            x = nn.relu(nn.Dense(h)(x))
        mean = nn.Dense(self.action_size)(x)
        if self.tanh_mean:
            mean = jnp.tanh(mean)
        log_std = self.param(
            "log_std", nn.initializers.constant(self.init_log_std), (self.action_size,)
        )
        return mean, log_std


def gaussian_logp(mean: jax.Array, log_std: jax.Array, action: jax.Array) -> jax.Array:
    """Log density of a diagonal Gaussian, summed over the last (action) axis."""
    z = (action - mean) * jnp.exp(-log_std)
    return jnp.sum(-0.5 * z**2 - log_std - 0.5 * LOG_2PI, axis=-1)


def gaussian_kl(mean0, log_std0, mean1, log_std1) -> jax.Array:
    """KL(N0 || N1) of diagonal Gaussians, summed over the last axis."""
    var0, var1 = jnp.exp(2 * log_std0), jnp.exp(2 * log_std1)
    kl = log_std1 - log_std0 + (var0 + (mean0 - mean1) ** 2) / (2 * var1) - 0.5
    return jnp.sum(kl, axis=-1)
