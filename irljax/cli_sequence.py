"""``irljax sequence``: long sequences of changes and unannounced-change streams (issue 12).

    irljax sequence SUITE [--n-changes 50] [--changes SEQUENCES] [--seeds 5] [--out DIR]
    irljax sequence SUITE --stream [--period J] [--drift] [--triggers announced,blind,detect]
                          [--ph ph_lambda=25] [--out DIR]

Runs :func:`irljax.sequence_run.run_sequence` (progress, chunk checkpoints, resume by
running the same command again) and writes the report of
:mod:`irljax.report.sequence` (tables.md, the return-along-the-sequence figure).
Every option is validated before anything is compiled.
"""

from __future__ import annotations

import argparse
import pathlib

from irljax.cli_options import (
    _kv,
    _names,
    _positive,
    add_execution_options,
    add_protocol_options,
)


def add_parser(sub) -> argparse.ArgumentParser:
    q = sub.add_parser(
        "sequence",
        help="a sequence of n changes (or a stream of unannounced changes) per method",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    q.add_argument("suite", help="suite name (see `irljax list`)")
    q.add_argument("--out", help="results folder (default results/<sequence|stream>/<suite>)")
    q.add_argument(
        "--n-changes", type=_positive, default=50, help="changes per sequence (default 50)"
    )
    q.add_argument(
        "--window", type=_positive, default=10, help="iterations of the end-of-change return"
    )
    q.add_argument(
        "--threshold",
        type=float,
        help="return for iterations-to-threshold (default: the reference's end return)",
    )
    s = q.add_argument_group("stream (unannounced changes inside one run)")
    s.add_argument("--stream", action="store_true", help="one run over M_0..M_n per method")
    s.add_argument("--period", type=_positive, help="iterations per environment (default J)")
    s.add_argument("--drift", action="store_true", help="drift linearly instead of switching")
    s.add_argument(
        "--triggers",
        default="announced,blind,detect",
        help="trigger modes run side by side (default announced,blind,detect)",
    )
    s.add_argument(
        "--ph",
        action="append",
        type=_kv,
        default=[],
        metavar="KEY=VALUE",
        help="Page-Hinkley setting: ph_delta, ph_lambda, ph_memory, ph_warmup",
    )
    s.add_argument(
        "--max-delay", type=_positive, help="alarms later than this after a change are false"
    )
    add_protocol_options(q, "independent SEQUENCES of changes (default 1)")
    add_execution_options(q).add_argument(
        "--report-root",
        help="write the report over every sequence/stream folder under this root",
    )
    q.set_defaults(func=cmd_sequence)
    return q


def spec_from_args(args):
    from irljax.sequence_plan import SequenceSpec

    ph = {}
    for k, v in args.ph:
        try:
            ph[k] = float(v)
        except ValueError as e:
            raise ValueError(f"--ph {k}: expected a number, got {v!r}") from e
    triggers = _names(args.triggers)
    return SequenceSpec(
        kind="stream" if args.stream else "sequence",
        n_changes=args.n_changes,
        window=args.window,
        threshold=args.threshold,
        period=args.period,
        drift=args.drift,
        triggers=triggers,
        ph=tuple(ph.items()),
        max_delay=args.max_delay,
    )


def cmd_sequence(args) -> int:
    from irljax.cli import _check_out, _env_overrides, _maybe_distributed, _overrides, _reports_here
    from irljax.cli import _suite_from_args as suite_from_args

    if args.changes is None:
        args.changes = 1
    suite = suite_from_args(args.suite, args)
    spec = spec_from_args(args)
    if not args.stream and (args.period or args.drift or args.max_delay or args.ph):
        raise ValueError("--period, --drift, --ph and --max-delay need --stream")
    method_ov, config_ov = _overrides(args)
    out = pathlib.Path(args.out or f"results/{spec.kind}/{suite.name}")
    _check_out(out)
    if args.report_root:
        _check_out(pathlib.Path(args.report_root))
    _maybe_distributed(args)  # before anything touches a JAX backend
    env_ov = _env_overrides(args, [suite])
    from irljax.report.sequence import write_sequence_report
    from irljax.sequence_run import run_sequence

    run_sequence(
        suite,
        spec,
        out,
        chunk_size=args.chunk_size,
        method_overrides=method_ov,
        config_overrides=config_ov,
        env_overrides=env_ov,
        progress=not args.quiet,
    )
    if not _reports_here():
        return 0
    root = pathlib.Path(args.report_root) if args.report_root else out
    paths = write_sequence_report(root)
    print(f"results in {out}; report: " + ", ".join(str(p) for p in paths.values()))
    return 0
