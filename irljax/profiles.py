"""Profiles: named sets of every number that separates the paper as printed, the
authors' public code, a corrected estimator and a modern learner (SPEC section 8).

A profile fixes, for a suite kind, (1) the base learner's numbers shared by every method,
(2) what each method name means under it (e.g. ``proposed`` under ``public-code`` is the
authors' PR + IW), (3) environment parameters that differ (goal test, control cost) and
(4) the pretraining length. All of it is data: a sweep runs profiles x methods x
changes x seeds in one compiled program. Every value carries its source: a paper line,
an authors' file (github.com/HeyuanMingong/irl_cs), or our choice with the reason
(:func:`describe` prints them; ``irljax list`` shows the profiles).
"""

from __future__ import annotations

import dataclasses
import math

from irljax import methods as M

PROFILES = ("paper", "public-code", "corrected", "modern")
INF = math.inf


@dataclasses.dataclass(frozen=True)
class Profile:
    """One profile for one suite kind.

    learner: MethodParams numbers for every method (and pretraining).
    methods: suite name (``*`` = all) -> method name -> extra MethodParams numbers.
    env: EnvParams fields replaced in both M_{t-1} and M_t (per suite name, ``*`` = all).
    pretrain_iterations: suite name -> pretraining iterations.
    sources: field -> where the value comes from.
    """

    name: str
    summary: str
    learner: dict
    methods: dict
    env: dict
    pretrain_iterations: dict
    sources: dict


# -- navigation (Table I-III, Fig. 8) ------------------------------------------
_PAPER_LEARNER = dict(
    adam=0.0,
    lr=0.01,
    baseline=0.0,
    gamma=0.99,
    tanh_mean=0.0,
    normalize_actions=0.0,
    init_log_std=0.0,
    xavier_init=1.0,
)
_PAPER_SOURCES = {
    "adam": "paper Alg. 1 line 11 / Alg. 2: plain gradient ascent theta += alpha grad J",
    "lr": "paper Sec. IV-B: learning rate alpha = 0.01",
    "baseline": "paper Alg. 1 lines 6, 9 and eq. 13: no baseline",
    "gamma": "paper Sec. IV-A: gamma = 0.99",
    "tanh_mean": "paper eq. 3 / SPEC s.8: Gaussian MLP with a linear mean",
    "normalize_actions": "paper Sec. IV-B: actions are 2-D velocities clipped to [-0.1, 0.1]",
    "init_log_std": "SPEC s.8: std 1 (paper silent; rllab and the public code use 1)",
    "xavier_init": "our choice (paper silent): the authors' Xavier-uniform, zero bias "
    "(myrllib/policies/policy.py weight_init), the code that produced the paper's numbers",
    "relaxed_episodes": "paper Sec. IV-B: k = 100 burn-in episodes",
    "relax_kind": "paper eq. 9: Uniform(A(s)) during the k burn-in episodes",
    "ratio_kind": "paper eq. 11 as printed: product up to t times the reward-to-go from t",
    "ratio_clip": "paper eq. 11 as printed: no truncation",
    "u0, du": "our choice (paper silent on values): u0 = 1, du = 1 per iteration",
    "w_lo, w_hi": "paper Theorem 1 asks for bounded weights; values ours: [0.05, 20]",
    "prpg": "paper Appendix Alg. 4; values from the public code (main.py: UPSILON 0.01, "
    "PSI 1.0, NU 0.8, RMAX 200)",
    "goal test": "paper Sec. IV-B: terminate within 0.01 of the goal (a disc)",
    "ctrl_cost": "paper: 'a control cost'; value 0.01 from the public code (navigation.py)",
    "pretrain_iterations": "our choice (paper silent): the authors' scripts, 100 / 500 / 100",
}
_PAPER_METHODS = {
    "proposed": dict(ratio_clip=INF),
    "pr": dict(ratio_clip=INF),
    "pr+iw": dict(ratio_clip=INF),
    "prpg": dict(ratio_clip=INF),
    "proposed-ref": dict(ratio_clip=INF),
    "pr-ref": dict(ratio_clip=INF),
}
_AUTHORS_PRETRAIN = {"nav-I": 100, "nav-II": 500, "nav-III": 100}

_PUBLIC_LEARNER = dict(
    adam=0.0,
    lr=0.01,
    baseline=0.0,
    gamma=0.95,
    tanh_mean=1.0,
    normalize_actions=0.0,
    init_log_std=0.0,
    xavier_init=1.0,
)
_PUBLIC_SOURCES = {
    "adam": "reinforce.py: torch.optim.SGD",
    "lr": "main.py: --lr default 1e-2",
    "baseline": "reinforce.py: loss = -weighted_mean(log_probs * returns): no baseline",
    "gamma": "episodes/episode.py, samplers/sampler.py: gamma = 0.95",
    "tanh_mean": "policies/normal_mlp.py: mu = torch.tanh(mu)",
    "normalize_actions": "envs/__init__.py: navigation registered without a normalising "
    "wrapper; navigation.py clips the raw sample to +-0.1",
    "init_log_std": "normal_mlp.py: init_std = 1.0",
    "xavier_init": "policies/policy.py weight_init: xavier_uniform_, bias zero",
    "relaxed_episodes": "main.py: RELAX_ITERS = 1 (Types I, II), 2 (Type III) iterations "
    "of m = 20 episodes",
    "relax_kind": "main.py: policy_relax = a fresh NormalMLPPolicy",
    "ratio_kind": "reinforce.py: smoothed per-step product (PR_SMOOTH 0.1), "
    "weighted_normalize across the batch, shifted to min 0",
    "weight_kind": "reinforce.py: zscore(max_j m_j - m_i) shifted to min 0 (IW_INV); the "
    "loss is the mean over episodes of each episode's mean over its steps",
    "prpg": "main.py: UPSILON 0.01, PSI 1.0, NU 0.8, RMAX 200; reused batches take "
    "the PR (reference) ratio",
    "score": "main.py: rewards[idx] = the target policy's batch (sampled again in relaxed "
    "and reused iterations)",
    "goal test": "navigation.py: done = |dx| < 0.01 and |dy| < 0.01",
    "ctrl_cost": "navigation.py: 0.01 (Types I, II), none in Type III",
    "pretrain_iterations": "the authors' scripts: 100 / 500 / 100",
    "rwr": "not in the public code: the RWR transforms under the authors' learner",
}


def _public_methods(relax_episodes: float) -> dict:
    ref = dict(
        relaxed_episodes=relax_episodes,
        relax_kind=M.RELAX_NETWORK,
        ratio_kind=M.RATIO_REFERENCE,
    )
    return {
        "proposed": dict(**ref, weight_kind=M.WEIGHT_IW_REFERENCE),
        "pr+iw": dict(**ref, weight_kind=M.WEIGHT_IW_REFERENCE),
        "pr": ref,
        "iw": dict(weight_kind=M.WEIGHT_IW_REFERENCE),
        "prpg": dict(ratio_kind=M.RATIO_REFERENCE),
    }


_CORRECTED_SOURCES = {
    **{k: v for k, v in _PAPER_SOURCES.items() if k not in ("relax_kind", "ratio_kind")},
    "relax_kind": "ours: during the k burn-in episodes each episode is Uniform(A) with "
    "probability relax_mix = 0.5, else pi_theta (defensive mixture; covers pi_theta's "
    "support; methods.mixture_log_ratio argues it)",
    "ratio_kind": "ours: per-decision importance sampling, each reward weighted by its own "
    "cumulative ratio (Precup, Sutton & Singh 2000): unbiased",
}
_CORRECTED_RELAX = dict(
    relax_kind=M.RELAX_MIXTURE, ratio_kind=M.RATIO_PER_DECISION, ratio_clip=INF, relax_mix=0.5
)

_MODERN_LEARNER = dict(
    adam=1.0,
    lr=0.01,
    baseline=1.0,
    gamma=0.99,
    tanh_mean=0.0,
    normalize_actions=1.0,
    init_log_std=0.0,
    xavier_init=0.0,
)
_MODERN_SOURCES = {
    **_PAPER_SOURCES,
    "adam": "ours: Adam (rllab's VPG, the paper's benchmark [14])",
    "baseline": "ours: time-dependent batch-mean baseline b_t (rllab VPG)",
    "normalize_actions": "ours: policy acts in [-1, 1]^A mapped onto the box (rllab normalize)",
    "xavier_init": "ours: flax's lecun-normal kernels, zero bias",
    "pretrain_iterations": "ours: 300 / 500 / 300 (converged under Adam; the first "
    "recorded Table I used these)",
}


def _navigation(name: str) -> Profile:
    paper_env = {"*": dict(square_goal_test=0.0, ctrl_cost=0.01)}
    if name == "paper":
        return Profile(
            name,
            "the paper as printed: plain gradient ascent, no baseline, raw actions, "
            "uniform relaxation, eq. 11 as printed",
            _PAPER_LEARNER,
            {"*": _PAPER_METHODS},
            paper_env,
            _AUTHORS_PRETRAIN,
            _PAPER_SOURCES,
        )
    if name == "public-code":
        methods = {s: _public_methods(40.0 if s == "nav-III" else 20.0) for s in _AUTHORS_PRETRAIN}
        return Profile(
            name,
            "the authors' public code as published (HeyuanMingong/irl_cs)",
            _PUBLIC_LEARNER,
            methods,
            {
                "*": dict(square_goal_test=1.0, ctrl_cost=0.01),
                "nav-III": dict(square_goal_test=1.0, ctrl_cost=0.0),
            },
            _AUTHORS_PRETRAIN,
            _PUBLIC_SOURCES,
        )
    if name == "corrected":
        methods = {k: dict(_CORRECTED_RELAX) for k in ("proposed", "pr", "pr+iw")}
        methods["prpg"] = dict(ratio_kind=M.RATIO_PER_DECISION, ratio_clip=INF)
        return Profile(
            name,
            "the paper's learner and method with an unbiased per-decision estimator and a "
            "relaxation that covers the target policy's support",
            _PAPER_LEARNER,
            {"*": methods},
            paper_env,
            _AUTHORS_PRETRAIN,
            _CORRECTED_SOURCES,
        )
    if name == "modern":
        return Profile(
            name,
            "a strong learner (Adam, baseline, normalised actions) under the paper's method",
            _MODERN_LEARNER,
            {"*": _PAPER_METHODS},
            paper_env,
            {"nav-I": 300, "nav-II": 500, "nav-III": 300},
            _MODERN_SOURCES,
        )
    raise ValueError(f"unknown profile {name!r}; valid profiles: {', '.join(PROFILES)}")


# -- MuJoCo (Tables IV, V) -------------------------------------------------------
# The authors' scripts (reacher_v*.sh, swimmer.sh, hopper.sh, cheetah.sh): pretraining
# iterations. HalfCheetah's 2000 x 20 changes x 5 seeds is hours of GPU (SPEC s.9): a
# GPU run states the reduced length it used (--pretrain-iterations).
_MUJOCO_PRETRAIN = {
    "reacher-I": 500,
    "reacher-II": 500,
    "reacher-III": 500,
    "reacher-II-wide": 500,
    "reacher-III-wide": 500,
    "swimmer": 100,
    "hopper": 500,
    "hopper-released": 500,
    "halfcheetah": 2000,
}
_MODERN_MUJOCO_PRETRAIN = {
    "reacher-I": 500,
    "reacher-II": 500,
    "reacher-III": 500,
    "reacher-II-wide": 500,
    "reacher-III-wide": 500,
    "*": 300,
}
# Suites on the Hopper asset: the authors' IW direction there is IW_INV False.
_HOPPER_SUITES = ("hopper", "hopper-released")
# Every profile: the released Hopper reward (max(0, 2.15 - ...) with fall termination).
_RELEASED = {"hopper-released": dict(released_reward=1.0)}


def _mujoco(name: str, suite_kind: str) -> Profile:
    """MuJoCo suites (SPEC section 9): REINFORCE on Reacher, TRPO on locomotion."""
    base = _navigation(name)
    learner = dict(base.learner)
    sources = {k: v for k, v in base.sources.items() if k not in ("goal test", "ctrl_cost")}
    learner["normalize_actions"] = 1.0 if name == "modern" else 0.0
    sources["normalize_actions"] = (
        "MuJoCo action boxes are [-1, 1]: raw and normalised actions coincide"
    )
    sources["relaxed_episodes"] = "paper Sec. IV-C: k = 200 burn-in episodes, m = 50"
    sources["pretrain_iterations"] = (
        "the authors' scripts: Reacher 500, Swimmer 100, Hopper 500, HalfCheetah 2000"
        if name != "modern"
        else "ours: Reacher 500, locomotion 300"
    )
    pretrain = _MUJOCO_PRETRAIN if name != "modern" else _MODERN_MUJOCO_PRETRAIN
    env: dict = dict(_RELEASED)
    # The authors' mechanism under this profile's learner, with their Hopper direction.
    ref_hopper = {"proposed-ref": dict(iw_invert=0.0)}
    if name in ("paper", "corrected"):
        learner["max_kl"] = 1e-3
        sources["max_kl"] = "paper silent on TRPO's step; the authors' trpo.py: max_kl 1e-3"
        methods = {k: dict(ratio_clip=INF) for k in ("proposed", "pr", "pr+iw", "prpg")}
        if name == "corrected":
            methods.update({k: dict(_CORRECTED_RELAX) for k in ("proposed", "pr", "pr+iw")})
            methods["prpg"] = dict(ratio_kind=M.RATIO_PER_DECISION, ratio_clip=INF)
        table = {"*": methods, **{h: {**methods, **ref_hopper} for h in _HOPPER_SUITES}}
    elif name == "public-code":
        learner["max_kl"] = 1e-3
        sources["max_kl"] = "algorithms/trpo.py: max_kl 1e-3, cg_iters 10, cg_damping 1e-2"
        ref = dict(relaxed_episodes=0.0, weight_kind=M.WEIGHT_IW_REFERENCE)
        methods = {
            "proposed": ref,
            "pr+iw": ref,
            "pr": dict(relaxed_episodes=0.0),
            "iw": dict(weight_kind=M.WEIGHT_IW_REFERENCE),
            "prpg": dict(ratio_kind=M.RATIO_REFERENCE),
        }
        hopper = {k: dict(v, iw_invert=0.0) for k, v in methods.items() if "weight_kind" in v}
        table = {"*": methods, **{h: {**methods, **hopper} for h in _HOPPER_SUITES}}
        sources["relaxed_episodes"] = "main.py: RELAX_ITERS = 0 on every MuJoCo task"
        sources["weight_kind"] = "trpo.py / reinforce.py: the reference IW; IW_INV False on Hopper"
        sources["prpg"] = "main.py: NU 0.5 on locomotion, 0.8 on Reacher; RMAX 200"
        before = dict(reward_before_step=1.0)
        env = {
            **env,
            "reacher-I": before,
            "reacher-II": dict(before, ctrl_cost=1.0, target=0.1),
            "reacher-III": dict(before, ctrl_cost=1.0),
            "reacher-II-wide": dict(before, ctrl_cost=1.0, target=0.1),
            "reacher-III-wide": dict(before, ctrl_cost=1.0),
        }
        sources["ctrl_cost"] = "mujoco/reacher.py: 0.01 on Type I, 1.0 on Types II/III"
        sources["reward_before_step"] = "mujoco/reacher.py: the distance before the step"
        sources["target"] = "mujoco/reacher.py: Type II target fixed at (0.1, 0.1)"
    else:  # modern
        methods = {k: dict(ratio_clip=INF) for k in ("proposed", "pr", "pr+iw", "prpg")}
        table = {"*": methods, **{h: {**methods, **ref_hopper} for h in _HOPPER_SUITES}}
        sources["max_kl"] = "ours: 0.01 (TRPO's usual bound)"
    sources["hopper reward"] = (
        "suite hopper: Table V's form -|v - v_goal| - 0.05|a|^2 (Table V's returns are "
        "negative); suite hopper-released: the released code's max(0, 2.15 - |v - v_goal| "
        "- 0.05|a|^2) with gym's fall termination (myrllib/envs/mujoco/hopper.py), every "
        "profile"
    )
    if name != "public-code":
        sources["proposed-ref"] = (
            "the authors' IW (reference form, no relaxation on MuJoCo) under this profile's "
            "learner; IW_INV False on the Hopper suites as in their main.py"
        )
    return Profile(name, base.summary, learner, table, env, pretrain, sources)


def get_profile(name: str, suite_kind: str = "navigation") -> Profile:
    """The profile ``name`` for a suite kind (``navigation``, ``mujoco-reacher``,
    ``mujoco``). Raises ValueError listing the valid names."""
    if name not in PROFILES:
        raise ValueError(f"unknown profile {name!r}; valid profiles: {', '.join(PROFILES)}")
    if suite_kind == "navigation":
        return _navigation(name)
    if suite_kind in ("mujoco-reacher", "mujoco"):
        return _mujoco(name, suite_kind)
    raise ValueError(f"unknown suite kind {suite_kind!r}; valid: {', '.join(M.SUITE_KINDS)}")


def _per_suite(table: dict, suite: str, default=None):
    if suite in table:
        return table[suite]
    return table.get("*", default)


def method_values(profile: Profile, suite: str, method: str, suite_kind: str, **overrides) -> dict:
    """The numbers of ``method`` under ``profile`` in ``suite`` (validated when built).

    Precedence: BASE < the method's own table < the profile's learner < the profile's
    meaning of the method < user overrides.
    """
    base = M.method_values(method, suite_kind)
    per_method = _per_suite(profile.methods, suite, {}).get(method, {})
    values = {**base, **profile.learner, **per_method, **overrides}
    return M.method_values(method, suite_kind, **values)


def env_overrides(profile: Profile, suite: str) -> dict:
    return dict(_per_suite(profile.env, suite, {}))


def pretrain_iterations(profile: Profile, suite: str) -> int:
    v = _per_suite(profile.pretrain_iterations, suite)
    if v is None:
        raise ValueError(f"profile {profile.name!r} has no pretraining length for {suite!r}")
    return int(v)


def pretrain_lengths(
    profiles, suite: str, suite_kind: str, fixed: int | None = None
) -> dict[str, int]:
    """{profile: pretraining iterations it runs in ``suite``}: ``fixed`` for every profile
    where given (``--pretrain-iterations``, recorded as the suite's
    ``pretrain_iterations``), else each profile's own length (:func:`pretrain_iterations`).
    The one rule the sweep (:func:`irljax.plan.pretrain_lengths`) and the report (which
    reads it back from a manifest) share."""
    if fixed is not None:
        return {str(p): fixed for p in profiles}
    return {str(p): pretrain_iterations(get_profile(str(p), suite_kind), suite) for p in profiles}


def describe(name: str, suite_kind: str = "navigation") -> str:
    """Every value of a profile with its source, as text."""
    p = get_profile(name, suite_kind)
    lines = [f"{p.name}: {p.summary}"]
    for k, v in p.learner.items():
        lines.append(f"  {k} = {v}    [{p.sources.get(k, 'BASE')}]")
    for k, v in p.sources.items():
        if k not in p.learner:
            lines.append(f"  {k}: {v}")
    return "\n".join(lines)
