"""Report of sequence and stream runs (issue 12): ``tables.md`` and one figure per folder
of the return along the sequence with the change points (and the detections) marked.

Input: folders written by :mod:`irljax.sequence_run` (``summary.json`` with ``kind``
``sequence`` or ``stream``, ``changes.csv`` or ``runs.csv`` / ``segments.csv``, and
``curves.csv``), found under a root. Every number is mean +- s.e. over runs (sequences x
seeds) of the per-run value; a run's value is its mean over the changes.

Command line: ``python -m irljax.report.sequence ROOT [--out DIR]``.
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib

import numpy as np


def find_folders(root: pathlib.Path) -> list[pathlib.Path]:
    """Folders under ``root`` (itself included) holding a sequence or stream summary."""
    root = pathlib.Path(root)
    out = []
    for s in sorted(root.rglob("summary.json")):
        try:
            kind = json.loads(s.read_text()).get("kind")
        except (OSError, json.JSONDecodeError):
            continue
        if kind in ("sequence", "stream"):
            out.append(s.parent)
    return out


def _mse(x) -> str:
    x = np.asarray(x, np.float64)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return "-"
    se = x.std(ddof=1) / np.sqrt(x.size) if x.size > 1 else 0.0
    return f"{x.mean():.2f} +- {se:.2f}"


def _read(folder: pathlib.Path, name: str):
    import pandas as pd

    pq = folder / name.replace(".csv", ".parquet")
    if pq.exists():
        try:
            return pd.read_parquet(pq)
        except Exception:  # no parquet engine here: the CSV beside it
            pass
    return pd.read_csv(folder / name)


def _header(summary: dict) -> str:
    from irljax.report.tables import iteration_span

    dev = summary.get("device_kind", "?")
    what = (
        f"{summary['sequences']} sequence(s) x {summary['seeds']} seeds, "
        f"{summary['n_changes']} changes, {summary['iterations_per_change']} iterations per "
        f"change, m = {summary['batch_episodes']}, H = {summary['horizon']}, "
        + (
            f"pretraining {summary['pretrain_iterations']} iterations on M_0"
            if summary["pretrain_iterations"]
            else "no pretraining (no method uses it)"
        )
    )
    bad = summary.get("pretrain_nonfinite") or []
    pre = (
        f" ({len(bad)} pretrained polic{'y' if len(bad) == 1 else 'ies'} not finite, first "
        "non-finite return at iteration "
        + iteration_span([int(b["first_nonfinite_iteration"]) for b in bad])
        + ": every run that starts from one is among them)"
        if bad
        else ""
    )
    return (
        f"{what}; {summary['runs']} runs on {summary['devices']} x {dev}, "
        f"wall {summary.get('wall_seconds_all_sessions') or summary['wall_seconds']:.0f} s, "
        f"{summary.get('diverged_runs', 0)} run(s) with a non-finite value{pre}"
    )


def sequence_table(folder: pathlib.Path) -> str:
    from irljax.report.tables import software_lines

    summary = json.loads((folder / "summary.json").read_text())
    df = _read(folder, "changes.csv")
    per_run = (
        df.groupby(["profile", "method", "sequence", "seed"], sort=False)
        .agg(
            avg_return=("avg_return", "mean"),
            jumpstart=("jumpstart", "mean"),
            iters=("iterations_to_threshold", "mean"),
            reached=("reached", "mean"),
            end_return=("end_return", "mean"),
            forgetting=("forgetting", "mean"),
            forward_transfer=("forward_transfer", "mean"),
            finite=("finite", "all"),
        )
        .reset_index()
    )
    thr = (
        "the reference's end-of-change return"
        if df["threshold"].nunique() > 1
        else (f"{df['threshold'].iloc[0]:g}")
    )
    lines = [
        f"### {summary['suite']}: a sequence of {summary['n_changes']} changes",
        "",
        _header(summary) + ".",
        *software_lines({summary["suite"]: summary}),
        "Per change: average return over its iterations, jumpstart (first iteration minus "
        "the reference's), iterations to the threshold "
        f"({thr}; censored at J + 1) and the fraction of changes that reached it; over the "
        "sequence: the end-of-change return, forgetting (end minus the final policy's "
        "return on that environment) and forward transfer ((AUC - AUC_ref) / |AUC_ref|). "
        "Reference: `random`, a fresh policy trained on the same change with the same "
        "random numbers (Continual World's single-task reference).",
        "",
        "A run with a non-finite value (diverged) is left out of its row's means and "
        "counted in the last column.",
        "",
        "| profile | method | average return | jumpstart | iterations to threshold | "
        "reached | end return | forgetting | forward transfer | non-finite runs |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for (p, m), g in per_run.groupby(["profile", "method"], sort=False):
        bad = int((~g.finite.astype(bool)).sum())
        g = g[g.finite.astype(bool)]
        reached = f"{100 * g.reached.mean():.0f}%" if len(g) else "-"
        lines.append(
            f"| {p} | {m} | {_mse(g.avg_return)} | {_mse(g.jumpstart)} | {_mse(g.iters)} | "
            f"{reached} | {_mse(g.end_return)} | {_mse(g.forgetting)} | "
            f"{_mse(g.forward_transfer)} | {bad} of {bad + len(g)} |"
        )
    return "\n".join(lines)


def stream_table(folder: pathlib.Path) -> str:
    from irljax.report.tables import software_lines

    summary = json.loads((folder / "summary.json").read_text())
    runs = _read(folder, "runs.csv")
    triggers = list(dict.fromkeys(runs["trigger"]))
    mode = "drifting" if summary.get("drift") else "switching"
    ph = ", ".join(f"{k} {v:g}" for k, v in (summary.get("ph") or {}).items())
    lines = [
        f"### {summary['suite']}: a stream of {summary['n_changes']} unannounced changes "
        f"({mode} every {summary['iterations_per_change']} iterations)",
        "",
        _header(summary) + f". Page-Hinkley on on-policy batch returns: {ph}.",
        *software_lines({summary["suite"]: summary}),
        "Average return over the stream after the first change, per trigger mode; the "
        "detector runs in every mode (in `blind` its alarms change nothing, in `detect` "
        "each alarm starts a new adaptation, in `announced` the learner is told at the true "
        "change points). Detected: fraction of changes with an alarm before the next "
        "change; delay: iterations from the change to that alarm; false: other alarms "
        "per run. A diverged run's return is non-finite and left out of the means (its "
        "alarms up to then still count); the last column counts such runs over all modes.",
        "",
        "| profile | method | "
        + " | ".join(f"return ({t})" for t in triggers)
        + " | detected (blind) | delay (blind) | false (blind) | detected (detect) | "
        "delay (detect) | false (detect) | non-finite runs |",
        "|---|---|" + "---|" * (len(triggers) + 7),
    ]
    for (p, m), g in runs.groupby(["profile", "method"], sort=False):
        bad = int((~g.finite.astype(bool)).sum())
        cells = [_mse(g[g.trigger == t].avg_return_after_first_change) for t in triggers]
        for t in ("blind", "detect"):
            h = g[g.trigger == t]
            if h.empty:
                cells += ["-", "-", "-"]
                continue
            frac = h.detected.sum() / max(h.changes.sum(), 1)
            cells += [f"{100 * frac:.0f}%", _mse(h.mean_delay), _mse(h.false_alarms)]
        cells.append(f"{bad} of {len(g)}")
        lines.append(f"| {p} | {m} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def figure(folder: pathlib.Path, out: pathlib.Path) -> pathlib.Path:
    """Return along the sequence (seed- and sequence-mean), one panel per profile (and
    per trigger mode of a stream), change points as grey lines; a stream's detections as
    ticks under the curves (height: the fraction of runs alarming there)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    summary = json.loads((folder / "summary.json").read_text())
    curves = _read(folder, "curves.csv")
    curves["trigger"] = curves["trigger"].fillna("").astype(str)
    profiles = list(dict.fromkeys(curves["profile"]))
    triggers = list(dict.fromkeys(curves["trigger"]))
    per = summary["iterations_per_change"]
    fig, axes = plt.subplots(
        len(triggers),
        len(profiles),
        figsize=(7 * len(profiles), 3.2 * len(triggers)),
        squeeze=False,
        sharex=True,
    )
    for i, t in enumerate(triggers):
        for j, p in enumerate(profiles):
            ax = axes[i][j]
            sub = curves[(curves.profile == p) & (curves.trigger == t)]
            T = int(sub.iteration.max()) + 1 if len(sub) else 0
            fin = sub.avg_return[np.isfinite(sub.avg_return)]  # all NaN where all diverged
            lo = float(fin.min()) if len(fin) else 0.0
            hi = float(fin.max()) if len(fin) else 1.0
            for cp in range(per if summary["kind"] == "stream" else 0, T, per):
                ax.axvline(cp, color="0.8", lw=0.5, zorder=0)
            for k, (m, g) in enumerate(sub.groupby("method", sort=False)):
                (line,) = ax.plot(g.iteration, g.avg_return, lw=0.8, label=m)
                if "alarm_rate" in g and g.alarm_rate.fillna(0).gt(0).any():
                    a = g[g.alarm_rate > 0]
                    y0 = lo - (hi - lo) * (0.06 + 0.05 * k)
                    ax.vlines(
                        a.iteration,
                        y0,
                        y0 + (hi - lo) * 0.05 * a.alarm_rate,
                        color=line.get_color(),
                        lw=0.8,
                    )
            title = f"{summary['suite']} {p}" + (f" ({t})" if t else "")
            ax.set_title(title, fontsize=9)
            ax.set_ylabel("return")
            if i == len(triggers) - 1:
                ax.set_xlabel("iteration along the sequence (grey: change points)")
    axes[0][-1].legend(fontsize=6, ncol=2, loc="lower right")
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def write_sequence_report(root, out=None) -> dict[str, pathlib.Path]:
    """tables.md and ``fig_<kind>_<suite>.png`` per folder under ``root``, into ``out``
    (default: ``root``). Raises ValueError when no sequence or stream results are there."""
    root = pathlib.Path(root)
    folders = find_folders(root)
    if not folders:
        raise ValueError(f"no sequence or stream results (summary.json) under {root}")
    out = pathlib.Path(out) if out else root
    out.mkdir(parents=True, exist_ok=True)
    parts = ["# Sequences of changes and unannounced changes (issue 12)", ""]
    paths = {}
    for f in folders:
        summary = json.loads((f / "summary.json").read_text())
        kind = summary["kind"]
        parts += [sequence_table(f) if kind == "sequence" else stream_table(f), ""]
        name = f"fig_{kind}_{summary['suite']}" + ("_drift" if summary.get("drift") else "")
        fig = figure(f, out / f"{name}.png")
        parts += [f"![{name}]({os.path.relpath(fig, out)})", ""]
        paths[name] = fig
    tables = out / "tables.md"
    tmp = tables.with_suffix(".md.tmp")
    tmp.write_text("\n".join(parts))
    os.replace(tmp, tables)
    paths["tables"] = tables
    return paths


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m irljax.report.sequence", description=__doc__)
    p.add_argument("root")
    p.add_argument("--out")
    args = p.parse_args(argv)
    for k, v in write_sequence_report(args.root, args.out).items():
        print(f"{k}: {v}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
