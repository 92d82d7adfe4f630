"""benchmarks/paired.py: paired differences per change, on a run table built by hand."""

from __future__ import annotations

import json
import pathlib
import subprocess
import sys

import numpy as np
from test_report import make_runs

ROOT = pathlib.Path(__file__).resolve().parent.parent


def _runs(folder: pathlib.Path) -> None:
    # per change, b scores 10 * change and a scores b + (1, 2, 3)[change] (make_runs adds
    # the same +-1 wiggle to both); a also gets +100 at iteration 0, an outlier that
    # --from-iteration 1 leaves out
    scores = {}
    for change in range(3):
        for seed in range(2):
            scores[("a", change, seed)] = 10.0 * change + change + 1.0
            scores[("b", change, seed)] = 10.0 * change
    df = make_runs("s", scores, iterations=3)
    df.loc[(df["method"] == "a") & (df["iteration"] == 0), "avg_return"] += 100.0
    df["profile"] = "paper"
    folder.mkdir(parents=True)
    df.to_csv(folder / "runs.csv", index=False)


def _paired(*args):
    return subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "paired.py"), *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )


def test_paired_difference_per_change_and_from_an_iteration(tmp_path):
    _runs(tmp_path / "s")
    out = tmp_path / "p.md"
    r = _paired(
        str(tmp_path),
        "--profile",
        "paper",
        "--pairs",
        "a:b",
        "--from-iteration",
        "1",
        "--out",
        str(out),
    )
    assert r.returncode == 0, r.stderr
    se = np.std([1.0, 2.0, 3.0], ddof=1) / np.sqrt(3)
    assert f"| a - b | +2.00 +- {se:.2f} (holds, n=3) |" in out.read_text()
    # with iteration 0 the outlier adds 100 / 3 to every change's score
    r = _paired(str(tmp_path), "--profile", "paper", "--pairs", "a:b")
    assert f"+{2 + 100 / 3:.2f} +- {se:.2f}" in r.stdout, r.stdout
    # --to-iteration 1: iteration 0 alone, where a carries the outlier
    r = _paired(str(tmp_path), "--profile", "paper", "--pairs", "a:b", "--to-iteration", "1")
    assert r.returncode == 0, r.stderr
    assert f"| a - b | +102.00 +- {se:.2f} (holds, n=3) |" in r.stdout, r.stdout
    assert "iterations 0..0 ;" in r.stdout


def test_paired_by_run_pairs_each_change_and_seed(tmp_path):
    _runs(tmp_path / "s")
    r = _paired(str(tmp_path), "--profile", "paper", "--pairs", "a:b", "--from-iteration",
                "1", "--by-run")  # fmt: skip
    assert r.returncode == 0, r.stderr
    d = [1.0, 1.0, 2.0, 2.0, 3.0, 3.0]  # two seeds of each change
    se = np.std(d, ddof=1) / np.sqrt(6)
    assert f"| a - b | +2.00 +- {se:.2f} (holds, n=6) |" in r.stdout, r.stdout
    assert "per run (change, seed)" in r.stdout


def test_paired_across_two_folders_by_change(tmp_path):
    # the second folder: the same run with b raised by (5, 0, 1)[change]
    _runs(tmp_path / "one" / "s")
    df = make_runs(
        "s", {("b", c, s): 10.0 * c + (5.0, 0.0, 1.0)[c] for c in range(3) for s in range(2)}
    )
    df["profile"] = "paper"
    (tmp_path / "two" / "s").mkdir(parents=True)
    df.to_csv(tmp_path / "two" / "s" / "runs.csv", index=False)
    r = _paired(
        str(tmp_path / "one"),
        "--also",
        f"{tmp_path / 'two'}@up",
        "--profile",
        "paper",
        "--pairs",
        "b@up:b,a:b@up",
    )
    assert r.returncode == 0, r.stderr
    se = np.std([5.0, 0.0, 1.0], ddof=1) / np.sqrt(3)
    assert f"| b@up - b | +2.00 +- {se:.2f} (tie, n=3) |" in r.stdout, r.stdout
    # a - b@up per change: (1, 2, 3) - (5, 0, 1) = (-4, 2, 2), plus a's outlier's 100 / 3
    se2 = np.std([-4.0, 2.0, 2.0], ddof=1) / np.sqrt(3)
    assert f"| a - b@up | +{100 / 3:.2f} +- {se2:.2f} (holds, n=3) |" in r.stdout, r.stdout
    r = _paired(str(tmp_path / "one"), "--also", "notag", "--profile", "paper", "--pairs", "a:b")
    assert r.returncode == 2 and "DIR@TAG" in r.stderr


def test_paired_bad_input_is_a_clear_error(tmp_path):
    _runs(tmp_path / "s")
    r = _paired(str(tmp_path), "--profile", "nope", "--pairs", "a:b")
    assert r.returncode == 2 and "no profile 'nope'" in r.stderr
    r = _paired(str(tmp_path), "--profile", "paper", "--pairs", "a-b")
    assert r.returncode == 2 and "A:B" in r.stderr
    ab = [str(tmp_path), "--profile", "paper", "--pairs", "a:b"]
    r = _paired(*ab, "--from-iteration", "2", "--to-iteration", "2")
    assert r.returncode == 2 and "must be above" in r.stderr
    r = _paired(*ab, "--from-iteration", "5")
    assert r.returncode == 2 and "no iterations" in r.stderr


def test_paired_across_folders_refuses_other_draws(tmp_path):
    # the same run tables, but the second folder's manifest says another suite seed: the
    # changes it drew are not the first folder's, so pairing by change is an error
    for name, seed in (("one", 0), ("two", 3)):
        _runs(tmp_path / name / "s")
        manifest = {"suite": {"name": "s", "env": "point", "seed": seed, "changes": 3}}
        (tmp_path / name / "s" / "manifest.json").write_text(json.dumps(manifest))
    args = ["--profile", "paper", "--pairs", "a@x:a"]
    r = _paired(str(tmp_path / "one"), "--also", f"{tmp_path / 'two'}@x", *args)
    assert r.returncode == 2 and "seed: 0 vs 3" in r.stderr, r.stderr
    manifest = {"suite": {"name": "s", "env": "point", "seed": 0, "changes": 3}}
    (tmp_path / "two" / "s" / "manifest.json").write_text(json.dumps(manifest))
    r = _paired(str(tmp_path / "one"), "--also", f"{tmp_path / 'two'}@x", *args)
    assert r.returncode == 0 and "| a@x - a | +0.00 +- 0.00" in r.stdout, r.stderr + r.stdout


def test_paired_across_folders_with_fewer_changes_pairs_the_shared_ones(tmp_path):
    # the second folder holds changes 0 and 1 only (a 2-change run of the same suite):
    # b raised by (5, 0)[change]; the pair is over the two changes both have
    _runs(tmp_path / "one" / "s")
    df = make_runs("s", {("b", c, s): 10.0 * c + (5.0, 0.0)[c] for c in range(2) for s in range(2)})
    df["profile"] = "paper"
    (tmp_path / "two" / "s").mkdir(parents=True)
    df.to_csv(tmp_path / "two" / "s" / "runs.csv", index=False)
    for name, n in (("one", 3), ("two", 2)):
        manifest = {"suite": {"name": "s", "env": "point", "seed": 0, "changes": n}}
        (tmp_path / name / "s" / "manifest.json").write_text(json.dumps(manifest))
    r = _paired(
        str(tmp_path / "one"),
        "--also",
        f"{tmp_path / 'two'}@x",
        "--profile",
        "paper",
        "--pairs",
        "b@x:b",
    )
    assert r.returncode == 0, r.stderr
    se = np.std([5.0, 0.0], ddof=1) / np.sqrt(2)
    assert f"| b@x - b | +2.50 +- {se:.2f} (tie, n=2) |" in r.stdout, r.stdout


def test_a_change_is_drawn_the_same_whatever_the_number_of_changes():
    # what lets paired.py pair a 10-change folder with a 20-change one by change
    import dataclasses

    import jax

    from irljax.plan import change_params, pretrain_keys
    from irljax.suites import get_suite

    s = get_suite("nav-II")
    few, many = dataclasses.replace(s, changes=3), dataclasses.replace(s, changes=7)
    for a, b in zip(change_params(few), change_params(many), strict=True):
        for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b), strict=True):
            np.testing.assert_array_equal(np.asarray(x), np.asarray(y)[:3])
    np.testing.assert_array_equal(
        jax.random.key_data(pretrain_keys(few)), jax.random.key_data(pretrain_keys(many))[:3]
    )
