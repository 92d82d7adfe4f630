"""Reliability faults of issue 10 (items 2, 3, 4, 6, 7, 8), one test each."""

import json
import os
import pathlib
import subprocess
import sys

import jax
import numpy as np
import pytest

from irljax.suites import get_suite
from irljax.sweep import (
    CheckpointError,
    _diff_paths,
    _lock,
    auto_chunk_size,
    check_or_write_manifest,
    load_tree,
    manifest_for,
    run_suite,
    run_suites,
    train_config,
)

ROOT = pathlib.Path(__file__).resolve().parent.parent
TINY = dict(
    changes=3,
    seeds=1,
    iterations=2,
    pretrain_iterations=2,
    batch_episodes=2,
    methods=("pretrained",),
    profiles=("modern",),
    lr_grid=(),
)


def test_importing_the_library_starts_no_backend():
    """Item 2: jax.distributed.initialize must come before any backend; importing the
    library (as the CLI does before --distributed) must not start one."""
    code = (
        "import irljax, irljax.sweep, irljax.train, irljax.policy, irljax.profiles, envs\n"
        "from jax._src import xla_bridge\n"
        "assert not xla_bridge._backends, xla_bridge._backends\n"
        "print('ok')\n"
    )
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.returncode == 0 and "ok" in out.stdout, out.stderr


def test_second_writer_stops_at_once(tmp_path, compiles):
    """Item 6: a folder being written is locked; a second run fails before it writes a
    manifest or compiles anything."""
    out = tmp_path / "nav-I"
    out.mkdir()
    with _lock(out), _lock(out):  # re-entrant within a process, released at the end
        pass
    # another process's lock (this process's own would be re-entered)
    code = (
        "import fcntl, sys, time; f = open(sys.argv[1], 'a'); "
        "fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB); print('held', flush=True); time.sleep(60)"
    )
    holder = subprocess.Popen(
        [sys.executable, "-c", code, str(out / ".lock")], stdout=subprocess.PIPE, text=True
    )
    try:
        assert holder.stdout.readline().strip() == "held"
        with compiles() as c, pytest.raises(CheckpointError, match="being written by another"):
            run_suite(get_suite("nav-I", **TINY), out, progress=False, measure_latency=False)
    finally:
        holder.kill()
        holder.wait()
    assert not c.names  # stopped before any compile
    assert sorted(p.name for p in out.iterdir()) == [".lock"]  # and before the manifest


def test_two_suites_into_one_folder_are_refused(tmp_path, monkeypatch):
    s = get_suite("nav-I", **TINY)
    monkeypatch.chdir(tmp_path)  # a relative and an absolute name of one folder
    with pytest.raises(ValueError, match="two suites write into one folder"):
        run_suites([s, s], ["a", tmp_path / "a"], progress=False)
    assert not (tmp_path / "a").exists()


def test_manifest_mismatch_names_the_field(tmp_path):
    """Item 7: the incompatible-folder error names the field that differs."""
    a = get_suite("nav-I", **TINY)
    b = get_suite("nav-I", **{**TINY, "seed": 7})
    check_or_write_manifest(tmp_path, manifest_for(a, train_config(a), None, 4))
    with pytest.raises(CheckpointError, match=r"suite\.seed: folder has 0, this run 7"):
        check_or_write_manifest(tmp_path, manifest_for(b, train_config(b), None, 4))
    assert _diff_paths({"x": {"y": 1, "z": 2}}, {"x": {"y": 1, "z": 3}}) == [("x.z", 2, 3)]


def test_chunks_are_equal_so_the_last_is_not_mostly_padding():
    """Item 7: 72 runs with the CPU cap of 16 become five chunks of 15 (75 computed), not
    five of 16 (80)."""
    s = get_suite(
        "nav-I", changes=9, seeds=8, methods=("pretrained",), profiles=("modern",), lr_grid=()
    )
    assert s.runs == 72
    assert auto_chunk_size(s, 1, "cpu") == 15


def test_change_subset_pretrains_only_that_change(tmp_path):
    """Item 8: `--change 1` pretrains change 1 only (other rows stay zero)."""
    out = tmp_path / "nav-I"
    res = run_suite(
        get_suite("nav-I", **TINY),
        out,
        changes_subset=[1],
        progress=False,
        measure_latency=False,
    )
    assert set(res.index["change"]) == {1}
    pre = load_tree(out / "pretrain_changes_1", "pretrain")
    kernel = np.asarray(jax.tree.leaves(pre["params"])[1])
    assert np.all(kernel[0] == 0) and np.all(kernel[2] == 0) and np.any(kernel[1] != 0)
    assert np.isnan(pre["avg_return"][0]).all() and np.isfinite(pre["avg_return"][1]).all()
    summary = json.loads((out / "summary_changes_1.json").read_text())
    assert summary["pretrain_nonfinite_policies"] == 0
    # the length it pretrained for, per profile (the report names a short one)
    assert summary["pretrain_iterations"] == {
        p: TINY["pretrain_iterations"] for p in TINY["profiles"]
    }
    assert (out / "runs_changes_1.csv").exists()


def test_out_that_is_a_file_is_a_clear_error(tmp_path, capsys):
    """Item 4: --out a file (or under a file) is refused before anything runs."""
    from irljax.cli import main

    f = tmp_path / "afile"
    f.write_text("x")
    for out in (f, f / "sub"):
        assert main(["run", "nav-I", "--out", str(out), "--changes", "1"]) == 2
        assert "is a file, not a folder" in capsys.readouterr().err


def test_ctrl_c_says_saved_and_how_to_resume(monkeypatch, capsys):
    """Item 3: Ctrl-C ends with a message, not a traceback."""
    import irljax.cli as cli

    def interrupted(args):
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "cmd_run", interrupted)
    assert cli.main(["run", "nav-I", "--out", "/tmp/somewhere"]) == 130
    err = capsys.readouterr().err
    assert "interrupted" in err and "run the same command again to resume" in err
