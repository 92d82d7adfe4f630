"""benchmarks/sequence_divergence.py replays `irljax sequence` change by change: its
per-change returns must be the sequence run's (same plan, policies and keys), or its
diagnosis of the H100 run's divergences (RESULTS 6) would be about other runs."""

import numpy as np
import pytest
import sequence_divergence

from irljax.sequence_run import SequenceSpec, run_sequence

SMALL = dict(
    changes=1,
    seeds=2,
    iterations=3,
    pretrain_iterations=2,
    batch_episodes=2,
    methods=("pretrained", "proposed"),
    profiles=("public-code",),
    lr_grid=(),
)


@pytest.mark.slow  # a benchmark script's check (about a minute of compiles on CPU)
def test_replay_gives_the_sequence_runs_returns(tmp_path, small_suite):
    suite = small_suite("nav-I")
    config = {"horizon": 8}
    res = run_sequence(
        suite, SequenceSpec(n_changes=3), tmp_path / "s", config_overrides=config, progress=False
    )
    df = sequence_divergence.replay(suite, 3, config_overrides=config)
    assert len(df) == 2 * 2 * 3  # methods x seeds x changes
    want = np.asarray(res.gathered["avg_return"]).mean(-1)  # [runs, changes]
    idx = res.plan.index
    labels = [v.label for v in res.plan.variants]
    for r in range(want.shape[0]):
        rows = df[(df.method == labels[idx["method"][r]]) & (df.seed == idx["seed"][r])]
        got = rows.sort_values("change").avg_return.to_numpy()
        np.testing.assert_allclose(got, want[r], rtol=1e-5)
    assert (df.first_nonfinite == -1).all() and np.isfinite(df.log_std_min).all()


def test_probe_sees_a_saturated_policy_clip_and_a_wide_one_explore(small_suite):
    """--probe (RESULTS 6's stuck `modern` runs): a mean far past the box clips every
    action and makes every episode the same; a centred mean with std 1 does neither."""
    import jax
    import jax.numpy as jnp

    import envs
    from irljax.methods import make_method
    from irljax.plan import train_config
    from irljax.train import init_policy

    cfg = train_config(small_suite("nav-I", batch_episodes=8), horizon=6)
    method = make_method("scratch")  # linear mean, normalised actions
    theta = init_policy(cfg, jax.random.key(0), method)

    def with_mean(bias, scale):  # every layer's kernel x scale, the mean head's bias set
        p = jax.tree.map(lambda x: x * scale, theta)
        head = [k for k in p["params"] if k.startswith("Dense")][-1]
        p["params"][head]["bias"] = jnp.full_like(p["params"][head]["bias"], bias)
        p["params"]["log_std"] = jnp.zeros_like(p["params"]["log_std"])  # std 1
        return p

    stack = lambda *xs: jax.tree.map(lambda *v: jnp.stack(v), *xs)  # noqa: E731
    env_params = envs.make("nav-I").default_params()
    raw = method.replace(normalize_actions=jnp.float32(0.0))  # the env's box, [-0.1, 0.1]
    out = sequence_divergence._make_probe(cfg)(
        jax.random.key(1),
        stack(env_params, env_params, env_params),
        stack(with_mean(50.0, 0.0), with_mean(0.0, 0.0), with_mean(0.0, 0.0)),
        stack(method, method, raw),
    )
    clipped, spread = np.asarray(out["clipped_frac"]), np.asarray(out["return_std"])
    assert clipped[0] == 1.0 and spread[0] < 1e-5
    assert 0.1 < clipped[1] < 0.6 and spread[1] > 1e-3  # P(|N(0,1)| > 1) = 0.32
    assert clipped[2] > 0.8  # P(|N(0,1)| > 0.1) = 0.92
    assert np.isfinite(np.asarray(out["final_dist"])).all()
