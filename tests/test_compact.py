"""benchmarks/compact.py: suites found by any run-table form (csv, csv.gz, parquet), the
per-run scores it writes, and diagnostics of other suites kept."""

from __future__ import annotations

import compact
import numpy as np
import pandas as pd
from test_report import make_runs


def _runs(suite):
    scores = {
        (m, c, 0): v + c for m, v in (("pretrained", -20.0), ("proposed", -10.0)) for c in range(3)
    }
    df = make_runs(suite, scores, iterations=4)
    df["profile"] = "paper"
    df["behaviour_return"] = df["avg_return"]
    df["grad_norm"], df["ess"] = 1.0, 50.0
    df.loc[(df.method == "proposed") & (df.iteration == 0), "behaviour"] = 1  # relaxed once
    return df


def test_compacts_csv_gz_and_keeps_other_suites_diagnostics(tmp_path):
    root, out = tmp_path / "root", tmp_path / "out"
    (root / "hopper").mkdir(parents=True)
    (root / "swimmer").mkdir()
    _runs("hopper").to_csv(root / "hopper/runs.csv.gz", index=False)  # the packed form
    _runs("swimmer").to_csv(root / "swimmer/runs.csv", index=False)
    assert compact.main([str(root), str(out)]) == 0
    s = pd.read_csv(out / "hopper/scores.csv.gz")
    assert len(s) == 6
    got = s.set_index(["method", "change"])["score"]
    np.testing.assert_allclose(got[("proposed", 2)], -8.0)
    np.testing.assert_allclose(got[("pretrained", 0)], -20.0)
    d = pd.read_csv(out / "relaxation_diagnostics.csv")
    assert set(d["suite"]) == {"hopper", "swimmer"}
    # compact hopper alone again: swimmer's diagnostics stay, hopper's are not doubled
    (root / "swimmer/runs.csv").unlink()
    (root / "swimmer").rmdir()
    assert compact.main([str(root), str(out)]) == 0
    d = pd.read_csv(out / "relaxation_diagnostics.csv")
    assert sorted(d["suite"]) == ["hopper", "swimmer"]


def test_errors_on_a_folder_without_runs(tmp_path, capsys):
    assert compact.main([str(tmp_path), str(tmp_path / "out")]) == 2
    assert "no <suite>/runs.csv" in capsys.readouterr().err
    assert compact.main([str(tmp_path / "missing"), str(tmp_path / "out")]) == 2
    assert not (tmp_path / "out").exists()
