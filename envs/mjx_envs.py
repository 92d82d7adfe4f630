"""Factories of the MJX environments (registered in :mod:`envs.mjx_registry`).

| id          | class                          | params (sampled)                                   |
|-------------|--------------------------------|----------------------------------------------------|
| reacher-I   | :class:`~envs.mjx_reacher.Reacher` | target ~ U(disc radius 0.2)                   |
| reacher-II  | Reacher                        | elbow_range, link0_radius (the authors' change)    |
| reacher-III | Reacher                        | both                                               |
| reacher-II-wide  | Reacher                   | reacher-II's + joint0_damping/armature ~ U[0.5, 2] |
| reacher-III-wide | Reacher                   | target and reacher-II-wide's                       |
| swimmer     | :class:`~envs.mjx_locomotion.Swimmer` | v_goal ~ U[0, 2]                            |
| hopper      | :class:`~envs.mjx_locomotion.Hopper`  | v_goal ~ U[0, 2]                            |
| halfcheetah | :class:`~envs.mjx_locomotion.HalfCheetah` | v_goal ~ U[0, 2]                        |

Keyword arguments go to the class: ``horizon`` (100), ``solver_iterations`` (1),
``ls_iterations`` (4); ``reset_noise_scale`` for the locomotion envs,
``terminate_when_unhealthy`` (False) for Hopper.

Reacher Type II/III (SPEC s.9): the authors' ``myrllib/envs/mujoco/reacher.py`` loads one
of ``reacher_0..5.xml``, which change only the elbow range (+-3.0/2.5/2.0/1.5) or the
link0 radius (0.01/0.008/0.005); ``reacher-II``/``-III`` draw both over those ranges,
the ``-wide`` variants also draw joint0 damping and armature (never changed by the
authors). See :mod:`envs.mjx_reacher`.
"""

from __future__ import annotations

from envs.mjx_locomotion import HalfCheetah, Hopper, Swimmer
from envs.mjx_reacher import Reacher


def reacher_type1(**kw) -> Reacher:
    return Reacher("reacher-I", move_target=True, move_physics=False, **kw)


def reacher_type2(**kw) -> Reacher:
    return Reacher("reacher-II", move_target=False, move_physics=True, **kw)


def reacher_type3(**kw) -> Reacher:
    return Reacher("reacher-III", move_target=True, move_physics=True, **kw)


def reacher_type2_wide(**kw) -> Reacher:
    return Reacher("reacher-II-wide", move_target=False, move_physics=True, wide_physics=True, **kw)


def reacher_type3_wide(**kw) -> Reacher:
    return Reacher("reacher-III-wide", move_target=True, move_physics=True, wide_physics=True, **kw)


def swimmer(**kw) -> Swimmer:
    return Swimmer("swimmer", **kw)


def hopper(**kw) -> Hopper:
    return Hopper("hopper", **kw)


def halfcheetah(**kw) -> HalfCheetah:
    return HalfCheetah("halfcheetah", **kw)
