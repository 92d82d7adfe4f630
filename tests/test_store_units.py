"""Fast checks of the sweep's persistence (irljax.store) on tiny trees and a stand-in
plan: checksums, the manifest, the lock, the tidy table and the summary's sessions.
What ``make mutate`` runs store.py's mutants against (no training, no sweep)."""

import json
import os
import subprocess
import sys
import threading
import types

import numpy as np
import pandas as pd
import pytest

from irljax import store as S


def _tree():
    return {
        "a": np.arange(6, dtype=np.float32).reshape(2, 3),
        "b": {"c": np.array([4, 5], np.int32)},
    }


# -- checksums and checkpoints ------------------------------------------------------
def test_tree_digest_sees_values_dtypes_shapes_and_paths():
    d = S.tree_digest(_tree())
    assert d.dtype == np.uint8 and d.shape == (32,)
    assert np.array_equal(d, S.tree_digest(_tree()))
    changed = [
        {**_tree(), "a": _tree()["a"] + 1},  # a value
        {**_tree(), "a": _tree()["a"].astype(np.float64)},  # a dtype
        {**_tree(), "a": _tree()["a"].reshape(3, 2)},  # a shape, same bytes
        {"z": _tree()["a"], "b": _tree()["b"]},  # a path, same leaves
    ]
    for t in changed:
        assert not np.array_equal(d, S.tree_digest(t))


def test_save_and_load_round_trip_and_refuse_altered_data(tmp_path):
    S.save_tree(tmp_path / "ok", _tree())
    assert S.exists(tmp_path / "ok") and not S.exists(tmp_path / "missing")
    back = S.load_tree(tmp_path / "ok", "test tree")
    assert S.CHECKSUM_KEY not in back
    np.testing.assert_array_equal(back["a"], _tree()["a"])
    np.testing.assert_array_equal(back["b"]["c"], [4, 5])
    # data whose stored checksum does not match (as if bytes flipped on disk)
    bad = {**_tree(), S.CHECKSUM_KEY: np.zeros(32, np.uint8)}
    S._checkpointer().save((tmp_path / "bad").resolve(), bad)
    with pytest.raises(S.CheckpointError, match="test tree at .*bad fails its checksum"):
        S.load_tree(tmp_path / "bad", "test tree")
    S._checkpointer().save((tmp_path / "none").resolve(), _tree())  # no checksum at all
    with pytest.raises(S.CheckpointError, match="fails its checksum"):
        S.load_tree(tmp_path / "none", "test tree")
    (tmp_path / "junk").mkdir()
    with pytest.raises(S.CheckpointError, match="cannot read test tree at .*junk"):
        S.load_tree(tmp_path / "junk", "test tree")


# -- the manifest ---------------------------------------------------------------------
def _manifest(**kw):
    m = {
        "format": S.FORMAT_VERSION,
        "code_version": "0+abc",
        "suite": {"name": "nav-I", "changes": 3},
        "config": {"iterations": 10, "hidden": [8, 8]},
        "method_overrides": {},
        "env_overrides": {},
        "chunk_size": 4,
    }
    m.update(kw)
    return m


def test_manifest_for_records_everything_a_resume_must_match():
    import dataclasses

    @dataclasses.dataclass
    class Cfg:
        iterations: int = 10

    m = S.manifest_for(Cfg(), Cfg(iterations=3), None, 7, None)
    assert m["format"] == S.FORMAT_VERSION and m["chunk_size"] == 7
    assert m["suite"] == {"iterations": 10} and m["config"] == {"iterations": 3}
    assert m["method_overrides"] == {} and m["env_overrides"] == {}
    assert m["code_version"] == S.code_version()
    m = S.manifest_for(Cfg(), Cfg(), {"lr": 0.1}, 7, {"goal_test": 1.0})
    assert m["method_overrides"] == {"lr": 0.1} and m["env_overrides"] == {"goal_test": 1.0}


def test_software_versions_and_a_resume_under_other_versions_warns(tmp_path, capsys, monkeypatch):
    import dataclasses
    import platform

    import jax

    sw = S.software_versions()
    assert set(sw) >= {"python", "cpu", *S.SOFTWARE}
    assert f"({platform.machine()}" in sw["cpu"] and sw["cpu"] == S.host_cpu()
    assert sw["python"] == platform.python_version() and sw["jax"] == jax.__version__
    assert sw["numpy"] == np.__version__
    cfg = dataclasses.make_dataclass("Cfg", [("iterations", int, 1)])()
    assert S.manifest_for(cfg, cfg, None, 1)["software"] == sw
    out = tmp_path / "run"
    S.check_or_write_manifest(out, _manifest(software=sw))
    S.check_or_write_manifest(out, _manifest(software=sw))  # the same versions: silent
    assert capsys.readouterr().err == ""
    # other versions resume (a folder may move between machines), but say which moved
    old = S.check_or_write_manifest(out, _manifest(software={**sw, "mujoco": "0.0.1"}))
    assert old["software"] == sw  # the folder's record is kept
    err = capsys.readouterr().err
    assert f"mujoco {sw['mujoco']} -> 0.0.1" in err and "jax " not in err
    # a folder written before versions were recorded: nothing to compare
    legacy = tmp_path / "legacy"
    S.check_or_write_manifest(legacy, _manifest())
    S.check_or_write_manifest(legacy, _manifest(software=sw))
    assert capsys.readouterr().err == ""
    assert S.software_differences({"a": "1"}, {"a": "1", "b": "2"}) == ["b ? -> 2"]
    # XLA flags change the compiled kernels (e.g. --xla_cpu_max_isa): recorded when set
    monkeypatch.setenv("XLA_FLAGS", "--xla_cpu_max_isa=AVX2")
    assert S.software_versions() == {**sw, "XLA_FLAGS": "--xla_cpu_max_isa=AVX2"}
    monkeypatch.delenv("XLA_FLAGS")
    assert "XLA_FLAGS" not in S.software_versions()


def test_code_version_is_the_package_version_and_a_source_hash():
    import irljax

    v = S.code_version()
    version, digest = v.split("+")
    assert version == irljax.__version__ and len(digest) == 12
    int(digest, 16)
    assert S.code_version() == v


def test_diff_paths_names_each_differing_field():
    a = {"x": 1, "y": {"z": [1, 2], "w": "s"}, "only_a": 0}
    b = {"x": 1, "y": {"z": (1, 3), "w": "s"}, "only_b": 0}
    assert S._diff_paths(a, b) == [
        ("only_a", 0, None),
        ("only_b", None, 0),
        ("y.z", [1, 2], [1, 3]),
    ]
    assert S._diff_paths({"t": (1, 2)}, {"t": [1, 2]}) == []  # as JSON they are equal


def test_check_or_write_manifest_new_same_different_and_damaged(tmp_path):
    out = tmp_path / "run"
    written = S.check_or_write_manifest(out, _manifest())
    assert written == _manifest() and json.loads((out / "manifest.json").read_text()) == written
    assert not list(out.glob("*.tmp"))
    # the same run resumes (chunk size is not part of the match: the caller checks it)
    assert S.check_or_write_manifest(out, _manifest(chunk_size=9))["chunk_size"] == 4
    with pytest.raises(S.CheckpointError, match=r"config\.iterations: folder has 10, this run 11"):
        S.check_or_write_manifest(out, _manifest(config={"iterations": 11, "hidden": [8, 8]}))
    for key in ("format", "code_version", "suite", "method_overrides", "env_overrides"):
        with pytest.raises(S.CheckpointError, match=f"{key}"):
            S.check_or_write_manifest(out, _manifest(**{key: {"changed": 1}}))
    (out / "manifest.json").write_text("{not json")
    with pytest.raises(S.CheckpointError, match="not valid JSON"):
        S.check_or_write_manifest(out, _manifest())


def test_recorded_chunk_size(tmp_path):
    assert S.recorded_chunk_size(tmp_path) is None
    (tmp_path / "manifest.json").write_text(json.dumps(_manifest(chunk_size=7)))
    assert S.recorded_chunk_size(tmp_path) == 7
    (tmp_path / "manifest.json").write_text("{")
    assert S.recorded_chunk_size(tmp_path) is None


# -- the lock -----------------------------------------------------------------------
def _other_process_locks(path) -> bool:
    """Whether another process can take the lock file ``path`` now."""
    code = (
        "import fcntl, sys; f = open(sys.argv[1], 'a')\n"
        "try:\n    fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB); print('took')\n"
        "except OSError:\n    print('busy')"
    )
    out = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True, text=True)
    return out.stdout.strip() == "took"


def test_lock_is_exclusive_re_entrant_and_released(tmp_path):
    out = tmp_path / "new" / "folder"
    with S._lock(out):
        assert (out / ".lock").exists()
        assert not _other_process_locks(out / ".lock")  # exclusive between processes
        with S._lock(out / "." / ""):  # the same folder again, in this process: re-entered
            assert not _other_process_locks(out / ".lock")
        assert not _other_process_locks(out / ".lock")  # the outer hold remains
        errors = []  # another thread of this process is a second writer too

        def other_thread():
            try:
                with S._lock(out):
                    pass
            except S.CheckpointError as e:
                errors.append(e)

        t = threading.Thread(target=other_thread)
        t.start()
        t.join()
        assert len(errors) == 1 and "being written by another" in str(errors[0])
    assert not S._HELD  # released on the last exit,
    assert not out.exists()  # and the folder it made, with nothing written, is gone
    assert (tmp_path / "new").is_dir()  # (only the folder itself)
    with S._lock(out):
        (out / "runs.csv").write_text("kept")
        assert not _other_process_locks(out / ".lock")
    assert sorted(p.name for p in out.iterdir()) == ["runs.csv"]  # what was written stays
    (out / "runs.csv").unlink()
    with S._lock(out):
        pass
    assert out.is_dir() and not any(out.iterdir())  # a folder it did not make stays


def test_lock_takes_the_file_at_the_path_not_one_removed_meanwhile(tmp_path, monkeypatch):
    """A holder that finishes removes the lock file. A process that opened the old file
    just before must not hold that one (a third process would lock the new file and
    write too): it checks, once locked, that its file is still the one at the path."""
    import builtins

    out, opened = tmp_path / "f", []
    out.mkdir()
    (out / ".lock").write_text("")

    def open_then_holder_finishes(path, mode="r", *a, **k):
        f = builtins.open(path, mode, *a, **k)
        if not opened:  # the first open: the file is replaced before it is locked
            os.unlink(path)
            builtins.open(path, "a").close()
        opened.append(path)
        return f

    monkeypatch.setattr(S, "open", open_then_holder_finishes, raising=False)
    with S._lock(out):
        held = S._HELD[str((out / ".lock").resolve())][0]
        assert os.path.samestat(os.fstat(held.fileno()), os.stat(out / ".lock"))
        assert len(opened) == 2  # the stale file was let go and the new one taken
        assert not _other_process_locks(out / ".lock")


# -- outputs --------------------------------------------------------------------------
def _plan():
    """2 variants x 3 changes x 2 seeds, 4 iterations (non-square on purpose)."""
    V, C, Sd, J = 2, 3, 2, 4
    vi, ci, si = (x.ravel() for x in np.meshgrid(range(V), range(C), range(Sd), indexing="ij"))
    variants = [
        types.SimpleNamespace(profile="paper", label="proposed"),
        types.SimpleNamespace(profile="modern", label="iw@lr=0.02"),
    ]
    plan = types.SimpleNamespace(
        suite=types.SimpleNamespace(name="nav-I", env="nav-I"),
        variants=variants,
        index={"method": vi, "change": ci, "seed": si},
    )
    R = V * C * Sd
    run = np.arange(R, dtype=np.float32)[:, None]
    it = np.arange(J, dtype=np.float32)[None, :]
    finite = np.ones((R, J), bool)
    finite[5, 2] = False
    gathered = {
        "avg_return": run * 100 + it,  # encodes (run, iteration)
        "behaviour_return": -(run * 100 + it),
        "behaviour": np.tile(np.int8([1, 1, 0, 0]), (R, 1)),
        "grad_norm": run + 0.5 + 0 * it,
        "ess": 2.0 + 0 * run + it,
        "finite": finite,
    }
    return plan, gathered, R, J


def test_tidy_frame_rows_match_runs_and_iterations():
    plan, gathered, R, J = _plan()
    df = S.tidy_frame(plan, gathered)
    assert len(df) == R * J
    assert list(df.columns) == [
        "suite", "env", "profile", "method", "change", "seed", "iteration", "avg_return",
        "behaviour_return", "behaviour", "grad_norm", "ess", "finite", "diverged_run",
    ]  # fmt: skip
    run = (df["avg_return"] // 100).astype(int).to_numpy()
    np.testing.assert_array_equal(df["iteration"], df["avg_return"] % 100)
    np.testing.assert_array_equal(df["change"], plan.index["change"][run])
    np.testing.assert_array_equal(df["seed"], plan.index["seed"][run])
    assert set(df[run < 6]["method"]) == {"proposed"} and set(df[run < 6]["profile"]) == {"paper"}
    assert set(df[run >= 6]["method"]) == {"iw@lr=0.02"}
    assert set(df[run >= 6]["profile"]) == {"modern"}
    np.testing.assert_array_equal(df["behaviour_return"], -df["avg_return"])
    np.testing.assert_array_equal(df["grad_norm"], run + 0.5)
    np.testing.assert_array_equal(df["ess"], 2.0 + df["iteration"])
    np.testing.assert_array_equal(df["behaviour"], np.where(df["iteration"] < 2, 1, 0))
    assert df["suite"].eq("nav-I").all() and df["env"].eq("nav-I").all()
    assert not df["finite"][(run == 5) & (df["iteration"] == 2)].any()
    assert df["finite"].sum() == R * J - 1
    np.testing.assert_array_equal(df["diverged_run"], run == 5)  # the whole run


def test_write_tidy_csv_and_parquet(tmp_path):
    plan, gathered, R, J = _plan()
    S.write_tidy(tmp_path / "runs.csv", plan, gathered)
    csv = pd.read_csv(tmp_path / "runs.csv")
    pq = pd.read_parquet(tmp_path / "runs.parquet")
    assert len(csv) == len(pq) == R * J
    np.testing.assert_allclose(csv["avg_return"], gathered["avg_return"].ravel())
    np.testing.assert_allclose(pq["avg_return"], gathered["avg_return"].ravel())
    assert not list(tmp_path.glob("*.tmp"))


def test_write_tidy_csv_keeps_four_decimals_above_100(tmp_path):
    """A return of -127.9432 keeps its 4th decimal in runs.csv (``%.5g`` wrote -127.94), so
    tables recomputed from the csv agree with runs.parquet to 1e-4."""
    plan, gathered, R, J = _plan()
    gathered = dict(gathered, avg_return=np.float32(-127.94321) - gathered["avg_return"] / 7)
    S.write_tidy(tmp_path / "runs.csv", plan, gathered)
    csv = pd.read_csv(tmp_path / "runs.csv")
    np.testing.assert_allclose(csv["avg_return"], gathered["avg_return"].ravel(), rtol=0, atol=1e-4)


def _to_csv_bytes(df, path):
    df.to_csv(path, index=False, float_format=S.CSV_FLOAT_FORMAT)
    return path.read_bytes()


def test_write_csv_prints_the_bytes_pandas_prints(tmp_path):
    """store.write_csv (the fast runs.csv writer) against DataFrame.to_csv, byte for
    byte: NaN (an empty field), infinities, -0, large and tiny floats, float32 and
    float64, negative and large ints, small counts, booleans, text; rows beyond one
    block; and the frames it hands to pandas (text that needs quoting, an empty field,
    missing text, nullable ints, one column, an empty frame)."""
    rng = np.random.default_rng(3)
    n = 1_003
    f32 = (rng.normal(0, 1, n) * 10.0 ** rng.integers(-9, 12, n)).astype(np.float32)
    f32[:8] = [np.nan, np.inf, -np.inf, -0.0, 0.0, 1e-5, 123456789.0, -127.94321]
    df = pd.DataFrame({
        "suite": "nav-I",
        "method": np.where(rng.random(n) < 0.5, "iw@lr=0.02", "proposed"),
        "change": rng.integers(0, 20, n),
        "neg": rng.integers(-(10**12), 10**12, n),
        "iteration": np.arange(n) % 500,
        "ret": f32,
        "f64": rng.normal(0, 1e3, n),
        "nan64": np.where(rng.random(n) < 0.1, np.nan, rng.normal(size=n)),
        "behaviour": rng.integers(0, 2, n).astype(np.int8),
        "finite": rng.random(n) < 0.9,
        "u8": rng.integers(0, 255, n).astype(np.uint8),
    })  # fmt: skip
    want = _to_csv_bytes(df, tmp_path / "b.csv")
    for block in (100, 10_000):  # rows in several blocks, and in one
        assert S.write_csv(df, tmp_path / "a.csv", block=block) is None
        assert (tmp_path / "a.csv").read_bytes() == want
    odd = [
        df.assign(method=np.where(df["change"] < 3, "a,b", "x")),  # quoting
        df.assign(method=np.where(df["change"] < 3, 'say "x"', "x")),
        df.assign(method=np.where(df["change"] < 3, "", "x")),  # an empty field
        df.assign(method=np.where(df["change"] < 3, None, "x")),  # missing text
        df.assign(change=pd.array(df["change"], dtype="Int64")),  # nullable ints
        df[["ret"]],  # one column: a NaN row prints as ""
        df.iloc[:0],  # the header alone
        df.rename(columns={"ret": "r,et"}),
    ]
    for i, d in enumerate(odd):
        S.write_csv(d, tmp_path / f"odd{i}.csv")
        assert (tmp_path / f"odd{i}.csv").read_bytes() == _to_csv_bytes(d, tmp_path / "b.csv"), i


def test_write_tidy_csv_is_what_pandas_writes(tmp_path):
    plan, gathered, R, J = _plan()
    gathered = dict(
        gathered, avg_return=np.where(gathered["finite"], gathered["avg_return"], np.nan)
    )
    S.write_tidy(tmp_path / "runs.csv", plan, gathered)
    want = _to_csv_bytes(S.tidy_frame(plan, gathered), tmp_path / "pandas.csv")
    assert (tmp_path / "runs.csv").read_bytes() == want


def test_write_json_atomic(tmp_path):
    S.write_json(tmp_path / "s.json", {"a": [1, 2]})
    assert json.loads((tmp_path / "s.json").read_text()) == {"a": [1, 2]}
    assert (tmp_path / "s.json").read_text().startswith('{\n  "a"')  # indented
    assert not list(tmp_path.glob("*.tmp"))


def test_add_session_accumulates_over_resumes(tmp_path):
    path = tmp_path / "summary.json"
    s = S.add_session({}, path, 10.0, 4.0, 8, 2.0)
    assert s["sessions"] == [
        {"wall_seconds": 10.0, "compute_seconds": 4.0, "runs": 8, "software": S.software_versions()}
    ]
    S.write_json(path, s)
    s = S.add_session({}, path, 3.0, 1.0, 2, 0.0)
    assert len(s["sessions"]) == 2
    assert s["wall_seconds_all_sessions"] == 13.0 and s["compute_seconds_all_sessions"] == 5.0
    S.write_json(path, s)
    # a session that computed nothing (everything resumed) adds none
    s = S.add_session({}, path, 1.0, 0.0, 0, 0.0)
    assert len(s["sessions"]) == 2 and s["wall_seconds_all_sessions"] == 13.0
    # pretraining alone counts as computing
    assert len(S.add_session({}, path, 1.0, 0.0, 0, 5.0)["sessions"]) == 3
    path.write_text("{")
    s = S.add_session({"x": 1}, path, 1.0, 0.5, 1, 0.0)
    assert s["x"] == 1 and s["sessions"] == [
        {"wall_seconds": 1.0, "compute_seconds": 0.5, "runs": 1, "software": S.software_versions()}
    ]


# -- what the first mutation run of store.py found untested -----------------------------
def test_code_version_hashes_code_and_assets_not_comments_report_or_caches(tmp_path, monkeypatch):
    root = tmp_path / "src"
    files = {
        "irljax/a.py": "x = 1\n",
        "irljax/report/r.py": "y = 1\n",
        "irljax/cli.py": "z = 1\n",
        "irljax/render_run.py": "u = 1\n",
        "irljax/__pycache__/c.py": "w = 1\n",
        "envs/b.py": "v = 1\n",
        "envs/assets/m.xml": "<mujoco/>",
    }
    for rel, text in files.items():
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        (root / rel).write_text(text)
    monkeypatch.setattr(S, "__file__", str(root / "irljax" / "store.py"))
    base = S.code_version()

    def after(rel, text):
        old = (root / rel).read_text()
        (root / rel).write_text(text)
        v = S.code_version()
        (root / rel).write_text(old)
        assert S.code_version() == base
        return v

    assert after("irljax/a.py", "x = 2\n") != base
    assert after("envs/b.py", "v = 2\n") != base
    assert after("envs/assets/m.xml", "<mujoco model='m'/>") != base
    assert after("irljax/a.py", "x = 1  # a comment\n\n") == base  # parsed, not bytes
    assert after("irljax/report/r.py", "y = 2\n") == base
    assert after("irljax/cli.py", "z = 2\n") == base
    assert after("irljax/render_run.py", "u = 2\n") == base  # pictures, not results
    assert after("irljax/__pycache__/c.py", "w = 2\n") == base
    # a renamed file changes the hash even with the same contents
    (root / "irljax/a.py").rename(root / "irljax/b.py")
    assert S.code_version() != base


def test_manifest_json_holds_non_json_values_as_text(tmp_path):
    import pathlib

    m = _manifest(config={"iterations": 10, "hidden": [8, 8], "path": pathlib.Path("p")})
    out = tmp_path / "a" / "b"  # parents are created
    S.check_or_write_manifest(out, m)
    text = (out / "manifest.json").read_text()
    assert text.startswith('{\n  "format"') and json.loads(text)["config"]["path"] == "p"
    # the stored text matches the live value it came from
    assert S._diff_paths({"p": pathlib.Path("p")}, {"p": "p"}) == []
    S.check_or_write_manifest(out, m)


def test_manifest_in_an_existing_empty_folder(tmp_path):
    S.check_or_write_manifest(tmp_path, _manifest())
    assert S.recorded_chunk_size(tmp_path) == 4


def test_manifest_mismatch_lists_up_to_eight_fields(tmp_path):
    config = {f"f{i}": i for i in range(9)}
    S.check_or_write_manifest(tmp_path, _manifest(config=config))
    other = {k: v + 1 for k, v in config.items()}
    with pytest.raises(S.CheckpointError) as e:
        S.check_or_write_manifest(tmp_path, _manifest(config=other))
    msg = str(e.value)
    assert "config.f0: folder has 0, this run 1; config.f1: folder has 1" in msg
    assert "config.f7" in msg and "config.f8" not in msg


def test_add_session_to_a_summary_without_sessions(tmp_path):
    path = tmp_path / "summary.json"
    S.write_json(path, {"suite": "nav-I"})  # written before sessions were recorded
    s = S.add_session({}, path, 2.0, 1.0, 3, 0.0)
    assert s["sessions"] == [
        {"wall_seconds": 2.0, "compute_seconds": 1.0, "runs": 3, "software": S.software_versions()}
    ]


def test_load_tree_refuses_a_tree_that_is_not_a_dict(tmp_path):
    S._checkpointer().save((tmp_path / "list").resolve(), [np.zeros(2), np.ones(2)])
    with pytest.raises(S.CheckpointError, match="fails its checksum"):
        S.load_tree(tmp_path / "list", "test tree")


def test_runs_csv_has_exactly_the_tidy_columns(tmp_path):
    plan, gathered, R, J = _plan()
    S.write_tidy(tmp_path / "runs.csv", plan, gathered)
    cols = list(S.tidy_frame(plan, gathered).columns)
    assert list(pd.read_csv(tmp_path / "runs.csv").columns) == cols
    assert list(pd.read_parquet(tmp_path / "runs.parquet").columns) == cols


def test_save_tree_round_trips_numeric_scalars(tmp_path):
    tree = {"f": np.float32(1.5), "i": np.int32(4), "p": 7, "a": np.arange(3)}
    S.save_tree(tmp_path / "t", tree)
    back = S.load_tree(tmp_path / "t", "scalars")
    assert float(back["f"]) == 1.5 and int(back["i"]) == 4 and int(back["p"]) == 7
    assert np.asarray(back["f"]).dtype == np.float32
    np.testing.assert_array_equal(back["a"], np.arange(3))
