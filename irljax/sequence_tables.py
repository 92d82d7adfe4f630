"""The tidy tables of a sequence or stream suite (host side, from the gathered per-run
arrays of :func:`irljax.sequence_run.run_sequence`): per-change measures
(:func:`sequence_frame`), a stream's runs, segments and alarms (:func:`stream_frames`),
the mean curves (:func:`mean_curves`), and writing them (:func:`write_outputs`).

Measures (:func:`sequence_frame`): per run and change the average return over the
change's iterations, the first iteration's return, ``jumpstart`` (first return minus the
reference's), iterations until the return reaches a threshold (an absolute ``threshold``,
else the reference's end-of-change return; censored at J), the end return (mean of the
last ``window`` iterations), the final policy's return and forgetting (end minus final:
Continual World, Wolczyk et al. 2021, eq. for F_i), and forward transfer
``(AUC_i - AUC_i^ref) / |AUC_i^ref|`` with AUC the change's average return. The
REFERENCE is the ``random`` method of the same profile, sequence, change and seed: a
fresh policy trained on M_i alone for the same J iterations with the same random
numbers, Continual World's single-task reference. Continual World normalises by
``1 - AUC^ref`` for success rates in [0, 1]; with navigation returns <= 0 the best
possible AUC is 0, so the same normaliser is ``0 - AUC^ref = |AUC^ref|``.
"""

from __future__ import annotations

import json
import os
import pathlib
from typing import Any

import jax
import numpy as np

from irljax.sequence_plan import SeqPlan
from irljax.store import CSV_FLOAT_FORMAT
from irljax.stream import detection_summary

REFERENCE = "random"


def _labels(plan: SeqPlan):
    idx = plan.index
    return (
        np.asarray([v.profile for v in plan.variants])[idx["method"]],
        np.asarray([v.label for v in plan.variants])[idx["method"]],
    )


def _reference_rows(plan: SeqPlan) -> np.ndarray:
    """For each run, the run index of the reference (``random``, same profile, trigger,
    sequence and seed); -1 where the suite has no reference method."""
    idx = plan.index
    profs, labels = _labels(plan)
    key = {}
    for r in range(idx["method"].size):
        if labels[r] == REFERENCE:
            key[(profs[r], idx["trigger"][r], idx["sequence"][r], idx["seed"][r])] = r
    return np.array(
        [
            key.get((profs[r], idx["trigger"][r], idx["sequence"][r], idx["seed"][r]), -1)
            for r in range(idx["method"].size)
        ],
        np.int64,
    )


def first_reach(curves: np.ndarray, threshold: np.ndarray) -> np.ndarray:
    """Iterations until ``curves`` [..., J] first reach ``threshold`` [...] (1-based: 1 =
    the first iteration already reached it); J + 1 where never (censored)."""
    hit = curves >= threshold[..., None]
    J = curves.shape[-1]
    return np.where(hit.any(-1), hit.argmax(-1) + 1, J + 1)


def sequence_frame(plan: SeqPlan, gathered) -> Any:
    """One row per (run, change): the per-change and continual-learning measures."""
    import pandas as pd

    idx = plan.index
    ret = gathered["avg_return"].astype(np.float64)  # [R, n, J]
    R, n, J = ret.shape
    w = min(plan.spec.window, J)
    auc = ret.mean(-1)
    first = ret[..., 0]
    end = ret[..., -w:].mean(-1)
    final = gathered["final_return"].astype(np.float64)
    ref = _reference_rows(plan)
    has = ref >= 0
    nan = np.full((R, n), np.nan)
    ref_auc = np.where(has[:, None], auc[np.maximum(ref, 0)], nan)
    ref_first = np.where(has[:, None], first[np.maximum(ref, 0)], nan)
    ref_end = np.where(has[:, None], end[np.maximum(ref, 0)], nan)
    if plan.spec.threshold is not None:
        thr = np.full((R, n), float(plan.spec.threshold))
    else:
        thr = ref_end
    reach = np.where(np.isfinite(thr), first_reach(ret, np.nan_to_num(thr)), np.nan)
    profs, labels = _labels(plan)
    rep = lambda a: np.repeat(a, n)  # noqa: E731
    with np.errstate(divide="ignore", invalid="ignore"):
        ft = (auc - ref_auc) / np.abs(ref_auc)
    return pd.DataFrame(
        {
            "suite": plan.suite.name,
            "env": plan.suite.env,
            "profile": rep(profs),
            "method": rep(labels),
            "sequence": rep(idx["sequence"]),
            "seed": rep(idx["seed"]),
            "change": np.tile(np.arange(1, n + 1), R),
            "avg_return": auc.ravel(),
            "first_return": first.ravel(),
            "jumpstart": (first - ref_first).ravel(),
            "end_return": end.ravel(),
            "final_return": final.ravel(),
            "forgetting": (end - final).ravel(),
            "forward_transfer": ft.ravel(),
            "threshold": thr.ravel(),
            "iterations_to_threshold": reach.ravel(),
            "reached": (reach <= J).ravel(),
            "finite": gathered["finite"].all(-1).ravel(),
        }
    )


def stream_frames(plan: SeqPlan, gathered, max_delay: int | None = None):
    """(runs, segments, alarms) frames of a stream: per run the average return, alarms,
    false alarms, detected changes and mean delay; per run and segment the average
    return, whether its change was detected and the delay; one row per alarm."""
    import pandas as pd

    idx = plan.index
    per = plan.period
    ret = gathered["avg_return"].astype(np.float64)  # [R, T]
    R, T = ret.shape
    S = T // per
    det = detection_summary(gathered["alarms"], per, max_delay or plan.spec.max_delay)
    profs, labels = _labels(plan)
    trig = np.asarray(plan.spec.triggers)[idx["trigger"]]
    seg_ret = ret.reshape(R, S, per).mean(-1)
    delay = np.concatenate([np.full((R, 1), np.nan), det["delay"]], 1)
    detected = np.concatenate([np.zeros((R, 1), bool), det["detected"]], 1)
    base = {
        "suite": plan.suite.name,
        "env": plan.suite.env,
        "profile": profs,
        "method": labels,
        "trigger": trig,
        "sequence": idx["sequence"],
        "seed": idx["seed"],
    }
    runs = pd.DataFrame(
        {
            **base,
            "run": np.arange(R),
            "avg_return": ret.mean(-1),
            "avg_return_after_first_change": ret[:, per:].mean(-1) if S > 1 else np.nan,
            "alarms": det["alarms"],
            "false_alarms": det["false_alarms"],
            "detected": det["detected"].sum(-1),
            "changes": S - 1,
            "mean_delay": _row_nanmean(det["delay"]),
            "resets": gathered["resets"].sum(-1),
            "finite": gathered["finite"].all(-1),
        }
    )
    rep = lambda a: np.repeat(np.asarray(a), S)  # noqa: E731
    segments = pd.DataFrame(
        {
            **{k: rep(v) if np.ndim(v) else v for k, v in base.items()},
            "run": rep(np.arange(R)),
            "segment": np.tile(np.arange(S), R),
            "avg_return": seg_ret.ravel(),
            "first_return": ret.reshape(R, S, per)[..., 0].ravel(),
            "detected": detected.ravel(),
            "delay": delay.ravel(),
        }
    )
    r_i, t_i = np.nonzero(np.asarray(gathered["alarms"], bool))
    alarms = pd.DataFrame(
        {
            "run": r_i,
            "profile": profs[r_i],
            "method": labels[r_i],
            "trigger": trig[r_i],
            "sequence": idx["sequence"][r_i],
            "seed": idx["seed"][r_i],
            "iteration": t_i,
            "segment": t_i // per,
        }
    )
    return runs, segments, alarms


def _row_nanmean(x: np.ndarray) -> np.ndarray:
    """Mean over the last axis of the finite entries; NaN for a row with none."""
    ok = np.isfinite(x)
    n = ok.sum(-1)
    return np.where(n > 0, np.where(ok, x, 0.0).sum(-1) / np.maximum(n, 1), np.nan)


def mean_curves(plan: SeqPlan, gathered):
    """Seed- and sequence-mean return along the sequence (or stream) per profile, method
    (and trigger): one row per iteration, the x axis of the figure. Runs with a
    non-finite value are left out (as in the tables; ``runs`` counts those kept, NaN
    where none is); a stream's ``alarm_rate`` is over every run."""
    import pandas as pd

    idx = plan.index
    ret = gathered["avg_return"].reshape(len(gathered["avg_return"]), -1).astype(np.float64)
    T = ret.shape[1]
    profs, labels = _labels(plan)
    trig = (
        np.asarray(plan.spec.triggers)[idx["trigger"]]
        if plan.spec.kind == "stream"
        else np.full(len(ret), "")
    )
    per = plan.period if plan.spec.kind == "stream" else plan.suite.iterations
    frames = []
    groups = {}
    for r in range(len(ret)):
        groups.setdefault((profs[r], labels[r], trig[r]), []).append(r)
    extra = {}
    if plan.spec.kind == "stream":
        extra["alarm_rate"] = np.asarray(gathered["alarms"], np.float64)
    ok = gathered["finite"].reshape(len(ret), -1).all(1)
    for (p, m, t), rows in groups.items():
        kept = [r for r in rows if ok[r]]
        d = {
            "profile": p,
            "method": m,
            "trigger": t,
            "iteration": np.arange(T),
            "change": np.arange(T) // per,
            "avg_return": ret[kept].mean(0) if kept else np.full(T, np.nan),
            "runs": len(kept),
        }
        for k, v in extra.items():
            d[k] = v[rows].mean(0)
        frames.append(pd.DataFrame(d))
    return pd.concat(frames, ignore_index=True)


def _write_frame(df, path: pathlib.Path) -> list[pathlib.Path]:
    tmp = path.with_suffix(".tmp")
    df.to_csv(tmp, index=False, float_format=CSV_FLOAT_FORMAT)
    os.replace(tmp, path)
    written = [path]
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        return written
    pq = path.with_suffix(".parquet")
    tmp = pq.with_suffix(".parquet.tmp")
    df.to_parquet(tmp, index=False)
    os.replace(tmp, pq)
    return written + [pq]


def write_outputs(plan: SeqPlan, gathered, summary) -> dict[str, pathlib.Path]:
    """summary.json, the tidy tables (CSV, and Parquet where pyarrow is installed) and
    the mean curves, each written atomically (a killed write leaves the old file)."""
    paths = {}
    if jax.process_index() != 0:
        return paths
    if plan.spec.kind == "sequence":
        paths["changes"] = _write_frame(sequence_frame(plan, gathered), plan.out / "changes.csv")[0]
    else:
        runs, segments, alarms = stream_frames(plan, gathered)
        paths["runs"] = _write_frame(runs, plan.out / "runs.csv")[0]
        paths["segments"] = _write_frame(segments, plan.out / "segments.csv")[0]
        paths["alarms"] = _write_frame(alarms, plan.out / "alarms.csv")[0]
    paths["curves"] = _write_frame(mean_curves(plan, gathered), plan.out / "curves.csv")[0]
    path = plan.out / "summary.json"
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(summary, indent=2, default=str))
    os.replace(tmp, path)
    paths["summary"] = path
    return paths


__all__ = [
    "REFERENCE",
    "first_reach",
    "mean_curves",
    "sequence_frame",
    "stream_frames",
    "write_outputs",
]
