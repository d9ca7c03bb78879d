# SPDX-License-Identifier: BSD-3-Clause
"""The paper's empirical study: every method trained on growing numbers of labelled demos, several seeds,
judged statically on test scenes with novel objects; learning curves (mean +- std over seeds) as CSV, JSON
and a PNG in the paper's layout (rows: tasks; columns: metrics).

Each run (method, number of demos, seed) is written to ``OUT/runs/`` as soon as it is done (its checkpoint
and its evaluation), so that an interrupted study resumes where it stopped; a run whose files are there
with the same settings is read back, not trained again.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from catmanip.exceptions import InputError
from catmanip.io.outputs import write_text_atomic

#: The paper's numbers of training demos.
DEFAULT_DEMOS = (5, 10, 20, 40, 80)
#: The figures plotted, as (key in a summary, column title).
METRICS = (
    ("pair_accuracy.step1", "pair accuracy, step 1"),
    ("pair_accuracy.step2", "pair accuracy, step 2"),
    ("keypose_accuracy.step1", "grasp accuracy"),
    ("keypose_accuracy.step2", "keypose accuracy, step 2"),
    ("task_success", "task success"),
)


def metric(summary: dict[str, Any], key: str) -> float:
    """A figure of an evaluation summary by its dotted key (NaN when absent)."""
    value: Any = summary
    for part in key.split("."):
        if not isinstance(value, dict) or part not in value:
            return float("nan")
        value = value[part]
    return float("nan") if value is None else float(value)


@dataclass(frozen=True)
class Run:
    """One training run of the study."""

    method: str
    demos: int
    seed: int

    @property
    def name(self) -> str:
        return f"{self.method}_n{self.demos:03d}_s{self.seed}"


def run_study(
    steps: Sequence[Any],
    scenes: Sequence[Any],
    out: str | Path,
    *,
    task: str,
    methods: Sequence[str],
    demos: Sequence[int] = DEFAULT_DEMOS,
    seeds: int = 5,
    network: Any = None,
    config: Any = None,
    labelling: dict[str, Any] | None = None,
    progress: Callable[[int, int, Run, dict[str, Any] | None], None] | None = None,
) -> dict[str, Any]:
    """Trains and evaluates every (method, demos, seed); returns the study's JSON (also written to ``out``).

    Args:
        steps: The labelled steps of the task (all demos; each run draws its demos by its seed).
        scenes: Observed test scenes (:func:`catmanip.learn.evaluate.load_test_scenes`).
        out: Folder of the study (made if missing).
        task: The task.
        methods: Methods of :data:`catmanip.learn.train.METHODS`.
        demos: Numbers of training demos (each at most the dataset's).
        seeds: Seeds per size (0..seeds-1).
        network, config: :class:`~catmanip.learn.networks.NetworkConfig` and
            :class:`~catmanip.learn.train.TrainConfig` (their seed is the run's).
        labelling: The dataset's labelling settings (kept in the checkpoints).
        progress: Called after each run with (done, total, run, its summary or None when read back).

    Raises:
        InputError: an unknown method, a size above the dataset's demos, seeds < 1, no scene.
    """
    from dataclasses import replace

    from catmanip.labelling.dataset import SCHEMA_VERSION
    from catmanip.learn.evaluate import evaluate_policy, summarize
    from catmanip.learn.networks import NetworkConfig
    from catmanip.learn.policy import Policy
    from catmanip.learn.train import (
        METHODS,
        TrainConfig,
        load_checkpoint,
        save_checkpoint,
        select_demos,
        train,
    )

    network = network or NetworkConfig()
    config = config or TrainConfig()
    for m in methods:
        if m not in METHODS:
            raise InputError(f"methods: expected some of {', '.join(METHODS)}, got {m!r}")
    available = len({s.demo for s in steps})
    sizes = sorted({int(n) for n in demos})
    if not sizes or sizes[0] < 1 or sizes[-1] > available:
        raise InputError(
            f"demos: expected sizes in 1..{available} (the dataset's labelled demos), got {list(demos)}"
        )
    if seeds < 1:
        raise InputError(f"seeds: expected at least 1, got {seeds}")
    if not scenes:
        raise InputError("study: no test scene to evaluate on")
    out = Path(out)
    (out / "runs").mkdir(parents=True, exist_ok=True)
    runs = [Run(m, n, s) for m in methods for n in sizes for s in range(seeds)]
    settings = {
        "network": network.to_dict(),
        "train": asdict(config),
        "scenes": sorted(s.name for s in scenes),
    }
    records: list[dict[str, Any]] = []
    for k, run in enumerate(runs):
        result_path = out / "runs" / f"{run.name}.json"
        model_path = out / "runs" / f"{run.name}.pt"
        record = None
        if result_path.is_file():
            try:
                old = json.loads(result_path.read_text())
                if old.get("settings") == settings:
                    record = old
            except (OSError, json.JSONDecodeError):
                record = None
        fresh = record is None
        if record is None:
            cfg = replace(config, seed=run.seed)
            chosen = select_demos(steps, run.demos, run.seed)
            t0 = time.perf_counter()
            result = train(chosen, network, cfg, method=run.method)
            seconds = time.perf_counter() - t0
            save_checkpoint(
                model_path, result, method=run.method, task=task, network=network, config=cfg,
                schema_version=SCHEMA_VERSION, labelling=labelling, demos=sorted({s.demo for s in chosen}),
            )  # fmt: skip
            policy = Policy(load_checkpoint(model_path))
            summary = summarize(evaluate_policy(policy, scenes), method=run.method, task=task)
            record = {**asdict(run), "settings": settings, "train_seconds": seconds, "summary": summary}
            write_text_atomic(result_path, json.dumps(record, indent=1))
        records.append(record)
        if progress is not None:
            progress(k + 1, len(runs), run, record["summary"] if fresh else None)
    study = curves(records, task=task)
    study["settings"] = settings
    write_outputs(study, out)
    return study


def curves(records: Sequence[dict[str, Any]], *, task: str) -> dict[str, Any]:
    """Mean and std over seeds of every metric, per method and size."""
    table: dict[str, dict[int, list[dict[str, Any]]]] = {}
    for r in records:
        table.setdefault(r["method"], {}).setdefault(int(r["demos"]), []).append(r)
    out: dict[str, Any] = {"task": task, "metrics": [k for k, _ in METRICS], "methods": {}}
    for method, by_size in table.items():
        rows = []
        for n in sorted(by_size):
            rs = by_size[n]
            row: dict[str, Any] = {
                "demos": n,
                "seeds": len(rs),
                "train_seconds": float(np.mean([r["train_seconds"] for r in rs])),
            }
            for key, _ in METRICS:
                values = np.array([metric(r["summary"], key) for r in rs], dtype=np.float64)
                row[key] = {
                    "mean": float(np.nanmean(values)) if np.isfinite(values).any() else None,
                    "std": float(np.nanstd(values)) if np.isfinite(values).any() else None,
                    "values": [None if not np.isfinite(v) else float(v) for v in values],
                }
            rows.append(row)
        out["methods"][method] = rows
    return out


def write_outputs(
    study: dict[str, Any], out: str | Path, *, studies: Sequence[dict[str, Any]] | None = None
) -> None:
    """``curves.json``, ``curves.csv`` and ``curves.png`` of a study (or of several tasks' studies)."""
    out = Path(out)
    all_studies = list(studies) if studies is not None else [study]
    write_text_atomic(
        out / "curves.json", json.dumps(all_studies if studies is not None else study, indent=1)
    )
    lines = ["task,method,demos,seeds,metric,mean,std"]
    for st in all_studies:
        for method, rows in st["methods"].items():
            for row in rows:
                for key, _ in METRICS:
                    v = row[key]
                    mean = "" if v["mean"] is None else f"{v['mean']:.4f}"
                    std = "" if v["std"] is None else f"{v['std']:.4f}"
                    lines.append(f"{st['task']},{method},{row['demos']},{row['seeds']},{key},{mean},{std}")
    write_text_atomic(out / "curves.csv", "\n".join(lines) + "\n")
    plot_curves(all_studies, out / "curves.png")


def plot_curves(studies: Sequence[dict[str, Any]], path: str | Path) -> Path:
    """The learning curves as a PNG: one row per task, one column per metric, one line per method (mean,
    with a band of +- one std over seeds), the number of demos on a log axis."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import FixedLocator, NullLocator

    rows, cols = len(studies), len(METRICS)
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 2.6 * rows), squeeze=False, sharey=True)
    for r, st in enumerate(studies):
        for c, (key, title) in enumerate(METRICS):
            ax = axes[r][c]
            for method, data in st["methods"].items():
                xs = np.array([row["demos"] for row in data], dtype=float)
                mean = np.array([np.nan if row[key]["mean"] is None else row[key]["mean"] for row in data])
                std = np.array([0.0 if row[key]["std"] is None else row[key]["std"] for row in data])
                (line,) = ax.plot(xs, mean, marker="o", ms=3, label=method)
                ax.fill_between(xs, mean - std, mean + std, color=line.get_color(), alpha=0.15, lw=0)
            ax.set_xscale("log")
            sizes = sorted({row["demos"] for data in st["methods"].values() for row in data})
            ax.xaxis.set_major_locator(FixedLocator(sizes))  # the sizes studied, as plain numbers
            ax.xaxis.set_minor_locator(NullLocator())
            ax.set_xticklabels([str(n) for n in sizes])
            ax.set_ylim(-0.02, 1.02)
            if r == 0:
                ax.set_title(title, fontsize=9)
            if c == 0:
                ax.set_ylabel(st["task"], fontsize=9)
            if r == rows - 1:
                ax.set_xlabel("training demos")
            ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    tmp.replace(path)
    return path
