# SPDX-License-Identifier: BSD-3-Clause
"""``catmanip label``: demonstrations labelled automatically (tool, target, keypose per step) into a dataset
folder, with the quality report where the demos have truth.json."""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING

from catmanip.exceptions import InputError
from catmanip.tasks import TASKS

if TYPE_CHECKING:
    from catmanip.labelling import LabellingParams
    from catmanip.labelling.batch import BatchResult


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Registers the subcommand and its options."""
    p = sub.add_parser(
        "label", help="label demonstrations automatically (tool, target, keypose) into a dataset"
    )
    p.add_argument(
        "demos",
        metavar="DEMOS_DIR",
        help="a catmanip generate dataset (train), a demo folder (recording, PNG pairs, PCDs) or a folder of them",
    )
    p.add_argument("--out", required=True, metavar="DATASET_DIR", help="labelled dataset folder")
    p.add_argument("--workers", type=int, default=1, help="worker processes (1)")
    p.add_argument("--points", type=int, default=1024, help="points per object in the records (1024)")
    p.add_argument(
        "--overwrite", action="store_true", help="label every demo again (replaces only what label wrote)"
    )
    p.add_argument("--task", choices=TASKS, default=None, help="task of demos without a generate index.json")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def _params(args: argparse.Namespace) -> LabellingParams:
    """The labelling settings of the options (checked before anything is read or written)."""
    from catmanip.labelling import LabellingParams
    from catmanip.labelling.batch import MAX_WORKERS
    from catmanip.labelling.types import MAX_POINTS

    if not 1 <= args.workers <= MAX_WORKERS:
        raise InputError(f"--workers: expected 1..{MAX_WORKERS}, got {args.workers}")
    if not 1 <= args.points <= MAX_POINTS:
        raise InputError(f"--points: expected a number of points in 1..{MAX_POINTS}, got {args.points}")
    return LabellingParams(points=args.points)


def run(args: argparse.Namespace) -> int:
    """Labels the demonstrations of DEMOS_DIR into --out (see :mod:`catmanip.labelling.batch`).

    The options, DEMOS_DIR and --out are checked before --out is touched; --out is locked while the run
    writes it, its index.json rewritten after every demo; the same command again resumes (demos labelled
    with the same settings are kept).

    Returns:
        0 when at least one demo is labelled (the skipped ones are listed on stderr and counted by reason in
        the summary), 1 when none could be; 130 after Ctrl-C, with one line on stderr saying what is done
        and how to resume.
    """
    from catmanip.cli.generate import _interrupted
    from catmanip.labelling.batch import dataset_progress, quality_table, summary_table

    params = _params(args)
    try:
        result = _label(args, params)
    except (KeyboardInterrupt, ImportError) as err:
        if not _interrupted(err):
            raise
        done = dataset_progress(args.out)
        if done is None:
            what = f"nothing was written to '{args.out}'"
        else:
            what = (
                f"{done[0]} of {done[1]} demos are done in '{args.out}' and its index.json lists the pending "
                "ones; run the same command again to finish"
            )
        print(f"catmanip label: interrupted; {what}", file=sys.stderr)
        return 130
    for d in result.skipped:
        print(f"skipped {d.name}: {d.reason}", file=sys.stderr)
    for d in result.demos:
        if d.quality_error:
            print(f"not compared with its truth: {d.name}: {d.quality_error}", file=sys.stderr)
    print(summary_table(result))
    if result.quality is not None:
        print(quality_table(result.quality))
        print(f"wrote {result.out / 'label_quality.json'}")
    return 0 if result.labelled else 1


def _label(args: argparse.Namespace, params: LabellingParams) -> BatchResult:
    """Runs the batch with a progress bar on stderr (none with --quiet)."""
    from tqdm import tqdm

    from catmanip.labelling.batch import label_folder

    bars: list[tqdm] = []  # made at the first progress call, once every check has passed

    def progress(done: int, total: int) -> None:
        if not bars:
            bars.append(tqdm(total=total, unit="demo", desc="label", disable=args.quiet))
        bars[0].update(done - bars[0].n)

    try:
        return label_folder(
            args.demos,
            args.out,
            workers=args.workers,
            params=params,
            overwrite=args.overwrite,
            task=args.task,
            progress=progress,
        )
    finally:
        for bar in bars:
            bar.close()
