"""One process of a multi-process (multi-host) ``irljax run --distributed`` on CPU, for
tests/test_multihost.py.

    python tests/multihost_worker.py PORT PROCESS_ID N_PROCESSES OUT [single]

Each process owns one CPU device; the processes form one JAX distributed system through
a coordinator on localhost:PORT (as hosts do through the network; JAX_COORDINATOR_ADDRESS,
JAX_NUM_PROCESSES and JAX_PROCESS_ID name them, as on a cluster JAX does not detect).
``single``: one process with N_PROCESSES CPU devices and no --distributed, the reference
(the same mesh, so the same programs and numbers). Prints one JSON line, exits with the
CLI's status.
"""

from __future__ import annotations

import json
import os
import sys
import traceback

port, pid, n, out = int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
single = len(sys.argv) > 5 and sys.argv[5] == "single"
if single:
    os.environ["XLA_FLAGS"] = f"--xla_force_host_platform_device_count={n}"
else:
    os.environ.update(
        JAX_COORDINATOR_ADDRESS=f"localhost:{port}",
        JAX_NUM_PROCESSES=str(n),
        JAX_PROCESS_ID=str(pid),
    )

import jax  # noqa: E402
from jax.experimental import multihost_utils  # noqa: E402

from irljax.cli import main  # noqa: E402

# count device-collective gathers (orbax's default barriers are such gathers) made while
# the sweep runs: issued while a chunk is in flight, they wait for it. The barrier before
# the report (nothing in flight then) is not counted.
_allgather, blocking = multihost_utils.process_allgather, []


def _count(*a, **k):
    stack = traceback.format_stack(limit=8)[:-1]
    if not any("_reports_here" in f for f in stack):
        blocking.append("".join(stack))
    return _allgather(*a, **k)


multihost_utils.process_allgather = _count
argv = ["run", "nav-I", "--out", out, "--changes", "2", "--seeds", "1", "--iterations", "2"]
argv += ["--pretrain-iterations", "2", "--batch-episodes", "2", "--methods", "pretrained,proposed"]
argv += ["--profiles", "modern", "--lr-grid", "none", "--chunk-size", "2", "--no-latency"]
argv += ["--quiet", "--compile-workers", "0"] + ([] if single else ["--distributed"])
rc = main(argv)
info = {"rc": rc, "blocking_gathers": len(blocking), "where": blocking[:3]}
if rc == 0:
    info.update(
        process=jax.process_index(),
        processes=jax.process_count(),
        devices=len(jax.devices()),
        local=len(jax.local_devices()),
    )
print(json.dumps(info), flush=True)
sys.exit(rc)
