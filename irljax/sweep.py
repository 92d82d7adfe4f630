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

import irljax
from irljax import methods as M
from irljax import profiles as P
from irljax.suites import Suite
from irljax.train import TrainConfig, init_policy_shapes, make_adapt, make_env

FORMAT_VERSION = 2
RUN_AXIS = "runs"


class CheckpointError(RuntimeError):
    """A results folder that cannot be resumed: corrupt, or from another config/code version."""


# -- the plan: what a suite runs ------------------------------------------------
@dataclasses.dataclass(frozen=True)
class Variant:
    """One row of the method axis: a method under a profile (maybe at a grid lr)."""

    profile: str
    label: str  # the method column: ``proposed``, ``iw@lr=0.02``, ...
    values: dict


def train_config(suite: Suite, pretrain: bool = False, **config_overrides) -> TrainConfig:
    """The static config of a suite's adaptation (or pretraining) program. Pretraining
    runs as many iterations as the longest profile needs; shorter profiles stop updating
    at their own length (``MethodParams.active_iterations``)."""
    if pretrain:
        iterations = max(pretrain_lengths(suite).values())
    else:
        iterations = suite.iterations
    cfg = TrainConfig(
        env=suite.env,
        iterations=iterations,
        batch_episodes=suite.batch_episodes,
        learner=suite.learner,
    )
    if not pretrain and "target_eval_iterations" not in config_overrides:
        cfg = cfg.replace(target_eval_iterations=_target_eval_window(suite))
    return cfg.replace(**config_overrides) if config_overrides else cfg


def pretrain_lengths(suite: Suite) -> dict[str, int]:
    if suite.pretrain_iterations is not None:
        return {p: suite.pretrain_iterations for p in suite.profiles}
    return {
        p: P.pretrain_iterations(P.get_profile(p, suite.suite_kind), suite.name)
        for p in suite.profiles
    }


def variants(suite: Suite, method_overrides: dict | None = None) -> list[Variant]:
    """Profiles x methods (+ the lr grid) of a suite, in run order; validates numbers."""
    ov = method_overrides or {}
    out = []
    for pname in suite.profiles:
        prof = P.get_profile(pname, suite.suite_kind)
        names = suite.profile_methods(pname)
        for name in names:
            out.append(
                Variant(
                    pname, name, P.method_values(prof, suite.name, name, suite.suite_kind, **ov)
                )
            )
        for name in (m for m in suite.lr_methods if m in names):
            base = P.method_values(prof, suite.name, name, suite.suite_kind, **ov)
            for lr in suite.lr_grid:
                if not math.isclose(lr, base["lr"]):
                    out.append(Variant(pname, f"{name}@lr={lr:g}", {**base, "lr": lr}))
    for v in out:
        M.validate_values(v.values)
    return out


def _target_eval_window(suite: Suite) -> int:
    """Iterations in which some method may sample from a policy other than the target:
    the longest relaxation, and PRPG's reuse (psi decays geometrically: after 40
    iterations psi <= 0.8^40 < 1e-3)."""
    vs = variants(suite)
    relax = max(math.ceil(v.values["relaxed_episodes"] / suite.batch_episodes) for v in vs)
    reuse = 40 if any(v.values["reuse_prob"] > 0 for v in vs) else 0
    return int(min(suite.iterations, max(relax, reuse)))


def method_table(suite: Suite, method_overrides: dict[str, float] | None = None):
    """Stacked MethodParams of the variants [V] and of pretraining, one per profile [P].

    Pretraining follows the protocol (the profile's plain learner from scratch): only the
    base learner's numbers of user overrides carry over, never adaptation mechanisms."""
    ov = method_overrides or {}
    ms = [M.from_values(v.values) for v in variants(suite, ov)]
    learner_ov = {k: v for k, v in ov.items() if k in M.LEARNER_FIELDS}
    lengths = pretrain_lengths(suite)
    scratch = [
        M.from_values(
            P.method_values(
                P.get_profile(p, suite.suite_kind),
                suite.name,
                "scratch",
                suite.suite_kind,
                **learner_ov,
                active_iterations=float(lengths[p]),
            )
        )
        for p in suite.profiles
    ]
    return M.stack_methods(ms), M.stack_methods(scratch)


def env_with_overrides(params, overrides: dict):
    """Replace fields of (batched) env params by constants; clear error for unknown ones."""
    fields = {f.name for f in dataclasses.fields(params)}
    bad = sorted(set(overrides) - fields)
    if bad:
        raise ValueError(
            f"env override(s) {bad} are not fields of {type(params).__name__}; valid: "
            f"{', '.join(sorted(fields))}"
        )
    return params.replace(**{k: jnp.full_like(getattr(params, k), v) for k, v in overrides.items()})


def code_version() -> str:
    """irljax version + a hash of the sources that shape results: the library's
    training modules and the environments, parsed (comments and formatting do not
    count), excluding the report and the command line."""
    import ast

    h = hashlib.sha256()
    root = pathlib.Path(__file__).resolve().parent.parent
    for pkg in ("irljax", "envs"):
        for f in sorted((root / pkg).rglob("*")):
            rel = f.relative_to(root).as_posix()
            if "__pycache__" in f.parts or rel.startswith(_NOT_HASHED):
                continue
            if f.suffix == ".py":
                h.update(rel.encode())
                h.update(ast.dump(ast.parse(f.read_text())).encode())
            elif f.suffix == ".xml":
                h.update(rel.encode())
                h.update(f.read_bytes())
    return f"{irljax.__version__}+{h.hexdigest()[:12]}"


_NOT_HASHED = ("irljax/report", "irljax/cli.py", "irljax/__main__.py")


def auto_chunk_size(suite: Suite, n_devices: int, platform: str, n_runs: int | None = None) -> int:
    """Runs per chunk: everything at once on an accelerator for small problems, small
    chunks on CPU (progress granularity), always a multiple of n_devices; the runs are
    split into chunks of equal size so the last one is not mostly padding."""
    env = make_env(suite.env)
    per_run_bytes = (
        suite.batch_episodes * (env.horizon or 100) * (env.obs_size + env.action_size + 4) * 4 * 12
    )
    budget = (8 << 30) if platform != "cpu" else (1 << 30)
    cap = max(1, budget // max(per_run_bytes, 1))
    if platform == "cpu":
        cap = min(cap, 64)
    n_runs = suite.runs if n_runs is None else n_runs
    n_chunks = max(1, math.ceil(n_runs / cap))
    size = math.ceil(n_runs / n_chunks)
    return int(math.ceil(size / n_devices) * n_devices)


# -- keys and env params ------------------------------------------------------
def change_params(suite: Suite):
    """(prev, new) EnvParams, each batched [changes] (as the env samples them)."""
    env = make_env(suite.env)
    base = jax.random.fold_in(jax.random.key(suite.seed), 0)
    keys = jax.vmap(lambda c: jax.random.fold_in(base, c))(jnp.arange(suite.changes))
    return jax.vmap(env.sample_change)(keys)


def profile_change_params(suite: Suite, env_overrides: dict | None = None):
    """(prev, new) EnvParams batched [profiles * changes] (profile-major), each with its
    profile's env overrides (goal test, control cost), then ``env_overrides`` (the
    user's, for every profile)."""
    prev, new = change_params(suite)
    outs = ([], [])
    for pname in suite.profiles:
        ov = P.env_overrides(P.get_profile(pname, suite.suite_kind), suite.name)
        ov.update(env_overrides or {})
        outs[0].append(env_with_overrides(prev, ov))
        outs[1].append(env_with_overrides(new, ov))
    cat = lambda trees: jax.tree.map(lambda *xs: jnp.concatenate(xs), *trees)  # noqa: E731
    return cat(outs[0]), cat(outs[1])


def pretrain_keys(suite: Suite):
    """[changes]: the same pretraining key for a change under every profile."""
    base = jax.random.fold_in(jax.random.key(suite.seed), 1)
    return jax.vmap(lambda c: jax.random.fold_in(base, c))(jnp.arange(suite.changes))


def run_index(suite: Suite, variant_list: list[Variant] | None = None) -> dict[str, np.ndarray]:
    """Flattened run axis: variant-major, then change, then seed. Each [R]. ``profile``
    is the variant's profile index, ``pc`` the row of :func:`profile_change_params`."""
    vs = variant_list if variant_list is not None else variants(suite)
    vi, ci, si = np.meshgrid(
        np.arange(len(vs)), np.arange(suite.changes), np.arange(suite.seeds), indexing="ij"
    )
    vi, ci, si = vi.ravel(), ci.ravel(), si.ravel()
    prof = np.array([suite.profiles.index(v.profile) for v in vs], np.int64)[vi]
    return {
        "method": vi,
        "change": ci,
        "seed": si,
        "profile": prof,
        "pc": prof * suite.changes + ci,
    }


def adapt_keys(suite: Suite, change: np.ndarray, seed: np.ndarray):
    """Common random numbers: run (change, seed) has the same key for every variant."""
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


def save_tree(path: pathlib.Path, tree: dict) -> None:
    """Atomic save (orbax writes a temporary folder and renames it when complete) with a
    checksum of the data, verified by :func:`load_tree`. Called on every process:
    orbax's save is collective and writes from the primary."""
    tree = {**tree, CHECKSUM_KEY: tree_digest(tree)}
    _checkpointer().save(path.resolve(), tree)


def exists(path: pathlib.Path) -> bool:
    """``path.exists()`` as seen by process 0, the same answer on every process."""
    found = path.exists()
    if jax.process_count() > 1:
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
RESULT_FIELDS = ("avg_return", "behaviour_return", "behaviour", "finite", "grad_norm", "ess")


@dataclasses.dataclass
class SuiteResult:
    suite: Suite
    out: pathlib.Path
    avg_return: np.ndarray  # [R, J] the target policy's return (the score)
    behaviour: np.ndarray  # [R, J]
    finite: np.ndarray  # [R, J]
    index: dict[str, np.ndarray]
    summary: dict[str, Any]
    labels: list[tuple[str, str]]  # (profile, method) of each variant


@dataclasses.dataclass
class _Plan:
    suite: Suite
    out: pathlib.Path
    cfg: TrainConfig
    pre_cfg: TrainConfig
    variants: list[Variant]
    methods: Any  # stacked MethodParams [V]
    scratch: Any  # stacked MethodParams [P]
    index: dict[str, np.ndarray]
    chunk_size: int
    batch: int
    mesh: Any
    tag: str
    method_overrides: dict | None = None


def host_bytes_needed(suite: Suite) -> int:
    """Host memory a suite's results need: per run and iteration the recorded fields
    (4 bytes each) and the tidy table (about 100 bytes a row), plus the run index."""
    per_iteration = 4 * len(RESULT_FIELDS) + 100
    return suite.runs * (suite.iterations * per_iteration + 64)


def check_memory(suite: Suite, fraction: float = 0.8) -> None:
    """Refuse, before anything is allocated, a suite whose results cannot fit in memory."""
    try:
        total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        return
    need = host_bytes_needed(suite)
    if need > fraction * total:
        raise ValueError(
            f"{suite.name}: {suite.runs} runs x {suite.iterations} iterations need about "
            f"{need / 2**30:.1f} GiB of host memory for their results; this machine has "
            f"{total / 2**30:.1f} GiB. Use fewer --changes/--seeds/methods/profiles, or run "
            "changes separately with `irljax run SUITE --change I`."
        )


def plan_suite(
    suite, out, chunk_size, method_overrides, config_overrides, changes_subset, devices
) -> _Plan:
    """Everything that can fail on bad input, checked before anything is compiled."""
    out = pathlib.Path(out)
    config_overrides = config_overrides or {}
    check_memory(suite)
    cfg = train_config(suite, **config_overrides)
    pre_cfg = train_config(suite, pretrain=True, **config_overrides)
    vs = variants(suite, method_overrides)
    methods, scratch = method_table(suite, method_overrides)
    if chunk_size is not None and (
        isinstance(chunk_size, bool) or not isinstance(chunk_size, int) or chunk_size < 1
    ):
        raise ValueError(f"chunk size must be a positive integer, got {chunk_size!r}")
    index = run_index(suite, vs)
    if changes_subset is not None:
        if not changes_subset:
            raise ValueError("changes_subset is empty; give at least one change index")
        bad = [c for c in changes_subset if not 0 <= c < suite.changes]
        if bad:
            raise ValueError(f"change index {bad} out of range 0..{suite.changes - 1}")
        keep = np.isin(index["change"], changes_subset)
        index = {k: v[keep] for k, v in index.items()}
    mesh = make_mesh(devices)
    n_dev = mesh.devices.size
    existing = out / "manifest.json"
    if existing.exists() and chunk_size is None:
        try:
            chunk_size = int(json.loads(existing.read_text())["chunk_size"])
        except Exception:
            chunk_size = None
    if chunk_size is None:
        chunk_size = auto_chunk_size(
            suite, n_dev, mesh.devices.flat[0].platform, index["method"].size
        )
    # The compiled batch is the chunk padded to a multiple of the device count, so a
    # folder can be resumed on another number of devices.
    batch = int(math.ceil(chunk_size / n_dev) * n_dev)
    tag = "" if changes_subset is None else "_changes_" + "-".join(map(str, changes_subset))
    return _Plan(
        suite, out, cfg, pre_cfg, vs, methods, scratch, index, chunk_size, batch, mesh, tag
    )


def _chunked(fn, mesh, n: int, chunk: int, args_for, path_for=None, check=None, bar=None):
    """Run ``fn`` over ``n`` items in chunks of ``chunk`` (the last one padded), resuming
    chunks whose checkpoint exists. ``args_for(sel)`` builds the host arguments of the
    item indices ``sel``; outputs come back as host trees trimmed to the real items.
    Returns (list of per-chunk host outputs, items computed in this call, seconds)."""
    outs, computed, seconds = [], 0, 0.0
    for i, lo in enumerate(range(0, n, chunk)):
        hi = min(lo + chunk, n)
        path = path_for(i) if path_for else None
        if path is not None and exists(path):
            res = load_tree(path, f"chunk {i}")
            if check:
                check(i, res, hi - lo)
        else:
            sel = np.arange(lo, lo + chunk) % n
            t0 = time.time()
            res = to_host(fn(*put_sharded(args_for(sel), mesh)))
            seconds += time.time() - t0
            res = jax.tree.map(lambda x, k=hi - lo: np.asarray(x)[:k], res)
            computed += hi - lo
            if path is not None:
                save_tree(path, res)
            if bar is not None:
                bar.update(1)
        outs.append(res)
    return outs, computed, seconds


def _pretrain(plan: _Plan, prev, progress: bool):
    """Phase 1: one pretrained policy per (profile, change) that some run needs, one
    program. Returns policies and curves for every row of :func:`profile_change_params`
    (rows no run needs, e.g. other changes under ``--change``, stay zero)."""
    suite, c = plan.suite, plan.suite.changes
    rows = len(suite.profiles) * c
    needed = np.unique(plan.index["pc"])
    path = plan.out / f"pretrain{plan.tag}"
    if exists(path):
        pre = load_tree(path, "pretrained policies")
        want = jax.tree.map(lambda x: (rows,) + tuple(x.shape), init_policy_shapes(plan.cfg))
        got = jax.tree.map(lambda x: tuple(np.shape(x)), pre.get("params"))
        ret_shape = np.shape(pre.get("avg_return"))
        if got != want or ret_shape != (rows, plan.pre_cfg.iterations):
            raise CheckpointError(
                f"pretrained policies at {path} do not have the shapes this run needs "
                f"(policies {got} vs {want}; curves {ret_shape} vs "
                f"{(rows, plan.pre_cfg.iterations)}); the folder is damaged or from another "
                "run. Move it away (it is not deleted automatically) and run again."
            )
        return pre["params"], np.asarray(pre["avg_return"]), 0.0
    n = needed.size
    dummy = init_policy_shapes(plan.cfg)
    keys = pretrain_keys(suite)
    chunk = min(plan.batch, int(math.ceil(n / plan.mesh.devices.size) * plan.mesh.devices.size))
    if progress:
        print(
            f"[{suite.name}] pretraining {n} policies ({len(suite.profiles)} profiles, up to "
            f"{plan.pre_cfg.iterations} iterations) ...",
            flush=True,
        )

    def args_for(sel):
        r = needed[sel]
        return (
            keys[r % c],
            _take(prev, r),
            _broadcast(dummy, len(sel)),
            _take(plan.scratch, r // c),
        )

    fn = sharded_vmap(make_adapt(plan.pre_cfg), plan.mesh)
    bar = _progress(math.ceil(n / chunk), f"{suite.name} pretrain", progress)
    outs, _, seconds = _chunked(fn, plan.mesh, n, chunk, args_for, bar=bar)
    bar.close()
    part = jax.tree.map(lambda *xs: np.concatenate(xs), *[o[0] for o in outs])
    part_ret = np.concatenate([np.asarray(o[1].avg_return) for o in outs])

    def scatter(x):
        full = np.zeros((rows,) + x.shape[1:], x.dtype)
        full[needed] = x
        return full

    theta = jax.tree.map(scatter, part)
    returns = np.full((rows, part_ret.shape[1]), np.nan, part_ret.dtype)
    returns[needed] = part_ret
    save_tree(path, {"params": theta, "avg_return": returns})
    return theta, returns, seconds


def _adapt(plan: _Plan, new, theta_prev, progress: bool):
    """Phase 2: every run (variant x change x seed) in chunks, each chunk checkpointed."""
    idx = plan.index
    n_runs = idx["method"].size
    keys = adapt_keys(plan.suite, idx["change"], idx["seed"])
    iters = plan.cfg.iterations

    def args_for(sel):
        pc = idx["pc"][sel]
        return (
            keys[sel],
            _take(new, pc),
            _take(theta_prev, pc),
            _take(plan.methods, idx["method"][sel]),
        )

    def check(i, res, n):
        for k in RESULT_FIELDS:
            if k not in res or np.asarray(res[k]).shape != (n, iters):
                raise CheckpointError(
                    f"chunk {i} in {plan.out} has field {k!r} missing or of the wrong shape; "
                    "the folder is damaged or from another run"
                )

    def select(met):
        return {k: getattr(met, k) for k in RESULT_FIELDS}

    def fn_select(*args):
        _, met = fn(*args)
        return select(met)

    fn = sharded_vmap(make_adapt(plan.cfg), plan.mesh)
    chunk_dir = plan.out / f"chunks{plan.tag}"
    n_chunks = math.ceil(n_runs / plan.chunk_size)
    done = sum(exists(chunk_dir / f"chunk_{i:05d}") for i in range(n_chunks))
    bar = _progress(n_chunks, plan.suite.name, progress, initial=done)
    outs, computed, seconds = _chunked(
        fn_select,
        plan.mesh,
        n_runs,
        plan.chunk_size,
        args_for,
        path_for=lambda i: chunk_dir / f"chunk_{i:05d}",
        check=check,
        bar=bar,
    )
    bar.close()
    gathered = {k: np.concatenate([np.asarray(o[k]) for o in outs]) for k in RESULT_FIELDS}
    gathered["behaviour"] = gathered["behaviour"].astype(np.int8)
    return gathered, computed, seconds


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
    env_overrides: dict[str, float] | None = None,
) -> SuiteResult:
    """Run (or resume) one suite into ``out``: plan -> pretrain -> adapt -> summarise.

    Args:
      suite: what to run (profiles x methods x changes x seeds). out: its results folder.
      chunk_size: runs per compiled call (None = automatic; a resumed folder keeps its own).
      method_overrides: MethodParams numbers applied to every variant (e.g. {"lr": 0.02}).
      config_overrides: TrainConfig fields (e.g. {"horizon": 50}).
      changes_subset: only these change indices (keys as in the full sweep).
      env_overrides: EnvParams fields set for every profile (e.g. {"released_reward": 1}).
    """
    if env_overrides:
        env_with_overrides(make_env(suite.env).default_params(), env_overrides)  # names
    plan = plan_suite(
        suite, out, chunk_size, method_overrides, config_overrides, changes_subset, devices
    )
    manifest = check_or_write_manifest(
        plan.out, manifest_for(suite, plan.cfg, method_overrides, plan.chunk_size, env_overrides)
    )
    if int(manifest["chunk_size"]) != plan.chunk_size:
        raise CheckpointError(
            f"{plan.out} was written with chunk size {manifest['chunk_size']}, not "
            f"{plan.chunk_size}; resume with the same chunk size (or omit the option)"
        )
    t_start = time.time()
    with _lock(plan.out):
        prev, new = profile_change_params(suite, env_overrides)
        env = make_env(suite.env)
        env.validate(prev, batch_dims=1)  # clear errors before anything is compiled
        env.validate(new, batch_dims=1)
        theta_prev, pre_returns, pre_seconds = _pretrain(plan, prev, progress)
        gathered, computed, seconds = _adapt(plan, new, theta_prev, progress)
        summary = _summarise(
            plan, gathered, pre_returns, computed, seconds, pre_seconds, time.time() - t_start
        )
        if measure_latency:
            summary["seconds_per_iteration_single_run"] = measure_seconds_per_iteration(
                make_adapt(plan.cfg), new, theta_prev, plan
            )
        _write_outputs(plan, gathered, summary)
    if progress:
        print(
            f"[{suite.name}] {plan.index['method'].size} runs, wall {summary['wall_seconds']:.1f}s, "
            f"{summary['env_steps_per_second'] or 0:.3g} env-steps/s, "
            f"{summary['diverged_runs']} diverged",
            flush=True,
        )
    return SuiteResult(
        suite,
        plan.out,
        gathered["avg_return"],
        gathered["behaviour"],
        gathered["finite"],
        plan.index,
        summary,
        [(v.profile, v.label) for v in plan.variants],
    )


def _summarise(plan, gathered, pre_returns, computed, seconds, pre_seconds, wall) -> dict:
    cfg = plan.cfg
    horizon = cfg.horizon or make_env(cfg.env).horizon
    steps = computed * cfg.iterations * cfg.batch_episodes * horizon
    diverged = ~gathered["finite"].all(axis=1)
    final = pre_returns[np.unique(plan.index["pc"]), -10:]
    pre_ok = np.isfinite(final).all(axis=1)
    dev = plan.mesh.devices.flat[0]
    summary = {
        "suite": plan.suite.name,
        "profiles": list(plan.suite.profiles),
        "profile_lr": {
            p: float(
                P.method_values(
                    P.get_profile(p, plan.suite.suite_kind),
                    plan.suite.name,
                    "pretrained",
                    plan.suite.suite_kind,
                    **(plan.method_overrides or {}),
                )["lr"]
            )
            for p in plan.suite.profiles
        },
        "variants": len(plan.variants),
        "runs": int(plan.index["method"].size),
        "chunks": int(math.ceil(plan.index["method"].size / plan.chunk_size)),
        "chunk_size": plan.chunk_size,
        "devices": int(plan.mesh.devices.size),
        "platform": dev.platform,
        "device_kind": dev.device_kind,
        "wall_seconds": wall,
        "compute_seconds_this_session": seconds,
        "pretrain_seconds_this_session": pre_seconds,
        "runs_computed_this_session": int(computed),
        "env_steps_per_second": (steps / seconds) if seconds else None,
        "diverged_runs": int(diverged.sum()),
        "pretrain_nonfinite_policies": int((~pre_ok).sum()),
        "pretrain_final_return_mean": float(final[pre_ok].mean()) if pre_ok.any() else None,
        "pretrain_final_return_by_profile": {
            p: float(
                np.nanmean(pre_returns[i * plan.suite.changes : (i + 1) * plan.suite.changes, -10:])
            )
            for i, p in enumerate(plan.suite.profiles)
            if np.isfinite(
                pre_returns[i * plan.suite.changes : (i + 1) * plan.suite.changes, -10:]
            ).any()
        },
        "target_eval_iterations": cfg.target_eval_iterations,
    }
    path = plan.out / f"summary{plan.tag}.json"
    if path.exists():
        # Sessions add up: a resumed sweep reports the time of every session that computed.
        try:
            old = json.loads(path.read_text())
            summary["sessions"] = old.get("sessions", [])
        except json.JSONDecodeError:
            summary["sessions"] = []
    else:
        summary["sessions"] = []
    if computed or pre_seconds:
        summary["sessions"].append(
            {"wall_seconds": wall, "compute_seconds": seconds, "runs": int(computed)}
        )
    summary["wall_seconds_all_sessions"] = sum(x["wall_seconds"] for x in summary["sessions"])
    summary["compute_seconds_all_sessions"] = sum(x["compute_seconds"] for x in summary["sessions"])
    return summary


def _write_outputs(plan, gathered, summary) -> None:
    if jax.process_index() != 0:
        return
    path = plan.out / f"summary{plan.tag}.json"
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(summary, indent=2))
    os.replace(tmp, path)
    name = "runs.csv" if not plan.tag else f"runs{plan.tag}.csv"
    write_tidy(plan.out / name, plan, gathered)


class _lock:
    """An exclusive lock file: a second writer on the same folder stops at once."""

    def __init__(self, out: pathlib.Path):
        self.path = out / ".lock"
        self.fd = None

    def __enter__(self):
        import fcntl

        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.fd = open(self.path, "a")  # noqa: SIM115
        try:
            fcntl.flock(self.fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as e:
            self.fd.close()
            raise CheckpointError(
                f"{self.path.parent} is being written by another irljax process; wait for "
                "it to finish or choose another --out folder"
            ) from e
        return self

    def __exit__(self, *exc):
        import fcntl

        fcntl.flock(self.fd, fcntl.LOCK_UN)
        self.fd.close()


def measure_seconds_per_iteration(adapt, new, theta_prev, plan, repeats: int = 1):
    """Wall seconds per iteration of ONE run (variant 0, change 0) as a separate jitted call:
    the cost an experimenter pays per run without vmap (used for Table II and Fig. 6)."""
    one = jax.jit(adapt)
    key = adapt_keys(plan.suite, np.zeros(1, int), np.zeros(1, int))[0]
    args = (
        key,
        jax.tree.map(lambda x: x[0], new),
        jax.tree.map(lambda x: x[0], theta_prev),
        jax.tree.map(lambda x: x[0], plan.methods),
    )
    jax.block_until_ready(one(*args))  # compile
    t0 = time.time()
    for _ in range(repeats):
        jax.block_until_ready(one(*args))
    return (time.time() - t0) / repeats / plan.cfg.iterations


def tidy_frame(plan: _Plan, gathered):
    """One row per (profile, method, change, seed, iteration)."""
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


def write_tidy(path: pathlib.Path, plan: _Plan, gathered) -> None:
    """runs.csv (and runs.parquet where pyarrow is installed), written atomically."""
    df = tidy_frame(plan, gathered)
    tmp = path.with_suffix(".tmp")
    df.to_csv(tmp, index=False, float_format="%.5g")
    os.replace(tmp, path)
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        return
    pq = path.with_suffix(".parquet")
    tmp = pq.with_suffix(".parquet.tmp")
    df.to_parquet(tmp, index=False)
    os.replace(tmp, pq)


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
        self.base = 0

    def update(self, n):
        self.done += n
        el = time.time() - self.t0
        eta = el / max(self.done - self.base, 1) * (self.total - self.done)
        print(
            f"[{self.name}] chunk {self.done}/{self.total} {el:.0f}s elapsed, ETA {eta:.0f}s {self.post}",
            flush=True,
        )

    def set_postfix_str(self, s):
        self.post = s


def _progress(total: int, name: str, enabled: bool, initial: int = 0):
    """A progress bar over chunks; resumed chunks count as done from the start, so the
    rate and ETA come from chunks computed in this session only."""
    if not enabled or jax.process_index() != 0:
        return _NoBar()
    try:
        from tqdm.auto import tqdm
    except ImportError:  # progress is optional
        bar = _PrintBar(total, name)
        bar.done = bar.base = initial
        return bar
    return tqdm(total=total, initial=initial, desc=f"[{name}] chunks", unit="chunk")
