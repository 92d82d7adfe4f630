"""benchmarks/pretrain_curves.py: where a suite folder's pretraining broke."""

from __future__ import annotations

import json

import numpy as np
import pretrain_curves as pcu
import pytest

from irljax.store import save_tree


def _folder(tmp_path, curves, profiles=("paper",), changes=2):
    d = tmp_path / "reacher-III"
    d.mkdir()
    manifest = {"suite": {"profiles": list(profiles), "changes": changes}}
    (d / "manifest.json").write_text(json.dumps(manifest))
    save_tree(d / "pretrain", {"params": {"w": np.zeros((len(curves), 2), np.float32)},
                               "avg_return": np.asarray(curves, np.float32)})  # fmt: skip
    return d


def test_first_nonfinite_iteration_per_profile_and_change(tmp_path, capsys):
    ok = np.linspace(-100.0, -20.0, 12)
    broke = ok.copy()
    broke[7:] = np.nan
    d = _folder(tmp_path, [ok, broke, np.full(12, np.nan), ok], profiles=("paper", "modern"))
    rows = pcu.curve_rows(d)
    assert [(r["profile"], r["change"]) for r in rows] == [
        ("paper", 0), ("paper", 1), ("modern", 0), ("modern", 1)
    ]  # fmt: skip
    assert rows[0]["first_nonfinite_iteration"] is None
    assert rows[0]["last10"] == pytest.approx(float(ok[-10:].mean()))
    assert rows[1]["first_nonfinite_iteration"] == 7 and rows[1]["lowest"] == -100.0
    assert rows[2] == {"profile": "modern", "change": 0, "trained": False}
    out = tmp_path / "t.md"
    pcu.main([str(d), "--out", str(out)])
    text = capsys.readouterr().out
    assert "| paper | 1 | -100.0 | - | -100.0 | 7 |" in text
    assert "1 of 3 pretrained policies are not finite." in text and out.read_text() == text


def test_a_folder_that_does_not_match_is_a_clear_error(tmp_path, capsys):
    d = _folder(tmp_path, [np.zeros(5)] * 3)  # 3 curves, the manifest wants 1 x 2
    with pytest.raises(SystemExit) as e:
        pcu.main([str(d)])
    assert e.value.code == 2
    assert "3 pretraining curves, the manifest's 1 profiles x 2 changes want 2" in (
        capsys.readouterr().err
    )
