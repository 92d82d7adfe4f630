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

import dataclasses
import json
import os
import pathlib
from collections.abc import Sequence

import pandas as pd

from irljax.report.paper import LEGACY_PROFILE, LR_TAG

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


#: the manifest's suite fields that fix which changes are drawn (change c's draw does
#: not depend on how many there are: tests/test_paired.py checks it)
SAME_DRAW = ("env", "seed")
#: what else two folders merged into one table must share (:func:`load_merged` with
#: ``same_runs``): the manifest's suite and config fields that shape every run's score
SAME_RUNS = ("iterations", "pretrain_iterations", "batch_episodes", "learner", "suite_kind")
SAME_CONFIG = ("horizon", "hidden", "cg_iters", "ls_steps")


def suite_manifests(root: pathlib.Path) -> dict[str, dict]:
    """suite name -> {"draw": its :data:`SAME_DRAW` fields, "runs": its :data:`SAME_RUNS`
    and :data:`SAME_CONFIG` fields, "overrides": its ``--set`` / ``--env-set``}, for every
    suite folder :func:`load_results` reads under ``root`` that has a manifest.json."""
    out = {}
    for d in results_dirs(pathlib.Path(root)):
        path = d / "manifest.json"
        if not path.is_file():
            continue
        try:
            m = json.loads(path.read_text())
            suite, config = m["suite"], m.get("config") or {}
            out[str(suite.get("name", d.name))] = {
                "draw": {k: suite.get(k) for k in SAME_DRAW},
                "runs": {
                    **{k: suite.get(k) for k in SAME_RUNS},
                    **{f"config.{k}": config.get(k) for k in SAME_CONFIG},
                },
                "overrides": manifest_overrides(m),
            }
        except (ValueError, KeyError, TypeError, AttributeError) as e:
            raise ResultsError(f"{path} is not a readable manifest ({e})") from e
    return out


def check_same_draws(
    seen: dict[str, tuple[dict, pathlib.Path]], other: pathlib.Path, same_runs: bool = False
) -> dict[str, dict]:
    """Raise :class:`ResultsError` when a suite of ``other`` was drawn with other changes
    than the same suite in the folders read before it (``seen``: suite -> its
    :func:`suite_manifests` entry and the first folder that had it), or, with
    ``same_runs``, was run with other iterations, batch, pretraining or network; add
    ``other``'s suites to ``seen``. Returns ``other``'s :func:`suite_manifests`."""
    theirs = suite_manifests(other)
    for name, b in sorted(theirs.items()):
        if name not in seen:
            seen[name] = (b, other)
            continue
        a, first = seen[name]
        for part, what in (("draw", "pairing by change would compare different changes"),
                           ("runs", "their scores are not comparable in one table")):  # fmt: skip
            if part == "runs" and not same_runs:
                continue
            bad = [f"{k}: {a[part][k]!r} vs {v!r}" for k, v in b[part].items() if a[part][k] != v]
            if bad:
                verb = "drawn" if part == "draw" else "run"
                raise ResultsError(
                    f"suite {name!r} of {other} was not {verb} like the one in {first} "
                    f"({'; '.join(bad)}); {what}"
                )
    return theirs


def parse_also(item: str, need_tag: bool = True) -> tuple[pathlib.Path, str | None]:
    """``DIR@TAG`` (or, where ``need_tag`` is False, ``DIR``) -> (folder, tag or None).
    Where the tag is optional, an existing folder is taken whole (its path may hold an
    ``@``). A tag holds no ``/`` and does not start with ``lr=`` (the step-size variants'
    ``@lr=``)."""
    if not need_tag and pathlib.Path(item).is_dir():
        return pathlib.Path(item), None
    folder, sep, tag = item.rpartition("@")
    if not sep:
        if need_tag:
            raise ValueError(f"--also wants DIR@TAG, got {item!r}")
        return pathlib.Path(item), None
    if not folder or not tag or "/" in tag or tag.startswith("lr="):
        raise ValueError(
            f"--also wants DIR@TAG{'' if need_tag else ' or DIR'} (a TAG without '/', not "
            f"starting with 'lr='), got {item!r}"
        )
    return pathlib.Path(folder), tag


def tagged(method: str, tag: str) -> str:
    """``METHOD@TAG``; a step-size variant ``iw@lr=0.05`` becomes ``iw@TAG@lr=0.05``."""
    base, sep, lr = method.partition(LR_TAG)
    return f"{base}@{tag}{sep}{lr}"


@dataclasses.dataclass
class Merged:
    """What :func:`load_merged` read: ``folders`` (the root first), ``source``:
    {(suite, profile, method): index into folders}, ``overrides``: {(index, suite): the
    folder's ``--set`` / ``--env-set`` for it, or None where it has no manifest}."""

    folders: list[pathlib.Path]
    source: dict[tuple[str, str, str], int]
    overrides: dict[tuple[int, str], dict | None]


def load_merged(
    root: str | os.PathLike,
    also: Sequence[tuple[pathlib.Path, str | None]] = (),
    with_sources: bool = False,
    same_runs: bool = True,
):
    """:func:`load_results` of ``root`` and of every ``also`` folder, in one table. A
    folder with a tag has its methods renamed METHOD@TAG (:func:`tagged`: the same method
    under another setting); one without keeps their names (methods run in a separate
    sweep of the same changes). A suite two folders hold must have been drawn alike in
    both (:func:`check_same_draws`) and, with ``same_runs`` (a report: the all-iteration
    means must be comparable), run alike, over the same (change, seed) runs and
    iterations; a (suite, profile, method) may come from one folder only. Else a
    :class:`ResultsError` naming both folders. With ``with_sources``: (table,
    :class:`Merged`)."""
    root = pathlib.Path(root)
    df = load_results(root)
    folders = [root, *(pathlib.Path(f) for f, _ in also)]
    seen: dict[str, tuple[dict, pathlib.Path]] = {}
    manifests = [check_same_draws(seen, root)] if also else [{}]
    source = dict.fromkeys(_cells(df), 0)
    frames, grids = [df], (_grids(df, root) if also and same_runs else {})
    for i, (folder, tag) in enumerate(also, 1):
        more = load_results(folder)  # first: its errors name a missing folder
        if folder.resolve() == root.resolve() and not tag:
            raise ResultsError(f"--also {folder} is the results root itself")
        manifests.append(check_same_draws(seen, folder, same_runs))
        if tag:
            more["method"] = [tagged(m, tag) for m in more["method"].astype(str)]
        for k in _cells(more):
            if k in source:
                raise ResultsError(
                    f"{'/'.join(k)} (suite/profile/method) is in both {folders[source[k]]} and "
                    f"{folder}; a method may come from one folder only (another setting of "
                    "it: --also DIR@TAG names its methods METHOD@TAG)"
                )
            source[k] = i
        if same_runs:
            for suite, grid in _grids(more, folder).items():
                first = grids.setdefault(suite, grid)
                if first[0] != grid[0]:
                    raise ResultsError(
                        f"suite {suite!r} of {folder} holds other runs or iterations than "
                        f"the one in {first[1]} ({grid[0][2]} against {first[0][2]}); their "
                        "all-iteration means are not comparable in one table"
                    )
        frames.append(more)
    df = pd.concat(frames, ignore_index=True)
    if not with_sources:
        return df
    overrides = {
        (i, suite): (m[suite]["overrides"] if suite in m else None)
        for i, m in enumerate(manifests)
        for suite in {k[0] for k, j in source.items() if j == i}
    }
    return df, Merged(folders, source, overrides)


def _cells(df: pd.DataFrame) -> list[tuple[str, str, str]]:
    keys = df[["suite", "profile", "method"]].drop_duplicates().astype(str)
    return [tuple(r) for r in keys.itertuples(index=False)]


def _grids(df: pd.DataFrame, folder: pathlib.Path) -> dict[str, tuple[tuple, pathlib.Path]]:
    """suite -> ((its (change, seed) runs, its iterations, a description), folder)."""
    out = {}
    for suite, g in df.groupby("suite"):
        runs = frozenset(zip(g["change"], g["seed"], strict=True))
        its = frozenset(g["iteration"])
        n_c, n_s = g["change"].nunique(), g["seed"].nunique()
        text = f"{n_c} changes x {n_s} seeds, {len(runs)} runs, {len(its)} iterations"
        out[str(suite)] = ((runs, its, text), folder)
    return out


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
    {profile: that profile's own length}), by the sweep's own rule
    (:func:`irljax.profiles.pretrain_lengths`; ``pretrain_iterations: null`` there means
    each profile's own length); empty where the manifest is absent or unreadable (the
    summaries written before they carried the length). A profile this version does not
    know is left out of what needs its own length."""
    try:
        suite = manifest["suite"]
        profiles = [str(p) for p in suite.get("profiles") or []]
        n = suite["pretrain_iterations"]
        name, kind = str(suite.get("name", "")), str(suite.get("suite_kind", ""))
    except (KeyError, TypeError, AttributeError):  # None, or not a sweep's manifest
        return {}, {}
    own = _lengths(profiles, name, kind)
    if n is None:
        return dict(own), own
    if isinstance(n, int) and not isinstance(n, bool):
        return _lengths(profiles, name, kind, n), own
    return {}, own


def _lengths(profiles: list[str], suite: str, suite_kind: str, fixed: int | None = None):
    """:func:`irljax.profiles.pretrain_lengths`, profile by profile, leaving out those it
    cannot size."""
    from irljax import profiles as P  # the report reads files; profiles pulls in jax

    out = {}
    for p in profiles:
        try:
            out.update(P.pretrain_lengths([p], suite, suite_kind, fixed))
        except (ValueError, KeyError, TypeError):
            continue
    return out


def manifest_overrides(manifest) -> dict[str, float]:
    """The user's ``--set`` (method) and ``--env-set`` (``env.`` prefixed) numbers recorded
    in a sweep's parsed ``manifest.json``; empty where there are none or the manifest is
    absent or unreadable."""
    try:
        method, env = manifest.get("method_overrides") or {}, manifest.get("env_overrides") or {}
        return {**dict(method), **{f"env.{k}": v for k, v in dict(env).items()}}
    except (ValueError, TypeError, AttributeError):
        return {}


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
