"""Compile a sweep's programs side by side, ahead of their first call (issue 13).

A cold sweep compiles several programs (per fused group: pretraining, adaptation and the
single-run latency program), each one XLA compile of 5-20 s, and JAX compiles a jitted
function lazily, at its first call, so they compile one after another. XLA releases
Python's GIL while it compiles, so ``jit(f).lower(*args).compile()`` run in threads
compiles them concurrently; jit keeps the executable, and the sweep's own call with
arguments of the same shapes, dtypes and shardings then runs it without compiling again
(``tests/test_precompile.py`` counts XLA compiles to check that). Nothing changes in the
programs, so results are the same bits.

Only the compile moves: a program's tracing (Python, under the GIL) still runs in its
thread. Every program is ready before the first suite computes, so compiles overlap
each other but not the sweep's computing or its timings (``summary.json``'s wall and
compute seconds exclude this phase; ``compile_seconds_ahead`` records it). Compiling
ahead is an optimisation only: a program that fails to compile here is reported and
left to compile at its first call, which raises the error if it is real.

JAX settings made with a ``with`` block (``jax.default_device``, x64, matmul precision)
are per thread: a caller who wraps a sweep in one gets programs compiled for the global
settings here and again at the call (correct, only slower).
"""

from __future__ import annotations

import concurrent.futures as cf
import os
import time
from collections.abc import Callable, Sequence
from typing import Any, NamedTuple

import jax
import numpy as np


class Job(NamedTuple):
    """One program to compile: ``fn`` (a jitted function) at the arguments ``args``
    (device arrays or host arrays exactly as the sweep will call it with)."""

    name: str
    fn: Callable
    args: tuple


def signature(job: Job) -> tuple:
    """What jit keys its executables on, as far as a sweep varies it: the function and
    the arguments' structure, shapes, dtypes and shardings."""

    def leaf(x):
        sharding = getattr(x, "sharding", None)
        dtype = getattr(x, "dtype", type(x).__name__)
        return (tuple(np.shape(x)), str(dtype), None if sharding is None else repr(sharding))

    leaves, tree = jax.tree.flatten(job.args)
    return (id(job.fn), tree, tuple(leaf(x) for x in leaves))


def unique(jobs: Sequence[Job]) -> list[Job]:
    """``jobs`` without repeats (fused suites share their programs and shapes)."""
    seen, out = set(), []
    for j in jobs:
        s = signature(j)
        if s not in seen:
            seen.add(s)
            out.append(j)
    return out


def usable_cores() -> int:
    """The cores this process may use (its CPU affinity where the OS has one)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def default_workers(n_jobs: int) -> int:
    """One thread per program, at most the cores this process may use."""
    return max(1, min(n_jobs, usable_cores()))


THREAD_PREFIX = "irljax-compile"


def check_workers(workers: int | None) -> None:
    if workers is not None and workers < 0:
        raise ValueError(f"compile_workers must be >= 0 (0 = compile lazily), not {workers}")


class Compiling:
    """Programs compiling in a thread pool; :meth:`wait` blocks until all are ready.
    ``workers=0``: nothing is submitted (each program compiles lazily at its first call,
    as plain jit does). A compile error is printed and not raised (the program then
    compiles at its first call). ``progress``: print what happens (process 0 only)."""

    def __init__(self, jobs: Sequence[Job], workers: int | None, progress: bool):
        self.t0 = time.time()
        self.progress = progress and jax.process_index() == 0
        flat = unique(jobs)
        self.n = len(flat)
        check_workers(workers)
        self.workers = default_workers(self.n) if workers is None else int(workers)
        self._pool = None
        self._futures: dict[str, cf.Future] = {}
        self.seconds = 0.0
        self.failed: list[str] = []
        if self.workers == 0 or self.n == 0:
            return
        if self.progress:
            print(
                f"[compile] {self.n} programs in {min(self.workers, self.n)} threads ...",
                flush=True,
            )
        self._pool = cf.ThreadPoolExecutor(self.workers, thread_name_prefix=THREAD_PREFIX)
        for k, j in enumerate(flat):
            self._futures[f"{j.name}#{k}"] = self._pool.submit(_compile, j)

    def wait(self) -> float:
        """Block until every program is compiled (or failed); the seconds since the start."""
        for name, fut in self._futures.items():
            try:
                fut.result()
            except Exception as e:  # noqa: BLE001 - an optimisation: the call compiles again
                self.failed.append(name)
                if self.progress:
                    print(
                        f"[compile] {name.split('#')[0]} failed to compile ahead "
                        f"({type(e).__name__}: {e}); it compiles at its first call",
                        flush=True,
                    )
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None
            self.seconds = time.time() - self.t0
            if self.progress:
                print(f"[compile] {self.n} programs ready after {self.seconds:.1f}s", flush=True)
        return self.seconds

    def close(self) -> None:
        """After an error or Ctrl-C: drop the programs not yet started. Running compiles
        cannot be stopped; Python waits for them at exit (the message says so)."""
        if self._pool is None:
            return
        running = sum(not f.done() for f in self._futures.values())
        self._pool.shutdown(wait=False, cancel_futures=True)
        self._pool = None
        if running and self.progress:
            print(f"[compile] stopping: waiting for {running} running compile(s)", flush=True)


def _compile(job: Job) -> Any:
    return job.fn.lower(*job.args).compile()
