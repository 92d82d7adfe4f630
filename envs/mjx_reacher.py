"""MJX Reacher (paper Section IV-C): a 2-link planar arm reaching a target.

* ``reacher-I``   (Type I): the target moves, uniformly over the reachable disc
  ``|target| <= 0.2`` (area-uniform).
* ``reacher-II``  (Type II): the physics the authors' code changes (SPEC s.9; their
  ``myrllib/envs/mujoco/reacher.py``, ``ReacherDynaEnvV2/V3``, which load one of the
  assets ``reacher_0..5.xml``): the elbow (``joint1``) range ``+-r``, ``r ~ U[1.5,
  3.0]`` (their assets: 3.0/2.5/2.0/1.5), and the ``link0`` capsule radius ``~
  U[0.005, 0.01]`` (their assets: 0.01/0.008/0.005), with the mass and inertia of
  ``body0`` recomputed from the capsule and the density as MuJoCo's compiler does.
  Their six assets change one of the two at a time; we draw both, independently,
  over the hull of their values. ``joint0`` damping and armature stay at the MJCF's
  1.0, as in every one of their assets. The target stays at (0.1, -0.1), the MJCF's
  ``init_qpos`` (their Type II target is (0.1, 0.1): set the ``target`` leaf).
* ``reacher-III`` (Type III): both.
* ``reacher-II-wide`` / ``reacher-III-wide``: Types II/III with our earlier, wider
  physics change: as above plus ``joint0`` damping and armature ``~ U[0.5, 2.0]``
  (defaults 1.0). The authors never change damping or armature; with joint0's
  armature of 1 the radius moves joint0's effective inertia by only 0.01%, so the
  authors' Type II is mostly the elbow range; the wide variant also changes joint0's dynamics.

Asset: brax's (= gym's) ``reacher.xml``, timestep 0.01, frame skip 2 (gym and brax),
so one env step is 0.02 s. Solver: Newton, ``opt.iterations = 1``,
``opt.ls_iterations = 4``; the arm has no contacts (every geom has contype 0), the only
constraints are the elbow limit and the target slides' limits, which one Newton
iteration solves well.

Observation (11, as gym's Reacher): ``cos(q0, q1), sin(q0, q1), target_xy (qpos[2:4]),
qvel[0:2], fingertip - target (xyz)``, from the post-step kinematics. Action (2):
torques in [-1, 1] (gear 200). Reward: ``-|fingertip - target| - ctrl_cost * |a|^2``,
``ctrl_cost = 0.01`` by default (the authors: 0.01 on Type I, 1.0 on Types II/III; a
params leaf). The distance is the one after the step by default
(``reward_before_step = 0``); ``reward_before_step = 1`` takes it before the step, as
the authors' three Reacher classes do (SPEC s.9: they compute ``fingertip - target``
and then call ``do_simulation``). Done at ``t >= horizon`` (100).

Not recomputed when the radius/armature change: ``dof_invweight0`` and
``body_invweight0`` (they only scale constraint softness; with armature 1 on both arm
joints the compiled ``dof_invweight0`` of the elbow moves by < 1e-5 over the radius
range) and ``geom_rbound`` (link0 never collides).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct
from mujoco import mjx

from envs.base import require
from envs.mjx_base import MjxEnv, MjxState

TARGET_DISC_RADIUS = 0.2
DEFAULT_TARGET = (0.1, -0.1)
# Sampling ranges of Type II/III (uniform, inclusive of the MJCF defaults): the hull of
# the authors' assets reacher_0..5.xml (elbow range, link0 radius).
ELBOW_RANGE = (1.5, 3.0)
LINK0_RADIUS = (0.005, 0.01)
# Only the ``-wide`` variants draw these (the authors keep the MJCF's 1.0).
JOINT0_DAMPING = (0.5, 2.0)
JOINT0_ARMATURE = (0.5, 2.0)
INIT_QPOS_NOISE = 0.1
INIT_QVEL_NOISE = 0.005


@struct.dataclass
class ReacherParams:
    """Everything that differs between two Reacher environments (all float32)."""

    target: jax.Array  # [2] target position (x, y)
    elbow_range: jax.Array  # [] joint1 limited to [-elbow_range, elbow_range] (rad)
    link0_radius: jax.Array  # [] link0 capsule radius (m); sets body0 mass/inertia
    joint0_damping: jax.Array  # [] dof_damping of joint0
    joint0_armature: jax.Array  # [] dof_armature of joint0
    ctrl_cost: jax.Array  # [] weight of |a|^2 in the reward
    # [] 0.0: the reward's distance is the one after the step (default); 1.0: before
    # the step, as the authors' code (SPEC s.9). A 0/1 switch (a float leaf, so a
    # sweep can set it per profile).
    reward_before_step: jax.Array


def capsule_mass_inertia(
    radius: jax.Array, half_length: float, density: float
) -> tuple[jax.Array, jax.Array]:
    """Mass and principal inertia [I_perp, I_perp, I_axial] of a solid capsule.

    The formula of MuJoCo's compiler (``mjCGeom::SetInertia``): a cylinder of length
    ``2 * half_length`` plus two hemispheres displaced along the axis.
    """
    r = radius
    height = 2.0 * half_length
    sphere_mass = density * 4.0 / 3.0 * jnp.pi * r**3
    cyl_mass = density * jnp.pi * r**2 * height
    i_axial = cyl_mass * r**2 / 2.0 + sphere_mass * 2.0 * r**2 / 5.0
    i_perp = cyl_mass * (3.0 * r**2 + height**2) / 12.0 + sphere_mass * (
        2.0 * r**2 / 5.0 + height**2 / 4.0 + 3.0 * height * r / 8.0
    )
    return sphere_mass + cyl_mass, jnp.stack([i_perp, i_perp, i_axial])


class Reacher(MjxEnv):
    """MJX Reacher; ``move_target`` / ``move_physics`` choose what the sampler redraws.

    Args:
      name: registry id.
      move_target: redraw the target in the reachable disc (Types I, III).
      move_physics: redraw the elbow range and the link0 radius (Types II, III; the
        authors' change, SPEC s.9).
      wide_physics: with ``move_physics``, also redraw joint0 damping and armature over
        ``JOINT0_DAMPING`` / ``JOINT0_ARMATURE`` (the ``-wide`` variants).
      horizon, solver_iterations, ls_iterations: see :class:`envs.mjx_base.MjxEnv`.
    """

    xml_file = "reacher.xml"
    n_frames = 2
    _obs_size = 11

    def __init__(
        self, name: str, move_target: bool, move_physics: bool, wide_physics: bool = False, **kw
    ):
        if wide_physics and not move_physics:
            raise ValueError("wide_physics needs move_physics")
        self.move_target = move_target
        self.move_physics = move_physics
        self.wide_physics = wide_physics
        super().__init__(name, **kw)
        m = self.mj_model
        self._body0 = m.body("body0").id
        self._joint1 = m.joint("joint1").id
        self._dof0 = int(m.jnt_dofadr[m.joint("joint0").id])
        self._link0 = m.geom("link0").id
        self._fingertip = m.body("fingertip").id
        self._target = m.body("target").id
        if not m.jnt_limited[self._joint1]:
            raise ValueError("reacher.xml: joint1 must be limited for elbow_range to act")
        if int(np.sum(m.geom_bodyid == self._body0)) != 1:
            raise ValueError("reacher.xml: body0 must hold link0 only")
        r0, h = (float(v) for v in m.geom_size[self._link0, :2])
        self._half_length = h
        # Density from the compiled mass, so the recomputation matches the MJCF's.
        vol = np.pi * r0**2 * 2 * h + 4.0 / 3.0 * np.pi * r0**3
        self._density = float(m.body_mass[self._body0]) / vol
        self._mass0 = float(m.body_mass[self._body0])
        # Bodies whose subtree contains body0 (world and body0 itself).
        self._subtree_ids = np.array([0, self._body0])

    def default_params(self) -> ReacherParams:
        m = self.mj_model
        return ReacherParams(
            target=jnp.asarray(DEFAULT_TARGET, jnp.float32),
            elbow_range=jnp.float32(m.jnt_range[self._joint1, 1]),
            link0_radius=jnp.float32(m.geom_size[self._link0, 0]),
            joint0_damping=jnp.float32(m.dof_damping[self._dof0]),
            joint0_armature=jnp.float32(m.dof_armature[self._dof0]),
            ctrl_cost=jnp.float32(0.01),
            reward_before_step=jnp.float32(0.0),
        )

    def sample_params(self, key: jax.Array) -> ReacherParams:
        """Target ~ uniform on the disc of radius 0.2 (Types I, III); physics ~ uniform
        on ``ELBOW_RANGE``, ``LINK0_RADIUS`` (Types II, III: the authors' change, SPEC
        s.9), and on ``JOINT0_DAMPING``, ``JOINT0_ARMATURE`` too with ``wide_physics``
        (else at the MJCF's 1.0). A key gives the same elbow range and radius with and
        without ``wide_physics``. ``ctrl_cost`` and ``reward_before_step`` stay at
        their defaults."""
        p = self.default_params()
        k_r, k_a, k_e, k_l, k_d, k_m = jax.random.split(key, 6)
        if self.move_target:
            rad = TARGET_DISC_RADIUS * jnp.sqrt(jax.random.uniform(k_r))
            ang = 2.0 * jnp.pi * jax.random.uniform(k_a)
            p = p.replace(target=jnp.stack([rad * jnp.cos(ang), rad * jnp.sin(ang)]))
        if self.move_physics:

            def u(k, lo_hi):
                return jax.random.uniform(k, minval=lo_hi[0], maxval=lo_hi[1])

            p = p.replace(elbow_range=u(k_e, ELBOW_RANGE), link0_radius=u(k_l, LINK0_RADIUS))
            if self.wide_physics:
                p = p.replace(
                    joint0_damping=u(k_d, JOINT0_DAMPING),
                    joint0_armature=u(k_m, JOINT0_ARMATURE),
                )
        return p

    def check_values(self, params: ReacherParams) -> None:
        """Elbow range in (0, pi]; radius > 0; damping, armature, ctrl_cost >= 0;
        ``reward_before_step`` 0 or 1."""
        require(self, params, "elbow_range", lambda x: (x > 0) & (x <= np.pi), "in (0, pi]")
        require(self, params, "link0_radius", lambda x: x > 0, "> 0")
        for field in ("joint0_damping", "joint0_armature", "ctrl_cost"):
            require(self, params, field, lambda x: x >= 0, ">= 0")
        require(self, params, "reward_before_step", lambda x: (x == 0) | (x == 1), "0.0 or 1.0")

    def model(self, params: ReacherParams) -> mjx.Model:
        sys = self.sys
        mass, inertia = capsule_mass_inertia(params.link0_radius, self._half_length, self._density)
        e = params.elbow_range
        return sys.replace(
            body_mass=sys.body_mass.at[self._body0].set(mass),
            body_inertia=sys.body_inertia.at[self._body0].set(inertia),
            body_subtreemass=sys.body_subtreemass.at[self._subtree_ids].add(mass - self._mass0),
            geom_size=sys.geom_size.at[self._link0, 0].set(params.link0_radius),
            jnt_range=sys.jnt_range.at[self._joint1].set(jnp.stack([-e, e])),
            dof_damping=sys.dof_damping.at[self._dof0].set(params.joint0_damping),
            dof_armature=sys.dof_armature.at[self._dof0].set(params.joint0_armature),
        )

    # -- observation / reward ---------------------------------------------------
    def tip_to_target(self, data: mjx.Data) -> jax.Array:
        """Fingertip minus target position [3] (from ``data.xpos``)."""
        return data.xpos[self._fingertip] - data.xpos[self._target]

    def observe(self, data: mjx.Data) -> jax.Array:
        """Gym's Reacher observation [11] of ``data`` (kinematics must be current)."""
        q = data.qpos
        return jnp.concatenate(
            [jnp.cos(q[:2]), jnp.sin(q[:2]), q[2:4], data.qvel[:2], self.tip_to_target(data)]
        )

    def reward_terms(
        self, data: mjx.Data, action: jax.Array, params: ReacherParams
    ) -> tuple[jax.Array, jax.Array]:
        """(reward_dist, reward_ctrl) = (-|fingertip - target|, -ctrl_cost * |a|^2) at
        ``data`` (whichever state ``data`` is: :meth:`step` picks it by
        ``reward_before_step``)."""
        return -jnp.linalg.norm(self.tip_to_target(data)), -params.ctrl_cost * jnp.sum(action**2)

    def reset(self, key: jax.Array, params: ReacherParams) -> tuple[jax.Array, MjxState]:
        self.check_params(params, batch_dims=0, finite=False)  # static: free under jit
        k_q, k_v = jax.random.split(key)
        qpos = jnp.concatenate(
            [
                jax.random.uniform(k_q, (2,), minval=-INIT_QPOS_NOISE, maxval=INIT_QPOS_NOISE),
                params.target.astype(jnp.float32),
            ]
        )
        qvel = jnp.concatenate(
            [
                jax.random.uniform(k_v, (2,), minval=-INIT_QVEL_NOISE, maxval=INIT_QVEL_NOISE),
                jnp.zeros(2),
            ]
        )
        model = self.model(params)
        data = mjx.kinematics(model, self.init_data(qpos, qvel))
        return self.observe(data), MjxState(data=data, t=jnp.int32(0))

    def step(self, key, state: MjxState, action: jax.Array, params: ReacherParams):
        self.check_params(params, batch_dims=0, finite=False)  # static: free under jit
        action = self.clip_action(action)
        model = self.model(params)
        # state.data's kinematics are current (reset and step both end with kinematics).
        dist_before = jnp.linalg.norm(self.tip_to_target(state.data))
        data = self.physics(model, state.data, action)
        # mjx.step leaves xpos at the pre-integration qpos; refresh it for obs/reward.
        data = mjx.kinematics(model, data)
        obs = self.observe(data)
        reward_after, reward_ctrl = self.reward_terms(data, action, params)
        reward_dist = jnp.where(params.reward_before_step > 0.5, -dist_before, reward_after)
        t = state.t + 1
        done = t >= self.horizon
        # distance: after the step (the returned state's), whatever the reward uses.
        info = {"reward_dist": reward_dist, "reward_ctrl": reward_ctrl, "distance": -reward_after}
        return obs, MjxState(data=data, t=t), reward_dist + reward_ctrl, done, info
