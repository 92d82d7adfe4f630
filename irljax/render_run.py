"""Pictures of one adaptation of a MuJoCo sweep: the pretrained policy and the adapted
policy acting on the NEW environment M_t, as brax HTML viewer files (issue 10).

The sweep keeps no adapted policies, so :func:`render_adaptation` re-runs the one
adaptation (profile, method, change, seed) exactly as the sweep ran it: the suite,
TrainConfig, method and env overrides from the folder's ``manifest.json``, the
pretrained policy of that (profile, change) from ``pretrain/``, the run's key
(:func:`irljax.plan.adapt_keys`), its env params (:func:`irljax.plan.profile_change_params`)
and its method numbers (:func:`irljax.plan.method_table`). Its per-iteration scores are
compared with the sweep's ``runs.csv``.

Each picture is ONE episode of the deterministic policy (the Gaussian's mean action at
every step, mapped onto the env's box as in training; the env clips), from the same
reset key for both policies, so the two files start from the same state and differ
only by the policy. Its return is the undiscounted sum over the horizon. The sweep's
scores, in contrast, are means over ``batch_episodes`` episodes SAMPLED from the policy;
``index.html`` shows both.

Output (default ``<suite_dir>/render/<profile>_<method>_change<c>_seed<s>/``, with
``_iters<n>of<N>`` added when ``iterations`` shortens the run): ``before.html``,
``after.html`` (``after_iters<n>of<N>.html`` when shortened), ``index.html`` linking both
with the returns, and ``render.json`` with the same numbers (read by
:func:`irljax.report.render_pages.report_links`).
"""

from __future__ import annotations

import dataclasses
import json
import os
import pathlib
import warnings

import numpy as np

from irljax.report.render_pages import RENDER_DIR, index_html
from irljax.store import CheckpointError


@dataclasses.dataclass
class Rendered:
    """What :func:`render_adaptation` wrote and measured.

    ``curve``: the re-run's scores per iteration [J] (target policy, mean over the
    sampled batch); ``recorded``: the sweep's scores of the same run from runs.csv [J]
    (None where the folder has no runs table holding the run)."""

    out: pathlib.Path
    before: pathlib.Path
    after: pathlib.Path
    index: pathlib.Path
    before_return: float
    after_return: float
    curve: np.ndarray
    recorded: np.ndarray | None
    frames: int


@dataclasses.dataclass
class _Run:
    """One run of a suite folder, resolved and checked (nothing compiled yet)."""

    suite_dir: pathlib.Path
    manifest: dict
    suite: object
    cfg: object
    profile: str
    method: str  # the variant label that ran (an alias resolved)
    asked: str  # the method asked for
    variant: int
    change: int
    seed: int
    iterations: int
    pretrain_path: pathlib.Path


def _read_manifest(suite_dir: pathlib.Path) -> dict:
    path = suite_dir / "manifest.json"
    if not suite_dir.is_dir():
        raise ValueError(f"{suite_dir} is not a folder (expected a suite's results folder)")
    if not path.is_file():
        raise CheckpointError(
            f"{suite_dir} has no manifest.json; give one suite's results folder, as written "
            "by `irljax run SUITE --out DIR`"
        )
    try:
        manifest = json.loads(path.read_text())
        manifest["suite"], manifest["config"]  # noqa: B018 (must be present)
    except (json.JSONDecodeError, KeyError, TypeError) as e:
        raise CheckpointError(f"{path} is damaged ({type(e).__name__}: {e})") from e
    return manifest


def _whole(name: str, v, lo: int, hi: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int | np.integer) or not lo <= v <= hi:
        raise ValueError(f"{name} must be an integer in {lo}..{hi}, got {v!r}")
    return int(v)


def _pretrain_path(suite_dir: pathlib.Path, change: int) -> pathlib.Path:
    """``pretrain/`` of a full sweep, else a ``pretrain_changes_...`` of a ``--change``
    run that holds ``change``."""
    full = suite_dir / "pretrain"
    if full.exists():
        return full
    for p in sorted(suite_dir.glob("pretrain_changes_*")):
        if str(change) in p.name.removeprefix("pretrain_changes_").split("-"):
            return p
    raise CheckpointError(
        f"{suite_dir} has no pretrained policies for change {change} (no pretrain/ folder"
        " or pretrain_changes_* holding it); run the sweep first"
    )


def resolve_run(
    suite_dir, method: str, change: int, seed: int, profile: str | None, iterations: int | None
) -> _Run:
    """Check every argument against the folder's manifest (clear errors, nothing compiled)."""
    from irljax.plan import variants
    from irljax.suites import Suite
    from irljax.train import TrainConfig

    suite_dir = pathlib.Path(suite_dir)
    manifest = _read_manifest(suite_dir)
    try:
        suite = Suite(**manifest["suite"])
        cfg = TrainConfig(**manifest["config"])
    except (TypeError, ValueError) as e:
        raise CheckpointError(f"{suite_dir}/manifest.json: unusable settings ({e})") from e
    if suite.suite_kind == "navigation":
        raise ValueError(
            f"{suite.name} is a navigation suite; render_adaptation draws MuJoCo suites "
            "(navigation worlds: `irljax fig4`)"
        )
    if profile is None:
        profile = suite.profiles[0]
    if profile not in suite.profiles:
        raise ValueError(
            f"profile {profile!r} is not in this suite; ran: {', '.join(suite.profiles)}"
        )
    change = _whole("change", change, 0, suite.changes - 1)
    seed = _whole("seed", seed, 0, suite.seeds - 1)
    iterations = cfg.iterations if iterations is None else iterations
    iterations = _whole("iterations", iterations, 1, cfg.iterations)
    ov = manifest.get("method_overrides") or {}
    labels = [(v.profile, v.label) for v in variants(suite, ov)]
    asked, label = method, suite.aliases(profile).get(method, method)
    if (profile, label) not in labels:
        valid = [m for p, m in labels if p == profile]
        raise ValueError(
            f"method {method!r} did not run under profile {profile!r}; ran: {', '.join(valid)}"
        )
    return _Run(
        suite_dir,
        manifest,
        suite,
        cfg,
        profile,
        label,
        asked,
        labels.index((profile, label)),
        change,
        seed,
        iterations,
        _pretrain_path(suite_dir, change),
    )


def _pretrained(run: _Run):
    """The pretrained policy of (profile, change), checked (checksum, shapes, trained)."""
    import jax

    from irljax.store import load_tree
    from irljax.train import init_policy_shapes

    tree = load_tree(run.pretrain_path, "pretrained policies")
    rows = len(run.suite.profiles) * run.suite.changes
    want = jax.tree.map(lambda x: (rows,) + tuple(x.shape), init_policy_shapes(run.cfg))
    got = jax.tree.map(lambda x: tuple(np.shape(x)), tree.get("params"))
    if got != want:
        raise CheckpointError(
            f"pretrained policies at {run.pretrain_path} do not have this suite's shapes "
            f"({got} vs {want}); the folder is damaged or from another run"
        )
    pc = run.suite.profiles.index(run.profile) * run.suite.changes + run.change
    curve = np.asarray(tree.get("avg_return"))[pc]
    if not np.isfinite(curve).any():
        raise CheckpointError(
            f"{run.pretrain_path} holds no pretrained policy for profile {run.profile!r}, "
            f"change {run.change} (not computed in this folder, or it diverged)"
        )
    return jax.tree.map(lambda x: np.asarray(x)[pc], tree["params"]), pc


def _recorded_curve(run: _Run) -> np.ndarray | None:
    """The sweep's avg_return of this run [J] from runs.csv (or a --change run's table)."""
    import pandas as pd

    for path in [run.suite_dir / "runs.csv", *sorted(run.suite_dir.glob("runs_changes_*.csv"))]:
        if not path.is_file():
            continue
        try:
            df = pd.read_csv(path)
            sel = df[
                (df["profile"] == run.profile)
                & (df["method"] == run.method)
                & (df["change"] == run.change)
                & (df["seed"] == run.seed)
            ]
        except (ValueError, KeyError, pd.errors.ParserError):
            continue
        if len(sel):
            return sel.sort_values("iteration")["avg_return"].to_numpy(np.float64)
    return None


def _episode_fn(cfg, env):
    """``episode(key, env_params, policy, method) -> (states [T], return)``: one episode of
    the policy's mean action; frame t is the state before step t (the reset first);
    after the episode ends (e.g. a fall) the state is frozen."""
    import jax
    import jax.numpy as jnp

    from irljax.policy import distribution
    from irljax.rollout import to_env_action
    from irljax.train import policy_network

    net = policy_network(cfg, env)
    horizon = cfg.horizon or env.horizon

    def episode(key, env_params, policy, method):
        k_reset, k_steps = jax.random.split(key)
        obs0, state0 = env.reset(k_reset, env_params)

        def step(carry, k):
            obs, state, alive = carry
            mean, _ = distribution(net, policy, obs, method.tanh_mean)
            action = to_env_action(env, mean, method.normalize_actions)
            obs2, state2, reward, done, _ = env.step(k, state, action, env_params)
            obs2 = jnp.where(alive, obs2, obs)
            state2 = jax.tree.map(lambda n, o: jnp.where(alive, n, o), state2, state)
            return (obs2, state2, alive & ~done), (state, jnp.where(alive, reward, 0.0))

        carry = (obs0, state0, jnp.bool_(True))
        _, (states, rewards) = jax.lax.scan(step, carry, jax.random.split(k_steps, horizon))
        return states, rewards.sum()

    return jax.jit(episode)


def _name(run: _Run) -> str:
    short = run.iterations < run.cfg.iterations
    tail = f"_iters{run.iterations}of{run.cfg.iterations}" if short else ""
    return f"{run.profile}_{run.asked}_change{run.change}_seed{run.seed}{tail}"


def render_adaptation(
    suite_dir: str | os.PathLike,
    method: str = "proposed",
    change: int = 0,
    seed: int = 0,
    profile: str | None = None,
    out: str | os.PathLike | None = None,
    iterations: int | None = None,
) -> Rendered:
    """Re-run one adaptation of a MuJoCo suite folder and draw it before and after.

    Args:
      suite_dir: one suite's results folder (manifest.json, pretrain/).
      method: a method label of the suite (``proposed``, ``iw``, ``iw@lr=0.02``, ...);
        a MuJoCo alias (a name not run again because its numbers equal another's) is
        the method it equals.
      change, seed: the run's change and seed indices (as in runs.csv).
      profile: one of the suite's profiles (None: the first the suite ran).
      out: output folder (default ``<suite_dir>/render/<run name>``).
      iterations: adapt only this many iterations (1..the sweep's), a quick look: the
        scores are the sweep's first ``iterations``; the folder and ``after`` file names
        say so.

    Returns:
      :class:`Rendered`: the files, the two episodes' returns, the re-run's and the
      sweep's scores per iteration.
    """
    run = resolve_run(suite_dir, method, change, seed, profile, iterations)
    out = pathlib.Path(out) if out is not None else run.suite_dir / RENDER_DIR / _name(run)
    if out.exists() and not out.is_dir():
        raise ValueError(f"output {out} is a file, not a folder")
    theta_prev, pc = _pretrained(run)
    recorded = _recorded_curve(run)
    ep = rerun(run, theta_prev, pc)
    return _write(run, ep, recorded, out)


@dataclasses.dataclass
class _Episodes:
    """The re-run's results: M_t's params, the scores [J], the two episodes' states
    (stacked over T) and returns."""

    env_params: object
    curve: np.ndarray
    before: object
    after: object
    before_return: float
    after_return: float
    stale: bool


def rerun(run: _Run, theta_prev, pc: int) -> _Episodes:
    """Phase 2: the adaptation as the sweep ran it (key, env params, method numbers,
    TrainConfig), then one deterministic episode of each policy on M_t."""
    import jax
    import jax.numpy as jnp

    from irljax.plan import adapt_keys, method_table, profile_change_params
    from irljax.store import code_version
    from irljax.train import make_adapt, make_env

    stale = run.manifest.get("code_version") != code_version()
    if stale:
        warnings.warn(
            f"{run.suite_dir} was written by code {run.manifest.get('code_version')}, this is "
            f"{code_version()}: the re-run may differ from the sweep's run",
            stacklevel=3,
        )
    suite, ov = run.suite, run.manifest.get("method_overrides") or {}
    _, new = profile_change_params(suite, run.manifest.get("env_overrides") or {})
    env_params = jax.tree.map(lambda x: x[pc], new)
    env = make_env(suite.env)
    env.validate(env_params, batch_dims=0)
    method_params = jax.tree.map(lambda x: x[run.variant], method_table(suite, ov)[0])
    key = adapt_keys(suite, np.array([run.change]), np.array([run.seed]))[0]
    cfg = run.cfg.replace(iterations=run.iterations)
    theta_prev = jax.tree.map(jnp.asarray, theta_prev)
    adapted, metrics = jax.jit(make_adapt(cfg))(key, env_params, theta_prev, method_params)
    episode = _episode_fn(cfg, env)
    ep_key = jax.random.fold_in(key, 1)  # the same start for both policies
    before, ret_before = episode(ep_key, env_params, theta_prev, method_params)
    after, ret_after = episode(ep_key, env_params, adapted, method_params)
    return _Episodes(
        env_params,
        np.asarray(metrics.avg_return, np.float64),
        before,
        after,
        float(ret_before),
        float(ret_after),
        stale,
    )


def _write(run: _Run, ep: _Episodes, recorded, out: pathlib.Path) -> Rendered:
    """Phase 3: before/after HTML (brax viewer), render.json and index.html."""
    from envs.render import rollout_html

    short = run.iterations < run.cfg.iterations
    after_name = (
        f"after_iters{run.iterations}of{run.cfg.iterations}.html" if short else "after.html"
    )
    env = run.suite.env
    before = rollout_html(env, ep.env_params, ep.before, out / "before.html")
    after = rollout_html(env, ep.env_params, ep.after, out / after_name)
    frames = int(np.shape(ep.before.data.qpos)[0])
    n = run.iterations
    info = {
        "suite": run.suite.name,
        "env": env,
        "profile": run.profile,
        "method": run.asked,
        "method_run": run.method,
        "change": run.change,
        "seed": run.seed,
        "iterations": n,
        "sweep_iterations": run.cfg.iterations,
        "frames": frames,
        "episode": "deterministic (the policy's mean action), one episode, the same reset",
        "before": {"file": before.name, "return": ep.before_return},
        "after": {"file": after.name, "return": ep.after_return},
        "score_first": float(ep.curve[0]),
        "score_last": float(ep.curve[-1]),
        "recorded_score_first": None if recorded is None else float(recorded[0]),
        "recorded_score_at_last": (
            None if recorded is None or len(recorded) < n else float(recorded[n - 1])
        ),
        "code_version_differs": ep.stale,
    }
    (out / "render.json").write_text(json.dumps(info, indent=2))
    index = out / "index.html"
    index.write_text(index_html(info))
    return Rendered(
        out, before, after, index, ep.before_return, ep.after_return, ep.curve, recorded, frames
    )
