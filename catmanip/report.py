# SPDX-License-Identifier: BSD-3-Clause
"""The demo's report: ``report.json`` (the figures), ``report.md`` (the tables) and ``report.html`` (one
self-contained page: tables, and the figures embedded as PNG data, so that it opens with no network).

The figures: executed task success per task and method (the paper's real-robot table redone in
simulation), the learning curve, the keypose errors on the test scenes, and filmstrips of a demonstration
and of a closed-loop execution; the meshcat previews are linked (files beside the report).
"""

from __future__ import annotations

import base64
import html
import io
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["filmstrip", "write_report"]


def _pct(v: float | None) -> str:
    return "-" if v is None else f"{100 * v:.1f} %"


def filmstrip(frames_dir: Path, count: int = 6, height: int = 160) -> np.ndarray | None:
    """``count`` colour frames of a recording (evenly spaced), scaled to ``height`` pixels and side by side:
    (H, W, 3) uint8, or None when the folder has no frames."""
    from catmanip.io.images import read_color_png

    files = sorted((frames_dir / "color").glob("*.png")) if frames_dir.is_dir() else []
    if not files:
        return None
    pick = [files[round(i)] for i in np.linspace(0, len(files) - 1, min(count, len(files)))]
    tiles = []
    for f in pick:
        img = read_color_png(f)
        step = max(1, img.shape[0] // height)
        tiles.append(img[::step, ::step])
    h = min(t.shape[0] for t in tiles)
    return np.concatenate([t[:h] for t in tiles], axis=1)


def _png(fig: Any) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    return buf.getvalue()


def _figures(outcomes: Sequence[dict[str, Any]], out: Path) -> dict[str, bytes]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figs: dict[str, bytes] = {}
    tasks = [o["task"] for o in outcomes if o["methods"]]
    methods = sorted({m for o in outcomes for m in o["methods"]}, key=lambda m: (m != "proposed", m))
    if tasks:
        fig, ax = plt.subplots(figsize=(8, 3.2))
        width = 0.8 / max(1, len(methods))
        for j, m in enumerate(methods):
            vals = []
            for o in outcomes:
                if not o["methods"]:
                    continue
                e = o["methods"].get(m, {}).get("executed")
                vals.append(100.0 * e["successes"] / e["trials"] if e and e["trials"] else 0.0)
            ax.bar(np.arange(len(tasks)) + j * width, vals, width, label=m)
        ax.set_xticks(np.arange(len(tasks)) + 0.4 - width / 2, tasks)
        ax.set_ylabel("executed success, %")
        ax.set_ylim(0, 100)
        ax.legend(fontsize=8)
        ax.set_title("closed-loop task success on novel objects (simulated iiwa14)")
        figs["executed"] = _png(fig)
        plt.close(fig)

        fig, axes = plt.subplots(1, len(tasks), figsize=(3.2 * len(tasks), 3), squeeze=False)
        for ax, o in zip(axes[0], [o for o in outcomes if o["methods"]], strict=True):
            data, labels = [], []
            for m in methods:
                errs = o["methods"].get(m, {}).get("static", {}).get("errors_mm", [])
                for k in (0, 1):
                    v = [e[k] for e in errs if e[k] is not None]
                    data.append(v if v else [np.nan])
                    labels.append(f"{m[:8]}\nstep {k + 1}")
            ax.boxplot(data, showfliers=False)
            ax.set_xticks(range(1, len(labels) + 1), labels, fontsize=6)
            ax.set_yscale("log")
            ax.set_title(o["task"], fontsize=9)
            ax.set_ylabel("keypose error, mm")
        figs["keypose_errors"] = _png(fig)
        plt.close(fig)
    curve = [(o["task"], o["curve"]) for o in outcomes if o["curve"]]
    if curve:
        fig, ax = plt.subplots(figsize=(4.5, 3))
        for task, pts in curve:
            pts = sorted(pts, key=lambda p: p["demos"])
            x = [p["demos"] for p in pts]
            ax.plot(x, [100 * (p["task_success"] or 0) for p in pts], "o-", label=f"{task}: task success")
            ax.plot(x, [100 * (p["pair_accuracy"] or 0) for p in pts], "s--", label=f"{task}: both pairs")
            ax.set_xscale("log")
            ax.set_xticks(x, [str(v) for v in x])
            ax.set_xticks([], minor=True)  # the sizes run, not the log axis's own ticks
        ax.set_xlabel("training demonstrations")
        ax.set_ylabel("%")
        ax.set_ylim(0, 100)
        ax.legend(fontsize=7)
        ax.set_title("learning curve (proposed, static)")
        figs["curve"] = _png(fig)
        plt.close(fig)
    for o in outcomes:
        for name, sub in (("demo", o["files"].get("demo")), ("execution", o["files"].get("record"))):
            if not sub:
                continue
            folder = out / sub
            if name == "demo":
                firsts = sorted(p for p in folder.iterdir() if p.is_dir()) if folder.is_dir() else []
                folder = firsts[0] if firsts else folder
            strip = filmstrip(folder)
            if strip is None or f"strip_{name}" in figs:
                continue
            fig, ax = plt.subplots(figsize=(12, 12 * strip.shape[0] / strip.shape[1] + 0.4))
            ax.imshow(strip)
            ax.set_axis_off()
            ax.set_title(
                f"{o['task']}: a {'demonstration' if name == 'demo' else 'closed-loop execution'}", fontsize=9
            )
            figs[f"strip_{name}"] = _png(fig)
            plt.close(fig)
    return figs


def _tables(report: dict[str, Any]) -> list[str]:
    lines = [
        "| task | method | static pair accuracy (both steps) | static task success | executed successes / trials | failures | grasps retried |",
        "|---|---|---|---|---|---|---|",
    ]
    for task, methods in report["tasks"].items():
        for m, r in methods.items():
            e = r["executed"]
            fails = ", ".join(f"{k} {v}" for k, v in e["failures"].items()) or "-"
            lines.append(
                f"| {task} | {m} | {_pct(r['static']['pair_accuracy'])} | {_pct(r['static']['task_success'])} | "
                f"{e['successes']} / {e['trials']} | {fails} | {e.get('retried', 0)} |"
            )
    return lines


def write_report(
    out: str | Path, outcomes: Sequence[dict[str, Any]], settings: dict[str, Any], *, wall_s: float
) -> dict[str, Any]:
    """Writes ``report.json``, ``report.md`` and ``report.html`` into ``out``; returns the JSON."""
    from catmanip import __version__
    from catmanip.io.outputs import write_text_atomic

    out = Path(out)
    timings: dict[str, float] = {}
    for o in outcomes:
        for k, v in o["timings_s"].items():
            timings[k] = timings.get(k, 0.0) + float(v)
    timings["wall"] = float(wall_s)
    report: dict[str, Any] = {
        "catmanip": __version__,
        "tasks": {
            o["task"]: {
                m: {
                    "static": {
                        "pair_accuracy": r["static"]["pair_accuracy"],
                        "task_success": r["static"]["task_success"],
                    },
                    "executed": {
                        k: r["executed"].get(k, 0)
                        for k in ("successes", "trials", "failures", "median_trial_s", "retried")
                    },
                    "keypose_error_mm": r["static"]["keypose_error_mm"],
                    "seeds": r["seeds"],
                }
                for m, r in o["methods"].items()
            }
            for o in outcomes
        },
        "labelling": {o["task"]: (o["labelling"] or {}).get("quality") for o in outcomes},
        "curve": {o["task"]: o["curve"] for o in outcomes if o["curve"]},
        "errors": {
            o["task"]: {"stage": o["error_stage"], "error": o["error"]} for o in outcomes if o["error"]
        },
        "cached": {o["task"]: o["cached"] for o in outcomes},
        "timings_s": {k: round(v, 2) for k, v in timings.items()},
        "settings": settings,
        "files": {o["task"]: o["files"] for o in outcomes},
    }
    write_text_atomic(out / "report.json", json.dumps(report, indent=1) + "\n")
    figs = _figures(outcomes, out)
    (out / "figures").mkdir(exist_ok=True)
    for name, data in figs.items():
        (out / "figures" / f"{name}.png").write_bytes(data)
    table = _tables(report)
    sizes = (
        f"{settings['train_demos']} training demonstrations and {settings['test_scenes']} test scenes (novel objects) "
        f"per task, {settings['seeds']} seed(s), methods {', '.join(settings['methods'])}, robot {settings['robot']}, "
        f"grasps {'held by friction (the physical gripper)' if settings.get('grasp', 'friction') == 'friction' else 'welded to the tcp'}"
    )
    timing_lines = [f"| {k} | {v:.0f} s |" for k, v in report["timings_s"].items()]
    md = [
        "# catmanip demo report",
        "",
        f"catmanip {__version__}; {sizes}.",
        "",
        "## Executed in simulation (closed loop) and static evaluation",
        "",
        *table,
        "",
    ]
    if report["errors"]:
        md += (
            ["## Failed stages", ""]
            + [f"- {t}: {e['stage']}: {e['error']}" for t, e in report["errors"].items()]
            + [""]
        )
    md += ["## Labelling quality (automatic labels against the simulator's truth)", ""]
    for task, q in report["labelling"].items():
        t = (q or {}).get("tasks", {}).get(task) if q else None
        if t:
            md.append(
                f"- {task}: {t['demos']} demos, pair accuracy {_pct(t['pair_accuracy'])}, keypose error median "
                f"{(t['keypose_error_mm'] or {}).get('median', float('nan')):.1f} mm"
            )
    md += [
        "",
        "## Timings (seconds summed over the tasks; wall: the whole run)",
        "",
        "| stage | time |",
        "|---|---|",
        *timing_lines,
        "",
    ]
    previews = [(t, f["preview"]) for t, f in report["files"].items() if f.get("preview")]
    if previews:
        md += ["## Meshcat previews", ""] + [f"- [{t}]({p})" for t, p in previews] + [""]
    md += ["Figures: " + ", ".join(f"figures/{n}.png" for n in figs), ""]
    write_text_atomic(out / "report.md", "\n".join(md))
    body = [f"<h1>catmanip demo report</h1><p>catmanip {html.escape(__version__)}; {html.escape(sizes)}.</p>"]
    if "executed" in figs:
        body.append(_img(figs["executed"]))
    body.append(_md_table_html(table))
    if report["errors"]:
        body.append(
            "<h2>Failed stages</h2><ul>"
            + "".join(
                f"<li>{html.escape(t)}: {html.escape(str(e['stage']))}: {html.escape(str(e['error']))}</li>"
                for t, e in report["errors"].items()
            )
            + "</ul>"
        )
    for name, title in (
        ("curve", "Learning curve"),
        ("keypose_errors", "Keypose errors on the test scenes"),
        ("strip_demo", "A demonstration"),
        ("strip_execution", "A closed-loop execution"),
    ):
        if name in figs:
            body.append(f"<h2>{title}</h2>{_img(figs[name])}")
    body.append(
        "<h2>Labelling quality</h2><ul>"
        + "".join(
            f"<li>{html.escape(line[2:])}</li>"
            for line in md
            if line.startswith("- ") and "demos, pair accuracy" in line
        )
        + "</ul>"
    )
    body.append("<h2>Timings</h2>" + _md_table_html(["| stage | time |", "|---|---|", *timing_lines]))
    if previews:
        body.append(
            "<h2>Meshcat previews</h2><ul>"
            + "".join(f'<li><a href="{html.escape(p)}">{html.escape(t)}</a></li>' for t, p in previews)
            + "</ul>"
        )
    body.append(f"<h2>Settings</h2><pre>{html.escape(json.dumps(settings, indent=1))}</pre>")
    page = (
        "<!DOCTYPE html><html><head><meta charset='utf-8'><title>catmanip demo report</title><style>"
        "body{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em}table{border-collapse:collapse}"
        "td,th{border:1px solid #bbb;padding:3px 8px;font-size:13px}img{max-width:100%}</style></head><body>"
        + "\n".join(body)
        + "</body></html>\n"
    )
    write_text_atomic(out / "report.html", page)
    return report


def _img(data: bytes) -> str:
    return f'<img alt="figure" src="data:image/png;base64,{base64.b64encode(data).decode()}">'


def _md_table_html(lines: list[str]) -> str:
    rows = [[c.strip() for c in line.strip("|").split("|")] for line in lines if not set(line) <= set("|-")]
    head, *rest = rows
    return (
        "<table><tr>" + "".join(f"<th>{html.escape(c)}</th>" for c in head) + "</tr>"
        + "".join("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in r) + "</tr>" for r in rest)
        + "</table>"
    )  # fmt: skip
