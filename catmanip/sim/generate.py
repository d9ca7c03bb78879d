# SPDX-License-Identifier: BSD-3-Clause
"""Batch generation of demonstrations (train split) and test scenes (test split) into a dataset folder.

Item ``i`` of a batch is generated from the seed sequence ``(seed, i)`` alone, so the same seed gives the
same files whatever the number of workers. A failing item is reported and skipped; finished items are
never touched again by a failure. ``DIR/index.json`` lists every item with its status.

The folder is written the way :mod:`catmanip.io.outputs` writes every output:

- Every option and the OBJECTS.json (with its meshes) are checked before the folder is touched.
- The folder is locked while a run writes it: a second run into it is refused, naming the first one's pid.
- ``index.json`` is rewritten atomically after every item. While a run goes on, and after one that stopped
  (Ctrl-C, a crash), it says ``"complete": false``, lists the complete items with a digest of their files
  and the missing ones (``"missing": true``), and holds the rest of the request; only complete items are
  left in the folder (an interrupted item's ``.partial`` folder is removed). Running the same request again
  resumes: the complete items whose files still match their digests are kept, the others are generated,
  and the folder ends byte for byte as an uninterrupted run leaves it. A finished run's index.json is the
  plain list of items (task, split, count, seed, noise, items).
- ``overwrite`` replaces only a dataset folder catmanip wrote (its index.json is the mark), never the current
  folder, one of its parents or the home folder, and removes only the entries a dataset has (item folders,
  their ``.partial`` folders, index.json); a folder of other files is never replaced.
"""

from __future__ import annotations

import hashlib
import json
import numbers
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from catmanip._pool import results_as_finished
from catmanip.exceptions import CatmanipError, InputError, OutputError
from catmanip.io.outputs import OutputFolder, folder_digest, remove_entries, write_text_atomic
from catmanip.io.recording import PARTIAL_SUFFIX
from catmanip.sim.types import SPLITS
from catmanip.tasks import TASKS

INDEX_NAME = "index.json"
_ITEM = re.compile(r"^(demo|scene)_\d{4,}$")
_MISSING = "missing: not generated yet (the run stopped); run the same request again to generate it"


@dataclass(frozen=True)
class ItemResult:
    """What became of one item of a batch.

    Attributes:
        index: The item's index in the batch.
        name: Its folder name (see :func:`item_name`).
        ok: It was written.
        message: Why it was skipped (empty when written).
        success: For demonstrations, whether it met the task criterion; None for test scenes.
        kept: It was complete from an earlier, interrupted run of the same request (its files verified) and
            was not generated again.
    """

    index: int
    name: str
    ok: bool
    message: str = ""
    success: bool | None = None
    kept: bool = False


def item_name(split: str, index: int) -> str:
    """Folder name of item ``index``: ``demo_0000`` (train) or ``scene_0000`` (test)."""
    return f"{'demo' if split == 'train' else 'scene'}_{index:04d}"


@dataclass(frozen=True)
class _Request:
    """A checked request: what decides the files of a dataset."""

    task: str
    split: str
    count: int
    seed: int
    noise: bool
    objects: str | None  # resolved path of OBJECTS.json
    objects_sha256: str | None
    distractors: int | None
    same_category: int | None

    def head(self) -> dict[str, Any]:
        return {
            "task": self.task,
            "split": self.split,
            "count": self.count,
            "seed": self.seed,
            "noise": self.noise,
        }

    def rest(self) -> dict[str, Any]:
        return {
            "objects": self.objects,
            "objects_sha256": self.objects_sha256,
            "distractors": self.distractors,
            "same_category": self.same_category,
        }

    def describe(self) -> str:
        return f"task {self.task}, split {self.split}, count {self.count}, seed {self.seed}"


def _check(task: str, split: str, count: int, workers: int) -> None:
    if task not in TASKS:
        raise InputError(f"--task: expected one of {list(TASKS)}, got {task!r}")
    if split not in SPLITS:
        raise InputError(f"--split: expected one of {list(SPLITS)}, got {split!r}")
    if count < 1 or count > 100_000:
        raise InputError(f"--count: expected 1..100000, got {count}")
    if workers < 1 or workers > 64:
        raise InputError(f"--workers: expected 1..64, got {workers}")


def _request(
    task: str,
    split: str,
    count: int,
    workers: int,
    seed: int,
    noise: bool,
    num_distractors: int | None,
    objects_json: str | Path | None,
    same_category: int | None = None,
) -> _Request:
    """Checks every option and loads OBJECTS.json (meshes included): nothing is written before this passed."""
    _check(task, split, count, workers)
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0:
        raise InputError(f"--seed: expected an integer >= 0, got {seed!r}")
    if num_distractors is not None and not 0 <= num_distractors <= 8:
        raise InputError(f"--distractors: expected 0..8, got {num_distractors}")
    if same_category is not None:
        from catmanip.sim.demos import check_same_category

        same_category = check_same_category(same_category, "--same-category")
    objects = digest = None
    if objects_json is not None:
        if not Path(objects_json).is_file():
            raise InputError(f"--objects: '{objects_json}' does not exist")
        from catmanip.sim.meshio import load_objects_json

        load_objects_json(objects_json)  # raises DataFileError for a malformed file or mesh
        objects = str(Path(objects_json).resolve())
        digest = hashlib.sha256(Path(objects_json).read_bytes()).hexdigest()
    return _Request(
        task, split, int(count), int(seed), bool(noise), objects, digest, num_distractors, same_category
    )


def _read_index(folder: Path) -> dict[str, Any] | None:
    """The folder's index.json if it is one that catmanip wrote (recognisable), else None."""
    try:
        data = json.loads((folder / INDEX_NAME).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return None
    if not isinstance(data, dict) or not {"task", "split", "count", "seed", "noise", "items"} <= set(data):
        return None
    items = data["items"]
    if data["task"] not in TASKS or data["split"] not in SPLITS or not isinstance(items, list):
        return None
    if not all(
        isinstance(i, dict) and isinstance(i.get("name"), str) and _ITEM.match(i["name"]) for i in items
    ):
        return None
    return data


def _is_dataset(folder: Path) -> bool:
    return _read_index(folder) is not None


def _dataset_folder(out: str | Path, request: _Request | None) -> OutputFolder:
    command = f"generating {request.task}/{request.split}, seed {request.seed}" if request else ""
    return OutputFolder(
        out,
        "--out",
        kind="dataset",
        command=command,
        marker=False,
        recognise=_is_dataset,
        marked_by=f"{INDEX_NAME} of a catmanip dataset",
    )


def _decide(folder: OutputFolder, request: _Request | None, overwrite: bool) -> str:
    """``"new"``, ``"resume"`` or ``"replace"`` for a dataset folder that :meth:`OutputFolder.open` inspected
    (``request`` None: a check before the noise option is known; resuming is then allowed)."""
    folder.check_not_foreign()
    if folder.state.state != "ours":
        return "new"
    if overwrite:
        folder.check_replace()
        return "replace"
    index = _read_index(folder.path)
    if index is None:  # gone or changed since the folder was inspected
        raise OutputError(f"--out: '{folder.path}' changed while it was checked; try again")
    if index.get("complete", True) is not False:
        raise OutputError(
            f"--out: '{folder.path}' already holds data (a complete dataset of {index['count']} items); pass "
            "--overwrite to replace it, or choose another --out"
        )
    if request is None:
        return "resume"
    if {k: index.get(k) for k in request.head()} != request.head() or index.get("request") != request.rest():
        theirs = f"task {index['task']}, split {index['split']}, count {index['count']}, seed {index['seed']}"
        raise OutputError(
            f"--out: '{folder.path}' holds an unfinished dataset of another request ({theirs}; this one: "
            f"{request.describe()}); run that request again to finish it, pass --overwrite to replace it, or "
            "choose another --out"
        )
    return "resume"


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
    noise: bool | None = None,
    same_category: int | None = None,
) -> None:
    """Raises for a request :func:`generate_dataset` would refuse, before any work starts and without writing.

    Checks every option, loads OBJECTS.json and its meshes, and looks at ``out``: a file, a folder that takes
    no files, a folder that catmanip did not write, a complete dataset without ``overwrite``, a protected
    folder with ``overwrite``, and (when ``noise`` is given) an unfinished dataset of another request.

    Raises:
        InputError: A bad option, a missing or malformed OBJECTS.json (DataFileError), or an ``out`` that may
            not be written (OutputError).
    """
    request = _request(
        task, split, count, workers, seed, noise is not False, num_distractors, objects_json, same_category
    )
    folder = _dataset_folder(out, request).peek()
    _decide(folder, request if noise is not None else None, overwrite)


def _run_item(
    task: str,
    split: str,
    seed: int,
    index: int,
    out: str,
    noise: bool,
    objects_json: str | None,
    num_distractors: int | None = None,
    same_category: int | None = None,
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
            same_category=same_category,
        )
    except CatmanipError as err:
        return ItemResult(index, name, False, str(err))
    return ItemResult(index, name, True, success=success)


def _index(request: _Request, results: dict[int, ItemResult], digests: dict[int, str]) -> dict[str, Any]:
    """index.json: the plain list of items once every item is done, else the record of an unfinished run."""
    names = [item_name(request.split, i) for i in range(request.count)]
    data = request.head()
    if len(results) == request.count:
        data["items"] = [
            {"name": r.name, "ok": r.ok, "message": r.message, "success": r.success}
            for r in (results[i] for i in range(request.count))
        ]
        return data
    data["complete"] = False
    data["missing"] = request.count - len(results)
    data["resume"] = (
        "an unfinished run: the same request again keeps the complete items and generates the rest"
    )
    data["request"] = request.rest()
    items: list[dict[str, Any]] = []
    for i, name in enumerate(names):
        r = results.get(i)
        if r is None:
            items.append({"name": name, "ok": False, "message": _MISSING, "success": None, "missing": True})
            continue
        entry: dict[str, Any] = {"name": r.name, "ok": r.ok, "message": r.message, "success": r.success}
        if r.ok and i in digests:
            entry["sha256"] = digests[i]
        items.append(entry)
    data["items"] = items
    return data


def _write_index(
    out: Path, request: _Request, results: dict[int, ItemResult], digests: dict[int, str]
) -> None:
    write_text_atomic(out / INDEX_NAME, json.dumps(_index(request, results, digests), indent=1) + "\n")


def _kept(out: Path, request: _Request) -> tuple[dict[int, ItemResult], dict[int, str]]:
    """The complete items of an unfinished run whose files still match their digests."""
    index = _read_index(out) or {}
    results: dict[int, ItemResult] = {}
    digests: dict[int, str] = {}
    for i, entry in enumerate(index.get("items", [])[: request.count]):
        name = item_name(request.split, i)
        digest = entry.get("sha256")
        if entry.get("name") != name or entry.get("ok") is not True or not isinstance(digest, str):
            continue
        if (out / name).is_dir() and folder_digest(out / name) == digest:
            success = entry.get("success")
            results[i] = ItemResult(
                i, name, True, success=success if isinstance(success, bool) else None, kept=True
            )
            digests[i] = digest
    return results, digests


def _dataset_entries(out: Path) -> list[str]:
    """The entries of ``out`` that a dataset has (and ``overwrite`` removes)."""
    names = []
    for p in out.iterdir():
        base = p.name[: -len(PARTIAL_SUFFIX)] if p.name.endswith(PARTIAL_SUFFIX) else p.name
        if p.name == INDEX_NAME or (p.is_dir() and _ITEM.match(base)):
            names.append(p.name)
    return sorted(names)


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
    same_category: int | None = None,
) -> list[ItemResult]:
    """Generates ``count`` demonstrations (train) or test scenes (test) of ``task`` into ``out``.

    See the module's description for how the folder is written: locked, the index rewritten after every
    item, an unfinished run resumed by the same request.

    Args:
        task: One of :data:`catmanip.tasks.TASKS`.
        split: ``"train"`` (demonstrations with training objects) or ``"test"`` (static scenes of test
            objects with their ideal keyposes in truth.json).
        count: Number of items.
        seed: Base seed (an integer >= 0); item i uses ``(seed, i)``.
        out: Dataset folder. It must be new or empty, hold an unfinished run of the same request (which is
            resumed), or, with ``overwrite``, be a dataset folder catmanip wrote.
        workers: Worker processes.
        noise: Apply the depth noise model.
        objects_json: Optional OBJECTS.json of user meshes added to this split's object set.
        overwrite: Replace an existing dataset folder (only after every input was checked).
        progress: Called with (done, count) after each item (and once at the start of a resumed run).
        num_distractors: Distractors per scene (0..8); default 1 to 5 at random (fewer with same-category
            objects, see :func:`catmanip.sim.demos.sample_scene`).
        same_category: Extra objects of the task's own categories per scene (0..4: boxes for stacking, bottles
            or cups for pouring, brushes or boxes for painting, of other sizes and colours; the tool and target
            follow the task's rule among all of them); default 0 to 2 at random.

    Returns:
        One :class:`ItemResult` per item, in index order.

    Raises:
        InputError: A bad option or OBJECTS.json, nothing written.
        OutputError: ``out`` may not be written (a file, a folder catmanip did not write, a complete dataset
            without ``overwrite``, an unfinished one of another request, another run writing it).
        KeyboardInterrupt: After Ctrl-C, once the pool is stopped, the unfinished items removed and the index
            written.
    """
    request = _request(task, split, count, workers, seed, noise, num_distractors, objects_json, same_category)
    if workers == 1:  # the simulator is loaded before the folder is touched (Ctrl-C while it loads: no trace)
        from catmanip.sim import demos  # noqa: F401
        from catmanip.sim.gl import import_mujoco

        import_mujoco()
    with _dataset_folder(out, request) as folder:
        mode = _decide(folder, request, overwrite)
        out = folder.path
        if mode == "replace":
            remove_entries(out, _dataset_entries(out))
        results, digests = _kept(out, request) if mode == "resume" else ({}, {})
        todo = [i for i in range(request.count) if i not in results]
        unfinished = [n for i in todo for n in (item_name(split, i), item_name(split, i) + PARTIAL_SUFFIX)]
        remove_entries(out, unfinished)  # leftovers of a run that stopped (ours: the folder is locked)
        _write_index(out, request, results, digests)
        folder.commit()  # the folder stays from now on
        if progress and results:
            progress(len(results), request.count)
        jobs = [
            (
                task,
                split,
                request.seed,
                i,
                str(out),
                request.noise,
                request.objects,
                request.distractors,
                request.same_category,
            )
            for i in todo
        ]
        try:
            with results_as_finished(_run_item, jobs, workers) as finished:
                for r in finished:
                    if r.ok:
                        digests[r.index] = folder_digest(out / r.name)
                    results[r.index] = r
                    _write_index(out, request, results, digests)
                    if progress:
                        progress(len(results), request.count)
        except BaseException:
            missing = [i for i in todo if i not in results]
            remove_entries(
                out, [n for i in missing for n in (item_name(split, i), item_name(split, i) + PARTIAL_SUFFIX)]
            )
            _write_index(out, request, results, digests)
            raise
    return [results[i] for i in range(request.count)]


def dataset_progress(out: str | Path) -> tuple[int, int] | None:
    """(items done, items asked for) of the dataset in ``out`` by its index.json; None if it has none."""
    index = _read_index(Path(out))
    if index is None:
        return None
    done = sum(1 for i in index["items"] if not i.get("missing"))
    return done, int(index["count"])


def summarize(results: Sequence[ItemResult]) -> str:
    """One line: how many items were written, failed, and (demonstrations) met the task criterion; test
    scenes are judged only when a policy executes them."""
    ok = [r for r in results if r.ok]
    head = f"{len(ok)}/{len(results)} written, {len(results) - len(ok)} failed"
    judged = [r for r in ok if r.success is not None]
    if ok and not judged:
        return (
            f"{head}; test scenes hold their ideal keyposes in truth.json, judged when a policy executes them"
        )
    met = sum(1 for r in judged if r.success)
    return f"{head}, {met}/{len(judged)} meet the task criterion"
