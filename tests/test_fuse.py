"""Types I and III through one pretraining and one adaptation program (issue 13):
a Type I world in the 3-puddle program is bit-identical to its own, the fused run
writes each suite's files as separate runs do (same numbers, same manifests,
resumable either way), compiles each program once, and incompatible suites fall back
to their own programs with a message before anything compiles."""

import json
import shutil

import jax
import jax.numpy as jnp
import numpy as np
import pandas as pd
import pytest

import envs
from envs.base import EnvParamsError
from envs.point import INACTIVE_CENTRE, pad_puddles
from irljax import sweep
from irljax.fuse import Group, fuse_groups
from irljax.plan import plan_suite
from irljax.rollout import rollout
from irljax.suites import get_suite
from irljax.sweep import load_tree, run_suite, run_suites

NAV = ("nav-I", "nav-III")  # the suites that fuse
SMALL = dict(
    changes=2,
    seeds=1,
    iterations=3,
    pretrain_iterations=3,
    batch_episodes=3,
    methods=("pretrained", "proposed", "prpg"),
    profiles=("public-code", "modern"),
    lr_grid=(),
)
CONFIG = {"horizon": 5}
CHUNK = 4  # 12 runs per suite: 3 chunks
CLI_ARGS = [
    "--changes", "2", "--seeds", "1", "--iterations", "3", "--pretrain-iterations", "3",
    "--batch-episodes", "3", "--methods", "pretrained,proposed,prpg",
    "--profiles", "public-code,modern", "--lr-grid", "none", "--config", "horizon=5",
    "--chunk-size", str(CHUNK), "--no-latency", "--quiet",
]  # fmt: skip
# summary.json's fields of this session (timings, runs computed now), not of the results
SESSION = ("wall", "seconds", "session", "env_steps_per_second")


# -- the env: a Type I world in Type III's program ------------------------------
def test_type_I_params_in_the_puddle_world_give_the_same_episodes():
    nav1, nav3 = envs.make("nav-I"), envs.make("nav-III")
    keys = jax.random.split(jax.random.key(3), 4)
    p1 = jax.vmap(nav1.sample_params)(keys)
    p1 = p1.replace(square_goal_test=jnp.asarray([0.0, 1.0, 0.0, 1.0]))
    p3 = nav3.embed_params(p1, nav1, nav1.horizon)
    nav3.validate(p3, batch_dims=1)  # 3 puddles, radii > 0: check_values passes
    assert np.all(np.asarray(p3.puddle_centers) == INACTIVE_CENTRE)

    def policy(p, obs):  # a wide random policy: the point roams the square and beyond
        return jnp.zeros_like(obs), jnp.full_like(obs, 1.0)

    def episodes(env, params):
        return jax.jit(
            jax.vmap(lambda k, p: rollout(env, policy, k, p, None, False, 4, env.horizon, 0.0))
        )(keys, params)

    a, b = episodes(nav1, p1), episodes(nav3, p3)
    for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b), strict=True):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))
    # the puddle term adds exactly -0.0 to every reward
    _, s = nav3.reset(keys[0], jax.tree.map(lambda x: x[0], p3))
    info = nav3.step(keys[0], s, jnp.array([0.1, 0.1]), jax.tree.map(lambda x: x[0], p3))[4]
    assert float(info["reward_puddle"]) == 0.0 and np.signbit(info["reward_puddle"])
    assert not bool(info["hit_puddle"])


def test_embedding_is_refused_where_episodes_could_differ():
    nav1, nav3 = envs.make("nav-I"), envs.make("nav-III")
    assert nav1.embed_reason(nav3, 100) == "nav-III has 3 puddles, nav-I 0"
    assert nav3.embed_reason(envs.make("nav-II"), 100) is None  # start, goal: params
    assert "episode lengths differ" in nav3.embed_reason(envs.make("nav-I", horizon=50), 100)
    with pytest.raises(EnvParamsError, match="inactive puddles"):
        pad_puddles(nav1.default_params(), 3, horizon=10**7)  # 10^6 within reach


# -- grouping, before anything compiles ------------------------------------------
def test_groups_of_the_navigation_suites(tmp_path):
    plans = [
        plan_suite(get_suite(n), tmp_path / n, None, None, {}, None, None)
        for n in ("nav-I", "nav-II", "nav-III")
    ]
    groups = fuse_groups(plans)
    assert [g.members for g in groups] == [(0, 2), (1,)]
    assert groups[0].env == "nav-III"
    assert "nav-I, nav-III share one pretraining and one adaptation program" in groups[0].message
    assert "nav-II cannot share programs" in groups[1].message
    assert "adaptation iterations 500 vs 100" in groups[1].message
    assert [g.members for g in fuse_groups(plans, fuse=False)] == [(0,), (1,), (2,)]


def test_different_target_windows_do_not_fuse(tmp_path):
    # public-code relaxes 20 episodes on Type I and 40 on Type III: 1 vs 2 iterations
    # of target evaluation without PRPG's 31
    kw = dict(profiles=("public-code",), methods=("pretrained", "proposed"), lr_grid=())
    plans = [
        plan_suite(get_suite(n, **kw), tmp_path / n, None, None, {}, None, None)
        for n in ("nav-I", "nav-III")
    ]
    groups = fuse_groups(plans)
    assert len(groups) == 2
    assert "adaptation target_eval_iterations 1 vs 2" in groups[0].message


def test_incompatible_pair_falls_back_before_anything_compiles(
    tmp_path, capsys, monkeypatch, small_suite, compiles
):
    a, b = small_suite("nav-I"), small_suite("nav-III", iterations=2)
    used = []
    # stop short of running: record which programs each suite would run through
    monkeypatch.setattr(sweep, "_execute", lambda ready, programs, *a: used.append(programs))
    with compiles() as c:
        run_suites(
            [a, b], [tmp_path / "a", tmp_path / "b"], config_overrides=CONFIG, compile_workers=0
        )
    out = capsys.readouterr().out
    assert "[fuse] nav-I cannot share programs and runs its own" in out
    assert "adaptation iterations 3 vs 2" in out
    assert len(used) == 2 and used[0] is not used[1]
    assert used[0].env == "nav-I" and used[1].env == "nav-III"
    assert not c.order  # planned, checked and grouped without compiling a program


def test_a_single_suite_runs_its_own_programs_without_a_message(
    tmp_path, capsys, monkeypatch, small_suite, compiles
):
    plan = plan_suite(get_suite("nav-I"), tmp_path / "p", None, None, {}, None, None)
    for fuse in (True, False):
        assert fuse_groups([plan], fuse) == [Group((0,), "nav-I", "")]
    used = []

    def execute(ready, programs, progress, measure_latency, *rest):
        used.append((ready, programs, progress, measure_latency))
        return "result"

    # run_suite is run_suites of one suite: stop short of running, as above
    monkeypatch.setattr(sweep, "_execute", execute)
    with compiles() as c:
        res = run_suite(
            small_suite("nav-I"), tmp_path / "a", config_overrides=CONFIG, compile_workers=0
        )
    assert res == "result"
    assert "[fuse]" not in capsys.readouterr().out
    ((ready, programs, progress, measure_latency),) = used
    assert programs.env == ready.env == "nav-I" and progress and measure_latency
    assert ready.plan.cfg.horizon == 5 and (tmp_path / "a" / "manifest.json").exists()
    assert not c.order


# -- the fused run against separate runs ------------------------------------------
@pytest.fixture(scope="module")
def fused_and_separate(tmp_path_factory, small_suite, compiles):
    from irljax.cli import main

    root = tmp_path_factory.mktemp("fuse")
    with compiles() as sep:
        for s in map(small_suite, NAV):
            run_suite(
                s,
                root / "separate" / s.name,
                chunk_size=CHUNK,
                config_overrides=CONFIG,
                progress=False,
                measure_latency=False,
            )
    mp = pytest.MonkeyPatch()
    mp.setenv("IRLJAX_NO_CACHE", "1")  # count compiles, not persistent-cache hits
    with compiles() as fus:
        assert main(["run", "nav-I", "nav-III", "--out", str(root / "fused")] + CLI_ARGS) == 0
    mp.undo()
    return root, sep.names, fus.names


def _same_folder(a, b):
    pd.testing.assert_frame_equal(pd.read_csv(a / "runs.csv"), pd.read_csv(b / "runs.csv"))
    assert (a / "manifest.json").read_text() == (b / "manifest.json").read_text()
    sa, sb = (json.loads((x / "summary.json").read_text()) for x in (a, b))
    keep = lambda s: {k: v for k, v in s.items() if not any(t in k for t in SESSION)}
    assert keep(sa) == keep(sb)
    for part in ["pretrain"] + sorted(p.name for p in (a / "chunks").iterdir()):
        path = ("" if part == "pretrain" else "chunks/") + part
        ta, tb = load_tree(a / path, part), load_tree(b / path, part)
        for x, y in zip(jax.tree.leaves(ta), jax.tree.leaves(tb), strict=True):
            np.testing.assert_array_equal(x, y)  # bit for bit
    assert sorted(p.name for p in (a / "chunks").iterdir()) == sorted(
        p.name for p in (b / "chunks").iterdir()
    )


def _tables(path, name):
    """tables.md without its date line and the suite's timing row."""
    lines = path.read_text().splitlines()
    return [x for x in lines if not x.startswith(("Generated", f"| {name} |"))]


def test_fused_run_writes_what_separate_runs_write(fused_and_separate, tmp_path):
    from irljax.report import write_report

    root, _, _ = fused_and_separate
    for name in ("nav-I", "nav-III"):
        _same_folder(root / "separate" / name, root / "fused" / name)
        sep = write_report(root / "separate" / name, tmp_path / name)["tables"]
        fused = root / "fused" / name / "tables.md"  # the CLI's report
        assert _tables(sep, name) == _tables(fused, name)
        assert len(_tables(fused, name)) > 20


def test_fused_run_compiles_each_program_once(fused_and_separate):
    _, separate, fused = fused_and_separate
    assert separate == {"jit(sweep_pretrain)": 2, "jit(sweep_adapt)": 2}
    assert fused == {"jit(sweep_pretrain)": 1, "jit(sweep_adapt)": 1}


def test_resumed_fused_run_gives_identical_files(fused_and_separate, tmp_path, small_suite):
    root, _, _ = fused_and_separate
    outs = [tmp_path / "nav-I", tmp_path / "nav-III"]
    for o in outs:
        shutil.copytree(root / "fused" / o.name, o)
        for f in ("runs.csv", "runs.parquet", "summary.json"):
            (o / f).unlink()
    # as if killed: nav-I before its pretraining was saved, nav-III after one chunk
    shutil.rmtree(outs[0] / "pretrain")
    shutil.rmtree(outs[0] / "chunks")
    shutil.rmtree(outs[1] / "chunks" / "chunk_00001")
    kept = outs[1] / "chunks" / "chunk_00000"
    stamp = {p: p.stat().st_mtime_ns for p in kept.rglob("*") if p.is_file()}
    run_suites(
        [small_suite(n) for n in NAV], outs, chunk_size=CHUNK, config_overrides=CONFIG,
        progress=False, measure_latency=False,
    )  # fmt: skip
    assert stamp == {p: p.stat().st_mtime_ns for p in kept.rglob("*") if p.is_file()}
    for o in outs:
        _same_folder(root / "fused" / o.name, o)


def test_a_fused_folder_resumes_as_a_separate_run(fused_and_separate, tmp_path, small_suite):
    root, _, _ = fused_and_separate
    out = tmp_path / "nav-I"
    shutil.copytree(root / "fused" / "nav-I", out)
    shutil.rmtree(out / "chunks" / "chunk_00001")
    run_suite(
        small_suite("nav-I"), out, config_overrides=CONFIG, progress=False, measure_latency=False
    )  # the chunk size comes from the manifest
    _same_folder(root / "separate" / "nav-I", out)
