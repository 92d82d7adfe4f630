"""MJX Swimmer, Hopper and HalfCheetah with a goal velocity (paper Section IV-C).

The change distribution: ``v_goal ~ U[0, 2]``. Reward (SPEC section 4):

    r = -|v_x - v_goal| - ctrl_cost * |a|^2,   ctrl_cost = 0.05

where ``v_x = (x' - x) / dt`` is the torso's mean forward velocity over the env step:
the difference of ``qpos[0]`` (the root x slide, i.e. the torso's x) before and after
the ``n_frames`` substeps divided by ``dt = timestep * n_frames``, as gym and brax do.
Done only at ``t >= horizon`` (100): no early termination (see :class:`Hopper`).

``released_reward`` (a 0/1 float params leaf, default 0) switches to the reward of the
authors' released code (SPEC s.9, their ``myrllib/envs/mujoco/{hopper,swimmer,
half_cheetah}.py``). Hopper: ``max(0, 2.15 - |v_x - v_goal| - ctrl_cost * |a|^2)``
(their ``1 - |v - v_goal|`` + ``0.15 - 0.05|a|^2`` + alive bonus 1, clipped at 0) with
gym Hopper's fall termination (:meth:`Hopper.healthy`). Swimmer and HalfCheetah accept
the leaf and ignore it: their released reward is the form above, without termination.

| env         | asset (brax)     | timestep | n_frames | dt    | obs | act |
|-------------|------------------|----------|----------|-------|-----|-----|
| swimmer     | swimmer.xml      | 0.01     | 4        | 0.04  | 8   | 2   |
| hopper      | hopper.xml       | 0.002    | 4        | 0.008 | 11  | 3   |
| halfcheetah | half_cheetah.xml | 0.01     | 5        | 0.05  | 17  | 6   |

Assets are read from the installed brax (:func:`envs.mjx_base.mjcf_xml`); HalfCheetah's
``settotalmass="14"`` (deprecated in MuJoCo 4) is replaced in memory by the equivalent
default geom density. Frame skips are gym's (= brax's ``n_frames``). Solver: Newton with
``opt.iterations / opt.ls_iterations`` = 1/4 for Swimmer and Hopper, 2/4 for
HalfCheetah (brax's assets: 4-8 iterations, up to 50 line-search steps; H100
HalfCheetah: 0.39M env-steps/s with brax's, 2.6M/s with 1/4).
Integrator: Euler with implicit joint damping (MuJoCo's default; brax removed RK4).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from flax import struct
from mujoco import mjx

from envs.base import require
from envs.mjx_base import MjxEnv, MjxState

V_GOAL_RANGE = (0.0, 2.0)
DEFAULT_V_GOAL = 1.0
DEFAULT_CTRL_COST = 0.05
# The released Hopper reward's constant: forward 1.0 + control 0.15 + alive bonus 1.0.
HOPPER_RELEASED_BONUS = 2.15
HOPPER_HEALTHY_Z = 0.7  # healthy: torso z > 0.7, |pitch| < 0.2, |qpos[2:], qvel| < 100
HOPPER_HEALTHY_ANGLE = 0.2
HOPPER_HEALTHY_STATE = 100.0


@struct.dataclass
class VelocityParams:
    """What differs between two velocity-goal environments (float32 scalars)."""

    v_goal: jax.Array  # [] target forward velocity (m/s)
    ctrl_cost: jax.Array  # [] weight of |a|^2 in the reward
    # [] 0.0: SPEC s.4 / Table V's reward (default); 1.0: the authors' released code's
    # (Hopper: clipped, shifted by 2.15, fall termination; Swimmer/HalfCheetah: the
    # same as 0.0). A 0/1 switch (a float leaf, so a sweep can set it per profile).
    released_reward: jax.Array


def velocity_reward(
    x_velocity: jax.Array, action: jax.Array, params: VelocityParams
) -> tuple[jax.Array, jax.Array]:
    """(reward_vel, reward_ctrl) = (-|v_x - v_goal|, -ctrl_cost * |a|^2)."""
    return -jnp.abs(x_velocity - params.v_goal), -params.ctrl_cost * jnp.sum(action**2, axis=-1)


class VelocityEnv(MjxEnv):
    """A planar robot asked to move forward at ``params.v_goal``.

    Subclasses set the asset, ``n_frames``, the reset noise and ``observe``.

    Args:
      name: registry id.
      reset_noise_scale: half-width (or std) of the initial-state noise.
      horizon, solver_iterations, ls_iterations: see :class:`envs.mjx_base.MjxEnv`.
    """

    reset_noise_scale: float = 0.1

    def __init__(self, name: str, reset_noise_scale: float | None = None, **kw):
        super().__init__(name, **kw)
        if reset_noise_scale is not None:
            self.reset_noise_scale = float(reset_noise_scale)
        self._qpos0 = jnp.asarray(self.mj_model.qpos0, jnp.float32)

    def default_params(self) -> VelocityParams:
        return VelocityParams(
            v_goal=jnp.float32(DEFAULT_V_GOAL),
            ctrl_cost=jnp.float32(DEFAULT_CTRL_COST),
            released_reward=jnp.float32(0.0),
        )

    def sample_params(self, key: jax.Array) -> VelocityParams:
        """``v_goal ~ U[0, 2]``; ``ctrl_cost`` (0.05) and ``released_reward`` (0) stay."""
        v = jax.random.uniform(key, minval=V_GOAL_RANGE[0], maxval=V_GOAL_RANGE[1])
        return self.default_params().replace(v_goal=v)

    def check_values(self, params: VelocityParams) -> None:
        """``ctrl_cost >= 0``, ``released_reward`` 0 or 1 (any finite goal velocity)."""
        require(self, params, "ctrl_cost", lambda x: x >= 0, ">= 0")
        require(self, params, "released_reward", lambda x: (x == 0) | (x == 1), "0.0 or 1.0")

    def observe(self, data: mjx.Data) -> jax.Array:
        raise NotImplementedError

    def init_qpos_qvel(self, key: jax.Array) -> tuple[jax.Array, jax.Array]:
        """Gym/brax initial state: ``qpos0 + U(-s, s)``, ``qvel ~ U(-s, s)``."""
        k_q, k_v = jax.random.split(key)
        s = self.reset_noise_scale
        qpos = self._qpos0 + jax.random.uniform(k_q, (self.sys.nq,), minval=-s, maxval=s)
        qvel = jax.random.uniform(k_v, (self.sys.nv,), minval=-s, maxval=s)
        return qpos, qvel

    def reset(self, key: jax.Array, params: VelocityParams) -> tuple[jax.Array, MjxState]:
        self.check_params(params, batch_dims=0, finite=False)  # static: free under jit
        qpos, qvel = self.init_qpos_qvel(key)
        data = self.init_data(qpos, qvel)
        return self.observe(data), MjxState(data=data, t=jnp.int32(0))

    def is_done(self, data: mjx.Data, t: jax.Array, params: VelocityParams) -> jax.Array:
        return t >= self.horizon

    def total_reward(
        self, reward_vel: jax.Array, reward_ctrl: jax.Array, params: VelocityParams
    ) -> jax.Array:
        """The step's reward from the Table V terms; ``released_reward`` is ignored here
        (the released Swimmer/HalfCheetah reward is this one; :class:`Hopper` overrides)."""
        return reward_vel + reward_ctrl

    def step(self, key, state: MjxState, action: jax.Array, params: VelocityParams):
        self.check_params(params, batch_dims=0, finite=False)  # static: free under jit
        action = self.clip_action(action)
        model = self.model(params)
        x_before = state.data.qpos[0]
        data = self.physics(model, state.data, action)
        x_velocity = (data.qpos[0] - x_before) / self.dt
        reward_vel, reward_ctrl = velocity_reward(x_velocity, action, params)
        t = state.t + 1
        info = {
            "reward_vel": reward_vel,
            "reward_ctrl": reward_ctrl,
            "x_velocity": x_velocity,
            "x_position": data.qpos[0],
        }
        info.update(self.extra_info(data))
        obs = self.observe(data)
        reward = self.total_reward(reward_vel, reward_ctrl, params)
        return obs, MjxState(data=data, t=t), reward, self.is_done(data, t, params), info

    def extra_info(self, data: mjx.Data) -> dict:
        return {}


class Swimmer(VelocityEnv):
    """3-link swimmer in a viscous fluid (MJX's inertia-box fluid model).

    Obs [8]: ``qpos[2:]`` (body angle, two joint angles), ``qvel`` (5). Action [2].
    Reset: ``qpos0 + U(-0.1, 0.1)``, ``qvel ~ U(-0.1, 0.1)`` (gym/brax).
    Frame skip 4 at timestep 0.01. Solver iterations 1 / ls_iterations 4 (only the two
    joint limits are constraints; the swimmer has no contacts): over 64 random-action
    episodes the returns differ from a converged solver's (100/50) by 0.006 on average.
    """

    xml_file = "swimmer.xml"
    n_frames = 4
    _obs_size = 8
    reset_noise_scale = 0.1

    def observe(self, data: mjx.Data) -> jax.Array:
        return jnp.concatenate([data.qpos[2:], data.qvel])


class Hopper(VelocityEnv):
    """One-legged hopper (brax's asset: only the foot collides with the floor).

    No early termination by default: episodes run the fixed horizon (100) even after
    the hopper falls, so every episode has the same length and a batch needs no
    masking; ``info['healthy']`` reports gym's (= brax's) health test (:meth:`healthy`)
    and ``terminate_when_unhealthy=True`` makes it end episodes.

    ``params.released_reward = 1`` gives the authors' released reward and termination
    (SPEC s.9; ``myrllib/envs/mujoco/hopper.py``, on gym's Hopper-v2): reward
    ``max(0, 2.15 - |v_x - v_goal| - ctrl_cost * |a|^2)`` (they hard-code 0.05, our
    ``ctrl_cost`` default), done when not :meth:`healthy` after the step (or at the
    horizon), whatever ``terminate_when_unhealthy`` says. Selected with ``jnp.where``
    on the traced leaf: one program serves both.
    Obs [11]: torso height (``1.25 + qpos[1]``, as brax/gym), ``qpos[2:]`` (pitch and 3
    joint angles), ``clip(qvel, -10, 10)`` (6). Action [3]. Reset: ``qpos0 + U(-0.005, 0.005)``,
    ``qvel ~ U(-0.005, 0.005)`` (gym/brax). Frame skip 4 at timestep 0.002. Solver iterations 1 /
    ls_iterations 4: over 256 random-action episodes the 99th percentile of |v_x| is 2.30
    m/s (converged solver, 100/50: 2.26), the largest joint-limit overshoot 0.10 rad (0.10).
    """

    xml_file = "hopper.xml"
    n_frames = 4
    _obs_size = 11
    reset_noise_scale = 5e-3

    def __init__(self, name: str, terminate_when_unhealthy: bool = False, **kw):
        super().__init__(name, **kw)
        self.terminate_when_unhealthy = bool(terminate_when_unhealthy)
        self._torso_z0 = float(self.mj_model.body("torso").pos[2])

    def observe(self, data: mjx.Data) -> jax.Array:
        height = data.qpos[1:2] + self._torso_z0
        return jnp.concatenate([height, data.qpos[2:], jnp.clip(data.qvel, -10.0, 10.0)])

    def healthy(self, data: mjx.Data) -> jax.Array:
        """gym Hopper-v2's test (the authors' ``done = not (...)``): the state
        ``(qpos, qvel)`` finite, ``|qpos[2:], qvel| < 100``, torso z > 0.7 (z is gym's
        ``qpos[1]``, ours plus the torso's 1.25) and ``|pitch| = |qpos[2]| < 0.2``."""
        z = data.qpos[1] + self._torso_z0
        angle = data.qpos[2]
        state = jnp.concatenate([data.qpos, data.qvel])
        return (
            jnp.all(jnp.isfinite(state))
            & jnp.all(jnp.abs(state[2:]) < HOPPER_HEALTHY_STATE)
            & (z > HOPPER_HEALTHY_Z)
            & (jnp.abs(angle) < HOPPER_HEALTHY_ANGLE)
        )

    def is_done(self, data: mjx.Data, t: jax.Array, params: VelocityParams) -> jax.Array:
        done = t >= self.horizon
        fell = ~self.healthy(data)
        if self.terminate_when_unhealthy:
            return done | fell
        return done | (fell & (params.released_reward > 0.5))

    def total_reward(
        self, reward_vel: jax.Array, reward_ctrl: jax.Array, params: VelocityParams
    ) -> jax.Array:
        """Table V's ``reward_vel + reward_ctrl``, or with ``released_reward`` the
        released ``max(0, 2.15 + reward_vel + reward_ctrl)``."""
        table = reward_vel + reward_ctrl
        released = jnp.maximum(0.0, HOPPER_RELEASED_BONUS + table)
        return jnp.where(params.released_reward > 0.5, released, table)

    def extra_info(self, data: mjx.Data) -> dict:
        return {"healthy": self.healthy(data)}


class HalfCheetah(VelocityEnv):
    """Planar cheetah. Obs [17]: ``qpos[1:]`` (8), ``qvel`` (9). Action [6].

    Reset: ``qpos0 + U(-0.1, 0.1)``, ``qvel ~ 0.1 * N(0, 1)`` (gym/brax). Frame skip 5
    at timestep 0.01. Solver: iterations 2 / ls_iterations 4 (5 capsule-floor contacts,
    6 joint limits). With a single iteration the cheetah pops: over 256 random-action
    episodes of 100 steps, 1.4% of steps had |v_x| > 3 m/s (max 18 m/s, joint limits
    overshot by up to 1.4 rad), against none (max 2.97 m/s) with a converged solver
    (100/50); 2/4 gives none (max 2.9 m/s) at about 1.5x the cost of 1/4 on CPU.
    """

    xml_file = "half_cheetah.xml"
    n_frames = 5
    solver_iterations = 2
    ls_iterations = 4
    _obs_size = 17
    reset_noise_scale = 0.1

    def init_qpos_qvel(self, key: jax.Array) -> tuple[jax.Array, jax.Array]:
        k_q, k_v = jax.random.split(key)
        s = self.reset_noise_scale
        qpos = self._qpos0 + jax.random.uniform(k_q, (self.sys.nq,), minval=-s, maxval=s)
        qvel = s * jax.random.normal(k_v, (self.sys.nv,))
        return qpos, qvel

    def observe(self, data: mjx.Data) -> jax.Array:
        return jnp.concatenate([data.qpos[1:], data.qvel])
