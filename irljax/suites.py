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
MUJOCO_METHODS = ("random", "pretrained", "prpg", "proposed", "pr", "iw")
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
        under profiles whose own names mean something else)."""
        return tuple(m for m in self.methods if m not in REF_METHODS or profile in REF_PROFILES)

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
for _t in ("I", "II", "III"):
    SUITES[f"reacher-{_t}"] = Suite(
        f"reacher-{_t}",
        f"reacher-{_t}",
        iterations=500,
        pretrain_iterations=None,
        batch_episodes=50,
        methods=MUJOCO_METHODS,
        suite_kind="mujoco-reacher",
    )
for _e in ("swimmer", "hopper", "halfcheetah"):
    SUITES[_e] = Suite(
        _e,
        _e,
        iterations=200,
        pretrain_iterations=None,
        batch_episodes=50,
        methods=MUJOCO_METHODS,
        suite_kind="mujoco",
        learner="trpo",
    )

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
