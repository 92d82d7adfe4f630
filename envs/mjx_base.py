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

Assets: the MJCF files brax ships (``brax/envs/assets/*.xml`` of the installed brax,
themselves gym's), read from the package and patched in memory by :func:`mjcf_xml`
(only HalfCheetah needs a patch, see :func:`_density_for_total_mass`). What params
change is set on the compiled model inside ``reset``/``step``, not in the XML.
"""

from __future__ import annotations

import importlib.util
import xml.etree.ElementTree as ET
from collections.abc import Callable
from pathlib import Path

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from flax import struct
from mujoco import mjx

from envs.base import Box, Environment

DEFAULT_SOLVER_ITERATIONS = 1
DEFAULT_LS_ITERATIONS = 4


@struct.dataclass
class MjxState:
    """Environment state: the MJX physics data and the step counter."""

    data: mjx.Data
    t: jax.Array  # [] int32


def brax_asset(xml_file: str) -> Path:
    """Path of ``brax/envs/assets/<xml_file>`` in the installed brax (not imported)."""
    spec = importlib.util.find_spec("brax")
    if spec is None or not spec.submodule_search_locations:
        raise ModuleNotFoundError(
            "the MJX environments read their MJCF from brax: pip install brax"
        )
    path = Path(next(iter(spec.submodule_search_locations))) / "envs" / "assets" / xml_file
    if not path.is_file():
        raise FileNotFoundError(f"brax has no MJCF {xml_file!r} (looked for {path})")
    return path


def _density_for_total_mass(root: ET.Element) -> None:
    """Replace ``<compiler settotalmass="M">`` by the geom density that gives mass M.

    MuJoCo 4 deprecates ``settotalmass`` (brax's half_cheetah.xml uses it, M = 14). With
    every mass from geoms of the default density 1000, scaling that density by
    ``M / (unscaled total mass)`` gives the same body masses and inertias (to 1e-15).
    """
    compiler = root.find("compiler")
    if compiler is None or "settotalmass" not in compiler.attrib:
        return
    total = float(compiler.attrib.pop("settotalmass"))
    if root.find(".//inertial") is not None or any(
        "mass" in g.attrib or "density" in g.attrib for g in root.iter("geom")
    ):
        raise ValueError("settotalmass patch: expects every mass from the default density")
    unscaled = mujoco.MjModel.from_xml_string(ET.tostring(root, encoding="unicode"))
    density = 1000.0 * total / float(np.sum(unscaled.body_mass))
    default = root.find("default")
    if default is None:
        default = ET.SubElement(root, "default")
    geom = default.find("geom")
    if geom is None:
        geom = ET.SubElement(default, "geom")
    geom.set("density", repr(density))


# xml_file -> in-memory patches of brax's file (our modifications, nothing else).
PATCHES: dict[str, tuple[Callable[[ET.Element], None], ...]] = {
    "half_cheetah.xml": (_density_for_total_mass,),
}


def mjcf_xml(xml_file: str) -> str:
    """Brax's MJCF ``xml_file`` with our patches (:data:`PATCHES`) applied, as a string."""
    root = ET.parse(brax_asset(xml_file)).getroot()
    for patch in PATCHES.get(xml_file, ()):
        patch(root)
    return ET.tostring(root, encoding="unicode")


def load_model(
    xml_file: str,
    solver_iterations: int = DEFAULT_SOLVER_ITERATIONS,
    ls_iterations: int = DEFAULT_LS_ITERATIONS,
) -> mujoco.MjModel:
    """Compile :func:`mjcf_xml` of ``xml_file`` and set the (speed-oriented) solver options."""
    mj_model = mujoco.MjModel.from_xml_string(mjcf_xml(xml_file))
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
