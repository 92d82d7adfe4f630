"""Sequences of changes (irljax.sequence): length 1 equals the single-change loop bit for
bit; every method runs a 3-change sequence in one vmapped program; the continual-
learning measures are consistent."""

import jax
import numpy as np

import envs
from irljax import TrainConfig, make_adapt, make_method, stack_methods
from irljax.sequence import make_sequence, sample_sequence
from irljax.train import init_policy

CFG = TrainConfig(env="nav-I", iterations=4, batch_episodes=4, horizon=15)


def test_length_one_sequence_equals_single_change_bit_for_bit():
    env = envs.make("nav-I")
    seq = sample_sequence(env, jax.random.key(0), 1)
    theta = init_policy(CFG, jax.random.key(1))
    method = make_method("proposed", relaxed_episodes=8.0)
    key = jax.random.key(2)
    res = jax.jit(make_sequence(CFG))(key, seq, theta, method)
    k_adapt, _ = jax.random.split(key)
    k0 = jax.random.split(k_adapt, 1)[0]
    one = jax.tree.map(lambda x: x[0], seq)
    params, met = jax.jit(make_adapt(CFG))(k0, one, theta, method)
    np.testing.assert_array_equal(np.asarray(res.metrics.avg_return[0]), np.asarray(met.avg_return))
    for a, b in zip(jax.tree.leaves(res.final_params), jax.tree.leaves(params), strict=True):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))


def test_methods_run_a_sequence_in_one_program_and_measures_are_consistent():
    env = envs.make("nav-I")
    seq = sample_sequence(env, jax.random.key(3), 3)
    theta = init_policy(CFG, jax.random.key(4))
    names = ["random", "pretrained", "proposed", "iw"]
    methods = stack_methods([make_method(n) for n in names])
    run = jax.jit(jax.vmap(make_sequence(CFG, window=2), in_axes=(None, None, None, 0)))
    res = run(jax.random.key(5), seq, theta, methods)
    assert res.metrics.avg_return.shape == (4, 3, 4)
    assert bool(np.all(np.asarray(res.metrics.finite)))
    np.testing.assert_allclose(
        res.forgetting, res.end_returns - res.final_returns, rtol=1e-6, atol=1e-6
    )
    np.testing.assert_allclose(
        res.end_returns, np.asarray(res.metrics.avg_return)[..., -2:].mean(-1), rtol=1e-6
    )
    # each change continues from the previous change's policy: Pretrained's second change
    # does not start where Random's (fresh) does
    r = np.asarray(res.metrics.avg_return)
    assert not np.allclose(r[0, 1], r[1, 1])
