"""The chunk loop (``irljax.sharding._chunked``): one chunk in flight while the previous
one is fetched and written, results in order, no finished chunk lost on a failure."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import irljax.sharding as SH
from irljax.store import exists, save_tree


@pytest.fixture
def loop(monkeypatch):
    """The chunk loop on a toy program, with every dispatch and fetch logged."""
    events = []
    mesh = SH.make_mesh()
    program = SH.sharded_vmap(lambda x: {"y": 2.0 * x + 1.0}, mesh)
    fetch = SH.to_host

    def to_host(tree):
        events.append(f"fetch {int(np.asarray(tree['y'])[0] - 1) // 2 // 2}")
        return fetch(tree)

    monkeypatch.setattr(SH, "to_host", to_host)
    state = {"fail_at": None, "args_fail_at": None}

    def fn(x):
        i = int(np.asarray(x)[0]) // 2  # chunk index (chunks of 2 items)
        if i == state["fail_at"]:
            raise RuntimeError(f"chunk {i} failed")
        events.append(f"call {i}")
        return program(x)

    def run(tmp_path, n=5, chunk=2):
        def args_for(sel):
            if int(sel[0]) // 2 == state["args_fail_at"]:
                raise KeyboardInterrupt  # e.g. Ctrl-C while the next chunk's args are built
            return (np.asarray(sel, np.float32),)

        return SH._chunked(fn, mesh, n, chunk, args_for, path_for=lambda i: tmp_path / f"chunk_{i}")

    return events, state, run


def test_next_chunk_is_dispatched_before_the_previous_is_fetched(tmp_path, loop):
    events, _, run = loop
    outs, computed, seconds = run(tmp_path)
    assert events == ["call 0", "call 1", "fetch 0", "call 2", "fetch 1", "fetch 2"]
    y = np.concatenate([o["y"] for o in outs])
    np.testing.assert_array_equal(y, 2.0 * np.arange(5) + 1.0)  # in order, padding trimmed
    assert computed == 5 and seconds > 0
    assert all(exists(tmp_path / f"chunk_{i}") for i in range(3))


def test_a_failing_chunk_keeps_the_finished_ones(tmp_path, loop):
    events, state, run = loop
    state["fail_at"] = 2
    with pytest.raises(RuntimeError, match="chunk 2 failed"):
        run(tmp_path, n=8)
    assert events == ["call 0", "call 1", "fetch 0", "fetch 1"]  # chunk 1 fetched first
    assert [exists(tmp_path / f"chunk_{i}") for i in range(4)] == [True, True, False, False]
    state["fail_at"] = None
    events.clear()
    outs, computed, _ = run(tmp_path, n=8)  # resumes: only chunks 2 and 3 are computed
    assert computed == 4 and events == ["call 2", "call 3", "fetch 2", "fetch 3"]
    y = np.concatenate([o["y"] for o in outs])
    np.testing.assert_array_equal(y, 2.0 * np.arange(8) + 1.0)


def test_an_interrupt_while_building_arguments_keeps_the_chunk_in_flight(tmp_path, loop):
    events, state, run = loop
    state["args_fail_at"] = 2
    with pytest.raises(KeyboardInterrupt):
        run(tmp_path, n=8)
    assert [exists(tmp_path / f"chunk_{i}") for i in range(4)] == [True, True, False, False]


def test_a_resumed_chunk_between_computed_ones(tmp_path, loop):
    events, _, run = loop
    save_tree(tmp_path / "chunk_1", {"y": np.asarray([-1.0, -2.0], np.float32)})
    outs, computed, _ = run(tmp_path)
    assert events == ["call 0", "fetch 0", "call 2", "fetch 2"]
    assert computed == 3
    np.testing.assert_array_equal(outs[1]["y"], [-1.0, -2.0])  # loaded, not recomputed


def test_host_keys_place_as_the_same_keys():
    keys = jax.vmap(lambda i: jax.random.fold_in(jax.random.key(3), i))(jnp.arange(4))
    hk = SH.host({"k": keys, "x": jnp.ones(4)})
    assert isinstance(hk["k"], SH.HostKeys) and isinstance(hk["x"], np.ndarray)
    assert hk["k"].shape == (4,) and len(hk["k"][1:3]) == 2
    placed = SH.put_sharded(SH._take(hk, np.array([2, 0])), SH.make_mesh())
    assert jax.dtypes.issubdtype(placed["k"].dtype, jax.dtypes.prng_key)
    want = jax.random.key_data(keys[np.array([2, 0])])
    np.testing.assert_array_equal(jax.random.key_data(placed["k"]), want)
    np.testing.assert_array_equal(  # the same random numbers, not only the same bits
        jax.random.uniform(placed["k"][0]), jax.random.uniform(keys[2])
    )


def test_a_chunks_arguments_are_built_on_the_host(tmp_path):
    """Nothing in a chunk's arguments is a device array before placement: building them
    waits for no chunk in flight (a device array indexed per chunk would)."""
    from irljax.suites import get_suite
    from irljax.sweep import _adapt_args, _prepare, _pretrain_args, init_policy_shapes

    suite = get_suite("nav-I", changes=2, seeds=1, iterations=2, pretrain_iterations=2)
    ready = _prepare(suite, tmp_path / "x", 4, None, None, None, None, None)
    rows = len(suite.profiles) * suite.changes
    theta = jax.tree.map(
        lambda x: jnp.zeros((rows,) + x.shape, x.dtype), init_policy_shapes(ready.plan.cfg)
    )
    for args in (
        _adapt_args(ready.plan, ready.new, theta)(np.arange(4)),
        _pretrain_args(ready.plan, ready.prev)(np.arange(2)),
    ):
        leaves = jax.tree.leaves(args)
        assert leaves and not any(isinstance(x, jax.Array) for x in leaves), [
            type(x) for x in leaves
        ]
        assert any(isinstance(x, SH.HostKeys) for x in leaves)
