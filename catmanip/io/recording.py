# SPDX-License-Identifier: BSD-3-Clause
"""The on-disk layout of a recording (a demonstration or a test scene), as a RealSense recorder or the
simulator writes it::

    DIR/camera.json          intrinsics (+ T_world_camera when known)
    DIR/color/000000.png     8-bit RGB, one per frame
    DIR/depth/000000.png     16-bit depth in camera.json's depth_scale units per metre (1000: mm), 0 = none
    DIR/masks/000000.png     16-bit instance masks (simulator only, evaluation only): 0 = nothing,
                             1 = table, 2 + i = object i of truth.json
    DIR/truth.json           simulator ground truth, for evaluation only (absent in real recordings;
                             read by :mod:`catmanip.io.truth`)

Frames are numbered from 0 without gaps. Nothing on the learning path reads truth.json.
"""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from catmanip.exceptions import DataFileError, InputError, OutputError
from catmanip.io.camera import CameraIntrinsics, read_camera_json, write_camera_json
from catmanip.io.images import RGBDFrame, read_color_png, read_depth_png, write_color_png, write_depth_png
from catmanip.io.outputs import LOCK_NAME, MARKER_NAME, FolderLock, marker_text, read_marker
from catmanip.io.truth import SceneTruth, read_truth

PARTIAL_SUFFIX = ".partial"


def frame_name(index: int) -> str:
    """File name of frame ``index`` (``000000.png``)."""
    if index < 0 or index > 999_999:
        raise InputError(f"frame index: expected 0..999999, got {index}")
    return f"{index:06d}.png"


def depth_to_png_units(depth_m: np.ndarray, depth_scale: float) -> np.ndarray:
    """(H, W) float metres (0 or non-finite = none) to uint16 in ``depth_scale`` units per metre."""
    d = np.nan_to_num(np.asarray(depth_m, dtype=np.float64), nan=0.0, posinf=0.0, neginf=0.0)
    return np.clip(np.round(d * depth_scale), 0, 65535).astype(np.uint16)


@dataclass(frozen=True)
class Recording:
    """A recording folder: its intrinsics, camera pose (if known) and frame count."""

    path: Path
    intrinsics: CameraIntrinsics
    T_world_camera: np.ndarray | None
    num_frames: int

    def frame(self, index: int) -> RGBDFrame:
        """Frame ``index`` as an :class:`RGBDFrame` (uint16 depth, RGB colour)."""
        if not 0 <= index < self.num_frames:
            raise InputError(f"frame index: expected 0..{self.num_frames - 1}, got {index}")
        name = frame_name(index)
        depth = read_depth_png(self.path / "depth" / name)
        color_path = self.path / "color" / name
        color = read_color_png(color_path) if color_path.is_file() else None
        self.intrinsics.check_image(depth.shape, f"depth image '{self.path / 'depth' / name}'")
        return RGBDFrame(depth=depth, intrinsics=self.intrinsics, color=color)

    def mask(self, index: int) -> np.ndarray:
        """Instance mask of frame ``index`` (simulator recordings; evaluation only): (H, W) uint16,
        0 = nothing, 1 = table, 2 + i = object i of truth.json."""
        path = self.path / "masks" / frame_name(index)
        if not path.is_file():
            raise DataFileError(f"'{path}' does not exist: only simulated recordings have masks")
        return read_depth_png(path)

    def frames(self) -> Iterator[RGBDFrame]:
        """All frames in order."""
        for i in range(self.num_frames):
            yield self.frame(i)

    @property
    def has_truth(self) -> bool:
        return (self.path / "truth.json").is_file()

    def truth(self) -> SceneTruth:
        """The simulator's ground truth (evaluation and test-scene planning only; see :mod:`catmanip.io.truth`).

        Raises:
            DataFileError: No truth.json (a real recording), or one that is not readable or malformed.
        """
        path = self.path / "truth.json"
        if not path.is_file():
            raise DataFileError(
                f"'{self.path}' has no truth.json (a real recording?); truth is for evaluation only"
            )
        return read_truth(path)


def open_recording(path: str | Path) -> Recording:
    """Opens a recording folder, checking the layout (camera.json, depth/ frames numbered without gaps).

    Raises:
        DataFileError: missing folder or camera.json, no depth frames, a gap in the numbering, or a folder
            still marked partial.
    """
    path = Path(path)
    if path.name.endswith(PARTIAL_SUFFIX):
        raise DataFileError(
            f"'{path}' is an unfinished recording (its writer stopped); delete it or write it again"
        )
    if not path.is_dir():
        raise DataFileError(f"recording folder '{path}' does not exist")
    intrinsics, T = read_camera_json(path / "camera.json")
    depth_dir = path / "depth"
    names = sorted(p.name for p in depth_dir.glob("*.png")) if depth_dir.is_dir() else []
    if not names:
        raise DataFileError(f"'{path}' has no depth frames: expected depth/000000.png, ...")
    expected = [frame_name(i) for i in range(len(names))]
    if names != expected:
        missing = sorted(set(expected) - set(names))[:3]
        raise DataFileError(
            f"'{path}': depth frames must be numbered 000000.png upward without gaps; missing {missing}"
        )
    return Recording(path=path, intrinsics=intrinsics, T_world_camera=T, num_frames=len(names))


class RecordingWriter:
    """Writes one recording into ``DIR.partial`` and renames it to ``DIR`` on :meth:`close`, so a folder
    without the suffix is always complete; a writer that fails leaves the ``.partial`` folder behind,
    clearly marked. Use as a context manager: an exception leaves the partial folder for inspection, and
    :meth:`discard` removes it.

    While it writes, the ``.partial`` folder is locked (:class:`~catmanip.io.outputs.FolderLock`): a second
    writer of the same recording is refused, naming the first one's pid, instead of deleting its frames; the
    leftovers of a writer that stopped are cleared.

    Args:
        path: The final folder; must not exist unless ``overwrite``.
        intrinsics: The camera model (its depth_scale sets the depth PNG units).
        T_world_camera: Optional (4, 4) camera pose for camera.json.
        overwrite: Replace an existing recording at ``path`` (only when the new one is complete; a folder
            that is neither empty, a recording nor marked by catmanip is refused).
        marker: Optional ``{"kind", "command", "arguments"}`` of the marker
            (:data:`~catmanip.io.outputs.MARKER_NAME`) written into the recording, for folders a command
            writes (``plan --record``).
        option: The option that named ``path``, for messages.
    """

    def __init__(
        self,
        path: str | Path,
        intrinsics: CameraIntrinsics,
        T_world_camera: np.ndarray | None = None,
        *,
        overwrite: bool = False,
        marker: Mapping[str, Any] | None = None,
        option: str = "recording",
    ) -> None:
        self.path = Path(path)
        if self.path.exists() and not overwrite:
            raise InputError(
                f"'{self.path}' already exists; choose another folder, or pass overwrite=True to replace it"
            )
        if self.path.exists() and not _replaceable(self.path):
            raise OutputError(
                f"{option}: '{self.path}' is not a recording (no camera.json) and not empty; a recording "
                "replaces only a recording: choose another folder"
            )
        self.partial = self.path.with_name(self.path.name + PARTIAL_SUFFIX)
        self.partial.mkdir(parents=True, exist_ok=True)
        self._lock = FolderLock(self.partial, option=option, command=str((marker or {}).get("command", "")))
        self._lock.acquire()
        try:
            for child in self.partial.iterdir():  # what a writer that stopped left
                if child.name == LOCK_NAME:
                    continue
                if child.is_dir() and not child.is_symlink():
                    shutil.rmtree(child)
                else:
                    child.unlink()
            (self.partial / "color").mkdir()
            (self.partial / "depth").mkdir()
            self.intrinsics = intrinsics
            self.overwrite = overwrite
            self.marker = dict(marker) if marker is not None else None
            write_camera_json(self.partial / "camera.json", intrinsics, T_world_camera)
        except BaseException:
            self._lock.release()
            raise
        self.num_frames = 0
        self._closed = False

    def add_frame(self, color: np.ndarray, depth_m: np.ndarray, mask: np.ndarray | None = None) -> int:
        """Writes the next frame: (H, W, 3) uint8 RGB, (H, W) float metres (0 = none) and optionally an
        (H, W) uint16 instance mask (evaluation only). Returns the frame's index."""
        self.intrinsics.check_image(np.shape(depth_m), "depth")
        name = frame_name(self.num_frames)
        write_color_png(self.partial / "color" / name, color)
        write_depth_png(
            self.partial / "depth" / name, depth_to_png_units(depth_m, self.intrinsics.depth_scale)
        )
        if mask is not None:
            (self.partial / "masks").mkdir(exist_ok=True)
            write_depth_png(self.partial / "masks" / name, mask)
        self.num_frames += 1
        return self.num_frames - 1

    def write_truth(self, truth: dict) -> None:
        """Writes truth.json (arrays become lists)."""
        (self.partial / "truth.json").write_text(json.dumps(truth, indent=1, default=_jsonable) + "\n")

    def close(self) -> Path:
        """Finishes the recording: renames ``DIR.partial`` to ``DIR`` (replacing it with ``overwrite``) and
        releases the lock."""
        if self._closed:
            return self.path
        if self.num_frames == 0:
            raise InputError("a recording needs at least one frame")
        if self.marker is not None:
            (self.partial / MARKER_NAME).write_text(marker_text(**self.marker), encoding="utf-8")
        if self.path.exists():
            shutil.rmtree(self.path)
        os.replace(self.partial, self.path)
        self._lock.moved_to(self.path)
        self._lock.release()
        self._closed = True
        return self.path

    def discard(self) -> None:
        """Removes the ``.partial`` folder (a recording that is not wanted any more) and releases the lock."""
        if self._closed:
            return
        shutil.rmtree(self.partial, ignore_errors=True)
        self._lock.release()
        self._closed = True

    def __enter__(self) -> RecordingWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        else:
            self._lock.release()  # the partial folder stays, for inspection


def _replaceable(path: Path) -> bool:
    """Whether a recording may replace ``path``: an empty folder, a recording, or a folder catmanip marked."""
    if not path.is_dir():
        return False
    return (path / "camera.json").is_file() or read_marker(path) is not None or not any(path.iterdir())


def _jsonable(value: object) -> object:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")
