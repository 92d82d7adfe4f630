"""Loading sweep results: ``runs.parquet`` / ``runs.csv`` and ``summary.json``.

A results root holds one folder per suite, ``<root>/<suite>/runs.parquet`` (or
``runs.csv``, or the per-change partial files ``runs_changes_*.csv`` that
``irljax run --change I`` writes) and ``<root>/<suite>/summary.json``; a suite folder
may also be passed as the root itself.

Tidy schema, one row per (suite, profile, method, change, seed, iteration): suite, env,
profile, method, change, seed, iteration, avg_return (the score: the target policy's
mean return in that iteration), behaviour_return (the mean return of the batch actually
sampled), behaviour, finite, diverged_run. Files written before profiles existed lack
``profile`` (read as :data:`~irljax.report.paper.LEGACY_PROFILE`) and
``behaviour_return`` (read as equal to ``avg_return``).

Every error names the file or folder at fault.
"""

from __future__ import annotations

import json
import os
import pathlib

import pandas as pd

from irljax.report.paper import LEGACY_PROFILE

REQUIRED = ("suite", "method", "change", "seed", "iteration", "avg_return")
ROW_KEYS = ("suite", "profile", "method", "change", "seed", "iteration")


class ResultsError(ValueError):
    """A results file or folder that cannot be read; the message names it."""


def run_files(d: pathlib.Path) -> list[pathlib.Path]:
    """The run table(s) of one suite folder: ``runs.parquet``, else ``runs.csv``, else
    ``runs.csv.gz`` (the packed copy benchmarks/gpu_mujoco.sh brings back), else the
    per-change partial files ``runs_changes_*.{parquet,csv}``; [] when none."""
    for name in ("runs.parquet", "runs.csv", "runs.csv.gz"):
        if (d / name).is_file():
            return [d / name]
    parts = sorted(p for p in d.glob("runs_changes_*.parquet") if p.is_file())
    done = {p.stem for p in parts}
    parts += sorted(p for p in d.glob("runs_changes_*.csv") if p.is_file() and p.stem not in done)
    return sorted(parts)


def results_dirs(root: pathlib.Path) -> list[pathlib.Path]:
    """``root`` itself when it holds runs, then every sub-folder that does."""
    dirs = [root] if run_files(root) else []
    return dirs + sorted(p for p in root.iterdir() if p.is_dir() and run_files(p))


def _check_root(root: pathlib.Path) -> None:
    if not root.exists():
        raise FileNotFoundError(f"results root {root} does not exist")
    if not root.is_dir():
        raise NotADirectoryError(
            f"results root {root} is a file, not a folder; pass the folder that holds "
            "<suite>/runs.csv (or runs.parquet)"
        )


def read_table(path: pathlib.Path) -> pd.DataFrame:
    """One run table, with errors that name ``path`` (truncated, corrupt, wrong columns)."""
    if path.suffix == ".csv" and not _ends_with_newline(path):
        raise ResultsError(
            f"{path} is truncated: its last line has no newline (an interrupted write?); "
            "re-run the sweep to rewrite it"
        )
    try:
        if path.suffix == ".parquet":
            df = pd.read_parquet(path)
        else:
            df = pd.read_csv(path)
    except ImportError as e:
        raise ResultsError(f"{path}: reading Parquet needs pyarrow ({e})") from e
    except Exception as e:  # pandas/pyarrow raise many types for a damaged file
        raise ResultsError(f"{path} is truncated or corrupt: {type(e).__name__}: {e}") from e
    missing = set(REQUIRED) - set(df.columns)
    if missing:
        raise ResultsError(f"{path} lacks column(s) {sorted(missing)}")
    if len(df) == 0:
        raise ResultsError(f"{path} has no rows")
    try:
        for col in ("change", "seed", "iteration"):
            if df[col].isna().any():
                raise ValueError(f"empty {col!r}")
            df[col] = df[col].astype(int)
        df["avg_return"] = pd.to_numeric(df["avg_return"], errors="raise").astype(float)
    except (ValueError, TypeError) as e:
        raise ResultsError(
            f"{path} is truncated or corrupt (column values do not parse: {e})"
        ) from e
    return normalise(df)


def _ends_with_newline(path: pathlib.Path) -> bool:
    """Does the file end with a newline (as every CSV that pandas writes does)?"""
    with path.open("rb") as f:
        f.seek(0, os.SEEK_END)
        if f.tell() == 0:
            return True  # empty: read_csv says so
        f.seek(-1, os.SEEK_END)
        return f.read(1) in (b"\n", b"\r")


def _as_bool(s: pd.Series) -> pd.Series:
    if s.dtype == bool:
        return s
    return s.astype(str).str.lower().isin(("true", "1", "1.0"))


def normalise(df: pd.DataFrame) -> pd.DataFrame:
    """Fill the columns that old files lack: profile, behaviour_return, finite, diverged_run."""
    df = df.copy()
    if "profile" not in df:
        df["profile"] = LEGACY_PROFILE
    df["profile"] = df["profile"].fillna(LEGACY_PROFILE).astype(str)
    if "behaviour_return" not in df:
        df["behaviour_return"] = df["avg_return"]
    df["behaviour_return"] = pd.to_numeric(df["behaviour_return"], errors="coerce").astype(float)
    for col, default in (("finite", True), ("diverged_run", False)):
        df[col] = _as_bool(df[col]) if col in df else default
    for col in ("suite", "method"):
        df[col] = df[col].astype(str)
    return df


def load_results(root: str | os.PathLike) -> pd.DataFrame:
    """Concatenate the run tables of every suite folder under ``root`` (and of ``root``).

    Raises FileNotFoundError when ``root`` or any run table is missing,
    NotADirectoryError when ``root`` is a file, :class:`ResultsError` (a ValueError) for a
    truncated or corrupt file or when two folders hold the same suite (their runs would
    be silently mixed).
    """
    root = pathlib.Path(root)
    _check_root(root)
    dirs = results_dirs(root)
    if not dirs:
        raise FileNotFoundError(
            f"no runs.csv or runs.parquet in {root} or its sub-folders "
            "(<root>/<suite>/runs.csv); run a sweep first, or point at the folder that "
            "holds the suite folders"
        )
    frames, seen = [], {}
    for d in dirs:
        parts = [read_table(f) for f in run_files(d)]
        df = pd.concat(parts, ignore_index=True).drop_duplicates(subset=list(ROW_KEYS))
        for s in df["suite"].unique():
            if s in seen:
                raise ResultsError(
                    f"suite {s!r} appears in both {seen[s]} and {d}; move one of them away"
                )
            seen[s] = d
        frames.append(df)
    return pd.concat(frames, ignore_index=True)


def load_summaries(root: str | os.PathLike) -> dict[str, dict]:
    """``summary.json`` of every suite folder under ``root``, keyed by suite name. A summary
    that does not parse is skipped: the tables then lack only its timings and device."""
    root = pathlib.Path(root)
    _check_root(root)
    out: dict[str, dict] = {}
    for d in results_dirs(root):
        candidates = [d / "summary.json", *sorted(d.glob("summary_changes_*.json"))]
        p = next((c for c in candidates if c.is_file()), None)
        if p is None:
            continue
        try:
            s = json.loads(p.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError):
            continue
        if isinstance(s, dict):
            manifest = _read_manifest(d / "manifest.json")
            used, own = _manifest_pretrain(manifest)
            if used and "pretrain_iterations" not in s:
                s["pretrain_iterations"] = used
            if own:
                s["pretrain_iterations_own"] = own
            ov = manifest_overrides(manifest)
            if ov:
                s["overrides"] = ov
            out[s.get("suite", d.name)] = s
    return out


def _read_manifest(path: pathlib.Path):
    """A sweep's parsed ``manifest.json``; None where it is absent or does not parse."""
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def _manifest_pretrain(manifest) -> tuple[dict[str, int], dict[str, int]]:
    """From a sweep's parsed ``manifest.json``: ({profile: pretraining iterations run},
    {profile: that profile's own length}); empty where the manifest is absent or
    unreadable (the summaries written before they carried the length).
    ``pretrain_iterations: null`` there means each profile's own length."""
    try:
        suite = manifest["suite"]
        profiles = [str(p) for p in suite.get("profiles") or []]
        n = suite["pretrain_iterations"]
        name, kind = str(suite.get("name", "")), str(suite.get("suite_kind", ""))
    except (KeyError, TypeError, AttributeError):  # None, or not a sweep's manifest
        return {}, {}
    own = {p: v for p in profiles if (v := own_pretrain(p, name, kind)) is not None}
    if n is None:
        return dict(own), own
    if isinstance(n, int) and not isinstance(n, bool):
        return {p: n for p in profiles}, own
    return {}, own


def manifest_overrides(manifest) -> dict[str, float]:
    """The user's ``--set`` (method) and ``--env-set`` (``env.`` prefixed) numbers recorded
    in a sweep's parsed ``manifest.json``; empty where there are none or the manifest is
    absent or unreadable."""
    try:
        method, env = manifest.get("method_overrides") or {}, manifest.get("env_overrides") or {}
        return {**dict(method), **{f"env.{k}": v for k, v in dict(env).items()}}
    except (ValueError, TypeError, AttributeError):
        return {}


def own_pretrain(profile: str, suite: str, suite_kind: str) -> int | None:
    """The profile's own pretraining length for ``suite`` (the authors' scripts' for
    ``public-code`` and ``paper``; :mod:`irljax.profiles`); None where unknown."""
    from irljax import profiles as P  # the report reads files; profiles pulls in jax

    try:
        return P.pretrain_iterations(P.get_profile(profile, suite_kind), suite)
    except (ValueError, KeyError, TypeError):
        return None


def profile_lr(summaries: dict[str, dict], suite: str, profile: str) -> float | None:
    """The learning rate of ``profile`` on ``suite`` as the sweep recorded it in
    summary.json: ``profile_lr: {name: lr}``, or ``profiles: {name: {"lr": lr}}`` (a
    plain list of profile names carries none); else None."""
    sm = summaries.get(suite) or {}
    candidates = []
    if isinstance(sm.get("profile_lr"), dict):
        candidates.append(sm["profile_lr"].get(profile))
    if isinstance(sm.get("profiles"), dict) and isinstance(sm["profiles"].get(profile), dict):
        candidates.append(sm["profiles"][profile].get("lr"))
    for v in candidates:
        try:
            return float(v)
        except (TypeError, ValueError):
            continue
    return None
