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

Params checks (:class:`EnvParamsError`, a ``ValueError`` naming the field):

* ``env.validate(params, batch_dims=None) -> int``: at the Python boundary, on concrete
  params (e.g. a sweep's ``[changes]`` batch with ``batch_dims=1``) before compiling:
  structure, shapes, one batch shape, dtype kinds, finiteness, value ranges.
* ``env.check_params(params, batch_dims=None, *, finite=True) -> int``: the structural
  part (and finiteness when concrete). ``reset``/``step`` call it with ``batch_dims=0``
  at trace time, so params of another env or a batched field in an unbatched call fail
  there, and jitted programs pay nothing.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Any

import chex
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

    def project_params(self, params: Any) -> Any:
        """The nearest environment to ``params`` that keeps the invariants
        :meth:`sample_params` guarantees (for params made by interpolating two sampled
        ones, as a drifting stream does). Unbatched, traceable; the identity here."""
        return params

    def check_params(
        self, params: Any, batch_dims: int | None = None, *, finite: bool = True
    ) -> int:
        """Check that ``params`` has this env's structure; return the number of batch dims.

        Compares against :meth:`default_params`: the same pytree (same fields), every
        field of the reference shape behind one common batch shape (``batch_dims``
        leading dims when given; 0 for the unbatched params ``reset``/``step`` see) and of
        the reference dtype kind (float/int/bool). Values are checked to be finite
        (``chex.assert_tree_all_finite``) when they are concrete and ``finite``; under
        ``jit``/``vmap`` only the static part runs, at trace time, so ``reset``/``step``
        call this with ``batch_dims=0, finite=False`` at no run-time cost.

        Args:
          params: an ``EnvParams`` pytree, batched or not.
          batch_dims: required number of leading batch dims (None: any, but common).
          finite: also check that concrete values are finite (a device-to-host copy).

        Returns:
          The number of leading batch dims.

        Raises:
          EnvParamsError: naming the offending field, its shape and the expected one.
        """
        ref_leaves = jax.tree_util.tree_flatten_with_path(self._ref_struct)[0]
        try:
            chex.assert_trees_all_equal_structs(params, self._ref_struct)
        except (AssertionError, ValueError, TypeError):
            raise EnvParamsError(self._structure_message(params)) from None
        leaves = jax.tree_util.tree_leaves(params)
        found: tuple[str, tuple] | None = None  # (first field, its batch shape)
        for (path, ref), leaf in zip(ref_leaves, leaves, strict=True):
            name = jax.tree_util.keystr(path)
            shape = tuple(np.shape(leaf))
            nb = len(shape) - len(ref.shape) if batch_dims is None else batch_dims
            batch = shape[:nb] if 0 <= nb <= len(shape) else None
            try:
                chex.assert_shape(leaf, (*(batch or ()), *ref.shape))
                if batch is None:
                    raise AssertionError
            except AssertionError:
                raise EnvParamsError(
                    self._shape_message(name, shape, ref.shape, batch_dims)
                ) from None
            if found is None:
                found = (name, batch)
            elif batch != found[1]:
                raise EnvParamsError(
                    f"{self.name}: params field {name} has batch shape {batch}, but field "
                    f"{found[0]} has {found[1]} (all fields share one batch shape)"
                )
            dtype = np.dtype(leaf.dtype) if hasattr(leaf, "dtype") else np.result_type(leaf)
            if _KIND.get(dtype.kind) != _KIND.get(ref.dtype.kind):
                raise EnvParamsError(
                    f"{self.name}: params field {name} has dtype {dtype}, "
                    f"expected a {_KIND.get(ref.dtype.kind)} field like {ref.dtype}"
                )
        if finite and not any(isinstance(x, jax.core.Tracer) for x in leaves):
            for (path, _), leaf in zip(ref_leaves, leaves, strict=True):
                try:
                    chex.assert_tree_all_finite(leaf)
                except AssertionError:
                    n_bad = int(np.size(leaf) - np.count_nonzero(np.isfinite(np.asarray(leaf))))
                    raise EnvParamsError(
                        f"{self.name}: params field {jax.tree_util.keystr(path)} has "
                        f"{n_bad} non-finite value(s) (NaN or inf)"
                    ) from None
        return 0 if found is None else len(found[1])

    def _shape_message(self, name: str, shape: tuple, ref: tuple, batch_dims: int | None) -> str:
        msg = f"{self.name}: params field {name} has shape {shape}, expected {ref}"
        if batch_dims is None:
            return msg + " behind optional batch dims (params of another environment?)"
        trailing_ok = len(shape) >= len(ref) and shape[len(shape) - len(ref) :] == ref
        if trailing_ok:
            got = len(shape) - len(ref)
            return msg + (
                f" behind {batch_dims} batch dim(s), but it has {got} batch dim(s)"
                + (" (unbatched params expected: vmap over the batch)" if batch_dims == 0 else "")
            )
        return msg + f" behind {batch_dims} batch dim(s) (params of another environment?)"

    def _structure_message(self, params: Any) -> str:
        """Which fields differ between ``params`` and this env's params (by path)."""
        ref = self._ref_struct

        def fields(tree):
            return [
                jax.tree_util.keystr(p) for p, _ in jax.tree_util.tree_flatten_with_path(tree)[0]
            ]

        want, got = fields(ref), fields(params)
        parts = [
            f"{self.name}: params of type {type(params).__name__} are not this env's "
            f"{type(ref).__name__} (params of another environment?)"
        ]
        if missing := [f for f in want if f not in got]:
            parts.append(f"missing fields {', '.join(missing)}")
        if extra := [f for f in got if f not in want]:
            parts.append(f"unexpected fields {', '.join(extra)}")
        return "; ".join(parts)

    def check_values(self, params: Any) -> None:
        """Env-specific range checks on concrete (possibly batched) params; override.

        Raises:
          EnvParamsError: naming the field whose values are out of range.
        """

    def embed_reason(self, source: Environment, horizon: int) -> str | None:
        """Why this env's program cannot run the episodes of ``source``'s params (None:
        it can, via :meth:`embed_params`). Suites of different envs share one compiled
        program when one env embeds the others (:mod:`irljax.fuse`). Default: only the
        env itself (the same id)."""
        if source is self or source.name == self.name:
            return None
        return f"{self.name} does not embed {source.name}"

    def embed_params(self, params: Any, source: Environment, horizon: int) -> Any:
        """``source``'s (possibly batched) params as this env's, with the same episodes
        for every ``horizon``-step rollout; see :meth:`embed_reason`."""
        reason = self.embed_reason(source, horizon)
        if reason is not None:
            raise EnvParamsError(reason)
        return params

    def validate(self, params: Any, batch_dims: int | None = None) -> int:
        """The Python-boundary check of params before compiling: call it on concrete
        params, e.g. a sweep's ``[changes]``-batched (prev, new) params with
        ``batch_dims=1``.

        Runs :meth:`check_params` (structure, shapes, one common batch shape, dtype
        kinds, finiteness) and :meth:`check_values` (the env's value ranges).

        Args:
          params: concrete ``EnvParams`` (not traced).
          batch_dims: required number of leading batch dims (None: any).

        Returns:
          The number of leading batch dims.

        Raises:
          EnvParamsError: (a ``ValueError``) naming the offending field.
        """
        if any(isinstance(x, jax.core.Tracer) for x in jax.tree_util.tree_leaves(params)):
            raise EnvParamsError(f"{self.name}: validate needs concrete params, got traced ones")
        nb = self.check_params(params, batch_dims)
        self.check_values(params)
        return nb

    @functools.cached_property
    def _ref_struct(self) -> Any:
        return jax.eval_shape(self.default_params)


# dtype kinds a params field may take, by the kind of its reference.
_KIND = {"f": "float", "i": "integer", "u": "integer", "b": "bool"}


def require(env: Environment, params: Any, field: str, ok, what: str) -> None:
    """Raise :class:`EnvParamsError` unless ``ok(values)`` holds for every value of ``field``.

    Args:
      env: the environment (for the message).
      params: concrete params, batched or not.
      field: attribute name of the params field.
      ok: ``np.ndarray -> bool array`` of the admissible values.
      what: the admissible set in words, e.g. ``"> 0"``.
    """
    x = np.asarray(getattr(params, field))
    bad = ~np.asarray(ok(x), bool)
    if bad.any():
        raise EnvParamsError(
            f"{env.name}: params field .{field} must be {what}; got {x[bad].ravel()[:3].tolist()}"
            f" ({int(bad.sum())} of {x.size} values)"
        )
