"""One process of a multi-process (multi-host) sweep on CPU, for tests/test_multihost.py.

    python tests/multihost_worker.py PORT PROCESS_ID N_PROCESSES OUT [single]

Each process owns one CPU device; the processes form one JAX distributed system through
a coordinator on localhost:PORT (as hosts do through the network), with gloo for the
CPU collectives. ``single``: one process with N_PROCESSES CPU devices instead, the
reference (the same mesh, so the same programs and numbers). Prints one JSON line.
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

import jax  # noqa: E402, F401

if not single:  # what `irljax run --distributed` does, with the processes named by env vars
    from irljax.cli import init_distributed

    os.environ.update(
        JAX_COORDINATOR_ADDRESS=f"localhost:{port}",
        JAX_NUM_PROCESSES=str(n),
        JAX_PROCESS_ID=str(pid),
    )
    init_distributed()

from jax.experimental import multihost_utils  # noqa: E402

from irljax.suites import get_suite  # noqa: E402

# count device-collective gathers (orbax's default barriers are such gathers): issued
# while a chunk is in flight, they wait for it
_allgather, blocking = multihost_utils.process_allgather, []


def _count(*a, **k):
    blocking.append("".join(traceback.format_stack(limit=6)[:-1]))
    return _allgather(*a, **k)


multihost_utils.process_allgather = _count
from irljax.sweep import run_suite  # noqa: E402

suite = get_suite(
    "nav-I",
    changes=2,
    seeds=1,
    iterations=2,
    pretrain_iterations=2,
    batch_episodes=2,
    methods=("pretrained", "proposed"),
    profiles=("modern",),
    lr_grid=(),
)
res = run_suite(suite, out, chunk_size=2, progress=False, measure_latency=False, compile_workers=0)
print(
    json.dumps(
        {
            "process": jax.process_index(),
            "processes": jax.process_count(),
            "devices": len(jax.devices()),
            "local": len(jax.local_devices()),
            "computed": res.summary["runs_computed_this_session"],
            "blocking_gathers": len(blocking),
            "where": blocking[:3],
            "avg_return": res.avg_return.tolist(),
        }
    ),
    flush=True,
)
