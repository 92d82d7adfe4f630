"""The report on the tidy profile schema: per-profile tables, the ordering verdicts, the
step-size table, the behaviour-batch column, old-schema files and damaged files.

The synthetic results: 2 profiles x methods x 3 changes x 2 seeds x 4 iterations, each
run's return constant over iterations apart from a +-1 wiggle that averages out, so every
expected number below is computed here from the constants, not by the report code."""

import json

import numpy as np
import pandas as pd
import pytest

from irljax import report

CHANGE_OFFSET = np.array([0.0, -6.0, -12.0])  # shared by every method: pairing removes it
SEED_OFFSET = np.array([-0.5, 0.5])
# per method and change, so paired differences have a spread
EPS = {
    "random": [0.0, 0.3, -0.3],
    "pretrained": [0.2, -0.1, 0.4],
    "prpg": [0.1, 0.1, -0.2],
    "proposed": [-0.3, 0.5, 0.1],
    "pretrained@lr=0.005": [0.0, 0.0, 0.0],
    "pretrained@lr=0.02": [0.0, 0.0, 0.0],
    "pretrained@lr=0.05": [0.0, 0.0, 0.0],
    "iw": [0.1, 0.0, -0.1],
    "iw@lr=0.02": [0.0, 0.0, 0.0],
    "iw@lr=0.05": [0.0, 0.0, 0.0],
}
# modern: the paper's ordering holds; paper: Proposed below Pretrained (fails)
BASE = {
    "modern": {"random": -60.0, "pretrained": -30.0, "prpg": -62.0, "proposed": -20.0,
               "pretrained@lr=0.005": -35.0, "pretrained@lr=0.02": -25.0,
               "pretrained@lr=0.05": -27.0, "iw": -24.0, "iw@lr=0.02": -22.0,
               "iw@lr=0.05": -18.0},
    "paper": {"random": -60.0, "pretrained": -30.0, "prpg": -58.0, "proposed": -35.0,
              "pretrained@lr=0.005": -40.0, "pretrained@lr=0.02": -33.0,
              "pretrained@lr=0.05": -45.0, "iw": -29.0, "iw@lr=0.02": -31.0,
              "iw@lr=0.05": -50.0},
}  # fmt: skip
ITERS = 4
RELAX_GAP = 8.0  # proposed's behaviour batch is this much lower in iteration 0


def value(profile, method, change, seed):
    return BASE[profile][method] + CHANGE_OFFSET[change] + EPS[method][change] + SEED_OFFSET[seed]


def make_frame(suite="nav-I"):
    rows = []
    for profile, methods in BASE.items():
        for method in methods:
            for change in range(3):
                for seed in range(2):
                    v = value(profile, method, change, seed)
                    for it in range(ITERS):
                        r = v + (-1.0) ** it
                        gap = RELAX_GAP if method == "proposed" and it == 0 else 0.0
                        rows.append(dict(
                            suite=suite, env=suite, profile=profile, method=method,
                            change=change, seed=seed, iteration=it, avg_return=r,
                            behaviour_return=r - gap, behaviour=int(gap > 0), finite=True,
                            diverged_run=False,
                        ))  # fmt: skip
    return pd.DataFrame(rows)


def expected_cell(profile, method):
    """Mean over seeds per change, then mean and s.e. over the 3 changes, by hand."""
    per_change = np.array(
        [np.mean([value(profile, method, c, s) for s in range(2)]) for c in range(3)]
    )
    return per_change.mean(), per_change.std(ddof=1) / np.sqrt(3)


def write_results(root, df, fmt="csv", summary_extra=None):
    for suite, g in df.groupby("suite"):
        d = root / suite
        d.mkdir(parents=True, exist_ok=True)
        if fmt == "csv":
            g.to_csv(d / "runs.csv", index=False)
        else:
            g.to_parquet(d / "runs.parquet", index=False)
        summary = {
            "suite": suite,
            "seconds_per_iteration_single_run": 0.001,
            **(summary_extra or {}),
        }
        (d / "summary.json").write_text(json.dumps(summary))


def section(text, title):
    return text.split(f"## {title}")[1].split("\n## ")[0]


def block(text, profile):
    return text.split(f"### Profile `{profile}`")[1].split("\n### ")[0]


def row(table_text, first_cell):
    for line in table_text.splitlines():
        cells = [c.strip() for c in line.strip("|").split("|")]
        if cells and cells[0] == first_cell:
            return cells
    raise AssertionError(f"no row {first_cell!r} in\n{table_text}")


@pytest.fixture(scope="module")
def tables_md(tmp_path_factory):
    root = tmp_path_factory.mktemp("res")
    extra = {"profiles": ["paper", "modern"], "profile_lr": {"paper": 0.01}}
    write_results(root, make_frame(), summary_extra=extra)
    paths = report.write_report(root, root / "out")
    return paths["tables"].read_text()


def test_table1_per_profile_has_hand_computed_means(tables_md):
    t1 = section(tables_md, "Table I:")
    for profile in ("paper", "modern"):
        b = block(t1, profile)
        for method, name in (("random", "Random"), ("pretrained", "Pretrained"),
                             ("prpg", "PRPG"), ("proposed", "Proposed")):  # fmt: skip
            m, se = expected_cell(profile, method)
            cells = row(b, name)
            assert cells[1].strip("*") == f"{m:.2f} +- {se:.2f}", (profile, method)
            # the paper's printed number sits in the row
            assert f"{report.PAPER['score']['nav-I'][method][0]:.2f}" in " ".join(cells)
    # profiles in SPEC order, not alphabetical
    assert t1.index("Profile `paper`") < t1.index("Profile `modern`")
    # step-size variants are not rows of the paper's tables
    assert "lr 0.02" not in t1


def test_ablation_is_per_profile(tables_md):
    ab = section(tables_md, "Fig. 8 ablation")
    m, se = expected_cell("paper", "iw")
    assert row(block(ab, "paper"), "IW")[1].strip("*") == f"{m:.2f} +- {se:.2f}"
    m, se = expected_cell("modern", "iw")
    assert row(block(ab, "modern"), "IW")[1].strip("*") == f"{m:.2f} +- {se:.2f}"


def test_behaviour_batch_column_only_where_it_differs(tables_md):
    b = block(section(tables_md, "Table I:"), "modern")
    header = [c.strip() for c in b.splitlines()[2].strip("|").split("|")]
    assert header[:3] == ["Method", "Type I (ours)", "Type I behaviour batch"]
    assert row(b, "Pretrained")[2] == "="
    # proposed: every run's behaviour mean is RELAX_GAP / ITERS below its target mean
    m, se = expected_cell("modern", "proposed")
    assert row(b, "Proposed")[2] == f"{m - RELAX_GAP / ITERS:.2f} +- {se:.2f}"


def test_ordering_holds_and_fails(tables_md):
    sec = section(tables_md, "Does the paper's ordering hold?")

    def paired(profile, a, b):
        d = [
            np.mean([value(profile, a, c, s) for s in range(2)])
            - np.mean([value(profile, b, c, s) for s in range(2)])
            for c in range(3)
        ]
        return np.mean(d), np.std(d, ddof=1) / np.sqrt(3)

    modern, paper = block(sec, "modern"), block(sec, "paper")
    m, se = paired("modern", "proposed", "pretrained")
    assert row(modern, "Proposed - Pretrained")[1] == f"{m:+.2f} +- {se:.2f} (holds)"
    m, se = paired("paper", "proposed", "pretrained")
    assert m < 0
    assert row(paper, "Proposed - Pretrained")[1] == f"{m:+.2f} +- {se:.2f} (fails)"
    m, se = paired("paper", "pretrained", "random")
    assert row(paper, "Pretrained - Random")[1] == f"{m:+.2f} +- {se:.2f} (holds)"
    assert "- Type I: Proposed > Pretrained > Random holds." in modern
    assert "- Type I: Proposed > Pretrained > Random fails (Proposed > Pretrained)." in paper
    # PRPG: the paper prints PRPG below Random on Type I; modern agrees, paper differs
    assert "(as in paper; paper -)" in row(modern, "PRPG - Random (paper's sign)")[1]
    assert "(differs from paper; paper -)" in row(paper, "PRPG - Random (paper's sign)")[1]
    assert row(modern, "PRPG's rank of 4, ours / paper")[1] == "4 / 4"
    assert row(paper, "PRPG's rank of 4, ours / paper")[1] == "3 / 4"


def test_verdict_rule():
    v = report.compare.verdict
    assert v(3.1, 1.2) == "holds"  # 3.1 > 2 x 1.2
    assert v(2.0, 1.2) == "tie"
    assert v(-3.0, 1.0) == "fails"
    assert v(-3.0, 1.0, sign=-1.0) == "holds"
    assert v(0.5, 0.0) == "holds"  # one change: the sign decides
    assert v(float("nan"), 1.0) == "-"


def test_step_size_table_picks_the_best_lr(tables_md):
    sec = section(tables_md, "Step-size control")
    # modern: no lr recorded -> the base row stands alone as "at the profile's lr"
    modern = block(sec, "modern")
    assert "The profile's own lr: not recorded" in modern
    table = modern[modern.index("| Method") :]
    cols = [c.strip() for c in table.splitlines()[0].strip("|").split("|")]
    assert cols == ["Method", "Task", "lr 0.005", "lr 0.02", "lr 0.05", "at the profile's lr",
                    "best lr", "at best lr", "best - profile's (paired)"]  # fmt: skip
    pre = dict(zip(cols, row(table, "Pretrained"), strict=True))
    iw = dict(zip(cols, row(table, "IW"), strict=True))
    assert pre["best lr"] == "0.02" and iw["best lr"] == "0.05"
    m, se = expected_cell("modern", "pretrained@lr=0.02")
    assert pre["at best lr"] == f"{m:.2f} +- {se:.2f}"
    assert pre["lr 0.02"] == f"**{m:.2f} +- {se:.2f}**"
    m, se = expected_cell("modern", "pretrained")
    assert pre["at the profile's lr"] == f"{m:.2f} +- {se:.2f}"
    # paper: lr 0.01 recorded -> the base row fills the lr 0.01 column; the best is there
    paper = block(sec, "paper")
    assert "The profile's own lr: 0.01." in paper
    table = paper[paper.index("| Method") :]
    cols = [c.strip() for c in table.splitlines()[0].strip("|").split("|")]
    assert "lr 0.01" in cols
    pre = dict(zip(cols, row(table, "Pretrained"), strict=True))
    iw = dict(zip(cols, row(table, "IW"), strict=True))
    assert pre["best lr"] == "0.01" and iw["best lr"] == "0.01"
    assert pre["best - profile's (paired)"] == "+0.00 +- 0.00"


def test_iqm_and_probability_of_improvement_section(tables_md):
    sec = section(tables_md, "IQM and probability of improvement")
    b = block(sec, "modern")
    # IQM of Proposed's 6 runs (3 changes x 2 seeds): cut 1 from each end, mean of 4
    runs = sorted(value("modern", "proposed", c, s) for c in range(3) for s in range(2))
    assert row(b, "Proposed")[1].startswith(f"{np.mean(runs[1:5]):.2f} [")
    # per change Proposed's seeds both beat Pretrained's -> P = 1 with a [1, 1] CI
    assert row(b, "P(Proposed > Pretrained)")[1] == "1.00 [1.00, 1.00]"
    assert row(block(sec, "paper"), "P(Proposed > Pretrained)")[1] == "0.00 [0.00, 0.00]"


def test_parquet_preferred_and_old_schema_loads(tmp_path):
    df = make_frame()
    # a Parquet file beside a stale CSV: the Parquet one is read
    write_results(tmp_path / "new", df, fmt="parquet")
    df.assign(avg_return=0.0).to_csv(tmp_path / "new" / "nav-I" / "runs.csv", index=False)
    loaded = report.load_results(tmp_path / "new")
    assert len(loaded) == len(df) and loaded["avg_return"].min() < -50
    # an old file: no profile, no behaviour_return
    old = df[df["profile"] == "modern"].drop(columns=["profile", "behaviour_return"])
    write_results(tmp_path / "old", old)
    loaded = report.load_results(tmp_path / "old")
    assert set(loaded["profile"]) == {"modern"}
    np.testing.assert_array_equal(loaded["behaviour_return"], loaded["avg_return"])
    text = report.write_report(tmp_path / "old")["tables"].read_text()
    m, se = expected_cell("modern", "proposed")
    assert f"**{m:.2f} +- {se:.2f}**" in block(section(text, "Table I:"), "modern")
    assert "Type I behaviour batch" not in text


@pytest.mark.parametrize("cut", [-7, -40, 30])
def test_truncated_csv_names_the_file(tmp_path, cut):
    write_results(tmp_path, make_frame())
    f = tmp_path / "nav-I" / "runs.csv"
    data = f.read_bytes()
    f.write_bytes(data[:cut])
    with pytest.raises(ValueError, match=str(f).replace(".", r"\.")):
        report.load_results(tmp_path)


def test_corrupt_parquet_and_bad_paths_name_the_file(tmp_path):
    write_results(tmp_path, make_frame(), fmt="parquet")
    f = tmp_path / "nav-I" / "runs.parquet"
    f.write_bytes(f.read_bytes()[:200])
    with pytest.raises(report.ResultsError, match="runs.parquet is truncated or corrupt"):
        report.load_results(tmp_path)
    with pytest.raises(FileNotFoundError, match="does not exist"):
        report.load_results(tmp_path / "missing")
    a_file = tmp_path / "afile"
    a_file.write_text("x")
    with pytest.raises(NotADirectoryError, match="afile is a file"):
        report.load_results(a_file)
    with pytest.raises(SystemExit):
        report.main([str(a_file)])


def test_report_output_under_a_file_is_refused(tmp_path):
    write_results(tmp_path / "res", make_frame())
    a_file = tmp_path / "afile"
    a_file.write_text("x")
    with pytest.raises(NotADirectoryError, match="afile"):
        report.write_report(tmp_path / "res", a_file)


def test_figures_say_when_there_is_no_ci_band(tmp_path):
    one = make_frame()
    one = one[one["change"] == 0]
    write_results(tmp_path, one)
    paths = report.write_report(tmp_path)
    assert paths["fig5"].is_file()
    curves = report.seed_mean_curves(one)
    assert curves[("paper", "nav-I", "proposed")].shape == (1, ITERS)
    note = report.figures.band_note
    assert note([1, 1]) == "one change per panel: no CI band (it needs >= 2 changes)"
    assert note([3, 3]) == "shaded: 95% bootstrap CI of the mean over changes"
    assert "only where a panel has >= 2" in note([1, 3])


def test_profile_lr_from_summary():
    lr = report.load.profile_lr
    assert lr({"nav-I": {"profile_lr": {"paper": 0.01}}}, "nav-I", "paper") == 0.01
    assert lr({"nav-I": {"profiles": {"modern": {"lr": 3e-4}}}}, "nav-I", "modern") == 3e-4
    # the list of names that the sweep writes carries no lr
    assert lr({"nav-I": {"profiles": ["paper", "modern"]}}, "nav-I", "paper") is None
    assert lr({}, "nav-I", "paper") is None


def test_one_seed_per_change_shows_no_zero_width_interval():
    """With one seed per change the stratified bootstrap has nothing to resample: the
    point is printed alone and marked, not as a certain [x, x] interval."""
    from irljax.report.compare import _with_ci

    one = [np.array([1.0]), np.array([2.0])]
    two = [np.array([1.0, 3.0]), np.array([2.0])]
    assert _with_ci(1.5, 1.5, 1.5, one) == "1.50 (1 seed)"
    assert _with_ci(1.5, 1.0, 2.0, two) == "1.50 [1.00, 2.00]"
    assert _with_ci(float("nan"), 0.0, 0.0, one) == "-"
