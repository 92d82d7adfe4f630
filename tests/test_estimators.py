"""Off-policy gradient estimators against an on-policy Monte Carlo gradient (issue 9).

Navigation Type I with H = 3: the reward -|pos - goal| depends on the state, so rewards
after step t depend on the actions after t. The target policy pi pushes towards the goal;
the behaviour b (a Gaussian network, which covers pi's support) pushes away with a wider
std. Through the library's own code path (rollout, importance_ratio, learning_signal) we
compare the mean per-episode gradient (w.r.t. the mean head's bias, 2 numbers) with the
on-policy REINFORCE gradient:

* the per-decision estimator (each reward weighted by its own cumulative ratio) agrees
  within 4 standard errors;
* eq. 11 as printed (the whole reward-to-go from t weighted by the ratio up to t) does
  not: its bias is many standard errors (so nobody "fixes" the paper profile silently).
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import envs
from irljax import methods as M
from irljax.policy import GaussianMLP, distribution, gaussian_logp, init_params
from irljax.rollout import RELAXED_NET, log_uniform_steps, rollout

H = 3
N = 120_000


def _setup():
    env = envs.make("nav-I")
    params = env.default_params().replace(goal=jnp.array([0.25, 0.1]))
    net = GaussianMLP(env.action_size, (16, 16))
    base = init_params(net, jax.random.key(0), env.obs_size, 0.0, 0.0)

    def with_head(p, bias, log_std):
        p = jax.tree.map(lambda x: x, p)
        inner = dict(p["params"])
        inner["Dense_2"] = dict(inner["Dense_2"], bias=jnp.asarray(bias, jnp.float32))
        inner["log_std"] = jnp.full((2,), log_std, jnp.float32)
        return {"params": inner}

    target = with_head(base, [1.0, 0.5], np.log(0.5))
    behaviour = with_head(base, [0.0, -0.5], np.log(0.9))
    return env, params, net, target, behaviour


def _per_episode_grads(env, params, net, target, batch, coef):
    """g_i = d/d(bias of the mean head) sum_t coef_it log pi(a_it | s_it): [N, 2]."""

    def one(obs, act, c):
        def f(bias):
            p = {"params": dict(target["params"])}
            p["params"]["Dense_2"] = dict(p["params"]["Dense_2"], bias=bias)
            mean, log_std = distribution(net, p, obs, 0.0)
            return jnp.sum(c * gaussian_logp(mean, log_std, act))

        return jax.grad(f)(target["params"]["Dense_2"]["bias"])

    return jax.vmap(one)(batch.obs, batch.actions, coef)


def _estimate(kind, n, key):
    env, params, net, target, behaviour = _setup()
    method = M.make_method(
        "pr",
        ratio_kind=M.RATIO_PER_DECISION if kind is None else kind,
        ratio_clip=float("inf"),
        baseline=0.0,
        gamma=1.0,
    )

    def pf(p, obs):
        return distribution(net, p, obs, 0.0)

    on_policy = kind is None
    beh_net = target if on_policy else behaviour
    batch = rollout(env, pf, key, params, beh_net, False, n, H, 1.0)
    logp_t = gaussian_logp(*pf(target, batch.obs), batch.actions)
    logp_b = gaussian_logp(*pf(beh_net, batch.obs), batch.actions)
    code = 0 if on_policy else RELAXED_NET
    beh = M.Behaviour(code=jnp.int32(code), net=beh_net, uniform_episodes=jnp.zeros(n, bool))
    log_u = log_uniform_steps(env, batch.actions, 1.0)
    ratio = M.importance_ratio(logp_t, logp_b, log_u, batch.mask, beh, method)
    coef, _ = M.learning_signal(batch.rewards, batch.mask, ratio, 0.0, 1.0, method)
    g = np.asarray(_per_episode_grads(env, params, net, target, batch, coef))
    return g.mean(0), g.std(0) / np.sqrt(n)


@pytest.fixture(scope="module")
def truth():
    return _estimate(None, 2 * N, jax.random.key(1))


def test_per_decision_estimator_is_unbiased(truth):
    mu, se = truth
    est, est_se = _estimate(M.RATIO_PER_DECISION, N, jax.random.key(2))
    z = (est - mu) / np.sqrt(se**2 + est_se**2)
    assert np.all(np.abs(z) < 4), (est, mu, z)
    # the test has power: the gradient is well away from zero
    assert np.max(np.abs(mu) / se) > 20


def test_printed_eq11_is_biased(truth):
    """Eq. 11 as printed (the paper profile) is measurably biased here."""
    mu, se = truth
    est, est_se = _estimate(M.RATIO_TRUNCATED, N, jax.random.key(2))
    z = (est - mu) / np.sqrt(se**2 + est_se**2)
    assert np.max(np.abs(z)) > 6, (est, mu, z)
