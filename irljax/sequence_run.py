"""Sequences and streams of changes at scale (issue 12): plan -> pretrain -> run -> summarise,
with the sweep's machinery (:mod:`irljax.plan`, :mod:`irljax.sharding`, :mod:`irljax.store`).

Two kinds, one folder layout:

* ``sequence``: M_0 -> M_1 -> ... -> M_n, every method adapting ``suite.iterations``
  iterations per change from its own previous policy (:func:`irljax.sequence.make_sequence`),
  the final policy re-evaluated on every M_i;
* ``stream``: one run of ``(n + 1) * period`` iterations over M_0 .. M_n, switching (or
  drifting) every ``period`` iterations, under each trigger mode
  (:func:`irljax.stream.make_stream`).

Both start from a policy pretrained from scratch on M_0 (per profile and sequence, the
profile's plain learner and pretraining length, as in the sweeps). The run axis is
variants (profiles x methods) [x triggers] x sequences x seeds, flattened, chunked,
sharded over the devices and checkpointed per chunk; a killed run resumes from its
chunks. The ``Suite`` carries the protocol: ``changes`` is the number of SEQUENCES,
``iterations`` the iterations per change (or per stream segment when ``period`` is
unset); no step-size grid.

Measures (host side, :func:`sequence_frame`): per run and change the average return over
the change's iterations, the first iteration's return, ``jumpstart`` (first return minus
the reference's), iterations until the return reaches a threshold (an absolute
``threshold``, else the reference's end-of-change return; censored at J), the end return
(mean of the last ``window`` iterations), the final policy's return and forgetting (end
minus final: Continual World, Wolczyk et al. 2021, eq. for F_i), and forward transfer
``(AUC_i - AUC_i^ref) / |AUC_i^ref|`` with AUC the change's average return. The
REFERENCE is the ``random`` method of the same profile, sequence, change and seed: a
fresh policy trained on M_i alone for the same J iterations with the same random
numbers, Continual World's single-task reference. Continual World normalises by
``1 - AUC^ref`` for success rates in [0, 1]; with navigation returns <= 0 the best
possible AUC is 0, so the same normaliser is ``0 - AUC^ref = |AUC^ref|``.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import pathlib
import time
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from irljax import plan as PL
from irljax import profiles as P
from irljax.methods import stack_methods
from irljax.sequence import make_sequence
from irljax.sharding import _chunked, _progress, _take, make_mesh, sharded_vmap
from irljax.store import (
    CheckpointError,
    _lock,
    check_or_write_manifest,
    exists,
    load_tree,
    manifest_for,
    save_tree,
)
from irljax.stream import (
    PH_DEFAULTS,
    TRIGGERS,
    detection_summary,
    make_stream,
    make_stream_params,
    stream_values,
)
from irljax.suites import Suite
from irljax.train import TrainConfig, init_policy_shapes, make_adapt, make_env

KINDS = ("sequence", "stream")
REFERENCE = "random"


@dataclasses.dataclass(frozen=True)
class SequenceSpec:
    """What runs on top of the suite's protocol.

    Attributes:
      kind: ``sequence`` or ``stream``.
      n_changes: changes per sequence (M_1..M_n after M_0).
      window: iterations averaged for the end-of-change return.
      threshold: absolute return for iterations-to-threshold (None = the reference's
        end-of-change return).
      period: stream only, iterations per segment (None = ``suite.iterations``).
      drift: stream only, drift linearly between consecutive environments.
      triggers: stream only, the trigger modes run side by side.
      ph: stream only, Page-Hinkley settings (:data:`irljax.stream.PH_DEFAULTS`).
      max_delay: stream only, alarms later than this after a change count as false
        (None = up to the next change).
    """

    kind: str = "sequence"
    n_changes: int = 50
    window: int = 10
    threshold: float | None = None
    period: int | None = None
    drift: bool = False
    triggers: tuple[str, ...] = TRIGGERS
    ph: tuple[tuple[str, float], ...] = ()
    max_delay: int | None = None

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f"unknown kind {self.kind!r}; valid: {', '.join(KINDS)}")
        for name in ("n_changes", "window"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"{name} must be a positive integer, got {v!r}")
        for name in ("period", "max_delay"):
            v = getattr(self, name)
            if v is not None and (isinstance(v, bool) or not isinstance(v, int) or v < 1):
                raise ValueError(f"{name} must be a positive integer or None, got {v!r}")
        if self.threshold is not None and not math.isfinite(float(self.threshold)):
            raise ValueError(f"threshold must be a finite number, got {self.threshold!r}")
        trig = tuple(self.triggers)
        if not trig:
            raise ValueError("give at least one trigger mode")
        bad = [t for t in trig if t not in TRIGGERS]
        if bad:
            raise ValueError(f"unknown trigger(s) {bad}; valid: {', '.join(TRIGGERS)}")
        if len(set(trig)) != len(trig):
            raise ValueError(f"trigger listed twice: {list(trig)}")
        object.__setattr__(self, "triggers", trig)
        ph = tuple(sorted((str(k), float(v)) for k, v in dict(self.ph).items()))
        for t in trig:
            stream_values(t, self.drift, **dict(ph))  # clear errors for bad numbers
        object.__setattr__(self, "ph", ph)


@dataclasses.dataclass(frozen=True)
class _Recorded:
    """What the manifest records as the run's config (a resumed folder must match)."""

    train: TrainConfig
    spec: SequenceSpec


@dataclasses.dataclass
class SeqPlan:
    suite: Suite
    spec: SequenceSpec
    out: pathlib.Path
    cfg: TrainConfig
    pre_cfg: TrainConfig
    variants: list
    methods: Any  # stacked MethodParams [V]
    scratch: Any  # [P]
    streams: Any  # stacked StreamParams [K] (stream) or None
    index: dict[str, np.ndarray]
    chunk_size: int
    mesh: Any
    method_overrides: dict
    env_overrides: dict

    @property
    def period(self) -> int:
        return self.spec.period or self.suite.iterations

    @property
    def n_envs(self) -> int:
        return self.spec.n_changes + 1  # M_0 (pretraining) .. M_n


def plan_sequence(
    suite: Suite,
    spec: SequenceSpec,
    out,
    chunk_size: int | None = None,
    method_overrides: dict | None = None,
    config_overrides: dict | None = None,
    env_overrides: dict | None = None,
    devices=None,
) -> SeqPlan:
    """Everything that can fail on bad input, checked before anything is compiled."""
    out = pathlib.Path(out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out} is a file, not a folder")
    if suite.lr_grid:
        suite = dataclasses.replace(suite, lr_grid=())
    method_overrides = dict(method_overrides or {})
    env_overrides = dict(env_overrides or {})
    config_overrides = dict(config_overrides or {})
    if env_overrides:
        PL.env_with_overrides(make_env(suite.env).default_params(), env_overrides)
    cfg = PL.train_config(suite, method_overrides=method_overrides, **config_overrides)
    if "target_eval_iterations" not in config_overrides and spec.kind == "stream":
        cfg = cfg.replace(target_eval_iterations=None)  # relaxation restarts anywhere
    pre_cfg = PL.train_config(suite, pretrain=True, **config_overrides)
    vs = PL.variants(suite, method_overrides)
    methods, scratch = PL.method_table(suite, method_overrides)
    if chunk_size is not None and (
        isinstance(chunk_size, bool) or not isinstance(chunk_size, int) or chunk_size < 1
    ):
        raise ValueError(f"chunk size must be a positive integer, got {chunk_size!r}")
    streams = None
    n_modes = 1
    if spec.kind == "stream":
        streams = stack_methods(
            [make_stream_params(t, spec.drift, **dict(spec.ph)) for t in spec.triggers]
        )
        n_modes = len(spec.triggers)
    index = run_index(suite, len(vs), vs, n_modes)
    _check_host_memory(suite, spec, index["method"].size)
    mesh = make_mesh(devices)
    n_dev = mesh.devices.size
    manifest = out / "manifest.json"
    if manifest.exists() and chunk_size is None:
        try:
            chunk_size = int(json.loads(manifest.read_text())["chunk_size"])
        except Exception:
            chunk_size = None
    if chunk_size is None:
        chunk_size = PL.auto_chunk_size(
            suite, n_dev, mesh.devices.flat[0].platform, index["method"].size
        )
    chunk_size = int(math.ceil(chunk_size / n_dev) * n_dev)
    return SeqPlan(
        suite,
        spec,
        out,
        cfg,
        pre_cfg,
        vs,
        methods,
        scratch,
        streams,
        index,
        chunk_size,
        mesh,
        method_overrides,
        env_overrides,
    )


def run_index(suite: Suite, n_variants: int, vs, n_modes: int = 1) -> dict[str, np.ndarray]:
    """Flattened run axis: variant-major, then trigger mode, sequence, seed. Each [R]."""
    vi, ti, ci, si = np.meshgrid(
        np.arange(n_variants),
        np.arange(n_modes),
        np.arange(suite.changes),
        np.arange(suite.seeds),
        indexing="ij",
    )
    vi, ti, ci, si = vi.ravel(), ti.ravel(), ci.ravel(), si.ravel()
    prof = np.array([suite.profiles.index(v.profile) for v in vs], np.int64)[vi]
    return {
        "method": vi,
        "trigger": ti,
        "sequence": ci,
        "seed": si,
        "profile": prof,
        "ps": prof * suite.changes + ci,
    }


def _check_host_memory(suite, spec, runs, fraction=0.8) -> None:
    try:
        total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        return
    iters = (spec.n_changes + 1 if spec.kind == "stream" else spec.n_changes) * (
        spec.period or suite.iterations
    )
    need = runs * iters * 4 * 8
    if need > fraction * total:
        raise ValueError(
            f"{runs} runs x {iters} iterations need about {need / 2**30:.1f} GiB of host "
            f"memory for their curves; this machine has {total / 2**30:.1f} GiB. Use fewer "
            "sequences, seeds, methods, profiles or changes."
        )


def sequence_params(suite: Suite, n_envs: int, env_overrides: dict | None = None):
    """EnvParams [profiles * sequences, n_envs] (profile-major): sequence c draws its
    environments from the suite seed (the same M_0..M_n under every profile), then each
    profile's env overrides and the user's are applied."""
    env = make_env(suite.env)
    base = jax.random.fold_in(jax.random.key(suite.seed), 3)
    keys = jax.vmap(lambda c: jax.random.fold_in(base, c))(jnp.arange(suite.changes))
    seqs = jax.vmap(lambda k: jax.vmap(env.sample_params)(jax.random.split(k, n_envs)))(keys)
    rows = []
    for pname in suite.profiles:
        ov = P.env_overrides(P.get_profile(pname, suite.suite_kind), suite.name)
        ov.update(env_overrides or {})
        rows.append(PL.env_with_overrides(seqs, ov) if ov else seqs)
    return jax.tree.map(lambda *xs: jnp.concatenate(xs), *rows)


def run_keys(suite: Suite, sequence: np.ndarray, seed: np.ndarray):
    """Common random numbers: (sequence, seed) has the same key for every variant and mode."""
    base = jax.random.fold_in(jax.random.key(suite.seed), 4)
    return jax.vmap(lambda c, s: jax.random.fold_in(jax.random.fold_in(base, c), s))(
        jnp.asarray(sequence), jnp.asarray(seed)
    )


def _pretrain(plan: SeqPlan, envs_ps, progress: bool):
    """One policy per (profile, sequence) on M_0, one program (resumed when saved)."""
    suite = plan.suite
    rows = len(suite.profiles) * suite.changes
    path = plan.out / "pretrain"
    if exists(path):
        pre = load_tree(path, "pretrained policies")
        want = jax.tree.map(lambda x: (rows,) + tuple(x.shape), init_policy_shapes(plan.cfg))
        got = jax.tree.map(lambda x: tuple(np.shape(x)), pre.get("params"))
        if got != want:
            raise CheckpointError(
                f"pretrained policies at {path} have shapes {got}, this run needs {want}; the "
                "folder is damaged or from another run. Move it away and run again."
            )
        return pre["params"], np.asarray(pre["avg_return"])
    dummy = init_policy_shapes(plan.cfg)
    keys = PL.pretrain_keys(suite)
    first = jax.tree.map(lambda x: np.asarray(x)[:, 0], envs_ps)
    n_dev = plan.mesh.devices.size
    chunk = int(math.ceil(min(plan.chunk_size, rows) / n_dev) * n_dev)
    if progress:
        print(
            f"[{suite.name}] pretraining {rows} policies on M_0 "
            f"({plan.pre_cfg.iterations} iterations) ...",
            flush=True,
        )
    fn = sharded_vmap(make_adapt(plan.pre_cfg), plan.mesh)

    def args_for(sel):
        return (
            keys[sel % suite.changes],
            _take(first, sel),
            jax.tree.map(lambda x: np.broadcast_to(np.asarray(x), (len(sel),) + x.shape), dummy),
            _take(plan.scratch, sel // suite.changes),
        )

    bar = _progress(math.ceil(rows / chunk), f"{suite.name} pretrain", progress)
    outs, _, _ = _chunked(fn, plan.mesh, rows, chunk, args_for, bar=bar)
    bar.close()
    theta = jax.tree.map(lambda *xs: np.concatenate(xs), *[o[0] for o in outs])
    returns = np.concatenate([np.asarray(o[1].avg_return) for o in outs])
    save_tree(path, {"params": theta, "avg_return": returns})
    return theta, returns


def _program(plan: SeqPlan):
    """The vmapped function of one run and the fields it records."""
    spec = plan.spec
    if spec.kind == "sequence":
        seq = make_sequence(plan.cfg, spec.window)

        def one(key, env_seq, initial, method):
            r = seq(key, _drop_first(env_seq), initial, method)  # M_0 was pretraining
            return {
                "avg_return": r.metrics.avg_return,
                "behaviour_return": r.metrics.behaviour_return,
                "finite": r.metrics.finite,
                "final_return": r.final_returns,
            }

        return one
    st = make_stream(plan.cfg, plan.period, plan.n_envs)

    def one_stream(key, env_seq, initial, method, sp):
        r = st(key, env_seq, initial, method, sp)
        return {
            "avg_return": r.metrics.avg_return,
            "behaviour_return": r.metrics.behaviour_return,
            "finite": r.metrics.finite,
            "behaviour": r.metrics.behaviour.astype(jnp.int8),
            "alarms": r.alarms,
            "resets": r.resets,
        }

    return one_stream


def _drop_first(env_seq):
    return jax.tree.map(lambda x: x[1:], env_seq)


def _run(plan: SeqPlan, envs_ps, theta, progress: bool):
    idx = plan.index
    n_runs = idx["method"].size
    keys = run_keys(plan.suite, idx["sequence"], idx["seed"])
    fields_shape = _field_shapes(plan)

    def args_for(sel):
        args = (
            keys[sel],
            _take(envs_ps, idx["ps"][sel]),
            _take(theta, idx["ps"][sel]),
            _take(plan.methods, idx["method"][sel]),
        )
        if plan.streams is not None:
            args += (_take(plan.streams, idx["trigger"][sel]),)
        return args

    def check(i, res, n):
        for k, shape in fields_shape.items():
            if k not in res or np.asarray(res[k]).shape != (n,) + shape:
                raise CheckpointError(
                    f"chunk {i} in {plan.out} has field {k!r} missing or of the wrong shape; "
                    "the folder is damaged or from another run"
                )

    fn = sharded_vmap(_program(plan), plan.mesh)
    chunk_dir = plan.out / "chunks"

    def chunk_path(i):
        return chunk_dir / f"chunk_{i:05d}"

    n_chunks = math.ceil(n_runs / plan.chunk_size)
    done = sum(exists(chunk_path(i)) for i in range(n_chunks))
    bar = _progress(n_chunks, f"{plan.suite.name} {plan.spec.kind}", progress, initial=done)
    outs, computed, seconds = _chunked(
        fn, plan.mesh, n_runs, plan.chunk_size, args_for, path_for=chunk_path, check=check, bar=bar
    )
    bar.close()
    gathered = {k: np.concatenate([np.asarray(o[k]) for o in outs]) for k in fields_shape}
    return gathered, computed, seconds


def _field_shapes(plan: SeqPlan) -> dict[str, tuple]:
    if plan.spec.kind == "sequence":
        n, J = plan.spec.n_changes, plan.suite.iterations
        return {
            "avg_return": (n, J),
            "behaviour_return": (n, J),
            "finite": (n, J),
            "final_return": (n,),
        }
    T = plan.n_envs * plan.period
    return {
        k: (T,)
        for k in ("avg_return", "behaviour_return", "finite", "behaviour", "alarms", "resets")
    }


@dataclasses.dataclass
class SequenceRunResult:
    plan: SeqPlan
    gathered: dict[str, np.ndarray]
    summary: dict
    paths: dict[str, pathlib.Path]


def run_sequence(
    suite: Suite,
    spec: SequenceSpec,
    out,
    chunk_size: int | None = None,
    method_overrides: dict | None = None,
    config_overrides: dict | None = None,
    env_overrides: dict | None = None,
    progress: bool = True,
    devices=None,
) -> SequenceRunResult:
    """Run (or resume) a sequence or stream suite into ``out``; writes the tidy tables
    (:func:`write_outputs`) and ``summary.json``."""
    plan = plan_sequence(
        suite, spec, out, chunk_size, method_overrides, config_overrides, env_overrides, devices
    )
    envs_ps = sequence_params(plan.suite, plan.n_envs, plan.env_overrides)
    env = make_env(plan.suite.env)
    env.validate(envs_ps, batch_dims=2)  # clear errors before anything is compiled
    manifest = check_or_write_manifest(
        plan.out,
        manifest_for(
            plan.suite,
            _Recorded(plan.cfg, plan.spec),
            plan.method_overrides,
            plan.chunk_size,
            plan.env_overrides,
        ),
    )
    if int(manifest["chunk_size"]) != plan.chunk_size:
        raise CheckpointError(
            f"{plan.out} was written with chunk size {manifest['chunk_size']}, not "
            f"{plan.chunk_size}; resume with the same chunk size (or omit the option)"
        )
    t0 = time.time()
    with _lock(plan.out):
        envs_host = jax.tree.map(np.asarray, envs_ps)
        theta, pre_returns = _pretrain(plan, envs_host, progress)
        gathered, computed, seconds = _run(plan, envs_host, theta, progress)
        wall = time.time() - t0
        summary = _summary(plan, gathered, pre_returns, computed, seconds, wall)
        paths = write_outputs(plan, gathered, summary)
    if progress:
        print(
            f"[{plan.suite.name} {spec.kind}] {plan.index['method'].size} runs, wall "
            f"{wall:.1f}s ({seconds:.1f}s computing this session)",
            flush=True,
        )
    return SequenceRunResult(plan, gathered, summary, paths)


def _summary(plan: SeqPlan, gathered, pre_returns, computed, seconds, wall) -> dict:
    cfg = plan.cfg
    horizon = cfg.horizon or make_env(cfg.env).horizon
    iters = int(np.prod(_field_shapes(plan)["avg_return"]))
    steps = computed * iters * cfg.batch_episodes * horizon
    dev = plan.mesh.devices.flat[0]
    path = plan.out / "summary.json"
    sessions = []
    if path.exists():
        try:
            sessions = json.loads(path.read_text()).get("sessions", [])
        except json.JSONDecodeError:
            sessions = []
    if computed:
        sessions.append({"wall_seconds": wall, "compute_seconds": seconds, "runs": int(computed)})
    return {
        "suite": plan.suite.name,
        "env": plan.suite.env,
        "kind": plan.spec.kind,
        "profiles": list(plan.suite.profiles),
        "methods": sorted({v.label for v in plan.variants}),
        "sequences": plan.suite.changes,
        "seeds": plan.suite.seeds,
        "n_changes": plan.spec.n_changes,
        "iterations_per_change": plan.period if plan.spec.kind == "stream" else cfg.iterations,
        "pretrain_iterations": plan.pre_cfg.iterations,
        "batch_episodes": cfg.batch_episodes,
        "horizon": horizon,
        "triggers": list(plan.spec.triggers) if plan.spec.kind == "stream" else None,
        "drift": plan.spec.drift,
        "ph": {**PH_DEFAULTS, **dict(plan.spec.ph)},
        "runs": int(plan.index["method"].size),
        "chunk_size": plan.chunk_size,
        "devices": int(plan.mesh.devices.size),
        "platform": dev.platform,
        "device_kind": dev.device_kind,
        "wall_seconds": wall,
        "compute_seconds_this_session": seconds,
        "runs_computed_this_session": int(computed),
        "env_steps_per_second": steps / seconds if seconds else None,
        "pretrain_final_return_mean": float(np.nanmean(pre_returns[:, -10:])),
        "diverged_runs": int(
            (~gathered["finite"].reshape(len(gathered["finite"]), -1).all(1)).sum()
        ),
        "sessions": sessions,
        "wall_seconds_all_sessions": sum(s["wall_seconds"] for s in sessions),
    }


# -- tidy tables --------------------------------------------------------------------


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
    df.to_csv(tmp, index=False, float_format="%.5g")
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
    "KINDS",
    "REFERENCE",
    "SequenceRunResult",
    "SequenceSpec",
    "first_reach",
    "mean_curves",
    "plan_sequence",
    "run_index",
    "run_sequence",
    "sequence_frame",
    "sequence_params",
    "stream_frames",
    "write_outputs",
]
