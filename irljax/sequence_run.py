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
profile's plain learner and pretraining length, as in the sweeps). The flattened run
axis (:func:`irljax.sequence_plan.run_index`) is chunked, sharded over the devices and
checkpointed per chunk; a killed run resumes from its chunks.

Three modules: :mod:`irljax.sequence_plan` (the spec, the plan, the run axis and each
run's inputs), this one (pretraining, the chunked runs, the session summary and the
driver :func:`run_sequence`) and :mod:`irljax.sequence_tables` (the per-change and
stream measures, the mean curves and the tidy outputs). The public names of all three
are importable from here.
"""

from __future__ import annotations

import dataclasses
import math
import pathlib
import time

import jax
import jax.numpy as jnp
import numpy as np

from irljax import methods as M
from irljax import plan as PL
from irljax.sequence import make_sequence
from irljax.sequence_plan import (
    KINDS,
    SeqPlan,
    SequenceSpec,
    _Recorded,
    plan_sequence,
    run_index,
    run_keys,
    sequence_params,
)
from irljax.sequence_tables import (
    REFERENCE,
    first_reach,
    mean_curves,
    sequence_frame,
    stream_frames,
    write_outputs,
)
from irljax.sharding import (
    HostKeys,
    _broadcast,
    _chunked,
    _progress,
    _take,
    host,
    sharded_vmap,
)
from irljax.store import (
    CheckpointError,
    _lock,
    add_session,
    check_or_write_manifest,
    exists,
    load_tree,
    manifest_for,
    require_chunk_size,
    save_tree,
)
from irljax.stream import PH_DEFAULTS, make_stream
from irljax.suites import Suite
from irljax.train import init_policy_shapes, make_adapt, make_env


def uses_pretraining(plan: SeqPlan) -> bool:
    """Whether some method of the plan starts from, or reuses, the policy pretrained on
    M_0 (:func:`irljax.methods.uses_pretrained`); a sequence or stream of Random or
    Scratch alone restarts from a fresh init on every change and needs none."""
    return any(M.uses_pretrained(v.values) for v in plan.variants)


def _pretrain(plan: SeqPlan, envs_ps, progress: bool):
    """One policy per (profile, sequence) on M_0, one program (resumed when saved). Where
    no method uses it (:func:`uses_pretraining`) nothing is trained or written: zero
    policies stand in (no run reads them) and the curves are NaN."""
    suite = plan.suite
    rows = len(suite.profiles) * suite.changes
    path = plan.out / "pretrain"
    if not uses_pretraining(plan):
        if progress:
            print(f"[{suite.name}] no method uses a pretrained policy: none trained", flush=True)
        theta = _broadcast(init_policy_shapes(plan.cfg), rows)
        return theta, np.full((rows, plan.pre_cfg.iterations), np.nan, np.float32)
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
    keys = HostKeys.of(PL.pretrain_keys(suite))
    first = jax.tree.map(lambda x: np.asarray(x)[:, 0], envs_ps)
    scratch = host(plan.scratch)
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
            _broadcast(dummy, len(sel)),
            _take(scratch, sel // suite.changes),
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
    keys = HostKeys.of(run_keys(plan.suite, idx["sequence"], idx["seed"]))
    envs_ps, theta, methods, streams = host((envs_ps, theta, plan.methods, plan.streams))
    fields_shape = _field_shapes(plan)

    def args_for(sel):
        args = (
            keys[sel],
            _take(envs_ps, idx["ps"][sel]),
            _take(theta, idx["ps"][sel]),
            _take(methods, idx["method"][sel]),
        )
        if streams is not None:
            args += (_take(streams, idx["trigger"][sel]),)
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
    with _lock(plan.out):  # a second writer stops before the manifest and any compile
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
        require_chunk_size(plan.out, manifest, plan.chunk_size)
        t0 = time.time()
        envs_host = jax.tree.map(np.asarray, envs_ps)
        theta, pre_returns = _pretrain(plan, envs_host, progress)
        rows = _pretrained_rows(plan)
        pre_bad = PL.pretrain_nonfinite(plan.suite, rows, pre_returns)
        PL.warn_pretrain_nonfinite(plan.suite, pre_bad, len(rows))
        gathered, computed, seconds = _run(plan, envs_host, theta, progress)
        wall = time.time() - t0
        summary = _summary(plan, gathered, pre_returns, computed, seconds, wall)
        summary["pretrain_nonfinite"] = pre_bad
        paths = write_outputs(plan, gathered, summary)
    if progress:
        print(
            f"[{plan.suite.name} {spec.kind}] {plan.index['method'].size} runs, wall "
            f"{wall:.1f}s ({seconds:.1f}s computing this session)",
            flush=True,
        )
    return SequenceRunResult(plan, gathered, summary, paths)


def _pretrained_rows(plan: SeqPlan) -> np.ndarray:
    """The (profile, sequence) rows pretrained on M_0: all of them, or none where no
    method uses a pretrained policy (:func:`uses_pretraining`)."""
    n = len(plan.suite.profiles) * plan.suite.changes if uses_pretraining(plan) else 0
    return np.arange(n)


def _summary(plan: SeqPlan, gathered, pre_returns, computed, seconds, wall) -> dict:
    cfg = plan.cfg
    horizon = cfg.horizon or make_env(cfg.env).horizon
    iters = int(np.prod(_field_shapes(plan)["avg_return"]))
    steps = computed * iters * cfg.batch_episodes * horizon
    dev = plan.mesh.devices.flat[0]
    summary = {
        "suite": plan.suite.name,
        "env": plan.suite.env,
        "kind": plan.spec.kind,
        "profiles": list(plan.suite.profiles),
        "methods": sorted({v.label for v in plan.variants}),
        "sequences": plan.suite.changes,
        "seeds": plan.suite.seeds,
        "n_changes": plan.spec.n_changes,
        "iterations_per_change": plan.period if plan.spec.kind == "stream" else cfg.iterations,
        "pretrain_iterations": plan.pre_cfg.iterations if uses_pretraining(plan) else 0,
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
        "pretrain_final_return_mean": (
            PL.pretrain_final_mean(pre_returns) if uses_pretraining(plan) else None
        ),
        "diverged_runs": int(
            (~gathered["finite"].reshape(len(gathered["finite"]), -1).all(1)).sum()
        ),
    }
    return add_session(summary, plan.out / "summary.json", wall, seconds, int(computed), 0.0)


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
    "uses_pretraining",
    "write_outputs",
]
