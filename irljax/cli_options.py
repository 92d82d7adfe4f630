"""Argument types and the protocol options shared by ``irljax run``/``bench`` and
``irljax sequence`` (:mod:`irljax.cli`, :mod:`irljax.cli_sequence`)."""

from __future__ import annotations

import argparse
import ast


def _kv(text: str) -> tuple[str, str]:
    if "=" not in text:
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, got {text!r}")
    k, v = text.split("=", 1)
    return k.strip(), v.strip()


def _names(text: str) -> tuple[str, ...]:
    """A comma-separated list of names, blanks and empty items dropped."""
    return tuple(n.strip() for n in text.split(",") if n.strip())


def _literal(v: str):
    if v.lower() in ("true", "false"):
        return v.lower() == "true"
    try:
        return ast.literal_eval(v)
    except (ValueError, SyntaxError):
        return v


def _positive(text: str) -> int:
    try:
        v = int(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from e
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {v}")
    return v


def add_protocol_options(p: argparse.ArgumentParser, changes_help: str) -> argparse._ArgumentGroup:
    """The protocol options of a suite (``--changes`` is described by the caller)."""
    g = p.add_argument_group("protocol (defaults: the paper's settings per suite)")
    g.add_argument("--changes", type=_positive, help=changes_help)
    g.add_argument("--seeds", type=_positive, help="seeds per change and method (paper: 5)")
    g.add_argument(
        "--iterations",
        type=_positive,
        help="adaptation iterations (paper: 100 Types I/III, 500 Type II)",
    )
    g.add_argument(
        "--pretrain-iterations",
        type=_positive,
        help="iterations of pretraining on M_{t-1} for every profile (default: each "
        "profile's own length, see `irljax list`)",
    )
    g.add_argument(
        "--profiles",
        help="comma-separated profiles (default: paper,public-code,corrected,modern)",
    )
    g.add_argument(
        "--batch-episodes",
        type=_positive,
        help="episodes per iteration m (paper: 20 navigation, 50 MuJoCo)",
    )
    g.add_argument(
        "--methods", help="comma-separated method names (default: every method of the suite)"
    )
    g.add_argument("--seed", type=int, help="suite seed (changes and run keys derive from it)")
    g.add_argument(
        "--set",
        action="append",
        type=_kv,
        default=[],
        metavar="KEY=VALUE",
        help="override a method number for every method and profile, e.g. --set lr=0.02 "
        "--set adam=0 (keys: MethodParams fields)",
    )
    g.add_argument(
        "--env-set",
        action="append",
        type=_kv,
        default=[],
        metavar="KEY=VALUE",
        help="set an environment parameter for every change and profile, e.g. "
        "--env-set released_reward=1 (hopper) --env-set ctrl_cost=0.1 (keys: EnvParams fields); "
        "prev.KEY / new.KEY set one side of every change, e.g. --env-set prev.v_goal=1.0 "
        "--env-set new.v_goal=0.4 (the authors' HalfCheetah demo)",
    )
    g.add_argument(
        "--config",
        action="append",
        type=_kv,
        default=[],
        metavar="KEY=VALUE",
        help="override a TrainConfig field, e.g. --config hidden=(64,64) --config horizon=50",
    )
    return g


def add_execution_options(p: argparse.ArgumentParser) -> argparse._ArgumentGroup:
    e = p.add_argument_group("execution")
    e.add_argument(
        "--chunk-size", type=_positive, help="runs per compiled call (default: automatic)"
    )
    e.add_argument("--quiet", action="store_true", help="no progress bar")
    e.add_argument(
        "--distributed",
        action="store_true",
        help="call jax.distributed.initialize() first (multi-host; outside Slurm/MPI/TPU set JAX_COORDINATOR_ADDRESS, JAX_NUM_PROCESSES, JAX_PROCESS_ID)",
    )
    return e


#: the help of ``--also`` (``irljax report`` and ``python -m irljax.report``)
ALSO_HELP = (
    "another results folder of the same suites, changes, seeds and iterations, merged in "
    "(repeatable): its methods keep their names (e.g. PRPG run on its own fills the PRPG "
    "row), or become METHOD@TAG with DIR@TAG (shown in the IQM and final-return tables, "
    "not as a paper row); a method may come from one folder only"
)
