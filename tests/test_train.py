"""The shared training loop: learning, every method on every navigation type,
determinism, vmap equivalence and no-retrace."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import envs
from irljax import TrainConfig, make_adapt, make_method, make_pretrain, stack_methods
from irljax.methods import METHODS
from irljax.train import init_policy


def test_reinforce_learns_navigation_type1():
    """REINFORCE from scratch: the mean return of iterations 40-49 beats 0-4 by >= 10."""
    cfg = TrainConfig(env="nav-I", iterations=50, batch_episodes=20)
    env = envs.make("nav-I")
    p = env.default_params().replace(goal=jnp.array([0.3, -0.35]))
    _, met = jax.jit(make_pretrain(cfg))(jax.random.key(0), p, make_method("scratch"))
    r = np.asarray(met.avg_return)
    assert r[-10:].mean() - r[:5].mean() >= 10.0, r
    assert bool(met.finite.all())


@pytest.mark.parametrize("env_name", ["nav-I", "nav-II", "nav-III"])
def test_every_method_runs_through_one_program(env_name):
    cfg = TrainConfig(env=env_name, iterations=8, batch_episodes=4, horizon=30)
    env = envs.make(env_name)
    params = env.sample_params(jax.random.key(1))
    theta = init_policy(cfg, jax.random.key(2))
    names = [m for m in METHODS if m != "scratch"]
    relaxed = ("proposed", "pr", "pr+iw")
    meths = stack_methods(
        [make_method(n, relaxed_episodes=8.0) if n in relaxed else make_method(n) for n in names]
    )
    adapt = jax.jit(jax.vmap(make_adapt(cfg), in_axes=(None, None, None, 0)))
    _, met = adapt(jax.random.key(3), params, theta, meths)
    assert met.avg_return.shape == (len(names), 8)
    assert bool(met.finite.all())
    beh = np.asarray(met.behaviour)
    i = names.index("proposed")
    # k = 8 episodes with m = 4: the first two iterations are relaxed to Uniform(A)
    assert list(beh[i, :3]) == [1, 1, 0]
    assert list(beh[names.index("proposed-ref"), :1]) == [2]  # fresh relaxed network
    assert np.all(beh[names.index("pretrained")] == 0)
    # methods are different programs only in numbers: their curves differ
    assert len({tuple(np.round(np.asarray(r), 4)) for r in met.avg_return}) > len(names) // 2


def test_prpg_reuse_and_psi_decay():
    cfg = TrainConfig(env="nav-I", iterations=30, batch_episodes=4, horizon=20)
    env = envs.make("nav-I")
    p = env.default_params()
    theta = init_policy(cfg, jax.random.key(0))
    adapt = jax.jit(make_adapt(cfg))
    _, met = adapt(jax.random.key(1), p, theta, make_method("prpg", reuse_decay=0.0))
    beh = np.asarray(met.behaviour)
    assert np.all(beh[1:] != 3)  # psi = 0 after the first iteration: never reuse again
    _, met = adapt(jax.random.key(1), p, theta, make_method("prpg", reuse_decay=1.0))
    beh = np.asarray(met.behaviour)
    assert 0 < np.sum(beh == 3) < 30  # psi stays 1; the old policy is picked with p in (0, 1)


def _small():
    cfg = TrainConfig(env="nav-III", iterations=5, batch_episodes=4, horizon=20)
    env = envs.make("nav-III")
    return cfg, env, init_policy(cfg, jax.random.key(0))


def test_determinism_and_vmap_equals_loop():
    cfg, env, theta = _small()
    params = env.sample_params(jax.random.key(5))
    adapt = jax.jit(make_adapt(cfg))
    m = make_method("proposed", relaxed_episodes=4.0)
    a = adapt(jax.random.key(7), params, theta, m)
    b = adapt(jax.random.key(7), params, theta, m)
    for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b), strict=True):
        np.testing.assert_array_equal(x, y)
    keys = jax.random.split(jax.random.key(9), 3)
    batched = jax.jit(jax.vmap(make_adapt(cfg), in_axes=(0, None, None, None)))(
        keys, params, theta, m
    )
    for i in range(3):
        single = adapt(keys[i], params, theta, m)
        np.testing.assert_allclose(
            batched[1].avg_return[i], single[1].avg_return, rtol=1e-5, atol=1e-5
        )


def test_rollout_unroll_gives_the_same_numbers():
    """``TrainConfig.unroll`` (the rollout scan's unroll, a GPU knob) changes the
    program, not the results beyond float rounding (XLA fuses unrolled steps its own way:
    the sweep's returns move in the 7th digit): the relaxed method's curves and final
    policy are the same unrolled by 1 and by 4 (not a divisor of the horizon: a
    remainder step), and the unrolled program is a different one (it compiles anew)."""
    base = TrainConfig(env="nav-II", iterations=3, batch_episodes=4, horizon=6)
    env = envs.make("nav-II")
    params = env.sample_params(jax.random.key(4))
    theta = init_policy(base, jax.random.key(2))
    meth = make_method("proposed", relaxed_episodes=2.0)
    out, texts = {}, {}
    for u in (1, 4):
        adapt = jax.jit(make_adapt(base.replace(unroll=u)))
        texts[u] = adapt.lower(jax.random.key(3), params, theta, meth).as_text()
        out[u] = adapt(jax.random.key(3), params, theta, meth)
    assert texts[1] != texts[4]
    for x, y in zip(jax.tree.leaves(out[1]), jax.tree.leaves(out[4]), strict=True):
        np.testing.assert_allclose(np.asarray(x), np.asarray(y), rtol=1e-5, atol=1e-5)
    with pytest.raises(ValueError, match="unroll"):
        base.replace(unroll=0)


def test_rollout_records_the_behaviour_density_of_each_action():
    """``Batch.logp_net`` (what the ratio's behaviour density now comes from) is the
    network's Gaussian log-density of each recorded action at each recorded observation,
    for the episodes the network sampled and for those a uniform draw sampled (eq. 9's
    mixture), after an episode ended too (frozen observation)."""
    from irljax.policy import GaussianMLP, distribution, gaussian_logp
    from irljax.rollout import rollout

    env = envs.make("nav-II")
    # a wide goal around the start: some episodes end within the horizon
    params = env.sample_params(jax.random.key(1)).replace(goal_tolerance=jnp.float32(0.6))
    net = GaussianMLP(action_size=env.action_size)
    theta = init_policy(TrainConfig(env="nav-II"), jax.random.key(2))

    def policy_fn(p, obs):
        return distribution(net, p, obs, 1.0)

    uniform = jnp.array([True, False, True, False])
    batch = rollout(env, policy_fn, jax.random.key(3), params, theta, uniform, 4, 60)
    mean, log_std = policy_fn(theta, batch.obs)
    again = gaussian_logp(mean, log_std, batch.actions)
    assert batch.logp_net.shape == (4, 60)
    np.testing.assert_allclose(batch.logp_net, again, rtol=1e-5, atol=1e-5)
    assert float(batch.mask.min()) == 0.0  # some episode ended within the horizon


def test_rollout_draws_ahead_moves_the_random_numbers_out_of_the_time_loop():
    """``draws_ahead`` (default True): the rollout's time loop holds no random-number
    code, and the episodes are those of the loop that draws inside (False) up to float
    rounding (the same draws; the action's arithmetic fuses differently)."""
    import jax.extend.core as jax_core

    from irljax.policy import GaussianMLP, distribution
    from irljax.rollout import rollout

    env = envs.make("nav-II")
    params = env.sample_params(jax.random.key(1))
    net = GaussianMLP(action_size=env.action_size)
    theta = init_policy(TrainConfig(env="nav-II"), jax.random.key(2))

    def run(ahead):
        def f(key):
            pf = lambda p, o: distribution(net, p, o, 1.0)  # noqa: E731
            return rollout(
                env, pf, key, params, theta, jnp.array([True, False]), 2, 30, 1.0, 1, ahead
            )

        return f

    def random_in_loop(ahead):
        names = set()

        def walk(jaxpr, inside):
            for eqn in jaxpr.eqns:
                if inside:
                    names.add(eqn.primitive.name)
                for sub in jax_core.jaxprs_in_params(eqn.params):
                    walk(sub, inside or eqn.primitive.name == "scan")

        walk(jax.make_jaxpr(run(ahead))(jax.random.key(3)).jaxpr, False)
        return {n for n in names if "random" in n or "threefry" in n}

    assert random_in_loop(True) == set()
    assert random_in_loop(False)  # the check sees them where they are
    a, b = (jax.jit(run(x))(jax.random.key(3)) for x in (True, False))
    np.testing.assert_array_equal(a.mask, b.mask)
    for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b), strict=True):
        np.testing.assert_allclose(np.asarray(x), np.asarray(y), rtol=1e-5, atol=1e-5)
    with pytest.raises(ValueError, match="draws_ahead"):
        TrainConfig(draws_ahead="yes")


def test_rollout_logp_gives_the_same_numbers_with_fewer_matmuls():
    """``TrainConfig.rollout_logp`` (default True) takes the importance ratio's
    behaviour density from the rollout instead of a second forward pass over the batch:
    the adaptation program has fewer matmuls, and the relaxed and the reusing methods
    (whose behaviour is not the current policy) give the same curves and policies up to
    float rounding."""
    base = TrainConfig(env="nav-I", iterations=3, batch_episodes=4, horizon=8)
    assert base.rollout_logp is True
    env = envs.make("nav-I")
    params = env.sample_params(jax.random.key(4))
    theta = init_policy(base, jax.random.key(2))
    meths = stack_methods([make_method("proposed", relaxed_episodes=6.0), make_method("prpg")])
    out, dots = {}, {}
    for flag in (True, False):
        one = make_adapt(base.replace(rollout_logp=flag))
        adapt = jax.jit(jax.vmap(one, in_axes=(None, None, None, 0)))
        text = adapt.lower(jax.random.key(3), params, theta, meths).as_text()
        dots[flag] = text.count("stablehlo.dot_general")
        out[flag] = adapt(jax.random.key(3), params, theta, meths)
    assert dots[True] < dots[False]
    for x, y in zip(jax.tree.leaves(out[True]), jax.tree.leaves(out[False]), strict=True):
        np.testing.assert_allclose(np.asarray(x), np.asarray(y), rtol=1e-4, atol=1e-5)
    with pytest.raises(ValueError, match="rollout_logp"):
        base.replace(rollout_logp=1)


def test_new_hyperparameters_and_env_params_do_not_retrace():
    cfg, env, theta = _small()
    traces = []
    adapt_fn = make_adapt(cfg)

    @jax.jit
    def run(key, p, m):
        traces.append(1)
        return adapt_fn(key, p, theta, m)[1].avg_return

    r1 = run(jax.random.key(0), env.sample_params(jax.random.key(1)), make_method("proposed"))
    r2 = run(
        jax.random.key(0),
        env.sample_params(jax.random.key(2)),
        make_method("rwr1", lr=0.05, u0=3.0),
    )
    r3 = run(jax.random.key(0), env.sample_params(jax.random.key(2)), make_method("prpg"))
    assert len(traces) == 1
    assert not np.allclose(r1, r2) and not np.allclose(r2, r3)


def test_config_errors_are_clear():
    with pytest.raises(ValueError, match="valid environments"):
        TrainConfig(env="nav-X")
    with pytest.raises(ValueError, match="batch_episodes"):
        TrainConfig(batch_episodes=0)
    with pytest.raises(ValueError, match="unknown learner"):
        TrainConfig(learner="ppo")
    with pytest.raises(ValueError, match="unknown config key"):
        TrainConfig().replace(learning_rate=1.0)
