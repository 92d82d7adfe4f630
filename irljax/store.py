"""Persistence of a sweep: checksummed orbax checkpoints, the manifest that a resumed
folder must match, the folder lock and the tidy output (runs.csv / runs.parquet).

Folder layout of one suite::

    <out>/manifest.json       suite, config, code version, package versions, chunk size
    <out>/pretrain/           orbax: pretrained policies + pretraining curves
    <out>/chunks/chunk_00000/ orbax: per-run results of one chunk
    <out>/runs.csv            tidy per-iteration results (pandas; runs.parquet beside it)
    <out>/summary.json        wall time over sessions, env-steps/s, diverged runs
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import os
import pathlib
import sys
import threading

import jax
import numpy as np

import irljax

FORMAT_VERSION = 2


class CheckpointError(RuntimeError):
    """A results folder that cannot be resumed: corrupt, or from another config/code version."""


def code_version() -> str:
    """irljax version + a hash of the sources that shape results: the library's
    training modules and the environments, parsed (comments and formatting do not
    count), excluding the report and the command line."""
    h = hashlib.sha256()
    root = pathlib.Path(__file__).resolve().parent.parent
    for pkg in ("irljax", "envs"):
        for f in sorted((root / pkg).rglob("*")):
            rel = f.relative_to(root).as_posix()
            if "__pycache__" in f.parts or rel.startswith(_NOT_HASHED):
                continue
            if f.suffix == ".py":
                h.update(rel.encode())
                h.update(_parsed(f))
            elif f.suffix == ".xml":
                h.update(rel.encode())
                h.update(f.read_bytes())
    return f"{irljax.__version__}+{h.hexdigest()[:12]}"


# source bytes -> their parsed form, as code_version hashes it: a bench computes the
# version once per suite's manifest and parsing every module took 0.2-0.3 s each time
_PARSED: dict[bytes, bytes] = {}


def _parsed(path: pathlib.Path) -> bytes:
    import ast

    key = hashlib.sha256(path.read_bytes()).digest()
    if key not in _PARSED:
        _PARSED[key] = ast.dump(ast.parse(path.read_text())).encode()
    return _PARSED[key]


# The distributions whose versions shape a run's floats (MuJoCo's model compiler and
# MJX's physics, JAX's kernels, the optimisers), recorded in every manifest and session.
SOFTWARE = (
    "jax",
    "jaxlib",
    "numpy",
    "flax",
    "optax",
    "chex",
    "mujoco",
    "mujoco-mjx",
    "brax",
    "orbax-checkpoint",
)


def software_versions() -> dict[str, str]:
    """``{"python": ..., distribution: version, ..., "cpu": ...}`` for :data:`SOFTWARE`
    (read from the installed metadata, importing none of them; "absent" for one not
    installed), the CPU (:func:`host_cpu`) and ``XLA_FLAGS`` where set. Two results
    folders computed under other MuJoCo / JAX versions or on another CPU can differ in
    float rounding (XLA:CPU compiles for the host's instruction set: on Reacher I,
    AVX-512 against AVX2 moves a pretrained policy's return by 3, RESULTS 3), and 500
    pretraining iterations can carry that into another policy, so these travel with the
    numbers."""
    import importlib.metadata as md
    import platform

    out = {"python": platform.python_version()}
    for name in SOFTWARE:
        try:
            out[name] = md.version(name)
        except md.PackageNotFoundError:
            out[name] = "absent"
    out["cpu"] = host_cpu()
    if os.environ.get("XLA_FLAGS"):
        out["XLA_FLAGS"] = os.environ["XLA_FLAGS"]
    return out


def host_cpu() -> str:
    """The CPU XLA:CPU compiles for, as "model (machine, widest vector extension)",
    e.g. "Intel(R) Xeon(R) Processor (x86_64, avx512f)" (from /proc/cpuinfo where
    there is one)."""
    import platform

    model, flags = platform.processor() or "unknown", set()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                key, _, value = line.partition(":")
                if key.strip() == "model name":
                    model = value.strip()
                elif key.strip() == "flags":
                    flags = set(value.split())
                    break
    except OSError:
        pass
    isa = next((x for x in ("avx512f", "avx2", "avx", "sse4_2") if x in flags), None)
    return f"{model} ({platform.machine()}{', ' + isa if isa else ''})"


def software_differences(old: dict | None, new: dict) -> list[str]:
    """``["mujoco 4.1.0 -> 4.2.0", ...]``: the packages whose versions differ between a
    folder's record ``old`` (none for a folder written before versions were recorded)
    and ``new``."""
    if not old:
        return []
    return [
        f"{k} {'?' if a is None else a} -> {'?' if b is None else b}"
        for k, a, b in _diff_paths(old, new)
    ]


_NOT_HASHED = (
    "irljax/report",
    "irljax/cli.py",
    "irljax/cli_options.py",
    "irljax/cli_sequence.py",
    "irljax/render_run.py",
    "irljax/__main__.py",
)


def _checkpointer():
    """orbax's PyTree checkpointer. Multi-process: its barriers go through the
    distributed runtime's client (host-side, ``active_processes`` = every process),
    not orbax's default device-collective barrier, which would queue behind the chunk
    in flight and make each checkpoint write wait for the next chunk."""
    import orbax.checkpoint as ocp

    if not multi_process():
        return ocp.PyTreeCheckpointer()
    mp = ocp.options.MultiprocessingOptions(
        primary_host=0, active_processes=set(range(jax.process_count()))
    )
    return ocp.Checkpointer(
        ocp.PyTreeCheckpointHandler(multiprocessing_options=mp), multiprocessing_options=mp
    )


CHECKSUM_KEY = "sha256"


def tree_digest(tree) -> np.ndarray:
    """sha256 over every leaf's path, dtype, shape and bytes, as uint8 [32]."""
    h = hashlib.sha256()
    for path, leaf in jax.tree_util.tree_flatten_with_path(tree)[0]:
        a = np.ascontiguousarray(np.asarray(leaf))
        h.update(jax.tree_util.keystr(path).encode())
        h.update(f"{a.dtype.str}{a.shape}".encode())
        h.update(a.tobytes())
    return np.frombuffer(h.digest(), np.uint8).copy()


def _as_array_if_scalar(x):
    return np.asarray(x) if isinstance(x, (np.generic, bool, int, float)) else x


def save_tree(path: pathlib.Path, tree: dict) -> None:
    """Atomic save (orbax writes a temporary folder and renames it when complete) with a
    checksum of the data, verified by :func:`load_tree`. Called on every process:
    orbax's save is collective and writes from the primary. Numeric scalars are stored
    as 0-d arrays (orbax restores a numpy scalar as a Python number, which would fail
    the checksum)."""
    tree = jax.tree.map(_as_array_if_scalar, tree)
    tree = {**tree, CHECKSUM_KEY: tree_digest(tree)}
    _checkpointer().save(path.resolve(), tree)


def exists(path: pathlib.Path) -> bool:
    """``path.exists()`` as seen by process 0, the same answer on every process."""
    found = path.exists()
    if multi_process():
        from jax.experimental import multihost_utils

        found = bool(multihost_utils.broadcast_one_to_all(np.int32(found)))
    return found


def load_tree(path: pathlib.Path, what: str) -> dict:
    """Restore a tree saved by :func:`save_tree`; a damaged or altered one is a
    :class:`CheckpointError` naming the folder (nothing is deleted)."""
    try:
        tree = _checkpointer().restore(path.resolve())
    except Exception as e:  # orbax raises many types for damaged folders
        raise CheckpointError(
            f"cannot read {what} at {path}: {type(e).__name__}: {e}. The folder is damaged; "
            f"move it away (it is not deleted automatically) and run again to recompute it."
        ) from e
    stored = tree.pop(CHECKSUM_KEY, None) if isinstance(tree, dict) else None
    if stored is None or not np.array_equal(np.asarray(stored, np.uint8), tree_digest(tree)):
        raise CheckpointError(
            f"{what} at {path} fails its checksum (the data were altered or the folder was "
            "written by another version). Move it away (it is not deleted automatically) "
            "and run again to recompute it."
        )
    return tree


def manifest_for(suite, config, method_overrides, chunk_size, env_overrides=None) -> dict:
    return {
        "format": FORMAT_VERSION,
        "code_version": code_version(),
        "software": software_versions(),
        "suite": dataclasses.asdict(suite),
        "config": dataclasses.asdict(config),
        "method_overrides": method_overrides or {},
        "env_overrides": env_overrides or {},
        "chunk_size": chunk_size,
    }


_MANIFEST_KEYS = (
    "format",
    "code_version",
    "suite",
    "config",
    "method_overrides",
    "env_overrides",
)


def _diff_paths(a, b, prefix=""):
    """[(dotted field, a value, b value)] where two JSON-able trees differ."""
    a, b = _jsonable(a), _jsonable(b)
    if isinstance(a, dict) and isinstance(b, dict):
        out = []
        for k in sorted(set(a) | set(b)):
            out += _diff_paths(a.get(k), b.get(k), f"{prefix}{k}.")
        return out
    return [] if a == b else [(prefix.rstrip("."), a, b)]


def check_or_write_manifest(out: pathlib.Path, manifest: dict) -> dict:
    """Write the manifest of a new folder; for an existing one, demand a match."""
    path = out / "manifest.json"
    if path.exists():
        try:
            old = json.loads(path.read_text())
        except json.JSONDecodeError as e:
            raise CheckpointError(
                f"{path} is not valid JSON ({e}); the results folder is damaged"
            ) from e
        diffs = _diff_paths(
            {k: old.get(k) for k in _MANIFEST_KEYS}, {k: manifest.get(k) for k in _MANIFEST_KEYS}
        )
        if diffs:
            detail = "; ".join(f"{k}: folder has {a!r}, this run {b!r}" for k, a, b in diffs[:8])
            raise CheckpointError(
                f"{out} holds results of a different run ({detail}). Nothing was changed; "
                "choose another --out folder (or move this one away) to start fresh."
            )
        moved = software_differences(old.get("software"), manifest.get("software", {}))
        if moved and jax.process_index() == 0:
            print(
                f"warning: {out} was written with other package versions or on another CPU "
                f"({', '.join(moved)}); "
                "the runs this session computes may differ from those already there in float "
                "rounding (each session's versions are in summary.json)",
                file=sys.stderr,
                flush=True,
            )
        return old
    out.mkdir(parents=True, exist_ok=True)
    if jax.process_index() == 0:
        tmp = path.with_suffix(".json.tmp")
        tmp.write_text(json.dumps(manifest, indent=2, default=str))
        os.replace(tmp, path)
    return manifest


def require_chunk_size(out: pathlib.Path, manifest: dict, chunk_size: int) -> None:
    """A folder resumes only with the chunk size it was written with (the chunks'
    files are numbered by it)."""
    if int(manifest["chunk_size"]) != chunk_size:
        raise CheckpointError(
            f"{out} was written with chunk size {manifest['chunk_size']}, not "
            f"{chunk_size}; resume with the same chunk size (or omit the option)"
        )


def _jsonable(x):
    return json.loads(json.dumps(x, default=str))


def multi_process() -> bool:
    """A multi-process run (asked without starting a JAX backend in a one-process one)."""
    return jax.distributed.is_initialized() and jax.process_count() > 1


# lock file -> [open file, depth, owner, made the folder]: the folders this process holds, and who holds them
_HELD: dict[str, list] = {}
_HELD_GUARD = threading.Lock()


class _lock:
    """An exclusive lock file: a second writer on the same folder stops at once. Re-entrant
    for the thread of the process that holds it (a sweep holds its folders' locks from
    planning to the last file; each suite's own phase takes it again); another thread or
    a forked child is a second writer. The last exit removes the lock file (while still
    holding it) and the folder too when this lock made it and nothing else was written,
    so a run that fails before its first file leaves nothing behind; a process that
    opened the old file before it went checks, once it holds it, that it is still the
    file at the path, and otherwise takes the new one.

    In a multi-process (multi-host) run the processes write one folder together (shared
    storage, as orbax's multi-host checkpoints need): process 0 takes the lock and tells
    the others whether it got it (a collective, so every process enters and leaves the
    same locks in the same order), and a busy folder stops every process."""

    def __init__(self, out: pathlib.Path):
        self.path = pathlib.Path(out) / ".lock"
        self.key = None

    def _busy(self) -> CheckpointError:
        return CheckpointError(
            f"{self.path.parent} is being written by another irljax process; wait for "
            "it to finish or choose another --out folder"
        )

    def __enter__(self):
        if not multi_process():
            return self._acquire()
        from jax.experimental import multihost_utils

        err, busy = None, False
        if jax.process_index() == 0:
            try:
                self._acquire()
            except CheckpointError as e:
                err, busy = e, True
            except BaseException as e:  # any failure: the others must not wait for it
                err = e
        # 0: locked; 1: busy; 2: process 0 failed otherwise
        state = 1 if busy else 2 if err is not None else 0
        state = int(multihost_utils.broadcast_one_to_all(np.int32(state)))
        if err is not None:
            raise err
        if state == 1:
            raise self._busy()
        if state == 2:
            raise CheckpointError(
                f"{self.path.parent}: process 0 could not take the folder's lock (its "
                "error says why); nothing was written"
            )
        return self

    def _acquire(self):
        import fcntl

        owner = (os.getpid(), threading.get_ident())
        made = False
        with _HELD_GUARD:
            for _ in range(5):
                made = made or not self.path.parent.exists()
                self.path.parent.mkdir(parents=True, exist_ok=True)
                self.key = str(self.path.resolve())
                held = _HELD.get(self.key)
                if held is not None:
                    if held[2] != owner:
                        raise self._busy()
                    held[1] += 1
                    return self
                try:
                    fd = open(self.path, "a")  # noqa: SIM115
                except FileNotFoundError:  # its holder removed the folder as it finished
                    continue
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                except OSError as e:
                    fd.close()
                    raise self._busy() from e
                try:  # the file locked must still be the one at the path: a holder that
                    # finished removed it after this process opened it
                    same = os.path.samestat(os.fstat(fd.fileno()), os.stat(self.path))
                except FileNotFoundError:
                    same = False
                if same:
                    _HELD[self.key] = [fd, 1, owner, made]
                    return self
                fd.close()
        raise self._busy()

    def __exit__(self, *exc):
        import fcntl

        if multi_process() and jax.process_index() != 0:  # process 0 holds the lock
            return
        with _HELD_GUARD:
            held = _HELD[self.key]
            held[1] -= 1
            if held[1] == 0:
                del _HELD[self.key]
                try:  # removed while still held: an opener that lost the race sees it go
                    with contextlib.suppress(OSError):
                        self.path.unlink(missing_ok=True)
                finally:
                    fcntl.flock(held[0], fcntl.LOCK_UN)
                    held[0].close()
                if held[3]:
                    with contextlib.suppress(OSError):
                        self.path.parent.rmdir()  # only if empty


def tidy_frame(plan, gathered):
    """One row per (profile, method, change, seed, iteration). ``plan``: the sweep's
    plan (its suite, variants and run index)."""
    import pandas as pd

    idx = plan.index
    R, J = gathered["avg_return"].shape
    diverged = ~gathered["finite"].all(axis=1)
    labels = np.asarray([v.label for v in plan.variants])[idx["method"]]
    profs = np.asarray([v.profile for v in plan.variants])[idx["method"]]
    return pd.DataFrame(
        {
            "suite": plan.suite.name,
            "env": plan.suite.env,
            "profile": np.repeat(profs, J),
            "method": np.repeat(labels, J),
            "change": np.repeat(idx["change"], J),
            "seed": np.repeat(idx["seed"], J),
            "iteration": np.tile(np.arange(J), R),
            "avg_return": gathered["avg_return"].ravel(),
            "behaviour_return": gathered["behaviour_return"].ravel(),
            "behaviour": gathered["behaviour"].ravel(),
            "grad_norm": gathered["grad_norm"].ravel(),
            "ess": gathered["ess"].ravel(),
            "finite": gathered["finite"].ravel(),
            "diverged_run": np.repeat(diverged, J),
        }
    )


# Seven significant digits: a float32 return such as -127.9432 keeps its 4th decimal in
# runs.csv, so tables recomputed from the csv (or its committed .csv.gz copy) agree with
# runs.parquet to 1e-4 (``%.5g`` rounded returns above 100 to 0.01).
CSV_FLOAT_FORMAT = "%.7g"


def _csv_column(values: np.ndarray, float_format: str) -> tuple[str, list] | None:
    """(format code, Python values) of one numeric or boolean column for
    :func:`write_csv`, each value printing as ``DataFrame.to_csv`` prints it; None for
    another kind."""
    kind = values.dtype.kind
    if kind == "f":
        if np.isnan(values).any():  # to_csv writes NaN as an empty field
            return "%s", ["" if v != v else float_format % v for v in values.tolist()]
        return float_format, values.tolist()
    if kind in "biu" and values.size:
        lo, hi = int(values.min()), int(values.max())
        if 0 <= lo and hi < 1 << 16:  # small counts (iteration, seed, flags): a lookup
            table = np.asarray([str(v) for v in np.arange(hi + 1).astype(values.dtype)], object)
            return "%s", table[values.astype(np.intp)].tolist()
        return "%s", values.tolist()
    return None


def write_csv(
    df, path: pathlib.Path, float_format: str = CSV_FLOAT_FORMAT, block: int = 200_000
) -> None:
    """``df.to_csv(path, index=False, float_format=float_format)``, the same bytes, about
    three times faster on a sweep's runs table (a million rows: seconds that every
    ``bench`` paid once per suite): each column is turned into Python values at once and
    a ``block`` of rows printed by one ``%`` format. A frame it cannot print exactly so
    (a text field that needs quoting, an empty one, another column type) goes through
    pandas."""
    import pandas as pd

    cols, text_cols = list(df.columns), []
    if len(cols) < 2 or any(
        not isinstance(c, str) or not c or any(ch in c for ch in ',"\r\n') for c in cols
    ):  # a one-column row of an empty field, a header that needs quoting
        return df.to_csv(path, index=False, float_format=float_format)
    for c in cols:
        dtype = df[c].dtype
        if not (isinstance(dtype, np.dtype) and dtype.kind in "fbiu"):
            if not pd.api.types.is_string_dtype(dtype):  # nullable ints, dates, ...
                return df.to_csv(path, index=False, float_format=float_format)
            text_cols.append(c)
    codes_of = {}  # a text column as (codes, its distinct values): few distinct, many rows
    for c in text_cols:
        codes, uniques = pd.factorize(df[c])
        uniques = np.asarray(uniques, dtype=object)
        bad = (codes < 0).any() or any(
            type(u) is not str or not u or any(ch in u for ch in ',"\r\n') for u in uniques
        )
        if bad:
            return df.to_csv(path, index=False, float_format=float_format)
        codes_of[c] = (codes, uniques)
    n, w, nl = len(df), len(cols), os.linesep
    with open(path, "w", newline="", encoding="utf-8") as f:
        f.write(",".join(cols) + nl)
        for a in range(0, n, block):
            b = min(n, a + block)
            vals: list = [None] * ((b - a) * w)
            fmt = []
            for j, c in enumerate(cols):
                if c in codes_of:
                    codes, uniques = codes_of[c]
                    code, vs = "%s", uniques[codes[a:b]].tolist()
                else:
                    got = _csv_column(df[c].to_numpy()[a:b], float_format)
                    if got is None:  # not reached for the kinds checked above
                        raise TypeError(f"column {c!r} of dtype {df[c].dtype}")
                    code, vs = got
                fmt.append(code)
                vals[j::w] = vs
            f.write(((",".join(fmt) + nl) * (b - a)) % tuple(vals))


def write_tidy(path: pathlib.Path, plan, gathered) -> None:
    """runs.csv (and runs.parquet where pyarrow is installed), written atomically."""
    df = tidy_frame(plan, gathered)
    tmp = path.with_suffix(".tmp")
    write_csv(df, tmp)
    os.replace(tmp, path)
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        return
    pq = path.with_suffix(".parquet")
    tmp = pq.with_suffix(".parquet.tmp")
    df.to_parquet(tmp, index=False)
    os.replace(tmp, pq)


def write_json(path: pathlib.Path, obj) -> None:
    """Write ``obj`` as indented JSON, atomically (a temporary file renamed)."""
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(obj, indent=2))
    os.replace(tmp, path)


def recorded_chunk_size(out: pathlib.Path) -> int | None:
    """The chunk size in ``out``'s manifest (a resumed folder keeps its own); None for a
    new folder or an unreadable manifest (:func:`check_or_write_manifest` then says why)."""
    path = out / "manifest.json"
    if not path.exists():
        return None
    try:
        return int(json.loads(path.read_text())["chunk_size"])
    except Exception:
        return None


def add_session(summary: dict, path: pathlib.Path, wall, seconds, runs: int, pre_seconds) -> dict:
    """``summary`` with the sessions recorded in the summary file at ``path`` (a resumed
    sweep reports the time of every session that computed), this one appended when it
    computed anything, and their totals."""
    sessions = []
    if path.exists():
        try:
            sessions = json.loads(path.read_text()).get("sessions", [])
        except json.JSONDecodeError:
            sessions = []
    if runs or pre_seconds:
        sessions.append(
            {
                "wall_seconds": wall,
                "compute_seconds": seconds,
                "runs": runs,
                "software": software_versions(),
            }
        )
    summary["sessions"] = sessions
    summary["wall_seconds_all_sessions"] = sum(x["wall_seconds"] for x in sessions)
    summary["compute_seconds_all_sessions"] = sum(x["compute_seconds"] for x in sessions)
    return summary
