"""benchmarks/per_change.py: one-update collapses found where a run's return falls."""

from __future__ import annotations

import pandas as pd
import per_change as pc


def _runs():
    rows = []
    for method, change, curve in (
        ("proposed", 0, [-30, -29, -120, -110]),  # one collapse at iteration 2
        ("proposed", 1, [-30, -70, -71, -72]),  # a fall of 40: not more than 50
        ("pretrained", 0, [-30, -28, -27, -26]),
    ):
        for it, r in enumerate(curve):
            rows.append(dict(profile="public-code", method=method, change=change, seed=0,
                             iteration=it, avg_return=float(r), grad_norm=float(it)))  # fmt: skip
    # rows out of iteration order: the fall is taken within a run, in iteration order
    return pd.DataFrame(rows).sample(frac=1.0, random_state=0)


def test_collapses_are_falls_within_a_run(capsys, tmp_path):
    c = pc.collapses(_runs(), 50)
    assert c[["method", "change", "iteration"]].values.tolist() == [["proposed", 0, 2]]
    assert c["fall"].tolist() == [-91.0]
    assert len(pc.collapses(_runs(), 30)) == 2  # the fall of 40 counts at 30
    d = tmp_path / "reacher-III"
    d.mkdir()
    _runs().assign(suite="reacher-III", env="reacher-III").to_csv(d / "runs.csv", index=False)
    pc.main([str(d), "--methods", "pretrained,proposed", "--collapse", "50"])
    out = capsys.readouterr().out
    assert "changes with a collapse: {'public-code/proposed': 1}" in out
