"""Registers the MJX environments; imports no MuJoCo (the factories' module does)."""

from envs import register

_MOD = "envs.mjx_envs"

register("reacher-I", _MOD, "reacher_type1", "MJX Reacher, the target changes (Type I)")
register(
    "reacher-II",
    _MOD,
    "reacher_type2",
    "MJX Reacher, link0 radius/mass/inertia, joint0 damping/armature, elbow range change (Type II)",
)
register("reacher-III", _MOD, "reacher_type3", "MJX Reacher, target and physics change (Type III)")
register("swimmer", _MOD, "swimmer", "MJX Swimmer, the goal velocity changes in [0, 2]")
register("hopper", _MOD, "hopper", "MJX Hopper, the goal velocity changes in [0, 2]")
register("halfcheetah", _MOD, "halfcheetah", "MJX HalfCheetah, the goal velocity changes in [0, 2]")
