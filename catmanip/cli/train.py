# SPDX-License-Identifier: BSD-3-Clause
"""``catmanip train``: both steps' policies of one task trained on a labelled dataset (``catmanip label``),
written as a checkpoint."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

from catmanip.exceptions import InputError

#: The methods of :data:`catmanip.learn.train.METHODS` (spelt out so that ``--help`` does not import torch;
#: a test keeps the two equal).
METHOD_CHOICES = ("proposed", "image_only", "avgpool", "maxpool", "attention")


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Registers the subcommand and its options."""
    p = sub.add_parser("train", help="train a task's policies on a labelled dataset into a checkpoint")
    p.add_argument(
        "--data", required=True, metavar="DATASET_DIR", help="labelled dataset (catmanip label --out)"
    )
    p.add_argument("--out", required=True, metavar="MODEL.pt", help="checkpoint to write")
    p.add_argument("--method", choices=METHOD_CHOICES, default="proposed", help="method (proposed)")
    p.add_argument("--demos", type=int, default=None, help="train on this many demos, drawn by --seed (all)")
    p.add_argument("--epochs", type=int, default=None, help="most epochs (100)")
    p.add_argument(
        "--seed", type=int, default=0, help="seed of the weights, the demos drawn and the order (0)"
    )
    p.add_argument("--lr", type=float, default=None, help="Adam's learning rate (1e-4)")
    p.add_argument("--batch", type=int, default=None, help="scenes per batch (10)")
    p.add_argument("--points", type=int, default=None, help="points per object the DGCNN reads (128)")
    p.add_argument("--k", type=int, default=None, help="neighbours of the DGCNN's graphs (12)")
    p.add_argument(
        "--widths", default=None, help="the DGCNN's EdgeConv widths, comma-separated (32,32,64,128)"
    )
    p.add_argument("--patience", type=int, default=None, help="epochs without a better validation score (15)")
    p.add_argument("--threads", type=int, default=0, help="torch threads (0: torch's default)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def configs(args: argparse.Namespace) -> tuple[Any, Any]:
    """The network and training configs of the options (checked before any work)."""
    from dataclasses import replace

    from catmanip.learn.networks import NetworkConfig
    from catmanip.learn.train import TrainConfig

    net = NetworkConfig()
    changes: dict[str, Any] = {k: v for k, v in (("points", args.points), ("k", args.k)) if v is not None}
    for option, value in changes.items():
        if value < 1:
            raise InputError(f"--{option}: expected a positive integer, got {value}")
    if "points" in changes and "k" not in changes and changes["points"] <= net.k:
        raise InputError(f"--points: expected more than k = {net.k} points, got {changes['points']}")
    if getattr(args, "widths", None) is not None:
        try:
            widths = tuple(int(v) for v in args.widths.split(","))
        except ValueError:
            widths = ()
        if not widths or min(widths) < 1:
            raise InputError(
                f"--widths: expected positive integers separated by commas (64,64,128,256), got {args.widths!r}"
            )
        changes["widths"] = widths
    if changes:
        net = replace(net, **changes)
    if net.k >= net.points:
        raise InputError(f"--k: expected fewer neighbours than --points ({net.points}), got {net.k}")
    cfg = TrainConfig()
    given = {
        "epochs": args.epochs,
        "lr": args.lr,
        "batch_scenes": args.batch,
        "patience": args.patience,
    }
    try:
        cfg = replace(
            cfg, seed=args.seed, threads=args.threads, **{k: v for k, v in given.items() if v is not None}
        )
    except InputError as err:
        raise InputError(f"training options: {err}") from None
    if not 0 <= args.seed < 2**31:
        raise InputError(f"--seed: expected an integer in 0..{2**31 - 1}, got {args.seed}")
    if not 0 <= args.threads <= 256:
        raise InputError(f"--threads: expected 0..256, got {args.threads}")
    return net, cfg


def dataset_steps(data: str) -> tuple[list[Any], dict[str, Any]]:
    """The labelled steps of a dataset folder and its labelling settings.

    Raises:
        DataFileError: not a dataset (see :func:`catmanip.labelling.read_dataset`), or one with no demo.
    """
    from catmanip.exceptions import DataFileError
    from catmanip.labelling import read_dataset
    from catmanip.labelling.dataset import INDEX_NAME, is_dataset

    folder = Path(data)
    if not folder.is_dir():
        raise DataFileError(f"--data: '{folder}' is not a folder; label demos into one with catmanip label")
    if not is_dataset(folder):
        raise DataFileError(
            f"--data: '{folder}' is not a labelled dataset (no catmanip {INDEX_NAME}); make one with catmanip label"
        )
    steps = read_dataset(folder)
    if not steps:
        raise DataFileError(
            f"--data: '{folder}' holds no labelled demo; label demos into it with catmanip label"
        )
    import json

    index = json.loads((folder / INDEX_NAME).read_text())
    return steps, dict(index.get("params", {}))


def run(args: argparse.Namespace) -> int:
    """Trains the method on the dataset and writes the checkpoint (atomically, once training has finished).

    Returns:
        0; errors raise a ``CatmanipError`` (exit 2 for a bad option or dataset).
    """
    from tqdm import tqdm

    from catmanip.io.outputs import OutputSet
    from catmanip.labelling.dataset import SCHEMA_VERSION
    from catmanip.learn.train import save_checkpoint, select_demos, train

    net, cfg = configs(args)
    with OutputSet() as outputs:
        tmp = outputs.file(args.out, "--out")
        steps, labelling = dataset_steps(args.data)
        steps = select_demos(steps, args.demos, args.seed)
        tasks = {s.task for s in steps}
        if len(tasks) != 1 or None in tasks:
            raise InputError(
                f"--data: expected the demos of one known task, got {sorted(map(str, tasks))}; label each task "
                "into its own dataset (catmanip label --task)"
            )
        task = str(next(iter(tasks)))
        demos = sorted({s.demo for s in steps})
        bar = tqdm(total=2 * cfg.epochs, unit="epoch", desc=f"train {args.method}", disable=args.quiet)

        def progress(step: str, epoch: int, epochs: int, losses: dict[str, float]) -> None:
            offset = 0 if step == "step 1" else epochs
            bar.update(offset + epoch - bar.n)
            bar.set_postfix_str(f"{step} train {losses['train']:.4f} val {losses['val']:.4f}")

        t0 = time.perf_counter()
        try:
            result = train(steps, net, cfg, method=args.method, progress=progress)
        finally:
            bar.close()
        seconds = time.perf_counter() - t0
        save_checkpoint(
            tmp, result, method=args.method, task=task, network=net, config=cfg,
            schema_version=SCHEMA_VERSION, labelling=labelling, demos=demos,
        )  # fmt: skip
        outputs.commit()
    for step in (1, 2):
        h = result.history[step]
        print(
            f"step {step}: {h['train_scenes']} training and {h['val_scenes']} validation scenes, best epoch "
            f"{h['best_epoch']} of {len(h['train'])}, validation loss {h['best_val']:.4f}, score {h['best_score']:.4f}"
        )
    print(f"{args.method} on {task}: {len(demos)} demos, trained in {seconds:.1f} s; wrote {args.out}")
    sys.stdout.flush()
    return 0
