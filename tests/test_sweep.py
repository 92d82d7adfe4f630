"""Sweep engine: resume after kill -9, sharded == unsharded, damaged/incompatible folders,
CLI validation before compiling."""

import json
import os
import pathlib
import signal
import subprocess
import sys
import time

import jax
import numpy as np
import pandas as pd
import pytest

from irljax.sweep import CheckpointError, run_suite

ROOT = pathlib.Path(__file__).resolve().parent.parent
SMALL = dict(
    changes=2,
    seeds=2,
    iterations=6,
    pretrain_iterations=6,
    batch_episodes=4,
    methods=("random", "pretrained", "proposed"),
    profiles=("modern",),
    lr_grid=(),
)


def _env():
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    env.setdefault("JAX_PLATFORMS", "cpu")
    return env


@pytest.fixture(scope="module")
def small_run(tmp_path_factory, small_suite):
    out = tmp_path_factory.mktemp("sweep") / "nav-I"
    suite = small_suite("nav-I")
    res = run_suite(suite, out, chunk_size=4, progress=False, measure_latency=False)
    return suite, out, res


def test_outputs_and_tidy_results(small_run):
    suite, out, res = small_run
    assert res.avg_return.shape == (12, 6)
    df = pd.read_csv(out / "runs.csv")
    assert set(df.columns) >= {"suite", "method", "change", "seed", "iteration", "avg_return"}
    assert len(df) == 12 * 6 and set(df.method) == set(SMALL["methods"])
    summary = json.loads((out / "summary.json").read_text())
    assert summary["runs"] == 12 and summary["diverged_runs"] == 0
    # the package versions travel with the numbers: the manifest's and each session's
    from irljax.store import software_versions

    sw = software_versions()
    assert sw["jax"] == jax.__version__
    assert json.loads((out / "manifest.json").read_text())["software"] == sw
    assert [x["software"] for x in summary["sessions"]] == [sw]
    host = summary["host_seconds"]  # where the host's time went, per phase
    assert host["adapt"]["write"] > 0 and host["pretrain"]["write"] > 0  # 3 chunks, 1 tree
    assert host["adapt"]["load"] == 0  # nothing resumed
    for phase in host.values():
        steps = ("args", "dispatch", "fetch", "write")
        assert 0 <= sum(phase[k] for k in steps) <= phase["phase"]
    # common random numbers: random and pretrained differ only by their start
    a = df[(df.method == "random") & (df.change == 0) & (df.seed == 0)].avg_return.to_numpy()
    b = df[(df.method == "pretrained") & (df.change == 0) & (df.seed == 0)].avg_return.to_numpy()
    assert not np.allclose(a, b)


def test_random_alone_pretrains_nothing_and_runs_the_same_numbers(small_run, small_suite, tmp_path):
    # Random starts fresh and reuses nothing: a sweep of it alone skips pretraining, and
    # its runs (the same keys, the same first chunk) are the mixed sweep's, bit for bit
    _, out, _ = small_run
    alone = tmp_path / "random"
    run_suite(small_suite("nav-I", methods=("random",)), alone, chunk_size=4,
              progress=False, measure_latency=False)  # fmt: skip
    assert not list(alone.glob("pretrain*"))
    summary = json.loads((alone / "summary.json").read_text())
    assert summary["pretrain_iterations"] == {} and summary["pretrain_final_return_mean"] is None
    assert summary["pretrain_seconds_this_session"] == 0.0
    key = ["change", "seed", "iteration"]
    mixed = pd.read_csv(out / "runs.csv").query("method == 'random'").sort_values(key)
    one = pd.read_csv(alone / "runs.csv").sort_values(key)
    np.testing.assert_array_equal(one.avg_return.to_numpy(), mixed.avg_return.to_numpy())
    mixed_summary = json.loads((out / "summary.json").read_text())
    assert mixed_summary["pretrain_iterations"] == {"modern": 6}


def test_resume_recomputes_nothing(small_run):
    suite, out, res = small_run
    stamp = {p: p.stat().st_mtime_ns for p in (out / "chunks").rglob("*") if p.is_file()}
    res2 = run_suite(suite, out, progress=False, measure_latency=False)
    np.testing.assert_array_equal(res.avg_return, res2.avg_return)
    host = res2.summary["host_seconds"]["adapt"]
    assert host["load"] > 0 and host["write"] == host["fetch"] == 0  # all three resumed
    assert stamp == {p: p.stat().st_mtime_ns for p in (out / "chunks").rglob("*") if p.is_file()}


def test_nonfinite_pretraining_is_said_and_recorded(small_run, tmp_path, capsys):
    # a pretrained policy that is not finite makes every run started from it "diverged":
    # the sweep warns on stderr (also quiet), the summary says which, the report says why
    from irljax.report.tables import pretraining_lines
    from irljax.store import load_tree, save_tree

    suite, out, _ = small_run
    pre = load_tree(out / "pretrain", "pretrained policies")
    params = jax.tree.map(np.array, pre["params"])
    jax.tree.map(lambda x: x.__setitem__(1, np.nan), params)  # change 1's policy
    curve = np.array(pre["avg_return"])
    curve[1, 3] = np.nan  # one non-finite return in its last 10: not finite
    bad = tmp_path / "nav-I"
    save_tree(bad / "pretrain", {"params": params, "avg_return": curve})
    res = run_suite(suite, bad, chunk_size=4, progress=False, measure_latency=False)
    err = capsys.readouterr().err
    assert "1 of 2 pretrained policies of profile modern are not finite (changes 1;" in err
    assert "at iteration 3)" in err
    sm = json.loads((bad / "summary.json").read_text())
    assert sm["pretrain_nonfinite"] == [
        {"profile": "modern", "change": 1, "first_nonfinite_iteration": 3}
    ]
    assert sm["pretrain_nonfinite_policies"] == 1  # the count and the list: one rule
    # the finite policy's alone, overall and per profile (not the other's finite returns)
    alone = float(curve[0, -10:].mean())
    assert sm["pretrain_final_return_mean"] == pytest.approx(alone)
    assert sm["pretrain_final_return_by_profile"] == {"modern": pytest.approx(alone)}
    df = pd.read_csv(bad / "runs.csv").drop_duplicates(["method", "change", "seed"])
    diverged = set(df[df.diverged_run][["method", "change"]].itertuples(index=False, name=None))
    assert diverged == {("pretrained", 1), ("proposed", 1)}  # Random starts fresh
    assert res.summary["diverged_runs"] == 4
    (line,) = [x for x in pretraining_lines({"nav-I": sm}) if x]
    assert "1 pretrained policy is not finite (`modern`: 1, first non-finite return at " in line
    assert pretraining_lines({"nav-I": {**sm, "pretrain_nonfinite": []}}) == []


def test_incompatible_folder_is_an_error_and_untouched(small_run, small_suite):
    suite, out, _ = small_run
    before = (out / "manifest.json").read_text()
    other = small_suite("nav-I", iterations=7)
    with pytest.raises(CheckpointError, match="different run"):
        run_suite(other, out, progress=False, measure_latency=False)
    assert (out / "manifest.json").read_text() == before


def test_corrupt_chunk_is_a_clear_error(tmp_path, small_suite):
    suite = small_suite("nav-I", changes=1, seeds=1, methods=("pretrained",))
    out = tmp_path / "s"
    run_suite(suite, out, chunk_size=1, progress=False, measure_latency=False)
    files = [p for p in (out / "chunks" / "chunk_00000").rglob("*") if p.is_file()]
    for p in files:
        p.write_bytes(b"garbage")
    with pytest.raises(CheckpointError, match="damaged"):
        run_suite(suite, out, progress=False, measure_latency=False)
    assert all(p.read_bytes() == b"garbage" for p in files)  # nothing deleted or rewritten
    assert (out / "runs.csv").exists()


def test_killed_sweep_resumes_to_identical_results(tmp_path):
    args = [
        sys.executable,
        "-m",
        "irljax",
        "run",
        "nav-I",
        "--changes",
        "2",
        "--seeds",
        "2",
        "--iterations",
        "20",
        "--pretrain-iterations",
        "5",
        "--batch-episodes",
        "20",
        "--methods",
        "random,pretrained,proposed",
        "--profiles",
        "public-code",  # 12 runs, 6 chunks: the kill lands mid-sweep, in a third of the time
        "--chunk-size",
        "2",
        "--no-latency",
        "--quiet",
    ]
    killed = tmp_path / "killed"
    proc = subprocess.Popen(
        args + ["--out", str(killed)],
        env=_env(),
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    first = killed / "chunks" / "chunk_00000"
    deadline = time.time() + 300
    while not first.exists() and proc.poll() is None and time.time() < deadline:
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert first.exists(), "the sweep did not save a chunk before it was killed"
    done_before = {p.name for p in (killed / "chunks").iterdir() if p.name.startswith("chunk_")}
    assert not (killed / "runs.csv").exists(), "the sweep finished before the kill; test is void"
    stamp = first.stat().st_mtime_ns
    subprocess.run(
        args + ["--out", str(killed)], env=_env(), cwd=ROOT, check=True, capture_output=True
    )
    clean = tmp_path / "clean"
    subprocess.run(
        args + ["--out", str(clean)], env=_env(), cwd=ROOT, check=True, capture_output=True
    )
    assert first.stat().st_mtime_ns == stamp and len(done_before) >= 1
    a = pd.read_csv(killed / "runs.csv")
    b = pd.read_csv(clean / "runs.csv")
    pd.testing.assert_frame_equal(a, b)


SHARD_SCRIPT = r"""
import json, sys, jax, numpy as np
from irljax.suites import get_suite
from irljax.sweep import run_suite
assert len(jax.devices()) == 4, jax.devices()
s = get_suite("nav-II", changes=2, seeds=2, iterations=4, pretrain_iterations=4, batch_episodes=4,
              methods=("pretrained", "proposed", "prpg"), profiles=("paper", "modern"), lr_grid=())
a = run_suite(s, sys.argv[1] + "/four", chunk_size=4, progress=False, measure_latency=False)
# same per-device batch (1 run) on one device: the same program per device
b = run_suite(s, sys.argv[1] + "/one", chunk_size=1, progress=False, measure_latency=False,
              devices=jax.devices()[:1])
d = np.abs(a.avg_return - b.avg_return)
# the same runs compared with a shifted pairing: what a wrong run-to-device mapping gives
wrong = np.abs(a.avg_return - np.roll(b.avg_return, 1, axis=0))
print(json.dumps({"max_abs_diff": float(d.max()), "first_iter_diff": float(d[:, 0].max()),
                  "wrong_pairing_diff": float(wrong.mean()),
                  "devices": [a.summary["devices"], b.summary["devices"]]}))
"""


def test_sharded_over_4_cpu_devices_equals_unsharded(tmp_path):
    env = _env()
    env["XLA_FLAGS"] = "--xla_force_host_platform_device_count=4"
    out = subprocess.run(
        [sys.executable, "-c", SHARD_SCRIPT, str(tmp_path)],
        env=env,
        cwd=ROOT,
        check=True,
        capture_output=True,
        text=True,
    )
    res = json.loads(out.stdout.strip().splitlines()[-1])
    assert res["devices"] == [4, 1]
    # Each device runs the same runs as the unsharded program. The two programs are
    # compiled for different meshes and may round differently (seen: 1e-7 in pretrained
    # weights, growing through training), so: the first iteration agrees to float
    # precision, every run stays close, and far closer than a wrong pairing of runs.
    assert res["first_iter_diff"] < 1e-3, res
    assert res["max_abs_diff"] < 0.25, res
    assert res["wrong_pairing_diff"] > 10 * res["max_abs_diff"] / 4, res


@pytest.mark.parametrize(
    "argv, message",
    [
        (["bench", "--methods", "random,foo"], "unknown method"),
        (["bench", "--suites", "nav-IV"], "unknown suite"),
        (["bench", "--set", "learning_rate=0.1"], "unknown method parameter"),
        (["bench", "--config", "optimiser=sgd"], "unknown key"),
        (["bench", "--set", "adam=2"], "adam must be 0 or 1"),
        (["bench", "--set", "weight_kind=2.5"], "weight_kind must be an integer"),
        (["bench", "--profiles", "paper,papr"], "unknown profile"),
        (["bench", "--methods", "random,random"], "listed twice"),
        (["bench", "--seed", "99999999999999999999"], "seed must be"),
        (["bench", "--lr-grid", "0.1,x"], "--lr-grid"),
        (["bench", "--lr-methods", "iww"], "unknown lr_methods"),
        (["bench", "--methods", "random,pretrained", "--lr-methods", "iw"], "not among"),
        (["run", "nav-I", "--change", "25"], "out of range"),
        (["bench", "--config", "hidden=64"], "hidden must be"),
        (["bench", "--config", "learner=sgd"], "unknown learner"),
        (["bench", "--env-set", "goal_size=2"], "not fields of PointParams"),
        (["bench", "--env-set", "old.square_goal_test=1"], "a prefix must be one of prev, new"),
        (["bench", "--env-set", "new.goal_size=2"], "not fields of PointParams"),
        (["bench", "--changes", "100000000"], "host memory"),
    ],
)
def test_cli_rejects_bad_input_before_compiling(tmp_path, argv, message, capsys):
    from irljax.cli import main

    out = tmp_path / "never"
    rc = main(argv + ["--out", str(out)])
    assert rc == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_bench_scale_quick_on_a_cpu_paper_when_asked(monkeypatch):
    """`make bench` must finish on a CPU-only laptop: ``--scale auto`` is the quick
    configuration there unless a protocol option is given; an option given explicitly
    wins; ``--scale paper`` (or an accelerator) is the paper's."""
    import jax

    from irljax.cli import QUICK, _bench_scale, _suite_from_args, build_parser

    parse = build_parser().parse_args
    monkeypatch.setattr(jax, "default_backend", lambda: "cpu")
    args, scale = _bench_scale(parse(["bench"]))
    assert scale == "quick" and args.out == "results/navigation-quick"
    suite = _suite_from_args("nav-II", args)
    assert (suite.changes, suite.seeds, suite.iterations, suite.pretrain_iterations) == (
        2,
        2,
        30,
        60,
    )
    assert suite.methods == tuple(QUICK["methods"].split(",")) and suite.lr_grid == ()
    args, scale = _bench_scale(parse(["bench", "--scale", "quick", "--changes", "3"]))
    suite = _suite_from_args("nav-I", args)
    assert scale == "quick" and (suite.changes, suite.seeds, suite.iterations) == (3, 2, 30)
    # a protocol option given: the user configures the run, the rest stay the paper's
    args, scale = _bench_scale(parse(["bench", "--changes", "3", "--out", "x"]))
    suite = _suite_from_args("nav-I", args)
    assert scale == "paper" and args.out == "x" and (suite.changes, suite.seeds) == (3, 5)
    for argv, backend in ((["bench", "--scale", "paper"], "cpu"), (["bench"], "gpu")):
        monkeypatch.setattr(jax, "default_backend", lambda b=backend: b)
        args, scale = _bench_scale(parse(argv))
        suite = _suite_from_args("nav-II", args)
        assert scale == "paper" and args.out == "results/navigation"
        assert (suite.changes, suite.seeds, suite.iterations) == (20, 5, 500)


def test_pretraining_keeps_only_learner_overrides(small_suite):
    from irljax.sweep import method_table

    suite = small_suite("nav-I")
    methods, scratch = method_table(
        suite, {"relaxed_episodes": 50.0, "lr": 0.02, "reuse_prob": 1.0}
    )
    assert np.all(np.asarray(scratch.relaxed_episodes) == 0.0)
    assert np.all(np.asarray(scratch.reuse_prob) == 0.0)
    assert np.all(np.asarray(scratch.init_from_pretrained) == 0.0)
    np.testing.assert_allclose(np.asarray(scratch.lr), 0.02)
    np.testing.assert_allclose(np.asarray(methods.relaxed_episodes), 50.0)


def test_config_booleans_parse():
    from irljax.cli import _literal

    assert _literal("false") is False and _literal("True") is True
    assert _literal("(64, 64)") == (64, 64)


def test_lr_methods_pick_which_methods_the_lr_grid_runs():
    """``--lr-methods``: the grid runs the named methods only, at its rates beside their
    own (a per-method step: Pretrained at its lr, the authors' IW at a smaller one)."""
    from irljax.cli import _suite_from_args, build_parser
    from irljax.plan import variants

    argv = ["run", "reacher-I", "--profiles", "paper", "--methods", "pretrained,proposed-ref"]
    args = build_parser().parse_args(argv + ["--lr-grid", "0.005", "--lr-methods", "proposed-ref"])
    lrs = {v.label: v.values["lr"] for v in variants(_suite_from_args("reacher-I", args))}
    assert list(lrs) == ["pretrained", "proposed-ref", "proposed-ref@lr=0.005"]
    assert lrs["proposed-ref@lr=0.005"] == 0.005 and lrs["pretrained"] == lrs["proposed-ref"]
    # without the option the default methods (pretrained, iw) take the grid
    args = build_parser().parse_args(argv + ["--lr-grid", "0.005"])
    names = [v.label for v in variants(_suite_from_args("reacher-I", args))]
    assert names == ["pretrained", "proposed-ref", "pretrained@lr=0.005"]


def test_bench_writes_its_phase_timing(tmp_path, monkeypatch, capsys):
    """`irljax bench` writes timing.json into its results root: the wall seconds of
    every phase (issue 13: where a GPU pass's wall goes beyond compiles and suites),
    each non-negative, together no more than the total; the one line of it unless
    --quiet. A resumed bench (nothing left to compute) writes it again."""
    from irljax.cli import TIMING_FILE, main

    monkeypatch.setenv("IRLJAX_NO_CACHE", "1")  # no process-wide cache folder from a test
    monkeypatch.setenv("IRLJAX_FIGURE_PROCESSES", "1")  # bench's figure worker, started
    out = tmp_path / "bench"
    argv = ["bench", "--suites", "nav-I", "--profiles", "modern", "--changes", "1",
            "--seeds", "1", "--iterations", "2", "--pretrain-iterations", "2",
            "--batch-episodes", "2", "--methods", "random,pretrained,rwr1", "--lr-grid", "none",
            "--no-latency", "--out", str(out)]  # fmt: skip
    expected = {
        "imports", "init", "validate", "prepare", "compile_ahead", "suite nav-I",
        "write nav-I", "background write nav-I", "write wait", "report import",
        "report load", "report tables", "report figures", "other", "total",
    }  # fmt: skip
    for quiet in (True, False):
        assert main(argv + (["--quiet"] if quiet else [])) == 0
        assert (out / "fig5.png").is_file() and (out / "fig7.png").is_file()  # two: a worker
        timing = json.loads((out / TIMING_FILE).read_text())
        assert set(timing) == expected
        assert all(isinstance(v, float) and v >= 0 for v in timing.values()), timing
        # the writer's seconds ran beside other phases: not in the sum
        parts = sum(
            v for k, v in timing.items() if k != "total" and not k.startswith("background ")
        )
        assert parts <= timing["total"] + 0.01  # `other` is the rest, rounded
        assert timing["total"] > 0
        printed = [x for x in capsys.readouterr().out.splitlines() if "[bench] seconds:" in x]
        assert len(printed) == (0 if quiet else 1)
    assert "suite nav-I" in printed[0] and "total" in printed[0]
    assert not list(out.glob("*.tmp"))


def test_execution_order_runs_the_largest_group_first():
    """Groups run by runs x iterations, largest first (its files are then written while
    the smaller ones compute); ties keep the order given."""
    from types import SimpleNamespace as NS

    from irljax.sweep import execution_order

    def ready(runs, iterations):
        index = {"method": np.zeros(runs)}
        return NS(plan=NS(index=index, cfg=NS(iterations=iterations)))

    rs = [ready(10, 100), ready(10, 100), ready(10, 500), ready(5, 200), ready(10, 100)]
    groups = [NS(members=[0, 1]), NS(members=[2]), NS(members=[3]), NS(members=[4])]
    # work: 2000, 5000, 1000, 1000
    assert execution_order(groups, rs) == [1, 0, 2, 3]


def test_background_writer_finishes_every_write_and_raises_the_first_error(tmp_path):
    """The sweep's writer thread: a failing write does not stop the others, drain raises
    its error, and an error in the sweep itself (the with block) still lets the pending
    writes finish before the folders are released (what was computed is kept)."""
    import contextlib
    import threading

    from irljax.sweep import _Writer

    timings = {}
    gate = threading.Event()

    def write(path, text):
        gate.wait(5)
        path.write_text(text)

    def fail():
        raise OSError("disk full")

    w = _Writer(timings)
    w.submit("a", fail)
    w.submit("b", write, tmp_path / "b.txt", "b")
    assert not (tmp_path / "b.txt").exists()  # still pending: it runs beside the caller
    gate.set()
    with pytest.raises(OSError, match="disk full"):
        w.drain()
    assert (tmp_path / "b.txt").read_text() == "b"
    assert "background write b" in timings and "write wait" in timings
    w.close()

    gate.clear()
    with pytest.raises(RuntimeError, match="the next suite failed"):
        with contextlib.closing(_Writer({})) as w2:
            w2.submit("c", write, tmp_path / "c.txt", "c")
            threading.Timer(0.2, gate.set).start()
            raise RuntimeError("the next suite failed")
    assert (tmp_path / "c.txt").read_text() == "c"
