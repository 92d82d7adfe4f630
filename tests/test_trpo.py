"""Tests for irljax.trpo (TRPO step: CG, Fisher-vector products, line search)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from jax.flatten_util import ravel_pytree

from irljax.trpo import (
    TRPOConfig,
    TRPOInfo,
    conjugate_gradient,
    fisher_vector_product,
    gauss_newton_fvp,
    trpo_step,
)

# --------------------------------------------------------------------------
# A small Gaussian-policy problem: mean = obs @ w + b, state-independent log_std.
# --------------------------------------------------------------------------


def _init_params(key, obs_dim, act_dim):
    kw, kb = jax.random.split(key)
    return {
        "w": 0.3 * jax.random.normal(kw, (obs_dim, act_dim)),
        "b": 0.1 * jax.random.normal(kb, (act_dim,)),
        "log_std": jnp.full((act_dim,), -0.5),
    }


def _dist(params, obs):
    """(mean (N, A), log_std (N, A)) of the diagonal Gaussian policy."""
    mean = obs @ params["w"] + params["b"]
    log_std = jnp.broadcast_to(params["log_std"], mean.shape)
    return mean, log_std


def _logp(params, obs, act):
    mean, log_std = _dist(params, obs)
    z = (act - mean) * jnp.exp(-log_std)
    return jnp.sum(-0.5 * z**2 - log_std - 0.5 * jnp.log(2 * jnp.pi), axis=-1)


def _gauss_kl(mu0, ls0, mu1, ls1):
    """Closed-form KL(N(mu0, s0^2) || N(mu1, s1^2)), summed over the last axis."""
    var0, var1 = jnp.exp(2 * ls0), jnp.exp(2 * ls1)
    return jnp.sum(ls1 - ls0 + (var0 + (mu0 - mu1) ** 2) / (2 * var1) - 0.5, axis=-1)


def make_problem(key, n=64, obs_dim=3, act_dim=2, adv_scale=1.0):
    """Returns (params_old, surrogate_fn, kl_fn) over fixed states/actions/advantages."""
    kp, ko, ka, kadv = jax.random.split(key, 4)
    params = _init_params(kp, obs_dim, act_dim)
    obs = jax.random.normal(ko, (n, obs_dim))
    mu_old, ls_old = _dist(params, obs)
    act = mu_old + jnp.exp(ls_old) * jax.random.normal(ka, mu_old.shape)
    adv = adv_scale * jax.random.normal(kadv, (n,))
    logp_old = _logp(params, obs, act)

    def surrogate_fn(p):
        return jnp.mean(jnp.exp(_logp(p, obs, act) - logp_old) * adv)

    def kl_fn(p):
        mu, ls = _dist(p, obs)
        return jnp.mean(_gauss_kl(mu_old, ls_old, mu, ls))

    return params, surrogate_fn, kl_fn


def _all_finite(tree) -> bool:
    """All inexact leaves finite (int/bool leaves and float0 tangents are skipped)."""
    leaves = jax.tree_util.tree_leaves(tree)
    return all(
        bool(jnp.all(jnp.isfinite(x)))
        for x in leaves
        if jnp.issubdtype(np.asarray(x).dtype, jnp.inexact)
    )


# --------------------------------------------------------------------------
# (1) conjugate gradient
# --------------------------------------------------------------------------


def test_cg_solves_spd_system():
    key = jax.random.PRNGKey(0)
    km, kb = jax.random.split(key)
    n = 6
    m = jax.random.normal(km, (n, n))
    a = m @ m.T + 0.5 * jnp.eye(n)
    b = jax.random.normal(kb, (n,))
    x = jax.jit(lambda b: conjugate_gradient(lambda v: a @ v, b, iters=25))(b)
    np.testing.assert_allclose(a @ x, b, atol=1e-4)
    np.testing.assert_allclose(x, jnp.linalg.solve(a, b), rtol=1e-3, atol=1e-4)


def test_cg_zero_rhs_is_zero_and_finite():
    a = jnp.diag(jnp.arange(1.0, 5.0))
    x = conjugate_gradient(lambda v: a @ v, jnp.zeros(4), iters=10)
    assert _all_finite(x)
    np.testing.assert_array_equal(x, jnp.zeros(4))


def test_cg_vmaps_over_rhs():
    a = jnp.diag(jnp.array([1.0, 2.0, 4.0]))
    bs = jnp.array([[1.0, 2.0, 4.0], [0.0, 0.0, 0.0]])
    xs = jax.vmap(lambda b: conjugate_gradient(lambda v: a @ v, b, iters=5))(bs)
    np.testing.assert_allclose(xs, [[1.0, 1.0, 1.0], [0.0, 0.0, 0.0]], atol=1e-6)


# --------------------------------------------------------------------------
# (5) Fisher-vector product == explicit Hessian of kl_fn
# --------------------------------------------------------------------------


def test_fvp_matches_explicit_hessian():
    params, _, kl_fn = make_problem(jax.random.PRNGKey(1), n=16, obs_dim=2, act_dim=2)
    flat, unravel = ravel_pytree(params)
    hess = jax.hessian(lambda f: kl_fn(unravel(f)))(flat)  # (n, n)
    damping = 0.1
    fvp = jax.jit(fisher_vector_product(kl_fn, params, damping))
    eye = jnp.eye(flat.size)
    fvp_mat = jax.vmap(fvp)(eye)  # row i = (H + d I) e_i, symmetric
    np.testing.assert_allclose(fvp_mat, hess + damping * eye, rtol=1e-4, atol=1e-5)
    v = jax.random.normal(jax.random.PRNGKey(2), flat.shape)
    np.testing.assert_allclose(fvp(v), hess @ v + damping * v, rtol=1e-4, atol=1e-5)
    # The KL Hessian at the old params is the Fisher: symmetric PSD.
    np.testing.assert_allclose(hess, hess.T, atol=1e-5)
    assert float(jnp.linalg.eigvalsh(hess).min()) > -1e-5


# --------------------------------------------------------------------------
# (5b) Gauss-Newton product == forward-over-reverse KL Hessian product
# --------------------------------------------------------------------------


def make_masked_mlp_problem(key, m=4, horizon=6, obs_dim=3, act_dim=2):
    """The learners' shape of problem: the library's tanh-mean MLP policy on an
    ``[m, T]`` batch whose mask ends some episodes early; the KL is the masked mean.
    Returns (params, surrogate_fn, kl_fn, outputs_fn, weights)."""
    from irljax.policy import GaussianMLP, distribution, gaussian_kl, gaussian_logp, init_params

    net = GaussianMLP(act_dim, (8, 8))
    kp, ko, ka, kc = jax.random.split(key, 4)
    params = init_params(net, kp, obs_dim, 1.0, 0.0)
    # a different log std per dimension, so M's 1/sigma^2 is not 1
    log_std = jnp.linspace(-0.7, 0.4, act_dim)
    params = {"params": {**params["params"], "log_std": log_std}}
    obs = jax.random.normal(ko, (m, horizon, obs_dim))
    act = jax.random.normal(ka, (m, horizon, act_dim))
    coef = jax.random.normal(kc, (m, horizon))
    lengths = jnp.array([horizon, 2, horizon - 1, 1])[:m]
    mask = (jnp.arange(horizon)[None, :] < lengths[:, None]).astype(jnp.float32)
    coef = coef * mask

    def outputs_fn(p):
        return distribution(net, p, obs, 1.0)

    mean0, log_std0 = outputs_fn(params)
    logp0 = gaussian_logp(mean0, log_std0, act)

    def surrogate_fn(p):
        mean, log_std = outputs_fn(p)
        return jnp.sum(jnp.exp(gaussian_logp(mean, log_std, act) - logp0) * coef)

    def kl_fn(p):
        mean, log_std = outputs_fn(p)
        kls = gaussian_kl(mean0, log_std0, mean, log_std) * mask
        return kls.sum() / jnp.maximum(mask.sum(), 1.0)

    weights = mask / jnp.maximum(mask.sum(), 1.0)
    return params, surrogate_fn, kl_fn, outputs_fn, weights


def test_gauss_newton_fvp_matches_kl_hessian_product():
    params, _, kl_fn, outputs_fn, weights = make_masked_mlp_problem(jax.random.PRNGKey(11))
    flat, _ = ravel_pytree(params)
    damping = 0.01
    fvp = jax.jit(fisher_vector_product(kl_fn, params, damping))
    gn = jax.jit(gauss_newton_fvp(outputs_fn, weights, params, damping))
    for i in range(3):
        v = jax.random.normal(jax.random.PRNGKey(20 + i), flat.shape)
        a, b = np.asarray(fvp(v)), np.asarray(gn(v))
        assert np.abs(b - a).max() <= 1e-5 * np.abs(a).max()
    # without damping too (the KL's curvature alone), and masked-out steps don't count
    v = jax.random.normal(jax.random.PRNGKey(30), flat.shape)
    a = np.asarray(fisher_vector_product(kl_fn, params)(v))
    b = np.asarray(gauss_newton_fvp(outputs_fn, weights, params)(v))
    assert np.abs(b - a).max() <= 1e-5 * np.abs(a).max()
    c = np.asarray(gauss_newton_fvp(outputs_fn, jnp.ones_like(weights), params)(v))
    assert np.abs(c - a).max() > 1e-2 * np.abs(a).max()


def test_step_with_gauss_newton_fvp_matches_step_without():
    params, surrogate_fn, kl_fn, outputs_fn, weights = make_masked_mlp_problem(
        jax.random.PRNGKey(12)
    )
    cfg = TRPOConfig(max_kl=1e-2, damping=1e-2)
    old, info_old = jax.jit(lambda p: trpo_step(p, surrogate_fn, kl_fn, cfg))(params)
    gn_step = jax.jit(lambda p: trpo_step(p, surrogate_fn, kl_fn, cfg, outputs_fn, weights))
    new, info_new = gn_step(params)
    assert bool(info_old.accepted) and bool(info_new.accepted)
    assert int(info_old.num_backtracks) == int(info_new.num_backtracks)
    # the same step up to float32 rounding, which 10 CG iterations amplify (~1e-4 here)
    flat0 = ravel_pytree(params)[0]
    step_old, step_new = ravel_pytree(old)[0] - flat0, ravel_pytree(new)[0] - flat0
    assert float(jnp.linalg.norm(step_new - step_old)) <= 1e-3 * float(jnp.linalg.norm(step_old))
    for a, b in zip(info_new, info_old, strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-3, atol=1e-7)


def test_learner_uses_gauss_newton_outputs_and_falls_back_without():
    from irljax.learners import Objective, trpo_learner

    params, surrogate_fn, kl_fn, outputs_fn, weights = make_masked_mlp_problem(
        jax.random.PRNGKey(13)
    )

    class Method:
        max_kl = 1e-2
        cg_damping = 1e-2

    learner = trpo_learner()
    state = learner.init(params)

    def step(objective):
        return jax.jit(lambda p: learner.step(p, state, objective, Method)[0])(params)

    gn = step(Objective(surrogate_fn, kl_fn, outputs_fn, weights))
    fo = step(Objective(surrogate_fn, kl_fn))
    flat0 = ravel_pytree(params)[0]
    step_gn, step_fo = ravel_pytree(gn)[0] - flat0, ravel_pytree(fo)[0] - flat0
    assert float(jnp.linalg.norm(step_fo)) > 1e-3
    assert float(jnp.linalg.norm(step_gn - step_fo)) <= 1e-3 * float(jnp.linalg.norm(step_fo))


# --------------------------------------------------------------------------
# (2) a TRPO step respects the trust region and improves the surrogate
# --------------------------------------------------------------------------


def test_step_respects_kl_and_improves_surrogate():
    params, surrogate_fn, kl_fn = make_problem(jax.random.PRNGKey(3))
    cfg = TRPOConfig(max_kl=1e-2)
    new, info = jax.jit(lambda p: trpo_step(p, surrogate_fn, kl_fn, cfg))(params)
    assert isinstance(info, TRPOInfo)
    assert bool(info.accepted)
    assert jax.tree_util.tree_structure(new) == jax.tree_util.tree_structure(params)
    kl_new = float(kl_fn(new))
    assert kl_new <= 1e-2 + 1e-6
    np.testing.assert_allclose(float(info.kl), kl_new, rtol=1e-4, atol=1e-7)
    improvement = float(surrogate_fn(new) - surrogate_fn(params))
    assert improvement > 0
    np.testing.assert_allclose(float(info.improvement), improvement, rtol=1e-3, atol=1e-7)
    assert 0.0 < float(info.step_fraction) <= 1.0
    assert float(info.expected_improvement) > 0
    # The quadratic model puts the full step on the boundary: a real step is taken.
    assert kl_new > 1e-4
    assert _all_finite(info)


def test_step_matches_closed_form_on_quadratic():
    """Linear surrogate + quadratic KL: one accepted full step beta * F^{-1} g."""
    g = jnp.array([1.0, -2.0, 0.5])
    f = jnp.diag(jnp.array([2.0, 1.0, 4.0]))
    params = {"x": jnp.zeros(3)}
    cfg = TRPOConfig(max_kl=0.05, damping=0.0, cg_iters=10)
    new, info = trpo_step(
        params, lambda p: jnp.dot(g, p["x"]), lambda p: 0.5 * p["x"] @ f @ p["x"], cfg
    )
    s = jnp.linalg.solve(f, g)
    expected = jnp.sqrt(2 * 0.05 / (s @ f @ s)) * s
    np.testing.assert_allclose(new["x"], expected, rtol=1e-5)
    np.testing.assert_allclose(float(info.kl), 0.05, rtol=1e-4)
    assert float(info.step_fraction) == 1.0
    assert int(info.num_backtracks) == 0


def test_rejected_line_search_keeps_old_params():
    """A KL that is quadratic at 0 but explodes away from it: every candidate rejected."""
    params = {"x": jnp.zeros(2)}

    def kl_fn(p):
        x = p["x"]
        return 0.5 * x @ x + 1e6 * (x @ x) ** 2

    cfg = TRPOConfig(max_kl=1e-2, ls_steps=2)
    new, info = jax.jit(lambda p: trpo_step(p, lambda q: jnp.sum(q["x"]), kl_fn, cfg))(params)
    assert not bool(info.accepted)
    np.testing.assert_array_equal(new["x"], params["x"])
    assert float(info.step_fraction) == 0.0
    assert float(info.improvement) == 0.0
    assert int(info.num_backtracks) == 2
    assert _all_finite(info)


# --------------------------------------------------------------------------
# (3) zero advantage: no change, no NaN
# --------------------------------------------------------------------------


def test_zero_advantage_no_change_no_nan():
    params, surrogate_fn, kl_fn = make_problem(jax.random.PRNGKey(4), adv_scale=0.0)
    new, info = jax.jit(lambda p: trpo_step(p, surrogate_fn, kl_fn))(params)
    assert _all_finite(new)
    assert _all_finite(info)
    for a, b in zip(jax.tree_util.tree_leaves(new), jax.tree_util.tree_leaves(params), strict=True):
        np.testing.assert_array_equal(a, b)
    assert not bool(info.accepted)
    assert float(info.grad_norm) == 0.0
    assert float(info.full_step_norm) == 0.0
    assert float(info.improvement) == 0.0
    assert abs(float(info.kl)) < 1e-7


def test_zero_gradient_forward_derivatives_are_finite():
    """Forward-mode derivatives through the step (w.r.t. max_kl) at a zero gradient."""
    params, surrogate_fn, kl_fn = make_problem(jax.random.PRNGKey(5), adv_scale=0.0)

    def f(mk):
        return trpo_step(params, surrogate_fn, kl_fn, TRPOConfig(max_kl=mk))

    out, tangent = jax.jvp(f, (jnp.float32(1e-2),), (jnp.float32(1.0),))
    assert _all_finite(out)
    assert _all_finite(tangent)


# --------------------------------------------------------------------------
# (4) jit + vmap over max_kl (traced hyperparameter)
# --------------------------------------------------------------------------


def test_jit_vmap_over_max_kl():
    params, surrogate_fn, kl_fn = make_problem(jax.random.PRNGKey(6))
    max_kls = jnp.array([1e-3, 1e-2])

    @jax.jit
    def sweep(mks):
        return jax.vmap(lambda mk: trpo_step(params, surrogate_fn, kl_fn, TRPOConfig(max_kl=mk)))(
            mks
        )

    new, info = sweep(max_kls)
    assert info.kl.shape == (2,)
    assert new["w"].shape == (2,) + params["w"].shape
    assert bool(jnp.all(info.accepted))
    assert bool(jnp.all(info.kl <= max_kls + 1e-6))
    assert float(info.kl[0]) < float(info.kl[1])
    assert bool(jnp.all(info.improvement > 0))
    # Each lane equals the unbatched step with the same max_kl.
    for i in range(2):
        ref_new, ref_info = trpo_step(params, surrogate_fn, kl_fn, TRPOConfig(max_kl=max_kls[i]))
        np.testing.assert_allclose(info.kl[i], ref_info.kl, rtol=1e-4, atol=1e-7)
        np.testing.assert_allclose(new["w"][i], ref_new["w"], rtol=1e-4, atol=1e-6)


def test_vmap_over_config_pytree_and_problems():
    """The config is a pytree (static ints in its structure) and the step vmaps over data."""
    keys = jax.random.split(jax.random.PRNGKey(7), 3)
    cfg = TRPOConfig(max_kl=jnp.array([1e-3, 5e-3, 1e-2]), damping=jnp.array([1e-2, 1e-1, 1e-3]))

    def one(key, c):
        params, surrogate_fn, kl_fn = make_problem(key)
        return trpo_step(params, surrogate_fn, kl_fn, c)[1]

    # Unbatched float fields are marked None in the in_axes prefix.
    cfg_axes = TRPOConfig(max_kl=0, damping=0, backtrack_ratio=None, accept_ratio=None)
    info = jax.jit(jax.vmap(one, in_axes=(0, cfg_axes)))(keys, cfg)
    assert info.kl.shape == (3,)
    assert bool(jnp.all(info.kl <= cfg.max_kl + 1e-6))
    assert _all_finite(info)
