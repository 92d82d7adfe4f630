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
thread, and a group's programs are waited for just before that group runs, so later
groups keep compiling while earlier ones compute.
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


def default_workers(n_jobs: int) -> int:
    """One thread per program, at most the cores this process may use."""
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        cores = os.cpu_count() or 1
    return max(1, min(n_jobs, cores))


class Compiling:
    """Programs compiling in a thread pool; :meth:`wait` blocks until the named group's
    programs are ready and re-raises a compile error. ``workers=0``: nothing is
    submitted (the programs compile lazily at their first call, as plain jit does)."""

    def __init__(self, groups: Sequence[Sequence[Job]], workers: int | None, progress: bool):
        self.t0 = time.time()
        self.progress = progress
        flat = unique([j for g in groups for j in g])
        self.n = len(flat)
        self.workers = default_workers(self.n) if workers is None else int(workers)
        if self.workers < 0:
            raise ValueError(f"compile workers must be >= 0 (0 = compile lazily), not {workers}")
        self._pool = None
        self._futures: dict[tuple, cf.Future] = {}
        self._groups = [[signature(j) for j in g] for g in groups]
        self.seconds = 0.0
        if self.workers == 0 or self.n == 0:
            return
        if progress:
            print(
                f"[compile] {self.n} programs in {min(self.workers, self.n)} threads ...",
                flush=True,
            )
        self._pool = cf.ThreadPoolExecutor(self.workers, thread_name_prefix="irljax-compile")
        for j in flat:
            self._futures[signature(j)] = self._pool.submit(_compile, j)

    def wait(self, group: int) -> None:
        for s in self._groups[group]:
            fut = self._futures.get(s)
            if fut is not None:
                fut.result()
        if self._pool is not None and all(f.done() for f in self._futures.values()):
            self.close()

    def close(self) -> None:
        """Stop compiling: after the last group is ready, or when the sweep stopped early
        (an error, Ctrl-C), where programs not yet started are dropped and running ones
        are not waited for."""
        if self._pool is None:
            return
        finished = all(f.done() for f in self._futures.values())
        self._pool.shutdown(wait=False, cancel_futures=True)
        self._pool = None
        self.seconds = time.time() - self.t0
        if self.progress and finished:
            print(f"[compile] {self.n} programs ready after {self.seconds:.1f}s", flush=True)


def _compile(job: Job) -> Any:
    return job.fn.lower(*job.args).compile()
