"""Named suites: an environment plus the paper's protocol settings for it (SPEC section 5)."""

from __future__ import annotations

import dataclasses

from irljax.methods import method_overrides
from irljax.profiles import PROFILES

# The navigation methods of Tables I-III, the Fig. 8 ablation (None = pretrained,
# PR+IW = proposed) and the public-code variants.
NAV_METHODS = (
    "random",
    "pretrained",
    "prpg",
    "proposed",
    "pr",
    "iw",
    "rwr1",
    "rwr2",
    "rwr3",
    "proposed-ref",
    "pr-ref",
    "iw-ref",
)
# MuJoCo: Tables IV-V's four, the ablation's PR and IW, and the authors' mechanism under
# the paper's learner (``proposed-ref``; ``pr-ref``/``iw-ref`` add nothing there: the
# authors never relax on MuJoCo, so both equal ``pretrained``/``proposed-ref`` with
# gamma 0.95).
MUJOCO_METHODS = ("random", "pretrained", "prpg", "proposed", "pr", "iw", "proposed-ref")
# The authors' adaptation iterations (reacher_v*.sh, swimmer.sh, hopper.sh, cheetah.sh);
# the paper states Reacher's 500 only.
MUJOCO_ITERATIONS = {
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
# The authors' mechanisms under another learner: only where they differ from what
# the profile's own method names mean.
REF_METHODS = ("proposed-ref", "pr-ref", "iw-ref")
REF_PROFILES = ("paper", "modern")
# Step-size control (issue 9 item 5): these methods also run at each lr of the grid.
LR_GRID = (0.005, 0.01, 0.02, 0.03, 0.05)
LR_METHODS = ("pretrained", "iw")


@dataclasses.dataclass(frozen=True)
class Suite:
    """One experiment: ``changes`` random changes M_{t-1} -> M_t of ``env``, each
    pretrained from scratch once per profile, then every method of every profile adapts
    with ``seeds`` seeds.

    ``pretrain_iterations`` None = each profile's own length (:mod:`irljax.profiles`).
    ``lr_grid``: the methods ``lr_methods`` also run at each of these learning rates
    (labelled ``<method>@lr=<value>``), the step-size control of every profile.
    """

    name: str
    env: str
    iterations: int
    pretrain_iterations: int | None
    batch_episodes: int
    changes: int = 20
    seeds: int = 5
    methods: tuple[str, ...] = NAV_METHODS
    suite_kind: str = "navigation"
    learner: str = "reinforce"
    seed: int = 0
    profiles: tuple[str, ...] = PROFILES
    lr_grid: tuple[float, ...] = LR_GRID
    lr_methods: tuple[str, ...] = LR_METHODS

    def __post_init__(self):
        valid = method_overrides(self.suite_kind)
        bad = [m for m in self.methods if m not in valid]
        if bad:
            raise ValueError(f"unknown method(s) {bad}; valid methods: {', '.join(valid)}")
        if not self.methods:
            raise ValueError("a suite needs at least one method")
        for f in ("methods", "profiles"):
            v = tuple(getattr(self, f))
            dup = sorted({x for x in v if v.count(x) > 1})
            if dup:
                raise ValueError(f"{f} listed twice: {dup}")
            object.__setattr__(self, f, v)
        if not self.profiles:
            raise ValueError("a suite needs at least one profile")
        bad = [p for p in self.profiles if p not in PROFILES]
        if bad:
            raise ValueError(f"unknown profile(s) {bad}; valid profiles: {', '.join(PROFILES)}")
        for f in ("iterations", "batch_episodes", "changes", "seeds"):
            v = getattr(self, f)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"{f} must be a positive integer, got {v!r}")
        v = self.pretrain_iterations
        if v is not None and (isinstance(v, bool) or not isinstance(v, int) or v < 1):
            raise ValueError(f"pretrain_iterations must be a positive integer or None, got {v!r}")
        if (
            isinstance(self.seed, bool)
            or not isinstance(self.seed, int)
            or not 0 <= self.seed < 2**31
        ):
            raise ValueError(f"seed must be an integer in 0..2**31-1, got {self.seed!r}")
        grid = tuple(float(x) for x in self.lr_grid)
        if any(not (x > 0 and x < 10) for x in grid):
            raise ValueError(f"lr_grid values must be in (0, 10), got {self.lr_grid!r}")
        object.__setattr__(self, "lr_grid", grid)
        object.__setattr__(self, "lr_methods", tuple(self.lr_methods))
        bad = [m for m in self.lr_methods if m not in valid]
        if bad:
            raise ValueError(f"unknown lr_methods {bad}; valid methods: {', '.join(valid)}")

    def profile_methods(self, profile: str) -> tuple[str, ...]:
        """The method names run under ``profile`` (the authors' ``-ref`` mechanisms only
        under profiles whose own names mean something else).

        On MuJoCo a method whose numbers equal an earlier one's under the profile is not
        run again (under ``public-code`` the authors never relax there, so ``pr`` is
        ``pretrained`` and ``iw`` is ``proposed``): :meth:`aliases` names them."""
        names = tuple(m for m in self.methods if m not in REF_METHODS or profile in REF_PROFILES)
        if self.suite_kind == "navigation":
            return names
        dup = self.aliases(profile)
        return tuple(m for m in names if m not in dup)

    def aliases(self, profile: str) -> dict[str, str]:
        """{method: the earlier method with the same numbers} under ``profile`` (MuJoCo
        suites only; navigation runs every name)."""
        if self.suite_kind == "navigation":
            return {}
        from irljax import profiles as P

        prof = P.get_profile(profile, self.suite_kind)
        seen: dict[tuple, str] = {}
        out = {}
        for m in self.methods:
            if m in REF_METHODS and profile not in REF_PROFILES:
                continue
            v = P.method_values(prof, self.name, m, self.suite_kind)
            key = tuple(sorted(v.items()))
            if key in seen:
                out[m] = seen[key]
            else:
                seen[key] = m
        return out

    @property
    def runs(self) -> int:
        n = 0
        for p in self.profiles:
            ms = self.profile_methods(p)
            n += len(ms) + len(self.lr_grid) * sum(m in ms for m in self.lr_methods)
        return (
            n * self.changes * self.seeds
        )  # an upper bound: grid lrs equal to the profile's are skipped


SUITES: dict[str, Suite] = {
    "nav-I": Suite("nav-I", "nav-I", iterations=100, pretrain_iterations=None, batch_episodes=20),
    "nav-II": Suite(
        "nav-II", "nav-II", iterations=500, pretrain_iterations=None, batch_episodes=20
    ),
    "nav-III": Suite(
        "nav-III", "nav-III", iterations=100, pretrain_iterations=None, batch_episodes=20
    ),
}
# MuJoCo suites run no step-size grid (TRPO's step is its KL bound, not lr; Reacher's
# grid is available with --lr-grid).
for _t in ("I", "II", "III", "II-wide", "III-wide"):
    SUITES[f"reacher-{_t}"] = Suite(
        f"reacher-{_t}",
        f"reacher-{_t}",
        iterations=MUJOCO_ITERATIONS[f"reacher-{_t}"],
        pretrain_iterations=None,
        batch_episodes=50,
        methods=MUJOCO_METHODS,
        suite_kind="mujoco-reacher",
        lr_grid=(),
    )
# ``hopper-released``: the Hopper task with the authors' released reward and fall
# termination (every profile; SPEC s.9), beside ``hopper`` (Table V's form).
for _e, _env in (
    ("swimmer", "swimmer"),
    ("hopper", "hopper"),
    ("hopper-released", "hopper"),
    ("halfcheetah", "halfcheetah"),
):
    SUITES[_e] = Suite(
        _e,
        _env,
        iterations=MUJOCO_ITERATIONS[_e],
        pretrain_iterations=None,
        batch_episodes=50,
        methods=MUJOCO_METHODS,
        suite_kind="mujoco",
        learner="trpo",
        lr_grid=(),
    )
MUJOCO_SUITES = tuple(MUJOCO_ITERATIONS)

NAVIGATION_SUITES = ("nav-I", "nav-II", "nav-III")


def get_suite(name: str, **overrides) -> Suite:
    """A named suite with field overrides (e.g. ``changes=3``). Clear errors for bad names/keys."""
    if name not in SUITES:
        raise ValueError(f"unknown suite {name!r}; valid suites: {', '.join(SUITES)}")
    valid = {f.name for f in dataclasses.fields(Suite)}
    bad = sorted(set(overrides) - valid)
    if bad:
        raise ValueError(f"unknown suite option(s) {bad}; valid: {', '.join(sorted(valid))}")
    return dataclasses.replace(SUITES[name], **overrides)
