"""Pictures of point worlds like the paper's Fig. 4 (start, goal, puddles, trajectories)."""

from __future__ import annotations

import numpy as np


def draw_point_world(params, trajectories=None, ax=None, title: str | None = None):
    """Draw one point-world instance on a matplotlib axis.

    Args:
      params: a single (unbatched) ``PointParams``.
      trajectories: optional [N, T, 2] positions (or a list of [T, 2]).
    """
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle, Rectangle

    if ax is None:
        _, ax = plt.subplots(figsize=(4, 4))
    ax.add_patch(Rectangle((-0.5, -0.5), 1.0, 1.0, fill=False, lw=1, ls="--", color="grey"))
    for c, r in zip(
        np.asarray(params.puddle_centers), np.asarray(params.puddle_radii), strict=True
    ):
        ax.add_patch(Circle(tuple(c), float(r), color="black"))
    if trajectories is not None:
        for traj in trajectories:
            traj = np.asarray(traj)
            ax.plot(traj[:, 0], traj[:, 1], lw=1, alpha=0.7)
    s, g = np.asarray(params.start), np.asarray(params.goal)
    ax.plot(*s, "o", color="tab:blue", ms=8)
    ax.annotate("S", s, textcoords="offset points", xytext=(5, 5))
    ax.plot(*g, "*", color="tab:red", ms=12)
    ax.annotate("G", g, textcoords="offset points", xytext=(5, 5))
    ax.set_xlim(-0.6, 0.6)
    ax.set_ylim(-0.6, 0.6)
    ax.set_aspect("equal")
    if title:
        ax.set_title(title)
    return ax


def figure4(path: str, seed: int = 0) -> str:
    """Write a Fig. 4-style PNG: one sampled change (before/after) for each type."""
    import jax
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    import envs

    fig, axes = plt.subplots(2, 3, figsize=(10, 7))
    for col, (name, label) in enumerate(
        [
            ("nav-I", "Type I: goal changes"),
            ("nav-II", "Type II: puddles change"),
            ("nav-III", "Type III: both change"),
        ]
    ):
        env = envs.make(name)
        prev, new = env.sample_change(jax.random.key(seed + col))
        draw_point_world(prev, ax=axes[0, col], title=f"{label}\nM(t-1)")
        draw_point_world(new, ax=axes[1, col], title="M(t)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
