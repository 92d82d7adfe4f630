"""Contract and hand-checked dynamics of the point navigation / puddle worlds."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import envs
from envs.point import PUDDLE_RADII, puddle_hit

POINT_ENVS = ["nav-I", "nav-II", "nav-III"]


def test_registry_lists_point_envs_and_rejects_unknown():
    reg = envs.registered()
    for name in POINT_ENVS:
        assert name in reg
    with pytest.raises(ValueError, match="valid environments: .*nav-I"):
        envs.make("nav-IV")


def test_action_clip_and_reward_on_known_positions():
    env = envs.make("nav-I")
    p = env.default_params().replace(goal=jnp.array([0.3, 0.4]))
    obs, s = env.reset(jax.random.key(0), p)
    np.testing.assert_allclose(obs, [0.0, 0.0])
    obs, s, r, done, info = env.step(jax.random.key(0), s, jnp.array([5.0, -0.05]), p)
    np.testing.assert_allclose(obs, [0.1, -0.05], atol=1e-7)
    d = np.hypot(0.3 - 0.1, 0.4 + 0.05)
    np.testing.assert_allclose(r, -d - 0.01 * (0.1**2 + 0.05**2), rtol=1e-6)
    assert not bool(done)


def test_squared_distance_option():
    env = envs.make("nav-I", squared_distance=True)
    p = env.default_params().replace(goal=jnp.array([0.3, 0.4]))
    _, s = env.reset(jax.random.key(0), p)
    _, _, r, _, _ = env.step(jax.random.key(0), s, jnp.zeros(2), p)
    np.testing.assert_allclose(r, -(0.3**2 + 0.4**2), rtol=1e-6)


def test_termination_at_goal_and_horizon():
    env = envs.make("nav-I")
    p = env.default_params().replace(goal=jnp.array([0.1, 0.0]))
    _, s = env.reset(jax.random.key(0), p)
    _, s, _, done, info = env.step(jax.random.key(0), s, jnp.array([0.095, 0.0]), p)
    assert bool(done) and bool(info["reached_goal"])  # 0.005 < 0.01 from the goal
    p2 = env.default_params().replace(goal=jnp.array([0.4, 0.4]))
    _, s = env.reset(jax.random.key(0), p2)
    dones = []
    for _ in range(env.horizon):
        _, s, _, d, _ = env.step(jax.random.key(0), s, jnp.zeros(2), p2)
        dones.append(bool(d))
    assert dones[-1] and not any(dones[:-1])


def test_puddle_rejects_move_and_penalises():
    env = envs.make("nav-II")
    p = env.default_params().replace(
        start=jnp.array([0.0, 0.0]),
        puddle_centers=jnp.array([[0.25, 0.0], [-0.4, 0.4], [0.4, -0.4]]),
    )
    _, s = env.reset(jax.random.key(0), p)
    # (0.1, 0) is outside the first puddle (0.15 > 0.10): allowed.
    obs, s, r1, _, info = env.step(jax.random.key(0), s, jnp.array([0.1, 0.0]), p)
    np.testing.assert_allclose(obs, [0.1, 0.0], atol=1e-7)
    assert not bool(info["hit_puddle"])
    # (0.2, 0) is inside it: rejected, stays at (0.1, 0), extra -0.1.
    obs, s, r2, _, info = env.step(jax.random.key(0), s, jnp.array([0.1, 0.0]), p)
    np.testing.assert_allclose(obs, [0.1, 0.0], atol=1e-7)
    assert bool(info["hit_puddle"])
    d = np.hypot(0.5 - 0.1, 0.5 - 0.0)
    np.testing.assert_allclose(r2, -d - 0.01 * 0.01 - 0.1, rtol=1e-6)


@pytest.mark.parametrize("name", POINT_ENVS)
def test_jit_vmap_over_keys_and_params(name):
    env = envs.make(name)
    keys = jax.random.split(jax.random.key(0), 8)
    params = jax.vmap(env.sample_params)(keys)
    assert env.check_params(params) == 1

    def run(key, p):
        obs, s = env.reset(key, p)

        def body(s, a):
            obs, s, r, d, _ = env.step(key, s, a, p)
            return s, (obs, r)

        acts = jnp.full((10, 2), 0.07)
        return jax.lax.scan(body, s, acts)[1]

    obs, rew = jax.jit(jax.vmap(run))(keys, params)
    assert obs.shape == (8, 10, 2) and rew.shape == (8, 10)
    assert np.all(np.isfinite(rew))
    # different params -> different rewards under the same actions
    assert np.unique(np.round(np.asarray(rew[:, -1]), 6)).size > 1


@pytest.mark.parametrize("name", POINT_ENVS)
def test_sampler_constraints(name):
    env = envs.make(name)
    params = jax.vmap(env.sample_params)(jax.random.split(jax.random.key(1), 500))
    g = np.asarray(params.goal)
    assert np.all(np.abs(g) <= 0.5)
    if env.move_goal:
        assert g.std(0).min() > 0.2  # roughly uniform on [-0.5, 0.5]
    else:
        np.testing.assert_allclose(g, np.broadcast_to([0.5, 0.5], g.shape))
    if env.n_puddles:
        c = np.asarray(params.puddle_centers)
        assert np.all(np.abs(c) <= 0.5)
        np.testing.assert_allclose(params.puddle_radii[0], PUDDLE_RADII)
        for pt in (params.start, params.goal):
            hit = jax.vmap(puddle_hit)(pt, params)
            assert not np.any(np.asarray(hit))
        if env.move_puddles:
            assert c.std(0).min() > 0.15


def test_changed_param_values_do_not_retrace():
    env = envs.make("nav-III")
    traces = []

    @jax.jit
    def f(key, p):
        traces.append(1)
        obs, s = env.reset(key, p)
        return env.step(key, s, jnp.array([0.1, 0.1]), p)[2]

    k = jax.random.key(0)
    r1 = f(k, env.sample_params(jax.random.key(1)))
    r2 = f(k, env.sample_params(jax.random.key(2)))
    assert len(traces) == 1
    assert float(r1) != float(r2)


def test_wrong_param_shapes_raise_clear_error():
    env = envs.make("nav-III")
    bad = env.default_params().replace(puddle_centers=jnp.zeros((2, 2)))
    with pytest.raises(envs.EnvParamsError, match="puddle_centers"):
        env.check_params(bad)
    with pytest.raises(envs.EnvParamsError, match="batch"):
        env.check_params(env.default_params(), batch_dims=1)


# -- params validation (issue 10, item 5) ---------------------------------------


def test_params_of_another_point_world_are_refused():
    nav1, nav2 = envs.make("nav-I"), envs.make("nav-II")
    p2 = nav2.default_params()
    with pytest.raises(envs.EnvParamsError, match=r"puddle_centers holds 3 puddle\(s\).* has 0"):
        nav1.validate(p2)
    _, s = nav1.reset(jax.random.key(0), nav1.default_params())
    with pytest.raises(envs.EnvParamsError, match="puddle_centers"):
        jax.jit(nav1.step)(jax.random.key(0), s, jnp.zeros(2), p2)
    with pytest.raises(envs.EnvParamsError, match="puddle_centers"):
        nav1.reset(jax.random.key(0), p2)


def test_params_of_another_env_type_name_the_fields():
    env = envs.make("nav-I")
    with pytest.raises(envs.EnvParamsError, match=r"not this env's PointParams.*missing fields"):
        env.validate({"v_goal": jnp.float32(1.0), "ctrl_cost": jnp.float32(0.05)})
    p = env.default_params()
    with pytest.raises(envs.EnvParamsError, match="PointParams"):
        env.validate((p.start, p.goal))


def test_batched_goal_in_an_unbatched_step_is_refused():
    env = envs.make("nav-I")
    p = env.default_params().replace(goal=jnp.zeros((4, 2)))
    _, s = env.reset(jax.random.key(0), env.default_params())
    for step in (env.step, jax.jit(env.step)):
        with pytest.raises(envs.EnvParamsError, match=r"\.goal has shape \(4, 2\).*1 batch dim"):
            step(jax.random.key(0), s, jnp.zeros(2), p)
    # A batch of 4 goals alone (other fields unbatched) is not a batch of params either.
    with pytest.raises(envs.EnvParamsError, match=r"batch shape"):
        env.validate(p)
    with pytest.raises(envs.EnvParamsError, match=r"\.goal has shape \(4, 2\)"):
        env.validate(p, batch_dims=0)


def test_vmapped_step_sees_unbatched_params_and_passes():
    env = envs.make("nav-III")
    params = jax.vmap(env.sample_params)(jax.random.split(jax.random.key(0), 4))
    assert env.validate(params, batch_dims=1) == 1
    _, s = jax.vmap(env.reset)(jax.random.split(jax.random.key(1), 4), params)
    r = jax.jit(jax.vmap(env.step, (None, 0, None, 0)))(
        jax.random.key(0), s, jnp.full(2, 0.05), params
    )[2]
    assert r.shape == (4,)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_params_are_refused(bad):
    env = envs.make("nav-III")
    params = jax.vmap(env.sample_params)(jax.random.split(jax.random.key(0), 3))
    p = params.replace(goal=params.goal.at[1, 0].set(bad))
    with pytest.raises(envs.EnvParamsError, match=r"\.goal has 1 non-finite"):
        env.validate(p, batch_dims=1)
    with pytest.raises(envs.EnvParamsError, match=r"\.ctrl_cost has 1 non-finite"):
        env.check_params(env.default_params().replace(ctrl_cost=jnp.float32(bad)))


def test_out_of_range_values_and_dtypes_are_refused():
    env = envs.make("nav-II")
    p = env.default_params()
    with pytest.raises(envs.EnvParamsError, match=r"\.puddle_radii must be > 0"):
        env.validate(p.replace(puddle_radii=jnp.array([0.1, -0.1, 0.2])))
    with pytest.raises(envs.EnvParamsError, match=r"\.square_goal_test must be 0.0 or 1.0"):
        env.validate(p.replace(square_goal_test=jnp.float32(0.7)))
    with pytest.raises(envs.EnvParamsError, match=r"\.goal has dtype int32"):
        env.validate(p.replace(goal=jnp.array([1, 1], jnp.int32)))
    with pytest.raises(envs.EnvParamsError, match="concrete"):
        jax.jit(env.validate)(p)
    assert env.validate(p) == 0


def test_project_params_clears_start_and_goal_and_keeps_valid_layouts():
    """A puddle over the start (or the goal) moves to the nearest centre that covers
    neither, as the sampler guarantees; a valid layout comes back bit for bit."""
    env = envs.make("nav-III")
    p = env.default_params().replace(goal=jnp.array([0.3, 0.0]))
    # puddle 0 (r 0.1) just off the start, puddle 1 (r 0.15) over the goal, puddle 2
    # (r 0.2) between them: its two circles meet, so it goes where they cross
    p = p.replace(puddle_centers=jnp.array([[0.0, 0.05], [0.3, -0.1], [0.15, 0.0]]))
    q = env.project_params(p)
    c = np.asarray(q.puddle_centers)
    assert not bool(puddle_hit(q.start, q)) and not bool(puddle_hit(q.goal, q))
    big = np.asarray(PUDDLE_RADII) + 1e-3
    np.testing.assert_allclose(c[0], [0.0, big[0]], rtol=1e-6)  # radially off the start
    np.testing.assert_allclose(c[1], [0.3, -big[1]], rtol=1e-6)  # radially off the goal
    h = np.sqrt(big[2] ** 2 - 0.15**2)
    np.testing.assert_allclose(np.abs(c[2]), [0.15, h], rtol=1e-5)  # where the circles cross
    valid = env.sample_params(jax.random.key(3))
    for a, b in zip(
        jax.tree.leaves(env.project_params(valid)), jax.tree.leaves(valid), strict=True
    ):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    plain = envs.make("nav-I").default_params()
    assert envs.make("nav-I").project_params(plain) is plain
