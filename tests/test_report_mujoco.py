"""The MuJoCo report (Tables IV-V, Figs. 9-10 with the paper's scores marked) on a tiny
fake results folder (no training)."""

import json

import numpy as np
import pandas as pd
import pytest

from irljax import report
from irljax.report import figures

PROFILE_METHODS = {
    "paper": ("random", "pretrained", "prpg", "proposed", "proposed-ref"),
    "public-code": ("random", "pretrained", "prpg", "proposed"),
}
LEVEL = {"random": -20.0, "pretrained": -12.0, "prpg": -19.0, "proposed": -8.0}


def fake_suite(root, suite, iterations=6, changes=2, gz=False):
    """Runs whose return rises linearly by 1 per iteration from a method's level plus
    the change index: the all-iteration score of (method, change) is level + change +
    (iterations - 1) / 2."""
    rows = []
    for profile, methods in PROFILE_METHODS.items():
        for m in methods:
            level = LEVEL.get(m, -10.0)
            for c in range(changes):
                for it in range(iterations):
                    rows.append(
                        dict(
                            suite=suite,
                            env=suite,
                            profile=profile,
                            method=m,
                            change=c,
                            seed=0,
                            iteration=it,
                            avg_return=level + c + it,
                            behaviour_return=level + c + it,
                            behaviour=0,
                            finite=True,
                            diverged_run=False,
                        )
                    )
    d = root / suite
    d.mkdir(parents=True)
    df = pd.DataFrame(rows)
    df.to_csv(d / ("runs.csv.gz" if gz else "runs.csv"), index=False)
    (d / "summary.json").write_text(
        json.dumps({"suite": suite, "runs": len(df) // iterations, "device_kind": "Fake"})
    )
    return df


def test_score_marks_are_the_tables_numbers_beside_the_papers():
    curves = {
        ("paper", "reacher-I", "proposed"): np.array([[1.0, 3.0], [5.0, 7.0]]),
        ("paper", "reacher-I", "proposed-ref"): np.array([[0.0, 0.0]]),
        ("paper", "reacher-I", "random"): np.zeros((0, 2)),  # every seed diverged
    }
    marks = figures.score_marks(curves, "paper", "reacher-I", figures.MUJOCO_METHODS)
    assert marks == [("proposed", 4.0, -6.14), ("proposed-ref", 0.0, None)]
    # Table V prints no PRPG for Hopper
    curves = {("public-code", "hopper", "prpg"): np.ones((3, 4))}
    assert figures.score_marks(curves, "public-code", "hopper", ("prpg",)) == [("prpg", 1.0, None)]


def test_mujoco_report_tables_and_figures(tmp_path):
    res = tmp_path / "res"
    for suite in ("reacher-I", "reacher-III"):
        fake_suite(res, suite)
    fake_suite(res, "hopper", gz=True)  # the packed copy gpu_mujoco.sh brings back
    out = tmp_path / "out"
    paths = report.write_report(res, out)
    for name in ("fig9", "fig10"):
        assert paths[name].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert paths[name].stat().st_size > 1000
    for absent in ("fig5", "fig8"):
        assert absent not in paths
    text = paths["tables"].read_text()
    t4 = text.split("## Table IV:")[1].split("\n## ")[0]
    t5 = text.split("## Table V:")[1].split("\n## ")[0]
    # the reference-code row only under the profile that ran it
    paper_block = t4.split("### Profile `paper`")[1].split("### Profile")[0]
    public_block = t4.split("### Profile `public-code`")[1].split("\n\nOurs:")[0]
    assert "| Proposed (reference code) |" in paper_block
    assert "| Proposed (reference code) |" not in public_block
    # our score next to the paper's: proposed on reacher-I = -8 + mean(0, 1) + 2.5
    assert "-5.00 +- 0.50" in paper_block and "-6.14 +- 0.44" in paper_block
    # columns beyond the paper's suites only where they have data
    assert "(wide) (ours)" not in t4 and "(released reward) (ours)" not in t5
    assert "Hopper (ours)" in t5


def test_optional_suites_get_columns_when_present(tmp_path):
    res = tmp_path / "res"
    fake_suite(res, "hopper")
    fake_suite(res, "hopper-released")
    text = report.write_report(res, tmp_path / "out")["tables"].read_text()
    t5 = text.split("## Table V:")[1].split("\n## ")[0]
    assert "Hopper (released reward) (ours)" in t5
    assert "Suites not in any paper table" not in text


def test_mujoco_figures_need_the_papers_methods(tmp_path):
    """A folder with only proposed-ref on Reacher draws no Fig. 9 (the paper's four
    define it), and plotting with marks writes nothing when there are no curves."""
    curves = {("paper", "reacher-I", "proposed-ref"): np.zeros((2, 3))}
    got = figures.write_figures(curves, {}, tmp_path)
    assert "fig9" not in got
    assert not figures.plot_figure(
        {}, {"reacher-I": "Type I"}, figures.MUJOCO_METHODS, tmp_path / "x.png", marks=True
    )


@pytest.mark.parametrize("suffix", ["runs.csv.gz"])
def test_packed_run_table_is_read(tmp_path, suffix):
    df = fake_suite(tmp_path, "swimmer", gz=True)
    got = report.load_results(tmp_path)
    assert len(got) == len(df) and set(got["suite"]) == {"swimmer"}


def _only(root, suite, methods, manifest):
    """fake_suite's public-code runs of ``methods`` alone, with a manifest."""
    df = fake_suite(root, suite)
    keep = df[(df.profile == "public-code") & df.method.isin(methods)]
    keep.to_csv(root / suite / "runs.csv", index=False)
    (root / suite / "manifest.json").write_text(json.dumps(manifest))


def test_report_merges_a_method_run_in_another_folder_and_says_from_where(tmp_path):
    """--also: PRPG run on its own (with a --set) joins the Table IV of the other methods'
    folder; the header names each folder, its methods and its overrides; a method in two
    folders, or folders drawn with other changes, is a clear error."""
    from irljax.cli import main
    from irljax.report.load import ResultsError

    suite = {"name": "reacher-I", "env": "reacher", "seed": 0, "changes": 2}
    one, two = tmp_path / "one", tmp_path / "two"
    _only(one, "reacher-I", ("random", "pretrained", "proposed"), {"suite": suite})
    ov = {"suite": suite, "method_overrides": {"max_grad_norm": 20.0}}
    _only(two, "reacher-I", ("prpg",), ov)

    def prpg_row(text):
        block = text.split("## Table IV:")[1].split("### Profile `public-code`")[1]
        return next(line for line in block.splitlines() if line.startswith("| PRPG |"))

    alone = report.write_report(one, tmp_path / "a")["tables"].read_text()
    assert prpg_row(alone).split("|")[2].strip() == "-"
    assert "Merged from" not in alone
    assert main(["report", str(one), "--out", str(tmp_path / "b"), "--also", str(two)]) == 0
    text = (tmp_path / "b" / "tables.md").read_text()
    # PRPG on reacher-I: -19 + mean(change 0, 1) + mean(iterations 0..5) = -16.00 +- 0.50
    assert prpg_row(text).split("|")[2].strip() == "-16.00 +- 0.50"
    assert f"- reacher-I: prpg from `{two}`; overrides `max_grad_norm=20`" in text
    assert f"- reacher-I: pretrained, proposed, random from `{one}`; overrides none" in text
    # a suite only the second folder holds gets its runs-table row from its summary
    _only(two, "reacher-III", ("prpg",), {"suite": {**suite, "name": "reacher-III"}})
    assert main(["report", str(one), "--out", str(tmp_path / "f"), "--also", str(two)]) == 0
    text = (tmp_path / "f" / "tables.md").read_text()
    assert "| reacher-III | 2 x 1 x 6 | 18 | - | - | - | - | - | Fake (-) |" in text
    assert f"- reacher-III: prpg from `{two}`; overrides none" in text
    import shutil

    shutil.copytree(one, tmp_path / "copy")
    with pytest.raises(ResultsError, match="in both .* from one folder only"):
        report.write_report(one, tmp_path / "c", also=[(tmp_path / "copy", None)])
    tagged = report.write_report(one, tmp_path / "d", also=[(one, "again")])["tables"]
    assert "pretrained@again, proposed@again, random@again from" in tagged.read_text()
    _only(tmp_path / "three", "reacher-I", ("prpg",), {"suite": {**suite, "seed": 7}})
    with pytest.raises(ResultsError, match="seed: 0 vs 7"):
        report.write_report(one, tmp_path / "e", also=[(tmp_path / "three", None)])
    # two --also folders are checked against each other too, not only against the root
    four = tmp_path / "four"
    _only(four, "reacher-III", ("random",), {"suite": {**suite, "name": "reacher-III", "seed": 7}})
    with pytest.raises(ResultsError, match=f"reacher-III.*not drawn like the one in {two}"):
        report.write_report(one, tmp_path / "g", also=[(two, None), (four, None)])
    assert not any((tmp_path / d).exists() for d in "ceg")


def test_report_merge_refuses_runs_that_are_not_comparable_and_names_variants(tmp_path):
    """A merged suite must hold the same runs and iterations in every folder (its
    all-iteration means are compared), a folder without a manifest has unknown
    overrides, a tagged step-size variant keeps its lr, a folder path may hold an '@',
    and a suite in two folders counts the runs of both."""
    from irljax.report.load import ResultsError, parse_also, tagged

    suite = {"name": "reacher-I", "env": "reacher", "seed": 0, "changes": 2}
    one = tmp_path / "one"
    _only(one, "reacher-I", ("random", "pretrained", "proposed"), {"suite": suite})
    longer = tmp_path / "longer"
    df = fake_suite(longer, "reacher-I", iterations=8)
    df[(df.profile == "public-code") & (df.method == "prpg")].to_csv(
        longer / "reacher-I" / "runs.csv", index=False
    )
    with pytest.raises(ResultsError, match="2 changes x 1 seeds, 2 runs, 8 iterations against"):
        report.write_report(one, tmp_path / "x", also=[(longer, None)])
    assert not (tmp_path / "x").exists()
    at = tmp_path / "a@b"  # a folder whose name holds an '@', and no manifest.json
    fake_suite(at, "reacher-I")
    keep = pd.read_csv(at / "reacher-I" / "runs.csv")
    keep = keep[(keep.profile == "public-code") & (keep.method == "prpg")]
    keep.to_csv(at / "reacher-I" / "runs.csv", index=False)
    assert parse_also(str(at), need_tag=False) == (at, None)
    assert parse_also(f"{at}@t", need_tag=False) == (at, "t")
    with pytest.raises(ValueError, match="not starting with 'lr='"):
        parse_also(f"{at}@lr=2")
    text = report.write_report(one, tmp_path / "y", also=[(at, None)])["tables"].read_text()
    assert f"prpg from `{at}`; overrides unknown (no manifest.json)" in text
    # the runs table counts the runs of both folders: 3 + 1 methods x 2 changes
    assert "| reacher-I | 2 x 1 x 6 | 8 | 0 |" in text
    assert tagged("iw@lr=0.05", "x") == "iw@x@lr=0.05" and tagged("iw", "x") == "iw@x"
    with pytest.raises(ResultsError, match="is the results root itself"):
        report.write_report(one, tmp_path / "z", also=[(one, None)])
