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

The pieces: :mod:`irljax.plan` (what runs), :mod:`irljax.sharding` (how it runs over
devices, in chunks), :mod:`irljax.store` (what is written, and checked when resumed);
this module strings them together as plan -> pretrain -> adapt -> summarise.
:func:`run_suites` runs several suites, sharing the compiled programs of those that can
(:mod:`irljax.fuse`: navigation Types I and III compile one pretraining and one
adaptation program between them), each suite writing the files it writes alone.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import dataclasses
import math
import os
import pathlib
import time
from collections.abc import Callable
from typing import Any, NamedTuple

import jax
import numpy as np

from irljax import profiles as P
from irljax.fuse import fuse_groups
from irljax.plan import (  # noqa: F401  (re-exported: the sweep's public names)
    RESULT_FIELDS,
    Plan,
    Variant,
    adapt_keys,
    auto_chunk_size,
    change_params,
    check_memory,
    env_with_overrides,
    host_bytes_needed,
    method_table,
    plan_suite,
    pretrain_chunk,
    pretrain_final_by_profile,
    pretrain_final_mean,
    pretrain_keys,
    pretrain_lengths,
    pretrain_nonfinite,
    pretrain_rows,
    profile_change_params,
    run_index,
    train_config,
    variants,
    warn_pretrain_nonfinite,
)
from irljax.precompile import Compiling, Job, check_workers
from irljax.sharding import (  # noqa: F401
    RUN_AXIS,
    HostKeys,
    _broadcast,
    _chunked,
    _progress,
    _take,
    host,
    make_mesh,
    put_sharded,
    sharded_vmap,
    to_host,
)
from irljax.store import (  # noqa: F401
    CHECKSUM_KEY,
    FORMAT_VERSION,
    CheckpointError,
    _diff_paths,
    _lock,
    add_session,
    check_or_write_manifest,
    code_version,
    exists,
    load_tree,
    manifest_for,
    require_chunk_size,
    save_tree,
    tidy_frame,
    tree_digest,
    write_json,
    write_tidy,
)
from irljax.suites import Suite
from irljax.train import init_policy_shapes, make_adapt, make_env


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


class Programs(NamedTuple):
    """The jitted functions a suite's runs go through, built by :func:`programs_for`.
    Suites that share one (:func:`run_suites`) compile each program once: jit caches
    the executable per function and argument shapes.

    env: the env the programs step; a suite's env params are embedded into it first
      (:meth:`envs.base.Environment.embed_params`; the suite's own env: unchanged).
    pretrain, adapt: ``jit(shard_map(vmap(make_adapt(...))))`` of the pretraining and
      the adaptation config. single: one adaptation run, jitted (the latency of
      Table II / Fig. 6).
    """

    env: str
    pretrain: Callable
    adapt: Callable
    single: Callable


def _named(fn, name: str):
    fn.__name__ = fn.__qualname__ = name  # what compile logs and jax.monitoring call it
    return fn


def programs_for(plan: Plan, env: str | None = None) -> Programs:
    """The programs of ``plan``'s configs, stepping ``env`` (default: the suite's)."""
    env = env or plan.cfg.env
    cfg, pre_cfg = plan.cfg.replace(env=env), plan.pre_cfg.replace(env=env)
    return Programs(
        env,
        sharded_vmap(_named(make_adapt(pre_cfg), "sweep_pretrain"), plan.mesh),
        sharded_vmap(_named(make_adapt(cfg), "sweep_adapt"), plan.mesh),
        jax.jit(_named(make_adapt(cfg), "single_run")),
    )


def _pretrain_args(plan: Plan, prev):
    """``args_for(sel)``: the pretraining program's host arguments for items ``sel`` of
    the rows some run uses (:func:`irljax.plan.pretrain_rows`)."""
    c = plan.suite.changes
    needed = pretrain_rows(plan)
    dummy = init_policy_shapes(plan.cfg)
    keys = HostKeys.of(pretrain_keys(plan.suite))
    prev, scratch = host(prev), host(plan.scratch)

    def args_for(sel):
        r = needed[sel]
        return (
            keys[r % c],
            _take(prev, r),
            _broadcast(dummy, len(sel)),
            _take(scratch, r // c),
        )

    return args_for


def _adapt_args(plan: Plan, new, theta_prev):
    """``args_for(sel)``: the adaptation program's host arguments for runs ``sel``
    (everything is on the host first: building a chunk's waits for no device)."""
    idx = plan.index
    keys = HostKeys.of(adapt_keys(plan.suite, idx["change"], idx["seed"]))
    new, theta_prev, methods = host((new, theta_prev, plan.methods))

    def args_for(sel):
        pc = idx["pc"][sel]
        return (
            keys[sel],
            _take(new, pc),
            _take(theta_prev, pc),
            _take(methods, idx["method"][sel]),
        )

    return args_for


def _pretrain_path(plan: Plan) -> pathlib.Path:
    return plan.out / f"pretrain{plan.tag}"


def _chunk_path(plan: Plan):
    chunk_dir = plan.out / f"chunks{plan.tag}"
    return lambda i: chunk_dir / f"chunk_{i:05d}"


def _chunks_on_disk(plan: Plan) -> tuple[int, int]:
    """(adaptation chunks of the sweep, how many of them are saved)."""
    chunk_path = _chunk_path(plan)
    n_chunks = math.ceil(plan.index["method"].size / plan.chunk_size)
    return n_chunks, sum(exists(chunk_path(i)) for i in range(n_chunks))


def _single_args(plan: Plan, new, theta_prev):
    """One run's arguments (variant 0, change 0): the latency program's call."""
    key = adapt_keys(plan.suite, np.zeros(1, int), np.zeros(1, int))[0]
    return (
        key,
        jax.tree.map(lambda x: x[0], new),
        jax.tree.map(lambda x: x[0], theta_prev),
        jax.tree.map(lambda x: x[0], plan.methods),
    )


def _compile_jobs(ready: _Ready, programs: Programs, measure_latency: bool) -> list[Job]:
    """The programs ``ready`` will call (none for a phase already on disk), at the
    arguments of their first call, for :class:`irljax.precompile.Compiling`."""
    plan = ready.plan
    if programs.env != ready.env:
        ready = ready.embedded(programs.env)
    rows = len(plan.suite.profiles) * plan.suite.changes
    theta = _broadcast(init_policy_shapes(plan.cfg), rows)  # stands in for pretraining's
    jobs = []
    n = pretrain_rows(plan).size
    if n and not exists(_pretrain_path(plan)):
        chunk = pretrain_chunk(plan)
        args = _pretrain_args(plan, ready.prev)(np.arange(chunk) % n)
        jobs.append(Job("sweep_pretrain", programs.pretrain, put_sharded(args, plan.mesh)))
    n_chunks, done = _chunks_on_disk(plan)
    if done < n_chunks:
        n_runs = plan.index["method"].size
        args = _adapt_args(plan, ready.new, theta)(np.arange(plan.chunk_size) % n_runs)
        jobs.append(Job("sweep_adapt", programs.adapt, put_sharded(args, plan.mesh)))
    if measure_latency:
        jobs.append(Job("single_run", programs.single, _single_args(plan, ready.new, theta)))
    return jobs


def _pretrain(plan: Plan, prev, progress: bool, fn=None, timings=None):
    """Phase 1: one pretrained policy per (profile, change) that some run uses, one
    program (``fn``: :attr:`Programs.pretrain`). Returns policies and curves for every
    row of :func:`profile_change_params` (rows no run uses stay zero, their curves NaN:
    other changes under ``--change``, or every row of a sweep of Random or Scratch
    alone, which then pretrains nothing)."""
    suite, c = plan.suite, plan.suite.changes
    rows = len(suite.profiles) * c
    needed = pretrain_rows(plan)
    path = _pretrain_path(plan)
    if needed.size == 0:
        if progress:
            print(f"[{suite.name}] no method uses a pretrained policy: none trained", flush=True)
        theta = _broadcast(init_policy_shapes(plan.cfg), rows)
        return theta, np.full((rows, plan.pre_cfg.iterations), np.nan, np.float32), 0.0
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
    args_for = _pretrain_args(plan, prev)
    chunk = pretrain_chunk(plan)
    if progress:
        print(
            f"[{suite.name}] pretraining {n} policies ({len(suite.profiles)} profiles, up to "
            f"{plan.pre_cfg.iterations} iterations) ...",
            flush=True,
        )

    if fn is None:
        fn = sharded_vmap(make_adapt(plan.pre_cfg), plan.mesh)
    bar = _progress(math.ceil(n / chunk), f"{suite.name} pretrain", progress)
    outs, _, seconds = _chunked(fn, plan.mesh, n, chunk, args_for, bar=bar, timings=timings)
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
    t_write = time.time()
    save_tree(path, {"params": theta, "avg_return": returns})
    if timings is not None:
        timings["write"] = timings.get("write", 0.0) + time.time() - t_write
    return theta, returns, seconds


def _adapt(plan: Plan, new, theta_prev, progress: bool, fn=None, timings=None):
    """Phase 2: every run (variant x change x seed) in chunks, each chunk checkpointed
    (``fn``: :attr:`Programs.adapt`)."""
    n_runs = plan.index["method"].size
    iters = plan.cfg.iterations
    args_for = _adapt_args(plan, new, theta_prev)

    def check(i, res, n):
        for k in RESULT_FIELDS:
            if k not in res or np.asarray(res[k]).shape != (n, iters):
                raise CheckpointError(
                    f"chunk {i} in {plan.out} has field {k!r} missing or of the wrong shape; "
                    "the folder is damaged or from another run"
                )

    if fn is None:
        fn = sharded_vmap(make_adapt(plan.cfg), plan.mesh)

    def fn_select(*args):  # keep the recorded metrics; final policies stay on device
        _, met = fn(*args)
        return {k: getattr(met, k) for k in RESULT_FIELDS}

    chunk_path = _chunk_path(plan)
    n_chunks, done = _chunks_on_disk(plan)
    bar = _progress(n_chunks, plan.suite.name, progress, initial=done)
    outs, computed, seconds = _chunked(
        fn_select,
        plan.mesh,
        n_runs,
        plan.chunk_size,
        args_for,
        path_for=chunk_path,
        check=check,
        bar=bar,
        timings=timings,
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
    compile_workers: int | None = None,
    timings: dict[str, float] | None = None,
) -> SuiteResult:
    """Run (or resume) one suite into ``out``: plan -> pretrain -> adapt -> summarise
    (:func:`run_suites` of this one suite: its own programs, no ``[fuse]`` line).

    Args:
      suite: what to run (profiles x methods x changes x seeds). out: its results folder.
      chunk_size: runs per compiled call (None = automatic; a resumed folder keeps its own).
      method_overrides: MethodParams numbers applied to every variant (e.g. {"lr": 0.02}).
      config_overrides: TrainConfig fields (e.g. {"horizon": 50}).
      changes_subset: only these change indices (keys as in the full sweep).
      env_overrides: EnvParams fields set for every profile (e.g. {"released_reward": 1}).
      compile_workers, timings: as in :func:`run_suites`.
    """
    return run_suites(
        [suite],
        [out],
        chunk_size=chunk_size,
        method_overrides=method_overrides,
        config_overrides=config_overrides,
        changes_subset=changes_subset,
        progress=progress,
        measure_latency=measure_latency,
        devices=devices,
        env_overrides=env_overrides,
        compile_workers=compile_workers,
        timings=timings,
    )[0]


def run_suites(
    suites: list[Suite],
    outs: list[str | os.PathLike],
    fuse: bool = True,
    chunk_size: int | None = None,
    method_overrides: dict[str, float] | None = None,
    config_overrides: dict[str, Any] | None = None,
    changes_subset: list[int] | None = None,
    progress: bool = True,
    measure_latency: bool = True,
    devices=None,
    env_overrides: dict[str, float] | None = None,
    compile_workers: int | None = None,
    timings: dict[str, float] | None = None,
) -> list[SuiteResult]:
    """Run (or resume) several suites, ``suites[i]`` into ``outs[i]`` (the options as in
    :func:`run_suite`, for every suite). Suites whose programs agree in everything static
    (:func:`irljax.fuse.fuse_groups`: e.g. navigation Types I and III) run through one
    pretraining and one adaptation program, compiled once; the others (or all, with
    ``fuse=False``) run their own, with a log line saying why. Every suite is planned
    and checked (manifest, chunk size, env params) before anything compiles, and each
    writes the same files as :func:`run_suite` would. Results in the order given.

    ``compile_workers``: threads that compile the programs side by side before their
    first call (:mod:`irljax.precompile`; None = one per program up to the cores, 0 =
    lazily at the first call, one after another).

    ``timings`` (a dict), if given, gets the wall seconds of the sweep's phases:
    ``prepare`` (planning, manifests, env params), ``compile_ahead`` (building the
    programs and compiling them ahead) and per suite ``suite NAME`` (pretraining,
    adaptation, summary: what its ``wall_seconds`` counts, and the latency), ``write
    NAME`` (handing its summary.json, runs.csv and runs.parquet to the writer thread),
    ``background write NAME`` (writing them, beside the next suite: :class:`_Writer`) and
    ``write wait`` (the seconds the sweep waited for the writer). Suites run the largest
    group first (:func:`execution_order`); results come in the order given."""
    timings = {} if timings is None else timings
    t0 = time.time()
    if len(suites) != len(outs):
        raise ValueError(f"{len(suites)} suites but {len(outs)} output folders")
    check_workers(compile_workers)  # before any folder is written
    folders = [pathlib.Path(o).resolve() for o in outs]
    if len(set(folders)) != len(folders):
        raise ValueError(f"two suites write into one folder: {[str(o) for o in outs]}")
    with contextlib.ExitStack() as held:
        # every folder locked before its manifest is checked or written and before
        # anything compiles: a second writer stops at once, not after the compiles
        for o in folders:
            held.enter_context(_lock(o))
        ready = [
            _prepare(
                s,
                o,
                chunk_size,
                method_overrides,
                config_overrides,
                changes_subset,
                devices,
                env_overrides,
            )
            for s, o in zip(suites, outs, strict=True)
        ]
        groups = fuse_groups([r.plan for r in ready], fuse)
        for g in groups:
            for i in g.members:
                ready[i] = ready[i].embedded(g.env)  # env errors here, before any compile
        for g in groups:
            if g.message and jax.process_index() == 0:
                print(g.message, flush=True)
        t1 = time.time()
        timings["prepare"] = t1 - t0
        results: list[SuiteResult | None] = [None] * len(ready)
        programs = [programs_for(ready[g.members[0]].plan, g.env) for g in groups]
        jobs = []
        if compile_workers != 0:
            for g, p in zip(groups, programs, strict=True):
                jobs += [j for i in g.members for j in _compile_jobs(ready[i], p, measure_latency)]
        # closed (its pool shut down) before the folders are unlocked
        compiling = held.enter_context(
            contextlib.closing(Compiling(jobs, compile_workers, progress))
        )
        del jobs  # the first chunks' device arguments
        compile_seconds = compiling.wait()
        timings["compile_ahead"] = time.time() - t1
        # closed (its pending writes finished) before the folders are unlocked, also
        # after an error: what was computed is written
        writer = held.enter_context(contextlib.closing(_Writer(timings)))
        for k in execution_order(groups, ready):
            for i in groups[k].members:
                results[i] = _execute(
                    ready[i],
                    programs[k],
                    progress,
                    measure_latency,
                    compile_seconds,
                    timings,
                    writer,
                )
        writer.drain()
    return results


def execution_order(groups, ready) -> list[int]:
    """The groups' indices, the most runs x iterations first, so that the largest
    suite's files are written in the background while the smaller ones compute (the
    last suite's write is the only one the sweep waits for). Results keep the order
    given; each program draws its own keys, so the order changes no number."""

    def work(k):
        return sum(
            ready[i].plan.index["method"].size * ready[i].plan.cfg.iterations
            for i in groups[k].members
        )

    return sorted(range(len(groups)), key=lambda k: (-work(k), k))


class _Writer:
    """A suite's ``summary.json`` and run tables, written by one background thread while
    the next suite computes (issue 13: on a GPU the host is otherwise idle then).
    :meth:`drain` waits for every pending write and raises the first error; the
    sweep drains before it returns, before a single-run latency measurement (which a
    write beside it would slow) and, through :meth:`close`, after an error. Timings:
    ``background write NAME`` (the writer's seconds, overlapped, so not part of
    ``timing.json``'s sum) and ``write wait`` (the seconds the sweep waited for it)."""

    def __init__(self, timings: dict[str, float]):
        self.timings = timings
        self._pool = cf.ThreadPoolExecutor(1, thread_name_prefix="irljax-write")
        self._pending: list[tuple[str, cf.Future]] = []

    def submit(self, name: str, fn: Callable, *args) -> None:
        def job():
            t = time.time()
            fn(*args)
            return time.time() - t

        self._pending.append((name, self._pool.submit(job)))

    def drain(self) -> None:
        t = time.time()
        pending, self._pending = self._pending, []
        error = None
        for name, fut in pending:
            try:
                key = f"background write {name}"
                self.timings[key] = self.timings.get(key, 0.0) + fut.result()
            except BaseException as e:  # noqa: BLE001 - the first error is raised below
                error = error or e
        self.timings["write wait"] = self.timings.get("write wait", 0.0) + time.time() - t
        if error is not None:
            raise error

    def close(self) -> None:
        try:
            self.drain()
        finally:
            self._pool.shutdown(wait=True)


@dataclasses.dataclass
class _Ready:
    """A planned suite whose folder and env params were checked: what :func:`_execute`
    runs. ``prev``/``new``: env params [profiles * changes] as the programs' env takes them."""

    plan: Plan
    prev: Any
    new: Any
    env: str

    def embedded(self, env: str) -> _Ready:
        """The same with its env params embedded into ``env``'s (checked there)."""
        if env == self.env:
            return self
        target, source = make_env(env), make_env(self.env)
        horizon = self.plan.cfg.horizon or source.horizon
        prev, new = (target.embed_params(x, source, horizon) for x in (self.prev, self.new))
        target.validate(prev, batch_dims=1)
        target.validate(new, batch_dims=1)
        return _Ready(self.plan, prev, new, env)


def _prepare(
    suite,
    out,
    chunk_size,
    method_overrides,
    config_overrides,
    changes_subset,
    devices,
    env_overrides,
) -> _Ready:
    """Plan, check or write the manifest, build and validate the env params: everything
    that can fail on bad input, before anything compiles."""
    if env_overrides:
        env_with_overrides(make_env(suite.env).default_params(), env_overrides)  # names
    plan = plan_suite(
        suite, out, chunk_size, method_overrides, config_overrides, changes_subset, devices
    )
    manifest = check_or_write_manifest(
        plan.out, manifest_for(suite, plan.cfg, method_overrides, plan.chunk_size, env_overrides)
    )
    require_chunk_size(plan.out, manifest, plan.chunk_size)
    prev, new = profile_change_params(suite, env_overrides)
    env = make_env(suite.env)
    env.validate(prev, batch_dims=1)  # clear errors before anything is compiled
    env.validate(new, batch_dims=1)
    return _Ready(plan, prev, new, suite.env)


def _execute(
    ready: _Ready,
    programs: Programs,
    progress: bool,
    measure_latency: bool,
    compile_seconds: float = 0.0,
    timings: dict[str, float] | None = None,
    writer: _Writer | None = None,
):
    """Pretrain, adapt, summarise and write one planned suite through ``programs``
    (``compile_seconds``: the sweep's programs compiled ahead, :mod:`irljax.precompile`;
    not part of this suite's wall; ``timings``: as in :func:`run_suites`; ``writer``:
    write the files in its background thread instead of here)."""
    plan = ready.plan
    if programs.env != ready.env:
        ready = ready.embedded(programs.env)
    t_start = time.time()
    host_s = {"pretrain": {}, "adapt": {}}  # where the host's time goes (issue 13's profile)
    with _lock(plan.out):
        theta_prev, pre_returns, pre_seconds = _pretrain(
            plan, ready.prev, progress, programs.pretrain, host_s["pretrain"]
        )
        used = pretrain_rows(plan)
        pre_bad = pretrain_nonfinite(plan.suite, used, pre_returns)
        warn_pretrain_nonfinite(plan.suite, pre_bad, len(used))
        t_pre = time.time()
        gathered, computed, seconds = _adapt(
            plan, ready.new, theta_prev, progress, programs.adapt, host_s["adapt"]
        )
        t_adapt = time.time()
        summary = _summarise(
            plan,
            gathered,
            pre_returns,
            pre_bad,
            computed,
            seconds,
            pre_seconds,
            time.time() - t_start,
        )
        summary["compile_seconds_ahead"] = compile_seconds  # the sweep's, every suite
        host_s["pretrain"]["phase"] = t_pre - t_start
        host_s["adapt"]["phase"] = t_adapt - t_pre
        summary["host_seconds"] = {
            ph: {k: round(v, 4) for k, v in d.items()} for ph, d in host_s.items()
        }
        if measure_latency:
            if writer is not None:
                writer.drain()  # a write beside the measurement would slow it
            summary["seconds_per_iteration_single_run"] = measure_seconds_per_iteration(
                programs.single, ready.new, theta_prev, plan
            )
        t_write = time.time()
        name = plan.suite.name + plan.tag
        if writer is None:
            _write_outputs(plan, gathered, summary)
        else:
            writer.submit(name, _write_outputs, plan, gathered, summary)
        if timings is not None:
            for k, s in (
                (f"suite {name}", t_write - t_start),
                (f"write {name}", time.time() - t_write),
            ):
                timings[k] = timings.get(k, 0.0) + s
    if progress:
        print(
            f"[{plan.suite.name}] {plan.index['method'].size} runs, wall "
            f"{summary['wall_seconds']:.1f}s, "
            f"{summary['env_steps_per_second'] or 0:.3g} env-steps/s, "
            f"{summary['diverged_runs']} diverged",
            flush=True,
        )
    return SuiteResult(
        plan.suite,
        plan.out,
        gathered["avg_return"],
        gathered["behaviour"],
        gathered["finite"],
        plan.index,
        summary,
        [(v.profile, v.label) for v in plan.variants],
    )


def profile_lr(plan) -> dict[str, float]:
    """Each profile's step size as this plan runs it (a method override included):
    ``summary.json``'s ``profile_lr``."""
    return {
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
    }


def _summarise(plan, gathered, pre_returns, pre_bad, computed, seconds, pre_seconds, wall) -> dict:
    """``summary.json`` of one suite (``pre_bad``: :func:`pretrain_nonfinite`'s list)."""
    cfg = plan.cfg
    horizon = cfg.horizon or make_env(cfg.env).horizon
    steps = computed * cfg.iterations * cfg.batch_episodes * horizon
    diverged = ~gathered["finite"].all(axis=1)
    used = pretrain_rows(plan)  # the policies some run uses
    dev = plan.mesh.devices.flat[0]
    summary = {
        "suite": plan.suite.name,
        "profiles": list(plan.suite.profiles),
        "profile_lr": profile_lr(plan),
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
        "pretrain_nonfinite_policies": len(pre_bad),
        "pretrain_nonfinite": pre_bad,
        "pretrain_final_return_mean": pretrain_final_mean(pre_returns[used]),
        "pretrain_final_return_by_profile": pretrain_final_by_profile(
            plan.suite.profiles, plan.suite.changes, pre_returns, used
        ),
        "target_eval_iterations": cfg.target_eval_iterations,
        "pretrain_iterations": {  # of the profiles some run pretrained for
            p: n
            for i, (p, n) in enumerate(pretrain_lengths(plan.suite).items())
            if np.any(used // plan.suite.changes == i)
        },
    }
    return add_session(
        summary, plan.out / f"summary{plan.tag}.json", wall, seconds, int(computed), pre_seconds
    )


def _write_outputs(plan, gathered, summary) -> None:
    if jax.process_index() != 0:
        return
    write_json(plan.out / f"summary{plan.tag}.json", summary)
    write_tidy(plan.out / ("runs.csv" if not plan.tag else f"runs{plan.tag}.csv"), plan, gathered)


def measure_seconds_per_iteration(adapt, new, theta_prev, plan, repeats: int = 1):
    """Wall seconds per iteration of ONE run (variant 0, change 0) as a separate jitted call:
    the cost an experimenter pays per run without vmap (used for Table II and Fig. 6).
    ``adapt``: :func:`~irljax.train.make_adapt`'s function, or one jitted already
    (:attr:`Programs.single`, compiled once for suites that share it)."""
    one = adapt if hasattr(adapt, "lower") else jax.jit(adapt)
    args = _single_args(plan, new, theta_prev)
    jax.block_until_ready(one(*args))  # compile
    t0 = time.time()
    for _ in range(repeats):
        jax.block_until_ready(one(*args))
    return (time.time() - t0) / repeats / plan.cfg.iterations
