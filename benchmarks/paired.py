"""Paired differences between methods of a results folder: per change, one method's
seed-mean score (mean target return over all iterations) minus another's, then mean +-
s.e. over the changes (the statistic of the report's ordering check, for any pair).

    python benchmarks/paired.py RESULTS_DIR --profile paper \
        --pairs pr:pretrained,iw:pretrained,iw:proposed-ref [--from-iteration K] \
        [--to-iteration L] [--out F]

--from-iteration K: scores over iterations K.. only (e.g. past the relaxed iterations).
--to-iteration L: scores over iterations ..L-1 only (e.g. the first 100 iterations of a
500-iteration run against a 100-iteration one, with --also).
--by-run: pair by run (change, seed), not by change: mean +- s.e. over the runs both
methods have (the paper's tables: over 20 runs), for a folder of several seeds; the
run with the same (change, seed) has the same key under every method and folder.
--also DIR@TAG (repeatable): another results folder of the same suites and seeds
(e.g. the same run with one --set changed); its methods are named METHOD@TAG, so
`--pairs proposed@TAG:proposed` pairs one factor across the two folders by change. Where
both folders hold a suite's manifest.json, its env and suite seed must agree (they fix
the changes drawn), else it is an error. The number of changes may differ: change c is
drawn from its own key (`irljax.plan.change_params` folds c into the suite's), so a
10-change run's changes are a 20-change run's first 10, and a pair is over the changes
both folders have (its n).

RESULTS_DIR: a suite folder or a folder of suite folders (runs.csv / runs.parquet).
"""

from __future__ import annotations

import argparse
import pathlib

from irljax.report import stats
from irljax.report.compare import Z, diff_text, verdict
from irljax.report.load import load_merged, parse_also
from irljax.report.tables import markdown_table


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("results")
    ap.add_argument("--profile", required=True)
    ap.add_argument("--pairs", required=True, help="comma-separated A:B (A minus B)")
    ap.add_argument("--from-iteration", type=int, default=0)
    ap.add_argument("--to-iteration", type=int, default=None, help="exclusive end")
    ap.add_argument("--by-run", action="store_true", help="pair by (change, seed)")
    ap.add_argument("--out", default=None, help="also write the markdown table here")
    ap.add_argument(
        "--also",
        action="append",
        default=[],
        metavar="DIR@TAG",
        help="another results folder; its methods become METHOD@TAG",
    )
    a = ap.parse_args()
    pairs = [p.split(":") for p in a.pairs.split(",")]
    if any(len(p) != 2 for p in pairs):
        ap.exit(2, f"paired: error: --pairs wants A:B,C:D, got {a.pairs!r}\n")
    if a.to_iteration is not None and a.to_iteration <= a.from_iteration:
        ap.exit(
            2,
            f"paired: error: --to-iteration ({a.to_iteration}) must be above "
            f"--from-iteration ({a.from_iteration})\n",
        )
    try:
        extra = [parse_also(item) for item in a.also]
        df = load_merged(pathlib.Path(a.results), extra, same_runs=False)
    except (OSError, ValueError) as e:
        ap.exit(2, f"paired: error: {e}\n")
    if a.profile not in set(df["profile"]):
        ap.exit(2, f"paired: error: no profile {a.profile!r} in {a.results}\n")
    if a.from_iteration:
        df = df[df["iteration"] >= a.from_iteration]
    if a.to_iteration is not None:
        df = df[df["iteration"] < a.to_iteration]
    if df.empty:
        ap.exit(2, f"paired: error: no iterations of {a.results} in the window asked for\n")
    if a.by_run:  # one "change" per run: change_scores then averages over one seed
        df = df.assign(change=df["change"] * (int(df["seed"].max()) + 1) + df["seed"])
    changes = stats.change_scores(df)
    suites = sorted(df["suite"].unique())
    rows = []
    for x, y in pairs:
        cells = []
        for s in suites:
            m, se, n = stats.paired_difference(changes, a.profile, s, x, y)
            cells.append("-" if n == 0 else diff_text(m, se, f"{verdict(m, se)}, n={n}"))
        rows.append([f"{x} - {y}", *cells])
    text = markdown_table(["A - B", *suites], rows) + (
        f"\n\nProfile `{a.profile}`, iterations {a.from_iteration}.."
        f"{'' if a.to_iteration is None else a.to_iteration - 1} ; "
        + (
            "per run (change, seed), scores; mean +- s.e. over the runs (n)"
            if a.by_run
            else "per change, seed-mean scores; mean +- s.e. over the changes (n)"
        )
        + f"; holds / fails: more than {Z:g} s.e. above / below 0, else tie.\n"
    )
    print(text)
    if a.out:
        pathlib.Path(a.out).write_text(text)


if __name__ == "__main__":
    main()
