"""Compact, committable copies of a results root (runs.csv of a paper-scale suite is
hundreds of MB): per-run scores, seed-mean curves and relaxation diagnostics.

    python benchmarks/compact.py results/navigation benchmarks/results/navigation

Reads every sub-folder of ROOT that holds a run table (runs.parquet, runs.csv, the gzipped
runs.csv.gz that benchmarks/gpu_mujoco.sh packs, or per-change parts) and writes, per
suite folder, into OUT/<suite>/:
  scores.csv.gz   one row per run: profile, method, change, seed, score (mean target
                  return over all iterations, the tables' metric), final10, behaviour_score
                  (mean return of the sampled batches), diverged_run
  curves.csv.gz   the seed-mean target return per (profile, method, change, iteration)
and OUT/relaxation_diagnostics.csv: in the iterations where a method sampled from
another policy (relaxed, reused), the mean gradient norm and importance-ratio effective
sample size, beside Pretrained's (on-policy) in the same iterations. Rows of suites that
an existing OUT/relaxation_diagnostics.csv holds and ROOT does not are kept, so one suite
can be compacted beside others already there.
"""

from __future__ import annotations

import pathlib
import sys

import pandas as pd

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from irljax.report.load import normalise, read_table, results_dirs, run_files  # noqa: E402


def load(folder: pathlib.Path) -> pd.DataFrame:
    """The suite folder's run table (its per-change parts concatenated)."""
    return normalise(pd.concat([read_table(p) for p in run_files(folder)], ignore_index=True))


def compact_suite(df: pd.DataFrame, out: pathlib.Path) -> pd.DataFrame:
    out.mkdir(parents=True, exist_ok=True)
    keys = ["suite", "profile", "method", "change", "seed"]
    g = df.groupby(keys, sort=False)
    last = df[df.iteration >= df.iteration.max() - 9].groupby(keys, sort=False).avg_return.mean()
    scores = pd.DataFrame(
        {
            "score": g.avg_return.mean(),
            "final10": last,
            "behaviour_score": g.behaviour_return.mean(),
            "diverged_run": g.diverged_run.max(),
        }
    ).reset_index()
    scores.to_csv(out / "scores.csv.gz", index=False, float_format="%.4f")
    curves = (
        df.groupby(["suite", "profile", "method", "change", "iteration"], sort=False)
        .avg_return.mean()
        .reset_index()
    )
    curves.to_csv(out / "curves.csv.gz", index=False, float_format="%.3f")
    off = df[df.behaviour != 0]
    rows = []
    for (profile, method), d in off.groupby(["profile", "method"]):
        its = sorted(d.iteration.unique())
        ref = df[(df.profile == profile) & (df.method == "pretrained") & df.iteration.isin(its)]
        rows.append(
            dict(
                suite=df.suite.iloc[0],
                profile=profile,
                method=method,
                off_policy_iterations=len(its),
                grad_norm=d.grad_norm.mean(),
                ess=d.ess.mean(),
                pretrained_grad_norm=ref.grad_norm.mean() if len(ref) else float("nan"),
                pretrained_ess=ref.ess.mean() if len(ref) else float("nan"),
            )
        )
    return pd.DataFrame(rows)


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    root, out = pathlib.Path(argv[0]), pathlib.Path(argv[1])
    if not root.is_dir():
        print(f"error: {root} is not a folder of suite folders", file=sys.stderr)
        return 2
    folders = [d for d in results_dirs(root) if d != root]
    if not folders:
        print(f"error: no <suite>/runs.csv (.gz, .parquet) under {root}", file=sys.stderr)
        return 2
    diags, done = [], set()
    for folder in folders:
        df = load(folder)
        diags.append(compact_suite(df, out / folder.name))
        done |= set(df["suite"])
        print(f"{folder.name}: {len(df)} rows compacted", flush=True)
    path = out / "relaxation_diagnostics.csv"
    if path.exists():
        old = pd.read_csv(path)
        diags.insert(0, old[~old["suite"].isin(done)])
    pd.concat(diags, ignore_index=True).to_csv(path, index=False, float_format="%.4g")
    return 0


if __name__ == "__main__":
    sys.exit(main())
