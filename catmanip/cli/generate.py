# SPDX-License-Identifier: BSD-3-Clause
"""``catmanip generate``: demonstrations (train) or test scenes (test) of a task in the simulated world."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from catmanip.tasks import TASKS


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Registers the subcommand and its options."""
    p = sub.add_parser("generate", help="generate demonstrations or test scenes in the simulated world")
    p.add_argument("--task", required=True, choices=TASKS)
    p.add_argument("--split", required=True, choices=("train", "test"))
    p.add_argument("--count", type=int, required=True, help="number of demonstrations / scenes")
    p.add_argument("--seed", type=int, default=0, help="base seed (same seed, same files)")
    p.add_argument("--out", required=True, help="dataset folder")
    p.add_argument("--workers", type=int, default=1, help="worker processes (1)")
    p.add_argument("--no-noise", action="store_true", help="exact depth, no sensor noise")
    p.add_argument("--objects", help="OBJECTS.json listing user meshes (path, category, scale, color)")
    p.add_argument("--overwrite", action="store_true", help="replace a dataset folder that holds data")
    p.add_argument("--distractors", type=int, default=None, help="distractors per scene, 0..8 (default 1-5)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Generates demonstrations (train) or test scenes (test) of a task with the simulated world.

    Returns:
        0 if every item was written, else 1 (the skipped ones are listed on stderr).
    """
    from tqdm import tqdm

    from catmanip.io.outputs import check_folder_target
    from catmanip.sim.generate import check_request, generate_dataset, summarize
    from catmanip.sim.gl import select_gl_backend

    check_request(
        args.task,
        args.split,
        args.count,
        args.workers,
        args.out,
        args.overwrite,
        seed=args.seed,
        num_distractors=args.distractors,
        objects_json=args.objects,
    )
    check_folder_target(Path(args.out), "--out")
    select_gl_backend()  # fail early, with the fix, if no offscreen GL works
    with tqdm(
        total=args.count,
        unit="demo" if args.split == "train" else "scene",
        desc=f"{args.task}/{args.split}",
        disable=args.quiet,
    ) as bar:
        last = [0]

        def progress(done: int, total: int) -> None:
            bar.update(done - last[0])
            last[0] = done

        results = generate_dataset(
            args.task,
            args.split,
            args.count,
            args.seed,
            args.out,
            workers=args.workers,
            noise=not args.no_noise,
            objects_json=args.objects,
            overwrite=args.overwrite,
            progress=progress,
            num_distractors=args.distractors,
        )
    for r in results:
        if not r.ok:
            print(f"skipped {r.name}: {r.message}", file=sys.stderr)
    print(f"{args.out}: {summarize(results)}")
    return 0 if all(r.ok for r in results) else 1
