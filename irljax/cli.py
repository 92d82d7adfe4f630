"""Command line: ``irljax`` / ``python -m irljax``.

    irljax bench  [--suites nav-I,nav-II,nav-III] [--out DIR] [options]   run suites + report
    irljax run    SUITE [SUITE ...] [--change I] [--out DIR] [options]    suites (or a change)
    irljax report RESULTS_DIR [--out DIR] [--also DIR[@TAG]]              tables + figures
    irljax sequence SUITE [--n-changes N] [--stream] [--out DIR] [options]  issue 12
    irljax fig4   [--out PATH]                                            Fig. 4-style picture
    irljax render SUITE_DIR [--method M] [--change C] [--seed S]          MJX before/after HTML
    irljax list                                                           envs, methods, suites

Every option is validated (unknown suite, method or key, impossible size) before
anything is compiled. Suites run together (``bench``, or ``run`` with several) share one
pretraining and one adaptation program where they can (navigation Types I and III:
:mod:`irljax.fuse`); ``--no-fuse`` compiles each suite's own.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import pathlib
import sys
import time

from irljax.cli_options import (  # noqa: F401  (_kv, _literal, _positive: re-exported)
    ALSO_HELP,
    _kv,
    _literal,
    _names,
    _positive,
    add_execution_options,
    add_protocol_options,
)

_IMPORTED = time.time()  # the fallback of _process_start
DEFAULT_NAV = "nav-I,nav-II,nav-III"
# `bench --scale quick` (the default without an accelerator; `make bench-quick`): minutes
# on a 2-core CPU. An option given on the command line wins over these.
QUICK = {
    "changes": 2,
    "seeds": 2,
    "iterations": 30,
    "pretrain_iterations": 60,
    "methods": "random,pretrained,prpg,proposed,pr,iw",
    "lr_grid": "none",
}


def _add_sweep_options(p: argparse.ArgumentParser) -> None:
    add_protocol_options(p, "random changes M_{t-1} -> M_t (paper: 20)").add_argument(
        "--lr-grid",
        help="learning rates of the step-size control for the --lr-methods (default: Pretrained "
        "and IW), comma-separated, or 'none' (default: 0.005,0.01,0.02,0.03,0.05)",
    )
    p.add_argument(
        "--lr-methods",
        help="the methods the --lr-grid runs, comma-separated (default: pretrained,iw); "
        "each must be one of --methods",
    )
    e = add_execution_options(p)
    e.add_argument(
        "--no-latency",
        action="store_true",
        help="skip the single-run timing used by Table II / Fig. 6",
    )
    e.add_argument(
        "--no-fuse",
        action="store_true",
        help="compile every suite's own programs (default: suites that can, e.g. nav-I and "
        "nav-III, share one pretraining and one adaptation program; same results)",
    )
    e.add_argument(
        "--compile-workers",
        type=int,
        default=None,
        metavar="N",
        help="threads that compile the sweep's programs side by side before they run "
        "(default: one per program, up to the cores; 0: compile each at its first call)",
    )


def _suite_from_args(name: str, args):
    from irljax.suites import get_suite

    ov = {}
    for field in (
        "changes",
        "seeds",
        "iterations",
        "pretrain_iterations",
        "batch_episodes",
        "seed",
    ):
        v = getattr(args, field, None)
        if v is not None:
            ov[field] = v
    if args.methods:
        ov["methods"] = _names(args.methods)
    if getattr(args, "profiles", None):
        ov["profiles"] = _names(args.profiles)
    if getattr(args, "lr_grid", None):
        text = args.lr_grid.strip().lower()
        try:
            ov["lr_grid"] = () if text == "none" else tuple(float(x) for x in text.split(","))
        except ValueError as e:
            raise ValueError(f"--lr-grid: expected numbers or 'none', got {args.lr_grid!r}") from e
    if getattr(args, "lr_methods", None):
        ov["lr_methods"] = _names(args.lr_methods)
    suite = get_suite(name, **ov)
    missing = [m for m in ov.get("lr_methods", ()) if m not in suite.methods]
    if missing:
        raise ValueError(
            f"--lr-methods {', '.join(missing)}: not among the suite's methods "
            f"({', '.join(suite.methods)}); add them to --methods"
        )
    return suite


def _overrides(args):
    import irljax.methods as M
    from irljax.train import TrainConfig

    mfields = {f.name for f in dataclasses.fields(M.MethodParams)}
    method_ov = {}
    for k, v in args.set:
        if k not in mfields:
            raise ValueError(
                f"--set: unknown method parameter {k!r}; valid: {', '.join(sorted(mfields))}"
            )
        try:
            method_ov[k] = float(v)
        except ValueError as e:
            raise ValueError(f"--set {k}: expected a number, got {v!r}") from e
    cfields = {f.name for f in dataclasses.fields(TrainConfig)} - {
        "env",
        "iterations",
        "batch_episodes",
    }
    config_ov = {}
    for k, v in args.config:
        if k not in cfields:
            raise ValueError(f"--config: unknown key {k!r}; valid: {', '.join(sorted(cfields))}")
        config_ov[k] = _literal(v)
    return method_ov, config_ov


def _env_overrides(args, suites) -> dict:
    """--env-set KEY=VALUE as numbers; unknown fields are clear errors before compiling."""
    out = {}
    for k, v in getattr(args, "env_set", []):
        try:
            out[k] = float(v)
        except ValueError as e:
            raise ValueError(f"--env-set {k}: expected a number, got {v!r}") from e
    if out:
        from irljax.sweep import env_with_overrides
        from irljax.train import make_env

        for s in suites:
            env_with_overrides(make_env(s.env).default_params(), out)
    return out


def _validate(suites, method_ov, config_ov, out=None, changes=None):
    """Build everything that can fail on bad input, without compiling."""
    from irljax.sweep import check_memory, method_table, train_config

    for s in suites:
        check_memory(s)
        train_config(s, method_overrides=method_ov, **config_ov)
        train_config(s, pretrain=True, **config_ov)
        method_table(s, method_ov)
        if changes is not None and not all(0 <= c < s.changes for c in changes):
            raise ValueError(f"--change {changes[0]} out of range 0..{s.changes - 1}")
    if out is not None:
        _check_out(pathlib.Path(out))


def _check_out(out: pathlib.Path) -> None:
    """A results folder must be a (creatable, writable) directory."""
    import os

    p = out
    while not p.exists():
        p = p.parent
    if not p.is_dir():
        raise ValueError(f"--out {out}: {p} is a file, not a folder")
    if not os.access(p, os.W_OK):
        raise ValueError(f"--out {out}: {p} is not writable")


def _maybe_distributed(args):
    if getattr(args, "distributed", False):
        init_distributed()
    _compilation_cache()


def init_distributed() -> None:
    """``jax.distributed.initialize()`` for ``--distributed``, before any backend starts.
    On Slurm, Open MPI and TPU pods JAX finds the processes itself; elsewhere set
    JAX_COORDINATOR_ADDRESS (host:port of process 0) and JAX_NUM_PROCESSES and
    JAX_PROCESS_ID on every process. CPU processes exchange results through gloo."""
    import os

    import jax

    kw = {}
    for var, name in (("JAX_NUM_PROCESSES", "num_processes"), ("JAX_PROCESS_ID", "process_id")):
        if os.environ.get(var):
            try:
                kw[name] = int(os.environ[var])
            except ValueError:
                raise SystemExit(f"error: {var}={os.environ[var]!r} is not an integer") from None
    # CPU collectives of a multi-process CPU run (GPU processes use NCCL regardless):
    # gloo unless the user chose (jax's default in recent versions; older ones had none)
    if not os.environ.get("JAX_CPU_COLLECTIVES_IMPLEMENTATION"):
        try:
            jax.config.update("jax_cpu_collectives_implementation", "gloo")
        except (AttributeError, KeyError, ValueError):  # a jax without the option
            pass
    jax.distributed.initialize(**kw)


def _reports_here() -> bool:
    """Whether this process writes the report: process 0 of a multi-process run, once
    every process has finished (its runs.csv and summaries are written by process 0
    before it reaches the barrier); always in a one-process run."""
    import jax

    from irljax.store import multi_process

    if not multi_process():
        return True
    from jax.experimental import multihost_utils

    multihost_utils.sync_global_devices("irljax: results written")
    return jax.process_index() == 0


def _compilation_cache() -> None:
    """Persistent XLA compilation cache, on by default: a rerun of the same sweep skips
    its compiles. Folder: $IRLJAX_CACHE_DIR, else $XDG_CACHE_HOME/irljax/jax, else
    ~/.cache/irljax/jax; IRLJAX_NO_CACHE=1 turns it off. JAX's own
    JAX_COMPILATION_CACHE_DIR, when set, wins. Every compile is kept, the small ones
    too: a navigation bench runs some 50 eager operations outside its programs (drawing
    the changes, the run keys), each its own XLA compile of 10-500 ms that a warm cache
    otherwise paid again every time (2.6 s of a 2-core CPU's 4.2 s of planning)."""
    import os

    if os.environ.get("IRLJAX_NO_CACHE") or os.environ.get("JAX_COMPILATION_CACHE_DIR"):
        return
    import jax

    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    path = os.environ.get("IRLJAX_CACHE_DIR") or os.path.join(base, "irljax", "jax")
    try:
        os.makedirs(path, exist_ok=True)
    except OSError:
        return  # an unwritable home: run without a cache
    jax.config.update("jax_compilation_cache_dir", path)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)


def _run_all(args, suites, outs, method_ov, config_ov, env_ov, changes=None, timings=None):
    from irljax.sweep import run_suite, run_suites

    common = dict(
        chunk_size=args.chunk_size,
        method_overrides=method_ov,
        config_overrides=config_ov,
        changes_subset=changes,
        progress=not args.quiet,
        measure_latency=not args.no_latency,
        env_overrides=env_ov,
        compile_workers=args.compile_workers,
        timings=timings,
    )
    if len(suites) == 1:
        return [run_suite(suites[0], outs[0], **common)]
    return run_suites(suites, outs, fuse=not args.no_fuse, **common)


def _suite_names(names: list[str]) -> list[str]:
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ValueError(f"suite(s) listed twice: {dup}")
    return names


def _bench_scale(args):
    """Resolve ``--scale``: auto is paper on an accelerator, and on a CPU quick when no
    protocol option of :data:`QUICK` was given (a user who sets one is configuring the
    run: the rest stay the paper's). It asks the backend, so call it after
    :func:`_maybe_distributed`. Returns (args with the quick values filled in where no
    option was given, and ``--out`` set; the scale)."""
    given = {k for k in QUICK if getattr(args, k, None) is not None}
    scale = args.scale
    if scale == "auto":
        import jax

        scale = "paper" if jax.default_backend() != "cpu" or given else "quick"
    values = dict(vars(args))
    if scale == "quick":
        values.update({k: v for k, v in QUICK.items() if k not in given})
    if values["out"] is None:
        values["out"] = "results/navigation" + ("-quick" if scale == "quick" else "")
    return argparse.Namespace(**values), scale


def _process_start() -> float:
    """When this process started (``time.time()`` scale): from /proc (10 ms ticks), else
    when this module was imported (after the interpreter and JAX started)."""
    import os

    try:
        with open("/proc/self/stat") as f:
            ticks = int(f.read().rsplit(")", 1)[1].split()[19])  # field 22, starttime
        with open("/proc/uptime") as f:
            uptime = float(f.read().split()[0])
        return time.time() - (uptime - ticks / os.sysconf("SC_CLK_TCK"))
    except (OSError, ValueError, IndexError, AttributeError):
        return _IMPORTED


TIMING_FILE = "timing.json"


def _write_timing(root: pathlib.Path, phases: dict[str, float], start: float, quiet: bool):
    """``timing.json`` in the results root: wall seconds of each phase of this ``bench``
    (see :func:`cmd_bench`), ``other`` (what no phase covers: the steps between them),
    and ``total`` (process start to now); and one line of it on stdout unless ``quiet``.
    Phases named ``background ...`` ran beside others (the run tables' writes) and are
    not in the sum that gives ``other``."""
    import json

    total = time.time() - start
    out = {k: round(max(v, 0.0), 3) for k, v in phases.items()}
    counted = sum(v for k, v in out.items() if not k.startswith("background "))
    out["other"] = round(max(total - counted, 0.0), 3)
    out["total"] = round(total, 3)
    root.mkdir(parents=True, exist_ok=True)
    tmp = root / (TIMING_FILE + ".tmp")
    tmp.write_text(json.dumps(out, indent=1) + "\n")
    tmp.replace(root / TIMING_FILE)
    if not quiet:
        print("[bench] seconds: " + ", ".join(f"{k} {v:.1f}" for k, v in out.items()), flush=True)


def _import_report_beside() -> None:
    """Import :mod:`irljax.report` (pandas and the statistics: about 1.5 s) in a daemon
    thread, beside the sweep, which waits on the device or on XLA (both release the GIL)
    for most of its time. The sweep's own modules are imported first, so the two threads
    do not import the same modules at once. An import error is left for the report's
    own import, which raises it with its traceback."""
    import threading

    import irljax.sweep  # noqa: F401

    def work():
        try:
            import irljax.report  # noqa: F401
        except Exception:  # noqa: BLE001, S110 - raised again where the report imports it
            pass

    threading.Thread(target=work, name="irljax-import-report", daemon=True).start()


def cmd_bench(args) -> int:
    """Run the suites and write the report. Writes ``timing.json`` into the results root
    (:func:`_write_timing`): ``imports`` (process start to here: the interpreter, JAX,
    irljax), ``init`` (the options read, the JAX backend started), ``validate``, the
    sweep's phases (:func:`irljax.sweep.run_suites`: ``prepare``, ``compile_ahead``,
    ``suite NAME``, ``write NAME`` (handing its files to the writer thread), ``background
    write NAME`` (the writer's seconds, beside the next suite), ``write wait``), ``report
    import`` and the report's phases
    (:func:`irljax.report.write_report`)."""
    start = _process_start()
    phases = {"imports": time.time() - start}
    t = time.time()
    names = _suite_names(list(_names(args.suites)))
    suites = [_suite_from_args(n, args) for n in names]  # bad input fails here, at once
    method_ov, config_ov = _overrides(args)
    # before anything touches a JAX backend
    _maybe_distributed(args)
    args, scale = _bench_scale(args)
    import jax

    if scale == "quick":
        suites = [_suite_from_args(n, args) for n in names]
        if jax.process_index() == 0:  # also under --quiet: the run is not the paper's
            print(
                "[bench] the quick configuration ("
                + ", ".join(f"{k.replace('_', '-')} {getattr(args, k)}" for k in QUICK)
                + f") into {args.out}; --scale paper runs the paper's protocol"
                + (" (hours without an accelerator)" if args.scale == "auto" else ""),
                file=sys.stderr,
                flush=True,
            )
    jax.devices()  # the backend starts here, not inside the first phase that needs it
    phases["init"] = time.time() - t
    t = time.time()
    _validate(suites, method_ov, config_ov, out=args.out)
    env_ov = _env_overrides(args, suites)
    phases["validate"] = time.time() - t
    root = pathlib.Path(args.out)
    reports = _reports_here()
    with contextlib.ExitStack() as stack:
        if reports and scale == "paper":
            # the report's figures are drawn in processes started now, so that their
            # imports are done when the report needs them (irljax.figure_workers), and
            # the report package is imported in a thread while the suites compute
            from irljax.figure_workers import Drawers, default_processes

            drawers = stack.enter_context(Drawers(default_processes()))
            _import_report_beside()
        else:
            drawers = None
        _run_all(
            args, suites, [root / s.name for s in suites], method_ov, config_ov, env_ov, None,
            phases,
        )  # fmt: skip
        if not reports:
            return 0
        t = time.time()
        from irljax.report import write_report

        phases["report import"] = time.time() - t
        paths = write_report(root, timings=phases, drawers=drawers)
    _write_timing(root, phases, start, args.quiet)
    print(f"results in {root}: " + ", ".join(str(p) for p in paths.values()))
    return 0


def cmd_run(args) -> int:
    names = _suite_names(list(args.suite))
    suites = [_suite_from_args(n, args) for n in names]
    method_ov, config_ov = _overrides(args)
    # before anything touches a JAX backend
    _maybe_distributed(args)
    if len(suites) == 1:
        out = pathlib.Path(args.out or f"results/{suites[0].name}")
        outs = [out]
    else:  # --out is the root, one folder per suite
        out = pathlib.Path(args.out or "results")
        outs = [out / s.name for s in suites]
    changes = None if args.change is None else [args.change]
    _validate(suites, method_ov, config_ov, out=out, changes=changes)
    env_ov = _env_overrides(args, suites)
    _run_all(args, suites, outs, method_ov, config_ov, env_ov, changes)
    if not _reports_here():
        return 0
    from irljax.report import write_report

    for o in [outs[0].parent] if args.report_parent else outs:
        write_report(o)
    print(f"results in {', '.join(str(o) for o in outs)}")
    return 0


def cmd_report(args) -> int:
    from irljax.report import write_report
    from irljax.report.load import parse_also

    also = [parse_also(a, need_tag=False) for a in args.also]
    paths = write_report(pathlib.Path(args.results), args.out, also)
    for k, p in paths.items():
        print(f"{k}: {p}")
    return 0


def cmd_fig4(args) -> int:
    from envs.render import figure4

    out = pathlib.Path(args.out)
    _check_out(out.parent)
    out.parent.mkdir(parents=True, exist_ok=True)
    print(figure4(str(out), seed=args.seed))
    return 0


def cmd_render(args) -> int:
    from irljax.render_run import render_adaptation

    _compilation_cache()
    r = render_adaptation(
        args.suite_dir, args.method, args.change, args.seed, args.profile, args.out, args.iterations
    )
    print(f"before: {r.before}\nafter: {r.after}\nindex: {r.index}")
    return 0


def cmd_list(args) -> int:
    if getattr(args, "profile", None):
        from irljax.profiles import describe

        print(describe(args.profile, args.suite_kind))
        return 0
    import envs
    from irljax.methods import method_overrides
    from irljax.suites import SUITES

    print("environments:")
    for k, v in envs.registered().items():
        print(f"  {k:14s} {v}")
    from irljax.profiles import PROFILES, get_profile

    print("methods:", ", ".join(m for m in method_overrides() if m != "scratch"))
    print("profiles (every value and its source: irljax list --profile NAME):")
    for name in PROFILES:
        print(f"  {name:12s} {get_profile(name).summary}")
    print("suites:")
    for s in SUITES.values():
        print(
            f"  {s.name:12s} env={s.env} iterations={s.iterations} m={s.batch_episodes} "
            f"learner={s.learner} methods={','.join(s.methods)}"
        )
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="irljax", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    sub = p.add_subparsers(dest="command", required=True)

    b = sub.add_parser(
        "bench", help="run suites (default: the navigation suite) and write tables/figures"
    )
    b.add_argument(
        "--suites", default=DEFAULT_NAV, help=f"comma-separated suite names (default {DEFAULT_NAV})"
    )
    b.add_argument(
        "--out",
        help="results root, one folder per suite (default: results/navigation at the "
        "paper's scale, results/navigation-quick at the quick one)",
    )
    b.add_argument(
        "--scale",
        choices=("auto", "paper", "quick"),
        default="auto",
        help="paper: the paper's protocol (20 changes x 5 seeds, every method; hours on a "
        "CPU); quick: "
        + ", ".join(f"{k.replace('_', '-')} {v}" for k, v in QUICK.items())
        + " (minutes on a CPU); auto (default): paper when JAX sees an accelerator, quick "
        "otherwise. Options given explicitly win over the scale's.",
    )
    _add_sweep_options(b)
    b.set_defaults(func=cmd_bench)

    r = sub.add_parser(
        "run", help="run or resume one suite (or one change of it), or several together"
    )
    r.add_argument(
        "suite",
        nargs="+",
        help="suite name(s) (see `irljax list`); several run together, sharing programs "
        "where they can (e.g. `irljax run nav-I nav-III`)",
    )
    r.add_argument(
        "--out",
        help="results folder (default results/<suite>); with several suites the root of "
        "one folder per suite (default results)",
    )
    r.add_argument(
        "--change", type=int, help="only this change index (same keys as in the full sweep)"
    )
    r.add_argument(
        "--report-parent", action="store_true", help="write the report for the parent folder"
    )
    _add_sweep_options(r)
    r.set_defaults(func=cmd_run)

    rep = sub.add_parser("report", help="tables and figures from an existing results folder")
    rep.add_argument("results", help="results root (holding <suite>/runs.csv) or one suite folder")
    rep.add_argument("--out", help="where to write (default: the results folder)")
    rep.add_argument("--also", action="append", default=[], metavar="DIR[@TAG]", help=ALSO_HELP)
    rep.set_defaults(func=cmd_report)

    f = sub.add_parser("fig4", help="Fig. 4-style picture of sampled navigation environments")
    f.add_argument("--out", default="results/fig4.png")
    f.add_argument("--seed", type=int, default=0)
    f.set_defaults(func=cmd_fig4)

    rn = sub.add_parser("render", help="HTML of one MuJoCo adaptation, before and after")
    rn.add_argument("suite_dir", help="one MuJoCo suite's results folder")
    rn.add_argument("--method", default="proposed", help="method label (default proposed)")
    rn.add_argument("--change", type=int, default=0, help="change index (default 0)")
    rn.add_argument("--seed", type=int, default=0, help="seed index (default 0)")
    rn.add_argument("--profile", help="profile (default: the suite's first)")
    rn.add_argument("--iterations", type=_positive, help="adapt only this many iterations")
    rn.add_argument("--out", help="output folder (default SUITE_DIR/render/<run>)")
    rn.set_defaults(func=cmd_render)

    from irljax.cli_sequence import add_parser as add_sequence_parser

    add_sequence_parser(sub)

    ls = sub.add_parser("list", help="list environments, methods, profiles and suites")
    ls.add_argument("--profile", help="print every value of this profile with its source")
    ls.add_argument(
        "--suite-kind", default="navigation", help="navigation, mujoco-reacher or mujoco"
    )
    ls.set_defaults(func=cmd_list)
    return p


def main(argv: list[str] | None = None) -> int:
    from irljax.sweep import CheckpointError

    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except (ValueError, CheckpointError, OSError) as e:
        print(f"irljax: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        out = getattr(args, "out", None)
        where = f" in {out}" if out else ""
        print(
            f"\nirljax: interrupted. Finished chunks are saved{where}; run the same command "
            "again to resume.",
            file=sys.stderr,
        )
        return 130


if __name__ == "__main__":
    sys.exit(main())
