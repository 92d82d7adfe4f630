"""benchmarks/authors_curves.py: reading the authors' stored demo curves out of a git
repository (a work tree or a bare git directory), the tables' score, and clear errors."""

from __future__ import annotations

import pathlib
import subprocess

import authors_curves as ac
import numpy as np
import pandas as pd
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]


def _git(repo, *args):
    subprocess.run(
        ["git", "-C", str(repo), "-c", "user.name=t", "-c", "user.email=t@t", *args],
        check=True,
        capture_output=True,
    )


@pytest.fixture
def repo(tmp_path):
    """A tiny stand-in for irl_cs: reacher_v1 with three curves and a pretraining curve,
    swimmer and hopper with one each; a file outside the layout that must be ignored."""
    r = tmp_path / "irl_cs"
    (r / "output/reacher_v1").mkdir(parents=True)
    (r / "output/swimmer").mkdir(parents=True)
    (r / "output/hopper").mkdir(parents=True)
    (r / "saves/reacher_v1").mkdir(parents=True)
    np.save(r / "output/reacher_v1/random.npy", np.linspace(-17, -15, 20))
    np.save(r / "output/reacher_v1/pretrained.npy", np.full(20, -12.0))
    np.save(r / "output/reacher_v1/priw.npy", np.arange(20.0) - 30)
    np.save(r / "saves/reacher_v1/rewards_pretrained.npy", np.full(20, -15.5))
    np.save(r / "output/swimmer/priw.npy", np.array([[-60.0], [-50.0]]))  # 2-d: raveled
    np.save(r / "output/swimmer/other.npy", np.zeros(3))
    np.save(r / "output/hopper/priw.npy", np.full(4, 150.0))  # the released reward
    _git(r.parent, "init", "-q", str(r))
    _git(r, "add", ".")
    _git(r, "commit", "-qm", "x")
    return r


def test_reads_every_stored_curve_with_our_names(repo):
    curves, commit = ac.read_curves(repo)
    assert len(commit) == 40
    got = set(map(tuple, curves[["domain", "suite", "method"]].drop_duplicates().to_numpy()))
    assert got == {
        ("reacher_v1", "reacher-I", "random"),
        ("reacher_v1", "reacher-I", "pretrained"),
        ("reacher_v1", "reacher-I", "proposed"),  # their priw
        ("reacher_v1", "reacher-I", ac.PRETRAIN),
        ("swimmer", "swimmer", "proposed"),
        ("hopper", "hopper-released", "proposed"),
    }
    prop = curves[(curves.domain == "reacher_v1") & (curves.method == "proposed")]
    np.testing.assert_array_equal(prop["iteration"], np.arange(20))
    np.testing.assert_array_equal(prop["return"], np.arange(20.0) - 30)


def test_bare_git_directory_reads_the_same(repo, tmp_path):
    bare = tmp_path / "bare.git"
    subprocess.run(["git", "clone", "-q", "--bare", str(repo), str(bare)], check=True)
    a, ca = ac.read_curves(repo)
    b, cb = ac.read_curves(bare)
    assert ca == cb
    pd.testing.assert_frame_equal(a, b)


def test_summary_scores_the_mean_over_iterations_beside_the_paper(repo):
    curves, _ = ac.read_curves(repo)
    s = ac.summarise(curves).set_index(["domain", "method"])
    prop = s.loc[("reacher_v1", "proposed")]
    assert prop["mean"] == pytest.approx(np.mean(np.arange(20.0) - 30))
    assert prop["first"] == -30 and prop["last10"] == pytest.approx(np.mean(np.arange(10, 20) - 30))
    assert prop["mean_first100"] == prop["mean"]  # a 20-iteration curve: all of it
    four = ac.summarise(curves, first=4).set_index(["domain", "method"])
    assert four.loc[("reacher_v1", "proposed"), "mean_first4"] == pytest.approx(-28.5)
    assert prop["paper_mean"] == -6.14 and prop["paper_se"] == 0.44  # Table IV, Type I
    assert np.isnan(s.loc[("reacher_v1", ac.PRETRAIN), "paper_mean"])
    assert s.loc[("swimmer", "proposed"), "mean"] == -55.0
    # their Hopper demo uses the released (positive) reward; Table V's Hopper is another
    # reward, so no paper number sits beside it (the report keeps it under hopper-released)
    hop = s.loc[("hopper", "proposed")]
    assert hop["mean"] == 150.0 and np.isnan(hop["paper_mean"])


def test_main_writes_tables_and_errors_clearly(repo, tmp_path, capsys):
    out = tmp_path / "out"
    assert ac.main(["--repo", str(repo), "--out", str(out), "--no-plot"]) == 0
    assert set(p.name for p in out.iterdir()) == {
        "curves.csv.gz",
        "summary.csv",
        "gaps.csv",
        "summary.md",
    }
    assert len(pd.read_csv(out / "curves.csv.gz")) == 20 * 4 + 2 + 4
    md = (out / "summary.md").read_text()
    assert "| Proposed | 20 | -30.00 | -20.50 | -20.50 | -15.50 | -6.14 +- 0.44 |" in md
    assert ac.main(["--repo", str(repo), "--out", str(out), "--no-plot", "--first", "5"]) == 0
    md = (out / "summary.md").read_text()
    assert "| Proposed | 20 | -30.00 | -20.50 | -28.00 | -15.50 | -6.14 +- 0.44 |" in md
    capsys.readouterr()
    assert ac.main(["--repo", str(tmp_path / "nowhere"), "--out", str(tmp_path / "o2")]) == 2
    assert "neither a clone nor a git directory" in capsys.readouterr().err
    assert not (tmp_path / "o2").exists()  # nothing written on bad input
    with pytest.raises(SystemExit):
        ac.main(["--repo", str(repo), "--out", str(tmp_path / "o3"), "--windows", "30,x"])
    assert "--windows" in capsys.readouterr().err and not (tmp_path / "o3").exists()


def test_gaps_are_the_orderings_over_the_first_n_iterations(repo, tmp_path):
    curves, _ = ac.read_curves(repo)
    t = ac.gaps(curves, [10, 50]).set_index(["domain", "first_n"])
    # reacher_v1 runs 20 iterations: window 10, and 50 capped to the whole run (once)
    assert list(t.loc["reacher_v1"].index) == [10, 20]
    r10 = t.loc[("reacher_v1", 10)]
    assert r10["proposed_minus_pretrained"] == pytest.approx(np.mean(np.arange(10.0) - 30) + 12)
    random10 = np.linspace(-17, -15, 20)[:10].mean()
    assert r10["pretrained_minus_random"] == pytest.approx(-12 - random10)
    assert not r10["whole_run"] and t.loc[("reacher_v1", 20), "whole_run"]
    whole = t.loc[("reacher_v1", 20), "proposed_minus_pretrained"]
    assert whole == pytest.approx(np.mean(np.arange(20.0) - 30) + 12)
    # swimmer has Proposed only: both gaps undefined, not zero
    assert (
        t.loc[("swimmer", 2)][["proposed_minus_pretrained", "pretrained_minus_random"]].isna().all()
    )
    assert (
        ac.main(["--repo", str(repo), "--out", str(tmp_path / "o"), "--no-plot", "--windows", "5"])
        == 0
    )
    md = (tmp_path / "o" / "summary.md").read_text()
    assert "| reacher_v1 (`reacher-I`) | 5 | -16.00 | +4.79 |" in md
    assert "| reacher_v1 (`reacher-I`) | 20 (all) | -8.50 | +4.00 |" in md


def test_report_demo_numbers_are_the_committed_summary():
    """irljax.report.paper.AUTHORS_DEMO is what authors_curves.py read off their files
    (benchmarks/results/authors-demo-curves/summary.csv), every curve but pretraining."""
    from irljax.report.paper import AUTHORS_DEMO

    s = pd.read_csv(ROOT / "benchmarks/results/authors-demo-curves/summary.csv")
    s = s[s["method"] != ac.PRETRAIN]
    got = {(r.suite, r.method): r["mean"] for _, r in s.iterrows()}
    want = {(su, m): v for su, d in AUTHORS_DEMO["score"].items() for m, v in d.items()}
    assert got.keys() == want.keys()
    for k, v in want.items():
        assert abs(got[k] - v) <= 0.005, k
    assert "hopper" not in AUTHORS_DEMO["score"]  # released reward: hopper-released only
