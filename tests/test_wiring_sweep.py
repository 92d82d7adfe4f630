"""Wiring tests of the sweep engine (issue 10): runs.csv's (change, seed) columns on a
NON-square grid, common random numbers, one run recomputed alone, resumed chunks that
must be refused (wrong shape with a valid checksum; flipped bytes), and the IW
smoothness schedule (u grows by du), which shares the single-run program."""

import shutil

import jax
import numpy as np
import pandas as pd
import pytest

from irljax import make_method
from irljax.suites import get_suite
from irljax.sweep import (
    CheckpointError,
    adapt_keys,
    load_tree,
    method_table,
    profile_change_params,
    run_suite,
    save_tree,
    train_config,
)
from irljax.train import init_policy, init_policy_shapes, make_adapt

# 3 changes x 2 seeds: a swap of the two columns cannot go unnoticed
SUITE = dict(
    changes=3,
    seeds=2,
    # 6 runs x 100 iterations per chunk: each field is too big for orbax to inline it in
    # a (CRC-checked) index node, so it lands in a data file that nothing else checks
    iterations=100,
    pretrain_iterations=3,
    batch_episodes=4,
    methods=("random", "scratch"),  # the same numbers: identical runs under common keys
    profiles=("modern",),
    lr_grid=(),
)
CONFIG = {"horizon": 10, "hidden": (8,)}
CHUNK = 6


def _run(suite, out):
    return run_suite(
        suite,
        out,
        chunk_size=CHUNK,
        config_overrides=CONFIG,
        progress=False,
        measure_latency=False,
    )


@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    suite = get_suite("nav-I", **SUITE)
    out = tmp_path_factory.mktemp("wiring") / "nav-I"
    res = _run(suite, out)
    return suite, out, res, pd.read_csv(out / "runs.csv")


def _rows(df, method, change, seed):
    sel = df[(df.method == method) & (df.change == change) & (df.seed == seed)]
    return sel.sort_values("iteration").avg_return.to_numpy()


def test_csv_rows_match_the_results_by_change_and_seed(swept):
    suite, _, res, df = swept
    assert sorted(df.change.unique()) == [0, 1, 2]
    assert sorted(df.seed.unique()) == [0, 1]
    assert sorted(set(res.index["change"])) == [0, 1, 2]
    assert sorted(set(res.index["seed"])) == [0, 1]
    assert res.avg_return.shape == (2 * 3 * 2, SUITE["iterations"])
    assert len(df.groupby(["method", "change", "seed"])) == 12
    for i in range(res.avg_return.shape[0]):
        label = res.labels[res.index["method"][i]][1]
        got = _rows(df, label, res.index["change"][i], res.index["seed"][i])
        np.testing.assert_allclose(got, res.avg_return[i], rtol=1e-4, atol=1e-6)


def test_common_random_numbers_pair_runs_by_change_and_seed(swept):
    _, _, _, df = swept
    pairs = [(c, s) for c in range(3) for s in range(2)]
    curves = {}
    for c, s in pairs:
        a, b = _rows(df, "random", c, s), _rows(df, "scratch", c, s)
        np.testing.assert_array_equal(a, b)  # the same numbers, the same key: one run
        curves[c, s] = a
    # every (change, seed) is a different run
    for i, p in enumerate(pairs):
        for q in pairs[i + 1 :]:
            assert not np.allclose(curves[p], curves[q]), (p, q)


@pytest.fixture(scope="module")
def single_run(swept):
    """One run of the suite's adaptation program, compiled once: (adapt, config, the
    new env params [changes], the suite's stacked methods)."""
    suite = swept[0]
    cfg = train_config(suite, **CONFIG)
    _, new = profile_change_params(suite)  # one profile: row = change
    methods, _ = method_table(suite)
    return jax.jit(make_adapt(cfg)), cfg, new, methods


def test_a_run_recomputed_alone_matches_its_row(swept, single_run):
    """(change, seed) in runs.csv names the env change and the key the run used."""
    suite, _, _, df = swept
    adapt, cfg, new, methods = single_run
    random = jax.tree.map(lambda x: x[0], methods)
    dummy = init_policy_shapes(cfg)
    for c, s in [(2, 1), (1, 0)]:
        key = adapt_keys(suite, np.array([c]), np.array([s]))[0]
        _, met = adapt(key, jax.tree.map(lambda x, c=c: x[c], new), dummy, random)
        # the first iterations: a batched and a single-run program may round differently,
        # and training amplifies that (seen here: 1e-6 after 100 iterations on CPU)
        mine = np.asarray(met.avg_return)[:10]
        np.testing.assert_allclose(_rows(df, "random", c, s)[:10], mine, rtol=1e-3, atol=1e-4)
        for c2 in range(3):
            for s2 in range(2):
                if (c2, s2) != (c, s):
                    assert not np.allclose(_rows(df, "random", c2, s2)[:10], mine, rtol=1e-3)


def test_du_moves_the_iw_weights_towards_one(single_run):
    """u = u0 + n du at iteration n (eq. 12): a huge du makes the weights uniform from
    iteration 1 on, du = 0 keeps them spread."""
    adapt, cfg, new, _ = single_run
    theta = init_policy(cfg, jax.random.key(0))
    p = jax.tree.map(lambda x: x[0], new)
    w = {}
    for du in (0.0, 1e6):
        _, met = adapt(jax.random.key(1), p, theta, make_method("iw", u0=1.0, du=du))
        w[du] = np.asarray(met.mean_weight_max)[:10]
    assert w[0.0][0] == pytest.approx(w[1e6][0]) and w[0.0][0] > 1.005, w  # both u0
    assert np.all(w[0.0][1:] > 1.005), w
    assert np.all(np.abs(w[1e6][1:] - 1.0) < 1e-4), w


def _copy(swept, tmp_path):
    suite, out, res, _ = swept
    dst = tmp_path / "copy"
    shutil.copytree(out, dst)
    return suite, dst, res


@pytest.mark.parametrize("damage", ["fewer_iterations", "extra_run", "missing_field"])
def test_resumed_chunk_of_the_wrong_shape_is_refused(swept, tmp_path, damage):
    suite, out, _ = _copy(swept, tmp_path)
    path = out / "chunks" / "chunk_00000"
    tree = load_tree(path, "chunk 0")
    if damage == "fewer_iterations":
        bad = {k: np.asarray(v)[:, :-1] for k, v in tree.items()}
    elif damage == "extra_run":
        bad = {k: np.concatenate([np.asarray(v), np.asarray(v)[:1]]) for k, v in tree.items()}
    else:
        bad = {k: np.asarray(v) for k, v in tree.items() if k != "avg_return"}
    shutil.rmtree(path)
    save_tree(path, bad)  # a valid checksum: only the shape check can refuse it
    load_tree(path, "chunk 0")
    csv = (out / "runs.csv").read_bytes()
    with pytest.raises(CheckpointError, match="chunk 0 .*wrong shape"):
        _run(suite, out)
    assert (out / "runs.csv").read_bytes() == csv


def test_flipped_bytes_in_a_chunk_fail_the_checksum(swept, tmp_path):
    import orbax.checkpoint as ocp

    suite, out, res = _copy(swept, tmp_path)
    chunk = out / "chunks" / "chunk_00000"
    # the largest file of the checkpoint holds the arrays' bytes
    data = max((p for p in chunk.rglob("*") if p.is_file()), key=lambda p: p.stat().st_size)
    b = bytearray(data.read_bytes())
    mid = len(b) // 2
    b[mid : mid + 8] = bytes(x ^ 0x5A for x in b[mid : mid + 8])
    data.write_bytes(bytes(b))
    try:  # does the storage layer alone notice? (it does not, for orbax's data files)
        ocp.PyTreeCheckpointer().restore(chunk.resolve())
        match = "chunk 0 at .* fails its checksum"
    except Exception:
        match = "cannot read chunk 0"
    csv = (out / "runs.csv").read_bytes()
    with pytest.raises(CheckpointError, match=match):
        _run(suite, out)
    assert (out / "runs.csv").read_bytes() == csv  # the existing results are kept
    assert data.read_bytes() == bytes(b)  # and the damaged chunk is left as it was
