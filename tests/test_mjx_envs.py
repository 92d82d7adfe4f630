"""Contract and hand-checked physics/rewards of the MJX environments (CPU, small).

Each MJX program costs ~10-15 s to compile on CPU, so the default tests compile one
rollout (reset + 5 steps, vmapped over 2 params x 2 keys) per env and check everything
they can on its outputs; the rest needs no physics. Longer rollouts are ``slow``.
"""

import functools
import subprocess
import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest
from mujoco import mjx

import envs
from envs import mjx_base, mjx_locomotion, mjx_reacher

REACHERS = ["reacher-I", "reacher-II", "reacher-III"]
REACHERS_WIDE = ["reacher-II-wide", "reacher-III-wide"]
LOCOMOTION = ["swimmer", "hopper", "halfcheetah"]
MJX_ENVS = REACHERS + LOCOMOTION
# (obs size, action size, frame skip, dt)
SIZES = {
    "reacher-I": (11, 2, 2, 0.02),
    "reacher-II": (11, 2, 2, 0.02),
    "reacher-III": (11, 2, 2, 0.02),
    "swimmer": (8, 2, 4, 0.04),
    "hopper": (11, 3, 4, 0.008),
    "halfcheetah": (17, 6, 5, 0.05),
}
N_STEPS = 5


@functools.cache
def make(name: str):
    return envs.make(name)


def _stack(*trees):
    return jax.tree_util.tree_map(lambda *x: jnp.stack(x), *trees)


def _two_params(name):
    """Two clearly different environments of this type."""
    env = make(name)
    p = env.default_params()
    if name in LOCOMOTION:
        return p.replace(v_goal=jnp.float32(0.3)), p.replace(v_goal=jnp.float32(1.7))
    pa, pb = p, p
    if name in ("reacher-I", "reacher-III"):
        pa = pa.replace(target=jnp.array([0.15, 0.05]))
        pb = pb.replace(target=jnp.array([-0.05, -0.12]))
    if name in ("reacher-II", "reacher-III"):
        pa = pa.replace(
            elbow_range=jnp.float32(3.0),
            link0_radius=jnp.float32(0.01),
            joint0_damping=jnp.float32(0.5),
            joint0_armature=jnp.float32(0.5),
        )
        pb = pb.replace(
            elbow_range=jnp.float32(1.5),
            link0_radius=jnp.float32(0.005),
            joint0_damping=jnp.float32(2.0),
            joint0_armature=jnp.float32(2.0),
        )
    return pa, pb


def _rollout_fn(env):
    def rollout(params, key, actions):
        obs0, state = env.reset(key, params)
        x0 = state.data.qpos[0]

        def body(state, a):
            obs, state, r, done, info = env.step(key, state, a, params)
            return state, (obs, r, done, info, state.data.qpos, state.t)

        _, out = jax.lax.scan(body, state, actions)
        return (obs0, x0, *out)

    # params outer, keys inner: out[i, j] is params i with key j.
    return jax.jit(jax.vmap(jax.vmap(rollout, (None, 0, None)), (0, None, None)))


def test_registry_lists_mjx_envs_without_importing_mujoco():
    code = (
        "import sys, envs; reg = envs.registered(); "
        f"assert all(n in reg for n in {MJX_ENVS + REACHERS_WIDE!r}), reg; "
        "assert 'mujoco' not in sys.modules"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


# reacher-III is reacher-I's target change and reacher-II's physics change together, in
# the same program: slow (about 15 s of CI)
@pytest.mark.parametrize(
    "name", [pytest.param(n, marks=pytest.mark.slow) if n == "reacher-III" else n for n in MJX_ENVS]
)
def test_rollout_contract_and_params_change_the_episode(name):
    env = make(name)
    n_obs, n_act, n_frames, dt = SIZES[name]
    assert env.name == name and env.horizon == 100
    assert env.observation_space.shape == (n_obs,) and env.action_space.shape == (n_act,)
    np.testing.assert_array_equal(env.action_space.low, -1.0)
    np.testing.assert_array_equal(env.action_space.high, 1.0)
    assert env.n_frames == n_frames and env.dt == pytest.approx(dt)

    pa, pb = _two_params(name)
    params = _stack(pa, pb)
    assert env.check_params(params) == 1
    keys = jax.random.split(jax.random.key(0), 2)
    actions = jax.random.uniform(jax.random.key(1), (N_STEPS, n_act), minval=-1, maxval=1)
    actions = actions.at[0, 0].set(1.5)  # out of range: clipped before physics and cost
    f = _rollout_fn(env)
    obs0, x0, obs, r, done, info, qpos, t = f(params, keys, actions)

    assert obs0.shape == (2, 2, n_obs) and obs.shape == (2, 2, N_STEPS, n_obs)
    assert r.shape == done.shape == (2, 2, N_STEPS)
    assert obs.dtype == r.dtype == jnp.float32
    for leaf in jax.tree_util.tree_leaves((obs0, obs, r, info, qpos)):
        assert bool(jnp.all(jnp.isfinite(leaf)))
    assert not bool(done.any())  # no early termination within the horizon
    np.testing.assert_array_equal(t[0, 0], np.arange(1, N_STEPS + 1))
    # Same params, different reset keys: different starts.
    assert not np.allclose(obs0[0, 0], obs0[0, 1])

    a = np.clip(np.asarray(actions), -1.0, 1.0)
    ctrl = np.sum(a**2, -1)
    if name in REACHERS:
        # Same key and actions, different params: different observations; the arm moves
        # differently exactly when the physics params differ.
        assert not np.allclose(obs[0, 0], obs[1, 0], atol=1e-6)
        arm_differs = not np.allclose(qpos[0, 0, :, :2], qpos[1, 0, :, :2], atol=1e-6)
        assert arm_differs == (name != "reacher-I")
        # Reward formula on the returned obs: obs[-3:] is fingertip - target.
        cc = np.asarray(params.ctrl_cost)[:, None, None]
        expect = -np.linalg.norm(obs[..., -3:], axis=-1) - cc * ctrl
        np.testing.assert_allclose(r, expect, rtol=1e-5, atol=1e-6)
        # The target stays where params put it.
        np.testing.assert_allclose(
            qpos[..., 2:4],
            np.broadcast_to(params.target[:, None, None], qpos[..., 2:4].shape),
            atol=1e-5,
        )
    else:
        # v_goal changes only the reward: identical states, different rewards.
        np.testing.assert_array_equal(qpos[0], qpos[1])
        v = np.asarray(info["x_velocity"])
        x = np.concatenate([np.asarray(x0)[..., None], np.asarray(info["x_position"])], -1)
        np.testing.assert_allclose(v, np.diff(x, axis=-1) / dt, rtol=1e-4, atol=1e-4)
        g = np.asarray(params.v_goal)[:, None, None]
        np.testing.assert_allclose(r, -np.abs(v - g) - 0.05 * ctrl, rtol=1e-5, atol=1e-6)
        # Same state, two goals: the reward difference is |v - g1| - |v - g0|.
        np.testing.assert_allclose(
            r[0] - r[1], np.abs(v[0] - g[1]) - np.abs(v[0] - g[0]), rtol=1e-5, atol=1e-5
        )
    # New params are traced arguments: no retrace.
    f(_stack(pb, pa), keys, actions)
    assert f._cache_size() == 1


def test_reacher_observation_and_reward_on_known_state():
    env = make("reacher-I")
    p = env.default_params().replace(target=jnp.array([0.05, 0.1]), ctrl_cost=jnp.float32(0.1))
    kin = jax.jit(mjx.kinematics)
    for q0, tip in [(0.0, (0.21, 0.0)), (np.pi / 2, (0.0, 0.21))]:
        qpos = jnp.array([q0, 0.0, 0.05, 0.1])
        qvel = jnp.array([0.3, -0.2, 0.0, 0.0])
        data = kin(env.model(p), env.init_data(qpos, qvel))
        obs = env.observe(data)
        d = np.array([tip[0] - 0.05, tip[1] - 0.1, 0.0])
        expect = [np.cos(q0), 1.0, np.sin(q0), 0.0, 0.05, 0.1, 0.3, -0.2, *d]
        np.testing.assert_allclose(obs, expect, atol=1e-6)
        a = jnp.array([0.5, -1.0])
        r_dist, r_ctrl = env.reward_terms(data, a, p)
        np.testing.assert_allclose(r_dist, -np.linalg.norm(d), rtol=1e-6)
        np.testing.assert_allclose(r_ctrl, -0.1 * 1.25, rtol=1e-6)


def test_velocity_reward_formula():
    p = mjx_locomotion.VelocityParams(
        v_goal=jnp.float32(1.2), ctrl_cost=jnp.float32(0.05), released_reward=jnp.float32(0.0)
    )
    a = jnp.array([0.5, -1.0, 0.2])
    for v in (-0.3, 0.0, 1.2, 2.5):
        r_vel, r_ctrl = mjx_locomotion.velocity_reward(jnp.float32(v), a, p)
        np.testing.assert_allclose(r_vel, -abs(v - 1.2), rtol=1e-6, atol=1e-7)
        np.testing.assert_allclose(r_ctrl, -0.05 * (0.25 + 1.0 + 0.04), rtol=1e-6)


def _compiled_reacher(radius, elbow, damping, armature) -> mujoco.MjModel:
    spec = mujoco.MjSpec.from_string(mjx_base.mjcf_xml("reacher.xml"))
    spec.geom("link0").size[0] = radius
    spec.joint("joint1").range = [-elbow, elbow]
    j0 = spec.joint("joint0")
    j0.damping[0] = damping
    j0.armature = armature
    return spec.compile()


@pytest.mark.parametrize("radius", [0.005, 0.0075, 0.01])
def test_reacher_type2_physics_match_mujoco_compiled_model(radius):
    env = make("reacher-II")
    p = env.default_params().replace(
        link0_radius=jnp.float32(radius),
        elbow_range=jnp.float32(1.7),
        joint0_damping=jnp.float32(1.6),
        joint0_armature=jnp.float32(0.7),
    )
    m = env.model(p)
    ref = _compiled_reacher(radius, 1.7, 1.6, 0.7)
    for field in (
        "body_mass",
        "body_inertia",
        "body_subtreemass",
        "body_ipos",
        "body_iquat",
        "geom_size",
        "jnt_range",
        "dof_damping",
        "dof_armature",
    ):
        np.testing.assert_allclose(
            np.asarray(getattr(m, field)), getattr(ref, field), rtol=2e-5, atol=1e-9, err_msg=field
        )
    assert ref.jnt_limited[ref.joint("joint1").id]


def test_capsule_formula_is_mujocos():
    for r in (0.004, 0.02):
        spec = mujoco.MjSpec.from_string(mjx_base.mjcf_xml("reacher.xml"))
        spec.geom("link0").size[0] = r
        ref = spec.compile()
        b = ref.body("body0").id
        mass, inertia = mjx_reacher.capsule_mass_inertia(jnp.float32(r), 0.05, 1000.0)
        np.testing.assert_allclose(mass, ref.body_mass[b], rtol=1e-5)
        np.testing.assert_allclose(inertia, ref.body_inertia[b], rtol=1e-5)


XML_FILES = ["half_cheetah.xml", "hopper.xml", "reacher.xml", "swimmer.xml"]


@pytest.mark.parametrize("xml_file", XML_FILES)
def test_mjcf_is_brax_installed_file_patched_only_where_listed(xml_file):
    """The MJCF comes from the installed brax; only PATCHES change it, physics kept."""
    path = mjx_base.brax_asset(xml_file)
    assert "site-packages" in str(path) or "brax" in path.parts
    ours = mjx_base.load_model(xml_file, 1, 4)
    theirs = mujoco.MjModel.from_xml_path(str(path))  # half_cheetah: settotalmass, warns
    assert (ours.nbody, ours.nq, ours.nu) == (theirs.nbody, theirs.nq, theirs.nu)
    for field in (
        "body_mass",
        "body_inertia",
        "body_pos",
        "geom_size",
        "jnt_range",
        "dof_damping",
        "dof_armature",
        "actuator_gear",
        "qpos0",
    ):
        np.testing.assert_allclose(
            getattr(ours, field), getattr(theirs, field), rtol=1e-12, atol=1e-12, err_msg=field
        )
    assert ours.opt.timestep == theirs.opt.timestep
    if xml_file not in mjx_base.PATCHES:
        assert mjx_base.mjcf_xml(xml_file).count("<geom") == path.read_text().count("<geom")
    else:
        assert "settotalmass" in path.read_text() and "settotalmass" not in mjx_base.mjcf_xml(
            xml_file
        )


def test_no_copied_assets_in_the_package():
    assert not list((Path(envs.__file__).parent).glob("**/*.xml"))


def _samples(name, n=4000):
    env = make(name)
    return env, jax.jit(jax.vmap(env.sample_params))(jax.random.split(jax.random.key(3), n))


@pytest.mark.parametrize("name", REACHERS + REACHERS_WIDE)
def test_reacher_sampler_ranges(name):
    """Types II/III draw the authors' elbow range and link0 radius (SPEC s.9); only the
    ``-wide`` variants also draw joint0 damping and armature."""
    env, s = _samples(name)
    d = env.default_params()
    moves_target = name not in ("reacher-II", "reacher-II-wide")
    moves_physics = name != "reacher-I"
    wide = name.endswith("-wide")
    assert env.wide_physics == wide
    rad = np.linalg.norm(np.asarray(s.target), axis=-1)
    if moves_target:
        assert rad.max() <= 0.2 + 1e-6
        # Area-uniform on the disc: P(r < 0.1) = 1/4.
        assert abs(np.mean(rad < 0.1) - 0.25) < 0.03
        ang = np.arctan2(s.target[:, 1], s.target[:, 0])
        assert abs(np.mean(ang > 0) - 0.5) < 0.04
    else:
        np.testing.assert_array_equal(s.target, np.broadcast_to(d.target, s.target.shape))
    ranges = {
        "elbow_range": (mjx_reacher.ELBOW_RANGE, moves_physics),
        "link0_radius": (mjx_reacher.LINK0_RADIUS, moves_physics),
        "joint0_damping": (mjx_reacher.JOINT0_DAMPING, wide),
        "joint0_armature": (mjx_reacher.JOINT0_ARMATURE, wide),
    }
    # The hull of the authors' reacher_0..5.xml: elbow +-3.0/2.5/2.0/1.5, radius
    # 0.01/0.008/0.005; the MJCF's damping and armature are 1.
    assert mjx_reacher.ELBOW_RANGE == (1.5, 3.0) and mjx_reacher.LINK0_RADIUS == (0.005, 0.01)
    assert mjx_reacher.JOINT0_DAMPING == mjx_reacher.JOINT0_ARMATURE == (0.5, 2.0)
    assert float(d.joint0_damping) == float(d.joint0_armature) == 1.0
    for field, ((lo, hi), moves) in ranges.items():
        x = np.asarray(getattr(s, field))
        default = float(getattr(d, field))
        assert lo <= default <= hi, field
        if moves:
            assert x.min() >= lo and x.max() <= hi, field
            width = hi - lo
            assert x.min() < lo + 0.01 * width and x.max() > hi - 0.01 * width, field
        else:
            np.testing.assert_array_equal(x, default)
    np.testing.assert_array_equal(s.ctrl_cost, np.float32(0.01))
    np.testing.assert_array_equal(s.reward_before_step, np.float32(0.0))


@pytest.mark.parametrize("name", ["reacher-II", "reacher-III"])
def test_reacher_wide_variant_shares_the_authors_draws(name):
    """A key gives the same target, elbow range and radius in a type and its ``-wide``
    variant; the wide one differs only in joint0 damping/armature."""
    _, s = _samples(name, n=300)
    _, w = _samples(name + "-wide", n=300)
    for field in ("target", "elbow_range", "link0_radius", "ctrl_cost", "reward_before_step"):
        np.testing.assert_array_equal(getattr(s, field), getattr(w, field), err_msg=field)
    assert np.ptp(np.asarray(w.joint0_damping)) > 1.0 and np.ptp(np.asarray(s.joint0_damping)) == 0
    with pytest.raises(ValueError, match="wide_physics needs move_physics"):
        mjx_reacher.Reacher("x", move_target=True, move_physics=False, wide_physics=True)


@pytest.mark.parametrize("name", LOCOMOTION)
def test_velocity_goal_sampler_range(name):
    _, s = _samples(name)
    v = np.asarray(s.v_goal)
    assert v.min() >= 0.0 and v.max() <= 2.0
    assert v.min() < 0.01 and v.max() > 1.99 and abs(v.mean() - 1.0) < 0.05
    np.testing.assert_array_equal(s.ctrl_cost, np.float32(0.05))
    np.testing.assert_array_equal(s.released_reward, np.float32(0.0))


@pytest.mark.parametrize("name", ["reacher-III", "hopper"])
def test_unknown_param_shapes_raise(name):
    env = make(name)
    p = env.default_params()
    bad = (
        p.replace(target=jnp.zeros(3))
        if name in REACHERS
        else p.replace(v_goal=jnp.zeros(2))  # batch shape (2,) vs ctrl_cost's ()
    )
    with pytest.raises(envs.EnvParamsError):
        env.check_params(bad)
    with pytest.raises(envs.EnvParamsError):
        env.check_params({"v_goal": 1.0})


def test_solver_options_are_set():
    for name in MJX_ENVS:
        env = make(name)
        expect = (2, 4) if name == "halfcheetah" else (1, 4)
        assert (env.sys.opt.iterations, env.sys.opt.ls_iterations) == expect, name
    env = envs.make("swimmer", solver_iterations=3, ls_iterations=7)
    assert (env.sys.opt.iterations, env.sys.opt.ls_iterations) == (3, 7)


def test_reacher_reward_before_step_uses_the_pre_step_distance():
    """``reward_before_step = 1``: the authors' reward, the distance before the step
    (SPEC s.9); 0 (default): the distance after it, i.e. of the returned obs."""
    env = make("reacher-I")
    p0 = env.default_params().replace(target=jnp.array([0.05, 0.1]), ctrl_cost=jnp.float32(0.1))
    assert float(p0.reward_before_step) == 0.0
    params = _stack(p0, p0.replace(reward_before_step=jnp.float32(1.0)))
    # Arm stretched along x: fingertip at (0.21, 0), target at (0.05, 0.1).
    qpos, qvel = jnp.array([0.0, 0.0, 0.05, 0.1]), jnp.zeros(4)
    data = jax.jit(mjx.kinematics)(env.model(p0), env.init_data(qpos, qvel))
    state = mjx_base.MjxState(data=data, t=jnp.int32(0))
    a = jnp.array([1.0, -0.5])
    step = jax.jit(jax.vmap(env.step, (None, None, None, 0)))
    obs, _, r, done, info = step(jax.random.key(0), state, a, params)
    before = np.hypot(0.21 - 0.05, 0.0 - 0.1)  # by hand
    after = np.linalg.norm(np.asarray(obs[0, -3:]))
    assert abs(after - before) > 1e-3  # the arm moved: the two forms differ
    np.testing.assert_allclose(r[0], -after - 0.1 * 1.25, rtol=1e-5)  # default: after
    np.testing.assert_allclose(r[1], -before - 0.1 * 1.25, rtol=1e-5)
    np.testing.assert_allclose(info["reward_dist"], [-after, -before], rtol=1e-5)
    np.testing.assert_allclose(info["distance"], [after, after], rtol=1e-5)
    np.testing.assert_array_equal(obs[0], obs[1])  # the switch changes only the reward
    assert not bool(done.any())


def _hopper_data(env, qpos_delta=None, qvel=None):
    qpos = env._qpos0 if qpos_delta is None else env._qpos0 + jnp.asarray(qpos_delta)
    qvel = jnp.zeros(env.sys.nv) if qvel is None else jnp.asarray(qvel, jnp.float32)
    return env.init_data(qpos, qvel)


def test_hopper_healthy_is_gyms_test_on_hand_made_states():
    """gym Hopper-v2 (the authors' hopper.py): healthy iff the state is finite,
    |qpos[2:], qvel| < 100, z > 0.7 and |pitch| < 0.2 (z = qpos[1] + 1.25 here)."""
    env = make("hopper")
    nq, nv = env.sys.nq, env.sys.nv

    def healthy(dq=None, qvel=None):
        return bool(env.healthy(_hopper_data(env, dq, qvel)))

    e = np.eye(nq, dtype=np.float32)
    assert healthy()
    assert not healthy(-0.56 * e[1])  # z = 0.69
    assert healthy(-0.54 * e[1])  # z = 0.71
    assert not healthy(0.21 * e[2]) and not healthy(-0.21 * e[2]) and healthy(0.19 * e[2])
    assert healthy(150.0 * e[0])  # the root x is not bounded
    assert not healthy(150.0 * e[3])
    assert not healthy(qvel=150.0 * np.eye(nv)[0])  # qvel[0] (x velocity) is bounded
    assert not healthy(qvel=np.full(nv, np.nan))
    assert not healthy(np.where(np.arange(nq) == 0, np.inf, 0.0))


def test_hopper_released_reward_and_termination():
    """``released_reward = 1``: ``max(0, 2.15 - |v - v_goal| - 0.05 |a|^2)`` and done
    when not healthy (the authors' hopper.py); 0 (default): Table V's form, no
    termination. One step from a standing (healthy) and a tilted (pitch 0.5) state."""
    env = make("hopper")
    p = env.default_params()
    assert float(p.released_reward) == 0.0
    one = jnp.float32(1.0)
    params = _stack(
        p,  # Table V, v_goal 1
        p.replace(released_reward=one),  # released, v_goal 1: positive
        p.replace(released_reward=one, v_goal=jnp.float32(50.0)),  # released: clipped to 0
    )
    tilt = np.zeros(env.sys.nq, np.float32)
    tilt[2] = 0.5
    states = _stack(
        *[mjx_base.MjxState(data=_hopper_data(env, dq), t=jnp.int32(0)) for dq in (None, tilt)]
    )
    a = jnp.array([0.5, -0.5, 0.2])
    ctrl = 0.05 * (0.25 + 0.25 + 0.04)
    step = jax.vmap(env.step, (None, None, None, 0))  # over params
    step = jax.jit(jax.vmap(step, (None, 0, None, None)))  # over states: out[state, params]
    _, _, r, done, info = step(jax.random.key(0), states, a, params)
    v = np.asarray(info["x_velocity"])
    np.testing.assert_array_equal(info["healthy"], [[True] * 3, [False] * 3])
    np.testing.assert_allclose(r[:, 0], -np.abs(v[:, 0] - 1.0) - ctrl, rtol=1e-5, atol=1e-6)
    expect = np.maximum(0.0, 2.15 - np.abs(v[:, 1] - 1.0) - ctrl)
    assert (expect > 0.5).all()
    np.testing.assert_allclose(r[:, 1], expect, rtol=1e-5, atol=1e-6)
    np.testing.assert_array_equal(r[:, 2], 0.0)
    # Default: no termination even when unhealthy; released: done exactly when unhealthy.
    np.testing.assert_array_equal(done, [[False, False, False], [False, True, True]])


def test_swimmer_and_halfcheetah_ignore_released_reward():
    """Their released reward is the Table V form (the authors' swimmer.py and
    half_cheetah.py): the leaf changes nothing, and neither has a termination."""
    for name in ("swimmer", "halfcheetah"):
        env = make(name)
        p = env.default_params()
        q = p.replace(released_reward=jnp.float32(1.0))
        for rv, rc in ((-3.0, -0.2), (-0.1, -0.01)):
            r = env.total_reward(jnp.float32(rv), jnp.float32(rc), q)
            assert float(r) == float(env.total_reward(jnp.float32(rv), jnp.float32(rc), p))
            np.testing.assert_allclose(r, rv + rc, rtol=1e-6)
        assert not bool(env.is_done(None, jnp.int32(5), q))
        assert bool(env.is_done(None, jnp.int32(env.horizon), q))


# -- slow: full-horizon random rollouts --------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("name", MJX_ENVS)
def test_full_horizon_random_rollout_is_finite(name):
    env = make(name)
    batch = 16

    def episode(key):
        k_p, k_r, k_a = jax.random.split(key, 3)
        params = env.sample_params(k_p)
        obs, state = env.reset(k_r, params)

        def body(state, k):
            a = jax.random.uniform(k, (env.action_size,), minval=-1.0, maxval=1.0)
            obs, state, r, done, info = env.step(k, state, a, params)
            return state, (obs, r, done, state.data.qpos, state.data.qvel)

        _, out = jax.lax.scan(body, state, jax.random.split(k_a, env.horizon))
        return out

    obs, r, done, qpos, qvel = jax.jit(jax.vmap(episode))(
        jax.random.split(jax.random.key(0), batch)
    )
    for x in (obs, r, qpos, qvel):
        assert bool(jnp.all(jnp.isfinite(x)))
    assert not bool(done[:, :-1].any()) and bool(done[:, -1].all())
    if name in LOCOMOTION:
        # Mean speed of a random policy stays physical (no solver pops).
        dt = env.dt
        v = np.diff(np.concatenate([np.zeros((batch, 1)), np.asarray(qpos[..., 0])], 1), axis=1)
        assert np.abs(v[:, 1:] / dt).max() < 6.0


@pytest.mark.slow
@pytest.mark.parametrize("how", ["terminate_when_unhealthy", "released_reward"])
def test_hopper_optional_termination(how):
    env = envs.make("hopper", terminate_when_unhealthy=how == "terminate_when_unhealthy")
    p = env.default_params()
    if how == "released_reward":
        p = p.replace(released_reward=jnp.float32(1.0))

    def episode(key):
        obs, state = env.reset(key, p)

        def body(state, k):
            a = jax.random.uniform(k, (env.action_size,), minval=-1.0, maxval=1.0)
            _, state, r, done, info = env.step(k, state, a, p)
            return state, (done, info["healthy"], r)

        return jax.lax.scan(body, state, jax.random.split(key, env.horizon))[1]

    done, healthy, r = jax.jit(jax.vmap(episode))(jax.random.split(jax.random.key(0), 8))
    np.testing.assert_array_equal(done[:, :-1], ~healthy[:, :-1])
    assert bool((~healthy).any())  # random torques of a 200-gear hopper make it fall
    if how == "released_reward":
        assert bool((r >= 0).all()) and bool((r > 1.0).any())


def test_params_validation_names_the_field():
    reacher, hopper = make("reacher-III"), make("hopper")
    p = reacher.default_params()
    with pytest.raises(envs.EnvParamsError, match="not this env's ReacherParams.*missing fields"):
        reacher.validate(hopper.default_params())
    with pytest.raises(envs.EnvParamsError, match=r"\.target has 1 non-finite"):
        reacher.validate(p.replace(target=jnp.array([jnp.nan, 0.0])))
    with pytest.raises(envs.EnvParamsError, match=r"\.link0_radius must be > 0"):
        reacher.validate(_stack(p, p.replace(link0_radius=jnp.float32(0.0))), batch_dims=1)
    with pytest.raises(envs.EnvParamsError, match=r"\.elbow_range must be in \(0, pi\]"):
        reacher.validate(p.replace(elbow_range=jnp.float32(4.0)))
    with pytest.raises(envs.EnvParamsError, match=r"\.target has shape \(4, 2\)"):
        jax.jit(reacher.reset)(jax.random.key(0), p.replace(target=jnp.zeros((4, 2))))
    hp = hopper.default_params()
    with pytest.raises(envs.EnvParamsError, match=r"\.ctrl_cost must be >= 0"):
        hopper.validate(hp.replace(ctrl_cost=jnp.float32(-0.1)))
    with pytest.raises(envs.EnvParamsError, match=r"\.v_goal has shape \(3,\)"):
        jax.jit(hopper.reset)(jax.random.key(0), hp.replace(v_goal=jnp.zeros(3)))
    assert reacher.validate(p) == 0 and hopper.validate(_stack(hp, hp), batch_dims=1) == 1
    # The 0/1 switches.
    with pytest.raises(envs.EnvParamsError, match=r"\.reward_before_step must be 0.0 or 1.0"):
        reacher.validate(p.replace(reward_before_step=jnp.float32(0.5)))
    with pytest.raises(envs.EnvParamsError, match=r"\.released_reward must be 0.0 or 1.0"):
        hopper.validate(_stack(hp, hp.replace(released_reward=jnp.float32(2.0))), batch_dims=1)
    with pytest.raises(envs.EnvParamsError, match=r"\.released_reward has dtype bool"):
        hopper.validate(hp.replace(released_reward=jnp.bool_(True)))
    one = jnp.float32(1.0)
    assert reacher.validate(p.replace(reward_before_step=one)) == 0
    assert hopper.validate(hp.replace(released_reward=one)) == 0
    swimmer = make("swimmer")
    assert swimmer.validate(swimmer.default_params().replace(released_reward=one)) == 0
