# SPDX-License-Identifier: BSD-3-Clause
"""The labelled dataset folder: what ``catmanip label`` writes and the training reads with :func:`read_dataset`.

Layout::

    DATASET_DIR/index.json            the index (below); its "format" marks the folder as a catmanip dataset
    DATASET_DIR/NAME.npz              the two labelled steps of demo NAME (one file per demo)
    DATASET_DIR/label_quality.json    the labels against the simulator's truth, where the demos had
                                      truth.json (written by :mod:`catmanip.labelling.batch`)

``NAME`` is the demo's folder below the folder that was labelled (``demo_0000``; ``pour/demo_0000`` when a
folder of several ``catmanip generate`` datasets was labelled, its npz then in the subfolder ``pour/``).

**index.json** (UTF-8 JSON; rewritten whole, through a temporary file and a rename, after every demo)::

    {"format": "catmanip labelled dataset", "schema": 1,
     "params": {"schema": 1, "points": 1024, "crop_size": 64, "min_height": 0.005, "seed": 0},
     "settings": "3f2a...",            # 16 hex digits naming "params" (see settings_id)
     "complete": true,                 # false while a run goes on, or after one that stopped
     "demos": [{"demo": "demo_0000", "file": "demo_0000.npz", "task": "pour", "steps": 2, "frames": 50,
                "status": "labelled", "reason": "", "settings": "3f2a...", "sha256": "<of the npz>",
                "source": "<the demo's folder>", "grasp_frame": 14, "release_frame": 41,
                "quality": {...} or null, "quality_error": ""}, ...]}

``status`` is ``"labelled"`` (its npz holds its records), ``"skipped"`` (it could not be labelled: ``reason``
says why; no file) or ``"pending"`` (a run stopped before it: ``complete`` is false). ``task`` is null when
unknown. ``quality`` is the demo's comparison with its truth.json (``pair_correct``: [bool, bool] per step,
``keypose_error_mm``, ``keypose_error_deg``: [float, float], ``id_switches``), null without truth;
``quality_error`` says why a demo with truth was not compared. Entries are sorted by ``demo``.

**NAME.npz**: the format of ``np.savez_compressed`` (a zip of deflated ``.npy`` members, read with
``np.load(path, allow_pickle=False)``; no object arrays), written with fixed member timestamps so that the
same records make the same bytes. For step ``s`` in 1, 2, with K objects, P points per object
(``params.points``) and crops of S x S pixels (``params.crop_size``)::

    meta                      0-d str: JSON {"schema", "demo", "task", "num_frames", "grasp_frame",
                              "release_frame", "settings", "params"}
    step{s}.frame             0-d int64  the frame the scene was observed in (the step's start)
    step{s}.key_frame         0-d int64  the frame at the end of the step (where the keypose is measured)
    step{s}.hand              0-d int64  index of the hand in the objects
    step{s}.tool              0-d int64  index of the tool (the hand in step 1)
    step{s}.target            0-d int64  index of the target
    step{s}.T_target_tool     (4, 4) float64  the keypose: the tool's frame in the target's frame
    step{s}.T_camera_plane    (4, 4) float64  the support plane's frame in the camera frame
    step{s}.track_id          (K,) int64      each object's track id
    step{s}.points            (K, P, 3) float32  resampled points, camera frame, metres
    step{s}.colors            (K, P, 3) uint8    their RGB
    step{s}.crops             (K, S, S, 3) uint8 colour crops
    step{s}.T_camera_object   (K, 4, 4) float64  each object's frame in the camera frame
    step{s}.extents           (K, 3) float64     sizes along those frames' axes, metres
    step{s}.num_points        (K,) int64         points of each segment before resampling
    step{s}.is_hand           (K,) bool          which object is the hand

(see :class:`~catmanip.labelling.LabelledStep` and :class:`~catmanip.labelling.LabelledObject` for what
each means). A demo's npz is written to a temporary name in its folder, flushed to disk and renamed: a
reader sees the whole file or none. :func:`read_dataset` checks everything above (schema version, settings,
digests, keys, dtypes, shapes, indices) and raises :class:`~catmanip.exceptions.DataFileError` naming the
file and what to do.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import re
import tempfile
import zipfile
import zlib
from collections.abc import Mapping
from pathlib import Path, PurePosixPath
from typing import Any

import numpy as np

from catmanip._files import ordinary_mode
from catmanip.exceptions import DataFileError, InputError, OutputError
from catmanip.io.outputs import OutputFolder, write_text_atomic
from catmanip.labelling.types import (
    SCHEMA_VERSION,
    DemoLabels,
    LabelledObject,
    LabelledStep,
    LabellingParams,
)

__all__ = [
    "FORMAT",
    "INDEX_NAME",
    "QUALITY_NAME",
    "STATUSES",
    "check_not_foreign",
    "dataset_folder",
    "demo_arrays",
    "demo_entry",
    "is_dataset",
    "new_index",
    "read_dataset",
    "read_demo",
    "read_index",
    "remove_temporaries",
    "settings_id",
    "write_demo",
    "write_demo_file",
    "write_index",
]

INDEX_NAME = "index.json"
QUALITY_NAME = "label_quality.json"
#: The ``format`` of index.json, which marks a labelled dataset folder.
FORMAT = "catmanip labelled dataset"
STATUSES = ("labelled", "skipped", "pending")
_TMP_SUFFIX = ".tmp"
_STEP_SCALARS = ("frame", "key_frame", "hand", "tool", "target")
_AGAIN = "label the demos again (catmanip label)"


def settings_id(params: LabellingParams) -> str:
    """16 hex digits naming ``params.fingerprint()`` (the same settings, the same id)."""
    text = json.dumps(params.fingerprint(), sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _check_name(name: object) -> str:
    """A demo's name in the dataset: a relative path of plain parts (no '.', '..', hidden or empty part)."""
    if not isinstance(name, str) or not name or "\\" in name or "\x00" in name:
        raise InputError(f"demo name: expected a relative path such as 'demo_0000', got {name!r}")
    parts = name.split("/")
    if any(not p or p.startswith(".") for p in parts) or PurePosixPath(name).is_absolute():
        raise InputError(
            f"demo name: expected a relative path of plain names (no empty, '.', '..' or hidden part), got {name!r}"
        )
    return name


def _describe(a: object) -> str:
    if isinstance(a, np.ndarray):
        return f"{a.dtype} {a.shape}"
    return type(a).__name__


# -- writing -----------------------------------------------------------------------------------------------


def _array(
    value: object, dtype: type, shape: tuple[int, ...], what: str, *, finite: bool = False
) -> np.ndarray:
    if not isinstance(value, np.ndarray) or value.dtype != dtype or value.shape != shape:
        raise InputError(f"{what}: expected {np.dtype(dtype)} {shape}, got {_describe(value)}")
    if finite and not np.all(np.isfinite(value)):
        raise InputError(f"{what}: expected finite values, got NaN or infinity")
    return np.ascontiguousarray(value)


def _index(value: object, what: str, low: int, high: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or not low <= value <= high:
        raise InputError(f"{what}: expected an integer in {low}..{high}, got {value!r}")
    return int(value)


def demo_arrays(labels: DemoLabels, params: LabellingParams) -> dict[str, np.ndarray]:
    """The arrays of ``labels``' npz (see the module docstring), checked.

    Raises:
        InputError: A record that does not match the layout: not two steps numbered 1 and 2, a step of
            another demo or task, no objects, an index out of range, an array of another dtype or shape
            (points not (P, 3) float32 with P = ``params.points``, crops not (S, S, 3) uint8 with S =
            ``params.crop_size``), a pose or extent that is not finite.
    """
    if not isinstance(labels, DemoLabels):
        raise InputError(f"labels: expected a DemoLabels, got {type(labels).__name__}")
    if not isinstance(params, LabellingParams):
        raise InputError(f"params: expected a LabellingParams, got {type(params).__name__}")
    frames = _index(labels.num_frames, "labels.num_frames", 1, 10**9)
    if len(labels.steps) != 2:
        raise InputError(f"labels.steps: expected two steps (grasp, place), got {len(labels.steps)}")
    P, S = params.points, params.crop_size
    meta = {
        "schema": SCHEMA_VERSION,
        "demo": labels.demo,
        "task": labels.task,
        "num_frames": frames,
        "grasp_frame": _index(labels.grasp_frame, "labels.grasp_frame", 0, frames - 1),
        "release_frame": None
        if labels.release_frame is None
        else _index(labels.release_frame, "labels.release_frame", 0, frames - 1),
        "settings": settings_id(params),
        "params": params.fingerprint(),
    }
    arrays: dict[str, np.ndarray] = {"meta": np.array(json.dumps(meta, sort_keys=True))}
    for s, step in enumerate(labels.steps, start=1):
        where = f"labels.steps[{s - 1}]"
        if not isinstance(step, LabelledStep):
            raise InputError(f"{where}: expected a LabelledStep, got {type(step).__name__}")
        if step.step != s or step.demo != labels.demo or step.task != labels.task:
            raise InputError(
                f"{where}: expected step {s} of demo {labels.demo!r} (task {labels.task!r}), got step "
                f"{step.step!r} of demo {step.demo!r} (task {step.task!r})"
            )
        K = len(step.objects)
        if K < 1:
            raise InputError(f"{where}.objects: expected at least one object, got none")
        p = f"step{s}."
        arrays[p + "frame"] = np.array(_index(step.frame, f"{where}.frame", 0, frames - 1), np.int64)
        arrays[p + "key_frame"] = np.array(
            _index(step.key_frame, f"{where}.key_frame", step.frame, frames - 1), np.int64
        )
        for key in ("hand", "tool", "target"):
            arrays[p + key] = np.array(_index(getattr(step, key), f"{where}.{key}", 0, K - 1), np.int64)
        arrays[p + "T_target_tool"] = _array(
            step.T_target_tool, np.float64, (4, 4), f"{where}.T_target_tool", finite=True
        )
        arrays[p + "T_camera_plane"] = _array(
            step.T_camera_plane, np.float64, (4, 4), f"{where}.T_camera_plane", finite=True
        )
        objs = []
        for k, o in enumerate(step.objects):
            w = f"{where}.objects[{k}]"
            if not isinstance(o, LabelledObject):
                raise InputError(f"{w}: expected a LabelledObject, got {type(o).__name__}")
            objs.append(
                (
                    _index(o.track_id, f"{w}.track_id", 0, 2**62),
                    _array(o.points, np.float32, (P, 3), f"{w}.points", finite=True),
                    _array(o.colors, np.uint8, (P, 3), f"{w}.colors"),
                    _array(o.crop, np.uint8, (S, S, 3), f"{w}.crop"),
                    _array(o.T_camera_object, np.float64, (4, 4), f"{w}.T_camera_object", finite=True),
                    _array(o.extents, np.float64, (3,), f"{w}.extents", finite=True),
                    _index(o.num_points, f"{w}.num_points", 0, 2**62),
                    bool(o.is_hand),
                )
            )
        if not objs[arrays[p + "hand"]][7]:
            raise InputError(f"{where}.hand: object {int(arrays[p + 'hand'])} is not marked is_hand")
        if int(arrays[p + "tool"]) == int(arrays[p + "target"]):
            raise InputError(
                f"{where}: the tool and the target are the same object ({int(arrays[p + 'tool'])})"
            )
        arrays[p + "track_id"] = np.array([o[0] for o in objs], np.int64)
        arrays[p + "points"] = np.stack([o[1] for o in objs])
        arrays[p + "colors"] = np.stack([o[2] for o in objs])
        arrays[p + "crops"] = np.stack([o[3] for o in objs])
        arrays[p + "T_camera_object"] = np.stack([o[4] for o in objs])
        arrays[p + "extents"] = np.stack([o[5] for o in objs])
        arrays[p + "num_points"] = np.array([o[6] for o in objs], np.int64)
        arrays[p + "is_hand"] = np.array([o[7] for o in objs], np.bool_)
    return arrays


def _fsync_dir(folder: Path) -> None:
    with contextlib.suppress(OSError):
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def _write_npz(dest: Path, arrays: Mapping[str, np.ndarray]) -> None:
    """Writes ``arrays`` as np.savez_compressed would (members in sorted order, fixed timestamps) through a
    temporary file beside ``dest``, flushed to disk and renamed onto it. The temporary is removed on any
    error, Ctrl-C included."""
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{dest.name}.", suffix=_TMP_SUFFIX, dir=dest.parent)
    except OSError as err:
        raise OutputError(f"cannot write '{dest}': {err.strerror or err}; check its folder") from None
    try:
        with os.fdopen(fd, "wb") as f:
            with zipfile.ZipFile(f, "w", compression=zipfile.ZIP_DEFLATED, allowZip64=True) as zf:
                for key in sorted(arrays):
                    info = zipfile.ZipInfo(key + ".npy", date_time=(1980, 1, 1, 0, 0, 0))
                    info.compress_type = zipfile.ZIP_DEFLATED
                    info.external_attr = 0o644 << 16
                    with zf.open(info, "w", force_zip64=True) as member:
                        np.lib.format.write_array(member, np.asanyarray(arrays[key]), allow_pickle=False)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, ordinary_mode())
        os.replace(tmp, dest)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    _fsync_dir(dest.parent)


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with path.open("rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def demo_entry(name: str, **fields: Any) -> dict[str, Any]:
    """An index entry for demo ``name`` (see the module docstring) with ``fields`` set, the rest empty."""
    entry: dict[str, Any] = {
        "demo": _check_name(name),
        "file": name + ".npz",
        "task": None,
        "steps": 0,
        "frames": 0,
        "status": "pending",
        "reason": "",
        "settings": "",
        "sha256": "",
        "source": "",
        "grasp_frame": None,
        "release_frame": None,
        "quality": None,
        "quality_error": "",
    }
    unknown = set(fields) - set(entry)
    if unknown:
        raise InputError(f"index entry: unknown fields {sorted(unknown)}")
    entry.update(fields)
    return entry


def write_demo_file(
    folder: str | os.PathLike[str], name: str, labels: DemoLabels, params: LabellingParams
) -> dict[str, Any]:
    """Writes demo ``name``'s npz into the dataset ``folder`` (atomically; its subfolder made) without
    touching the index; returns its index entry (``status`` ``"labelled"``). For writers that hold the
    folder already (a batch and its workers); others use :func:`write_demo`.

    Raises:
        InputError: A bad name or records (see :func:`demo_arrays`).
        OutputError: The folder takes no files.
    """
    name = _check_name(name)
    arrays = demo_arrays(labels, params)
    dest = Path(folder) / (name + ".npz")
    dest.parent.mkdir(parents=True, exist_ok=True)
    _write_npz(dest, arrays)
    return demo_entry(
        name,
        task=labels.task,
        steps=len(labels.steps),
        frames=labels.num_frames,
        status="labelled",
        settings=settings_id(params),
        sha256=_sha256(dest),
        grasp_frame=labels.grasp_frame,
        release_frame=labels.release_frame,
    )


def new_index(params: LabellingParams, demos: list[dict[str, Any]], *, complete: bool) -> dict[str, Any]:
    """The index.json of a dataset labelled with ``params`` holding ``demos`` (entries sorted by name)."""
    return {
        "format": FORMAT,
        "schema": SCHEMA_VERSION,
        "params": params.fingerprint(),
        "settings": settings_id(params),
        "complete": bool(complete),
        "demos": sorted(demos, key=lambda e: e["demo"]),
    }


def write_index(folder: str | os.PathLike[str], index: Mapping[str, Any]) -> Path:
    """Writes ``folder``'s index.json atomically (a temporary file renamed onto it)."""
    text = json.dumps(index, indent=1, sort_keys=False, allow_nan=False) + "\n"
    return write_text_atomic(Path(folder) / INDEX_NAME, text)


def is_dataset(folder: str | os.PathLike[str]) -> bool:
    """Whether ``folder`` holds a labelled dataset's index.json (its ``format``, of any schema)."""
    try:
        data = json.loads((Path(folder) / INDEX_NAME).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return False
    return isinstance(data, dict) and data.get("format") == FORMAT


def dataset_folder(out: str | os.PathLike[str], *, command: str = "", option: str = "--out") -> OutputFolder:
    """The :class:`~catmanip.io.outputs.OutputFolder` of a labelled dataset: index.json is its mark."""
    return OutputFolder(
        out,
        option,
        kind="labelled dataset",
        command=command,
        marker=False,
        recognise=is_dataset,
        marked_by=f"{INDEX_NAME} of a catmanip labelled dataset",
    )


def check_not_foreign(folder: OutputFolder) -> None:
    """Raises unless the opened or peeked ``folder`` is new, empty or a labelled dataset.

    Raises:
        OutputError: It holds files catmanip did not write, or a ``catmanip generate`` dataset (demos are
            never labelled into their own folder).
    """
    if folder.state.state == "foreign" and _is_generated(folder.path):
        raise OutputError(
            f"{folder.option}: '{folder.path}' holds a catmanip dataset of demonstrations or scenes (catmanip "
            f"generate's {INDEX_NAME}), not labels; choose another {folder.option} for the labelled dataset"
        )
    folder.check_not_foreign()


def _is_generated(folder: Path) -> bool:
    try:
        data = json.loads((folder / INDEX_NAME).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return False
    return isinstance(data, dict) and {"task", "split", "items"} <= set(data)


def remove_temporaries(folder: str | os.PathLike[str], names: list[str] | None = None) -> list[str]:
    """Removes the temporary npz files a stopped writer left in ``folder`` (in the subfolders of ``names``
    too); returns what it removed (relative paths)."""
    root = Path(folder)
    subs = {root} | {(root / n).parent for n in names or []}
    removed = []
    for sub in sorted(subs):
        if not sub.is_dir():
            continue
        for p in sub.iterdir():
            if p.is_file() and p.name.startswith(".") and re.search(r"\.npz\.[^/]*\.tmp$", p.name):
                with contextlib.suppress(OSError):
                    p.unlink()
                    removed.append(p.relative_to(root).as_posix())
    return removed


def write_demo(
    folder: str | os.PathLike[str],
    labels: DemoLabels,
    params: LabellingParams | None = None,
    *,
    name: str | None = None,
) -> Path:
    """Writes one demo's records into the dataset ``folder`` (made if missing) and updates its index.json.

    The folder is locked while it is written; the npz and the index are each replaced atomically. A demo
    already in the index is replaced.

    Args:
        folder: The dataset folder: new, empty, or a labelled dataset of the same settings.
        labels: The demo's labels (:func:`catmanip.labelling.label_demo`).
        params: The settings they were made with (default ``LabellingParams()``).
        name: The demo's name in the dataset (default ``labels.demo``).

    Returns:
        The npz written.

    Raises:
        InputError: Bad records or name (see :func:`demo_arrays`).
        OutputError: The folder cannot be written, holds other files, a dataset of other settings or of
            another schema version, or is being written by another run.
    """
    params = params if params is not None else LabellingParams()
    name = _check_name(labels.demo if name is None else name)
    demo_arrays(labels, params)  # checked before the folder is touched
    with dataset_folder(folder, option="folder", command="write_demo") as out:
        check_not_foreign(out)
        entries: list[dict[str, Any]] = []
        complete = True
        if out.state.state == "ours":
            try:
                index = read_index(out.path)
            except DataFileError as err:
                raise OutputError(f"folder: {err}") from None
            complete = index["complete"]
            if index["settings"] != settings_id(params):
                raise OutputError(
                    f"folder: '{out.path}' holds a dataset labelled with other settings ({index['params']}; "
                    f"these: {params.fingerprint()}); write into another folder"
                )
            entries = [e for e in index["demos"] if e["demo"] != name]
        entry = write_demo_file(out.path, name, labels, params)
        entry["source"] = ""
        write_index(out.path, new_index(params, [*entries, entry], complete=complete))
        out.commit()
    return Path(folder) / entry["file"]


# -- reading -----------------------------------------------------------------------------------------------


def _bad_index(path: Path, why: str) -> DataFileError:
    return DataFileError(f"'{path}' is not a readable labelled dataset index ({why}); {_AGAIN}")


def read_index(folder: str | os.PathLike[str]) -> dict[str, Any]:
    """The checked index.json of the dataset ``folder`` (see the module docstring).

    Raises:
        DataFileError: No index.json, one that is not JSON or not a labelled dataset's, of another schema
            version, or with a malformed entry.
    """
    return _read_index(folder)[0]


def _read_index(folder: str | os.PathLike[str]) -> tuple[dict[str, Any], LabellingParams]:
    path = Path(folder) / INDEX_NAME
    if not Path(folder).is_dir():
        raise DataFileError(f"dataset folder '{folder}' does not exist; {_AGAIN}")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise DataFileError(f"'{folder}' has no {INDEX_NAME}: not a labelled dataset; {_AGAIN}") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise _bad_index(path, f"not JSON: {err}") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise _bad_index(path, f'expected a JSON object with "format": "{FORMAT}"')
    if data.get("schema") != SCHEMA_VERSION:
        raise DataFileError(
            f"'{path}' is of dataset schema {data.get('schema')!r}; this catmanip reads schema {SCHEMA_VERSION}: "
            f"{_AGAIN} with this version"
        )
    try:
        params = LabellingParams(**{k: v for k, v in data["params"].items() if k != "schema"})
    except (KeyError, TypeError, AttributeError, InputError) as err:
        raise _bad_index(path, f'"params": {err}') from None
    if data.get("settings") != settings_id(params) or not isinstance(data.get("complete"), bool):
        raise _bad_index(path, '"settings" does not name "params", or "complete" is not true or false')
    demos = data.get("demos")
    if not isinstance(demos, list):
        raise _bad_index(path, '"demos" is not a list')
    seen = set()
    for k, e in enumerate(demos):
        where = f"demos[{k}]"
        if not isinstance(e, dict):
            raise _bad_index(path, f"{where} is not an object")
        try:
            name = _check_name(e.get("demo"))
        except InputError as err:
            raise _bad_index(path, f"{where}: {err}") from None
        if name in seen:
            raise _bad_index(path, f"{where}: demo {name!r} is listed twice")
        seen.add(name)
        if e.get("file") != name + ".npz" or e.get("status") not in STATUSES:
            raise _bad_index(
                path, f'{where}: expected "file": "{name}.npz" and "status" one of {list(STATUSES)}'
            )
        if not isinstance(e.get("settings"), str) or not isinstance(e.get("sha256"), str):
            raise _bad_index(path, f'{where}: "settings" and "sha256" must be strings')
        if e["status"] == "labelled" and e.get("steps") != 2:
            raise _bad_index(path, f'{where}: a labelled demo has "steps": 2, got {e.get("steps")!r}')
    return data, params


def _bad_file(path: Path, why: str) -> DataFileError:
    return DataFileError(f"'{path}': {why}; {_AGAIN}")


def _load(path: Path) -> dict[str, np.ndarray]:
    if not path.is_file():
        raise _bad_file(path, "the demo's records are missing")
    try:
        with path.open("rb") as f:  # closed here whatever np.load makes of it
            loaded = np.load(f, allow_pickle=False)
            if not isinstance(loaded, np.lib.npyio.NpzFile):
                raise ValueError(f"a {type(loaded).__name__}, not an npz archive")
            with loaded as z:
                return {k: z[k] for k in z.files}
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile, zlib.error) as err:
        raise _bad_file(path, f"not a readable npz (truncated or damaged: {err})") from None


def _get(
    arrays: dict[str, np.ndarray], key: str, dtype: type, shape: tuple[int | None, ...], path: Path
) -> np.ndarray:
    a = arrays.get(key)
    if a is None:
        raise _bad_file(path, f"no array {key!r}")
    if (
        a.dtype != dtype
        or a.ndim != len(shape)
        or any(n is not None and n != m for n, m in zip(shape, a.shape, strict=True))
    ):
        want = "(" + ", ".join("K" if n is None else str(n) for n in shape) + ")"
        raise _bad_file(path, f"array {key!r} is {a.dtype} {a.shape}, expected {np.dtype(dtype)} {want}")
    a.setflags(write=False)
    return a


def read_demo(
    path: str | os.PathLike[str], params: LabellingParams | None = None
) -> tuple[LabelledStep, LabelledStep]:
    """The two labelled steps in one demo's npz (see the module docstring), with read-only arrays.

    Args:
        path: The npz.
        params: The settings the dataset says it was labelled with (its points and crop size are checked);
            default: those the file names.

    Raises:
        DataFileError: A missing, truncated or damaged file, another schema version or settings, a missing
            array, or one of another dtype or shape, an index out of range.
    """
    path = Path(path)
    arrays = _load(path)
    meta_array = arrays.get("meta")
    if meta_array is None or meta_array.dtype.kind != "U" or meta_array.shape != ():
        raise _bad_file(path, f"no 'meta' text (got {_describe(meta_array)})")
    try:
        meta = json.loads(str(meta_array[()]))
        if not isinstance(meta, dict):
            raise ValueError("not a JSON object")
    except ValueError as err:
        raise _bad_file(path, f"its 'meta' is not a JSON object ({err})") from None
    if meta.get("schema") != SCHEMA_VERSION:
        raise _bad_file(
            path, f"of schema {meta.get('schema')!r}, this catmanip reads schema {SCHEMA_VERSION}"
        )
    try:
        own = LabellingParams(**{k: v for k, v in meta["params"].items() if k != "schema"})
        demo, task, frames = meta["demo"], meta["task"], int(meta["num_frames"])
        if not isinstance(demo, str) or not (task is None or isinstance(task, str)) or frames < 1:
            raise ValueError("demo, task or num_frames of the wrong kind")
    except (KeyError, TypeError, AttributeError, ValueError, InputError) as err:
        raise _bad_file(path, f"its 'meta' is malformed ({err})") from None
    if params is not None and settings_id(own) != settings_id(params):
        raise _bad_file(
            path,
            f"labelled with other settings ({own.fingerprint()}) than its dataset ({params.fingerprint()})",
        )
    P, S = own.points, own.crop_size
    steps = []
    for s in (1, 2):
        p = f"step{s}."
        ints = {k: int(_get(arrays, p + k, np.int64, (), path)) for k in _STEP_SCALARS}
        track = _get(arrays, p + "track_id", np.int64, (None,), path)
        K = track.shape[0]
        points = _get(arrays, p + "points", np.float32, (K, P, 3), path)
        colors = _get(arrays, p + "colors", np.uint8, (K, P, 3), path)
        crops = _get(arrays, p + "crops", np.uint8, (K, S, S, 3), path)
        poses = _get(arrays, p + "T_camera_object", np.float64, (K, 4, 4), path)
        extents = _get(arrays, p + "extents", np.float64, (K, 3), path)
        num_points = _get(arrays, p + "num_points", np.int64, (K,), path)
        is_hand = _get(arrays, p + "is_hand", np.bool_, (K,), path)
        T_target_tool = _get(arrays, p + "T_target_tool", np.float64, (4, 4), path)
        T_camera_plane = _get(arrays, p + "T_camera_plane", np.float64, (4, 4), path)
        if (
            K < 1
            or not all(0 <= ints[k] < K for k in ("hand", "tool", "target"))
            or not is_hand[ints["hand"]]
        ):
            raise _bad_file(
                path, f"step {s}: hand, tool or target is not one of its {K} objects (or not the hand)"
            )
        if not 0 <= ints["frame"] <= ints["key_frame"] < frames:
            raise _bad_file(
                path, f"step {s}: frame {ints['frame']} and key frame {ints['key_frame']} of {frames}"
            )
        objects = tuple(
            LabelledObject(
                track_id=int(track[k]),
                points=points[k],
                colors=colors[k],
                crop=crops[k],
                T_camera_object=poses[k],
                extents=extents[k],
                num_points=int(num_points[k]),
                is_hand=bool(is_hand[k]),
            )
            for k in range(K)
        )
        steps.append(
            LabelledStep(
                demo=demo,
                task=task,
                step=s,
                frame=ints["frame"],
                key_frame=ints["key_frame"],
                objects=objects,
                hand=ints["hand"],
                tool=ints["tool"],
                target=ints["target"],
                T_target_tool=T_target_tool,
                T_camera_plane=T_camera_plane,
            )
        )
    return steps[0], steps[1]


def read_dataset(folder: str | os.PathLike[str], *, allow_unfinished: bool = False) -> list[LabelledStep]:
    """Every labelled step of the dataset ``folder``: the two steps of each labelled demo, demos in name order.

    Arrays are read-only. Everything is checked (see the module docstring): the index, the schema version,
    that every demo was labelled with the dataset's settings, and each npz against its digest, its keys,
    dtypes and shapes.

    Args:
        folder: The dataset folder (``catmanip label --out``).
        allow_unfinished: Read a dataset whose labelling run stopped before the end (the demos labelled so
            far); by default it is refused.

    Raises:
        DataFileError: Naming the file at fault and what to do: no or a malformed index.json, another schema
            version, an unfinished dataset, demos of other settings, a missing, changed, truncated or damaged
            npz, an array of another dtype or shape.
    """
    folder = Path(folder)
    index, params = _read_index(folder)
    path = folder / INDEX_NAME
    if not index["complete"] and not allow_unfinished:
        raise DataFileError(
            f"'{path}': the labelling of this dataset stopped before the end; run catmanip label again with "
            "the same demos and dataset to finish it, or read what is there with allow_unfinished=True"
        )
    steps: list[LabelledStep] = []
    for e in index["demos"]:
        if e["status"] != "labelled":
            continue
        npz = folder / e["file"]
        if e["settings"] != index["settings"]:
            raise DataFileError(
                f"'{npz}' was labelled with other settings than the rest of '{folder}' (a relabelling that "
                f"stopped?); {_AGAIN}"
            )
        if not npz.is_file():
            raise _bad_file(npz, "the demo's records are missing")
        if _sha256(npz) != e["sha256"]:
            raise _bad_file(npz, "the file changed since it was written (its sha256 is not the index's)")
        steps.extend(read_demo(npz, params))
    return steps
