"""Learning-curve figures (matplotlib, PNG), Figs. 5-10 of the paper: one row of panels
per profile, one panel per suite, one line per method (mean over changes of the seed-mean
curves) with a shaded 95% bootstrap CI where a panel has at least two changes.

The MuJoCo figures (9, 10) also mark, right of each panel's last iteration, every
method's score as the tables print it (mean return over all iterations): ours filled,
the paper's (Tables IV, V) hollow, so a curve can be read against the paper's number
(:func:`score_marks`)."""

from __future__ import annotations

import os
import pathlib
from collections.abc import Sequence

import numpy as np

from irljax.report import stats
from irljax.report.paper import (
    ABLATION_LABELS,
    ABLATION_METHODS,
    GROUPS,
    MAIN_METHODS,
    PROFILES,
    RWR_METHODS,
    VARIANT_METHODS,
    colour,
    label,
    paper_score,
)

# Figs. 9-10: the paper's four methods and the authors' IW under the paper's learner.
MUJOCO_METHODS = (*MAIN_METHODS, "proposed-ref")

# name, group, methods, x axis, title
FIGURES = [
    ("fig5", "navigation", MAIN_METHODS, "iteration",
     "Fig. 5: average return per iteration, 2-D navigation"),
    ("fig6", "navigation", MAIN_METHODS, "seconds",
     "Fig. 6: average return vs running time, 2-D navigation"),
    ("fig7", "navigation", RWR_METHODS, "iteration",
     "Fig. 7: proposed method vs RWR, 2-D navigation"),
    ("fig8", "navigation", ABLATION_METHODS, "iteration", "Fig. 8: ablation, 2-D navigation"),
    ("fig_variants", "navigation", VARIANT_METHODS, "iteration",
     "Paper as written (solid) vs reference code (dashed), 2-D navigation"),
    ("fig9", "reacher", MUJOCO_METHODS, "iteration",
     "Fig. 9: average return per iteration, Reacher"),
    ("fig10", "locomotion", MUJOCO_METHODS, "iteration",
     "Fig. 10: average return per iteration, Swimmer / Hopper / HalfCheetah"),
]  # fmt: skip

TIME_LABEL = "time (s) = iterations x measured single-run latency"
# Figures whose panels carry the score marks (ours vs the paper's).
SCORE_MARK_FIGURES = ("fig9", "fig10")
MARK_NOTE = "dots: mean over all iterations (the tables' score), ours filled, paper hollow"


def score_marks(
    curves: dict[tuple[str, str, str], np.ndarray],
    profile: str,
    suite: str,
    methods: Sequence[str],
) -> list[tuple[str, float, float | None]]:
    """[(method, our score, the paper's score or None)] for one panel: our score is the
    mean over changes of each change's mean over all iterations (the tables' number,
    from the seed-mean curves), the paper's its Table IV / V entry. Methods without
    curves are left out; ``-ref`` variants have no paper number."""
    out = []
    for m in methods:
        c = curves.get((profile, suite, m))
        if c is None or len(c) == 0:
            continue
        ours = float(np.nanmean(np.nanmean(c, axis=1)))
        paper = None if m.endswith("-ref") else paper_score(suite, m)
        out.append((m, ours, None if paper is None else float(paper[0])))
    return out


def _profiles(curves) -> list[str]:
    found = {k[0] for k in curves}
    return [p for p in PROFILES if p in found] + sorted(found - set(PROFILES))


def band_note(changes_per_panel: Sequence[int]) -> str:
    """The figure subtitle's promise about the CI band, true to what is drawn."""
    if min(changes_per_panel) >= 2:
        return "shaded: 95% bootstrap CI of the mean over changes"
    if max(changes_per_panel) < 2:
        return "one change per panel: no CI band (it needs >= 2 changes)"
    return "shaded: 95% bootstrap CI over changes, drawn only where a panel has >= 2"


def plot_figure(
    curves: dict[tuple[str, str, str], np.ndarray],
    suites: dict[str, str],
    methods: Sequence[str],
    path: str | os.PathLike,
    title: str = "",
    x: str = "iteration",
    seconds_per_iteration: dict[str, float] | None = None,
    labels: dict[str, str] | None = None,
    marks: bool = False,
) -> bool:
    """One row per profile and one panel per suite present; per method the mean over
    changes per iteration, shaded with its 95% bootstrap CI when the panel has >= 2
    changes. ``curves``: {(profile, suite, method): [changes, J]}. ``x="seconds"``
    plots against iterations x the measured single-run latency of the suite. ``marks``:
    draw :func:`score_marks` right of each panel. Writes a PNG atomically; returns
    False (writing nothing) when there is no data."""
    from matplotlib.figure import Figure

    spi = seconds_per_iteration or {}
    present = [s for s in suites if x == "iteration" or spi.get(s) is not None]
    rows = []
    for p in _profiles(curves):
        panels = [s for s in present if any(len(curves.get((p, s, m), ())) for m in methods)]
        if panels:
            rows.append((p, panels))
    if not rows:
        return False
    cols = max(len(pn) for _, pn in rows)
    fig = Figure(
        figsize=(max(4.6 * cols, 8.0 if marks else 6.0), 0.6 + 3.4 * len(rows)),
        dpi=120,
        layout="constrained",
    )
    axes = fig.subplots(len(rows), cols, squeeze=False)
    handles, n_changes = {}, []
    for r, (p, panels) in enumerate(rows):
        for ax in axes[r][len(panels) :]:
            ax.set_visible(False)
        for ax, s in zip(axes[r], panels, strict=False):
            n = max(len(curves.get((p, s, m), ())) for m in methods)
            n_changes.append(n)
            for m in methods:
                c = curves.get((p, s, m))
                if c is None or len(c) == 0:
                    continue
                mean, lo, hi = stats.bootstrap_ci(c)
                t = np.arange(mean.size, dtype=float)
                if x == "seconds":
                    t = t * spi[s]
                ls = "--" if m.endswith("-ref") else "-"
                (line,) = ax.plot(t, mean, ls, color=colour(m), lw=1.8, label=label(m, labels))
                if len(c) >= 2:
                    ax.fill_between(t, lo, hi, color=colour(m), alpha=0.2, lw=0)
                handles.setdefault(label(m, labels), line)
            if marks:
                _draw_marks(ax, score_marks(curves, p, s, methods), handles)
            band = "" if n >= 2 else ", no CI band"
            ax.set_title(f"{p}: {suites[s]} ({s}, {n} change{'s' * (n != 1)}{band})", fontsize=9)
            ax.set_xlabel("iteration" if x == "iteration" else TIME_LABEL, fontsize=8)
            ax.grid(alpha=0.3)
        axes[r][0].set_ylabel("average return (target policy)")
    fig.legend(
        list(handles.values()),
        list(handles.keys()),
        loc="outside lower center",
        ncols=min(len(handles), 4 if marks and cols < 3 else 6),
        fontsize=9,
    )
    if title:
        sub = band_note(n_changes)
        if marks:
            sub += f"\n{MARK_NOTE}"
        if x == "seconds":
            ms = ", ".join(f"{s} {spi[s] * 1e3:.3g} ms" for s in present)
            sub += f"\ntime = iterations x measured single-run latency ({ms} per iteration)"
        fig.suptitle(f"{title}\n{sub}", fontsize=10)
    path = pathlib.Path(path)
    tmp = path.with_name(path.name + ".tmp")
    fig.savefig(tmp, format="png")
    os.replace(tmp, path)
    return True


def _draw_marks(ax, rows, handles) -> None:
    """Our score (filled) and the paper's (hollow) per method, just right of the curves."""
    from matplotlib.lines import Line2D

    if not rows:
        return
    lo, hi = ax.get_xlim()
    span = hi - lo
    x_ours, x_paper = hi + 0.03 * span, hi + 0.07 * span
    for m, ours, paper in rows:
        ax.plot([x_ours], [ours], "o", color=colour(m), ms=6, clip_on=False)
        if paper is not None:
            ax.plot([x_paper], [paper], "o", mfc="none", mec=colour(m), mew=1.6, ms=7,
                    clip_on=False)  # fmt: skip
    ax.set_xlim(lo, hi + 0.1 * span)
    ax.axvline(hi, color="0.7", lw=0.6)
    handles.setdefault(
        "ours: all-iteration mean", Line2D([], [], ls="", marker="o", color="0.3", ms=6)
    )
    handles.setdefault(
        "paper: Table IV / V",
        Line2D([], [], ls="", marker="o", mfc="none", mec="0.3", mew=1.6, ms=7),
    )


def figure_jobs(curves: dict, summaries: dict[str, dict], out_dir: pathlib.Path) -> list:
    """Every figure of FIGURES whose methods have curves, as jobs (name, path, the
    arguments of :func:`plot_figure`; each with only its own suites' curves), the order
    of FIGURES."""
    from irljax.report.tables import has_any

    spi = {
        s: sm["seconds_per_iteration_single_run"]
        for s, sm in summaries.items()
        if sm.get("seconds_per_iteration_single_run") is not None
    }
    nonempty = {(k[1], k[2]) for k, v in curves.items() if len(v)}
    jobs = []
    for name, group, methods, x, title in FIGURES:
        p = out_dir / f"{name}.png"
        labels = ABLATION_LABELS if methods == ABLATION_METHODS else None
        marks = name in SCORE_MARK_FIGURES
        # the MuJoCo figures draw proposed-ref where run; the paper's four define them
        defining = MAIN_METHODS if marks else methods
        if has_any(nonempty, GROUPS[group], defining):
            own = {k: v for k, v in curves.items() if k[1] in GROUPS[group]}
            jobs.append((name, p, (own, GROUPS[group], methods, p, title, x, spi, labels, marks)))
    return jobs


def write_figures(
    curves: dict, summaries: dict[str, dict], out_dir: pathlib.Path, drawers=None
) -> dict[str, pathlib.Path]:
    """Every figure of FIGURES whose methods have curves; {name: path}. ``drawers``
    (:class:`irljax.figure_workers.Drawers`): draw them in its worker processes (the same
    bytes); see :func:`start_figures` to draw them beside other work."""
    return start_figures(curves, summaries, out_dir, drawers)()


def start_figures(curves: dict, summaries: dict[str, dict], out_dir: pathlib.Path, drawers=None):
    """Start drawing the figures (in ``drawers``' processes where given and there is more
    than one figure, else when the result is asked for); returns a function that waits
    and returns {name: path} of the figures written."""
    from irljax.figure_workers import draw_here

    jobs = figure_jobs(curves, summaries, out_dir)
    paths = {name: p for name, p, _ in jobs}
    if drawers is not None and drawers.size and len(jobs) > 1:
        drawing = drawers.submit(jobs)

        def wait():
            done = drawing.result()
            return {n: paths[n] for n, _, _ in jobs if done[n]}

        return wait
    return lambda: {n: paths[n] for n, drawn in draw_here(jobs).items() if drawn}
