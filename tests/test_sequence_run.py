"""Sequences and streams at scale (irljax.sequence_run, `irljax sequence`): bad input is a
clear error before anything is compiled or written; the per-change and continual-
learning measures match their definitions; (slow) resume after kill -9 is identical and
the CLI writes tables and figures."""

import os
import pathlib
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from irljax.cli import main
from irljax.sequence_run import SequenceSpec, first_reach, plan_sequence, sequence_frame
from irljax.suites import get_suite

ROOT = pathlib.Path(__file__).resolve().parent.parent
TINY = [
    "--n-changes",
    "2",
    "--seeds",
    "2",
    "--iterations",
    "3",
    "--pretrain-iterations",
    "2",
    "--batch-episodes",
    "2",
    "--config",
    "horizon=8",
    "--profiles",
    "corrected",
    "--methods",
    "random,pretrained,proposed",
    "--quiet",
]


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--triggers", "announced,psychic"], "unknown trigger"),
        (["--period", "5"], "need --stream"),
        (["--stream", "--ph", "ph_lambda=-1"], "ph_lambda must be a number >= 0"),
        (["--stream", "--ph", "lambda=3"], "unknown detector option"),
        (["--methods", "random,telepathy"], "unknown method"),
        (["--set", "lr=fast"], "expected a number"),
    ],
)
def test_bad_input_is_a_clear_error_before_anything_is_written(tmp_path, capsys, extra, message):
    out = tmp_path / "seq"
    args = ["sequence", "nav-I", "--out", str(out), *TINY, *extra]
    # the last --methods/--triggers wins in argparse: bad values above replace good ones
    assert main(args) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_out_that_is_a_file_is_refused(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("keep me")
    assert main(["sequence", "nav-I", "--out", str(f), *TINY]) == 2
    assert "is a file" in capsys.readouterr().err
    assert f.read_text() == "keep me"


def test_nonfinite_pretraining_is_said_recorded_and_in_the_header(tmp_path, capsys):
    # a step of 1e30 blows the pretrained policy up at once: the sequence says so (also
    # --quiet), records which, and its report header says why its runs are non-finite
    import json

    out = tmp_path / "seq"
    tiny = [a if a != "random,pretrained,proposed" else "pretrained" for a in TINY]
    assert main(["sequence", "nav-I", "--out", str(out), *tiny, "--set", "lr=1e30"]) == 0
    err = capsys.readouterr().err
    assert "1 of 1 pretrained policies of profile corrected are not finite (changes 0;" in err
    summary = json.loads((out / "summary.json").read_text())
    (bad,) = summary["pretrain_nonfinite"]
    assert bad["profile"] == "corrected" and bad["change"] == 0
    assert 0 <= bad["first_nonfinite_iteration"] < 2 and summary["diverged_runs"] == 2
    assert summary["pretrain_final_return_mean"] is None  # no finite policy to average
    text = (out / "tables.md").read_text()
    assert "(1 pretrained policy not finite, first non-finite return at iteration" in text
    # the session's package versions are recorded (add_session) and stated in the report
    from irljax.report.tables import software_text
    from irljax.store import software_versions

    (session,) = summary["sessions"]
    assert session["software"] == software_versions() and session["runs"] == 2
    assert f"Software: {software_text(software_versions())}." in text


def test_measures_match_their_definitions(tmp_path):
    suite = get_suite(
        "nav-I",
        changes=2,
        seeds=2,
        iterations=5,
        pretrain_iterations=2,
        batch_episodes=2,
        methods=("random", "pretrained"),
        profiles=("corrected",),
    )
    plan = plan_sequence(suite, SequenceSpec(n_changes=3, window=2), tmp_path / "x")
    R = plan.index["method"].size
    assert R == 2 * 2 * 2  # methods x sequences x seeds, nothing written yet
    assert not (tmp_path / "x").exists()
    rng = np.random.default_rng(0)
    ret = -rng.uniform(1, 50, (R, 3, 5))
    final = -rng.uniform(1, 50, (R, 3))
    g = {"avg_return": ret, "final_return": final, "finite": np.ones((R, 3, 5), bool)}
    df = sequence_frame(plan, g)
    assert len(df) == R * 3
    idx = plan.index
    for r in np.nonzero(idx["method"] == 1)[0]:  # pretrained: reference is random, same cell
        (ref,) = np.nonzero(
            (idx["method"] == 0)
            & (idx["sequence"] == idx["sequence"][r])
            & (idx["seed"] == idx["seed"][r])
        )[0]
        rows = df[
            (df.method == "pretrained")
            & (df.sequence == idx["sequence"][r])
            & (df.seed == idx["seed"][r])
        ]
        auc, auc_ref = ret[r].mean(-1), ret[ref].mean(-1)
        np.testing.assert_allclose(rows.avg_return, auc)
        np.testing.assert_allclose(rows.jumpstart, ret[r, :, 0] - ret[ref, :, 0])
        np.testing.assert_allclose(rows.forgetting, ret[r, :, -2:].mean(-1) - final[r])
        np.testing.assert_allclose(rows.forward_transfer, (auc - auc_ref) / np.abs(auc_ref))
        thr = ret[ref, :, -2:].mean(-1)
        for c in range(3):
            hits = np.nonzero(ret[r, c] >= thr[c])[0]
            want = hits[0] + 1 if hits.size else 6
            assert rows.iterations_to_threshold.iloc[c] == want
    assert (df[df.method == "random"].forward_transfer == 0).all()
    np.testing.assert_array_equal(first_reach(np.array([[1.0, 3.0, 2.0]]), np.array([2.5])), [2])


def _run_cli(out, cache, extra=()):
    env = dict(os.environ, PYTHONPATH=str(ROOT), IRLJAX_CACHE_DIR=str(cache), JAX_PLATFORMS="cpu")
    cmd = [sys.executable, "-m", "irljax", "sequence", "nav-I", "--out", str(out), *TINY, *extra]
    return subprocess.Popen(
        cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )


@pytest.mark.slow
def test_resume_after_kill_9_is_identical(tmp_path):
    from irljax.store import load_tree

    cache = tmp_path / "cache"
    extra = ["--chunk-size", "2"]  # 6 runs -> 3 chunks
    ref = _run_cli(tmp_path / "ref", cache, extra)
    assert ref.wait(timeout=600) == 0, ref.stdout.read()
    out = tmp_path / "killed"
    p = _run_cli(out, cache, extra)
    first = out / "chunks" / "chunk_00000"
    t0 = time.time()
    while not first.exists() and p.poll() is None and time.time() - t0 < 600:
        time.sleep(0.05)
    assert first.exists(), "the first chunk never appeared"
    killed_early = p.poll() is None
    p.send_signal(signal.SIGKILL)
    p.wait()
    assert killed_early, "the run finished before it could be killed; make it longer"
    assert not (out / "changes.csv").exists()
    again = _run_cli(out, cache, extra)
    assert again.wait(timeout=600) == 0, again.stdout.read()
    assert (out / "changes.csv").read_text() == (tmp_path / "ref" / "changes.csv").read_text()
    for i in range(3):
        a = load_tree(out / "chunks" / f"chunk_{i:05d}", "chunk")
        b = load_tree(tmp_path / "ref" / "chunks" / f"chunk_{i:05d}", "chunk")
        for k in b:
            np.testing.assert_array_equal(np.asarray(a[k]), np.asarray(b[k]), err_msg=k)


@pytest.mark.slow
def test_stream_cli_writes_tables_and_figure_and_resumes_without_recomputing(tmp_path):
    out = tmp_path / "stream"
    args = ["sequence", "nav-I", "--stream", "--out", str(out), *TINY]
    args += ["--ph", "ph_lambda=0.5", "--ph", "ph_warmup=0"]
    assert main(args) == 0
    tables = (out / "tables.md").read_text()
    assert "unannounced changes" in tables and "return (detect)" in tables
    assert (out / "fig_stream_nav-I.png").stat().st_size > 1000
    import pandas as pd

    runs = pd.read_csv(out / "runs.csv")
    assert set(runs.trigger) == {"announced", "blind", "detect"}
    assert (runs[runs.trigger == "blind"].resets == 0).all()
    assert (runs[runs.trigger == "announced"].resets == 2).all()
    before = runs.avg_return.to_numpy()
    assert main(args) == 0  # every chunk on disk: nothing recomputed, same numbers
    import json

    s = json.loads((out / "summary.json").read_text())
    assert s["runs_computed_this_session"] == 0
    np.testing.assert_array_equal(pd.read_csv(out / "runs.csv").avg_return.to_numpy(), before)


def test_resuming_with_other_settings_is_refused_and_touches_nothing(tmp_path):
    from irljax.sequence_plan import _Recorded
    from irljax.sequence_run import run_sequence
    from irljax.store import CheckpointError, check_or_write_manifest, manifest_for

    suite = get_suite(
        "nav-I",
        changes=1,
        seeds=1,
        iterations=3,
        pretrain_iterations=2,
        batch_episodes=2,
        methods=("pretrained",),
        profiles=("corrected",),
        lr_grid=(),
    )
    out = tmp_path / "seq"
    plan = plan_sequence(suite, SequenceSpec(n_changes=4), out)
    check_or_write_manifest(
        out, manifest_for(plan.suite, _Recorded(plan.cfg, plan.spec), {}, plan.chunk_size)
    )
    (out / "changes.csv").write_text("earlier results\n")
    before = (out / "manifest.json").read_text()
    with pytest.raises(CheckpointError, match="n_changes"):
        run_sequence(suite, SequenceSpec(n_changes=5), out, progress=False)
    assert (out / "manifest.json").read_text() == before
    assert (out / "changes.csv").read_text() == "earlier results\n"
    assert not (out / "pretrain").exists()


def test_the_command_line_of_irljax_sequence_does_not_block_resuming(tmp_path, monkeypatch):
    """cli_options.py and cli_sequence.py shape no results: editing them keeps the code
    version a resumed folder is checked against; the library modules still count."""
    from irljax import store as S

    root = tmp_path / "src"
    files = ("irljax/cli_options.py", "irljax/cli_sequence.py", "irljax/sequence_run.py")
    for rel in files:
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        (root / rel).write_text("x = 1\n")
    monkeypatch.setattr(S, "__file__", str(root / "irljax" / "store.py"))
    base = S.code_version()
    for rel in files:
        (root / rel).write_text("x = 2\n")
        changed = S.code_version() != base
        (root / rel).write_text("x = 1\n")
        assert changed == (rel == "irljax/sequence_run.py"), rel
    assert all((ROOT / rel).is_file() for rel in files)  # the real names, not stale ones


def test_a_sequence_of_random_alone_pretrains_nothing_and_matches_the_mixed_run(tmp_path):
    """Random restarts from a fresh init on every change: alone it trains no policy on
    M_0 and writes no pretrain folder, and its runs are, bit for bit, Random's runs in a
    sequence that also holds Pretrained (their keys are the run's, not the method's)."""
    import json

    from irljax.sequence_run import run_sequence, uses_pretraining

    kw = dict(changes=2, seeds=1, iterations=3, pretrain_iterations=2, batch_episodes=2)
    spec = SequenceSpec(n_changes=2)
    cfg = {"horizon": 8}
    alone = get_suite("nav-I", methods=("random",), profiles=("corrected",), **kw)
    mixed = get_suite("nav-I", methods=("random", "pretrained"), profiles=("corrected",), **kw)
    assert not uses_pretraining(plan_sequence(alone, spec, tmp_path / "p"))
    assert uses_pretraining(plan_sequence(mixed, spec, tmp_path / "p"))
    a = run_sequence(alone, spec, tmp_path / "a", config_overrides=cfg, progress=False)
    b = run_sequence(mixed, spec, tmp_path / "b", config_overrides=cfg, progress=False)
    assert not (tmp_path / "a" / "pretrain").exists()
    assert (tmp_path / "b" / "pretrain").exists()
    rand = b.plan.index["method"] == 0
    assert rand.sum() == a.plan.index["method"].size == 2
    for k in ("avg_return", "final_return"):
        np.testing.assert_array_equal(a.gathered[k], b.gathered[k][rand], err_msg=k)
    s = json.loads((tmp_path / "a" / "summary.json").read_text())
    assert s["pretrain_iterations"] == 0 and s["pretrain_final_return_mean"] is None
    assert json.loads((tmp_path / "b" / "summary.json").read_text())["pretrain_iterations"] == 2


@pytest.mark.slow
def test_a_stream_of_random_alone_pretrains_nothing_and_matches_the_mixed_run(tmp_path):
    """The stream form of the test above, under every trigger mode."""
    from irljax.sequence_run import run_sequence

    kw = dict(changes=1, seeds=1, iterations=3, pretrain_iterations=2, batch_episodes=2)
    spec = SequenceSpec(kind="stream", n_changes=2)
    cfg = {"horizon": 8}
    alone = get_suite("nav-I", methods=("random",), profiles=("corrected",), **kw)
    mixed = get_suite("nav-I", methods=("random", "pretrained"), profiles=("corrected",), **kw)
    a = run_sequence(alone, spec, tmp_path / "a", config_overrides=cfg, progress=False)
    b = run_sequence(mixed, spec, tmp_path / "b", config_overrides=cfg, progress=False)
    assert not (tmp_path / "a" / "pretrain").exists() and (tmp_path / "b" / "pretrain").exists()
    rand = b.plan.index["method"] == 0
    assert rand.sum() == a.plan.index["method"].size == 3  # one run per trigger mode
    for k in ("avg_return", "alarms", "resets"):
        np.testing.assert_array_equal(a.gathered[k], b.gathered[k][rand], err_msg=k)
