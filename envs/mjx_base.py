"""Shared machinery of the MJX environments (Reacher, Swimmer, Hopper, HalfCheetah).

Each environment holds one static ``mjx.Model`` (the MJCF structure, compiled once
on the host) and rebuilds the few fields its params change with ``Model.replace``
inside the traced ``reset``/``step``, so ``jax.vmap`` over a batch of params runs a
batch of different robots in one program. ``step`` does no Python-side work: the
``n_frames`` physics substeps are one ``lax.scan`` of ``mjx.step``.

Solver options: MuJoCo's Newton solver with few iterations, set per env class
(``solver_iterations`` / ``ls_iterations``; brax's assets ask for 4-8 iterations and
up to 50 line-search steps). Measured on an H100 for HalfCheetah: 0.39M env-steps/s
with brax's defaults, 2.6M/s with 1/4. Reacher, Swimmer and Hopper use 1/4; HalfCheetah
uses 2/4 because one iteration lets it pop (see :class:`envs.mjx_locomotion.HalfCheetah`).
Override with the ``solver_iterations`` and ``ls_iterations`` constructor arguments.
"""

from __future__ import annotations

from pathlib import Path

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from flax import struct
from mujoco import mjx

from envs.base import Box, Environment

ASSETS = Path(__file__).resolve().parent / "assets"

DEFAULT_SOLVER_ITERATIONS = 1
DEFAULT_LS_ITERATIONS = 4


@struct.dataclass
class MjxState:
    """Environment state: the MJX physics data and the step counter."""

    data: mjx.Data
    t: jax.Array  # [] int32


def load_model(
    xml_file: str,
    solver_iterations: int = DEFAULT_SOLVER_ITERATIONS,
    ls_iterations: int = DEFAULT_LS_ITERATIONS,
) -> mujoco.MjModel:
    """Compile ``envs/assets/<xml_file>`` and set the (speed-oriented) solver options."""
    mj_model = mujoco.MjModel.from_xml_path(str(ASSETS / xml_file))
    mj_model.opt.iterations = int(solver_iterations)
    mj_model.opt.ls_iterations = int(ls_iterations)
    return mj_model


class MjxEnv(Environment):
    """Base class: one static ``mjx.Model`` plus a params -> model hook.

    Subclasses set ``xml_file``, ``n_frames`` and the solver defaults and implement ``default_params``,
    ``sample_params``, ``reset``, ``step`` and ``model`` (params -> ``mjx.Model``).

    Args:
      name: registry id.
      horizon: episode length H (``done`` is true from step H on).
      solver_iterations / ls_iterations: MuJoCo ``opt.iterations`` / ``opt.ls_iterations``
        (None: the class's defaults).
    """

    xml_file: str = ""
    n_frames: int = 1
    solver_iterations: int = DEFAULT_SOLVER_ITERATIONS
    ls_iterations: int = DEFAULT_LS_ITERATIONS

    def __init__(
        self,
        name: str,
        horizon: int = 100,
        solver_iterations: int | None = None,
        ls_iterations: int | None = None,
    ):
        self.name = name
        self.horizon = int(horizon)
        if solver_iterations is not None:
            self.solver_iterations = int(solver_iterations)
        if ls_iterations is not None:
            self.ls_iterations = int(ls_iterations)
        self.mj_model = load_model(self.xml_file, self.solver_iterations, self.ls_iterations)
        # The JAX implementation is pinned: it is the one that runs on CPU and GPU alike
        # and the one whose Model fields ``replace`` can swap under vmap.
        self.sys: mjx.Model = mjx.put_model(self.mj_model, impl="jax")
        self._data0: mjx.Data = mjx.make_data(self.sys)
        self.dt = float(self.mj_model.opt.timestep) * self.n_frames
        ctrl = np.asarray(self.mj_model.actuator_ctrlrange, np.float32)
        self._act_low, self._act_high = ctrl[:, 0], ctrl[:, 1]

    # -- spaces --------------------------------------------------------------
    @property
    def action_space(self) -> Box:
        return Box(self._act_low.copy(), self._act_high.copy())

    @property
    def observation_space(self) -> Box:
        n = self._obs_size
        return Box(np.full(n, -np.inf, np.float32), np.full(n, np.inf, np.float32))

    _obs_size: int = 0

    # -- physics -------------------------------------------------------------
    def model(self, params) -> mjx.Model:
        """The ``mjx.Model`` of the environment described by ``params`` (traced)."""
        return self.sys

    def clip_action(self, action: jax.Array) -> jax.Array:
        return jnp.clip(jnp.asarray(action, jnp.float32), self._act_low, self._act_high)

    def init_data(self, qpos: jax.Array, qvel: jax.Array) -> mjx.Data:
        """Fresh data at (qpos, qvel); derived quantities are recomputed by ``mjx.step``."""
        return self._data0.replace(qpos=qpos.astype(jnp.float32), qvel=qvel.astype(jnp.float32))

    def physics(self, model: mjx.Model, data: mjx.Data, ctrl: jax.Array) -> mjx.Data:
        """``n_frames`` MJX substeps with a held control."""
        data = data.replace(ctrl=ctrl)

        def substep(d, _):
            return mjx.step(model, d), None

        data, _ = jax.lax.scan(substep, data, None, length=self.n_frames)
        return data
