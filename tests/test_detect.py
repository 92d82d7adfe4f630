"""Page-Hinkley change detection (irljax.detect): delay on a synthetic step change
within its bound, no false alarm on a stationary stretch, restart after an alarm."""

import jax
import jax.numpy as jnp
import numpy as np

from irljax.detect import detect, expected_delay, ph_init, ph_update


def _step_series(key, before=200, after=100, level=-10.0, drop=5.0, noise=0.5):
    x = jnp.concatenate([jnp.full(before, level), jnp.full(after, level - drop)])
    return x + noise * jax.random.normal(key, x.shape)


def test_delay_on_a_step_drop_is_within_its_bound_and_no_false_alarm_before():
    delta, lam, drop = 0.5, 20.0, 5.0
    bound = expected_delay(drop, delta, lam)  # 5 iterations noise-free
    delays = []
    for seed in range(20):
        alarms = np.asarray(detect(_step_series(jax.random.key(seed), drop=drop), delta, lam))
        assert not alarms[:200].any(), f"false alarm before the change (seed {seed})"
        first = int(np.argmax(alarms[200:]))
        assert alarms[200 + first]
        delays.append(first + 1)
    # noise (sd 0.5 per step) moves the crossing by at most a couple of iterations
    assert max(delays) <= bound + 2 and min(delays) >= bound - 2, (delays, bound)


def test_small_drift_below_delta_raises_no_alarm():
    x = _step_series(jax.random.key(0), drop=0.2, noise=0.05)
    assert not np.asarray(detect(x, 0.5, 20.0)).any()


def test_restart_after_an_alarm_and_jit():
    s = ph_init()
    s, alarm = jax.jit(ph_update)(s, jnp.float32(0.0), 0.0, 1.0)
    assert not bool(alarm)
    s, alarm = jax.jit(ph_update)(s, jnp.float32(-10.0), 0.0, 1.0)
    assert bool(alarm) and float(s.n) == 0.0 and float(s.g) == 0.0


def test_bounded_memory_follows_a_learner_plateau_the_classic_test_misses_the_drop():
    """A learner's climb from -60 to -10, a plateau, then a drop of 8: the classic running
    mean still sits near the climb's average (about -30), so the drop stays above it and
    raises no alarm; a memory of 20 iterations tracks the plateau and detects it."""
    climb = jnp.linspace(-60.0, -10.0, 100)
    x = jnp.concatenate([climb, jnp.full(50, -10.0), jnp.full(50, -18.0)])
    delta, lam = 1.0, 20.0
    assert not np.asarray(detect(x, delta, lam)).any()
    alarms = np.asarray(detect(x, delta, lam, 20.0))
    assert not alarms[:150].any()
    first = int(np.argmax(alarms[150:])) + 1
    assert alarms[150:].any() and first <= expected_delay(8.0, delta, lam) + 1, first
    # memory = inf is the classic test, bit for bit
    np.testing.assert_array_equal(
        np.asarray(detect(x, delta, lam, float("inf"))), np.asarray(detect(x, delta, lam))
    )
