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
import json
import pathlib

import pandas as pd

from irljax.report import stats
from irljax.report.compare import Z, diff_text, verdict
from irljax.report.load import load_results, results_dirs
from irljax.report.tables import markdown_table

#: the manifest's suite fields that fix which changes are drawn (change c's draw does
#: not depend on how many there are: tests/test_paired.py checks it)
SAME_DRAW = ("env", "seed")


def _draws(root: pathlib.Path) -> dict[str, dict]:
    """suite name -> its manifest's SAME_DRAW fields, for every suite folder
    :func:`load_results` reads under ``root`` that has a manifest.json."""
    out = {}
    for d in results_dirs(root):
        path = d / "manifest.json"
        if not path.is_file():
            continue
        try:
            suite = json.loads(path.read_text())["suite"]
        except (ValueError, KeyError, TypeError) as e:
            raise ValueError(f"{path} is not a readable manifest ({e})") from e
        out[str(suite.get("name", d.name))] = {k: suite.get(k) for k in SAME_DRAW}
    return out


def check_same_draws(main: pathlib.Path, draws: dict[str, dict], other: pathlib.Path) -> None:
    """Raise ValueError when a suite of ``other`` was drawn with other changes than the
    same suite in ``main`` (whose :func:`_draws` are ``draws``)."""
    theirs = _draws(other)
    for name in sorted(set(draws) & set(theirs)):
        a, b = draws[name], theirs[name]
        bad = [f"{k}: {a[k]!r} vs {b[k]!r}" for k in SAME_DRAW if a[k] != b[k]]
        if bad:
            raise ValueError(
                f"suite {name!r} of {other} was not drawn like the one in {main} "
                f"({'; '.join(bad)}); pairing by change would compare different changes"
            )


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
    extra = []
    for item in a.also:
        folder, sep, tag = item.rpartition("@")
        if not sep or not folder or not tag or "/" in tag:
            ap.exit(2, f"paired: error: --also wants DIR@TAG, got {item!r}\n")
        extra.append((pathlib.Path(folder), tag))
    try:
        root = pathlib.Path(a.results)
        df = load_results(root)
        draws = _draws(root) if extra else {}
        for folder, tag in extra:
            more = load_results(folder)  # first: its errors name a missing folder
            check_same_draws(root, draws, folder)
            more["method"] = more["method"].astype(str) + "@" + tag
            df = pd.concat([df, more], ignore_index=True)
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
