"""The sweep engine: a whole suite (methods x changes x seeds) as one compiled program.

Protocol (SPEC section 5): draw ``changes`` random changes M_{t-1} -> M_t from the
suite seed; pretrain once per change from scratch on M_{t-1}; adapt with every
method on M_t with ``seeds`` seeds. Random numbers are common across methods: run
(method, change, seed) uses the same key for every method.

The run axis (methods x changes x seeds, flattened) is split into fixed-size
chunks (memory stays bounded; the last chunk is padded so one program serves
all) and each chunk is sharded over every visible device with ``jax.shard_map``
over a 1-D mesh: one GPU, many GPUs or a multi-host ``jax.distributed`` job run
the same code. Pretrained policies and every finished chunk are saved with
orbax-checkpoint as they finish, so a killed sweep resumes where it stopped.

Folder layout of one suite::

    <out>/manifest.json       suite, config, code version, chunk size
    <out>/pretrain/           orbax: pretrained policies + pretraining curves
    <out>/chunks/chunk_00000/ orbax: per-run results of one chunk
    <out>/runs.csv            tidy per-iteration results (pandas)
    <out>/summary.json        wall time, env-steps/s, diverged runs, s/iteration
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import pathlib
import time
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

import envs as envs_lib
import irljax
from irljax import methods as M
from irljax.suites import Suite
from irljax.train import TrainConfig, init_policy_shapes, make_adapt

FORMAT_VERSION = 1
RUN_AXIS = "runs"


class CheckpointError(RuntimeError):
    """A results folder that cannot be resumed: corrupt, or from another config/code version."""


# -- configuration ------------------------------------------------------------
def train_config(suite: Suite, pretrain: bool = False, **config_overrides) -> TrainConfig:
    cfg = TrainConfig(
        env=suite.env,
        iterations=suite.pretrain_iterations if pretrain else suite.iterations,
        batch_episodes=suite.batch_episodes,
        learner=suite.learner,
    )
    return cfg.replace(**config_overrides) if config_overrides else cfg


def method_table(suite: Suite, method_overrides: dict[str, float] | None = None):
    """Stacked MethodParams [len(methods)] (+ the pretraining method)."""
    ov = method_overrides or {}
    ms = [M.make_method(n, suite.suite_kind, **ov) for n in suite.methods]
    # Pretraining follows the protocol (plain learner from scratch): only the base
    # learner's numbers carry over, never adaptation mechanisms.
    learner_ov = {k: v for k, v in ov.items() if k in LEARNER_FIELDS}
    return M.stack_methods(ms), M.make_method("scratch", suite.suite_kind, **learner_ov)


LEARNER_FIELDS = ("lr", "gamma", "baseline", "max_kl", "cg_damping")


def code_version() -> str:
    """irljax version + a hash of the library and environment sources."""
    h = hashlib.sha256()
    root = pathlib.Path(__file__).resolve().parent.parent
    for pkg in ("irljax", "envs"):
        for f in sorted((root / pkg).rglob("*")):
            if f.suffix in (".py", ".xml") and "__pycache__" not in f.parts:
                h.update(f.relative_to(root).as_posix().encode())
                h.update(f.read_bytes())
    return f"{irljax.__version__}+{h.hexdigest()[:12]}"


def auto_chunk_size(suite: Suite, n_devices: int, platform: str) -> int:
    """Runs per chunk: everything at once on an accelerator for small problems,
    small chunks on CPU (progress granularity), always a multiple of n_devices."""
    env = envs_lib.make(suite.env)
    per_run_bytes = (
        suite.batch_episodes * (env.horizon or 100) * (env.obs_size + env.action_size + 4) * 4 * 12
    )
    budget = (8 << 30) if platform != "cpu" else (1 << 30)
    cap = max(1, budget // max(per_run_bytes, 1))
    if platform == "cpu":
        cap = min(cap, 64)
    size = int(min(suite.runs, cap))
    return int(math.ceil(size / n_devices) * n_devices)


# -- keys and env params ------------------------------------------------------
def change_params(suite: Suite):
    """(prev, new) EnvParams, each batched [changes]."""
    env = envs_lib.make(suite.env)
    base = jax.random.fold_in(jax.random.key(suite.seed), 0)
    keys = jax.vmap(lambda c: jax.random.fold_in(base, c))(jnp.arange(suite.changes))
    return jax.vmap(env.sample_change)(keys)


def pretrain_keys(suite: Suite):
    base = jax.random.fold_in(jax.random.key(suite.seed), 1)
    return jax.vmap(lambda c: jax.random.fold_in(base, c))(jnp.arange(suite.changes))


def run_index(suite: Suite) -> dict[str, np.ndarray]:
    """Flattened run axis: method-major, then change, then seed. Each [R]."""
    mi, ci, si = np.meshgrid(
        np.arange(len(suite.methods)),
        np.arange(suite.changes),
        np.arange(suite.seeds),
        indexing="ij",
    )
    return {"method": mi.ravel(), "change": ci.ravel(), "seed": si.ravel()}


def adapt_keys(suite: Suite, change: np.ndarray, seed: np.ndarray):
    base = jax.random.fold_in(jax.random.key(suite.seed), 2)
    return jax.vmap(lambda c, s: jax.random.fold_in(jax.random.fold_in(base, c), s))(
        jnp.asarray(change), jnp.asarray(seed)
    )


# -- sharded execution --------------------------------------------------------
def make_mesh(devices=None) -> jax.sharding.Mesh:
    devices = np.asarray(devices if devices is not None else jax.devices())
    return jax.sharding.Mesh(devices, (RUN_AXIS,))


def sharded_vmap(fn, mesh: jax.sharding.Mesh):
    """``jit(shard_map(vmap(fn)))`` with every argument and output split on axis 0."""
    spec = jax.sharding.PartitionSpec(RUN_AXIS)
    mapped = jax.shard_map(jax.vmap(fn), mesh=mesh, in_specs=spec, out_specs=spec, check_vma=False)
    return jax.jit(mapped)


def put_sharded(tree, mesh: jax.sharding.Mesh):
    """Place host arrays (identical on every process) with axis 0 split over the mesh."""
    sharding = jax.sharding.NamedSharding(mesh, jax.sharding.PartitionSpec(RUN_AXIS))

    def put(x):
        if jax.dtypes.issubdtype(getattr(x, "dtype", None), jax.dtypes.prng_key):
            data = np.asarray(jax.random.key_data(x))
            arr = jax.make_array_from_callback(data.shape, sharding, lambda idx: data[idx])
            return jax.random.wrap_key_data(arr)
        x = np.asarray(x)
        return jax.make_array_from_callback(x.shape, sharding, lambda idx: x[idx])

    return jax.tree.map(put, tree)


def to_host(tree):
    """Fetch (possibly multi-host sharded) arrays to numpy on every process."""
    if jax.process_count() > 1:
        from jax.experimental import multihost_utils

        return multihost_utils.process_allgather(tree, tiled=True)
    return jax.tree.map(np.asarray, tree)


# -- persistence --------------------------------------------------------------
def _checkpointer():
    import orbax.checkpoint as ocp

    return ocp.PyTreeCheckpointer()


def save_tree(path: pathlib.Path, tree) -> None:
    """Atomic save (orbax writes a temporary folder and renames it when complete).
    Called on every process: orbax's save is collective and writes from the primary."""
    _checkpointer().save(path.resolve(), tree)


def exists(path: pathlib.Path) -> bool:
    """``path.exists()`` as seen by process 0, the same answer on every process."""
    found = path.exists()
    if jax.process_count() > 1:
        from jax.experimental import multihost_utils

        found = bool(multihost_utils.broadcast_one_to_all(np.int32(found)))
    return found


def load_tree(path: pathlib.Path, what: str):
    try:
        return _checkpointer().restore(path.resolve())
    except Exception as e:  # orbax raises many types for damaged folders
        raise CheckpointError(
            f"cannot read {what} at {path}: {type(e).__name__}: {e}. The folder is damaged; "
            f"move it away (it is not deleted automatically) and run again to recompute it."
        ) from e


def manifest_for(suite, config, method_overrides, chunk_size) -> dict:
    return {
        "format": FORMAT_VERSION,
        "code_version": code_version(),
        "suite": dataclasses.asdict(suite),
        "config": dataclasses.asdict(config),
        "method_overrides": method_overrides or {},
        "chunk_size": chunk_size,
    }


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
        diffs = [
            k
            for k in ("format", "code_version", "suite", "config", "method_overrides")
            if _jsonable(old.get(k)) != _jsonable(manifest.get(k))
        ]
        if diffs:
            detail = "; ".join(
                f"{k}: folder has {old.get(k)!r}, this run {manifest.get(k)!r}" for k in diffs
            )
            raise CheckpointError(
                f"{out} holds results of a different run ({detail}). Nothing was changed; "
                "choose another --out folder (or move this one away) to start fresh."
            )
        return old
    out.mkdir(parents=True, exist_ok=True)
    if jax.process_index() == 0:
        tmp = path.with_suffix(".json.tmp")
        tmp.write_text(json.dumps(manifest, indent=2, default=str))
        os.replace(tmp, path)
    return manifest


def _broadcast(tree, n: int):
    """Repeat every leaf along a new leading axis of size n (host side)."""
    return jax.tree.map(lambda x: np.broadcast_to(np.asarray(x), (n,) + np.shape(x)), tree)


def _take(tree, idx):
    """Index axis 0 of every leaf (host side)."""
    return jax.tree.map(lambda x: np.asarray(x)[idx], tree)


def _jsonable(x):
    return json.loads(json.dumps(x, default=str))


# -- the sweep ------------------------------------------------------------------
@dataclasses.dataclass
class SuiteResult:
    suite: Suite
    out: pathlib.Path
    avg_return: np.ndarray  # [R, J]
    behaviour: np.ndarray  # [R, J]
    finite: np.ndarray  # [R, J]
    index: dict[str, np.ndarray]
    summary: dict[str, Any]


def run_suite(
    suite: Suite,
    out: str | os.PathLike,
    chunk_size: int | None = None,
    method_overrides: dict[str, float] | None = None,
    config_overrides: dict[str, Any] | None = None,
    changes_subset: list[int] | None = None,
    progress: bool = True,
    measure_latency: bool = True,
    devices=None,
) -> SuiteResult:
    """Run (or resume) one suite into ``out``. Returns the gathered results.

    Args:
      suite: what to run. out: its results folder.
      chunk_size: runs per compiled call (None = automatic; a resumed folder keeps its own).
      method_overrides: MethodParams numbers applied to every method (e.g. {"lr": 0.02}).
      config_overrides: TrainConfig fields (e.g. {"optimizer": "sgd"}).
      changes_subset: only these change indices (keys as in the full sweep).
    """
    out = pathlib.Path(out)
    config_overrides = config_overrides or {}
    cfg = train_config(suite, **config_overrides)
    pre_cfg = train_config(suite, pretrain=True, **config_overrides)
    methods, scratch = method_table(suite, method_overrides)  # validates overrides
    mesh = make_mesh(devices)
    n_dev = mesh.devices.size
    platform = mesh.devices.flat[0].platform
    if chunk_size is not None and (not isinstance(chunk_size, int) or chunk_size < 1):
        raise ValueError(f"chunk size must be a positive integer, got {chunk_size!r}")
    if changes_subset is not None:
        if not changes_subset:
            raise ValueError("changes_subset is empty; give at least one change index")
        bad = [c for c in changes_subset if not 0 <= c < suite.changes]
        if bad:
            raise ValueError(f"change index {bad} out of range 0..{suite.changes - 1}")

    existing = out / "manifest.json"
    if existing.exists() and chunk_size is None:
        try:
            chunk_size = int(json.loads(existing.read_text())["chunk_size"])
        except Exception:
            chunk_size = None
    if chunk_size is None:
        chunk_size = auto_chunk_size(suite, n_dev, platform)
    manifest = check_or_write_manifest(out, manifest_for(suite, cfg, method_overrides, chunk_size))
    if int(manifest["chunk_size"]) != chunk_size:
        raise CheckpointError(
            f"{out} was written with chunk size {manifest['chunk_size']}, not {chunk_size}; "
            "resume with the same chunk size (or omit the option)"
        )

    # The compiled batch is the chunk padded to a multiple of the device count, so a
    # folder can be resumed on another number of devices.
    batch = int(math.ceil(chunk_size / n_dev) * n_dev)
    horizon = cfg.horizon or envs_lib.make(cfg.env).horizon
    t_start = time.time()
    prev, new = change_params(suite)
    adapt = make_adapt(cfg)

    # 1. pretraining, one program over all changes
    pre_path = out / "pretrain"
    if exists(pre_path):
        pre = load_tree(pre_path, "pretrained policies")
        theta_prev = pre["params"]
        pre_returns = np.asarray(pre["avg_return"])
    else:
        pretrain = make_adapt(pre_cfg)
        dummy = init_policy_shapes(cfg)
        c = suite.changes
        pre_chunk = min(batch, int(math.ceil(c / n_dev) * n_dev))
        fn = sharded_vmap(pretrain, mesh)
        if progress:
            print(
                f"[{suite.name}] pretraining {c} policies ({pre_cfg.iterations} iterations) ...",
                flush=True,
            )
        thetas, rets = [], []
        for lo in range(0, c, pre_chunk):
            sel = np.arange(lo, lo + pre_chunk) % c  # pad the last chunk
            args = (
                pretrain_keys(suite)[sel],
                _take(prev, sel),
                _broadcast(dummy, pre_chunk),
                _broadcast(scratch, pre_chunk),
            )
            theta, met = to_host(fn(*put_sharded(args, mesh)))
            n = min(pre_chunk, c - lo)
            thetas.append(jax.tree.map(lambda x, n=n: x[:n], theta))
            rets.append(np.asarray(met.avg_return)[:n])
        theta_prev = jax.tree.map(lambda *xs: np.concatenate(xs), *thetas)
        pre_returns = np.concatenate(rets)
        save_tree(pre_path, {"params": theta_prev, "avg_return": pre_returns})

    # 2. adaptation, chunk by chunk
    index = run_index(suite)
    if changes_subset is not None:
        keep = np.isin(index["change"], changes_subset)
        index = {k: v[keep] for k, v in index.items()}
    n_runs = index["method"].size
    keys = adapt_keys(suite, index["change"], index["seed"])
    n_chunks = int(math.ceil(n_runs / chunk_size))
    fn = sharded_vmap(adapt, mesh)
    tag = "" if changes_subset is None else "_changes_" + "-".join(map(str, changes_subset))
    chunk_dir = out / f"chunks{tag}"
    results = []
    steps_done, t_compute = 0, 0.0
    bar = _progress(n_chunks, suite.name, progress)
    for i in range(n_chunks):
        path = chunk_dir / f"chunk_{i:05d}"
        lo, hi = i * chunk_size, min((i + 1) * chunk_size, n_runs)
        if exists(path):
            res = load_tree(path, f"chunk {i}")
            if np.asarray(res["avg_return"]).shape != (hi - lo, cfg.iterations):
                raise CheckpointError(
                    f"chunk {i} at {path} has the wrong shape; the folder is damaged"
                )
        else:
            sel = np.arange(lo, lo + batch) % n_runs  # pad to the compiled batch
            ci = index["change"][sel]
            args = (
                keys[sel],
                _take(new, ci),
                _take(theta_prev, ci),
                _take(methods, index["method"][sel]),
            )
            t0 = time.time()
            _, met = fn(*put_sharded(args, mesh))
            met = to_host(met)
            t_compute += time.time() - t0
            steps_done += (hi - lo) * cfg.iterations * cfg.batch_episodes * horizon
            res = {
                "avg_return": np.asarray(met.avg_return)[: hi - lo],
                "behaviour": np.asarray(met.behaviour)[: hi - lo].astype(np.int8),
                "finite": np.asarray(met.finite)[: hi - lo],
            }
            save_tree(path, res)
        results.append(res)
        bar.update(1)
        if steps_done and t_compute > 0:
            bar.set_postfix_str(f"{steps_done / t_compute:.3g} env-steps/s")
    bar.close()
    gathered = {k: np.concatenate([np.asarray(r[k]) for r in results]) for k in results[0]}
    wall = time.time() - t_start

    latency = None
    if measure_latency:
        latency = measure_seconds_per_iteration(adapt, keys[0], new, theta_prev, methods, cfg)
    diverged = ~gathered["finite"].all(axis=1)
    summary = {
        "suite": suite.name,
        "runs": int(n_runs),
        "chunks": n_chunks,
        "chunk_size": chunk_size,
        "devices": n_dev,
        "platform": platform,
        "device_kind": mesh.devices.flat[0].device_kind,
        "wall_seconds": wall,
        "compute_seconds_this_session": t_compute,
        "env_steps_per_second": (steps_done / t_compute) if t_compute else None,
        "diverged_runs": int(diverged.sum()),
        "seconds_per_iteration_single_run": latency,
        "pretrain_final_return_mean": float(np.nanmean(pre_returns[:, -10:])),
    }
    summary_path = out / f"summary{tag}.json"
    if steps_done == 0 and summary_path.exists():
        # Fully resumed: keep the timings of the session that computed the runs.
        try:
            old = json.loads(summary_path.read_text())
            for k in ("wall_seconds", "compute_seconds_this_session", "env_steps_per_second"):
                summary[k] = old.get(k, summary[k])
            summary["resumed_without_compute"] = True
        except json.JSONDecodeError:
            pass
    if jax.process_index() == 0:
        summary_path.write_text(json.dumps(summary, indent=2))
        write_tidy(out / f"runs{tag}.csv", suite, index, gathered)
    if progress:
        print(
            f"[{suite.name}] {n_runs} runs, wall {wall:.1f}s, "
            f"{summary['env_steps_per_second'] or 0:.3g} env-steps/s, "
            f"{summary['diverged_runs']} diverged",
            flush=True,
        )
    return SuiteResult(
        suite,
        out,
        gathered["avg_return"],
        gathered["behaviour"],
        gathered["finite"],
        index,
        summary,
    )


def measure_seconds_per_iteration(adapt, key, new, theta_prev, methods, cfg, repeats: int = 1):
    """Wall seconds per iteration of ONE run (method 0, change 0) as a separate jitted call:
    the cost an experimenter pays per run without vmap (used for Table II and Fig. 6)."""
    one = jax.jit(adapt)
    args = (
        key,
        jax.tree.map(lambda x: x[0], new),
        jax.tree.map(lambda x: x[0], theta_prev),
        jax.tree.map(lambda x: x[0], methods),
    )
    jax.block_until_ready(one(*args))  # compile
    t0 = time.time()
    for _ in range(repeats):
        jax.block_until_ready(one(*args))
    return (time.time() - t0) / repeats / cfg.iterations


def write_tidy(path: pathlib.Path, suite: Suite, index, gathered) -> None:
    """One row per (method, change, seed, iteration)."""
    import pandas as pd

    R, J = gathered["avg_return"].shape
    diverged = ~gathered["finite"].all(axis=1)
    df = pd.DataFrame(
        {
            "suite": suite.name,
            "env": suite.env,
            "method": np.repeat(np.asarray(suite.methods)[index["method"]], J),
            "change": np.repeat(index["change"], J),
            "seed": np.repeat(index["seed"], J),
            "iteration": np.tile(np.arange(J), R),
            "avg_return": gathered["avg_return"].ravel(),
            "behaviour": gathered["behaviour"].ravel(),
            "finite": gathered["finite"].ravel(),
            "diverged_run": np.repeat(diverged, J),
        }
    )
    tmp = path.with_suffix(".tmp")
    df.to_csv(tmp, index=False, float_format="%.5f")
    os.replace(tmp, path)


class _NoBar:
    def update(self, n):
        pass

    def set_postfix_str(self, s):
        pass

    def close(self):
        pass


class _PrintBar(_NoBar):
    def __init__(self, total, name):
        self.total, self.name, self.done, self.t0, self.post = total, name, 0, time.time(), ""

    def update(self, n):
        self.done += n
        el = time.time() - self.t0
        eta = el / self.done * (self.total - self.done)
        print(
            f"[{self.name}] chunk {self.done}/{self.total} {el:.0f}s elapsed, ETA {eta:.0f}s {self.post}",
            flush=True,
        )

    def set_postfix_str(self, s):
        self.post = s


def _progress(total: int, name: str, enabled: bool):
    if not enabled or jax.process_index() != 0:
        return _NoBar()
    try:
        from tqdm.auto import tqdm
    except ImportError:  # progress is optional
        return _PrintBar(total, name)
    return tqdm(total=total, desc=f"[{name}] chunks", unit="chunk")
