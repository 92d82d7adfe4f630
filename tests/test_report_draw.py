"""The report's figures drawn in worker processes (irljax.figure_workers): the same PNG
bytes as drawn in the caller, and a worker that is gone costs nothing but time."""

import numpy as np
import pytest

from irljax.figure_workers import ENV_VAR, Drawers, default_processes
from irljax.report import figures


def _curves():
    rng = np.random.default_rng(0)
    methods = ("random", "pretrained", "prpg", "proposed", "rwr1", "rwr2", "rwr3")
    return {
        (p, s, m): rng.normal(size=(2, 6)).cumsum(-1)
        for p in ("paper", "modern")
        for s in ("nav-I", "nav-III")
        for m in methods
    }


def test_workers_draw_the_same_bytes_and_a_dead_worker_falls_back(tmp_path):
    curves = _curves()
    (tmp_path / "here").mkdir()
    here = figures.write_figures(curves, {}, tmp_path / "here")
    assert {"fig5", "fig7"} <= set(here)
    with Drawers(2) as d:
        assert d.size == 2
        for folder, kill in (("there", False), ("again", True)):
            if kill:  # a worker gone between reports: its figures are drawn in the caller
                d._procs[0].kill()
                d._procs[0].wait()
            (tmp_path / folder).mkdir()
            drawing = d.submit(figures.figure_jobs(curves, {}, tmp_path / folder))
            drawn = drawing.result()
            assert drawing.fallbacks == (1 if kill else 0)
            assert {n for n, ok in drawn.items() if ok} == set(here)
            for name in here:
                got = (tmp_path / folder / f"{name}.png").read_bytes()
                assert got == here[name].read_bytes(), (folder, name)
        # and through the report's own entry point
        (tmp_path / "report").mkdir()
        via = figures.write_figures(curves, {}, tmp_path / "report", drawers=d)
        assert set(via) == set(here)
        procs = list(d._procs)
    assert not list(tmp_path.glob("*/*.tmp"))
    # close() does not wait for the workers' exit; they end by themselves (input closed)
    assert d.size == 0
    assert procs[1].wait(timeout=60) == 0


def test_a_stuck_worker_is_stopped_and_its_figures_drawn_here(tmp_path):
    """A worker that says nothing (here: stopped) costs the timeout, not a hung report."""
    import signal
    import time

    curves = _curves()
    (tmp_path / "here").mkdir()
    here = figures.write_figures(curves, {}, tmp_path / "here")
    with Drawers(1, timeout=3.0) as d:
        d._procs[0].send_signal(signal.SIGSTOP)
        (tmp_path / "stuck").mkdir()
        t = time.time()
        drawing = d.submit(figures.figure_jobs(curves, {}, tmp_path / "stuck"))
        drawn = drawing.result()
        assert time.time() - t < 60
        assert drawing.fallbacks == 1
        assert d._procs[0].poll() is not None  # stopped for good
    assert {n for n, ok in drawn.items() if ok} == set(here)
    for name in here:
        assert (tmp_path / "stuck" / f"{name}.png").read_bytes() == here[name].read_bytes()


def test_figure_processes_setting(monkeypatch):
    monkeypatch.setenv(ENV_VAR, "0")
    assert default_processes() == 0
    monkeypatch.setenv(ENV_VAR, "3")
    assert default_processes() == 3
    for bad in ("-1", "two"):
        monkeypatch.setenv(ENV_VAR, bad)
        with pytest.raises(ValueError, match=ENV_VAR):
            default_processes()
    monkeypatch.delenv(ENV_VAR)
    assert 1 <= default_processes(4) <= 4


def test_starting_workers_does_not_import_the_report_package():
    """``irljax bench`` starts the workers before its suites and imports the report
    package (pandas, the statistics) in a thread beside them: the workers' module must
    not pull it in on the main thread."""
    import subprocess
    import sys

    code = (
        "import sys, irljax.figure_workers as w; "
        "assert 'irljax.report' not in sys.modules, 'report imported'; "
        "d = w.Drawers(0); d.close(); print('ok')"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr
