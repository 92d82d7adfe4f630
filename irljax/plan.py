"""What a suite runs: the variants (profiles x methods + the lr grid), their stacked
``MethodParams``, the env params of every (profile, change), the run axis and its keys,
the checks that refuse impossible sizes before anything is allocated, and
:func:`plan_suite`, which puts it all together (everything that can fail on bad input
fails there, before anything is compiled).
"""

from __future__ import annotations

import dataclasses
import math
import os
import pathlib
import sys
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from irljax import methods as M
from irljax import profiles as P
from irljax.sharding import make_mesh
from irljax.store import recorded_chunk_size
from irljax.suites import Suite
from irljax.train import TrainConfig, make_env


@dataclasses.dataclass(frozen=True)
class Variant:
    """One row of the method axis: a method under a profile (maybe at a grid lr)."""

    profile: str
    label: str  # the method column: ``proposed``, ``iw@lr=0.02``, ...
    values: dict


def train_config(
    suite: Suite, pretrain: bool = False, method_overrides: dict | None = None, **config_overrides
) -> TrainConfig:
    """The static config of a suite's adaptation (or pretraining) program. Pretraining
    runs as many iterations as the longest profile needs; shorter profiles stop updating
    at their own length (``MethodParams.active_iterations``). ``method_overrides`` (the
    numbers applied to every variant) can lengthen relaxation, so the target-evaluation
    window is sized from the variants as they will run."""
    if pretrain:
        iterations = max(pretrain_lengths(suite).values())
    else:
        iterations = suite.iterations
    cfg = TrainConfig(
        env=suite.env,
        iterations=iterations,
        batch_episodes=suite.batch_episodes,
        learner=suite.learner,
    )
    if "target_eval_iterations" not in config_overrides:
        # Pretraining is on-policy in every iteration (``scratch``): its batch is the
        # target policy's, so it never samples the target again (same numbers, half the
        # rollouts).
        window = 0 if pretrain else _target_eval_window(suite, method_overrides)
        cfg = cfg.replace(target_eval_iterations=window)
    if not pretrain and config_overrides.get("on_policy"):
        # the adaptation program runs relaxation, reuse and weighting: on_policy would
        # silently run every method as ``scratch``
        raise ValueError(
            "on_policy=True is for the pretraining program only (it runs every method as "
            "'scratch'); the adaptation program needs on_policy=False"
        )
    if pretrain and "on_policy" not in config_overrides:
        # ``scratch`` only (method_table): the program without relaxation, reuse and
        # weighting, the same numbers
        cfg = cfg.replace(on_policy=True)
    return cfg.replace(**config_overrides) if config_overrides else cfg


def pretrain_lengths(suite: Suite) -> dict[str, int]:
    """{profile: its pretraining iterations} (:func:`irljax.profiles.pretrain_lengths`)."""
    return P.pretrain_lengths(
        suite.profiles, suite.name, suite.suite_kind, suite.pretrain_iterations
    )


def variants(suite: Suite, method_overrides: dict | None = None) -> list[Variant]:
    """Profiles x methods (+ the lr grid) of a suite, in run order; validates numbers."""
    ov = method_overrides or {}
    out = []
    for pname in suite.profiles:
        prof = P.get_profile(pname, suite.suite_kind)
        names = suite.profile_methods(pname)
        for name in names:
            out.append(
                Variant(
                    pname, name, P.method_values(prof, suite.name, name, suite.suite_kind, **ov)
                )
            )
        for name in (m for m in suite.lr_methods if m in names):
            base = P.method_values(prof, suite.name, name, suite.suite_kind, **ov)
            for lr in suite.lr_grid:
                if not math.isclose(lr, base["lr"]):
                    out.append(Variant(pname, f"{name}@lr={lr:g}", {**base, "lr": lr}))
    for v in out:
        M.validate_values(v.values)
    return out


def _target_eval_window(suite: Suite, method_overrides: dict | None = None) -> int:
    """Iterations in which some method may sample from a policy other than the target:
    the longest relaxation, and PRPG's reuse until its probability psi0 * decay^n falls
    below REUSE_NEGLIGIBLE (decay 0.8: 31 iterations; 0.5, locomotion: 10)."""
    vs = variants(suite, method_overrides)
    relax = max(math.ceil(v.values["relaxed_episodes"] / suite.batch_episodes) for v in vs)
    reuse = max(
        (reuse_window(v.values["reuse_prob"], v.values["reuse_decay"]) for v in vs), default=0
    )
    return int(min(suite.iterations, max(relax, reuse)))


REUSE_NEGLIGIBLE = 1e-3


def reuse_window(psi0: float, decay: float, iterations: int = 10**9) -> int:
    """First iteration n with psi0 * decay^n < REUSE_NEGLIGIBLE (0 without reuse); the
    scores after it are the behaviour batch's, reused with probability < 1e-3."""
    if psi0 <= REUSE_NEGLIGIBLE:
        return 0
    if decay >= 1.0:
        return iterations
    if decay <= 0.0:
        return 1
    return math.floor(math.log(REUSE_NEGLIGIBLE / psi0) / math.log(decay)) + 1


def method_table(suite: Suite, method_overrides: dict[str, float] | None = None):
    """Stacked MethodParams of the variants [V] and of pretraining, one per profile [P].

    Pretraining follows the protocol (the profile's plain learner from scratch): only the
    base learner's numbers of user overrides carry over, never adaptation mechanisms."""
    ov = method_overrides or {}
    ms = [v.values for v in variants(suite, ov)]
    learner_ov = {k: v for k, v in ov.items() if k in M.LEARNER_FIELDS}
    lengths = pretrain_lengths(suite)
    scratch = [
        P.method_values(
            P.get_profile(p, suite.suite_kind),
            suite.name,
            "scratch",
            suite.suite_kind,
            **learner_ov,
            active_iterations=float(lengths[p]),
        )
        for p in suite.profiles
    ]
    for p, v in zip(suite.profiles, scratch, strict=True):
        require_on_policy(v, f"{suite.name} {p} pretraining")
    return M.stack_values(ms), M.stack_values(scratch)


def require_on_policy(values: dict, what: str) -> None:
    """The pretraining program is built for on-policy methods from a fresh init
    (``TrainConfig.on_policy``): a clear error for anything else."""
    need = dict(init_from_pretrained=0.0, relaxed_episodes=0.0, reuse_prob=0.0)
    bad = {k: values[k] for k, v in need.items() if float(values[k]) != v}
    if int(values["weight_kind"]) != M.WEIGHT_NONE:
        bad["weight_kind"] = values["weight_kind"]
    if bad:
        raise ValueError(f"{what} must be on-policy from a fresh init; got {bad}")


#: ``--env-set prev.K=V`` / ``new.K=V``: K on one side of a change only (M_{t-1} / M_t).
CHANGE_SIDES = ("prev", "new")


def env_with_overrides(params, overrides: dict, side: str | None = None):
    """Replace fields of (batched) env params by constants; clear error for unknown ones.

    A plain key ``K`` sets K on both environments of a change; ``prev.K`` / ``new.K``
    only on M_{t-1} / M_t, applied when ``side`` is ``"prev"`` / ``"new"`` (a fixed
    change, e.g. the authors' HalfCheetah demo's ``prev.v_goal=1.0 new.v_goal=0.4``);
    with ``side=None`` the prefixed keys are checked, not applied."""
    fields = {f.name for f in dataclasses.fields(params)}
    bad_side = sorted(k for k in overrides if "." in k and k.split(".", 1)[0] not in CHANGE_SIDES)
    if bad_side:
        raise ValueError(
            f"env override(s) {bad_side}: a prefix must be one of {', '.join(CHANGE_SIDES)} "
            "(prev.K: M_{t-1} only, new.K: M_t only)"
        )
    bad = sorted({k.split(".", 1)[-1] for k in overrides} - fields)
    if bad:
        raise ValueError(
            f"env override(s) {bad} are not fields of {type(params).__name__}; valid: "
            f"{', '.join(sorted(fields))}"
        )
    apply = {k: v for k, v in overrides.items() if "." not in k}
    if side is not None:
        if side not in CHANGE_SIDES:
            raise ValueError(f"side {side!r}: expected one of {CHANGE_SIDES}")
        apply.update(
            {k[len(side) + 1 :]: v for k, v in overrides.items() if k.startswith(side + ".")}
        )
    return params.replace(**{k: jnp.full_like(getattr(params, k), v) for k, v in apply.items()})


def require_no_sides(overrides: dict, what: str) -> None:
    """``prev.K`` / ``new.K`` overrides name one change's two sides: a clear error where
    there is no single change (``what``: e.g. "a sequence")."""
    sided = sorted(k for k in overrides if "." in k)
    if sided:
        raise ValueError(
            f"env override(s) {sided} set one side of a change; {what} has no single "
            "change M_{t-1} -> M_t (use plain KEY=VALUE)"
        )


def auto_chunk_size(suite: Suite, n_devices: int, platform: str, n_runs: int | None = None) -> int:
    """Runs per chunk: everything at once on an accelerator for small problems, small
    chunks on CPU (progress granularity), always a multiple of n_devices; the runs are
    split into chunks of equal size so the last one is not mostly padding."""
    env = make_env(suite.env)
    per_run_bytes = (
        suite.batch_episodes * (env.horizon or 100) * (env.obs_size + env.action_size + 4) * 4 * 12
    )
    budget = (8 << 30) if platform != "cpu" else (1 << 30)
    cap = max(1, budget // max(per_run_bytes, 1))
    if platform == "cpu":
        # 16 runs a chunk: on 2 cores the vmapped adaptation ran at x1.00 / 0.97 / 1.02 of
        # separate jitted runs with chunks of 16 and x0.91 / 0.94 / 0.94 with 50
        # (benchmarks/speed.py, nav-I 148 runs, RESULTS.md section 2).
        cap = min(cap, 16)
    n_runs = suite.runs if n_runs is None else n_runs
    n_chunks = max(1, math.ceil(n_runs / cap))
    size = math.ceil(n_runs / n_chunks)
    return int(math.ceil(size / n_devices) * n_devices)


def change_params(suite: Suite):
    """(prev, new) EnvParams, each batched [changes] (as the env samples them)."""
    env = make_env(suite.env)
    base = jax.random.fold_in(jax.random.key(suite.seed), 0)
    keys = jax.vmap(lambda c: jax.random.fold_in(base, c))(jnp.arange(suite.changes))
    return jax.vmap(env.sample_change)(keys)


def profile_change_params(suite: Suite, env_overrides: dict | None = None):
    """(prev, new) EnvParams batched [profiles * changes] (profile-major), each with its
    profile's env overrides (goal test, control cost), then ``env_overrides`` (the
    user's, for every profile; ``prev.K`` / ``new.K`` on one side only:
    :func:`env_with_overrides`)."""
    prev, new = change_params(suite)
    outs = ([], [])
    for pname in suite.profiles:
        ov = P.env_overrides(P.get_profile(pname, suite.suite_kind), suite.name)
        ov.update(env_overrides or {})
        outs[0].append(env_with_overrides(prev, ov, side="prev"))
        outs[1].append(env_with_overrides(new, ov, side="new"))
    cat = lambda trees: jax.tree.map(lambda *xs: jnp.concatenate(xs), *trees)  # noqa: E731
    return cat(outs[0]), cat(outs[1])


def pretrain_keys(suite: Suite):
    """[changes]: the same pretraining key for a change under every profile."""
    base = jax.random.fold_in(jax.random.key(suite.seed), 1)
    return jax.vmap(lambda c: jax.random.fold_in(base, c))(jnp.arange(suite.changes))


def run_index(suite: Suite, variant_list: list[Variant] | None = None) -> dict[str, np.ndarray]:
    """Flattened run axis: variant-major, then change, then seed. Each [R]. ``profile``
    is the variant's profile index, ``pc`` the row of :func:`profile_change_params`."""
    vs = variant_list if variant_list is not None else variants(suite)
    vi, ci, si = np.meshgrid(
        np.arange(len(vs)), np.arange(suite.changes), np.arange(suite.seeds), indexing="ij"
    )
    vi, ci, si = vi.ravel(), ci.ravel(), si.ravel()
    prof = np.array([suite.profiles.index(v.profile) for v in vs], np.int64)[vi]
    return {
        "method": vi,
        "change": ci,
        "seed": si,
        "profile": prof,
        "pc": prof * suite.changes + ci,
    }


def adapt_keys(suite: Suite, change: np.ndarray, seed: np.ndarray):
    """Common random numbers: run (change, seed) has the same key for every variant."""
    base = jax.random.fold_in(jax.random.key(suite.seed), 2)
    return jax.vmap(lambda c, s: jax.random.fold_in(jax.random.fold_in(base, c), s))(
        jnp.asarray(change), jnp.asarray(seed)
    )


# Recorded per run and iteration (the chunks' fields and the tidy table's columns).
RESULT_FIELDS = ("avg_return", "behaviour_return", "behaviour", "finite", "grad_norm", "ess")


def host_bytes_needed(suite: Suite) -> int:
    """Host memory a suite's results need: per run and iteration the recorded fields
    (4 bytes each) and the tidy table (about 100 bytes a row), plus the run index."""
    per_iteration = 4 * len(RESULT_FIELDS) + 100
    return suite.runs * (suite.iterations * per_iteration + 64)


def host_memory_bytes() -> int | None:
    """This machine's physical memory (None where the OS does not say)."""
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        return None


def check_memory(suite: Suite, fraction: float = 0.8) -> None:
    """Refuse, before anything is allocated, a suite whose results cannot fit in memory."""
    total = host_memory_bytes()
    if total is None:
        return
    need = host_bytes_needed(suite)
    if need > fraction * total:
        raise ValueError(
            f"{suite.name}: {suite.runs} runs x {suite.iterations} iterations need about "
            f"{need / 2**30:.1f} GiB of host memory for their results; this machine has "
            f"{total / 2**30:.1f} GiB. Use fewer --changes/--seeds/methods/profiles, or run "
            "changes separately with `irljax run SUITE --change I`."
        )


@dataclasses.dataclass
class Plan:
    """A suite made concrete: configs, variants, stacked methods, the run index, the
    chunking and the mesh (what :func:`plan_suite` checked; what the phases read)."""

    suite: Suite
    out: pathlib.Path
    cfg: TrainConfig
    pre_cfg: TrainConfig
    variants: list[Variant]
    methods: Any  # stacked MethodParams [V]
    scratch: Any  # stacked MethodParams [P]
    index: dict[str, np.ndarray]
    chunk_size: int
    batch: int
    mesh: Any
    tag: str
    method_overrides: dict | None = None


def pretrain_rows(plan: Plan) -> np.ndarray:
    """The rows of :func:`profile_change_params` whose pretrained policy some run uses
    (:func:`irljax.methods.uses_pretrained`; none for a sweep of Random or Scratch
    alone, or of changes other than ``--change``'s), sorted."""
    uses = np.array([M.uses_pretrained(v.values) for v in plan.variants], bool)
    idx = plan.index
    return np.unique(idx["pc"][uses[idx["method"]]])


def pretrain_finite(curves) -> np.ndarray:
    """Per row of ``curves`` (pretraining returns [rows, iterations]): whether the
    pretrained policy counts as finite, i.e. its last 10 iterations' returns are finite
    (the one rule behind ``pretrain_nonfinite_policies`` and :func:`pretrain_nonfinite`)."""
    return np.isfinite(np.asarray(curves)[..., -10:]).all(axis=-1)


def pretrain_final_mean(curves) -> float | None:
    """``pretrain_final_return_mean``: the mean of the last 10 pretraining returns over the
    rows of ``curves`` whose policy is finite (:func:`pretrain_finite`); None where none is."""
    curves = np.asarray(curves)
    ok = pretrain_finite(curves)
    return float(curves[ok, -10:].mean()) if ok.any() else None


def pretrain_final_by_profile(profiles, changes: int, curves, rows=None) -> dict[str, float]:
    """``pretrain_final_return_by_profile``: per profile, :func:`pretrain_final_mean` over
    its rows among ``rows`` of ``curves`` (profile-major: profile i's rows are
    ``i * changes + change``; default every row), the overall mean's rule per profile. A
    profile with no finite policy among them is left out."""
    curves = np.asarray(curves)
    rows = np.arange(curves.shape[0]) if rows is None else np.asarray(rows, int)
    out = {}
    for i, p in enumerate(profiles):
        m = pretrain_final_mean(curves[rows[rows // changes == i]])
        if m is not None:
            out[p] = m
    return out


def pretrain_nonfinite(suite: Suite, rows, curves) -> list[dict]:
    """The pretrained policies among ``rows`` (profile-major rows of ``curves``, the
    pretraining returns [profiles x changes, iterations]) that are not finite: a
    non-finite return in their last 10 iterations (:func:`pretrain_finite`). One
    ``{profile, change, first_nonfinite_iteration}`` each: every run that starts from one
    counts as diverged."""
    out = []
    for row in np.asarray(rows, int):
        curve = np.asarray(curves[row])
        if not pretrain_finite(curve):
            out.append({
                "profile": suite.profiles[row // suite.changes],
                "change": int(row % suite.changes),
                "first_nonfinite_iteration": int(np.argmin(np.isfinite(curve))),
            })  # fmt: skip
    return out


def warn_pretrain_nonfinite(suite: Suite, bad: list[dict], n_rows: int) -> None:
    """Say on stderr (also under ``--quiet``; process 0) which of the ``n_rows``
    pretrained policies are not finite (``bad``: :func:`pretrain_nonfinite`'s list), as
    soon as pretraining ends."""
    if not bad or jax.process_index() != 0:
        return
    from irljax.report.tables import iteration_span  # the report's wording (pandas)

    for prof in dict.fromkeys(b["profile"] for b in bad):
        mine = [b for b in bad if b["profile"] == prof]
        span = iteration_span([b["first_nonfinite_iteration"] for b in mine])
        print(
            f"[{suite.name}] warning: {len(mine)} of {n_rows} pretrained policies of "
            f"profile {prof} are not finite (changes {', '.join(str(b['change']) for b in mine)}; "
            f"first non-finite return at iteration {span}): every run that starts from them "
            "counts as diverged",
            file=sys.stderr,
            flush=True,
        )


def pretrain_chunk(plan: Plan) -> int:
    """Policies per pretraining call: the policies some run uses (:func:`pretrain_rows`),
    at most the adaptation chunk's batch, padded to a multiple of the device count (0
    where no run uses one)."""
    n = pretrain_rows(plan).size
    n_dev = plan.mesh.devices.size
    return min(plan.batch, int(math.ceil(n / n_dev) * n_dev))


def plan_suite(
    suite, out, chunk_size, method_overrides, config_overrides, changes_subset, devices
) -> Plan:
    """Everything that can fail on bad input, checked before anything is compiled."""
    out = pathlib.Path(out)
    config_overrides = config_overrides or {}
    check_memory(suite)
    cfg = train_config(suite, method_overrides=method_overrides, **config_overrides)
    pre_cfg = train_config(suite, pretrain=True, **config_overrides)
    vs = variants(suite, method_overrides)
    methods, scratch = method_table(suite, method_overrides)
    if chunk_size is not None and (
        isinstance(chunk_size, bool) or not isinstance(chunk_size, int) or chunk_size < 1
    ):
        raise ValueError(f"chunk size must be a positive integer, got {chunk_size!r}")
    index = run_index(suite, vs)
    if changes_subset is not None:
        if not changes_subset:
            raise ValueError("changes_subset is empty; give at least one change index")
        bad = [c for c in changes_subset if not 0 <= c < suite.changes]
        if bad:
            raise ValueError(f"change index {bad} out of range 0..{suite.changes - 1}")
        keep = np.isin(index["change"], changes_subset)
        index = {k: v[keep] for k, v in index.items()}
    mesh = make_mesh(devices)
    n_dev = mesh.devices.size
    if chunk_size is None:
        chunk_size = recorded_chunk_size(out)
    if chunk_size is None:
        chunk_size = auto_chunk_size(
            suite, n_dev, mesh.devices.flat[0].platform, index["method"].size
        )
    # The compiled batch is the chunk padded to a multiple of the device count, so a
    # folder can be resumed on another number of devices.
    batch = int(math.ceil(chunk_size / n_dev) * n_dev)
    tag = "" if changes_subset is None else "_changes_" + "-".join(map(str, changes_subset))
    return Plan(
        suite,
        out,
        cfg,
        pre_cfg,
        vs,
        methods,
        scratch,
        index,
        chunk_size,
        batch,
        mesh,
        tag,
        method_overrides=method_overrides,
    )
