"""Which suites can share compiled programs (issue 13: fewer, cheaper programs).

Types I and III of the navigation suite (paper Sec. IV-B) have the same iterations,
batch m, horizon and learner; they differ only in data: a Type I world is a Type III
world whose three puddles are out of reach (:func:`envs.point.pad_puddles`), and every
method's numbers are ``MethodParams`` data already. So both suites' runs can go
through ONE pretraining and ONE adaptation program (the Type III env's), compiled once,
each suite keeping its own chunks, folder and files (:func:`irljax.sweep.run_suites`).

Two plans share programs when everything static agrees: the adaptation and the
pretraining :class:`~irljax.train.TrainConfig` except ``env`` (iterations, batch,
horizon, learner, network, the target-evaluation window), the compiled batch of both
phases, the devices, and one of the envs embeds the others
(:meth:`envs.base.Environment.embed_reason`). Each suite keeps its own batch, so a
shared program computes every chunk exactly as the suite's own program would (a
different batch size can round differently: RESULTS.md section 2).
"""

from __future__ import annotations

import dataclasses

from irljax.plan import Plan, pretrain_chunk
from irljax.train import TrainConfig, make_env


def _horizon(plan: Plan) -> int:
    return plan.cfg.horizon or make_env(plan.cfg.env).horizon


def program_env(plans: list[Plan]) -> tuple[str | None, str]:
    """(the env whose program runs every plan's params, "") or (None, why none does).
    Candidates are the plans' own envs, in order."""
    names = list(dict.fromkeys(p.cfg.env for p in plans))
    horizon = max(_horizon(p) for p in plans)
    why = []
    for cand in names:
        env = make_env(cand)
        reasons = [env.embed_reason(make_env(n), horizon) for n in names]
        reasons = [r for r in reasons if r is not None]
        if not reasons:
            return cand, ""
        why.append(f"{cand}: {reasons[0]}")
    return None, "no env runs the others' params (" + "; ".join(why) + ")"


def fuse_reasons(a: Plan, b: Plan) -> list[str]:
    """Why plans ``a`` and ``b`` cannot share programs (empty: they can)."""
    out = []
    for phase, x, y in (("adaptation", a.cfg, b.cfg), ("pretraining", a.pre_cfg, b.pre_cfg)):
        for f in dataclasses.fields(TrainConfig):
            u, v = getattr(x, f.name), getattr(y, f.name)
            if f.name != "env" and u != v:
                out.append(f"{phase} {f.name} {u!r} vs {v!r}")
    if a.batch != b.batch:
        out.append(f"adaptation batch {a.batch} vs {b.batch} runs (chunk sizes)")
    if pretrain_chunk(a) != pretrain_chunk(b):
        out.append(f"pretraining batch {pretrain_chunk(a)} vs {pretrain_chunk(b)} policies")
    if list(a.mesh.devices.flat) != list(b.mesh.devices.flat):
        out.append("different devices")
    if not out:
        env, why = program_env([a, b])
        if env is None:
            out.append(why)
    return out


@dataclasses.dataclass(frozen=True)
class Group:
    """Plans (indices into the caller's list) that run through one set of programs, the
    program env, and the log line that says so."""

    members: tuple[int, ...]
    env: str
    message: str


def fuse_groups(plans: list[Plan], fuse: bool = True) -> list[Group]:
    """Partition ``plans`` into groups that share programs, in order (a plan joins the
    first group it is compatible with); ``fuse=False``: one group per plan. Every
    suite that runs alone among several gets a message naming why."""
    names = [p.suite.name for p in plans]
    groups: list[list[int]] = []
    for i, p in enumerate(plans):
        for g in groups if fuse else []:
            fits = not any(fuse_reasons(plans[j], p) for j in g)
            if fits and program_env([plans[j] for j in g + [i]])[0] is not None:
                g.append(i)
                break
        else:
            groups.append([i])
    out = []
    for g in groups:
        env = program_env([plans[j] for j in g])[0] or plans[g[0]].cfg.env
        if len(g) > 1:
            msg = (
                f"[fuse] {', '.join(names[j] for j in g)} share one pretraining and one "
                f"adaptation program (the {env} env's)"
            )
        elif len(plans) == 1:
            msg = ""
        elif not fuse:
            msg = f"[fuse] {names[g[0]]} runs its own programs (fusing is off)"
        else:
            i = g[0]
            detail = "; ".join(
                f"vs {names[j]}: {', '.join(fuse_reasons(plans[i], plans[j])) or 'its group'}"
                for j in range(len(plans))
                if j != i
            )
            msg = f"[fuse] {names[i]} cannot share programs and runs its own ({detail})"
        out.append(Group(tuple(g), env, msg))
    return out
