"""The authors' stored demo curves (HeyuanMingong/irl_cs) beside the paper's tables.

The authors' repository ships, for every domain, the learning curves of one demo trial
(one environment change, one seed: "All the scripts deal with one demo trial", their
README): ``output/<domain>/<method>.npy`` (the average return per adaptation iteration
of Random, Pretrained, PRPG and Proposed = ``priw``; navigation also PR and IW) and
``saves/<domain>/rewards_pretrained.npy`` (the pretraining curve on the old
environment). Their shell scripts (``<domain>.sh``) name the change and the iterations.

This script reads those files straight from a clone or a bare git directory of their
repository (``git show``, so a snapshot without a work tree will do), writes them as one
tidy table, and summarises each curve the way Tables I-V score a run (the mean over all
iterations), beside the paper's printed numbers (``irljax.report.paper.PAPER``):

    python benchmarks/authors_curves.py --repo /path/to/irl_cs --out DIR

Writes ``DIR/curves.csv.gz`` (domain, suite, method, iteration, return; pandas),
``DIR/summary.csv`` (one row per curve: first, mean, last-10 mean, iterations, the
paper's mean and s.e.), ``DIR/gaps.csv`` (per domain and window of the first N iterations,
``--windows``: Proposed - Pretrained and Pretrained - Random, the tables' orderings, to set
beside a run of N iterations), ``DIR/summary.md`` and ``DIR/curves.png`` (one panel per
domain).
A demo trial is one change and one seed, against the paper's 20 changes x 5 seeds: it
says what their code does on that change, not what its mean over changes is.
"""

from __future__ import annotations

import argparse
import io
import pathlib
import subprocess
import sys

import numpy as np
import pandas as pd

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from irljax.report.paper import AUTHORS_METHOD_FILES, METHOD_LABELS, PAPER  # noqa: E402

# their folder -> (our suite, the change their script makes)
DOMAINS = {
    "navi_v1": ("nav-I", "goal (0.25, 0.25) -> (0, -0.25)"),
    "navi_v2": ("nav-II", "the three puddles move (navigation_v2.sh)"),
    "navi_v3": ("nav-III", "goal and puddles move (navigation_v3.sh)"),
    "reacher_v1": ("reacher-I", "target (0.1, 0.1) -> (0, 0.14)"),
    "reacher_v2": ("reacher-II", "asset reacher_0 -> reacher_2 (--task 0 -> 2)"),
    "reacher_v3": ("reacher-III", "target (0.1, 0.1), asset 0 -> target (0.14, 0), asset 5"),
    "swimmer": ("swimmer", "v_goal 1.0 -> 0.7"),
    "hopper": (
        "hopper-released",
        "v_goal 1.0 -> 1.6; the released reward, positive: Table V prints the negative form, "
        "so no paper column",
    ),
    "cheetah": ("halfcheetah", "v_goal 1.0 -> 0.4"),
}
# their file name -> our method name
METHODS = {theirs: ours for ours, theirs in AUTHORS_METHOD_FILES.items()}
PRETRAIN = "pretraining (old env)"
COLOURS = {
    "random": "tab:blue",
    "pretrained": "tab:orange",
    "prpg": "tab:green",
    "pr": "tab:purple",
    "iw": "tab:pink",
    "proposed": "tab:red",
    PRETRAIN: "tab:gray",
}


class RepoError(Exception):
    pass


def _git_dir(repo: pathlib.Path) -> list[str]:
    """``git`` arguments that address ``repo``: a work tree or a bare git directory."""
    if (repo / ".git").exists():
        return ["git", "-C", str(repo)]
    if (repo / "HEAD").exists() and (repo / "objects").exists():
        return ["git", "--git-dir", str(repo)]
    raise RepoError(f"{repo} is neither a clone nor a git directory of HeyuanMingong/irl_cs")


def _list(git: list[str]) -> list[str]:
    out = subprocess.run(
        [*git, "ls-tree", "-r", "--name-only", "HEAD"], capture_output=True, text=True
    )
    if out.returncode:
        raise RepoError(f"git ls-tree failed: {out.stderr.strip()}")
    return out.stdout.split()


def _load(git: list[str], path: str) -> np.ndarray:
    blob = subprocess.run([*git, "show", f"HEAD:{path}"], capture_output=True)
    if blob.returncode:
        raise RepoError(f"git show HEAD:{path} failed: {blob.stderr.decode().strip()}")
    arr = np.asarray(np.load(io.BytesIO(blob.stdout), allow_pickle=False), dtype=float)
    return arr.ravel()


def read_curves(repo: pathlib.Path) -> tuple[pd.DataFrame, str]:
    """Every stored curve of the demo trials as one tidy frame, and the commit read."""
    git = _git_dir(repo)
    files = set(_list(git))
    commit = subprocess.run([*git, "rev-parse", "HEAD"], capture_output=True, text=True)
    frames = []
    for folder, (suite, _) in DOMAINS.items():
        paths = {m: f"output/{folder}/{f}.npy" for f, m in METHODS.items()}
        paths[PRETRAIN] = f"saves/{folder}/rewards_pretrained.npy"
        for method, path in paths.items():
            if path not in files:
                continue
            ret = _load(git, path)
            frames.append(
                pd.DataFrame(
                    {
                        "domain": folder,
                        "suite": suite,
                        "method": method,
                        "iteration": np.arange(len(ret)),
                        "return": ret,
                    }
                )
            )
    if not frames:
        raise RepoError(f"no output/<domain>/*.npy curves in {repo}")
    return pd.concat(frames, ignore_index=True), commit.stdout.strip()


def summarise(curves: pd.DataFrame, first: int = 100) -> pd.DataFrame:
    """One row per curve: first, mean over all iterations (the tables' score), the mean of
    the first ``first`` iterations (to compare with a run of that many), the mean of the
    last 10 iterations, and the paper's printed mean +- s.e. where it prints one."""
    rows = []
    for (domain, suite, method), g in curves.groupby(["domain", "suite", "method"], sort=False):
        r = g.sort_values("iteration")["return"].to_numpy()
        # the paper prints no number for the released (positive) Hopper reward: Table V's
        # Hopper is the negative form (`hopper`), so that demo gets no paper column, as in
        # the report, where it sits under `hopper-released` only
        p = PAPER["score"].get(suite, {}).get(method)
        rows.append(
            {
                "domain": domain,
                "suite": suite,
                "method": method,
                "iterations": len(r),
                "first": r[0],
                "mean": r.mean(),
                f"mean_first{first}": r[:first].mean(),
                "last10": r[-10:].mean(),
                "paper_mean": p[0] if p else np.nan,
                "paper_se": p[1] if p else np.nan,
            }
        )
    return pd.DataFrame(rows)


def gaps(curves: pd.DataFrame, windows: list[int]) -> pd.DataFrame:
    """Per domain and window N (the first N adaptation iterations; a window past a curve's
    length is that curve's whole run, and one at or past every curve's length is written
    once, as the whole run): Proposed - Pretrained and Pretrained - Random, each the
    difference of the two curves' means over iterations < N (one change, one seed: no s.e.).
    A domain without one of the three curves gets NaN for the gaps that need it."""
    rows = []
    for (domain, suite), g in curves.groupby(["domain", "suite"], sort=False):
        g = g[g["method"] != PRETRAIN]
        length = int(g["iteration"].max()) + 1
        for n in sorted({min(w, length) for w in windows} | {length}):
            score = g[g["iteration"] < n].groupby("method")["return"].mean()
            rows.append(
                {
                    "domain": domain,
                    "suite": suite,
                    "first_n": n,
                    "whole_run": n == length,
                    "proposed_minus_pretrained": score.get("proposed", np.nan)
                    - score.get("pretrained", np.nan),
                    "pretrained_minus_random": score.get("pretrained", np.nan)
                    - score.get("random", np.nan),
                }
            )
    return pd.DataFrame(rows)


def _gaps_md(table: pd.DataFrame) -> str:
    lines = [
        "## The orderings over the first N iterations",
        "",
        "Proposed - Pretrained and Pretrained - Random over each curve's first N adaptation "
        "iterations (`gaps.csv`): a run of N iterations scores that window, so a reduced run "
        "sets beside the row of its N. One change, one seed (no s.e.).",
        "",
        "| domain (ours) | first N | Proposed - Pretrained | Pretrained - Random |",
        "|---|---|---|---|",
    ]
    for r in table.itertuples():
        n = f"{r.first_n} (all)" if r.whole_run else str(r.first_n)
        lines.append(
            f"| {r.domain} (`{r.suite}`) | {n} | {r.proposed_minus_pretrained:+.2f} | "
            f"{r.pretrained_minus_random:+.2f} |"
        )
    return "\n".join(lines + [""])


def _md(summary: pd.DataFrame, commit: str, first: int = 100) -> str:
    order = ["random", "pretrained", "prpg", "pr", "iw", "proposed", PRETRAIN]
    lines = [
        "# The authors' stored demo curves beside the paper's tables",
        "",
        f"Read from HeyuanMingong/irl_cs at commit `{commit}` by "
        "`benchmarks/authors_curves.py`. One demo trial per domain (one change, one seed); "
        "the paper's numbers are means +- s.e. over 20 changes x 5 seeds. Score: the mean "
        f"return over all iterations (Tables I-V); 'first {first}': the mean of the first "
        f"{first} (a run of {first} iterations scores that); 'last 10': the mean of the "
        "last 10.",
        "",
    ]
    for domain, g in summary.groupby("domain", sort=False):
        suite = g["suite"].iloc[0]
        lines += [
            f"## {domain} (ours: `{suite}`; change: {DOMAINS[domain][1]})",
            "",
            f"| curve | iterations | first | score (mean) | first {first} | last 10 | "
            "paper (Table I-V) |",
            "|---|---|---|---|---|---|---|",
        ]
        g = g.set_index("method")
        for m in [m for m in order if m in g.index]:
            r = g.loc[m]
            paper = "-" if np.isnan(r.paper_mean) else f"{r.paper_mean:.2f} +- {r.paper_se:.2f}"
            label = METHOD_LABELS.get(m, m)
            lines.append(
                f"| {label} | {r.iterations} | {r['first']:.2f} | {r['mean']:.2f} | "
                f"{r[f'mean_first{first}']:.2f} | {r.last10:.2f} | {paper} |"
            )
        lines.append("")
    return "\n".join(lines)


def plot(curves: pd.DataFrame, path: pathlib.Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    domains = list(dict.fromkeys(curves["domain"]))
    cols = 3
    rows = -(-len(domains) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.2 * rows), squeeze=False)
    for ax, domain in zip(axes.ravel(), domains, strict=False):
        g = curves[curves["domain"] == domain]
        for method, c in g.groupby("method", sort=False):
            style = ":" if method == PRETRAIN else "-"
            label = METHOD_LABELS.get(method, method)
            ax.plot(c["iteration"], c["return"], style, c=COLOURS[method], lw=1, label=label)
        ax.set_title(f"{domain} (ours: {g['suite'].iloc[0]})", fontsize=9)
        ax.set_xlabel("iteration", fontsize=8)
        ax.tick_params(labelsize=7)
    for ax in axes.ravel()[len(domains) :]:
        ax.axis("off")
    axes[0, 0].legend(fontsize=6)
    fig.suptitle("HeyuanMingong/irl_cs: stored demo curves (one trial per domain)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repo", required=True, type=pathlib.Path, help="clone or git dir of irl_cs")
    ap.add_argument("--out", required=True, type=pathlib.Path)
    ap.add_argument("--first", type=int, default=100, help="also score the first N iterations")
    ap.add_argument(
        "--windows",
        default="30,100",
        help="comma-separated N: the orderings over the first N iterations (gaps.csv); "
        "every curve's whole run is always added",
    )
    ap.add_argument("--no-plot", action="store_true")
    a = ap.parse_args(argv)
    if a.first < 1:
        ap.error("--first must be at least 1")
    try:
        windows = [int(w) for w in a.windows.split(",")]
    except ValueError:
        ap.error(f"--windows: comma-separated whole numbers, got {a.windows!r}")
    if min(windows) < 1:
        ap.error("--windows: each N must be at least 1")
    try:
        curves, commit = read_curves(a.repo)
    except RepoError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    a.out.mkdir(parents=True, exist_ok=True)
    gz = {"method": "gzip", "mtime": 0}  # the same bytes on every run
    curves.to_csv(a.out / "curves.csv.gz", index=False, float_format="%.7g", compression=gz)
    summary = summarise(curves, a.first)
    summary.to_csv(a.out / "summary.csv", index=False, float_format="%.4f")
    table = gaps(curves, windows)
    table.to_csv(a.out / "gaps.csv", index=False, float_format="%.4f")
    (a.out / "summary.md").write_text(_md(summary, commit, a.first) + "\n" + _gaps_md(table))
    if not a.no_plot:
        plot(curves, a.out / "curves.png")
    print((a.out / "summary.md").read_text())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
