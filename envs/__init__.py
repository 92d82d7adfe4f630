"""irljax environments: pure-JAX point worlds and MJX locomotion, with changes as params.

>>> import envs, jax
>>> env = envs.make("nav-I")
>>> params = env.sample_params(jax.random.key(0))
>>> obs, state = env.reset(jax.random.key(1), params)
"""

from __future__ import annotations

import importlib
from collections.abc import Callable

from envs.base import Box, Environment, EnvParamsError

# name -> (module, factory, description). MJX envs import mujoco lazily.
_REGISTRY: dict[str, tuple[str, str, str]] = {
    "nav-I": ("envs.point", "nav_type1", "2-D navigation, the goal changes (Type I)"),
    "nav-II": ("envs.point", "nav_type2", "puddle world, the puddles change (Type II)"),
    "nav-III": ("envs.point", "nav_type3", "puddle world, goal and puddles change (Type III)"),
}


def register(name: str, module: str, factory: str, description: str = "") -> None:
    """Add an environment factory to the registry (used by the MJX modules)."""
    _REGISTRY[name] = (module, factory, description)


def _register_optional() -> None:
    try:
        importlib.import_module("envs.mjx_registry")
    except ModuleNotFoundError as e:  # only a missing registry module is optional
        if e.name != "envs.mjx_registry":
            raise


def registered() -> dict[str, str]:
    """All environment ids with a one-line description."""
    _register_optional()
    return {k: v[2] for k, v in _REGISTRY.items()}


def make(name: str, **kwargs) -> Environment:
    """Build an environment by id. Raises ``ValueError`` listing valid ids for an unknown one."""
    _register_optional()
    if name not in _REGISTRY:
        valid = ", ".join(sorted(_REGISTRY))
        raise ValueError(f"unknown environment {name!r}; valid environments: {valid}")
    module, factory, _ = _REGISTRY[name]
    fn: Callable[..., Environment] = getattr(importlib.import_module(module), factory)
    return fn(**kwargs)


__all__ = ["Box", "Environment", "EnvParamsError", "make", "register", "registered"]
