"""benchmarks/sequence_divergence.py replays `irljax sequence` change by change: its
per-change returns must be the sequence run's (same plan, policies and keys), or its
diagnosis of the H100 run's divergences (RESULTS 6) would be about other runs."""

import pathlib
import sys

import numpy as np
import pytest

from irljax.sequence_run import SequenceSpec, run_sequence

ROOT = pathlib.Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "benchmarks"))

import sequence_divergence  # noqa: E402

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
