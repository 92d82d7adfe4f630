"""Pictures of environments: point worlds like the paper's Fig. 4 (start, goal, puddles,
trajectories) and MJX rollouts as brax's HTML viewer (:func:`rollout_html`)."""

from __future__ import annotations

import dataclasses
import warnings
from pathlib import Path
from typing import Any

import numpy as np


def draw_point_world(params, trajectories=None, ax=None, title: str | None = None):
    """Draw one point-world instance on a matplotlib axis.

    Args:
      params: a single (unbatched) ``PointParams``.
      trajectories: optional [N, T, 2] positions (or a list of [T, 2]).
    """
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle, Rectangle

    if ax is None:
        _, ax = plt.subplots(figsize=(4, 4))
    ax.add_patch(Rectangle((-0.5, -0.5), 1.0, 1.0, fill=False, lw=1, ls="--", color="grey"))
    for c, r in zip(
        np.asarray(params.puddle_centers), np.asarray(params.puddle_radii), strict=True
    ):
        ax.add_patch(Circle(tuple(c), float(r), color="black"))
    if trajectories is not None:
        for traj in trajectories:
            traj = np.asarray(traj)
            ax.plot(traj[:, 0], traj[:, 1], lw=1, alpha=0.7)
    s, g = np.asarray(params.start), np.asarray(params.goal)
    ax.plot(*s, "o", color="tab:blue", ms=8)
    ax.annotate("S", s, textcoords="offset points", xytext=(5, 5))
    ax.plot(*g, "*", color="tab:red", ms=12)
    ax.annotate("G", g, textcoords="offset points", xytext=(5, 5))
    ax.set_xlim(-0.6, 0.6)
    ax.set_ylim(-0.6, 0.6)
    ax.set_aspect("equal")
    if title:
        ax.set_title(title)
    return ax


def figure4(path: str, seed: int = 0) -> str:
    """Write a Fig. 4-style PNG: one sampled change (before/after) for each type."""
    import jax
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    import envs

    fig, axes = plt.subplots(2, 3, figsize=(10, 7))
    for col, (name, label) in enumerate(
        [
            ("nav-I", "Type I: goal changes"),
            ("nav-II", "Type II: puddles change"),
            ("nav-III", "Type III: both change"),
        ]
    ):
        env = envs.make(name)
        prev, new = env.sample_change(jax.random.key(seed + col))
        draw_point_world(prev, ax=axes[0, col], title=f"{label}\nM(t-1)")
        draw_point_world(new, ax=axes[1, col], title="M(t)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _qpos_trajectory(trajectory: Any) -> np.ndarray:
    """[T, nq] from qpos [T, nq], a stacked ``MjxState``/``mjx.Data`` or a list of them."""
    if isinstance(trajectory, (list, tuple)):
        return np.stack([_qpos_trajectory(s).reshape(-1) for s in trajectory])
    data = getattr(trajectory, "data", trajectory)  # MjxState -> mjx.Data
    return np.asarray(getattr(data, "qpos", data), np.float64)


def params_mj_model(env, env_params):
    """A fresh host ``MjModel`` of ``env``'s MJCF with every field ``env.model(params)`` changes.

    Brax's ``<custom>`` numerics are dropped: they tune brax's own pipelines only, and
    ``brax.io.mjcf.load_model`` checks their per-body sizes against brax's fused bodies
    (``reacher.xml``'s 3 values for 4 unfused bodies), while MJX keeps every body.

    Args:
      env: an :class:`envs.mjx_base.MjxEnv`.
      env_params: unbatched params of ``env``.
    """
    import xml.etree.ElementTree as ET

    import mujoco

    from envs.mjx_base import mjcf_xml

    root = ET.fromstring(mjcf_xml(env.xml_file))
    for custom in root.findall("custom"):
        root.remove(custom)
    mj = mujoco.MjModel.from_xml_string(ET.tostring(root, encoding="unicode"))
    model = env.model(env_params)
    for f in dataclasses.fields(model):
        new = getattr(model, f.name)
        old = getattr(mj, f.name, None)
        if new is getattr(env.sys, f.name) or not isinstance(old, np.ndarray):
            continue  # unchanged by params, or not an array field of MjModel
        new = np.asarray(new)
        if old.shape == new.shape and not np.allclose(old, new, rtol=1e-6, atol=0):
            old[...] = new
    return mj


def rollout_html(
    env_name: str, env_params, trajectory, path: str | Path, height: int = 480
) -> Path:
    """Write a trajectory of an MJX env as one HTML file of brax's viewer (brax.io.html).

    The file holds the system (brax's ``System`` from the env's MJCF, with what
    ``env_params`` change, e.g. Reacher's link radius) and the link poses of every step,
    from MuJoCo's forward kinematics of each ``qpos``. It needs no server; the viewer's
    JavaScript (three.js, brax's viewer.js) loads from public CDNs when opened.

    Args:
      env_name: registry id of an MJX env (``reacher-I``, ..., ``halfcheetah``).
      env_params: unbatched params of that env (validated).
      trajectory: qpos [T, nq], or the env's states stacked over T (``MjxState`` or
        ``mjx.Data`` with ``qpos`` [T, nq], e.g. a ``lax.scan`` output), or a list of them.
      path: output file (parent folders are created).
      height: viewer height in pixels.

    Returns:
      ``path``, as a ``Path``.
    """
    import mujoco
    from brax import base
    from brax.io import html, mjcf

    import envs
    from envs.mjx_base import MjxEnv

    env = envs.make(env_name)
    if not isinstance(env, MjxEnv):
        raise ValueError(f"rollout_html renders MJX envs; {env_name!r} is not one")
    env.validate(env_params, batch_dims=0)
    qpos = _qpos_trajectory(trajectory)
    if qpos.ndim == 1:
        qpos = qpos[None]
    nq = env.mj_model.nq
    if qpos.ndim != 2 or qpos.shape[-1] != nq or qpos.shape[0] == 0:
        raise ValueError(f"{env_name}: expected qpos of shape [T, {nq}], got {qpos.shape}")
    if not np.all(np.isfinite(qpos)):
        raise ValueError(f"{env_name}: the trajectory has non-finite qpos")
    mj = params_mj_model(env, env_params)
    with warnings.catch_warnings():  # brax's notice that its own pipelines are unmaintained
        warnings.filterwarnings("ignore", "Brax System", UserWarning)
        sys = mjcf.load_model(mj)
    data = mujoco.MjData(mj)
    states = []
    zeros = np.zeros((mj.nbody - 1, 3))
    for q in qpos:
        data.qpos[:] = q
        mujoco.mj_kinematics(mj, data)
        x = base.Transform(pos=data.xpos[1:].copy(), rot=data.xquat[1:].copy())
        xd = base.Motion(vel=zeros, ang=zeros)
        states.append(base.State(q=q, qd=np.zeros(mj.nv), x=x, xd=xd, contact=None))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(html.render(sys, states, height=height, colab=False))
    return path
