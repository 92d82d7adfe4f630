"""The functional environment API shared by every irljax environment.

Contract (gymnax-like):

* ``env.reset(key, params) -> (obs, state)``
* ``env.step(key, state, action, params) -> (obs, state, reward, done, info)``

``params`` is an ``EnvParams`` pytree: every quantity that changes between
environments (goal, puddle centres, physics values, goal velocity) is a leaf,
so a batch of environments is a batch of params and ``jax.vmap`` runs them in
one program. Shape-setting values (number of puddles, horizon, model
structure) live on the environment object and are static.

``step`` does no auto-reset: callers run fixed-horizon episodes and mask the
steps after ``done`` (see :func:`irljax.rollout.rollout`).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np


@dataclasses.dataclass(frozen=True)
class Box:
    """A box-shaped space: ``low <= x <= high`` elementwise."""

    low: np.ndarray
    high: np.ndarray

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(np.shape(self.low))

    @property
    def volume(self) -> float:
        """Lebesgue volume (infinite for unbounded spaces)."""
        return float(np.prod(np.asarray(self.high, np.float64) - np.asarray(self.low, np.float64)))

    def contains(self, x: jax.Array) -> jax.Array:
        return jnp.all((x >= self.low) & (x <= self.high))


class EnvParamsError(ValueError):
    """Raised when env params do not match an environment's parameter structure."""


class Environment:
    """Base class. Subclasses set ``name``, ``horizon``, spaces, and implement the API."""

    name: str = "env"
    horizon: int = 100

    # -- API ---------------------------------------------------------------
    def default_params(self) -> Any:
        raise NotImplementedError

    def sample_params(self, key: jax.Array) -> Any:
        """Draw one random environment (the change distribution of this env type)."""
        raise NotImplementedError

    def reset(self, key: jax.Array, params: Any) -> tuple[jax.Array, Any]:
        raise NotImplementedError

    def step(
        self, key: jax.Array, state: Any, action: jax.Array, params: Any
    ) -> tuple[jax.Array, Any, jax.Array, jax.Array, dict]:
        raise NotImplementedError

    @property
    def observation_space(self) -> Box:
        raise NotImplementedError

    @property
    def action_space(self) -> Box:
        raise NotImplementedError

    @property
    def obs_size(self) -> int:
        return int(np.prod(self.observation_space.shape))

    @property
    def action_size(self) -> int:
        return int(np.prod(self.action_space.shape))

    # -- helpers -----------------------------------------------------------
    def sample_change(self, key: jax.Array) -> tuple[Any, Any]:
        """Draw a change M_{t-1} -> M_t: two independent environments of this type."""
        k_prev, k_new = jax.random.split(key)
        return self.sample_params(k_prev), self.sample_params(k_new)

    def check_params(self, params: Any, batch_dims: int | None = None) -> int:
        """Check that ``params`` has this env's structure; return the number of batch dims.

        Raises:
          EnvParamsError: with the offending field and the expected shape.
        """
        ref = self.default_params()
        ref_leaves, ref_def = jax.tree_util.tree_flatten_with_path(ref)
        try:
            leaves, tdef = jax.tree_util.tree_flatten_with_path(params)
        except Exception as e:  # pragma: no cover - defensive
            raise EnvParamsError(f"{self.name}: params are not a pytree: {e}") from e
        if tdef != ref_def:
            raise EnvParamsError(
                f"{self.name}: params structure {tdef} does not match expected {ref_def}"
            )
        found = None
        for (path, ref_leaf), (_, leaf) in zip(ref_leaves, leaves, strict=True):
            rs, s = np.shape(ref_leaf), np.shape(leaf)
            name = jax.tree_util.keystr(path)
            nb = len(s) - len(rs)
            if nb < 0 or tuple(s[nb:]) != tuple(rs):
                raise EnvParamsError(
                    f"{self.name}: params field {name} has shape {s}, expected {rs} "
                    "(optionally with leading batch dimensions)"
                )
            if found is None:
                found = (nb, s[:nb])
            elif (nb, s[:nb]) != found:
                raise EnvParamsError(
                    f"{self.name}: params field {name} has batch shape {s[:nb]}, "
                    f"other fields have {found[1]}"
                )
        nb = 0 if found is None else found[0]
        if batch_dims is not None and nb != batch_dims:
            raise EnvParamsError(
                f"{self.name}: expected {batch_dims} batch dimension(s) in params, got {nb}"
            )
        return nb
