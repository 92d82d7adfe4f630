"""Sharded execution: a 1-D mesh over every visible device (one GPU, many, or a
multi-host ``jax.distributed`` job), ``jit(shard_map(vmap(fn)))``, host <-> device
transfers, and the chunk loop (written once, used by pretraining and adaptation).
"""

from __future__ import annotations

import time

import jax
import numpy as np

from irljax.store import exists, load_tree, multi_process, save_tree

RUN_AXIS = "runs"


def make_mesh(devices=None) -> jax.sharding.Mesh:
    devices = np.asarray(devices if devices is not None else jax.devices())
    return jax.sharding.Mesh(devices, (RUN_AXIS,))


def sharded_vmap(fn, mesh: jax.sharding.Mesh):
    """``jit(shard_map(vmap(fn)))`` with every argument and output split on axis 0."""
    spec = jax.sharding.PartitionSpec(RUN_AXIS)
    mapped = jax.shard_map(jax.vmap(fn), mesh=mesh, in_specs=spec, out_specs=spec, check_vma=False)
    return jax.jit(mapped)


class HostKeys:
    """Typed PRNG keys held on the host as their raw data and implementation: indexing
    them and placing them (:func:`put_sharded`) reads nothing back from a device. (A key
    array on the device, indexed per chunk, is a device op queued behind the chunk in
    flight, and reading it back for placement waits for that chunk: a host sync.)"""

    def __init__(self, data: np.ndarray, impl):
        self.data, self.impl = data, impl

    @classmethod
    def of(cls, keys) -> HostKeys:
        return cls(np.asarray(jax.random.key_data(keys)), jax.random.key_impl(keys))

    @property
    def shape(self) -> tuple:
        return self.data.shape[:-1]

    def __len__(self) -> int:
        if not self.shape:
            raise TypeError("len() of a single key")
        return self.shape[0]

    def __getitem__(self, idx) -> HostKeys:
        if not isinstance(idx, tuple):
            idx = (idx,)
        if any(i is Ellipsis for i in idx):
            raise TypeError("HostKeys: index the key axes explicitly, without '...'")
        return HostKeys(self.data[idx + (slice(None),)], self.impl)

    def __array__(self, *a, **k):
        raise TypeError("HostKeys are not an array: place them with put_sharded")


def host(tree):
    """Every leaf on the host once (numpy; typed keys as :class:`HostKeys`), so that a
    chunk's arguments are built and placed without waiting for the device."""

    def get(x):
        if isinstance(x, HostKeys):
            return x
        if jax.dtypes.issubdtype(getattr(x, "dtype", None), jax.dtypes.prng_key):
            return HostKeys.of(x)
        return np.asarray(x)

    return jax.tree.map(get, tree)


def put_sharded(tree, mesh: jax.sharding.Mesh):
    """Place host arrays (identical on every process) with axis 0 split over the mesh."""
    sharding = jax.sharding.NamedSharding(mesh, jax.sharding.PartitionSpec(RUN_AXIS))

    def put(x):
        if isinstance(x, HostKeys):
            data = x.data
            arr = jax.make_array_from_callback(data.shape, sharding, lambda idx: data[idx])
            return jax.random.wrap_key_data(arr, impl=x.impl)
        if jax.dtypes.issubdtype(getattr(x, "dtype", None), jax.dtypes.prng_key):
            data = np.asarray(jax.random.key_data(x))
            arr = jax.make_array_from_callback(data.shape, sharding, lambda idx: data[idx])
            return jax.random.wrap_key_data(arr, impl=jax.random.key_impl(x))
        x = np.asarray(x)
        return jax.make_array_from_callback(x.shape, sharding, lambda idx: x[idx])

    return jax.tree.map(put, tree)


def _identity(tree):
    return tree  # one function, so jit compiles the gather once per shape, not per chunk


def gather_start(tree, mesh: jax.sharding.Mesh):
    """Multi-process: start copying every shard to every device (what
    ``multihost_utils.process_allgather`` does before it reads), dispatched right after
    the chunk that computes ``tree``, so the collective queues behind that chunk and not
    behind the next one; :func:`to_host` then reads a local copy. One process: ``tree``.
    The copy (the chunk's outputs, on every device) lives while the next chunk computes.
    ``plan.auto_chunk_size`` covers it: it budgets a whole chunk's rollout buffers as if
    on one device, while a device holds 1/n_devices of them plus this copy (metrics and
    policies, tens of KB a run against MBs of buffers a run)."""
    if not multi_process():
        return tree
    rep = jax.sharding.NamedSharding(mesh, jax.sharding.PartitionSpec())
    return jax.jit(_identity, out_shardings=rep)(tree)


def to_host(tree):
    """Fetch (possibly multi-host sharded) arrays to numpy on every process."""
    if multi_process():
        from jax.experimental import multihost_utils

        def get(x):
            if x.is_fully_addressable:
                return np.asarray(x)
            if x.sharding.is_fully_replicated:  # gathered by gather_start: a local copy
                return np.asarray(x.addressable_data(0))
            return multihost_utils.process_allgather(x, tiled=True)

        return jax.tree.map(get, tree)
    return jax.tree.map(np.asarray, tree)


def _broadcast(tree, n: int):
    """Repeat every leaf along a new leading axis of size n (host side)."""
    return jax.tree.map(lambda x: np.broadcast_to(np.asarray(x), (n,) + np.shape(x)), tree)


def _take(tree, idx):
    """Index axis 0 of every leaf (host side; :class:`HostKeys` stay host keys)."""
    return jax.tree.map(lambda x: x[idx] if isinstance(x, HostKeys) else np.asarray(x)[idx], tree)


def _chunked(
    fn, mesh, n: int, chunk: int, args_for, path_for=None, check=None, bar=None, timings=None
):
    """Run ``fn`` over ``n`` items in chunks of ``chunk`` (the last one padded), resuming
    chunks whose checkpoint exists. ``args_for(sel)`` builds the host arguments of the
    item indices ``sel``; outputs come back as host trees trimmed to the real items.

    One chunk deep pipeline: chunk i+1 is dispatched before chunk i is fetched and
    written, so the device computes while the host copies and checkpoints (no host sync
    between chunks). Chunk i is written before any error of chunk i+1 is raised (one at
    dispatch or one that surfaces at its fetch), so a failure never loses a finished
    chunk. Returns (list of per-chunk host outputs, items computed in this call, seconds:
    the wall time from building the first computed chunk's arguments to the last fetch,
    less resumed chunks' loads and the writes that overlapped no computing chunk; a
    pipeline's wall, not the device's busy time). ``timings`` (a dict), if given,
    gets the host's seconds added per step: ``args`` (building and placing a chunk's
    arguments), ``dispatch`` (the call: a program not compiled ahead compiles here, and
    where the device takes one program at a time, as the CPU does, it waits here for the
    chunk before), ``fetch`` (waiting for a chunk and
    copying it back), ``write`` (its checkpoint), ``load`` (a resumed chunk's)."""
    computed, seconds = 0, 0.0
    timings = {} if timings is None else timings
    for k in ("args", "dispatch", "fetch", "write", "load"):
        timings.setdefault(k, 0.0)
    pending = None  # (index, real items, path, device outputs, dispatch time)

    def finish():
        nonlocal pending, computed, seconds
        i, k, path, dev, t0 = pending
        pending = None
        t_wait = time.time()
        res = jax.tree.map(lambda x: np.asarray(x)[:k], to_host(dev))
        fetched = time.time()
        timings["fetch"] += fetched - t_wait
        seconds += fetched - t0
        computed += k
        outs[i] = res
        if path is not None:
            save_tree(path, res)
            timings["write"] += time.time() - fetched
        if bar is not None:
            bar.update(1)
        return fetched

    starts = range(0, n, chunk)
    paths = [path_for(i) if path_for else None for i in range(len(starts))]
    # which chunks are on disk, asked before anything is in flight (on a multi-host run
    # `exists` is a collective, which would queue behind a computing chunk)
    on_disk = [p is not None and exists(p) for p in paths]
    outs = [None] * len(starts)
    for i, lo in enumerate(starts):
        hi, path = min(lo + chunk, n), paths[i]
        try:
            if on_disk[i]:
                if pending is not None:
                    finish()
                t_load = time.time()
                res = load_tree(path, f"chunk {i}")
                timings["load"] += time.time() - t_load
                if check:
                    check(i, res, hi - lo)
                outs[i] = res
                continue
            sel = np.arange(lo, lo + chunk) % n
            t0 = time.time()
            args = put_sharded(args_for(sel), mesh)
            t_args = time.time()
            timings["args"] += t_args - t0
            dev = gather_start(fn(*args), mesh)
            timings["dispatch"] += time.time() - t_args
        except BaseException:
            if pending is not None:
                finish()  # keep the finished chunk, then raise this one's error
            raise
        if pending is not None:
            t0 = finish()  # it computes from the previous chunk's fetch on (the write overlaps)
        pending = (i, hi - lo, path, dev, t0)
    if pending is not None:
        finish()
    return outs, computed, seconds


class _NoBar:
    def update(self, n):
        pass

    def set_postfix_str(self, s):
        pass

    def close(self):
        pass


class _PrintBar(_NoBar):
    def __init__(self, total, name):
        self.total, self.name, self.done, self.t0, self.post = total, name, 0, time.time(), ""
        self.base = 0

    def update(self, n):
        self.done += n
        el = time.time() - self.t0
        eta = el / max(self.done - self.base, 1) * (self.total - self.done)
        print(
            f"[{self.name}] chunk {self.done}/{self.total} {el:.0f}s elapsed, ETA {eta:.0f}s {self.post}",
            flush=True,
        )

    def set_postfix_str(self, s):
        self.post = s


def _progress(total: int, name: str, enabled: bool, initial: int = 0):
    """A progress bar over chunks; resumed chunks count as done from the start, so the
    rate and ETA come from chunks computed in this session only."""
    if not enabled or jax.process_index() != 0:
        return _NoBar()
    try:
        from tqdm.auto import tqdm
    except ImportError:  # progress is optional
        bar = _PrintBar(total, name)
        bar.done = bar.base = initial
        return bar
    return tqdm(total=total, initial=initial, desc=f"[{name}] chunks", unit="chunk")
