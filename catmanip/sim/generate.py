# SPDX-License-Identifier: BSD-3-Clause
"""Batch generation of demonstrations (train split) and test scenes (test split) into a dataset folder.

Item ``i`` of a batch is generated from the seed sequence ``(seed, i)`` alone, so the same seed gives the
same files whatever the number of workers. A failing item is reported and skipped; finished items are
never touched again by a failure. ``DIR/index.json`` lists every item with its status.
"""

from __future__ import annotations

import json
import multiprocessing
import numbers
import shutil
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path

from catmanip.exceptions import CatmanipError, InputError
from catmanip.sim.types import SPLITS
from catmanip.tasks import TASKS


@dataclass(frozen=True)
class ItemResult:
    """What became of one item of a batch."""

    index: int
    name: str
    ok: bool
    message: str = ""
    success: bool | None = None


def item_name(split: str, index: int) -> str:
    """Folder name of item ``index``: ``demo_0000`` (train) or ``scene_0000`` (test)."""
    return f"{'demo' if split == 'train' else 'scene'}_{index:04d}"


def check_request(
    task: str,
    split: str,
    count: int,
    workers: int,
    out: str | Path,
    overwrite: bool,
    *,
    seed: int = 0,
    num_distractors: int | None = None,
    objects_json: str | Path | None = None,
) -> None:
    """Raises InputError for a request :func:`generate_dataset` would refuse (before any work starts)."""
    _check(task, split, count, workers)
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0:
        raise InputError(f"--seed: expected an integer >= 0, got {seed!r}")
    if num_distractors is not None and not 0 <= num_distractors <= 8:
        raise InputError(f"--distractors: expected 0..8, got {num_distractors}")
    if objects_json is not None and not Path(objects_json).is_file():
        raise InputError(f"--objects: '{objects_json}' does not exist")
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out: '{out}' is a file; expected a dataset folder")
    if out.exists() and any(out.iterdir()) and not overwrite:
        raise InputError(
            f"'{out}' already holds data; pass --overwrite to replace it, or choose another --out"
        )


def _check(task: str, split: str, count: int, workers: int) -> None:
    if task not in TASKS:
        raise InputError(f"--task: expected one of {list(TASKS)}, got {task!r}")
    if split not in SPLITS:
        raise InputError(f"--split: expected one of {list(SPLITS)}, got {split!r}")
    if count < 1 or count > 100_000:
        raise InputError(f"--count: expected 1..100000, got {count}")
    if workers < 1 or workers > 64:
        raise InputError(f"--workers: expected 1..64, got {workers}")


def _run_item(
    task: str,
    split: str,
    seed: int,
    index: int,
    out: str,
    noise: bool,
    objects_json: str | None,
    num_distractors: int | None = None,
) -> ItemResult:
    # Runs in a worker process: the simulator (and MuJoCo's GL backend) is imported here, not in the parent.
    from catmanip.sim import demos

    name = item_name(split, index)
    try:
        success = demos.write_item(
            task,
            split,
            seed,
            index,
            Path(out) / name,
            noise=noise,
            objects_json=objects_json,
            num_distractors=num_distractors,
        )
    except CatmanipError as err:
        return ItemResult(index, name, False, str(err))
    return ItemResult(index, name, True, success=success)


def generate_dataset(
    task: str,
    split: str,
    count: int,
    seed: int,
    out: str | Path,
    *,
    workers: int = 1,
    noise: bool = True,
    objects_json: str | Path | None = None,
    overwrite: bool = False,
    progress: Callable[[int, int], None] | None = None,
    num_distractors: int | None = None,
) -> list[ItemResult]:
    """Generates ``count`` demonstrations (train) or test scenes (test) of ``task`` into ``out``.

    Args:
        task: One of :data:`catmanip.tasks.TASKS`.
        split: ``"train"`` (demonstrations with training objects) or ``"test"`` (static scenes of test
            objects with their ideal keyposes in truth.json).
        count: Number of items.
        seed: Base seed (an integer >= 0); item i uses ``(seed, i)``.
        out: Dataset folder. It must not hold data unless ``overwrite``.
        workers: Worker processes.
        noise: Apply the depth noise model.
        objects_json: Optional OBJECTS.json of user meshes added to this split's object set.
        overwrite: Replace an existing dataset folder.
        progress: Called with (done, count) after each item.
        num_distractors: Distractors per scene (0..8); default 1 to 5 at random.

    Returns:
        One :class:`ItemResult` per item, in index order.
    """
    check_request(
        task,
        split,
        count,
        workers,
        out,
        overwrite,
        seed=seed,
        num_distractors=num_distractors,
        objects_json=objects_json,
    )
    out = Path(out)
    if out.exists() and any(out.iterdir()):
        shutil.rmtree(out)  # check_request allowed it: overwrite
    out.mkdir(parents=True, exist_ok=True)
    user = str(objects_json) if objects_json else None
    args = [(task, split, int(seed), i, str(out), bool(noise), user, num_distractors) for i in range(count)]
    results: dict[int, ItemResult] = {}
    if workers == 1:
        for a in args:
            results[a[3]] = _run_item(*a)
            if progress:
                progress(len(results), count)
    else:
        # spawn: a fresh interpreter per worker, so that each picks its own GL context.
        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
            futures = [pool.submit(_run_item, *a) for a in args]
            for fut in as_completed(futures):
                r = fut.result()
                results[r.index] = r
                if progress:
                    progress(len(results), count)
    ordered = [results[i] for i in range(count)]
    index = {
        "task": task,
        "split": split,
        "count": count,
        "seed": seed,
        "noise": noise,
        "items": [{"name": r.name, "ok": r.ok, "message": r.message, "success": r.success} for r in ordered],
    }
    (out / "index.json").write_text(json.dumps(index, indent=1) + "\n")
    return ordered


def summarize(results: Sequence[ItemResult]) -> str:
    """One line: how many items were written, failed, and met the task criterion."""
    ok = [r for r in results if r.ok]
    met = sum(1 for r in ok if r.success)
    return f"{len(ok)}/{len(results)} written, {len(results) - len(ok)} failed, {met}/{len(ok)} meet the task criterion"
