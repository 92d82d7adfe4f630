"""The report's figures drawn in other processes, beside its tables (issue 13).

A paper-scale report spends seconds per figure in matplotlib (layout and PNG encoding,
all under one GIL), and as long again on its tables. :class:`Drawers` starts worker
processes EARLY (``irljax bench`` starts them before its suites, so their imports are
done by the time the report needs them); each waits on its stdin for the path of a
pickled list of figure jobs, draws them with :func:`irljax.report.figures.plot_figure`
(the same function, the same PNG bytes as drawing in the caller), and answers with the
path of a pickled {name: drawn}. The workers are ``python -m irljax.figure_workers``
subprocesses, not ``multiprocessing`` ones: a spawned ``multiprocessing`` child
re-imports the caller's main module, which runs an unguarded user script again.

Drawing elsewhere is an optimisation only: a worker that is gone, answers nothing or
fails has its figures drawn in the caller, where a real error is raised. A worker never
starts a JAX backend (``JAX_PLATFORMS=cpu`` in its environment, and nothing it runs
computes with JAX). The module lives outside :mod:`irljax.report` so that starting the
workers does not import the report package (pandas, the statistics: 1.5 s), which
``irljax bench`` imports in a thread while its suites compute.
"""

from __future__ import annotations

import os
import pathlib
import pickle
import subprocess
import sys
import tempfile
import threading
from collections.abc import Sequence

#: a figure job: (name, PNG path, the positional arguments of plot_figure)
Job = tuple[str, pathlib.Path, tuple]

ENV_VAR = "IRLJAX_FIGURE_PROCESSES"


def default_processes(n_figures: int = 4) -> int:
    """Worker processes for a report: ``IRLJAX_FIGURE_PROCESSES`` if set (0 = draw in
    the caller), else one per figure up to the cores this process may use less one
    (the caller builds the tables meanwhile), at most ``n_figures``."""
    env = os.environ.get(ENV_VAR)
    if env is not None:
        try:
            n = int(env)
        except ValueError:
            raise ValueError(f"{ENV_VAR} must be an integer >= 0, not {env!r}") from None
        if n < 0:
            raise ValueError(f"{ENV_VAR} must be an integer >= 0, not {env!r}")
        return n
    from irljax.precompile import usable_cores

    return max(1, min(n_figures, usable_cores() - 1))


def draw_here(jobs: Sequence[Job]) -> dict[str, bool]:
    """Draw ``jobs`` in this process: {name: drawn (False: no data, nothing written)}."""
    from irljax.report.figures import plot_figure

    return {name: bool(plot_figure(*args)) for name, _, args in jobs}


def _answer(proc: subprocess.Popen, timeout: float) -> str | None:
    """The worker's next line, or None when it says nothing within ``timeout`` seconds
    (where the platform can wait on a pipe; elsewhere it waits as long as it takes)."""
    import selectors

    try:
        sel = selectors.DefaultSelector()
        sel.register(proc.stdout, selectors.EVENT_READ)
    except (ValueError, OSError):  # no select on pipes here
        return proc.stdout.readline()
    with sel:
        if not sel.select(timeout):
            return None
    return proc.stdout.readline()


class Drawing:
    """Figure jobs handed to workers; :meth:`result` waits for them (a worker silent for
    ``timeout`` seconds is stopped and its figures drawn in the caller)."""

    def __init__(
        self,
        parts: list[tuple[subprocess.Popen | None, pathlib.Path, list[Job]]],
        timeout: float = 300.0,
    ):
        self._parts = parts
        self.timeout = timeout
        self.fallbacks = 0  # batches drawn in the caller because their worker failed

    def result(self) -> dict[str, bool]:
        done: dict[str, bool] = {}
        for proc, path, jobs in self._parts:
            got = None
            if proc is not None:
                try:
                    line = _answer(proc, self.timeout)
                    if line is None:  # stuck: stopped, so it cannot write late
                        proc.kill()
                        proc.wait()
                    elif line.strip() == str(path):
                        with open(f"{path}.out", "rb") as f:
                            got = pickle.load(f)
                except (OSError, EOFError, pickle.UnpicklingError, ValueError):
                    got = None
            if got is None or set(got) != {name for name, _, _ in jobs}:
                got = draw_here(jobs)  # the worker failed: here, where errors are raised
                self.fallbacks += 1
            done.update(got)
        return done


class Drawers:
    """``n`` worker processes, started now, waiting for figure jobs (:meth:`submit`);
    :meth:`close` (or the ``with`` block's end) ends them. ``timeout``: the seconds a
    report waits for a worker's answer before drawing its figures itself."""

    def __init__(self, n: int, timeout: float = 300.0):
        self.timeout = timeout
        self._dir = tempfile.TemporaryDirectory(prefix="irljax-draw-")
        # this process's sys.path, so a worker imports irljax as it was imported here
        # (an installed package, PYTHONPATH, or a script that extended sys.path)
        path = os.pathsep.join(p for p in sys.path if p)
        env = dict(os.environ, JAX_PLATFORMS="cpu", MPLBACKEND="Agg", PYTHONPATH=path)
        self._procs: list[subprocess.Popen] = []
        for _ in range(max(0, n)):
            try:
                self._procs.append(
                    subprocess.Popen(
                        [sys.executable, "-m", "irljax.figure_workers"],
                        stdin=subprocess.PIPE,
                        stdout=subprocess.PIPE,
                        env=env,
                        text=True,
                    )
                )
            except OSError:
                break
        self._used = 0

    @property
    def size(self) -> int:
        return len(self._procs)

    def submit(self, jobs: Sequence[Job]) -> Drawing:
        """Hand ``jobs`` to the workers (round-robin, the first jobs first); each worker
        takes one batch per report. With no worker left, the jobs wait for
        :meth:`Drawing.result` to draw them here."""
        jobs = list(jobs)
        procs = self._procs[: len(jobs)]
        if not procs:
            return Drawing([(None, pathlib.Path(self._dir.name) / "none", jobs)], self.timeout)
        batches = [jobs[i :: len(procs)] for i in range(len(procs))]
        parts = []
        for proc, batch in zip(procs, batches, strict=True):
            self._used += 1
            path = pathlib.Path(self._dir.name) / f"jobs-{self._used}.pkl"
            try:
                with open(path, "wb") as f:
                    pickle.dump(batch, f)
                proc.stdin.write(f"{path}\n")
                proc.stdin.flush()
            except (OSError, ValueError, pickle.PicklingError):
                proc = None
            parts.append((proc, path, batch))
        return Drawing(parts, self.timeout)

    def close(self) -> None:
        """End the workers: their input is closed, so each exits after its current batch
        (a report has collected every answer by then). Their exit (an interpreter with
        matplotlib loaded shutting down: 1.07 s on a 2-core CPU) is awaited by a daemon
        thread, not by the caller; one still running 10 s later is killed."""
        procs, self._procs = self._procs, []
        for p in procs:
            try:
                p.stdin.close()
            except OSError:
                pass
        if procs:
            threading.Thread(target=_reap, args=(procs,), daemon=True).start()
        self._dir.cleanup()

    def __enter__(self) -> Drawers:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _reap(procs: Sequence[subprocess.Popen], timeout: float = 10.0) -> None:
    for p in procs:
        try:
            p.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()
        if p.stdout is not None:
            p.stdout.close()


def serve(stdin=sys.stdin, stdout=sys.stdout) -> None:
    """The worker's loop: a line with a job file's path in, the figures drawn, the
    results pickled to ``PATH.out`` and the path written back; ends at end of input."""
    import matplotlib.figure  # noqa: F401 - imported while the caller still computes

    import irljax.report.figures  # noqa: F401

    for line in stdin:
        path = line.strip()
        if not path:
            continue
        with open(path, "rb") as f:
            jobs = pickle.load(f)
        out = draw_here(jobs)
        tmp = f"{path}.out.tmp"
        with open(tmp, "wb") as f:
            pickle.dump(out, f)
        os.replace(tmp, f"{path}.out")
        stdout.write(f"{path}\n")
        stdout.flush()


if __name__ == "__main__":
    try:
        serve()
    except KeyboardInterrupt:  # Ctrl-C reaches the workers too: the caller says what stopped
        sys.exit(130)
