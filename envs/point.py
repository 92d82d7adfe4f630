"""2-D point navigation and puddle worlds (paper Section IV-B, Fig. 4).

* ``nav-I``   (Type I): the goal moves; start at the origin, no puddles.
* ``nav-II``  (Type II): three puddles move; start (-0.5, -0.5), goal (0.5, 0.5) fixed.
* ``nav-III`` (Type III): goal and puddles move; start at the origin.

Observation: the 2-D position. Action: a 2-D velocity, clipped to [-0.1, 0.1]^2.
Reward: ``-d(pos, goal) - ctrl_cost * |a|^2 - puddle_penalty * hit`` where ``d`` is
the Euclidean distance (or its square when ``squared_distance`` is 1; the paper's
text says squared, the public code and the scale of Table I use Euclidean).
A move that would end inside a puddle is rejected (the agent stays) and costs
``puddle_penalty``. Done when within ``goal_tolerance`` of the goal (a disc, as the
paper says, or the public code's square ``|dx| < tol and |dy| < tol``: ``square_goal_test``).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

from envs.base import Box, Environment, EnvParamsError, require

PUDDLE_RADII = (0.10, 0.15, 0.20)
MAX_SPEED = 0.1
HALF_WIDTH = 0.5  # the unit square [-0.5, 0.5]^2
# Where :func:`pad_puddles` puts the puddles a world does not have: a point moves at most
# MAX_SPEED per axis and step, so within H steps it stays H * MAX_SPEED from its start
# and never gets near (exactly representable in float32).
INACTIVE_CENTRE = 1.0e6


@struct.dataclass
class PointParams:
    """Everything that differs between two point worlds. Shapes: ``P`` puddles."""

    start: jax.Array  # [2]
    goal: jax.Array  # [2]
    puddle_centers: jax.Array  # [P, 2]
    puddle_radii: jax.Array  # [P]
    ctrl_cost: jax.Array  # []
    puddle_penalty: jax.Array  # []
    goal_tolerance: jax.Array  # []
    squared_distance: jax.Array  # [] 0.0 (Euclidean, default) or 1.0 (squared)
    square_goal_test: jax.Array  # [] 0.0: done when |pos - goal| < tol (the paper's text);
    # 1.0: done when |dx| < tol and |dy| < tol (the public code's navigation.py)


@struct.dataclass
class PointState:
    pos: jax.Array  # [2]
    t: jax.Array  # [] int32


def puddle_hit(pos: jax.Array, params: PointParams) -> jax.Array:
    """True where ``pos`` [..., 2] lies inside (or on) any puddle."""
    if params.puddle_centers.shape[-2] == 0:
        return jnp.zeros(pos.shape[:-1], bool)
    d = jnp.linalg.norm(pos[..., None, :] - params.puddle_centers, axis=-1)
    return jnp.any(d <= params.puddle_radii, axis=-1)


def clear_of_start_and_goal(params: PointParams, margin: float = 1e-3) -> jax.Array:
    """Puddle centres [P, 2] with every puddle that covers the start or the goal (as
    :func:`puddle_hit` counts it) moved to the nearest point at distance >= radius +
    ``margin`` from both: the layout invariant of :meth:`PointWorld.sample_params`.

    Interpolating two valid layouts can break it (a puddle drifting over the start
    freezes the agent: every move is rejected, every episode has the same return). The
    nearest such centre lies on one of the two circles of radius ``radius + margin``
    around start and goal: the radial projection onto one of them, or where they meet.
    """
    s, g = params.start, params.goal
    c, r = params.puddle_centers, params.puddle_radii[:, None]  # [P, 2], [P, 1]
    big = r + margin

    def onto(q):  # radial projection of every centre onto the circle around q
        v = c - q
        n = jnp.linalg.norm(v, axis=-1, keepdims=True)
        u = jnp.where(n > 0, v / jnp.maximum(n, 1e-30), jnp.array([1.0, 0.0]))
        return q + big * u

    d = jnp.linalg.norm(g - s)
    half = jnp.sqrt(jnp.maximum(big**2 - (d / 2) ** 2, 0.0))  # [P, 1]
    normal = jnp.array([s[1] - g[1], g[0] - s[0]]) / jnp.maximum(d, 1e-30)
    meet = (d > 0) & (d < 2 * big)  # [P, 1]: the two circles cross
    mid = (s + g) / 2
    cands = jnp.stack([onto(s), onto(g), mid + half * normal, mid - half * normal])  # [4, P, 2]

    def clear(x):
        return (jnp.linalg.norm(x - s, axis=-1, keepdims=True) > r) & (
            jnp.linalg.norm(x - g, axis=-1, keepdims=True) > r
        )

    ok = clear(cands) & jnp.stack([jnp.ones_like(meet), jnp.ones_like(meet), meet, meet])
    cost = jnp.where(ok, jnp.linalg.norm(cands - c, axis=-1, keepdims=True), jnp.inf)
    best = jnp.take_along_axis(cands, jnp.argmin(cost, axis=0)[None], axis=0)[0]
    return jnp.where(clear(c), c, best)


def pad_puddles(params: PointParams, n_puddles: int, horizon: int) -> PointParams:
    """``params`` (possibly batched) of a world with fewer puddles as params of one with
    ``n_puddles``: the extra puddles (radii from :data:`PUDDLE_RADII`, > 0 as
    :meth:`PointWorld.check_values` requires) are centred at :data:`INACTIVE_CENTRE`,
    out of reach within ``horizon`` steps, so :func:`puddle_hit` is False for them,
    no move is rejected and the puddle term of the reward adds exactly -0.0: a Type I
    world (paper Sec. IV-B, no puddles) runs in Type III's program with the same episodes,
    bit for bit on CPU (benchmarks/RESULTS.md section 2)."""
    centres = np.asarray(params.puddle_centers, np.float32)
    have = centres.shape[-2]
    if have > n_puddles:
        raise EnvParamsError(f"params hold {have} puddles, more than {n_puddles}")
    if have == n_puddles:
        return params
    batch = centres.shape[:-2]
    radii = np.asarray(PUDDLE_RADII[have:n_puddles], np.float32)
    reach = float(np.abs(np.asarray(params.start)).max(initial=0.0)) + horizon * MAX_SPEED
    if not reach < INACTIVE_CENTRE - radii.max():
        raise EnvParamsError(
            f"a point can move {reach:g} from the origin in {horizon} steps, as far as the "
            f"inactive puddles at {INACTIVE_CENTRE:g}: this horizon cannot run without puddles "
            "in a puddle world's program"
        )
    far = np.full(batch + (n_puddles - have, 2), INACTIVE_CENTRE, np.float32)
    return params.replace(
        puddle_centers=jnp.asarray(np.concatenate([centres, far], axis=-2)),
        puddle_radii=jnp.asarray(
            np.concatenate(
                [
                    np.asarray(params.puddle_radii, np.float32),
                    np.broadcast_to(radii, batch + radii.shape),
                ],
                axis=-1,
            )
        ),
    )


class PointWorld(Environment):
    """Point navigation with ``n_puddles`` circular puddles (0 = plain navigation).

    Args:
      name: registry id.
      n_puddles: static number of puddles.
      move_goal / move_puddles: which quantities the change sampler redraws.
      start / goal: fixed values for quantities that are not redrawn.
      horizon: episode length H.
    """

    def __init__(
        self,
        name: str,
        n_puddles: int,
        move_goal: bool,
        move_puddles: bool,
        start=(0.0, 0.0),
        goal=(0.25, 0.25),
        horizon: int = 100,
        squared_distance: bool = False,
    ):
        if n_puddles > len(PUDDLE_RADII):
            raise ValueError(f"at most {len(PUDDLE_RADII)} puddles, got {n_puddles}")
        self.name = name
        self.n_puddles = n_puddles
        self.move_goal = move_goal
        self.move_puddles = move_puddles
        self._start = np.asarray(start, np.float32)
        self._goal = np.asarray(goal, np.float32)
        self.horizon = horizon
        self._squared = float(squared_distance)

    @property
    def observation_space(self) -> Box:
        return Box(np.full(2, -np.inf, np.float32), np.full(2, np.inf, np.float32))

    @property
    def action_space(self) -> Box:
        return Box(np.full(2, -MAX_SPEED, np.float32), np.full(2, MAX_SPEED, np.float32))

    def default_params(self) -> PointParams:
        # Puddles of the public code's Type III layout (outside start and goal).
        centers = np.array([[-0.25, 0.25], [0.0, -0.25], [0.25, 0.25]], np.float32)
        return PointParams(
            start=jnp.asarray(self._start),
            goal=jnp.asarray(self._goal),
            puddle_centers=jnp.asarray(centers[: self.n_puddles]).reshape(self.n_puddles, 2),
            puddle_radii=jnp.asarray(PUDDLE_RADII[: self.n_puddles], jnp.float32),
            ctrl_cost=jnp.float32(0.01),
            puddle_penalty=jnp.float32(0.1),
            goal_tolerance=jnp.float32(0.01),
            squared_distance=jnp.float32(self._squared),
            square_goal_test=jnp.float32(0.0),
        )

    def sample_params(self, key: jax.Array) -> PointParams:
        """Draw a random layout: goal ~ U[-0.5, 0.5]^2 (if it moves); puddle centres
        ~ U[-0.5, 0.5]^2 by rejection so that start and goal are outside every puddle."""
        p = self.default_params()
        k_goal, k_pud = jax.random.split(key)
        if self.move_goal:
            goal = jax.random.uniform(k_goal, (2,), minval=-HALF_WIDTH, maxval=HALF_WIDTH)
            p = p.replace(goal=goal)
        if self.move_puddles and self.n_puddles > 0:
            p = p.replace(puddle_centers=self._sample_puddles(k_pud, p))
        return p

    def _sample_puddles(self, key: jax.Array, p: PointParams) -> jax.Array:
        keep_out = jnp.stack([p.start, p.goal])  # [2, 2]

        def draw_one(key, radius):
            def cond(c):
                return c[1]

            def body(c):
                key, _, _ = c
                key, sub = jax.random.split(key)
                centre = jax.random.uniform(sub, (2,), minval=-HALF_WIDTH, maxval=HALF_WIDTH)
                bad = jnp.any(jnp.linalg.norm(keep_out - centre, axis=-1) <= radius)
                return key, bad, centre

            _, _, centre = jax.lax.while_loop(cond, body, (key, jnp.bool_(True), jnp.zeros(2)))
            return centre

        keys = jax.random.split(key, self.n_puddles)
        return jax.vmap(draw_one)(keys, p.puddle_radii)

    def project_params(self, params: PointParams) -> PointParams:
        """Every puddle that covers the start or the goal moved to the nearest centre that
        covers neither (:func:`clear_of_start_and_goal`); other puddles stay bit for bit."""
        if self.n_puddles == 0:
            return params
        return params.replace(puddle_centers=clear_of_start_and_goal(params))

    def check_params(self, params, batch_dims: int | None = None, *, finite: bool = True) -> int:
        """:meth:`Environment.check_params`, first naming a wrong number of puddles."""
        if isinstance(params, PointParams) and np.ndim(params.puddle_centers) >= 2:
            n = np.shape(params.puddle_centers)[-2]
            if n != self.n_puddles:
                raise EnvParamsError(
                    f"{self.name}: params field .puddle_centers holds {n} puddle(s), this env "
                    f"has {self.n_puddles} (params of another point world?)"
                )
        return super().check_params(params, batch_dims, finite=finite)

    def check_values(self, params: PointParams) -> None:
        """Radii > 0; costs and tolerance >= 0; the two switches 0 or 1."""
        require(self, params, "puddle_radii", lambda x: x > 0, "> 0")
        for field in ("ctrl_cost", "puddle_penalty", "goal_tolerance"):
            require(self, params, field, lambda x: x >= 0, ">= 0")
        for field in ("squared_distance", "square_goal_test"):
            require(self, params, field, lambda x: (x == 0) | (x == 1), "0.0 or 1.0")

    def embed_reason(self, source: Environment, horizon: int) -> str | None:
        """A point world with at least ``source``'s puddles and its episode length runs
        ``source``'s params (:func:`pad_puddles` adds inactive puddles); start, goal and
        the reward's numbers are params already."""
        if source is self:
            return None
        if not isinstance(source, PointWorld):
            return f"{source.name} is not a point world"
        if source.n_puddles > self.n_puddles:
            return f"{source.name} has {source.n_puddles} puddles, {self.name} {self.n_puddles}"
        if source.horizon != self.horizon:
            return f"episode lengths differ ({source.name} {source.horizon}, {self.name} {self.horizon})"
        return None

    def embed_params(self, params: PointParams, source: Environment, horizon: int) -> PointParams:
        reason = self.embed_reason(source, horizon)
        if reason is not None:
            raise EnvParamsError(f"{self.name}: cannot run {source.name}'s params: {reason}")
        return pad_puddles(params, self.n_puddles, horizon)

    def reset(self, key: jax.Array, params: PointParams) -> tuple[jax.Array, PointState]:
        self.check_params(params, batch_dims=0, finite=False)  # static: free under jit
        state = PointState(pos=params.start.astype(jnp.float32), t=jnp.int32(0))
        return state.pos, state

    def distance(self, pos: jax.Array, params: PointParams) -> jax.Array:
        d = jnp.linalg.norm(pos - params.goal, axis=-1)
        return jnp.where(params.squared_distance > 0.5, d**2, d)

    def step(self, key, state: PointState, action: jax.Array, params: PointParams):
        self.check_params(params, batch_dims=0, finite=False)  # static: free under jit
        action = jnp.clip(action, -MAX_SPEED, MAX_SPEED)
        proposal = state.pos + action
        hit = puddle_hit(proposal, params)
        pos = jnp.where(hit, state.pos, proposal)
        dist = jnp.linalg.norm(pos - params.goal)
        in_square = jnp.all(jnp.abs(pos - params.goal) < params.goal_tolerance)
        reached = jnp.where(params.square_goal_test > 0.5, in_square, dist < params.goal_tolerance)
        reward_dist = -self.distance(pos, params)
        reward_ctrl = -params.ctrl_cost * jnp.sum(action**2)
        reward_puddle = -params.puddle_penalty * hit.astype(jnp.float32)
        reward = reward_dist + reward_ctrl + reward_puddle
        t = state.t + 1
        done = reached | (t >= self.horizon)
        info = {
            "reward_dist": reward_dist,
            "reward_ctrl": reward_ctrl,
            "reward_puddle": reward_puddle,
            "hit_puddle": hit,
            "reached_goal": reached,
        }
        return pos, PointState(pos=pos, t=t), reward, done, info


def nav_type1(**kw) -> PointWorld:
    return PointWorld("nav-I", n_puddles=0, move_goal=True, move_puddles=False, **kw)


def nav_type2(**kw) -> PointWorld:
    return PointWorld(
        "nav-II",
        n_puddles=3,
        move_goal=False,
        move_puddles=True,
        start=(-0.5, -0.5),
        goal=(0.5, 0.5),
        **kw,
    )


def nav_type3(**kw) -> PointWorld:
    return PointWorld("nav-III", n_puddles=3, move_goal=True, move_puddles=True, **kw)
