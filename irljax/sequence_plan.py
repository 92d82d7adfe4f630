"""Planning a sequence or stream suite (issue 12): the spec of what runs on top of the
suite's protocol, everything that can fail on bad input checked before anything is
compiled (:func:`plan_sequence`), the flattened run axis (:func:`run_index`) and what
each run is given (:func:`sequence_params`, :func:`run_keys`).

The ``Suite`` carries the protocol: ``changes`` is the number of SEQUENCES,
``iterations`` the iterations per change (or per stream segment when ``period`` is
unset); no step-size grid. The run axis is variants (profiles x methods) [x triggers] x
sequences x seeds, flattened.
"""

from __future__ import annotations

import dataclasses
import json
import math
import pathlib
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from irljax import plan as PL
from irljax import profiles as P
from irljax.methods import stack_methods
from irljax.sharding import make_mesh
from irljax.stream import TRIGGERS, make_stream_params, stream_values
from irljax.suites import Suite
from irljax.train import TrainConfig, make_env

KINDS = ("sequence", "stream")


@dataclasses.dataclass(frozen=True)
class SequenceSpec:
    """What runs on top of the suite's protocol.

    Attributes:
      kind: ``sequence`` or ``stream``.
      n_changes: changes per sequence (M_1..M_n after M_0).
      window: iterations averaged for the end-of-change return.
      threshold: absolute return for iterations-to-threshold (None = the reference's
        end-of-change return).
      period: stream only, iterations per segment (None = ``suite.iterations``).
      drift: stream only, drift linearly between consecutive environments.
      triggers: stream only, the trigger modes run side by side.
      ph: stream only, Page-Hinkley settings (:data:`irljax.stream.PH_DEFAULTS`).
      max_delay: stream only, alarms later than this after a change count as false
        (None = up to the next change).
    """

    kind: str = "sequence"
    n_changes: int = 50
    window: int = 10
    threshold: float | None = None
    period: int | None = None
    drift: bool = False
    triggers: tuple[str, ...] = TRIGGERS
    ph: tuple[tuple[str, float], ...] = ()
    max_delay: int | None = None

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f"unknown kind {self.kind!r}; valid: {', '.join(KINDS)}")
        for name in ("n_changes", "window"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"{name} must be a positive integer, got {v!r}")
        for name in ("period", "max_delay"):
            v = getattr(self, name)
            if v is not None and (isinstance(v, bool) or not isinstance(v, int) or v < 1):
                raise ValueError(f"{name} must be a positive integer or None, got {v!r}")
        if self.threshold is not None and not math.isfinite(float(self.threshold)):
            raise ValueError(f"threshold must be a finite number, got {self.threshold!r}")
        trig = tuple(self.triggers)
        if not trig:
            raise ValueError("give at least one trigger mode")
        bad = [t for t in trig if t not in TRIGGERS]
        if bad:
            raise ValueError(f"unknown trigger(s) {bad}; valid: {', '.join(TRIGGERS)}")
        if len(set(trig)) != len(trig):
            raise ValueError(f"trigger listed twice: {list(trig)}")
        object.__setattr__(self, "triggers", trig)
        ph = tuple(sorted((str(k), float(v)) for k, v in dict(self.ph).items()))
        for t in trig:
            stream_values(t, self.drift, **dict(ph))  # clear errors for bad numbers
        object.__setattr__(self, "ph", ph)


@dataclasses.dataclass(frozen=True)
class _Recorded:
    """What the manifest records as the run's config (a resumed folder must match)."""

    train: TrainConfig
    spec: SequenceSpec


@dataclasses.dataclass
class SeqPlan:
    suite: Suite
    spec: SequenceSpec
    out: pathlib.Path
    cfg: TrainConfig
    pre_cfg: TrainConfig
    variants: list
    methods: Any  # stacked MethodParams [V]
    scratch: Any  # [P]
    streams: Any  # stacked StreamParams [K] (stream) or None
    index: dict[str, np.ndarray]
    chunk_size: int
    mesh: Any
    method_overrides: dict
    env_overrides: dict

    @property
    def period(self) -> int:
        return self.spec.period or self.suite.iterations

    @property
    def n_envs(self) -> int:
        return self.spec.n_changes + 1  # M_0 (pretraining) .. M_n


def plan_sequence(
    suite: Suite,
    spec: SequenceSpec,
    out,
    chunk_size: int | None = None,
    method_overrides: dict | None = None,
    config_overrides: dict | None = None,
    env_overrides: dict | None = None,
    devices=None,
) -> SeqPlan:
    """Everything that can fail on bad input, checked before anything is compiled."""
    out = pathlib.Path(out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out} is a file, not a folder")
    if suite.lr_grid:
        suite = dataclasses.replace(suite, lr_grid=())
    method_overrides = dict(method_overrides or {})
    env_overrides = dict(env_overrides or {})
    config_overrides = dict(config_overrides or {})
    if env_overrides:
        PL.require_no_sides(env_overrides, "a sequence")
        PL.env_with_overrides(make_env(suite.env).default_params(), env_overrides)
    cfg = PL.train_config(suite, method_overrides=method_overrides, **config_overrides)
    if "target_eval_iterations" not in config_overrides and spec.kind == "stream":
        cfg = cfg.replace(target_eval_iterations=None)  # relaxation restarts anywhere
    pre_cfg = PL.train_config(suite, pretrain=True, **config_overrides)
    vs = PL.variants(suite, method_overrides)
    methods, scratch = PL.method_table(suite, method_overrides)
    if chunk_size is not None and (
        isinstance(chunk_size, bool) or not isinstance(chunk_size, int) or chunk_size < 1
    ):
        raise ValueError(f"chunk size must be a positive integer, got {chunk_size!r}")
    streams = None
    n_modes = 1
    if spec.kind == "stream":
        streams = stack_methods(
            [make_stream_params(t, spec.drift, **dict(spec.ph)) for t in spec.triggers]
        )
        n_modes = len(spec.triggers)
    index = run_index(suite, len(vs), vs, n_modes)
    _check_host_memory(suite, spec, index["method"].size)
    mesh = make_mesh(devices)
    n_dev = mesh.devices.size
    manifest = out / "manifest.json"
    if manifest.exists() and chunk_size is None:
        try:
            chunk_size = int(json.loads(manifest.read_text())["chunk_size"])
        except Exception:
            chunk_size = None
    if chunk_size is None:
        chunk_size = PL.auto_chunk_size(
            suite, n_dev, mesh.devices.flat[0].platform, index["method"].size
        )
    chunk_size = int(math.ceil(chunk_size / n_dev) * n_dev)
    return SeqPlan(
        suite,
        spec,
        out,
        cfg,
        pre_cfg,
        vs,
        methods,
        scratch,
        streams,
        index,
        chunk_size,
        mesh,
        method_overrides,
        env_overrides,
    )


def run_index(suite: Suite, n_variants: int, vs, n_modes: int = 1) -> dict[str, np.ndarray]:
    """Flattened run axis: variant-major, then trigger mode, sequence, seed. Each [R]."""
    vi, ti, ci, si = np.meshgrid(
        np.arange(n_variants),
        np.arange(n_modes),
        np.arange(suite.changes),
        np.arange(suite.seeds),
        indexing="ij",
    )
    vi, ti, ci, si = vi.ravel(), ti.ravel(), ci.ravel(), si.ravel()
    prof = np.array([suite.profiles.index(v.profile) for v in vs], np.int64)[vi]
    return {
        "method": vi,
        "trigger": ti,
        "sequence": ci,
        "seed": si,
        "profile": prof,
        "ps": prof * suite.changes + ci,
    }


def _check_host_memory(suite, spec, runs, fraction=0.8) -> None:
    total = PL.host_memory_bytes()
    if total is None:
        return
    iters = (spec.n_changes + 1 if spec.kind == "stream" else spec.n_changes) * (
        spec.period or suite.iterations
    )
    need = runs * iters * 4 * 8
    if need > fraction * total:
        raise ValueError(
            f"{runs} runs x {iters} iterations need about {need / 2**30:.1f} GiB of host "
            f"memory for their curves; this machine has {total / 2**30:.1f} GiB. Use fewer "
            "sequences, seeds, methods, profiles or changes."
        )


def sequence_params(suite: Suite, n_envs: int, env_overrides: dict | None = None):
    """EnvParams [profiles * sequences, n_envs] (profile-major): sequence c draws its
    environments from the suite seed (the same M_0..M_n under every profile), then each
    profile's env overrides and the user's are applied."""
    env = make_env(suite.env)
    base = jax.random.fold_in(jax.random.key(suite.seed), 3)
    keys = jax.vmap(lambda c: jax.random.fold_in(base, c))(jnp.arange(suite.changes))
    seqs = jax.vmap(lambda k: jax.vmap(env.sample_params)(jax.random.split(k, n_envs)))(keys)
    rows = []
    for pname in suite.profiles:
        ov = P.env_overrides(P.get_profile(pname, suite.suite_kind), suite.name)
        ov.update(env_overrides or {})
        rows.append(PL.env_with_overrides(seqs, ov) if ov else seqs)
    return jax.tree.map(lambda *xs: jnp.concatenate(xs), *rows)


def run_keys(suite: Suite, sequence: np.ndarray, seed: np.ndarray):
    """Common random numbers: (sequence, seed) has the same key for every variant and mode."""
    base = jax.random.fold_in(jax.random.key(suite.seed), 4)
    return jax.vmap(lambda c, s: jax.random.fold_in(jax.random.fold_in(base, c), s))(
        jnp.asarray(sequence), jnp.asarray(seed)
    )


__all__ = [
    "KINDS",
    "SeqPlan",
    "SequenceSpec",
    "plan_sequence",
    "run_index",
    "run_keys",
    "sequence_params",
]
