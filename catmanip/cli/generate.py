# SPDX-License-Identifier: BSD-3-Clause
"""``catmanip generate``: demonstrations (train) or test scenes (test) of a task in the simulated world."""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING

from catmanip.tasks import TASKS

if TYPE_CHECKING:
    from catmanip.sim.generate import ItemResult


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
    p.add_argument(
        "--overwrite", action="store_true", help="replace a dataset folder catmanip wrote (never other files)"
    )
    p.add_argument(
        "--distractors",
        type=int,
        default=None,
        help="distractors per scene, 0..8 (default 1-5, fewer with --same-category)",
    )
    p.add_argument(
        "--same-category",
        type=int,
        default=None,
        help="extra objects of the task's own categories per scene, 0..4 (default 0-2)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Generates demonstrations (train) or test scenes (test) of a task with the simulated world.

    Every option and the OBJECTS.json are checked before ``--out`` is touched; ``--out`` is locked while the
    run writes it, and an unfinished dataset of the same request is resumed (see :mod:`catmanip.sim.generate`).

    Returns:
        0 if every item was written, else 1 (the skipped ones are listed on stderr); 130 after Ctrl-C (128 +
        SIGINT, the shell's convention), with one line on stderr saying what is complete and how to resume.
    """
    from catmanip.sim.generate import check_request, dataset_progress, summarize

    try:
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
            noise=not args.no_noise,
            same_category=args.same_category,
        )
        results = _generate(args)
    except (KeyboardInterrupt, ImportError) as err:
        if not _interrupted(err):
            raise
        done = dataset_progress(args.out)
        if done is None:
            what = f"nothing was written to '{args.out}'"
        else:
            what = (
                f"{done[0]} of {done[1]} items are done in '{args.out}' and its index.json lists the "
                "missing ones; run the same command again to finish"
            )
        print(f"catmanip generate: interrupted; {what}", file=sys.stderr)
        return 130
    for r in results:
        if not r.ok:
            print(f"skipped {r.name}: {r.message}", file=sys.stderr)
    kept = sum(r.kept for r in results)
    if kept:
        print(
            f"{args.out}: resumed an unfinished run: {kept} complete items kept, {len(results) - kept} generated"
        )
    print(f"{args.out}: {summarize(results)}")
    return 0 if all(r.ok for r in results) else 1


def _generate(args: argparse.Namespace) -> list[ItemResult]:
    """Runs the batch with a progress bar (after checking that an offscreen GL backend works)."""
    from tqdm import tqdm

    from catmanip.sim.generate import generate_dataset
    from catmanip.sim.gl import select_gl_backend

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

        return generate_dataset(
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
            same_category=args.same_category,
        )


def _interrupted(err: BaseException) -> bool:
    """Whether ``err`` is Ctrl-C, or an error it caused (an extension module whose loading it interrupted)."""
    seen: set[int] = set()
    e: BaseException | None = err
    while e is not None and id(e) not in seen:
        if isinstance(e, KeyboardInterrupt):
            return True
        seen.add(id(e))
        e = e.__cause__ or e.__context__
    return False
