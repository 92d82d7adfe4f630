"""Programs compiled side by side before their first call (irljax.precompile, issue 13):
they compile on the pool's threads, the sweep then runs them without compiling again,
and it writes the same bits as a sweep that compiles each program lazily."""

import jax
import numpy as np
import pytest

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


@pytest.fixture(scope="module")
def lazy_and_ahead(tmp_path_factory, small_suite, compiles):
    root = tmp_path_factory.mktemp("precompile")
    cache = jax.config.jax_compilation_cache_dir
    jax.config.update("jax_compilation_cache_dir", None)  # count compiles, not cache hits
    runs = {}
    # two groups (nav-II adapts 2 iterations, nav-I 3), each its own programs
    suites = [small_suite("nav-I"), small_suite("nav-II", iterations=2)]
    # lazy: nav-I alone, the reference for the bits (every program is compiled before
    # any suite computes, so the groups do not differ in what overlaps their compile)
    # (the latency program, single_run, is left out: two compiles, about 20 s on CI;
    # test_latency_program_is_compiled_ahead_and_reused, slow, has it)
    modes = (("ahead", 2, suites), ("lazy", 0, suites[:1]))
    for mode, workers, some in modes:
        with compiles() as c:
            run_suites(
                some,
                [root / mode / s.name for s in some],
                config_overrides=CONFIG,
                compile_workers=workers,
                measure_latency=False,
                progress=False,
            )
        runs[mode] = c
    jax.config.update("jax_compilation_cache_dir", cache)
    return root, runs


def test_programs_compile_once_on_the_pools_threads(lazy_and_ahead):
    _, runs = lazy_and_ahead
    sweep_programs = ("jit(sweep_pretrain)", "jit(sweep_adapt)")
    assert dict(runs["ahead"].names) == {p: 2 for p in sweep_programs}  # not again at the call
    assert runs["ahead"].threads == {precompile.THREAD_PREFIX}
    assert dict(runs["lazy"].names) == {"jit(sweep_pretrain)": 1, "jit(sweep_adapt)": 1}
    assert runs["lazy"].threads == {"MainThread"}


def test_compiled_ahead_gives_the_same_bits(lazy_and_ahead):
    root, _ = lazy_and_ahead
    a, b = root / "lazy" / "nav-I", root / "ahead" / "nav-I"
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


def test_jobs_of_equal_signature_compile_once_and_bad_workers_are_refused(tmp_path, small_suite):
    f = jax.jit(lambda x: x + 1)
    a = precompile.Job("a", f, (np.zeros(3, np.float32),))
    b = precompile.Job("b", f, (np.ones(3, np.float32),))  # same shapes: the same program
    c = precompile.Job("c", f, (np.zeros(3, np.int32),))
    assert precompile.unique([a, b, c]) == [a, c]
    with pytest.raises(ValueError, match="compile_workers must be >= 0"):
        run_suites([small_suite("nav-I")], [tmp_path / "x"], compile_workers=-1)
    assert not (tmp_path / "x").exists()  # refused before the folder is written


def test_a_program_that_fails_ahead_is_reported_and_left_to_its_call(capsys):
    class Broken:
        def lower(self, *args):
            raise RuntimeError("cannot lower")

    ok = precompile.Job("fine", jax.jit(lambda x: 2 * x), (np.zeros(2, np.float32),))
    c = precompile.Compiling([precompile.Job("broken", Broken(), ()), ok], 2, progress=True)
    c.wait()
    out = capsys.readouterr().out
    assert "broken failed to compile ahead (RuntimeError: cannot lower)" in out
    assert c.failed == ["broken#0"] and "2 programs ready" in out


@pytest.mark.slow  # three compiles, about 30 s on CI
def test_latency_program_is_compiled_ahead_and_reused(tmp_path, small_suite, compiles):
    cache = jax.config.jax_compilation_cache_dir
    jax.config.update("jax_compilation_cache_dir", None)  # count compiles, not cache hits
    try:
        with compiles() as c:
            run_suites(
                [small_suite("nav-I")],
                [tmp_path / "nav-I"],
                config_overrides=CONFIG,
                compile_workers=2,
                measure_latency=True,
                progress=False,
            )
    finally:
        jax.config.update("jax_compilation_cache_dir", cache)
    assert dict(c.names) == {p: 1 for p in compiles.PROGRAMS}  # single_run not again
    assert c.threads == {precompile.THREAD_PREFIX}
