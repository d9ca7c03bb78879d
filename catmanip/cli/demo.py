# SPDX-License-Identifier: BSD-3-Clause
"""``catmanip demo``: the main job. For each task: generate demonstrations and test scenes with novel
objects, label the demonstrations, train the methods, evaluate them statically, run them closed loop with the
robot, and write a report (``OUT/report.html``, ``report.md``, ``report.json``); see :mod:`catmanip.demo`."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from catmanip.exceptions import InputError


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Registers the subcommand and its options."""
    from catmanip.demo import ALL_METHODS
    from catmanip.tasks import TASKS

    p = sub.add_parser(
        "demo",
        help="learn the tasks from demonstrations, run them closed loop with the robot, write a report",
    )
    p.add_argument("--out", default="catmanip-demo", help="folder of the run and its report (catmanip-demo)")
    size = p.add_mutually_exclusive_group()
    size.add_argument("--quick", action="store_true", help="a smoke run of a few minutes (tiny data)")
    size.add_argument(
        "--paper", action="store_true", help="the paper's protocol (80 demos, 20 scenes, 5 seeds)"
    )
    p.add_argument("--tasks", nargs="+", choices=TASKS, help="tasks (all four)")
    p.add_argument("--methods", nargs="+", choices=ALL_METHODS, help="methods (proposed, image_only)")
    p.add_argument("--demos", type=int, help="training demonstrations per task (80)")
    p.add_argument("--scenes", type=int, help="test scenes per task (10)")
    p.add_argument("--seeds", type=int, help="training seeds per method (1)")
    p.add_argument("--robot", choices=("iiwa14", "panda"), default=None, help="robot (iiwa14)")
    p.add_argument(
        "--grasp",
        choices=("friction", "weld"),
        default=None,
        help="how executed grasps hold: the physical gripper's friction (default) or a weld (comparison)",
    )
    p.add_argument("--workers", type=int, default=2, help="tasks run at a time, one process each (2)")
    p.add_argument("--fresh", action="store_true", help="recompute every stage (ignore the cache)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Runs the demo into ``--out`` and prints the summary table.

    Returns:
        0 when every task's stages ran, 1 when one failed (the report says which; the others were done).
    """
    from dataclasses import replace

    from catmanip.demo import DemoSettings, run_demo
    from catmanip.io.outputs import FolderLock, check_folder_target

    s = DemoSettings.quick() if args.quick else DemoSettings.paper() if args.paper else DemoSettings()
    changes: dict[str, Any] = {
        k: v
        for k, v in (
            ("tasks", tuple(args.tasks) if args.tasks else None),
            ("methods", tuple(args.methods) if args.methods else None),
            ("train_demos", args.demos),
            ("test_scenes", args.scenes),
            ("seeds", args.seeds),
            ("robot", args.robot),
            ("grasp", args.grasp),
        )
        if v is not None
    }
    s = replace(s, **changes)
    if s.curve_task is not None and s.curve_task not in s.tasks:
        s = replace(s, curve_task=None)
    if s.methods[0] != "proposed" and "proposed" in s.methods:
        s = replace(s, methods=("proposed", *(m for m in s.methods if m != "proposed")))
    s = replace(s, curve_sizes=tuple(n for n in s.curve_sizes if n < s.train_demos))
    try:
        s.check()
    except InputError as err:
        raise InputError(f"demo: {err}") from None
    if not 1 <= args.workers <= 16:
        raise InputError(f"--workers: expected 1..16, got {args.workers}")
    out = Path(args.out)
    if not out.exists():
        check_folder_target(out, "--out")
    elif not out.is_dir():
        raise InputError(f"--out: '{out}' is a file; choose a folder")
    elif (
        any(out.iterdir())
        and not (out / "report.json").exists()
        and not any((out / t).is_dir() for t in s.tasks)
    ):
        raise InputError(f"--out: '{out}' holds other files; choose a new or empty folder, or a demo folder")
    out.mkdir(parents=True, exist_ok=True)
    print(
        f"catmanip demo: {', '.join(s.tasks)}; {s.train_demos} demos, {s.test_scenes} test scenes per task, "
        f"methods {', '.join(s.methods)}, {s.seeds} seed(s), {args.workers} worker(s) -> {out}"
    )
    with FolderLock(out, option="--out", command="catmanip demo"):
        report = run_demo(out, s, workers=args.workers, fresh=args.fresh)
    print()
    print(f"{'task':<22} {'method':<11} {'static pair':>11} {'static succ':>11} {'executed':>9}  failures")
    for task, methods in report["tasks"].items():
        for m, r in methods.items():
            e = r["executed"]
            pa, ts = r["static"]["pair_accuracy"], r["static"]["task_success"]
            fails = ", ".join(f"{k} {v}" for k, v in e["failures"].items()) or "-"
            print(
                f"{task:<22} {m:<11} {'-' if pa is None else f'{100 * pa:.0f} %':>11} "
                f"{'-' if ts is None else f'{100 * ts:.0f} %':>11} {e['successes']:>4}/{e['trials']:<4}  {fails}"
            )
    for task, e in report["errors"].items():
        print(f"{task}: FAILED at {e['stage']}: {e['error']}")
    print(
        f"wall {report['timings_s']['wall']:.0f} s; report: {out / 'report.html'} (and report.md, report.json)"
    )
    return 1 if report["errors"] else 0
