# SPDX-License-Identifier: BSD-3-Clause
"""Labelling a folder of demonstrations into a dataset folder: :func:`label_folder` (``catmanip label``).

**Which demos.** ``DEMOS_DIR`` is one of:

- a dataset folder written by ``catmanip generate --split train`` (its index.json gives the task; the items
  it lists as written are the demos);
- a single demonstration folder (any kind :func:`~catmanip.labelling.open_demo` accepts);
- a folder of such demonstration folders, or of ``catmanip generate`` datasets (several tasks side by
  side), without an index.json of its own. Subfolders that are neither are listed as ignored.

A demo's name in the dataset is its folder's path below ``DEMOS_DIR`` (``demo_0000``, or ``pour/demo_0000``
for a folder of datasets); a single demo folder is named by its folder name. The task comes from the
generate index.json, else from ``task`` (else it is unknown, null in the records).

**The dataset folder** (layout: :mod:`catmanip.labelling.dataset`) is written the way
:mod:`catmanip.io.outputs` writes every output:

- Every argument and ``DEMOS_DIR`` are checked, and ``out`` is looked at, before the folder is touched.
  ``out`` must be new or empty, or a labelled dataset (its index.json is the mark); a folder of other files
  or a ``catmanip generate`` dataset is refused, even with ``overwrite``.
- The folder is locked while a run writes it (a second run is refused, naming the first one's pid).
- Each demo is labelled in a worker (``workers`` processes; they ignore Ctrl-C, which stops the pool) that
  writes the demo's npz atomically; the index.json is rewritten after each demo with its entry, so it always
  says what is there: ``complete`` is false until the run ends, demos not done yet are ``pending``.
- A demo that cannot be labelled (any :class:`~catmanip.exceptions.CatmanipError`: a
  :class:`~catmanip.exceptions.LabellingError` naming the demo, the frame and the reason) is recorded as
  ``skipped`` with its reason; the others are kept.
- **Running again** (the same or other demos, the same folder, without ``overwrite``) keeps every demo
  already labelled with the same settings (:func:`~catmanip.labelling.dataset.settings_id`) from the same
  folder and task whose npz still matches its digest, and labels the rest: an interrupted run resumes, and
  a run with other settings labels everything again. Demos of the index that this run does not name are
  kept when their settings are the same (and when skipped), and removed (entry and npz) when they differ or
  were still pending, so that a dataset holds one setting. ``overwrite`` removes what the dataset holds (index.json, label_quality.json, the npz
  files it lists; nothing else) and labels every demo again; never the current folder or its parents.

**The quality report.** Where a demo is a simulated recording with truth.json, its worker labels it with
``keep_pixels=True`` and compares the labels with the truth
(:func:`catmanip.labelling.quality.evaluate_demo`); the small result (never the pixels) goes into the
demo's index entry, so that :func:`quality_report` covers every demo of the dataset, a resumed run's
included. ``DATASET_DIR/label_quality.json`` (written atomically, when at least one demo was compared)::

    {"tasks": {TASK: {"demos": n, "steps": n, "pair_accuracy": x,
                      "keypose_error_mm": {"median": m, "p95": m}, "keypose_error_deg": {"median": d, "p95": d},
                      "id_switches": n}},
     "skipped": [{"demo": ..., "reason": ...}], "unevaluated": [{"demo": ..., "reason": ...}]}

``pair_accuracy`` is the fraction of steps whose (tool, target) pair is the truth's; the keypose errors
(translation in millimetres, rotation in degrees; median and 95th percentile, linear interpolation) are
over the steps whose pair is right (a wrong pair has no keypose to compare); ``id_switches`` is the sum of
the demos' identity switches; TASK is ``"unknown"`` for demos without a task. ``skipped`` lists the demos
that could not be labelled; ``unevaluated`` those labelled whose comparison failed.
"""

from __future__ import annotations

import contextlib
import json
import math
import numbers
import re
from collections import Counter
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from catmanip._pool import results_as_finished
from catmanip.exceptions import CatmanipError, DataFileError, InputError, OutputError
from catmanip.io.outputs import remove_entries, write_text_atomic
from catmanip.labelling import dataset as ds
from catmanip.labelling.sources import _natural_key, demo_kind, open_demo
from catmanip.labelling.types import LabellingParams
from catmanip.tasks import TASKS

__all__ = [
    "BatchResult",
    "DemoResult",
    "FoundDemo",
    "dataset_progress",
    "find_demos",
    "label_folder",
    "quality_report",
    "quality_table",
    "reason_kind",
    "summary_table",
]

#: The task of demos without one, in the quality report.
UNKNOWN_TASK = "unknown"
MAX_WORKERS = 64


@dataclass(frozen=True)
class FoundDemo:
    """A demonstration found in ``DEMOS_DIR``.

    Attributes:
        name: Its name in the dataset (its path below ``DEMOS_DIR``).
        path: Its folder.
        task: Its task, or None.
    """

    name: str
    path: Path
    task: str | None


@dataclass(frozen=True)
class DemoResult:
    """What became of one demo of a run.

    Attributes:
        name: Its name in the dataset.
        status: ``"labelled"`` (this run), ``"kept"`` (labelled by an earlier run with the same settings,
            its npz verified) or ``"skipped"``.
        task: Its task, or None.
        steps: Labelled steps (2, or 0 when skipped).
        frames: Frames of the demo (0 when skipped before it was read).
        reason: Why it was skipped (empty otherwise).
        quality: Its comparison with truth.json (see the module docstring), or None.
        quality_error: Why a demo with truth was not compared (empty otherwise).
    """

    name: str
    status: str
    task: str | None
    steps: int = 0
    frames: int = 0
    reason: str = ""
    quality: Mapping[str, Any] | None = None
    quality_error: str = ""


@dataclass(frozen=True)
class BatchResult:
    """What :func:`label_folder` did.

    Attributes:
        out: The dataset folder.
        demos: This run's demos, in name order.
        ignored: Subfolders of ``DEMOS_DIR`` that are no demonstration (and why), not labelled.
        removed: Demos of the dataset labelled with other settings, removed.
        quality: The quality report written as label_quality.json (covering every demo of the dataset), or
            None when no demo was compared with a truth.
    """

    out: Path
    demos: tuple[DemoResult, ...]
    ignored: tuple[str, ...] = ()
    removed: tuple[str, ...] = ()
    quality: Mapping[str, Any] | None = None

    @property
    def labelled(self) -> int:
        """Demos whose records are in the dataset (labelled by this run or kept)."""
        return sum(d.status in ("labelled", "kept") for d in self.demos)

    @property
    def skipped(self) -> tuple[DemoResult, ...]:
        return tuple(d for d in self.demos if d.status == "skipped")


# -- finding the demos ----------------------------------------------------------------------------------------


def _generated(folder: Path) -> dict[str, Any] | None:
    """``catmanip generate``'s index.json of ``folder``, or None."""
    try:
        data = json.loads((folder / ds.INDEX_NAME).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return None
    if not isinstance(data, dict) or not {"task", "split", "items"} <= set(data):
        return None
    return data


def _from_generated(
    folder: Path, index: Mapping[str, Any], task: str | None, prefix: str, ignored: list[str]
) -> list[FoundDemo]:
    where = f"DEMOS_DIR: '{folder}'"
    own = index.get("task")
    if own not in TASKS or not isinstance(index.get("items"), list):
        raise DataFileError(f"{where}: its {ds.INDEX_NAME} is not a readable catmanip generate index")
    if index.get("split") != "train":
        raise DataFileError(
            f"{where} holds test scenes (split {index.get('split')!r}), single frames with no demonstration to "
            "label; label the demonstrations that catmanip generate --split train writes"
        )
    if task is not None and task != own:
        raise InputError(
            f"task: '{task}' was asked for, but '{folder}' holds demonstrations of '{own}' (its "
            f"{ds.INDEX_NAME}); leave the task out or label another folder"
        )
    demos = []
    for item in index["items"]:
        name = item.get("name") if isinstance(item, dict) else None
        if not isinstance(name, str) or "/" in name or name.startswith("."):
            raise DataFileError(f"{where}: its {ds.INDEX_NAME} lists an item without a plain name: {item!r}")
        if item.get("ok") is not True or not (folder / name).is_dir():
            ignored.append(f"{prefix}{name} (not written by catmanip generate)")
            continue
        demos.append(FoundDemo(prefix + name, folder / name, own))
    return demos


def find_demos(demos_dir: str | Path, task: str | None = None) -> tuple[list[FoundDemo], list[str]]:
    """The demonstrations of ``demos_dir`` (see the module docstring), in name order, and the subfolders
    ignored (each with why).

    Raises:
        DataFileError: ``demos_dir`` is missing, a file, a dataset of test scenes, or holds no demonstration
            (the message says what is accepted and what it holds).
        InputError: ``task`` is not a task, or not the task of a generate dataset in ``demos_dir``.
    """
    if task is not None and task not in TASKS:
        raise InputError(f"task: expected one of {list(TASKS)}, got {task!r}")
    root = Path(demos_dir)
    if not root.is_dir():
        what = "is a file, not a folder" if root.exists() else "does not exist"
        raise DataFileError(f"DEMOS_DIR: '{root}' {what}; expected a folder of demonstrations")
    ignored: list[str] = []
    index = _generated(root)
    if index is not None:
        written = _from_generated(root, index, task, "", ignored)
        if not written:
            raise DataFileError(
                f"DEMOS_DIR: '{root}' is a catmanip generate dataset without written demonstrations"
            )
        return written, ignored
    if demo_kind(root) is not None:
        return [FoundDemo(root.name or root.absolute().name, root, task)], ignored
    try:
        subs = sorted((p for p in root.iterdir() if p.is_dir()), key=lambda p: _natural_key(p.name))
    except OSError as err:
        raise DataFileError(f"DEMOS_DIR: '{root}' cannot be listed ({err.strerror or err})") from None
    demos: list[FoundDemo] = []
    for sub in subs:
        if sub.name.startswith("."):
            continue
        sub_index = _generated(sub)
        if sub_index is not None:
            demos += _from_generated(sub, sub_index, task, sub.name + "/", ignored)
        elif demo_kind(sub) is not None:
            demos.append(FoundDemo(sub.name, sub, task))
        else:
            ignored.append(f"{sub.name} (not a demonstration)")
    if not demos:
        try:
            open_demo(root)  # its message says what is accepted and what the folder holds
        except CatmanipError as err:
            raise DataFileError(f"DEMOS_DIR: no demonstrations to label: {err}") from None
        raise DataFileError(f"DEMOS_DIR: '{root}' holds no demonstrations")
    return demos, ignored


# -- checks -------------------------------------------------------------------------------------------------


def _check(workers: object, params: object, overwrite: object) -> LabellingParams:
    if (
        isinstance(workers, bool)
        or not isinstance(workers, numbers.Integral)
        or not 1 <= int(workers) <= MAX_WORKERS
    ):
        raise InputError(f"workers: expected an integer in 1..{MAX_WORKERS}, got {workers!r}")
    if params is None:
        params = LabellingParams()
    if not isinstance(params, LabellingParams):
        raise InputError(f"params: expected a LabellingParams, got {type(params).__name__}")
    if not isinstance(overwrite, bool):
        raise InputError(f"overwrite: expected True or False, got {overwrite!r}")
    return params


def _read_old(folder: ds.OutputFolder) -> dict[str, dict[str, Any]]:
    try:
        index = ds.read_index(folder.path)
    except DataFileError as err:
        raise OutputError(
            f"{folder.option}: '{folder.path}' holds a labelled dataset that cannot be resumed ({err}); "
            f"pass --overwrite to label it again, or choose another {folder.option}"
        ) from None
    return {e["demo"]: e for e in index["demos"]}


def _dataset_files(folder: Path) -> list[str]:
    """What a labelled dataset in ``folder`` holds (and ``overwrite`` removes): its index, its quality
    report, the npz files its index lists (every npz at the top and one level down if it cannot be read),
    and the temporaries of a writer that stopped."""
    names = [n for n in (ds.INDEX_NAME, ds.QUALITY_NAME) if (folder / n).is_file()]
    try:
        files = [e["file"] for e in ds.read_index(folder)["demos"]]
    except DataFileError:
        files = [p.relative_to(folder).as_posix() for p in [*folder.glob("*.npz"), *folder.glob("*/*.npz")]]
    return names + sorted(f for f in files if (folder / f).is_file())


def _remove_files(folder: Path, files: Iterable[str]) -> None:
    """Removes the dataset's ``files`` and the subfolders they leave empty."""
    files = list(files)
    remove_entries(folder, files)
    for sub in sorted({(folder / f).parent for f in files}, reverse=True):
        if sub != folder:
            with contextlib.suppress(OSError):
                sub.rmdir()


# -- the workers ------------------------------------------------------------------------------------------


def _jsonable(value: object) -> object:
    """``value`` with numpy scalars and arrays, tuples and non-string keys made JSON (NaN and inf: None)."""
    if isinstance(value, Mapping):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple | np.ndarray):
        return [_jsonable(v) for v in value]
    if isinstance(value, bool | np.bool_):
        return bool(value)
    if isinstance(value, numbers.Integral):
        return int(value)
    if isinstance(value, numbers.Real):
        x = float(value)
        return x if math.isfinite(x) else None
    if value is None or isinstance(value, str):
        return value
    return str(value)


def _label_one(name: str, path: str, task: str | None, params: LabellingParams, out: str) -> dict[str, Any]:
    """Labels one demo and writes its npz; returns its index entry (``skipped`` with the reason on a
    catmanip error). Runs in a worker process: the labeller is imported here."""
    from catmanip.labelling.labeller import label_demo

    source_path = str(Path(path).absolute())
    try:
        source = open_demo(path)
        with_truth = source.recording is not None and source.recording.has_truth
        labels = label_demo(source, task=task, params=params, keep_pixels=with_truth)
        entry = ds.write_demo_file(out, name, labels, params)
    except CatmanipError as err:
        return ds.demo_entry(name, task=task, status="skipped", reason=str(err), source=source_path)
    entry["source"] = source_path
    if with_truth:
        from catmanip.labelling.quality import evaluate_demo

        try:
            entry["quality"] = _jsonable(evaluate_demo(labels, source))
        except CatmanipError as err:
            entry["quality_error"] = str(err)
    return entry


# -- the run ----------------------------------------------------------------------------------------------


def _keep(entry: Mapping[str, Any] | None, demo: FoundDemo, folder: Path, settings: str) -> bool:
    """Whether an earlier run's entry for ``demo`` stands: labelled from the same folder with the same
    task and settings, its npz unchanged."""
    if entry is None or entry.get("status") != "labelled" or entry.get("settings") != settings:
        return False
    if entry.get("task") != demo.task or entry.get("source") != str(demo.path.absolute()):
        return False
    path = folder / entry["file"]
    return path.is_file() and ds._sha256(path) == entry.get("sha256")


def _result(entry: Mapping[str, Any], kept: bool) -> DemoResult:
    status = "kept" if kept and entry["status"] == "labelled" else entry["status"]
    return DemoResult(
        name=entry["demo"],
        status=status,
        task=entry.get("task"),
        steps=int(entry.get("steps") or 0),
        frames=int(entry.get("frames") or 0),
        reason=entry.get("reason") or "",
        quality=entry.get("quality"),
        quality_error=entry.get("quality_error") or "",
    )


def label_folder(
    demos_dir: str | Path,
    out: str | Path,
    *,
    workers: int = 1,
    params: LabellingParams | None = None,
    overwrite: bool = False,
    task: str | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> BatchResult:
    """Labels every demonstration of ``demos_dir`` into the dataset folder ``out``.

    See the module docstring for which demos, how the folder is written (checked first, locked, the index
    after every demo, skips recorded, a second run resuming) and the quality report.

    Args:
        demos_dir: A generate dataset (train split), a demo folder, or a folder of them.
        out: The dataset folder: new, empty, or a labelled dataset (resumed, or replaced with ``overwrite``).
        workers: Worker processes (1..64); 1 labels in this process.
        params: Labelling settings (default ``LabellingParams()``).
        overwrite: Remove what the dataset holds and label every demo again.
        task: The task of demos that have none from a generate index.json.
        progress: Called with (demos done, demos) after each demo (and once at the start with those kept).

    Returns:
        The :class:`BatchResult`.

    Raises:
        InputError: A bad argument, or a ``demos_dir`` with no demonstration (DataFileError).
        OutputError: ``out`` may not be written (a file, a folder of other files, a generate dataset, a
            dataset that cannot be resumed without ``overwrite``, another run writing it).
        KeyboardInterrupt: After Ctrl-C, once the pool is stopped, the temporaries removed and the index
            written (``complete`` false; the same call again resumes).
    """
    params = _check(workers, params, overwrite)
    demos_dir = Path(demos_dir)
    ds.check_not_foreign(ds.dataset_folder(out).peek())  # before DEMOS_DIR is read: nothing is made
    demos, ignored = find_demos(demos_dir, task)
    settings = ds.settings_id(params)
    with ds.dataset_folder(out, command=f"labelling {demos_dir}") as folder:
        ds.check_not_foreign(folder)
        path = folder.path
        old: dict[str, dict[str, Any]] = {}
        if folder.state.state == "ours":
            if overwrite:
                folder.check_replace()
                _remove_files(path, _dataset_files(path))
            else:
                old = _read_old(folder)
        names = {d.name for d in demos}
        entries: dict[str, dict[str, Any]] = {}
        removed: list[str] = []
        stale: list[str] = []  # files of pending demos that this run does not name (of a stopped relabelling)
        for name, e in old.items():  # demos of the dataset that this run does not name
            if name in names:
                continue
            if e["status"] == "pending":
                stale.append(e["file"])
            elif e["status"] == "skipped" or e["settings"] == settings:
                entries[name] = e
            else:
                removed.append(name)
        kept: set[str] = set()
        todo: list[FoundDemo] = []
        for d in demos:
            previous = old.get(d.name)
            if previous is not None and _keep(previous, d, path, settings):
                entries[d.name] = previous
                kept.add(d.name)
            else:
                entries[d.name] = ds.demo_entry(d.name, task=d.task, source=str(d.path.absolute()))
                todo.append(d)
        _remove_files(path, [old[n]["file"] for n in removed] + stale)
        if todo or removed:  # the report is written again at the end; until then it would be stale
            _remove_files(path, [ds.QUALITY_NAME])
        ds.remove_temporaries(path, list(entries))

        def write_index(complete: bool) -> None:
            ds.write_index(path, ds.new_index(params, list(entries.values()), complete=complete))

        write_index(False)
        folder.commit()  # the folder stays from now on
        if progress:
            progress(len(kept), len(demos))
        jobs = [(d.name, str(d.path), d.task, params, str(path)) for d in todo]
        done = len(kept)
        try:
            with results_as_finished(_label_one, jobs, workers) as finished:
                for entry in finished:
                    name = entry["demo"]
                    if entry["status"] != "labelled":  # an older npz of the demo is not its records any more
                        _remove_files(path, [entries[name]["file"]])
                    entries[name] = entry
                    write_index(False)
                    done += 1
                    if progress:
                        progress(done, len(demos))
        except BaseException:
            ds.remove_temporaries(path, list(entries))
            write_index(False)
            raise
        write_index(True)
        report = quality_report(entries.values())
        if report is not None:
            write_text_atomic(path / ds.QUALITY_NAME, json.dumps(report, indent=1, allow_nan=False) + "\n")
        elif (path / ds.QUALITY_NAME).is_file():
            (path / ds.QUALITY_NAME).unlink()  # no demo with truth any more: an old report would be stale
    results = tuple(_result(entries[d.name], d.name in kept) for d in sorted(demos, key=lambda d: d.name))
    return BatchResult(
        out=Path(out), demos=results, ignored=tuple(ignored), removed=tuple(sorted(removed)), quality=report
    )


def dataset_progress(out: str | Path) -> tuple[int, int] | None:
    """(demos done, demos) of the dataset in ``out`` by its index.json (done: labelled or skipped); None if
    it has no readable index."""
    try:
        index = ds.read_index(out)
    except DataFileError:
        return None
    demos = index["demos"]
    return sum(e["status"] != "pending" for e in demos), len(demos)


# -- reports ----------------------------------------------------------------------------------------------

_PREFIX = re.compile(r"^demo '[^']*'(, frame \d+( \('[^']*'\))?)?:?\s*")


def reason_kind(reason: str) -> str:
    """The headline of a skip reason, by which the summary counts them: without the demo and frame it
    names, cut at the first detail (``" ("``, ``": "``, ``"; "``), numbers as N and quoted names as '...'."""
    text = _PREFIX.sub("", reason.strip())
    for stop in (" (", ": ", "; "):
        if stop in text:
            text = text[: text.index(stop)]
    text = re.sub(r"'[^']*'", "'...'", text)
    text = re.sub(r"\d+(\.\d+)?", "N", text)
    return text.strip() or "unknown reason"


def _stats(values: list[float]) -> dict[str, float | None]:
    if not values:
        return {"median": None, "p95": None}
    a = np.asarray(values, dtype=np.float64)
    return {"median": round(float(np.median(a)), 3), "p95": round(float(np.percentile(a, 95)), 3)}


def quality_report(entries: Iterable[Mapping[str, Any]]) -> dict[str, Any] | None:
    """The quality report (see the module docstring) of a dataset's index entries, or None when no
    labelled demo was compared with a truth."""
    entries = sorted(entries, key=lambda e: e["demo"])
    tasks: dict[str, dict[str, list]] = {}
    for e in entries:
        q = e.get("quality")
        if e.get("status") != "labelled" or not isinstance(q, Mapping):
            continue
        t = tasks.setdefault(
            e.get("task") or UNKNOWN_TASK, {"demos": [], "pairs": [], "mm": [], "deg": [], "switches": []}
        )
        t["demos"].append(e["demo"])
        t["pairs"] += [bool(p) for p in q.get("pair_correct", [])]
        t["mm"] += [float(x) for x in q.get("keypose_error_mm", []) if x is not None]
        t["deg"] += [float(x) for x in q.get("keypose_error_deg", []) if x is not None]
        t["switches"].append(int(q.get("id_switches", 0)))
    if not tasks:
        return None
    report: dict[str, Any] = {"tasks": {}}
    for name in sorted(tasks):
        t = tasks[name]
        report["tasks"][name] = {
            "demos": len(t["demos"]),
            "steps": len(t["pairs"]),
            "pair_accuracy": round(sum(t["pairs"]) / len(t["pairs"]), 4) if t["pairs"] else None,
            "keypose_error_mm": _stats(t["mm"]),
            "keypose_error_deg": _stats(t["deg"]),
            "id_switches": sum(t["switches"]),
        }
    report["skipped"] = [
        {"demo": e["demo"], "reason": e["reason"]} for e in entries if e.get("status") == "skipped"
    ]
    report["unevaluated"] = [
        {"demo": e["demo"], "reason": e["quality_error"]}
        for e in entries
        if e.get("status") == "labelled" and e.get("quality_error")
    ]
    return report


def summary_table(result: BatchResult) -> str:
    """The run's summary as a few lines of text: demos labelled (and kept), skipped by reason, steps per task,
    subfolders ignored and demos removed."""
    kept = sum(d.status == "kept" for d in result.demos)
    skipped = result.skipped
    lines = [
        f"{result.out}: {result.labelled} of {len(result.demos)} demos labelled"
        + (f" ({kept} kept from an earlier run)" if kept else "")
        + f", {len(skipped)} skipped"
    ]
    if skipped:
        lines.append(f"  {'skipped':>7}  reason")
        for reason, n in sorted(
            Counter(reason_kind(d.reason) for d in skipped).items(), key=lambda kv: (-kv[1], kv[0])
        ):
            lines.append(f"  {n:>7}  {reason}")
    per_task: dict[str, list[int]] = {}
    for d in result.demos:
        if d.status in ("labelled", "kept"):
            row = per_task.setdefault(d.task or UNKNOWN_TASK, [0, 0])
            row[0] += 1
            row[1] += d.steps
    if per_task:
        lines.append(f"  {'task':<22}{'demos':>7}{'steps':>7}")
        for task, (n, steps) in sorted(per_task.items()):
            lines.append(f"  {task:<22}{n:>7}{steps:>7}")
    if result.ignored:
        lines.append(
            f"  ignored {len(result.ignored)}: {', '.join(result.ignored[:5])}"
            + (", ..." if len(result.ignored) > 5 else "")
        )
    if result.removed:
        lines.append(f"  removed {len(result.removed)} demos labelled with other settings")
    return "\n".join(lines)


def quality_table(report: Mapping[str, Any]) -> str:
    """The quality report (see :func:`quality_report`) as a table: per task, demos, steps, pair accuracy,
    keypose errors (median / 95th percentile) and identity switches."""

    def pair(stats: Mapping[str, float | None]) -> str:
        m, p = stats.get("median"), stats.get("p95")
        return "-" if m is None or p is None else f"{m:.1f} / {p:.1f}"

    lines = [
        "label quality against truth.json:",
        f"  {'task':<22}{'demos':>7}{'steps':>7}{'pair acc':>10}{'keypose mm med/p95':>21}{'deg med/p95':>14}{'id sw.':>8}",
    ]
    for task, t in report["tasks"].items():
        acc = "-" if t["pair_accuracy"] is None else f"{t['pair_accuracy']:.3f}"
        lines.append(
            f"  {task:<22}{t['demos']:>7}{t['steps']:>7}{acc:>10}{pair(t['keypose_error_mm']):>21}"
            f"{pair(t['keypose_error_deg']):>14}{t['id_switches']:>8}"
        )
    return "\n".join(lines)
