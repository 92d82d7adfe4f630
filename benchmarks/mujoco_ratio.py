"""Training vs raw MJX env-steps/s per env at the sweep's own batch (issue 11), from what
``benchmarks/gpu_mujoco.sh`` brings back: each suite's ``summary.json`` and
``manifest.json`` and the final raw-stepping step's ``raw.json``.

    python benchmarks/mujoco_ratio.py RESULTS_ROOT raw.json [--out ratio.md]

A suite's ``env_steps_per_second`` counts J adaptation iterations x m episodes x H steps
per run; the loop also samples the target policy once more in its first E iterations
(E = ``target_eval_iterations``, PRPG's reuse window), so the env-steps it really
stepped are (J + min(E, J)) / J times as many. The ratio is that sampled rate over raw
stepping of the same env, counting the padded rows of a last chunk as stepped (``raw.json``; a Reacher type without its own row uses another
Reacher type's: the types differ in parameters, not in the model's size). Since
session 6 the programs compile ahead of the sweep (``irljax.precompile``), so the
adaptation seconds exclude compiling; summaries written before (or with
``--compile-workers 0``) include the adaptation program's compile when the cache was
cold (the first suite of an env in a call), which makes that suite's ratio a lower bound.
"""

from __future__ import annotations

import argparse
import json
import pathlib


def raw_rates(raw: dict) -> dict[str, float]:
    return {r["env"]: float(r["env_steps_per_s"]) for r in raw["results"]}


def raw_for(env: str, rates: dict[str, float]) -> tuple[str, float] | None:
    """The raw row for ``env``: its own, else one of the same family (``reacher-*``)."""
    if env in rates:
        return env, rates[env]
    family = env.split("-")[0]
    for name in sorted(rates):
        if name.split("-")[0] == family:
            return name, rates[name]
    return None


def suite_row(folder: pathlib.Path, rates: dict[str, float]) -> dict | None:
    """One row per finished suite folder (``summary.json`` and ``manifest.json``)."""
    s_path, m_path = folder / "summary.json", folder / "manifest.json"
    if not (s_path.is_file() and m_path.is_file()):
        return None
    summary = json.loads(s_path.read_text())
    cfg = json.loads(m_path.read_text())["config"]
    j = int(cfg["iterations"])
    e = cfg.get("target_eval_iterations")
    e = j if e is None else min(int(e), j)
    reported = summary.get("env_steps_per_second")
    if not reported:
        return None
    runs = int(summary["runs"])
    chunk = int(summary.get("chunk_size") or runs)
    n_chunks = int(summary.get("chunks") or -(-runs // chunk))
    # every chunk runs ``chunk`` rows (the last one padded), the summary counts ``runs``
    sampled = float(reported) * (j + e) / j * (n_chunks * chunk) / runs
    hit = raw_for(cfg["env"], rates)
    return {
        "suite": summary["suite"],
        "env": cfg["env"],
        "runs": runs,
        "batch_envs": chunk * int(cfg["batch_episodes"]),
        "iterations": j,
        "target_eval_iterations": e,
        "reported_env_steps_per_s": float(reported),
        "sampled_env_steps_per_s": sampled,
        "raw_env": hit[0] if hit else None,
        "raw_env_steps_per_s": hit[1] if hit else None,
        "ratio": sampled / hit[1] if hit else None,
        "device_kind": summary.get("device_kind"),
    }


def rows(root: pathlib.Path, raw: dict) -> list[dict]:
    rates = raw_rates(raw)
    out = []
    for folder in sorted(p for p in root.iterdir() if p.is_dir()):
        r = suite_row(folder, rates)
        if r is not None:
            out.append(r)
    return out


def markdown(table: list[dict], raw: dict) -> str:
    lines = [
        f"Raw stepping: {raw.get('device')}, batch {raw.get('batch')}, horizon "
        f"{raw.get('horizon')}.",
        "",
        "| suite | card | runs | envs per call | J + E | training env-steps/s (sampled) "
        "| raw env-steps/s | training / raw |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in table:
        raw_s = f"{r['raw_env_steps_per_s']:.3g} ({r['raw_env']})" if r["raw_env"] else "-"
        ratio = f"{r['ratio']:.2f}" if r["ratio"] is not None else "-"
        lines.append(
            f"| {r['suite']} | {r['device_kind']} | {r['runs']} | {r['batch_envs']} | "
            f"{r['iterations']} + {r['target_eval_iterations']} | "
            f"{r['sampled_env_steps_per_s']:.3g} | {raw_s} | {ratio} |"
        )
    return "\n".join(lines) + "\n"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("root", help="folder of suite folders (gpu_mujoco.sh: mujoco/)")
    p.add_argument("raw", help="raw.json of benchmarks/mjx_throughput.py")
    p.add_argument("--out", help="write the markdown table here (else print it)")
    a = p.parse_args()
    root = pathlib.Path(a.root)
    if not root.is_dir():
        raise SystemExit(f"mujoco_ratio: {root} is not a folder")
    raw = json.loads(pathlib.Path(a.raw).read_text())
    text = markdown(rows(root, raw), raw)
    if a.out:
        pathlib.Path(a.out).write_text(text)
    print(text, end="")


if __name__ == "__main__":
    main()
