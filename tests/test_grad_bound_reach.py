"""benchmarks/grad_bound_reach.py: a gradient bound's first effect must be one iteration
after its first clipped update, and a run never clipped must not change."""

from __future__ import annotations

import grad_bound_reach as gbr
import pandas as pd


def _table(curves):
    """curves: {(method, change): (returns, grad_norms)} -> a tidy run table."""
    rows = []
    for (method, change), (ret, gn) in curves.items():
        for it, (r, g) in enumerate(zip(ret, gn, strict=True)):
            rows.append(dict(suite="reacher-III", env="reacher-III", profile="public-code",
                             method=method, change=change, seed=0, iteration=it,
                             avg_return=float(r), grad_norm=float(g)))  # fmt: skip
    return pd.DataFrame(rows)


FREE = {
    ("proposed", 0): ([-30, -29, -120, -110], [1, 50, 2, 2]),
    ("proposed", 1): ([-30, -28, -27, -26], [1, 2, 3, 4]),
}
BOUNDED = {
    ("proposed", 0): ([-30, -29, -25, -24], [1, 50, 2, 2]),  # clipped at 1, differs at 2
    ("proposed", 1): ([-30, -28, -27, -26], [1, 2, 3, 4]),  # never clipped, the same
}


def test_reach_finds_the_first_clip_and_the_first_difference():
    r = gbr.reach(_table(BOUNDED), _table(FREE), bound=20.0, tol=1e-3)
    r = r.set_index("change")
    assert r.loc[0, "first_clip"] == 1 and r.loc[0, "first_diff"] == 2
    assert pd.isna(r.loc[1, "first_clip"]) and pd.isna(r.loc[1, "first_diff"])
    assert r["ok"].all()


def test_a_difference_without_a_clip_breaks_the_rule(tmp_path, capsys):
    moved = dict(BOUNDED)
    moved[("proposed", 1)] = ([-30, -28, -20, -26], [1, 2, 3, 4])  # changed, never clipped
    r = gbr.reach(_table(moved), _table(FREE), bound=20.0, tol=1e-3).set_index("change")
    assert not r.loc[1, "ok"] and r.loc[0, "ok"]
    # a bound below a norm that did not act: the rule fails for change 1 as well
    r2 = gbr.reach(_table(BOUNDED), _table(FREE), bound=3.5, tol=1e-3).set_index("change")
    assert not r2.loc[1, "ok"]
    for name, curves in (("b", moved), ("f", FREE)):
        d = tmp_path / name / "reacher-III"
        d.mkdir(parents=True)
        _table(curves).to_csv(d / "runs.csv", index=False)
    rc = gbr.main([str(tmp_path / "b"), str(tmp_path / "f"), "--bound", "20"])
    assert rc == 1
    out = capsys.readouterr().out
    assert "1 follow the rule, 1 break it" in out
    assert "updates above the bound: bounded 1, free 1" in out  # the norm of 50 in each
