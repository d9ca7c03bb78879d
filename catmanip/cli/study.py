# SPDX-License-Identifier: BSD-3-Clause
"""``catmanip study``: the paper's comparison for one task, every method trained on growing numbers of
demos with several seeds and judged on test scenes; learning curves as PNG, CSV and JSON
(:mod:`catmanip.learn.study`)."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from catmanip.cli.train import METHOD_CHOICES
from catmanip.exceptions import InputError
from catmanip.tasks import TASKS


def _sizes(text: str) -> list[int]:
    try:
        sizes = [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise InputError(
            f"--demos: expected numbers of demos separated by commas (5,10,20), got {text!r}"
        ) from None
    if not sizes or min(sizes) < 1:
        raise InputError(f"--demos: expected positive numbers of demos, got {text!r}")
    return sizes


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Registers the subcommand and its options."""
    p = sub.add_parser("study", help="learning curves of every method on one task (the paper's comparison)")
    p.add_argument("--task", required=True, choices=TASKS)
    p.add_argument("--data", required=True, metavar="DATASET_DIR", help="labelled dataset of the task")
    p.add_argument(
        "--scenes",
        required=True,
        nargs="+",
        metavar="DIR",
        help="test scene folders (catmanip generate --split test)",
    )
    p.add_argument("--out", required=True, metavar="DIR", help="study folder (runs, curves.png/csv/json)")
    p.add_argument("--methods", nargs="+", choices=METHOD_CHOICES, default=list(METHOD_CHOICES))
    p.add_argument("--demos", default="5,10,20,40,80", help="numbers of training demos (5,10,20,40,80)")
    p.add_argument("--seeds", type=int, default=5, help="seeds per size (5)")
    p.add_argument("--epochs", type=int, default=None, help="most epochs (100)")
    p.add_argument("--points", type=int, default=None, help="points per object (128)")
    p.add_argument("--k", type=int, default=None, help="DGCNN neighbours (12)")
    p.add_argument("--widths", default=None, help="DGCNN EdgeConv widths (32,32,64,128)")
    p.add_argument("--lr", type=float, default=None, help=argparse.SUPPRESS)
    p.add_argument("--batch", type=int, default=None, help=argparse.SUPPRESS)
    p.add_argument("--patience", type=int, default=None, help="early-stopping patience, epochs (15)")
    p.add_argument("--threads", type=int, default=0, help="torch threads (0: torch's default)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run, seed=0)


def run(args: argparse.Namespace) -> int:
    """Runs the study into --out and prints the curves' table.

    Returns:
        0; errors raise a ``CatmanipError``.
    """
    from tqdm import tqdm

    from catmanip.cli.train import configs, dataset_steps
    from catmanip.io.outputs import check_folder_target
    from catmanip.labelling.types import LabellingParams
    from catmanip.learn.evaluate import check_task, load_test_scenes, scene_dirs
    from catmanip.learn.study import METRICS, run_study

    sizes = _sizes(args.demos)
    if not 1 <= args.seeds <= 100:
        raise InputError(f"--seeds: expected 1..100, got {args.seeds}")
    net, cfg = configs(args)
    steps, labelling = dataset_steps(args.data)
    tasks = {s.task for s in steps}
    if tasks != {args.task}:
        raise InputError(f"--data: the dataset's demos are of {sorted(map(str, tasks))}, not {args.task!r}")
    dirs = [d for folder in args.scenes for d in scene_dirs(folder)]
    from pathlib import Path

    out = Path(args.out)
    if not out.exists():
        check_folder_target(out, "--out")
    params = LabellingParams.from_fingerprint(labelling)
    scenes, skipped = load_test_scenes(dirs, params)
    for name, reason in skipped:
        print(f"skipped {name}: {reason}", file=sys.stderr)
    check_task(scenes, args.task)
    bar = tqdm(
        total=len(args.methods) * len(set(sizes)) * args.seeds, unit="run", desc="study", disable=args.quiet
    )

    def progress(done: int, total: int, r: Any, summary: dict[str, Any] | None) -> None:
        bar.update(done - bar.n)
        if summary is not None:
            bar.set_postfix_str(f"{r.name}: success {summary['task_success']:.2f}")

    try:
        study = run_study(
            steps, scenes, out, task=args.task, methods=args.methods, demos=sizes, seeds=args.seeds,
            network=net, config=cfg, labelling=labelling, progress=progress,
        )  # fmt: skip
    finally:
        bar.close()
    header = f"{'method':>11} {'demos':>5} " + " ".join(
        f"{k.split('.')[0][:8] + '.' + k.split('.')[-1][-1] if '.' in k else k[:10]:>12}" for k, _ in METRICS
    )
    print(f"{args.task}: {len(scenes)} test scenes, {args.seeds} seeds (mean +- std)")
    print(header)
    for method, rows in study["methods"].items():
        for row in rows:
            cells = []
            for key, _ in METRICS:
                v = row[key]
                cells.append(
                    f"{'-':>12}" if v["mean"] is None else f"{v['mean']:.2f} +- {v['std']:.2f}".rjust(12)
                )
            print(f"{method:>11} {row['demos']:>5} " + " ".join(cells))
    print(f"wrote {out / 'curves.png'}, {out / 'curves.csv'}, {out / 'curves.json'}")
    return 0
