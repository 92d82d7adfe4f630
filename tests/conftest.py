import collections
import os
import pathlib
import sys
import threading

import pytest

# Tests run on CPU with small sizes; keep XLA from grabbing all cores' worth of threads.
os.environ.setdefault("JAX_PLATFORMS", "cpu")
# A bench given protocol options runs at the paper's scale and would start figure worker
# processes (irljax.figure_workers) for reports of a few lines: drawn here instead, except
# in the tests that set it themselves.
os.environ.setdefault("IRLJAX_FIGURE_PROCESSES", "0")

# The scripts of benchmarks/ are tested as modules: `import per_change` in a test.
sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "benchmarks"))


@pytest.fixture(scope="module")
def small_suite(request):
    """``small_suite(name, **changed)``: ``get_suite(name)`` at the test module's small
    sizes (its ``SMALL`` dict of :func:`irljax.suites.get_suite` arguments), with
    ``changed`` replacing some of them."""
    from irljax.suites import get_suite

    sizes = getattr(request.module, "SMALL", None)
    if not isinstance(sizes, dict):
        raise TypeError(f"{request.module.__name__} defines no SMALL dict for small_suite")

    def build(name: str, **changed):
        return get_suite(name, **{**sizes, **changed})

    return build


PROGRAMS = ("jit(sweep_pretrain)", "jit(sweep_adapt)", "jit(single_run)")


class Compiles:
    """Backend compiles of the sweep's programs while active (jax.monitoring): how many
    per program (``names``), in which order, and on which threads (names up to ``_``)."""

    PROGRAMS = PROGRAMS

    def __enter__(self):
        from jax import monitoring

        self.names = collections.Counter()
        self.order = []
        self.threads = set()
        monitoring.register_event_duration_secs_listener(self._hear)
        return self

    def _hear(self, event, duration, **kw):
        name = kw.get("fun_name", "")
        if event == "/jax/core/compile/backend_compile_duration" and name in PROGRAMS:
            self.names[name] += 1
            self.order.append(name)
            self.threads.add(threading.current_thread().name.split("_")[0])

    def __exit__(self, *exc):
        from jax import monitoring

        monitoring.unregister_event_duration_listener(self._hear)


@pytest.fixture(scope="session")
def compiles():
    """``with compiles() as c:`` counts the sweep programs' XLA compiles (:class:`Compiles`)."""
    return Compiles
