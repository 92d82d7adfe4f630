"""One MuJoCo adaptation re-run and drawn before/after (irljax.render_run, issue 10):
errors before anything compiles (fast), and on a tiny reacher-I sweep (slow) the HTML
files, their frames and the re-run's scores against the sweep's runs.csv."""

import base64
import json
import re
import zlib

import numpy as np
import pytest

import irljax.train
from irljax.cli import main
from irljax.render_run import render_adaptation
from irljax.report import write_report
from irljax.report.render_pages import report_links
from irljax.store import CheckpointError, manifest_for, save_tree
from irljax.suites import get_suite
from irljax.sweep import run_suite, train_config

TINY = dict(
    changes=1,
    seeds=1,
    iterations=2,
    pretrain_iterations=2,
    batch_episodes=2,
    methods=("pretrained", "proposed"),
    profiles=("modern",),
)
CONFIG = {"horizon": 10, "hidden": (8,)}


def _system_json(text: str) -> dict:
    """The trajectory JSON that brax's template embeds (base64 of zlib)."""
    b64 = re.search(r'var system = "([A-Za-z0-9+/=]+)"', text).group(1)
    return json.loads(zlib.decompress(base64.b64decode(b64)))


def _folder(path, name, **suite_ov):
    """A suite folder holding only its manifest (as a sweep writes it first)."""
    suite = get_suite(name, **suite_ov)
    path.mkdir(parents=True)
    manifest = manifest_for(suite, train_config(suite, **CONFIG), {}, 4)
    (path / "manifest.json").write_text(json.dumps(manifest, default=str))
    return path


def test_errors_come_before_anything_is_compiled(tmp_path, monkeypatch, capsys):
    def no_compile(*a, **k):
        raise AssertionError("compiled before the arguments were checked")

    monkeypatch.setattr(irljax.train, "make_adapt", no_compile)
    nav = _folder(tmp_path / "nav", "nav-I", **{**TINY, "methods": ("pretrained",)})
    with pytest.raises(ValueError, match="navigation suite"):
        render_adaptation(nav)
    assert main(["render", str(nav)]) == 2 and "navigation suite" in capsys.readouterr().err
    with pytest.raises(ValueError, match="not a folder"):
        render_adaptation(tmp_path / "missing")
    with pytest.raises(CheckpointError, match="no manifest.json"):
        render_adaptation(tmp_path)
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "manifest.json").write_text("{not json")
    with pytest.raises(CheckpointError, match="damaged"):
        render_adaptation(tmp_path / "bad")

    rd = _folder(tmp_path / "reacher", "reacher-I", **TINY)
    with pytest.raises(ValueError, match="ran: pretrained, proposed"):
        render_adaptation(rd, method="prpg")
    with pytest.raises(ValueError, match="profile 'paper' is not in this suite"):
        render_adaptation(rd, profile="paper")
    with pytest.raises(ValueError, match=r"change must be an integer in 0\.\.0"):
        render_adaptation(rd, change=1)
    with pytest.raises(ValueError, match=r"seed must be an integer in 0\.\.0"):
        render_adaptation(rd, seed=-1)
    with pytest.raises(ValueError, match=r"iterations must be an integer in 1\.\.2"):
        render_adaptation(rd, iterations=3)
    with pytest.raises(CheckpointError, match="no pretrained policies for change 0"):
        render_adaptation(rd)
    (rd / "pretrain").mkdir()
    with pytest.raises(CheckpointError, match="cannot read pretrained policies"):
        render_adaptation(rd)
    (rd / "pretrain").rmdir()
    save_tree(rd / "pretrain", {"params": {"w": np.zeros((1, 3))}, "avg_return": np.zeros((1, 2))})
    with pytest.raises(CheckpointError, match="do not have this suite's shapes"):
        render_adaptation(rd)
    (tmp_path / "afile").write_text("")
    with pytest.raises(ValueError, match="is a file, not a folder"):
        render_adaptation(rd, out=tmp_path / "afile")
    assert report_links(tmp_path, tmp_path) == []


def test_report_links_point_at_the_rendered_files(tmp_path):
    run = tmp_path / "results" / "reacher-I" / "render" / "modern_proposed_change0_seed0_iters1of5"
    run.mkdir(parents=True)
    info = {
        "suite": "reacher-I",
        "profile": "modern",
        "method": "proposed",
        "change": 0,
        "seed": 0,
        "iterations": 1,
        "sweep_iterations": 5,
        "before": {"file": "before.html", "return": -3.0},
        "after": {"file": "after_iters1of5.html", "return": -2.5},
    }
    (run / "render.json").write_text(json.dumps(info))
    (run.parent / "broken").mkdir()
    (run.parent / "broken" / "render.json").write_text("{")  # skipped, not an error
    (text,) = report_links(tmp_path / "results", tmp_path / "report")
    where = "../results/reacher-I/render/modern_proposed_change0_seed0_iters1of5"
    assert f"[after]({where}/after_iters1of5.html)" in text
    assert f"[index]({where}/index.html)" in text
    assert "1 of 5 iterations" in text and "-3 -> -2.5" in text
    # a suite folder as the root finds the same run
    text = "".join(report_links(run.parents[1], run.parents[1]))
    assert "(render/modern_proposed_change0_seed0_iters1of5/index.html)" in text


@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    out = tmp_path_factory.mktemp("render") / "reacher-I"
    suite = get_suite("reacher-I", **TINY)
    res = run_suite(suite, out, config_overrides=CONFIG, progress=False, measure_latency=False)
    return out, res


@pytest.mark.slow
def test_render_reproduces_the_sweeps_run_and_writes_the_viewer(swept):
    out, res = swept
    r = render_adaptation(out, method="proposed")
    assert r.out == out / "render" / "modern_proposed_change0_seed0"
    assert (r.before.name, r.after.name) == ("before.html", "after.html")
    i = res.labels.index(("modern", "proposed"))
    np.testing.assert_allclose(r.curve, res.avg_return[i], rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(r.curve, r.recorded, rtol=1e-4, atol=1e-4)  # runs.csv: 5 digits
    assert r.frames == CONFIG["horizon"]
    for path in (r.before, r.after):
        d = _system_json(path.read_text())
        assert len(d["states"]["x"]) == CONFIG["horizon"]
        assert set(d["geoms"]) >= {"body0", "body1", "fingertip", "target"}
    first = [_system_json(p.read_text())["states"]["x"][0]["pos"] for p in (r.before, r.after)]
    np.testing.assert_allclose(first[0], first[1])  # the same reset for both policies
    index = r.index.read_text()
    assert 'href="before.html"' in index and 'href="after.html"' in index
    assert f"{r.before_return:.4g}" in index and f"{r.after_return:.4g}" in index
    info = json.loads((r.out / "render.json").read_text())
    assert info["after"]["return"] == pytest.approx(r.after_return)

    # a quick look: the sweep's first iteration, and the name says it is shortened
    q = render_adaptation(out, method="proposed", iterations=1)
    assert q.out.name.endswith("_iters1of2") and q.after.name == "after_iters1of2.html"
    np.testing.assert_allclose(q.curve, res.avg_return[i][:1], rtol=1e-5, atol=1e-5)
    assert q.before_return == pytest.approx(r.before_return)
    links = "".join(report_links(out.parent, out.parent))
    assert "(reacher-I/render/modern_proposed_change0_seed0/after.html)" in links
    assert "after_iters1of2.html" in links
    tables = write_report(out)["tables"].read_text()
    assert "(render/modern_proposed_change0_seed0/after.html)" in tables
