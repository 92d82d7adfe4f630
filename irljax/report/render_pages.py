"""The pages of :mod:`irljax.render_run`'s output: the index of one rendered run and
the report's links to every rendered run (``irljax render SUITE_DIR``)."""

from __future__ import annotations

import html
import json
import os
import pathlib

RENDER_DIR = "render"


def index_html(info: dict) -> str:
    e = html.escape
    title = (
        f"{info['suite']}: {info['method']} ({info['profile']}), change {info['change']}, "
        f"seed {info['seed']}"
    )
    shortened = (
        f" (shortened: {info['iterations']} of the sweep's {info['sweep_iterations']})"
        if info["iterations"] < info["sweep_iterations"]
        else ""
    )

    def num(x):
        return "-" if x is None else f"{x:.4g}"

    rows = [
        ("before", "pretrained policy (theta*_{t-1}) on M_t", info["before"], "score_first"),
        ("after", f"adapted after {info['iterations']} iterations", info["after"], "score_last"),
    ]
    body = "".join(
        f'<tr><td><a href="{e(r["file"])}">{e(name)}</a></td><td>{e(what)}</td>'
        f"<td>{r['return']:.4g}</td><td>{num(info[score])}</td></tr>"
        for name, what, r, score in rows
    )
    alias = (
        f"<p>{e(info['method'])} ran as {e(info['method_run'])} (the same numbers).</p>"
        if info["method_run"] != info["method"]
        else ""
    )
    stale = (
        "<p><b>Note:</b> the folder was written by other code; the re-run may differ.</p>"
        if info["code_version_differs"]
        else ""
    )
    return f"""<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>{e(title)}</title></head>
<body><h1>{e(title)}</h1>
<p>Environment M_t: {e(info["env"])}; {info["iterations"]} adaptation
iterations{e(shortened)}. Each file is one episode of {info["frames"]} frames, the
policy's mean action at every step, from the same reset state.</p>{alias}{stale}
<table border="1" cellpadding="4">
<tr><th>file</th><th>policy</th><th>return of the episode shown</th>
<th>score of the re-run (mean return of the episodes sampled from the policy; before:
iteration 1, after: the last iteration, i.e. before its final update)</th></tr>
{body}
</table>
<p>Sweep's recorded score of this run: iteration 1 {num(info["recorded_score_first"])},
iteration {info["iterations"]} {num(info["recorded_score_at_last"])}.</p>
</body></html>
"""


def report_links(root: str | os.PathLike, out_dir: str | os.PathLike) -> list[str]:
    """Markdown lines linking every rendered run under ``root`` (one suite folder or a
    root of them) from a report written into ``out_dir``; [] when there is none."""
    root, out_dir = pathlib.Path(root), pathlib.Path(out_dir)
    found = sorted(root.glob(f"{RENDER_DIR}/*/render.json")) + sorted(
        root.glob(f"*/{RENDER_DIR}/*/render.json")
    )
    lines = []
    for path in found:
        try:
            info = json.loads(path.read_text())
            files = [(k, path.parent / info[k]["file"]) for k in ("before", "after")]
            rets = f"{info['before']['return']:.4g} -> {info['after']['return']:.4g}"
            full = info["iterations"] == info["sweep_iterations"]
            what = (
                f"{info['suite']}, {info['profile']}, {info['method']}, change {info['change']}, "
                f"seed {info['seed']}, {info['iterations']}"
                + ("" if full else f" of {info['sweep_iterations']}")
                + " iterations"
            )
        except (OSError, ValueError, KeyError, TypeError):
            continue
        links = ", ".join(
            f"[{k}]({pathlib.Path(os.path.relpath(f, out_dir)).as_posix()})"
            for k, f in [*files, ("index", path.parent / "index.html")]
        )
        lines.append(f"- {what}: {links} (episode return {rets})")
    if not lines:
        return []
    head = [
        "## Rendered rollouts (brax HTML viewer)",
        "",
        "One episode of the policy's mean action on M_t, before and after adaptation "
        "(`irljax render SUITE_DIR`).",
        "",
    ]
    return ["\n".join(head + lines) + "\n"]
