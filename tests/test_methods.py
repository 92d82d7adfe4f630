"""Hand-checked pieces of the adaptation methods (paper eqs. 11, 12; Algorithm 4)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from irljax import methods as M
from irljax.policy import gaussian_logp


def test_is_gradient_unbiased_on_gaussian_bandit():
    """One-step bandit r(a) = -(a - c)^2, pi = N(mu, sigma). d/dmu E[r] = -2 (mu - c).
    Uniform behaviour on [-L, L] with untruncated per-decision ratios (eq. 11) is unbiased."""
    mu, sigma, c, L, n = 0.2, 0.5, 0.7, 4.0, 400_000
    a = jax.random.uniform(jax.random.key(0), (n, 1, 1), minval=-L, maxval=L)  # [m, T=1, A=1]
    reward = -((a[..., 0] - c) ** 2)  # [m, 1]
    mask = jnp.ones_like(reward)
    method = M.make_method("pr", ratio_clip=float("inf"))

    def logp(m):
        return gaussian_logp(m * jnp.ones_like(a), jnp.log(sigma) * jnp.ones((1,)), a)

    ratio = M.per_decision_ratio(logp(mu), jnp.full_like(reward, -jnp.log(2 * L)), mask, method)
    per_sample = jax.vmap(
        jax.grad(lambda m, a_, r_, c_: gaussian_logp(m, jnp.log(sigma), a_) * r_ * c_),
        in_axes=(None, 0, 0, 0),
    )(mu, a[:, 0], reward[:, 0], ratio[:, 0])
    est, se = float(per_sample.mean()), float(per_sample.std() / np.sqrt(n))
    truth = -2 * (mu - c)
    assert abs(est - truth) < 4 * se, (est, truth, se)
    # a truncated ratio is biased here: the test can tell the two apart
    truncated = M.per_decision_ratio(
        logp(mu), jnp.full_like(reward, -jnp.log(2 * L)), mask, M.make_method("pr", ratio_clip=1.0)
    )
    assert float(truncated.max()) <= 1.0 + 1e-6 and float(ratio.max()) > 1.0


def test_per_decision_ratio_is_cumulative_product_in_log_space():
    lp = jnp.log(jnp.array([[0.5, 2.0, 4.0]]))
    lq = jnp.zeros((1, 3))
    mask = jnp.array([[1.0, 1.0, 0.0]])  # third step after the end: ratio frozen
    r = M.per_decision_ratio(lp, lq, mask, M.make_method("pr", ratio_clip=1e9))
    np.testing.assert_allclose(r, [[0.5, 1.0, 1.0]], rtol=1e-6)
    r = M.per_decision_ratio(lp, lq, mask, M.make_method("pr", ratio_clip=0.8))
    np.testing.assert_allclose(r, [[0.5, 0.8, 0.8]], rtol=1e-6)
    # 100 steps of tiny ratios neither underflow to NaN nor blow up
    lp = jnp.full((2, 100), -40.0)
    r = M.per_decision_ratio(lp, jnp.zeros((2, 100)), jnp.ones((2, 100)), M.make_method("pr"))
    assert np.all(np.isfinite(r)) and float(r[:, -1].max()) == 0.0


def test_importance_weights_hand_computed_and_fade():
    r = jnp.array([-10.0, -20.0, -30.0])
    # raw = r - min + u = [20, 10, 0] ; / mean 10 = [2, 1, 0] ; clip to [0.05, 20]
    np.testing.assert_allclose(
        M.importance_weights(r, 0.0, 0.05, 20.0), [2.0, 1.0, 0.05], rtol=1e-6
    )
    # u = 10: raw [30, 20, 10] / 20 = [1.5, 1, 0.5]
    np.testing.assert_allclose(M.importance_weights(r, 10.0, 0.0, 20.0), [1.5, 1.0, 0.5], rtol=1e-6)
    w = M.importance_weights(r, 1e6, 0.0, 20.0)
    np.testing.assert_allclose(w, 1.0, atol=1e-4)
    # higher return -> higher weight
    assert np.all(np.diff(np.asarray(M.importance_weights(r, 1.0, 0.0, 20.0))) < 0)


def test_reference_weights_give_best_episode_zero():
    m = jnp.array([-1.0, -5.0, -3.0])
    w = M.reference_weights(m)
    assert float(w[0]) == 0.0 and float(w[1]) == float(w.max())


def test_rwr_transforms():
    r = jnp.array([-1.0, -2.0, -4.0])
    rwr3 = M.rwr_transform(r, jnp.int32(M.WEIGHT_RWR3), 0.5)
    np.testing.assert_allclose(rwr3, [3.0, 2.0, 0.0])
    rwr2 = M.rwr_transform(r, jnp.int32(M.WEIGHT_RWR2), 0.5)
    np.testing.assert_allclose(rwr2, [-0.5, -1.0, -2.0])
    rwr1 = np.asarray(M.rwr_transform(r, jnp.int32(M.WEIGHT_RWR1), 0.5))
    beta = 1 / (np.std([-1.0, -2.0, -4.0]) + 1e-6)
    np.testing.assert_allclose(
        rwr1, beta * np.exp(beta * (np.array([-1.0, -2, -4]) + 1)), rtol=1e-5
    )
    assert np.all(np.diff(rwr1) < 0)  # higher return -> higher weight


def test_learning_signal_baseline_and_weights():
    rewards = jnp.array([[2.0, 1.0], [0.0, 1.0]])  # gamma 1: reward-to-go [[3, 1], [1, 1]]
    rtg = np.array([[3.0, 1.0], [1.0, 1.0]])
    mask = jnp.ones_like(rewards)
    ones = jnp.ones_like(rewards)
    meth = M.make_method("pretrained", gamma=1.0)  # no weighting, baseline on
    sig, w = M.learning_signal(rewards, mask, ones, jnp.float32(1.0), jnp.float32(1.0), meth)
    np.testing.assert_allclose(sig, [[1.0, 0.0], [-1.0, 0.0]])
    np.testing.assert_allclose(w, [1.0, 1.0])
    meth = M.make_method("iw", baseline=0.0, u0=0.0, gamma=1.0)
    sig, w = M.learning_signal(rewards, mask, ones, jnp.float32(2.0), jnp.float32(1.0), meth)
    # raw = [2, 0] + 2 = [4, 2] / 3
    np.testing.assert_allclose(w, [4 / 3, 2 / 3], rtol=1e-6)
    np.testing.assert_allclose(sig, np.array([[4 / 3], [2 / 3]]) * rtg, rtol=1e-6)


def test_per_decision_signal_weights_each_reward_by_its_own_ratio():
    """RATIO_PER_DECISION: A_t = sum_{t'>=t} gamma^(t'-t) c_t' r_t'; eq. 11 as printed:
    c_t * G_t. Hand-computed on one episode of three steps."""
    rewards = jnp.array([[1.0, 2.0, 4.0]])
    c = jnp.array([[0.5, 2.0, 3.0]])
    mask = jnp.ones_like(rewards)
    g = 0.5
    pd_m = M.make_method("pr", ratio_kind=M.RATIO_PER_DECISION, baseline=0.0, gamma=g)
    sig, _ = M.learning_signal(rewards, mask, c, jnp.float32(0.0), jnp.float32(1.0), pd_m)
    want = [0.5 * 1 + g * 2.0 * 2 + g**2 * 3.0 * 4, 2.0 * 2 + g * 3.0 * 4, 3.0 * 4]
    np.testing.assert_allclose(sig[0], want, rtol=1e-6)
    pr_m = M.make_method("pr", baseline=0.0, gamma=g)
    sig, _ = M.learning_signal(rewards, mask, c, jnp.float32(0.0), jnp.float32(1.0), pr_m)
    G = [1 + g * 2 + g**2 * 4, 2 + g * 4, 4.0]
    np.testing.assert_allclose(sig[0], np.asarray(c[0]) * np.asarray(G), rtol=1e-6)


def test_mixture_ratio_bounded_and_outside_box_means_no_uniform_density():
    """Defensive mixture: w_t = pi_0:t / (eps U_0:t + (1 - eps) pi_0:t) <= 1 / (1 - eps);
    an action outside the box has U = 0, so the episode's weight is exactly 1/(1-eps)."""
    eps = 0.5
    lp = jnp.full((2, 4), -1.0)
    lu = jnp.array([[0.0, 0.0, 0.0, 0.0], [0.0, -1e30, 0.0, 0.0]])
    w = jnp.exp(M.mixture_log_ratio(lp, lu, jnp.ones((2, 4)), eps))
    # episode 0: U/pi = e^1 per step -> w_t = 1 / (0.5 + 0.5 e^(t+1))
    np.testing.assert_allclose(w[0], 1 / (0.5 + 0.5 * np.exp(np.arange(1, 5))), rtol=1e-5)
    np.testing.assert_allclose(w[1, 1:], 2.0, rtol=1e-6)
    assert float(w.max()) <= 1 / (1 - eps) + 1e-6


def test_bad_method_values_are_clear_errors():
    for kw, msg in [
        (dict(weight_kind=2.5), "weight_kind must be an integer"),
        (dict(relax_kind=99), "relax_kind must be an integer"),
        (dict(adam=0.5), "adam must be 0 or 1"),
        (dict(init_log_std=float("nan")), "finite"),
        (dict(gamma=1.5), "gamma"),
        (dict(relax_mix=1.0), "relax_mix"),
    ]:
        with pytest.raises(ValueError, match=msg):
            M.make_method("proposed", **kw)


def test_prpg_selection_probability():
    p = M.reuse_probability(jnp.array([150.0, 100.0]), 0.01)
    np.testing.assert_allclose(p, 1 / (1 + np.exp(-0.5)), rtol=1e-6)
    np.testing.assert_allclose(M.reuse_probability(jnp.zeros(2), 0.01), 0.5)
    s, u = M.update_score(jnp.float32(2.0), jnp.float32(3.0), jnp.float32(6.0))
    assert float(s) == 3.0 and float(u) == 4.0


def test_unknown_method_and_key_errors():
    with pytest.raises(ValueError, match="valid methods"):
        M.make_method("proposd")
    with pytest.raises(ValueError, match="unknown method parameter"):
        M.make_method("proposed", learning_rate=0.1)
    with pytest.raises(ValueError, match="suite kind"):
        M.make_method("proposed", suite_kind="atari")


def test_self_normalized_ratios_mean_one_and_bounded():
    lp = jax.random.normal(jax.random.key(0), (5, 7)) * 3.0
    r = M.per_decision_ratio(lp, jnp.zeros((5, 7)), jnp.ones((5, 7)), M.make_method("pr-sn"))
    np.testing.assert_allclose(np.asarray(r).mean(0), 1.0, rtol=1e-5)
    assert float(r.max()) <= 5.0 + 1e-5 and float(r.min()) >= 0.0
    # proportional to the ordinary cumulative ratios at each step
    plain = np.exp(np.cumsum(np.asarray(lp), axis=1))
    np.testing.assert_allclose(np.asarray(r)[:, 3], 5 * plain[:, 3] / plain[:, 3].sum(), rtol=1e-4)


def test_stack_values_is_stack_methods_of_from_values():
    """The sweep's method table is built on the host (one array per field), with the
    same dtypes and bits as stacking each method's own arrays; bad tables fail clearly."""
    vals = [M.method_values(n) for n in ("proposed", "prpg", "rwr2", "iw")]
    vals[1] = {**vals[1], "lr": 0.03}
    got = M.stack_values(vals)
    ref = M.stack_methods([M.from_values(v) for v in vals])
    for x, y in zip(jax.tree.leaves(got), jax.tree.leaves(ref), strict=True):
        assert x.dtype == y.dtype and x.shape == y.shape == (4,)
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))
    with pytest.raises(ValueError, match="ratio_kind"):
        M.stack_values([vals[0], {**vals[1], "ratio_kind": 99}])
    with pytest.raises(ValueError, match="at least one"):
        M.stack_values([])
