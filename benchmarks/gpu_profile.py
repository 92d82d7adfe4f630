"""Where a suite's device time goes, kernel by kernel (issue 13: "profile a GPU sweep end
to end"). Runs ``irljax bench`` twice in one process, the first to fill the compilation
cache, the second inside ``jax.profiler.trace`` (no Python tracer), then reads the trace's
Perfetto JSON and writes:

  OUT/profile.md   the device's busy time against the traced wall, by kernel class
                   (GEMM, fusions by kind, copies, other) and the 40 kernels that took
                   longest in all, with their launch counts and mean durations;
                   the device's idle gaps by length (launch latency vs the host), the
                   host threads' events by count (kernel vs graph launches, syncs);
  OUT/kernels.csv  every kernel name: launches, total / mean microseconds, class;
  OUT/window.json.gz  every event in 20 ms around the median kernel (Perfetto loads it);
  OUT/trace/       the raw profile (TensorBoard / Perfetto), kept when under 40 MB.

Usage (GPU; on CPU it profiles the XLA CPU ops instead, a dry run of the script):

  python benchmarks/gpu_profile.py OUT [irljax bench options ...]

e.g. ``python benchmarks/gpu_profile.py $OUT/prof --suites nav-II --profiles public-code
--iterations 40 --pretrain-iterations 40``. The bench options go to both runs; each run
writes into a fresh folder under OUT/runs.
"""

from __future__ import annotations

import collections
import gzip
import json
import os
import pathlib
import shutil
import sys
import time

GEMM_MARKS = ("gemm", "cutlass", "xmma", "cublas", "sm90_", "sm80_", "ampere_", "dot")


def kernel_class(name: str) -> str:
    """A coarse class of a device op from its kernel / HLO name."""
    low = name.lower()
    if any(m in low for m in GEMM_MARKS):
        return "gemm"
    if "memcpy" in low or "memset" in low or low.startswith("copy"):
        return "copy"
    for kind in ("loop", "input", "reduce", "scatter", "transpose", "concatenate"):
        if low.startswith(kind) or f"{kind}_" in low[:24]:
            return f"fusion:{kind}"
    if "fusion" in low:
        return "fusion:other"
    if "threefry" in low:
        return "threefry"
    return "other"


def device_events(trace: dict) -> tuple[str, list[dict]]:
    """The complete ('X') events of the accelerator's streams, or, without one, the host's
    XLA op events (CPU: the dry run). Returns (what was found, events)."""
    ev = trace["traceEvents"] if isinstance(trace, dict) else trace
    procs = {
        e["pid"]: e["args"]["name"]
        for e in ev
        if e.get("ph") == "M" and e.get("name") == "process_name"
    }
    threads = {
        (e["pid"], e["tid"]): e["args"]["name"]
        for e in ev
        if e.get("ph") == "M" and e.get("name") == "thread_name"
    }
    xs = [e for e in ev if e.get("ph") == "X" and "dur" in e]
    dev = {pid for pid, n in procs.items() if "/device:" in n and "CPU" not in n}
    if dev:
        on_dev = [e for e in xs if e["pid"] in dev]
        names = collections.Counter(threads.get((e["pid"], e["tid"]), "?") for e in on_dev)
        print("device threads (events):", dict(names))
        streams = [e for e in on_dev if "stream" in threads.get((e["pid"], e["tid"]), "").lower()]
        what = "device streams" if streams else "every device thread"
        return f"{what} of " + ", ".join(sorted(procs[p] for p in dev)), streams or on_dev
    eigen = [e for e in xs if "XLAEigen" in threads.get((e["pid"], e["tid"]), "")]
    return "host XLA CPU threads (no device in the trace)", eigen


def busy_us(events: list[dict]) -> float:
    """Microseconds in which at least one of ``events`` ran (their union)."""
    spans = sorted((float(e["ts"]), float(e["ts"]) + float(e["dur"])) for e in events)
    total, cur_s, cur_e = 0.0, None, None
    for s, t in spans:
        if cur_e is None or s > cur_e:
            if cur_e is not None:
                total += cur_e - cur_s
            cur_s, cur_e = s, t
        else:
            cur_e = max(cur_e, t)
    if cur_e is not None:
        total += cur_e - cur_s
    return total


GAP_EDGES_US = (2, 10, 50, 200, 1000, 10000)


def gap_histogram(events: list[dict]) -> list[tuple[str, int, float]]:
    """The device's idle gaps between one busy stretch and the next, by length: rows
    (bucket, count, seconds idle). Short gaps are launch / dependency latency inside a
    program; gaps of milliseconds are the host (between programs, chunks, fetches)."""
    spans = sorted((float(e["ts"]), float(e["ts"]) + float(e["dur"])) for e in events)
    counts = [0] * (len(GAP_EDGES_US) + 1)
    idle = [0.0] * (len(GAP_EDGES_US) + 1)
    end = spans[0][1]
    for s, t in spans[1:]:
        if s > end:
            g = s - end
            i = sum(g >= edge for edge in GAP_EDGES_US)
            counts[i] += 1
            idle[i] += g
        end = max(end, t)
    labels = [f"< {GAP_EDGES_US[0]} us"]
    labels += [f"{a}-{b} us" for a, b in zip(GAP_EDGES_US[:-1], GAP_EDGES_US[1:], strict=True)]
    labels += [f">= {GAP_EDGES_US[-1]} us"]
    return [(lab, n, us / 1e6) for lab, n, us in zip(labels, counts, idle, strict=True)]


def host_events(trace: dict, device: list[dict]) -> list[tuple[str, int, float]]:
    """The host threads' complete events by name (launch, graph-launch, synchronise and
    thunk calls show how the device is driven): rows (name, count, seconds)."""
    ev = trace["traceEvents"] if isinstance(trace, dict) else trace
    dev_ids = {id(e) for e in device}
    dev_pids = {e["pid"] for e in device}
    per = collections.defaultdict(lambda: [0, 0.0])
    for e in ev:
        if e.get("ph") == "X" and "dur" in e and id(e) not in dev_ids and e["pid"] not in dev_pids:
            per[e.get("name", "?")][0] += 1
            per[e.get("name", "?")][1] += float(e["dur"])
    return sorted(((k, n, us / 1e6) for k, (n, us) in per.items()), key=lambda r: -r[1])


def window(trace: dict, events: list[dict], out: pathlib.Path, width_us: float = 20000.0):
    """Every event (host and device) in ``width_us`` around the middle of the busiest
    second of device time, written to OUT/window.json.gz (Perfetto loads it): the
    inside of one program at kernel resolution, small enough to commit."""
    ev = trace["traceEvents"] if isinstance(trace, dict) else trace
    starts = sorted(float(e["ts"]) for e in events)
    mid = starts[len(starts) // 2]
    lo, hi = mid - width_us / 2, mid + width_us / 2
    keep = [e for e in ev if e.get("ph") == "M"]
    keep += [e for e in ev if e.get("ph") != "M" and "ts" in e and lo <= float(e["ts"]) <= hi]
    with gzip.open(out / "window.json.gz", "wt") as f:
        json.dump({"traceEvents": keep}, f)
    return lo, hi, len(keep)


def summarise(trace_file: pathlib.Path, out: pathlib.Path, traced_wall: float, header: str):
    trace = json.load(gzip.open(trace_file))
    found, events = device_events(trace)
    if not events:
        raise SystemExit(f"no device events in {trace_file}")
    per = collections.defaultdict(lambda: [0, 0.0])
    for e in events:
        per[e["name"]][0] += 1
        per[e["name"]][1] += float(e["dur"])
    total = sum(v[1] for v in per.values())
    span = max(float(e["ts"]) + float(e["dur"]) for e in events) - min(
        float(e["ts"]) for e in events
    )
    busy = busy_us(events)
    rows = sorted(per.items(), key=lambda kv: -kv[1][1])
    with (out / "kernels.csv").open("w") as f:
        f.write("kernel,class,launches,total_us,mean_us\n")
        for name, (n, us) in rows:
            f.write(
                f'"{name.replace(chr(34), chr(39))}",{kernel_class(name)},{n},{us:.1f},{us / n:.2f}\n'
            )
    by_class = collections.defaultdict(lambda: [0, 0.0])
    for name, (n, us) in rows:
        by_class[kernel_class(name)][0] += n
        by_class[kernel_class(name)][1] += us
    lines = [
        "# Device time by kernel (benchmarks/gpu_profile.py)",
        "",
        header,
        "",
        f"Events: {found}. Traced run's wall {traced_wall:.1f} s; first to last device "
        f"event {span / 1e6:.2f} s, of which the device was busy {busy / 1e6:.2f} s "
        f"({100 * busy / max(span, 1):.0f} %); {sum(v[0] for v in per.values())} kernel "
        f"launches, {total / 1e6:.2f} s summed (more than busy where streams overlap).",
        "",
        "| class | launches | seconds | share of summed | mean us |",
        "|---|---|---|---|---|",
    ]
    for c, (n, us) in sorted(by_class.items(), key=lambda kv: -kv[1][1]):
        lines.append(f"| {c} | {n} | {us / 1e6:.3f} | {100 * us / total:.1f} % | {us / n:.1f} |")
    lines += ["", "| kernel | class | launches | seconds | mean us |", "|---|---|---|---|---|"]
    for name, (n, us) in rows[:40]:
        short = name if len(name) <= 90 else name[:87] + "..."
        lines.append(f"| `{short}` | {kernel_class(name)} | {n} | {us / 1e6:.3f} | {us / n:.1f} |")
    lines += [
        "",
        "Idle gaps of the device between busy stretches, by length:",
        "",
        "| gap | count | seconds idle |",
        "|---|---|---|",
    ]
    lines += [f"| {lab} | {n} | {sec:.3f} |" for lab, n, sec in gap_histogram(events)]
    mods = collections.defaultdict(list)
    for e in events:
        mods[(e.get("args") or {}).get("hlo_module", "?")].append(e)
    lines += [
        "",
        "By program (hlo_module): kernels, busy seconds, first-to-last seconds:",
        "",
        "| program | kernels | busy s | span s | busy share |",
        "|---|---|---|---|---|",
    ]
    for mod, evs in sorted(mods.items(), key=lambda kv: -len(kv[1]))[:12]:
        b = busy_us(evs)
        sp = max(float(e["ts"]) + float(e["dur"]) for e in evs) - min(float(e["ts"]) for e in evs)
        lines.append(
            f"| `{mod[:60]}` | {len(evs)} | {b / 1e6:.3f} | {sp / 1e6:.3f} | "
            f"{100 * b / max(sp, 1):.0f} % |"
        )
    args = collections.Counter(k for e in events[:2000] for k in (e.get("args") or {}))
    lines += ["", f"Device event args seen: {dict(args)}."]
    lo, hi, n = window(trace, events, out)
    lines += [
        "",
        f"`window.json.gz`: all {n} events from {lo / 1e6:.4f} s to {hi / 1e6:.4f} s (the "
        "median device event's neighbourhood).",
        "",
        "Host events by count (the 40 most frequent):",
        "",
        "| host event | count | seconds |",
        "|---|---|---|",
    ]
    for name, cnt, sec in host_events(trace, events)[:40]:
        short = name if len(name) <= 90 else name[:87] + "..."
        lines.append(f"| `{short}` | {cnt} | {sec:.3f} |")
    (out / "profile.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines[:20]))


def main(argv: list[str]) -> int:
    if not argv or argv[0].startswith("-"):
        print(__doc__)
        return 2
    out = pathlib.Path(argv[0]).resolve()
    bench = argv[1:]
    if (out / "profile.md").exists():
        raise SystemExit(f"{out}/profile.md exists: pick a fresh OUT")
    out.mkdir(parents=True, exist_ok=True)
    import jax

    from irljax.cli import main as cli_main

    def run(tag: str) -> float:
        folder = out / "runs" / tag
        shutil.rmtree(folder, ignore_errors=True)
        t = time.perf_counter()
        rc = cli_main(["bench", *bench, "--out", str(folder), "--no-latency", "--quiet"])
        if rc:
            raise SystemExit(f"irljax bench failed ({rc}) in the {tag} run")
        return time.perf_counter() - t

    first = run("warmup")
    opts = jax.profiler.ProfileOptions()
    opts.python_tracer_level = 0
    trace_dir = out / "trace"
    with jax.profiler.trace(str(trace_dir), create_perfetto_trace=True, profiler_options=opts):
        traced = run("traced")
    files = sorted(trace_dir.glob("**/perfetto_trace.json.gz"))
    if not files:
        raise SystemExit(f"no perfetto_trace.json.gz under {trace_dir}")
    dev = jax.devices()[0]
    header = (
        f"`irljax bench {' '.join(bench)}` on {dev.device_kind} ({dev.platform}), jax "
        f"{jax.__version__}, XLA_FLAGS '{os.environ.get('XLA_FLAGS', '')}': the first run "
        f"{first:.1f} s (filled the cache), the traced run {traced:.1f} s."
    )
    summarise(files[-1], out, traced, header)
    size = sum(f.stat().st_size for f in trace_dir.glob("**/*") if f.is_file())
    if size > 40e6:
        shutil.rmtree(trace_dir)
        print(f"trace ({size / 1e6:.0f} MB) removed; the summary stays")
    shutil.rmtree(out / "runs", ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
