"""Programs compiled side by side before their first call (irljax.precompile, issue 13):
the sweep then runs them without compiling again, and writes the same bits as a sweep
that compiles each program lazily."""

import collections

import jax
import numpy as np
import pytest
from jax import monitoring

from irljax import precompile, sweep
from irljax.sweep import load_tree, run_suites

SMALL = dict(
    changes=2,
    seeds=1,
    iterations=3,
    pretrain_iterations=3,
    batch_episodes=3,
    methods=("pretrained", "proposed"),
    profiles=("public-code",),
    lr_grid=(),
)
CONFIG = {"horizon": 5}
PROGRAMS = ("jit(sweep_pretrain)", "jit(sweep_adapt)", "jit(single_run)")


class Compiles:
    """Backend compiles of the sweep's programs (any thread) while active."""

    def __enter__(self):
        self.names = collections.Counter()
        monitoring.register_event_duration_secs_listener(self._hear)
        return self

    def _hear(self, event, duration, **kw):
        name = kw.get("fun_name", "")
        if event == "/jax/core/compile/backend_compile_duration" and name in PROGRAMS:
            self.names[name] += 1

    def __exit__(self, *exc):
        monitoring.unregister_event_duration_listener(self._hear)


@pytest.fixture(scope="module")
def lazy_and_ahead(tmp_path_factory, small_suite):
    root = tmp_path_factory.mktemp("precompile")
    mp = pytest.MonkeyPatch()
    mp.setenv("IRLJAX_NO_CACHE", "1")
    counts = {}
    for mode, workers in (("lazy", 0), ("ahead", 2)):
        suites = [small_suite("nav-I"), small_suite("nav-II", iterations=2)]  # two groups
        outs = [root / mode / s.name for s in suites]
        with Compiles() as c:
            run_suites(suites, outs, config_overrides=CONFIG, compile_workers=workers)
        counts[mode] = c.names
    mp.undo()
    return root, counts


def test_each_program_compiles_once_either_way(lazy_and_ahead):
    _, counts = lazy_and_ahead
    # two groups (nav-II adapts 2 iterations, nav-I 3): each its own three programs
    expected = {p: 2 for p in PROGRAMS}
    assert dict(counts["lazy"]) == expected
    assert dict(counts["ahead"]) == expected  # compiled ahead, not again at the call


def test_compiled_ahead_gives_the_same_bits(lazy_and_ahead):
    root, _ = lazy_and_ahead
    for name in ("nav-I", "nav-II"):
        a, b = root / "lazy" / name, root / "ahead" / name
        assert (a / "runs.csv").read_bytes() == (b / "runs.csv").read_bytes()
        pa, pb = load_tree(a / "pretrain", "a"), load_tree(b / "pretrain", "b")
        jax.tree.map(np.testing.assert_array_equal, pa, pb)


def test_resumed_phases_are_not_compiled(lazy_and_ahead, small_suite):
    root, _ = lazy_and_ahead
    suite = small_suite("nav-I")
    ready = sweep._prepare(suite, root / "ahead" / "nav-I", None, None, CONFIG, None, None, None)
    programs = sweep.programs_for(ready.plan)
    # every phase is on disk: only the latency program would run again
    jobs = sweep._compile_jobs(ready, programs, measure_latency=True)
    assert [j.name for j in jobs] == ["single_run"]
    assert sweep._compile_jobs(ready, programs, measure_latency=False) == []


def test_repeated_jobs_compile_once_and_bad_workers_are_refused(tmp_path, small_suite):
    job = precompile.Job("f", print, (1, 2))
    assert precompile.unique([job, job]) == [job]
    with pytest.raises(ValueError, match="compile_workers must be >= 0"):
        run_suites([small_suite("nav-I")], [tmp_path / "x"], compile_workers=-1)
    assert not (tmp_path / "x").exists()  # refused before the folder is written


def test_a_compile_error_reaches_the_caller():
    class Broken:
        def lower(self, *args):
            raise RuntimeError("cannot lower")

    c = precompile.Compiling([[precompile.Job("broken", Broken(), ())]], 1, progress=False)
    with pytest.raises(RuntimeError, match="cannot lower"):
        c.wait(0)
    c.close()
