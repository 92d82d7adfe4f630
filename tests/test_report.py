"""Report statistics and files on small synthetic results (no training)."""

import json
import math

import numpy as np
import pandas as pd
import pytest

from irljax import report


def make_runs(suite, scores, iterations=3, diverged=()):
    """Tidy runs.csv rows where run (method, change, seed) returns a constant per
    iteration, except that it alternates +-1 around it (mean over iterations unchanged
    for an even count; for odd counts the last value is the constant)."""
    rows = []
    for (method, change, seed), value in scores.items():
        bad = (method, change, seed) in diverged
        for it in range(iterations):
            wiggle = 0.0 if iterations % 2 and it == iterations - 1 else (-1.0) ** it
            r = np.nan if bad and it == iterations - 1 else value + wiggle
            rows.append(
                dict(
                    suite=suite,
                    env=suite,
                    method=method,
                    change=change,
                    seed=seed,
                    iteration=it,
                    avg_return=r,
                    behaviour=0,
                    finite=not (bad and it == iterations - 1),
                    diverged_run=bad,
                )
            )
    return pd.DataFrame(rows)


def test_mean_se_hand_values():
    m, s = report.mean_se([1.0, 2.0, 3.0, 4.0])
    assert m == pytest.approx(2.5)
    # std(ddof=1) = sqrt(5/3); / sqrt(4)
    assert s == pytest.approx(math.sqrt(5.0 / 3.0) / 2.0)
    assert report.mean_se([7.0]) == (7.0, 0.0)
    m, s = report.mean_se([])
    assert math.isnan(m) and math.isnan(s)


def test_cell_mean_over_seeds_then_changes():
    # change 0: seeds -10, -12 -> -11; change 1: seeds -20, -22 -> -21
    scores = {
        ("proposed", 0, 0): -10.0,
        ("proposed", 0, 1): -12.0,
        ("proposed", 1, 0): -20.0,
        ("proposed", 1, 1): -22.0,
    }
    df = make_runs("nav-I", scores, iterations=4)
    runs = report.run_scores(df)
    assert runs["score"].tolist() == pytest.approx([-10, -12, -20, -22])
    cell = report.cell_stats(df).loc[("modern", "nav-I", "proposed")]
    assert cell["mean"] == pytest.approx(-16.0)
    # s.e. of {-11, -21}: std(ddof=1) = sqrt(50), / sqrt(2) = 5
    assert cell["se"] == pytest.approx(5.0)
    assert cell["n_changes"] == 2 and cell["n_diverged"] == 0


def test_diverged_runs_are_excluded_and_counted():
    scores = {
        ("iw", 0, 0): -10.0,
        ("iw", 0, 1): -1000.0,  # diverged: must not pull the mean
        ("iw", 1, 0): -20.0,
        ("iw", 1, 1): -20.0,
    }
    df = make_runs("nav-I", scores, iterations=4, diverged={("iw", 0, 1)})
    cell = report.cell_stats(df).loc[("modern", "nav-I", "iw")]
    assert cell["mean"] == pytest.approx(-15.0)  # changes -10 and -20
    assert cell["n_diverged"] == 1
    text = report.tables.format_cell(cell["mean"], cell["se"], int(cell["n_diverged"]))
    assert text == "-15.00 +- 5.00 (1 diverged)"
    curves = report.seed_mean_curves(df)[("modern", "nav-I", "iw")]
    assert np.isfinite(curves).all() and curves.shape == (2, 4)
    # a non-finite return without the flag also marks the run diverged
    df2 = df.assign(diverged_run=False)
    assert report.cell_stats(df2).loc[("modern", "nav-I", "iw"), "n_diverged"] == 1
    # all runs diverged: no value, still counted
    df3 = make_runs("nav-I", {("iw", 0, 0): -1.0}, iterations=2, diverged={("iw", 0, 0)})
    c3 = report.cell_stats(df3).loc[("modern", "nav-I", "iw")]
    assert (
        report.tables.format_cell(c3["mean"], c3["se"], int(c3["n_diverged"])) == "- (1 diverged)"
    )


def test_convergence_criterion():
    # rises linearly from -10 to 0 over iterations 0..19, then flat: r[n] - r[n-10] < 1e-2
    # first holds when r[n-10] is already 0, i.e. n - 10 = 19.
    curve = np.concatenate([np.linspace(-10.0, 0.0, 20), np.zeros(30)])
    assert report.stats.convergence_iteration(curve) == 29
    # a gain of exactly 0.1 per 10 iterations never meets the criterion -> J
    never = np.arange(60) * 0.01
    assert report.stats.convergence_iteration(never) == 60
    # already flat: the first admissible iteration
    assert report.stats.convergence_iteration(np.full(40, -5.0)) == 10
    # too short to test
    assert report.stats.convergence_iteration(np.zeros(8)) == 8
    curves = {("modern", "nav-I", "proposed"): np.stack([curve, never[:50]])}
    conv = report.stats.convergence_stats(curves).loc[("modern", "nav-I", "proposed")]
    assert conv["iter_mean"] == pytest.approx((29 + 50) / 2)
    assert conv["n_not_converged"] == 1


def test_bootstrap_ci_contains_mean_and_shrinks():
    rng = np.random.default_rng(0)
    small = rng.normal(-20.0, 5.0, size=(5, 30))
    large = rng.normal(-20.0, 5.0, size=(80, 30))
    m_s, lo_s, hi_s = report.bootstrap_ci(small)
    m_l, lo_l, hi_l = report.bootstrap_ci(large)
    np.testing.assert_allclose(m_s, small.mean(0))
    assert np.all(lo_s <= m_s) and np.all(m_s <= hi_s)
    assert np.all(lo_l <= m_l) and np.all(m_l <= hi_l)
    assert np.mean(hi_l - lo_l) < 0.5 * np.mean(hi_s - lo_s)
    # fixed seed: reproducible
    np.testing.assert_array_equal(report.bootstrap_ci(small)[1], lo_s)
    # one change: no spread
    m1, lo1, hi1 = report.bootstrap_ci(small[:1])
    np.testing.assert_array_equal(lo1, m1)
    np.testing.assert_array_equal(hi1, m1)


def test_bold_marks_the_highest():
    scores = {}
    for m, v in [("random", -60.0), ("pretrained", -25.0), ("prpg", -62.0), ("proposed", -14.0)]:
        for c in range(2):
            scores[(m, c, 0)] = v + c
    cells = report.cell_stats(make_runs("nav-I", scores, iterations=2)).xs(
        "modern", level="profile"
    )
    table = report.tables.score_table(cells, report.GROUPS["navigation"], report.paper.MAIN_METHODS)
    lines = {line.split(" | ")[0].strip("| "): line for line in table.splitlines()}
    assert "**-13.50 +- 0.50**" in lines["Proposed"]
    for other in ("Random", "Pretrained", "PRPG"):
        assert "**" not in lines[other]
    # the paper's number sits beside ours; absent suites are "-"
    assert "-14.32 +- 0.43" in lines["Proposed"]
    assert lines["Random"].count("| - |") == 2
    # the authors' stored demo trial (one change) sits after the paper's, per suite
    header = table.splitlines()[0]
    assert "| Type I (paper) | Type I (authors' demo) | Type II (ours) |" in header
    assert "| -14.32 +- 0.43 | -29.43 |" in lines["Proposed"]
    assert "| -27.70 |" in lines["Proposed"] and "| -41.20 |" in lines["Proposed"]
    # RWR: their repository stores no RWR curve, so no demo column
    rwr = report.tables.score_table(cells, report.GROUPS["navigation"], ("rwr1", "rwr2"))
    assert "authors' demo" not in rwr


def test_load_results_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="no runs.csv"):
        report.load_results(tmp_path)
    with pytest.raises(FileNotFoundError):
        report.load_results(tmp_path / "missing")


def _write_suite(root, suite, scores, iterations, changes, seeds):
    d = root / suite
    d.mkdir(parents=True)
    make_runs(suite, scores, iterations).to_csv(d / "runs.csv", index=False)
    summary = {
        "suite": suite,
        "runs": len(scores),
        "wall_seconds": 1.0,
        "env_steps_per_second": 1e6,
        "diverged_runs": 0,
        "seconds_per_iteration_single_run": 0.002,
        "device_kind": "TestChip 9000",
        "platform": "cpu",
    }
    (d / "summary.json").write_text(json.dumps(summary))


def test_write_report_synthetic(tmp_path):
    rng = np.random.default_rng(1)
    base = {
        "random": -60,
        "pretrained": -25,
        "prpg": -62,
        "proposed": -14,
        "rwr1": -30,
        "pr": -20,
        "iw": -18,
    }
    for suite in ("nav-I", "nav-II"):
        scores = {
            (m, c, s): v + rng.normal() for m, v in base.items() for c in range(3) for s in range(2)
        }
        _write_suite(tmp_path / "res", suite, scores, iterations=30, changes=3, seeds=2)
    out = tmp_path / "out"
    paths = report.write_report(tmp_path / "res", out)
    assert paths["tables"] == out / "tables.md"
    text = paths["tables"].read_text()
    for name in ("fig5", "fig6", "fig7", "fig8"):
        assert paths[name].is_file() and paths[name].stat().st_size > 1000
        assert paths[name].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    for absent in ("fig9", "fig10", "fig_variants"):
        assert absent not in paths
    assert not list(out.glob("*.tmp"))
    assert "TestChip 9000" in text
    assert "## Table I:" in text and "## Table II:" in text and "## Table III:" in text
    assert "ablation" in text
    assert "Table IV" not in text and "Table V" not in text
    assert "Reduced configuration" in text and "3 changes x 2 seeds x 30 iterations" in text
    cells = report.cell_stats(report.load_results(tmp_path / "res"))
    c = cells.loc[("modern", "nav-I", "proposed")]
    ours = report.tables.format_cell(c["mean"], c["se"])
    table1 = text.split("## Table I:")[1].split("\n## ")[0]
    assert f"**{ours}**" in table1


def test_final_table_uses_only_the_last_iterations():
    # method A: -100 for 15 iterations then -1 for the last 10; B: -10 throughout
    rows = []
    for method, curve in {
        "pretrained": [-100.0] * 15 + [-1.0] * 10,
        "random": [-10.0] * 25,
    }.items():
        for change in range(2):
            for it, r in enumerate(curve):
                rows.append(
                    dict(
                        suite="nav-I",
                        env="nav-I",
                        method=method,
                        change=change,
                        seed=0,
                        iteration=it,
                        avg_return=r,
                        behaviour=0,
                        finite=True,
                        diverged_run=False,
                    )
                )
    df = pd.DataFrame(rows)
    text = report.tables.final_table(df, report.GROUPS["navigation"])
    assert "| **-1.00 +- 0.00** |" in text  # pretrained ends best
    assert "-10.00 +- 0.00" in text
    assert report.tables.final_table(df, report.GROUPS["reacher"]) is None


def test_partial_change_files_are_loaded(tmp_path):
    d = tmp_path / "nav-I"
    d.mkdir()
    for c in (0, 1):
        make_runs("nav-I", {("pretrained", c, 0): -5.0 - c}).to_csv(
            d / f"runs_changes_{c}.csv", index=False
        )
    df = report.load_results(tmp_path)
    assert sorted(df["change"].unique()) == [0, 1] and len(df) == 6


def test_pretraining_shorter_than_the_profile_is_named(tmp_path):
    """A run that pretrained for fewer iterations than its profile states (session 13:
    200 against the authors' 500 moves Reacher II's Pretrained by +34) is a reduced
    configuration, read from summary.json or, for older folders, from manifest.json."""
    scores = {
        (m, c, 0): v for m, v in {"random": -130, "pretrained": -50}.items() for c in range(20)
    }
    root = tmp_path / "res"
    for suite, n in (("reacher-II", 200), ("reacher-III", 500)):
        d = root / suite
        d.mkdir(parents=True)
        df = make_runs(suite, scores, iterations=500).assign(profile="public-code")
        df.to_csv(d / "runs.csv", index=False)
        (d / "summary.json").write_text(json.dumps({"suite": suite}))  # an older summary
        manifest = {
            "suite": {
                "name": suite,
                "pretrain_iterations": n if suite == "reacher-II" else None,  # None: own
                "profiles": ["public-code"],
                "suite_kind": "mujoco-reacher",
            }
        }
        (d / "manifest.json").write_text(json.dumps(manifest))
    sm = report.load_summaries(root)
    assert sm["reacher-II"]["pretrain_iterations"] == {"public-code": 200}
    assert sm["reacher-III"]["pretrain_iterations"] == {"public-code": 500}
    assert sm["reacher-II"]["pretrain_iterations_own"] == {"public-code": 500}
    text = report.write_report(root, tmp_path / "out")["tables"].read_text()
    table4 = text.split("## Table IV")[1].split("\n## ")[0]
    assert "reacher-II pretrained 200 iterations (500 in `public-code`)" in table4
    assert "reacher-III pretrained" not in table4  # its own length: not reduced by it
    assert "| pretraining iterations |" in text and "| 200 |" in text
    # a summary that records the length (new runs) wins over the manifest; at the
    # profile's own length, 20 changes x 5 seeds would not be reduced by pretraining
    new = {"suite": "reacher-II", "pretrain_iterations": {"public-code": 500}}
    (root / "reacher-II/summary.json").write_text(json.dumps(new))
    assert report.tables.short_pretraining(report.load_summaries(root)["reacher-II"]) == {}
    assert report.tables.pretrain_text({"pretrain_iterations": {"a": 1, "b": 2}}) == "a 1, b 2"
    assert report.tables.pretrain_text({}) == "-"
    # the sweep's own rule, read back: a profile this version does not know keeps a
    # fixed length and has no own one; null means each known profile's own length
    from irljax.report.load import _manifest_pretrain

    suite = {"name": "reacher-II", "suite_kind": "mujoco-reacher"}
    fixed = {"suite": {**suite, "pretrain_iterations": 200, "profiles": ["paper", "gone"]}}
    assert _manifest_pretrain(fixed) == ({"paper": 200, "gone": 200}, {"paper": 500})
    own = {"suite": {**suite, "pretrain_iterations": None, "profiles": ["paper", "gone"]}}
    assert _manifest_pretrain(own) == ({"paper": 500}, {"paper": 500})
    assert _manifest_pretrain(None) == ({}, {})


def test_user_overrides_are_stated_in_the_report(tmp_path):
    """A run made with `--set` / `--env-set` (session 15: max_grad_norm=20 on Reacher III)
    must say so above its tables, or they read as the profile's own numbers."""
    scores = {(m, c, 0): v for m, v in {"random": -70, "pretrained": -20}.items() for c in range(3)}
    root = tmp_path / "res"
    for suite, method_ov, env_ov in (
        ("reacher-III", {"max_grad_norm": 20.0}, {"ctrl_cost": 0.5}),
        ("reacher-II", {}, {}),
    ):
        d = root / suite
        d.mkdir(parents=True)
        make_runs(suite, scores).assign(profile="public-code").to_csv(d / "runs.csv", index=False)
        (d / "summary.json").write_text(json.dumps({"suite": suite}))
        manifest = {"suite": {"name": suite}, "method_overrides": method_ov,
                    "env_overrides": env_ov}  # fmt: skip
        (d / "manifest.json").write_text(json.dumps(manifest))
    (root / "reacher-II/manifest.json").write_text("{not json")  # unreadable: no line
    sm = report.load_summaries(root)
    assert sm["reacher-III"]["overrides"] == {"max_grad_norm": 20.0, "env.ctrl_cost": 0.5}
    assert "overrides" not in sm["reacher-II"]
    text = report.write_report(root, tmp_path / "out")["tables"].read_text()
    head = text.split("## ")[0]
    assert "**Overrides** (reacher-III" in head and "`max_grad_norm=20`" in head
    assert "`env.ctrl_cost=0.5`" in head and "(reacher-II," not in head


def test_software_versions_are_stated_and_a_difference_is_flagged(tmp_path):
    """Sessions computed under other MuJoCo / JAX versions may differ in float rounding
    (RESULTS 3, session 20): the report header names the versions, and flags a mix."""
    from irljax.report.tables import software_lines

    a = {"python": "3.11.9", "jax": "0.10.2", "mujoco": "4.2.0", "brax": "absent"}
    b = {**a, "mujoco": "4.1.0"}
    assert software_lines({"s": {}}) == []  # summaries from before versions were kept
    one = {"sessions": [{"software": a}, {"software": a}]}
    assert software_lines({"s": one, "t": one}) == [
        "Software: python 3.11.9, jax 0.10.2, mujoco 4.2.0."
    ]
    (line,) = software_lines({"s": one, "t": {"sessions": [{"software": a}, {"software": b}]}})
    assert line.startswith("**Software differs between sessions**")
    assert "mujoco 4.2.0 (s, t)" in line and "mujoco 4.1.0 (t)" in line
    # a merged folder whose sessions recorded nothing is counted, not passed over
    (line,) = software_lines({"s": one, "u": {"sessions": [{"wall_seconds": 1.0}]}})
    assert (
        line == "Software: python 3.11.9, jax 0.10.2, mujoco 4.2.0 (1 session of u recorded none)."
    )
    # and the report's header carries it
    scores = {(m, c, 0): v for m, v in {"random": -70, "pretrained": -20}.items() for c in range(3)}
    d = tmp_path / "res" / "reacher-I"
    d.mkdir(parents=True)
    make_runs("reacher-I", scores).to_csv(d / "runs.csv", index=False)
    (d / "summary.json").write_text(json.dumps({"suite": "reacher-I", **one}))
    text = report.write_report(tmp_path / "res", tmp_path / "out")["tables"].read_text()
    assert "Software: python 3.11.9, jax 0.10.2, mujoco 4.2.0." in text.split("## ")[0]


def test_merged_summary_takes_the_pretraining_length_of_a_folder_that_pretrained():
    """A root of Random alone pretrains nothing; the Pretrained rows merged from another
    folder were pretrained 500 iterations, which the runs table must say (session 20)."""
    from irljax.report.tables import merge_summaries, pretrain_text

    df = pd.DataFrame({"suite": "s", "profile": "paper", "method": ["random", "pretrained"],
                       "change": 0, "seed": 0, "diverged_run": False})  # fmt: skip
    root = {"s": {"pretrain_iterations": {}, "sessions": [{"software": {"jax": "1"}}]}}
    other = {"s": {"pretrain_iterations": {"paper": 500}, "sessions": [{"wall_seconds": 1}]}}
    out = merge_summaries(df, [root, other])["s"]
    assert out["pretrain_iterations"] == {"paper": 500} and pretrain_text(out) == "500"
    assert out["sessions"] == [{"software": {"jax": "1"}}, {"wall_seconds": 1}]
    # the root's own length wins where it pretrained
    root["s"]["pretrain_iterations"] = {"paper": 200}
    assert merge_summaries(df, [root, other])["s"]["pretrain_iterations"] == {"paper": 200}


def test_nonfinite_pretraining_span_per_profile():
    # the report names, per profile, the first to the last first-non-finite iteration
    from irljax.report.tables import iteration_span, pretraining_lines

    assert iteration_span([7, 3, 5]) == "3-7" and iteration_span([4, 4]) == "4"
    bad = [
        {"profile": "paper", "change": 0, "first_nonfinite_iteration": 7},
        {"profile": "paper", "change": 2, "first_nonfinite_iteration": 3},
        {"profile": "modern", "change": 1, "first_nonfinite_iteration": 4},
    ]
    (line,) = [x for x in pretraining_lines({"reacher-I": {"pretrain_nonfinite": bad}}) if x]
    assert "3 pretrained policies are not finite (`paper`: 2, first non-finite return " in line
    assert "at iteration 3-7; `modern`: 1, first non-finite return at iteration 4)" in line
    assert pretraining_lines({"reacher-I": {"pretrain_nonfinite_policies": 2}})[1].startswith(
        "**Pretraining diverged** (reacher-I): 2 pretrained policies are not finite; "
    )  # an older summary: the count alone
