"""Physics sanity of the MJX environments at the solver settings they use.

* The settings themselves: timestep and frame skip are gym's (so an env step lasts what
  the paper's tasks last), the solver is Newton with the documented (cheap) iteration
  counts, the integrator Euler.
* MJX at those settings agrees with MuJoCo's own CPU ``mj_step`` on the same
  ``MjModel`` over a few env steps from a moving state, to a tolerance that a frame skip
  off by one (or the matching timestep error) exceeds many times over: the test checks
  that margin itself.
* Random-action rollouts stay finite, the floor-colliding geoms do not sink through the
  floor, and HalfCheetah does not "pop" (the failure of one solver iteration, see
  :class:`envs.mjx_locomotion.HalfCheetah`).

MJX compiles are slow on CPU: the reference comparison runs for Reacher by default, for
every env with ``-m slow``; the rollouts are slow.
"""

from __future__ import annotations

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")
pytest.importorskip("mujoco.mjx")
pytest.importorskip("brax")

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402

import envs  # noqa: E402

# env: (timestep, frame skip) of gym's (= brax's) task, the solver's (iterations,
# ls_iterations) of our envs.
GYM_STEP = {
    "reacher-I": (0.01, 2),
    "swimmer": (0.01, 4),
    "hopper": (0.002, 4),
    "halfcheetah": (0.01, 5),
}
SOLVER = {"reacher-I": (1, 4), "swimmer": (1, 4), "hopper": (1, 4), "halfcheetah": (2, 4)}
MJX_ENVS = tuple(GYM_STEP)
FLOOR_ENVS = ("hopper", "halfcheetah")

# MJX (float32) vs MuJoCo (float64) after STEPS env steps. Measured (CPU, 10 steps):
# qpos within 2e-7 (Reacher, Swimmer, Hopper) and 1.3e-4 (HalfCheetah, contacts), qvel
# within 2e-6 and 3e-3; one frame too many moves qpos by 0.02-0.8 and qvel by 0.5-6.
STEPS = 10
POS_TOL = 1e-3
VEL_TOL = 2e-2
MARGIN = 10.0  # a wrong frame skip must miss the reference by MARGIN x the tolerance


@pytest.fixture(scope="module")
def made():
    cache: dict = {}

    def get(name):
        if name not in cache:
            cache[name] = envs.make(name)
        return cache[name]

    return get


@pytest.mark.parametrize("name", MJX_ENVS)
def test_timestep_frame_skip_and_solver_are_the_documented_ones(made, name):
    env = made(name)
    timestep, frames = GYM_STEP[name]
    opt = env.mj_model.opt
    assert opt.timestep == pytest.approx(timestep)
    assert env.n_frames == frames
    assert env.dt == pytest.approx(timestep * frames)
    assert (int(opt.iterations), int(opt.ls_iterations)) == SOLVER[name]
    assert opt.solver == mujoco.mjtSolver.mjSOL_NEWTON
    assert opt.integrator == mujoco.mjtIntegrator.mjINT_EULER
    # the compiled MJX model carries the same options
    assert float(env.sys.opt.timestep) == pytest.approx(timestep)
    assert int(env.sys.opt.iterations) == SOLVER[name][0]
    assert int(env.sys.opt.ls_iterations) == SOLVER[name][1]


def _mujoco_steps(mj_model, qpos, qvel, ctrls, n_frames):
    d = mujoco.MjData(mj_model)
    d.qpos[:] = qpos
    d.qvel[:] = qvel
    out = []
    for c in ctrls:
        d.ctrl[:] = c
        for _ in range(n_frames):
            mujoco.mj_step(mj_model, d)
        out.append(np.concatenate([d.qpos, d.qvel]))
    return np.asarray(out)


def _check_against_mujoco(env):
    rng = np.random.default_rng(0)
    params = env.default_params()
    _, state = env.reset(jax.random.key(0), params)
    # start moving (every joint), so that a wrong step length shows in the positions
    nv = env.mj_model.nv
    qvel0 = np.asarray(state.data.qvel, np.float64) + rng.uniform(-0.5, 0.5, nv)
    data = state.data.replace(qvel=jnp.asarray(qvel0, jnp.float32))
    qpos0 = np.asarray(data.qpos, np.float64)
    ctrls = rng.uniform(-1.0, 1.0, (STEPS, env.action_size))

    model = env.model(params)
    step = jax.jit(lambda d, c: env.physics(model, d, c))
    ours = []
    for c in ctrls:
        data = step(data, jnp.asarray(c, jnp.float32))
        ours.append(np.concatenate([np.asarray(data.qpos), np.asarray(data.qvel)]))
    ours = np.asarray(ours, np.float64)
    assert np.all(np.isfinite(ours))

    nq = env.mj_model.nq
    ref = _mujoco_steps(env.mj_model, qpos0, qvel0, ctrls, env.n_frames)
    err = np.abs(ours - ref)
    assert err[:, :nq].max() < POS_TOL, f"qpos differs from MuJoCo by {err[:, :nq].max():.3g}"
    assert err[:, nq:].max() < VEL_TOL, f"qvel differs from MuJoCo by {err[:, nq:].max():.3g}"

    # The test's power: one frame too many is far outside the tolerance.
    wrong = _mujoco_steps(env.mj_model, qpos0, qvel0, ctrls, env.n_frames + 1)
    miss = np.abs(wrong - ref)
    assert miss[:, :nq].max() > MARGIN * POS_TOL
    assert miss[:, nq:].max() > MARGIN * VEL_TOL


def test_reacher_matches_mujoco_cpu_reference(made):
    _check_against_mujoco(made("reacher-I"))


@pytest.mark.slow
@pytest.mark.parametrize("name", ["swimmer", "hopper", "halfcheetah"])
def test_locomotion_matches_mujoco_cpu_reference(made, name):
    _check_against_mujoco(made(name))


def _floor_geoms(mj_model) -> np.ndarray:
    """Ids of the geoms that can collide with the floor (geom 0, the plane)."""
    floor = 0
    assert mj_model.geom_type[floor] == mujoco.mjtGeom.mjGEOM_PLANE
    ct, ca = mj_model.geom_contype, mj_model.geom_conaffinity
    hits = ((ct & ca[floor]) != 0) | ((ct[floor] & ca) != 0)
    hits[floor] = False
    ids = np.flatnonzero(hits)
    assert all(mj_model.geom_type[g] == mujoco.mjtGeom.mjGEOM_CAPSULE for g in ids)
    return ids


def _random_rollouts(env, episodes: int, horizon: int):
    """[episodes, horizon] lowest floor-geom point and x velocity; all-finite flag."""
    from mujoco import mjx

    geoms = _floor_geoms(env.mj_model)
    radius = jnp.asarray(env.mj_model.geom_size[geoms, 0], jnp.float32)
    half = jnp.asarray(env.mj_model.geom_size[geoms, 1], jnp.float32)
    params = env.default_params()

    def episode(key):
        k_r, k_a = jax.random.split(key)
        _, state = env.reset(k_r, params)
        model = env.model(params)

        def body(state, k):
            a = jax.random.uniform(k, (env.action_size,), minval=-1.0, maxval=1.0)
            obs, state, _, _, info = env.step(k, state, a, params)
            d = mjx.kinematics(model, state.data)
            # a capsule's lowest point: centre - |axis_z| * half length - radius
            axis_z = d.geom_xmat[geoms, 2, 2]
            low = d.geom_xpos[geoms, 2] - jnp.abs(axis_z) * half - radius
            finite = jnp.all(jnp.isfinite(obs)) & jnp.all(jnp.isfinite(d.qpos))
            return state, (low.min(), info["x_velocity"], finite)

        _, out = jax.lax.scan(body, state, jax.random.split(k_a, horizon))
        return out

    low, vx, finite = jax.jit(jax.vmap(episode))(jax.random.split(jax.random.key(7), episodes))
    return np.asarray(low), np.asarray(vx), bool(np.all(finite))


@pytest.mark.slow
@pytest.mark.parametrize("name", FLOOR_ENVS)
def test_random_rollouts_stay_finite_on_the_floor(made, name):
    env = made(name)
    low, vx, finite = _random_rollouts(env, episodes=16, horizon=100)
    assert finite
    # Soft contacts let a geom sink a little under an impact, never through the floor.
    # Measured (16 x 100 random steps, Hopper): deepest 0.052 m at our 1/4 iterations,
    # 0.048 m with 4/8 and with a converged 100/50 (brax's asset's contact softness);
    # 1% of steps deeper than 0.029 / 0.030 m.
    assert low.min() > -0.08, f"a geom sank {-low.min():.3f} m below the floor"
    assert low.min() < 0.02, "the robot never touched the floor: the check has no power"
    if name == "halfcheetah":
        # One solver iteration lets the cheetah pop (up to 18 m/s over 256 episodes,
        # docstring of HalfCheetah); a converged solver stays under 3 m/s.
        assert np.abs(vx).max() < 5.0, f"|v_x| reached {np.abs(vx).max():.2f} m/s"
