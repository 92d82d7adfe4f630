"""Named suites: an environment plus the paper's protocol settings for it (SPEC section 5)."""

from __future__ import annotations

import dataclasses

from irljax.methods import method_overrides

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


@dataclasses.dataclass(frozen=True)
class Suite:
    """One experiment: ``changes`` random changes M_{t-1} -> M_t of ``env``, each
    pretrained from scratch once, then every method adapts with ``seeds`` seeds."""

    name: str
    env: str
    iterations: int
    pretrain_iterations: int
    batch_episodes: int
    changes: int = 20
    seeds: int = 5
    methods: tuple[str, ...] = NAV_METHODS
    suite_kind: str = "navigation"
    learner: str = "reinforce"
    seed: int = 0

    def __post_init__(self):
        valid = method_overrides(self.suite_kind)
        bad = [m for m in self.methods if m not in valid]
        if bad:
            raise ValueError(f"unknown method(s) {bad}; valid methods: {', '.join(valid)}")
        if not self.methods:
            raise ValueError("a suite needs at least one method")
        for f in ("iterations", "pretrain_iterations", "batch_episodes", "changes", "seeds"):
            v = getattr(self, f)
            if not isinstance(v, int) or v < 1:
                raise ValueError(f"{f} must be a positive integer, got {v!r}")
        object.__setattr__(self, "methods", tuple(self.methods))

    @property
    def runs(self) -> int:
        return len(self.methods) * self.changes * self.seeds


SUITES: dict[str, Suite] = {
    "nav-I": Suite("nav-I", "nav-I", iterations=100, pretrain_iterations=300, batch_episodes=20),
    "nav-II": Suite("nav-II", "nav-II", iterations=500, pretrain_iterations=500, batch_episodes=20),
    "nav-III": Suite(
        "nav-III", "nav-III", iterations=100, pretrain_iterations=300, batch_episodes=20
    ),
}
for _t in ("I", "II", "III"):
    SUITES[f"reacher-{_t}"] = Suite(
        f"reacher-{_t}",
        f"reacher-{_t}",
        iterations=500,
        pretrain_iterations=500,
        batch_episodes=50,
        methods=MUJOCO_METHODS,
        suite_kind="mujoco-reacher",
    )
for _e in ("swimmer", "hopper", "halfcheetah"):
    SUITES[_e] = Suite(
        _e,
        _e,
        iterations=200,
        pretrain_iterations=300,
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
