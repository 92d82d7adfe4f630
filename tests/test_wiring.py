"""Wiring tests: small hand-checked facts that fail when a piece is connected wrongly
(issue 10, "Tests that catch wiring bugs"): the learners' step direction, the uniform
policy's density, reward-to-go, the rollout mask, PRPG's score slots and TRPO training
(the u schedule is in test_wiring_sweep.py, sharing its compiled program). Each was
checked to fail with its bug planted."""

import math
import types

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import envs
from envs.base import Box
from irljax import TrainConfig, make_method, make_pretrain
from irljax import methods as M
from irljax.learners import Objective, reinforce, trpo_learner
from irljax.rollout import (
    CURRENT,
    MIXTURE,
    RELAXED_NET,
    REUSED,
    UNIFORM,
    action_box,
    discounted_reward_to_go,
    log_uniform_density,
    log_uniform_steps,
    rollout,
)


# -- 1. REINFORCE: theta += lr * grad (ascent), with and without Adam ----------------
def _concave():
    c = {"w": jnp.array([1.0, -2.0, 0.5]), "b": jnp.array(3.0)}

    def surrogate(p):
        return -jnp.sum((p["w"] - c["w"]) ** 2) - 2.0 * (p["b"] - c["b"]) ** 2

    params = {"w": jnp.array([0.3, 0.1, -0.4]), "b": jnp.array(0.5)}
    return params, Objective(surrogate, lambda p: jnp.float32(0.0))


def test_reinforce_sgd_step_is_gradient_ascent():
    params, obj = _concave()
    learner = reinforce()
    lr = 1e-3
    method = make_method("pretrained", adam=0.0, lr=lr)
    new, _, info = learner.step(params, learner.init(params), obj, method)
    g = jax.grad(obj.surrogate)(params)
    for k in params:
        np.testing.assert_allclose(new[k], params[k] + lr * g[k], rtol=1e-6, atol=1e-7)
    g2 = sum(float(jnp.sum(x**2)) for x in jax.tree.leaves(g))
    np.testing.assert_allclose(float(info.grad_norm), math.sqrt(g2), rtol=1e-5)
    # to first order the surrogate rises by lr * |g|^2 (a wrong sign lowers it as much)
    gain = float(obj.surrogate(new) - obj.surrogate(params))
    assert gain == pytest.approx(lr * g2, rel=0.05)


def test_reinforce_adam_step_ascends():
    params, obj = _concave()
    learner = reinforce()
    lr = 1e-3
    new, _, _ = learner.step(params, learner.init(params), obj, make_method("pretrained", lr=lr))
    g = jax.grad(obj.surrogate)(params)
    # Adam's first step moves every coordinate by about lr in the gradient's direction
    for k in params:
        np.testing.assert_allclose(new[k] - params[k], lr * jnp.sign(g[k]), rtol=1e-3)
    assert float(obj.surrogate(new)) > float(obj.surrogate(params))


def test_reinforce_max_grad_norm_bounds_the_step_and_inf_changes_nothing():
    params, obj = _concave()
    learner = reinforce()
    lr = 1e-3
    g = jax.grad(obj.surrogate)(params)
    norm = math.sqrt(sum(float(jnp.sum(x**2)) for x in jax.tree.leaves(g)))
    plain = make_method("pretrained", adam=0.0, lr=lr)
    new, _, _ = learner.step(params, learner.init(params), obj, plain)
    bound = norm / 4
    clipped, _, info = learner.step(
        params,
        learner.init(params),
        obj,
        make_method("pretrained", adam=0.0, lr=lr, max_grad_norm=bound),
    )
    np.testing.assert_allclose(float(info.grad_norm), norm, rtol=1e-5)  # reported before the bound
    for k in params:  # same direction, a quarter of the step
        np.testing.assert_allclose(
            clipped[k] - params[k], (new[k] - params[k]) / 4, rtol=1e-4, atol=1e-9
        )
    loose, _, _ = learner.step(
        params,
        learner.init(params),
        obj,
        make_method("pretrained", adam=0.0, lr=lr, max_grad_norm=norm * 4),
    )
    for k in params:  # a bound above the norm (and the default inf) leaves the step exact
        np.testing.assert_array_equal(loose[k], new[k])
    with pytest.raises(ValueError, match="max_grad_norm"):
        make_method("pretrained", max_grad_norm=0.0)


# -- 2. the uniform policy's density (paper eq. 9) -----------------------------------
def test_log_uniform_density_has_the_action_size_factor():
    env = envs.make("nav-I")  # A = 2, raw box [-0.1, 0.1]^2
    assert env.action_size == 2
    np.testing.assert_allclose(log_uniform_density(env, 1.0), -2 * math.log(2.0), rtol=1e-6)
    np.testing.assert_allclose(log_uniform_density(env, 0.0), -2 * math.log(0.2), rtol=1e-6)
    # a box with unequal sides and A = 3
    fake = types.SimpleNamespace(
        action_size=3,
        action_space=Box(np.array([-1.0, -2.0, -0.5]), np.array([1.0, 2.0, 0.5])),
    )
    np.testing.assert_allclose(log_uniform_density(fake, 0.0), -math.log(8.0), rtol=1e-6)
    np.testing.assert_allclose(log_uniform_density(fake, 1.0), -3 * math.log(2.0), rtol=1e-6)
    # a density: exp(log p) * volume of the policy's box == 1, in both action spaces
    for e in (env, fake):
        for norm in (0.0, 1.0):
            low, high = action_box(e, norm)
            vol = float(jnp.prod(high - low))
            assert math.exp(float(log_uniform_density(e, norm))) * vol == pytest.approx(1.0)


def test_log_uniform_steps_inside_and_outside_the_box():
    env = envs.make("nav-I")
    acts = jnp.array([[0.05, -0.09], [0.0, 0.11], [0.5, 0.5]])
    raw = np.asarray(log_uniform_steps(env, acts, 0.0))
    np.testing.assert_allclose(raw[0], -2 * math.log(0.2), rtol=1e-6)
    assert raw[1] < -1e20 and raw[2] < -1e20
    norm = np.asarray(log_uniform_steps(env, acts, 1.0))  # all inside [-1, 1]^2
    np.testing.assert_allclose(norm, -2 * math.log(2.0), rtol=1e-6)


# -- 3. reward-to-go ----------------------------------------------------------
def test_discounted_reward_to_go_by_hand():
    rewards = jnp.array([[1.0, 2.0, 3.0, 4.0, 5.0], [1.0, 1.0, 1.0, 1.0, 1.0]])
    mask = jnp.array([[1.0, 1.0, 1.0, 0.0, 0.0], [1.0, 1.0, 1.0, 1.0, 1.0]])
    g = np.asarray(discounted_reward_to_go(rewards, mask, 0.5))
    # G_t = r_t + 0.5 G_{t+1}, steps after the end count nothing
    want = np.array(
        [[1 + 0.5 * 2 + 0.25 * 3, 2 + 0.5 * 3, 3.0, 0.0, 0.0], [1.9375, 1.875, 1.75, 1.5, 1.0]]
    )
    np.testing.assert_allclose(g, want, rtol=1e-6)
    # batched leading axes, gamma = 1: plain suffix sums
    r = jnp.arange(12.0).reshape(2, 2, 3)
    np.testing.assert_allclose(
        discounted_reward_to_go(r, jnp.ones_like(r), 1.0),
        np.flip(np.cumsum(np.flip(np.asarray(r), -1), -1), -1),
    )


# -- 4. the rollout mask after the goal is reached -------------------------------
def test_rollout_mask_and_rewards_zero_after_the_goal():
    env = envs.make("nav-I")
    params = env.default_params().replace(goal=jnp.array([0.15, 0.0]))
    horizon = 8

    def policy_fn(p, obs):  # near-deterministic: 0.05 to the right per step (raw actions)
        return jnp.array([0.05, 0.0]), jnp.full(2, -30.0)

    batch = rollout(env, policy_fn, jax.random.key(0), params, None, False, 3, horizon, 0.0)
    want_mask = np.array([1, 1, 1, 0, 0, 0, 0, 0], np.float32)  # at the goal after step 2
    np.testing.assert_array_equal(np.asarray(batch.mask), np.tile(want_mask, (3, 1)))
    ctrl = float(params.ctrl_cost) * 0.05**2
    want_r = np.array([-0.1 - ctrl, -0.05 - ctrl, -ctrl, 0, 0, 0, 0, 0])
    np.testing.assert_allclose(np.asarray(batch.rewards), np.tile(want_r, (3, 1)), atol=1e-5)
    # observations are frozen at the goal after the episode ends
    obs = np.asarray(batch.obs)
    np.testing.assert_allclose(obs[:, 3:, 0], 0.15, atol=1e-5)
    np.testing.assert_allclose(obs[:, 3:, 1], 0.0, atol=1e-5)
    # an unreachable goal: the mask is one for the whole horizon
    far = params.replace(goal=jnp.array([-0.45, 0.45]))
    batch = rollout(env, policy_fn, jax.random.key(0), far, None, False, 3, horizon, 0.0)
    np.testing.assert_array_equal(np.asarray(batch.mask), np.ones((3, horizon)))


# -- 6. PRPG's scores: slot 0 is the old (reused) policy, slot 1 the current ----------
def test_update_scores_updates_the_slot_of_the_sampling_policy():
    scores, used = jnp.array([10.0, 20.0]), jnp.array([1.0, 3.0])
    s, u = M.update_scores(scores, used, jnp.float32(5.0), jnp.int32(REUSED))
    np.testing.assert_allclose(s, [(10.0 + 5.0) / 2, 20.0])
    np.testing.assert_allclose(u, [2.0, 3.0])
    for code in (CURRENT, UNIFORM, RELAXED_NET, MIXTURE):
        s, u = M.update_scores(scores, used, jnp.float32(5.0), jnp.int32(code))
        np.testing.assert_allclose(s, [10.0, (60.0 + 5.0) / 4])
        np.testing.assert_allclose(u, [1.0, 4.0])
    # and the old policy is the one whose score raises its selection probability
    assert float(M.reuse_probability(jnp.array([5.0, 0.0]), 1.0)) > 0.5


# -- 7. TRPO maximises the surrogate --------------------------------------------
def test_trpo_step_increases_the_surrogate_within_the_kl_bound():
    g = jnp.array([1.0, -2.0, 0.5])
    h = jnp.array([1.0, 4.0, 0.5])  # diagonal Fisher of the quadratic KL

    def surrogate(p):
        return jnp.vdot(g, p["w"])

    def kl(p):
        return 0.5 * jnp.sum(h * p["w"] ** 2)

    params = {"w": jnp.zeros(3)}
    learner = trpo_learner(cg_iters=10, ls_steps=10)
    method = make_method("pretrained", max_kl=0.01, cg_damping=0.0)
    new, _, info = jax.jit(
        lambda p: learner.step(p, learner.init(p), Objective(surrogate, kl), method)
    )(params)
    w = np.asarray(new["w"])
    assert float(surrogate(new)) > 0.0
    assert float(kl(new)) <= 0.01 * 1.01
    # the natural-gradient step: sqrt(2 delta / g'H^-1 g) H^-1 g
    nat = np.asarray(g / h)
    want = math.sqrt(2 * 0.01 / float(np.dot(np.asarray(g), nat))) * nat
    np.testing.assert_allclose(w, want, rtol=1e-3, atol=1e-6)
    np.testing.assert_allclose(float(info.grad_norm), float(jnp.linalg.norm(g)), rtol=1e-5)


def test_trpo_training_improves_navigation():
    cfg = TrainConfig(
        env="nav-I", iterations=20, batch_episodes=10, horizon=20, hidden=(16,), learner="trpo"
    )
    env = envs.make("nav-I")
    p = env.default_params().replace(goal=jnp.array([0.3, -0.35]))
    _, met = jax.jit(make_pretrain(cfg))(jax.random.key(0), p, make_method("scratch", max_kl=0.05))
    r = np.asarray(met.avg_return)
    assert bool(met.finite.all())
    assert r[-5:].mean() - r[:3].mean() >= 3.0, r  # seen: 6 to 8; minimising: -13 to -20
