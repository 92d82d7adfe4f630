"""Fast, hand-computed checks of every estimator piece (irljax.estimators), one behaviour
at a time; the tests ``make mutate`` runs its mutants against (no rollout, no training).

Module-level constants are numpy, not jax, arrays: importing this module must not start
a JAX backend (mutmut's fork server imports the tests, then forks a worker per mutant).
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from irljax import estimators as E
from irljax import methods as M
from irljax.rollout import CURRENT, MIXTURE, RELAXED_NET, REUSED, UNIFORM

RATIO_KINDS = (
    M.RATIO_TRUNCATED,
    M.RATIO_REFERENCE,
    M.RATIO_SELF_NORMALIZED,
    M.RATIO_PER_DECISION,
)


def _behaviour(code, m, uniform=False):
    return E.Behaviour(
        code=jnp.int32(code), net=None, uniform_episodes=jnp.full((m,), uniform, bool)
    )


@pytest.mark.parametrize("kind", RATIO_KINDS)
@pytest.mark.parametrize("clip", [0.5, 10.0])
def test_on_policy_ratio_is_exactly_one_for_every_kind(kind, clip):
    """CURRENT: ratio 1 everywhere, whatever the densities say (the reference kind's
    standardisation would give 0, a clip below 1 would give the clip)."""
    lp_t = jnp.log(jnp.array([[0.5, 0.2, 0.1], [0.3, 0.3, 0.9]]))
    lp_b = jnp.log(jnp.array([[0.4, 0.6, 0.1], [0.3, 0.1, 0.2]]))
    mask = jnp.array([[1.0, 1.0, 1.0], [1.0, 1.0, 0.0]])
    method = M.make_method("pr", ratio_kind=kind, ratio_clip=clip)
    ratio = E.importance_ratio(lp_t, lp_b, lp_b, mask, _behaviour(CURRENT, 2), method)
    assert np.array_equal(np.asarray(ratio), np.ones((2, 3)))
    # the same densities off-policy are not all ones: the test could fail
    off = E.importance_ratio(lp_t, lp_b, lp_b, mask, _behaviour(RELAXED_NET, 2), method)
    assert not np.allclose(np.asarray(off), 1.0)


# -- the behaviour policy -------------------------------------------------------
def _choose(method, episodes_seen, scores=(0.0, 0.0), psi=1.0, m=8, key=0):
    """choose_behaviour with scalar 'networks' current=1, relaxed=2, old=3."""
    return E.choose_behaviour(
        jax.random.key(key),
        method,
        {"w": jnp.float32(1.0)},
        {"w": jnp.float32(2.0)},
        {"w": jnp.float32(3.0)},
        jnp.float32(episodes_seen),
        jnp.asarray(scores, jnp.float32),
        jnp.float32(psi),
        m,
    )


def _check(beh, code, net, uniform):
    assert beh.code.dtype == jnp.int32 and int(beh.code) == code
    assert float(beh.net["w"]) == net
    assert beh.uniform_episodes.dtype == jnp.bool_
    assert np.array_equal(np.asarray(beh.uniform_episodes), np.full(8, uniform))


def test_uniform_relaxation_lasts_exactly_k_episodes():
    method = M.make_method("proposed", relaxed_episodes=16.0)
    _check(_choose(method, 0.0), UNIFORM, 1.0, True)
    _check(_choose(method, 15.0), UNIFORM, 1.0, True)
    _check(_choose(method, 16.0), CURRENT, 1.0, False)  # eta < k, not <=


def test_network_relaxation_samples_the_relaxed_net():
    method = M.make_method("proposed-ref")  # k = 40, RELAX_NETWORK
    _check(_choose(method, 0.0), RELAXED_NET, 2.0, False)
    _check(_choose(method, 40.0), CURRENT, 1.0, False)


def test_mixture_relaxation_draws_each_episode_uniform_with_probability_eps():
    method = M.make_method("proposed", relax_kind=M.RELAX_MIXTURE, relax_mix=0.3)
    beh = E.choose_behaviour(
        jax.random.key(1),
        method,
        {"w": jnp.float32(1.0)},
        {"w": jnp.float32(2.0)},
        {"w": jnp.float32(3.0)},
        jnp.float32(0.0),
        jnp.zeros(2),
        jnp.float32(1.0),
        2000,
    )
    assert int(beh.code) == MIXTURE and float(beh.net["w"]) == 1.0  # pi_theta's episodes
    frac = float(np.asarray(beh.uniform_episodes).mean())
    assert 0.26 < frac < 0.34, frac
    none = M.make_method("proposed", relax_kind=M.RELAX_MIXTURE, relax_mix=0.0)
    _check(_choose(none, 0.0), MIXTURE, 1.0, False)
    # after the burn-in a mixture method samples the current policy only
    _check(_choose(method, 100.0), CURRENT, 1.0, False)


def test_reuse_follows_the_selection_probability_and_psi():
    method = M.make_method("prpg")
    old_best, new_best = (1e4, 0.0), (-1e4, 0.0)  # p_old = 1 or 0
    _check(_choose(method, 0.0, old_best, psi=1.0), REUSED, 3.0, False)
    _check(_choose(method, 0.0, old_best, psi=0.0), CURRENT, 1.0, False)
    _check(_choose(method, 0.0, new_best, psi=1.0), CURRENT, 1.0, False)
    # no reuse without PRPG (reuse_prob 0), whatever the scores and psi
    _check(_choose(M.make_method("pretrained"), 0.0, old_best, psi=1.0), CURRENT, 1.0, False)
    # relaxation wins over reuse while eta < k
    relaxing = M.make_method("prpg", relaxed_episodes=8.0)
    _check(_choose(relaxing, 0.0, old_best, psi=1.0), UNIFORM, 1.0, True)
    _check(_choose(relaxing, 8.0, old_best, psi=1.0), REUSED, 3.0, False)


def test_reuse_frequency_matches_p_old_times_psi():
    method = M.make_method("prpg", reuse_temperature=1.0)
    scores = (np.log(3.0), 0.0)  # p_old = 3 / 4
    cur, rel, old = ({"w": jnp.float32(v)} for v in (1.0, 2.0, 3.0))

    def code(key):
        seen, s, psi = jnp.float32(0.0), jnp.asarray(scores, jnp.float32), jnp.float32(0.5)
        return E.choose_behaviour(key, method, cur, rel, old, seen, s, psi, 8).code

    codes = jax.vmap(code)(jax.random.split(jax.random.key(0), 2000))
    frac = float(np.mean(np.asarray(codes) == REUSED))
    assert 0.34 < frac < 0.41, frac  # 0.75 * 0.5 = 0.375 (s.e. 0.011)


# -- the behaviour's densities and the prefix ratio ------------------------------
LP_T = np.log(np.array([[0.5, 0.25, 0.5], [0.8, 0.4, 0.2]], np.float32))
LP_NET = np.log(np.array([[0.25, 0.5, 0.5], [0.4, 0.4, 0.8]], np.float32))
LOG_U = np.log(np.full((2, 3), 0.125, np.float32))
MASK = np.array([[1.0, 1.0, 1.0], [1.0, 1.0, 0.0]], np.float32)


def test_behaviour_log_ratio_per_episode_behaviour_and_mask():
    beh = E.Behaviour(code=jnp.int32(UNIFORM), net=None, uniform_episodes=jnp.array([True, False]))
    logp_b, prefix = E.behaviour_log_ratio(LP_T, LP_NET, LOG_U, MASK, beh, M.make_method("pr"))
    np.testing.assert_allclose(logp_b[0], LOG_U[0])
    np.testing.assert_allclose(logp_b[1], LP_NET[1])
    # episode 0: 0.5/0.125, 0.25/0.125, 0.5/0.125 -> cumulative 4, 8, 32
    np.testing.assert_allclose(np.exp(prefix[0]), [4.0, 8.0, 32.0], rtol=1e-5)
    # episode 1: 2, 1, then frozen after its end
    np.testing.assert_allclose(np.exp(prefix[1]), [2.0, 2.0, 2.0], rtol=1e-5)


def test_behaviour_log_ratio_of_the_mixture_is_the_episode_level_mixture():
    eps = 0.25
    method = M.make_method("pr", relax_kind=M.RELAX_MIXTURE, relax_mix=eps)
    beh = E.Behaviour(code=jnp.int32(MIXTURE), net=None, uniform_episodes=jnp.array([True, False]))
    _, prefix = E.behaviour_log_ratio(LP_T, LP_T, LOG_U, MASK, beh, method)
    pi = np.cumprod(np.where(np.asarray(MASK) > 0, np.exp(np.asarray(LP_T)), 1.0), axis=1)
    u = np.cumprod(np.where(np.asarray(MASK) > 0, 0.125, 1.0), axis=1)
    np.testing.assert_allclose(np.exp(prefix), pi / (eps * u + (1 - eps) * pi), rtol=1e-5)


def test_importance_ratio_off_policy_is_the_clipped_prefix_ratio():
    beh = E.Behaviour(code=jnp.int32(UNIFORM), net=None, uniform_episodes=jnp.array([True, False]))
    ratio = E.importance_ratio(LP_T, LP_NET, LOG_U, MASK, beh, M.make_method("pr", ratio_clip=10.0))
    np.testing.assert_allclose(ratio, [[4.0, 8.0, 10.0], [2.0, 2.0, 2.0]], rtol=1e-5)


def test_importance_ratio_of_the_mixture_uses_the_mixture_prefix():
    eps = 0.25
    method = M.make_method("pr", relax_kind=M.RELAX_MIXTURE, relax_mix=eps, ratio_clip=10.0)
    beh = E.Behaviour(code=jnp.int32(MIXTURE), net=None, uniform_episodes=jnp.array([True, False]))
    ratio = E.importance_ratio(LP_T, LP_T, LOG_U, MASK, beh, method)
    pi = np.cumprod(np.where(MASK > 0, np.exp(LP_T), 1.0), axis=1)
    u = np.cumprod(np.where(MASK > 0, 0.125, 1.0), axis=1)
    np.testing.assert_allclose(ratio, pi / (eps * u + (1 - eps) * pi), rtol=1e-5)


# -- the reference (public code) ratio ----------------------------------------------
def test_reference_ratio_hand_computed():
    """c_t = c_{t-1} (p_t + 0.1) / (q_t + 0.1), then standardised over the batch and
    shifted to min 0, at every step (the public code)."""
    p = np.array([[0.5, 0.2], [0.3, 0.6], [0.9, 0.1]])
    q = np.full((3, 2), 0.4)
    method = M.make_method("pr-ref", ratio_smooth=0.1)
    r = E.per_decision_ratio(jnp.log(p), jnp.log(q), jnp.ones((3, 2)), method)
    # step 0: c = [1.2, 0.8, 2.0] -> z = [-0.26726, -1.06904, 1.33631] -> + 1.06904
    # step 1: c = [0.80178 * 0.6, 0, 2.40535 * 0.4] -> z = [0, -1.22474, 1.22474] -> + 1.22474
    want = [[0.80178, 1.22474], [0.0, 0.0], [2.40535, 2.44949]]
    np.testing.assert_allclose(r, want, rtol=1e-4, atol=1e-6)


def test_reference_ratio_divides_by_the_behaviour_density():
    """As above with a behaviour density that differs across episodes (a constant one
    would cancel in the standardisation)."""
    p = np.array([[0.5, 0.2], [0.3, 0.6], [0.9, 0.1]])
    q = np.array([[0.4, 0.4], [0.2, 0.5], [0.6, 0.25]])
    method = M.make_method("pr-ref", ratio_smooth=0.1)
    r = E.per_decision_ratio(jnp.log(p), jnp.log(q), jnp.ones((3, 2)), method)
    # step 0: c = [1.2, 1.33333, 1.42857] -> z + 1.28684; step 1: c *= [0.6, 1.16667, 0.57143]
    want = [[0.0, 0.0], [1.42230, 2.28038], [2.43823, 1.91472]]
    np.testing.assert_allclose(r, want, rtol=1e-4, atol=1e-6)


def test_reference_ratio_after_the_end_multiplies_by_one():
    p = jnp.log(jnp.array([[0.5, 0.9], [0.3, 0.1], [0.9, 0.5]]))
    q = jnp.log(jnp.full((3, 2), 0.4))
    mask = jnp.array([[1.0, 0.0], [1.0, 0.0], [1.0, 0.0]])
    r = np.asarray(E.per_decision_ratio(p, q, mask, M.make_method("pr-ref")))
    np.testing.assert_allclose(r[:, 1], r[:, 0], rtol=1e-5)  # a standardised vector is fixed


# -- ESS, weights, transforms ---------------------------------------------------------
def test_effective_sample_size_hand_computed():
    ones = jnp.ones((2, 2))
    assert float(E.effective_sample_size(ones, ones)) == pytest.approx(2.0)
    # step 0: (1 + 0)^2 / 1 = 1; step 1: (2 + 2)^2 / 8 = 2 -> mean 1.5
    ratio = jnp.array([[1.0, 2.0], [0.0, 2.0]])
    assert float(E.effective_sample_size(ratio, ones)) == pytest.approx(1.5)
    # steps where no episode runs do not count; masked ratios do not count
    mask = jnp.array([[1.0, 0.0], [1.0, 0.0]])
    assert float(E.effective_sample_size(jnp.array([[1.0, 9.0], [1.0, 0.0]]), mask)) == 2.0
    # an alive step whose ratios are all 0 counts as ESS 0
    dead = jnp.array([[0.0, 1.0], [0.0, 1.0]])
    assert float(E.effective_sample_size(dead, ones)) == pytest.approx(1.0)
    assert float(E.effective_sample_size(ones, jnp.zeros((2, 2)))) == 0.0


def test_effective_sample_size_after_an_episode_ends_and_at_small_scale():
    # episode 1 ends after step 0: its ratio there does not count; step 1 has one episode
    ratio = jnp.array([[1.0, 1.0], [1.0, 5.0]])
    mask = jnp.array([[1.0, 1.0], [1.0, 0.0]])
    assert float(E.effective_sample_size(ratio, mask)) == pytest.approx(1.5)  # (2 + 1) / 2
    # the ESS does not depend on the ratios' scale
    small = jnp.full((2, 2), 0.1)
    assert float(E.effective_sample_size(small, jnp.ones((2, 2)))) == pytest.approx(2.0)


def test_importance_weights_clip_and_small_means():
    r = jnp.array([0.0, -10.0])
    # raw [10, 0] / 5 = [2, 0] -> clipped to [0.05, 1.5]
    np.testing.assert_allclose(E.importance_weights(r, 0.0, 0.05, 1.5), [1.5, 0.05])
    # a small batch mean is still a mean (the guard only stops a division by 0)
    tiny = jnp.array([0.0, -0.002])
    np.testing.assert_allclose(E.importance_weights(tiny, 0.0, 0.0, 20.0), [2.0, 0.0], rtol=1e-4)
    equal = E.importance_weights(jnp.array([-3.0, -3.0]), 0.0, 0.05, 20.0)
    np.testing.assert_allclose(equal, [0.05, 0.05])


def test_rwr1_with_equal_returns_is_positive_and_finite():
    lam = np.asarray(E.rwr_transform(jnp.full(3, -2.0), jnp.int32(M.WEIGHT_RWR1), 0.5))
    assert np.all(np.isfinite(lam)) and np.all(lam > 0) and np.ptp(lam) == 0


def test_reference_weights_hand_computed_both_directions():
    m = jnp.array([-1.0, -5.0, -3.0])
    z = np.sqrt(1.5)  # zscore of [0, 4, 2] is [-1, 1, 0] * sqrt(3/2)
    np.testing.assert_allclose(E.reference_weights(m, 1.0), [0.0, 2 * z, z], rtol=1e-5)
    np.testing.assert_allclose(E.reference_weights(m, 0.0), [2 * z, 0.0, z], rtol=1e-5)


# -- the learning signal -------------------------------------------------------------
REWARDS = np.array([[1.0, 1.0, 0.0], [3.0, 0.0, 0.0]], np.float32)
ENDED = np.array([[1.0, 1.0, 0.0], [1.0, 0.0, 0.0]], np.float32)  # nobody runs at t = 2


def _signal(name, ratio=None, **kw):
    method = M.make_method(name, gamma=1.0, **kw)
    ratio = jnp.ones_like(REWARDS) if ratio is None else ratio
    return E.learning_signal(REWARDS, ENDED, ratio, jnp.float32(0.0), jnp.float32(0.5), method)


def test_baseline_averages_the_episodes_still_running():
    # G = [[2, 1, 0], [3, 0, 0]]; b = [2.5, 1 / 1, 0] over the running episodes
    coef, w = _signal("pretrained")
    np.testing.assert_allclose(coef, [[-0.5, 0.0, 0.0], [0.5, 0.0, 0.0]], atol=1e-6)
    np.testing.assert_allclose(w, [1.0, 1.0])


def test_baseline_with_ratios_printed_and_per_decision():
    rewards = jnp.array([[1.0, 2.0], [3.0, 1.0]])
    mask = jnp.ones_like(rewards)
    ratio = jnp.array([[0.5, 2.0], [1.0, 1.0]])
    # G = [[3, 2], [4, 1]], b = [3.5, 1.5]
    printed = M.make_method("pr", gamma=1.0)
    coef, _ = E.learning_signal(rewards, mask, ratio, jnp.float32(0.0), 1.0, printed)
    np.testing.assert_allclose(coef, [[-0.25, 1.0], [0.5, -0.5]], rtol=1e-6)
    pd = M.make_method("pr", gamma=1.0, ratio_kind=M.RATIO_PER_DECISION)
    coef, _ = E.learning_signal(rewards, mask, ratio, jnp.float32(0.0), 1.0, pd)
    # sum_{t'>=t} c_t' r_t' - c_t b_t: [[4.5 - 1.75, 4 - 3], [4 - 3.5, 1 - 1.5]]
    np.testing.assert_allclose(coef, [[2.75, 1.0], [0.5, -0.5]], rtol=1e-6)


def test_reference_iw_weights_the_time_mean_reward_to_go():
    # time means of G over each episode's own steps: [1.5, 3] -> inverted [1.5, 0] -> [2, 0]
    coef, w = _signal("iw-ref")  # gamma from the call (1), no baseline
    np.testing.assert_allclose(w, [2.0, 0.0], atol=1e-5)
    np.testing.assert_allclose(coef, [[4.0, 2.0, 0.0], [0.0, 0.0, 0.0]], atol=1e-5)
    _, w = _signal("iw-ref", iw_invert=0.0)
    np.testing.assert_allclose(w, [0.0, 2.0], atol=1e-5)


def test_iw_multiplies_the_advantage():
    coef, w = _signal("iw", u0=1.0, baseline=0.0)
    # returns [2, 3], u = 0 (the call's): raw [0, 1] / 0.5 = [0, 2] -> clip [0.05, 20]
    np.testing.assert_allclose(w, [0.05, 2.0], rtol=1e-6)
    np.testing.assert_allclose(coef, [[0.1, 0.05, 0.0], [6.0, 0.0, 0.0]], rtol=1e-6)


def test_iw_weights_are_clipped_at_w_hi_in_the_signal():
    coef, w = _signal("iw", baseline=0.0, w_hi=1.5)
    np.testing.assert_allclose(w, [0.05, 1.5], rtol=1e-6)
    np.testing.assert_allclose(coef, [[0.1, 0.05, 0.0], [4.5, 0.0, 0.0]], rtol=1e-6)


def test_reference_iw_time_means_are_per_episode():
    """Three episodes (two values z-score to [-1, 1] whatever they are): G = [[2, 1],
    [3, -], [2, 2]], time means over each episode's own steps [1.5, 3, 2]."""
    rewards = jnp.array([[1.0, 1.0], [3.0, 0.0], [0.0, 2.0]])
    mask = jnp.array([[1.0, 1.0], [1.0, 0.0], [1.0, 1.0]])
    method = M.make_method("iw-ref", gamma=1.0)
    _, w = E.learning_signal(rewards, mask, jnp.ones_like(mask), 0.0, 1.0, method)
    # max - m = [1.5, 0, 1]: z-scored and shifted to min 0
    np.testing.assert_allclose(w, [2.40535, 0.0, 1.60357], rtol=1e-4, atol=1e-6)


@pytest.mark.parametrize("name", ["rwr1", "rwr2", "rwr3"])
def test_rwr_signal_is_the_return_transform_on_every_valid_step(name):
    coef, w = _signal(name, ratio=jnp.full_like(REWARDS, 7.0))  # no ratio in RWR
    returns = jnp.array([2.0, 3.0])
    kind = {"rwr1": M.WEIGHT_RWR1, "rwr2": M.WEIGHT_RWR2, "rwr3": M.WEIGHT_RWR3}[name]
    lam = np.asarray(E.rwr_transform(returns, jnp.int32(kind), jnp.float32(0.5)))
    want = {"rwr1": 2.0 * np.exp(2.0 * (np.array([2.0, 3.0]) - 3.0)), "rwr2": [1.0, 1.5]}
    np.testing.assert_allclose(lam, want.get(name, [0.0, 1.0]), rtol=1e-4)
    np.testing.assert_allclose(w, lam, rtol=1e-6)
    np.testing.assert_allclose(coef, lam[:, None] * np.asarray(ENDED), rtol=1e-6)


def test_loss_normaliser_batch_and_per_episode():
    mask = jnp.array([[1.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    total = E.loss_normaliser(mask, M.make_method("iw"))
    assert total.shape == (3, 3)
    np.testing.assert_allclose(total, 3.0)
    per = E.loss_normaliser(mask, M.make_method("iw-ref"))
    # m * max(episode length, 1)
    np.testing.assert_allclose(per, np.repeat([[6.0], [3.0], [3.0]], 3, axis=1))
    np.testing.assert_allclose(E.loss_normaliser(jnp.zeros((2, 2)), M.make_method("iw")), 1.0)
    # m episodes x T steps with m != T (a square mask hides a swapped axis)
    per = E.loss_normaliser(mask[:2], M.make_method("iw-ref"))
    np.testing.assert_allclose(per, np.repeat([[4.0], [2.0]], 3, axis=1))
