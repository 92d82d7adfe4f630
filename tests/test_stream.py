"""Unannounced-change streams (irljax.stream): announced mode is pretrain-then-adapt bit for
bit; the three trigger modes vmap together and reset where they should; drift
interpolates; detection delay and false alarms are counted as documented."""

import jax
import jax.numpy as jnp
import numpy as np

import envs
from envs.point import puddle_hit
from irljax import TrainConfig, make_adapt, make_method, stack_methods
from irljax.sequence import sample_sequence
from irljax.stream import (
    ANNOUNCED,
    BLIND,
    DETECT,
    detection_summary,
    env_at,
    make_stream,
    make_stream_params,
)
from irljax.train import init_policy

CFG = TrainConfig(env="nav-I", iterations=3, batch_episodes=4, horizon=12)


def test_announced_stream_is_train_then_adapt_bit_for_bit():
    """Two segments M_0, M_1, announced: the stream equals adapt(M_0) from theta_0, then a
    fresh adapt(M_1) from its result (relaxation and IW restart: episodes_seen, u, psi)."""
    env = envs.make("nav-I")
    seq = sample_sequence(env, jax.random.key(0), 2)
    theta = init_policy(CFG, jax.random.key(1))
    method = make_method("proposed", relaxed_episodes=8.0)  # relaxed for 2 iterations
    key = jax.random.key(2)
    st = jax.jit(make_stream(CFG, 3, 2))(key, seq, theta, method, make_stream_params("announced"))
    k_seg, _ = jax.random.split(key)
    k0, k1 = jax.random.split(k_seg, 2)
    adapt = jax.jit(make_adapt(CFG))
    p0, m0 = adapt(k0, jax.tree.map(lambda x: x[0], seq), theta, method)
    p1, m1 = adapt(k1, jax.tree.map(lambda x: x[1], seq), p0, method)
    for f in ("avg_return", "behaviour_return", "behaviour", "grad_norm"):
        want = np.concatenate([np.asarray(getattr(m0, f)), np.asarray(getattr(m1, f))])
        np.testing.assert_array_equal(np.asarray(getattr(st.metrics, f)), want, err_msg=f)
    for a, b in zip(jax.tree.leaves(st.final_params), jax.tree.leaves(p1), strict=True):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    np.testing.assert_array_equal(np.asarray(st.resets), [0, 0, 0, 1, 0, 0])
    # relaxation restarted after the change: uniform batches in iterations 0, 1, 3, 4
    assert (np.asarray(st.metrics.behaviour) != 0).tolist() == [1, 1, 0, 1, 1, 0]


def test_trigger_modes_vmap_together_and_reset_where_they_should():
    env = envs.make("nav-I")
    seq = sample_sequence(env, jax.random.key(3), 3)
    theta = init_policy(CFG, jax.random.key(4))
    method = make_method("pretrained")
    # a hair-trigger detector (lambda 0, no warm-up) so that detect mode does reset
    sps = stack_methods(
        [
            make_stream_params(t, ph_lambda=0.0, ph_delta=0.0, ph_warmup=0.0)
            for t in ("announced", "blind", "detect")
        ]
    )
    run = jax.jit(jax.vmap(make_stream(CFG, 4, 3), in_axes=(None, None, None, None, 0)))
    r = run(jax.random.key(5), seq, theta, method, sps)
    resets, alarms = np.asarray(r.resets), np.asarray(r.alarms)
    assert resets.shape == (3, 12)
    np.testing.assert_array_equal(resets[ANNOUNCED], (np.arange(12) % 4 == 0) & (np.arange(12) > 0))
    assert not resets[BLIND].any()
    assert alarms[DETECT].any()
    np.testing.assert_array_equal(resets[DETECT][1:], alarms[DETECT][:-1])
    assert not resets[DETECT][0]
    np.testing.assert_array_equal(np.asarray(r.segment[0]), np.arange(12) // 4)
    # blind and detect see the same stream until the first reset
    first = int(np.argmax(resets[DETECT]))
    np.testing.assert_array_equal(
        np.asarray(r.metrics.avg_return[BLIND, :first]),
        np.asarray(r.metrics.avg_return[DETECT, :first]),
    )
    assert bool(np.all(np.asarray(r.metrics.finite)))


def test_drift_interpolates_float_leaves_and_switch_is_exact():
    env = envs.make("nav-III")
    seq = sample_sequence(env, jax.random.key(6), 3)
    goal = np.asarray(seq.goal)
    half = env_at(seq, jnp.int32(5 + 10), 10, jnp.float32(1.0))  # middle of segment 1
    np.testing.assert_allclose(np.asarray(half.goal), (goal[1] + goal[2]) / 2, rtol=1e-6)
    np.testing.assert_allclose(
        np.asarray(half.puddle_centers),
        (np.asarray(seq.puddle_centers[1]) + np.asarray(seq.puddle_centers[2])) / 2,
        rtol=1e-5,
    )
    last = env_at(seq, jnp.int32(27), 10, jnp.float32(1.0))  # the last segment holds still
    np.testing.assert_array_equal(np.asarray(last.goal), goal[2])
    switch = env_at(seq, jnp.int32(15), 10, jnp.float32(0.0))
    for a, b in zip(jax.tree.leaves(switch), jax.tree.leaves(seq), strict=True):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b)[1])


def test_detection_summary_counts_delays_misses_and_false_alarms():
    period = 10
    a = np.zeros((2, 40), bool)
    a[0, [3, 12, 13, 35]] = True  # false, change 1 after 3, false, change 3 after 6
    a[1, [20]] = True  # change 2 detected at once
    d = detection_summary(a, period)
    np.testing.assert_array_equal(d["delay"][0], [3, np.nan, 6])
    np.testing.assert_array_equal(d["delay"][1], [np.nan, 1, np.nan])
    np.testing.assert_array_equal(d["false_alarms"], [2, 0])
    np.testing.assert_array_equal(d["alarms"], [4, 1])
    # a maximum delay turns a late alarm into a false one
    d = detection_summary(a, period, max_delay=5)
    np.testing.assert_array_equal(d["delay"][0], [3, np.nan, np.nan])
    assert d["false_alarms"][0] == 3


def test_drift_keeps_a_puddle_off_the_start_and_rwr1_finite():
    """A puddle drifting straight across the start (two valid layouts) used to enclose it
    halfway: no move escaped, the m returns were equal, RWR-1's beta = 1 / (std + 1e-6)
    reached 1e6 and the next SGD step made the policy non-finite (issue 12, rwr1 in the
    drifting nav-III stream). The drifted layouts are now projected onto valid ones."""
    env = envs.make("nav-III")
    seq = jax.tree.map(lambda x: jnp.stack([x, x]), env.default_params())
    centres = [[[-0.4, -0.4], [0.4, -0.4], [0.35, 0.0]], [[-0.4, -0.4], [0.4, -0.4], [-0.35, 0.0]]]
    seq = seq.replace(
        puddle_centers=jnp.array(centres),
        goal=jnp.array([[0.0, 0.4], [0.0, 0.4]]),
        ctrl_cost=jnp.zeros(2),  # the public code's nav-III: equal returns, not just close
    )
    half = env_at(seq, jnp.int32(3), 6, jnp.float32(1.0), env.project_params)
    assert not bool(puddle_hit(half.start, half)) and not bool(puddle_hit(half.goal, half))
    np.testing.assert_array_equal(  # the other puddles drift as before, bit for bit
        np.asarray(half.puddle_centers[:2]),
        np.asarray(env_at(seq, jnp.int32(3), 6, jnp.float32(1.0)).puddle_centers[:2]),
    )
    cfg = TrainConfig(env="nav-III", iterations=1, batch_episodes=4, horizon=12, hidden=(8,))
    meth = make_method(  # RWR-1 under the public-code learner (plain SGD)
        "rwr1", adam=0.0, tanh_mean=1.0, normalize_actions=0.0, xavier_init=1.0, baseline=0.0
    )
    theta = init_policy(cfg, jax.random.key(1), meth)
    r = jax.jit(make_stream(cfg, 6, 2))(
        jax.random.key(2), seq, theta, meth, make_stream_params("blind", drift=True)
    )
    assert bool(np.all(np.asarray(r.metrics.finite)))
    assert float(np.max(np.asarray(r.metrics.mean_weight_max))) < 100.0  # beta stays O(1)
