"""Registers the MJX environments; imports no MuJoCo (the factories' module does)."""

from envs import register

_MOD = "envs.mjx_envs"

register("reacher-I", _MOD, "reacher_type1", "MJX Reacher, the target changes (Type I)")
register(
    "reacher-II",
    _MOD,
    "reacher_type2",
    "MJX Reacher, elbow range and link0 radius/mass/inertia change (Type II, the authors' change)",
)
register("reacher-III", _MOD, "reacher_type3", "MJX Reacher, target and physics change (Type III)")
register(
    "reacher-II-wide",
    _MOD,
    "reacher_type2_wide",
    "MJX Reacher Type II plus joint0 damping/armature in [0.5, 2] (wider than the authors')",
)
register(
    "reacher-III-wide",
    _MOD,
    "reacher_type3_wide",
    "MJX Reacher Type III with reacher-II-wide's physics change",
)
register("swimmer", _MOD, "swimmer", "MJX Swimmer, the goal velocity changes in [0, 2]")
register("hopper", _MOD, "hopper", "MJX Hopper, the goal velocity changes in [0, 2]")
register("halfcheetah", _MOD, "halfcheetah", "MJX HalfCheetah, the goal velocity changes in [0, 2]")
