"""A sweep over several processes (hosts) with JAX's own distributed runtime, on CPU.

Two processes on this machine, one CPU device each, joined by ``jax.distributed`` through
a coordinator on localhost (gloo for the CPU collectives), each running ``irljax run
--distributed``: the multi-host path (one mesh over every process's devices, arguments
placed per process, results gathered, checkpoints written together into one folder,
the report written once). The reference is one process with two CPU devices: the same
mesh shape, so the same programs.
"""

from __future__ import annotations

import fcntl
import json
import os
import pathlib
import shutil
import socket
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parent.parent
WORKER = ROOT / "tests" / "multihost_worker.py"


def _env():
    env = dict(os.environ, PYTHONPATH=str(ROOT), JAX_PLATFORMS="cpu", IRLJAX_NO_CACHE="1")
    env.pop("XLA_FLAGS", None)
    return env


def _port() -> int:
    with socket.socket() as s:
        s.bind(("localhost", 0))
        return s.getsockname()[1]


def _run(out, logs: pathlib.Path, timeout=600):
    """Both processes, their output in files (a full pipe would stall the collectives);
    one retry with another port if the coordinator's port was taken meanwhile."""
    for attempt in range(2):
        port, procs = _port(), []
        for i in range(2):
            so, se = logs / f"p{i}-{attempt}.out", logs / f"p{i}-{attempt}.err"
            with open(so, "w") as fo, open(se, "w") as fe:
                cmd = [sys.executable, str(WORKER), str(port), str(i), "2", str(out)]
                procs.append(
                    (subprocess.Popen(cmd, env=_env(), cwd=ROOT, stdout=fo, stderr=fe), so, se)
                )
        try:
            for p, _, _ in procs:
                p.wait(timeout=timeout)
        finally:
            for p, _, _ in procs:
                p.kill()
                p.wait()
        res = [(p.returncode, so.read_text(), se.read_text()) for p, so, se in procs]
        if not any("address already in use" in se.lower() for _, _, se in res):
            return res
    return res


def _json(stdout: str) -> dict:
    return json.loads(stdout.strip().splitlines()[-1])


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("single") / "nav-I"
    r = subprocess.run(
        [sys.executable, str(WORKER), "0", "0", "2", str(out), "single"],
        env=_env(),
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    return out, _json(r.stdout)


def test_two_processes_give_one_process_s_numbers_and_resume(tmp_path, reference):
    ref_out, ref = reference
    assert (ref["processes"], ref["devices"]) == (1, 2)
    out = tmp_path / "nav-I"
    runs = _run(out, tmp_path)
    for rc, _, se in runs:
        assert rc == 0, se[-3000:]
    got = [_json(so) for _, so, _ in runs]
    assert [(g["process"], g["processes"], g["devices"], g["local"]) for g in got] == [
        (0, 2, 2, 1),
        (1, 2, 2, 1),
    ]
    # no device-collective gather or barrier while a chunk is in flight: each chunk's
    # gather is dispatched behind its own chunk (sharding.gather_start), and orbax's
    # barriers go through the distributed client (store._checkpointer)
    assert [g["blocking_gathers"] for g in got] == [0, 0], got[0]["where"]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["devices"] == 2 and summary["runs_computed_this_session"] == 4
    assert (out / "runs.csv").read_bytes() == (ref_out / "runs.csv").read_bytes()
    assert (out / "tables.md").is_file()  # the report, written by process 0 at the end
    # killed after the first chunk: the second is recomputed, the first loaded
    shutil.rmtree(out / "chunks" / "chunk_00001")
    (out / "runs.csv").unlink()
    runs = _run(out, tmp_path)
    for rc, _, se in runs:
        assert rc == 0, se[-3000:]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["runs_computed_this_session"] == 2
    assert (out / "runs.csv").read_bytes() == (ref_out / "runs.csv").read_bytes()


def test_a_busy_folder_stops_every_process_before_anything_is_written(tmp_path):
    out = tmp_path / "nav-I"
    out.mkdir()
    with open(out / ".lock", "a") as f:  # another irljax process holds the folder
        fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        runs = _run(out, tmp_path, timeout=300)
    for rc, _, se in runs:
        assert rc == 2, se[-2000:]
        assert "being written by another irljax process" in se, se[-2000:]
    assert sorted(p.name for p in out.iterdir()) == [".lock"]
