"""A sweep over several processes (hosts) with JAX's own distributed runtime, on CPU.

Two processes on this machine, one CPU device each, joined by ``jax.distributed`` through
a coordinator on localhost (gloo for the CPU collectives): the multi-host path of
``irljax run --distributed`` (one mesh over every process's devices, arguments placed
per process, results gathered, checkpoints written together into one folder). The
reference is one process with two CPU devices: the same mesh shape, so the same programs.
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


def _two_processes(out, timeout=600):
    port = _port()
    procs = [
        subprocess.Popen(
            [sys.executable, str(WORKER), str(port), str(i), "2", str(out)],
            env=_env(),
            cwd=ROOT,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for i in range(2)
    ]
    res = []
    try:
        for p in procs:
            so, se = p.communicate(timeout=timeout)
            res.append((p.returncode, so, se))
    finally:
        for p in procs:
            p.kill()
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
    runs = _two_processes(out)
    for rc, _, se in runs:
        assert rc == 0, se[-3000:]
    got = [_json(so) for _, so, _ in runs]
    assert [(g["process"], g["processes"], g["devices"], g["local"]) for g in got] == [
        (0, 2, 2, 1),
        (1, 2, 2, 1),
    ]
    # every process gets every run's result, and they are the one-process numbers
    assert got[0]["avg_return"] == got[1]["avg_return"] == ref["avg_return"]
    assert got[0]["computed"] == 4
    # no device-collective gather or barrier while a chunk is in flight: each chunk's
    # gather is dispatched behind its own chunk (sharding.gather_start), and orbax's
    # barriers go through the distributed client (store._checkpointer)
    assert [g["blocking_gathers"] for g in got] == [0, 0], got[0]["where"]
    assert (out / "runs.csv").read_bytes() == (ref_out / "runs.csv").read_bytes()
    # killed after the first chunk: the second is recomputed, the first loaded
    shutil.rmtree(out / "chunks" / "chunk_00001")
    (out / "runs.csv").unlink()
    runs = _two_processes(out)
    for rc, _, se in runs:
        assert rc == 0, se[-3000:]
    again = [_json(so) for _, so, _ in runs]
    assert [g["computed"] for g in again] == [2, 2]
    assert again[0]["avg_return"] == again[1]["avg_return"] == ref["avg_return"]
    assert (out / "runs.csv").read_bytes() == (ref_out / "runs.csv").read_bytes()


def test_a_busy_folder_stops_every_process_before_anything_is_written(tmp_path):
    out = tmp_path / "nav-I"
    out.mkdir()
    with open(out / ".lock", "a") as f:  # another irljax process holds the folder
        fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        runs = _two_processes(out, timeout=300)
    for rc, _, se in runs:
        assert rc != 0
        assert "being written by another irljax process" in se, se[-2000:]
    assert sorted(p.name for p in out.iterdir()) == [".lock"]
