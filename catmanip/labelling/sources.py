# SPDX-License-Identifier: BSD-3-Clause
"""Where a demonstration's frames come from: the folders :func:`open_demo` accepts.

Three kinds of folder, told apart by what they hold:

- ``"recording"``: a recording folder as ``catmanip generate`` (or a RealSense recorder) writes it:
  ``camera.json``, ``color/000000.png``, ``depth/000000.png``, ... (see :mod:`catmanip.io.recording`).
- ``"png_pairs"``: a flat folder of colour and depth PNG pairs with ``camera.json``. Each frame is two files
  named by one rule, ``NAME.color.png`` (8-bit RGB) and ``NAME.depth.png`` (16-bit depth in camera.json's
  ``depth_scale`` units per metre, 0 = no measurement), paired by ``NAME``; the frames are in the order of
  their names. Every ``.png`` of the folder must follow the rule and have its partner (another PNG is refused,
  naming it, rather than guessed at); other files are ignored.
- ``"pcd"``: a flat folder of organized PCD files (``*.pcd``: ascii, binary or binary_compressed, read by
  :func:`catmanip.io.read_pcd`), one per frame in the order of their names, each with its ``rgb``/``rgba``
  colours, all of the same width and height. No intrinsics are needed: the points are the sensor's.

"The order of their names" compares names as text with their runs of digits as numbers (``frame_9`` before
``frame_10``), which is plain name order for zero-padded numbers.

Every kind gives the same thing per frame (:meth:`DemoSource.read`): what
:func:`catmanip.perception.observe_scene` takes, an :class:`~catmanip.io.RGBDFrame` (recordings and PNG
pairs, colour included) or an organized :class:`~catmanip.io.PointCloud` with colours (PCD). Labelling needs
colour: a frame without it is refused. Only colour, depth and intrinsics are read: never ``truth.json`` nor
``masks/`` (the quality report reads those through :attr:`DemoSource.recording`).
"""

from __future__ import annotations

import operator
import re
from dataclasses import dataclass
from pathlib import Path

from catmanip.exceptions import CatmanipError, LabellingError
from catmanip.io.camera import CameraIntrinsics, read_camera_json
from catmanip.io.images import RGBDFrame, read_color_png, read_depth_png
from catmanip.io.pcd import PointCloud, read_pcd
from catmanip.io.recording import Recording, frame_name, open_recording

__all__ = ["COLOR_SUFFIX", "DEMO_KINDS", "DEPTH_SUFFIX", "DemoSource", "demo_kind", "open_demo"]

#: The kinds of demonstration folder (see the module docstring).
DEMO_KINDS = ("recording", "png_pairs", "pcd")
#: How the files of a PNG pair end: ``NAME.color.png`` and ``NAME.depth.png``.
COLOR_SUFFIX = ".color.png"
DEPTH_SUFFIX = ".depth.png"

_ACCEPTED = (
    "a recording folder (camera.json with color/ and depth/ frames), a folder of NAME.color.png + "
    "NAME.depth.png pairs with camera.json, or a folder of organized .pcd files"
)


def _natural_key(name: str) -> tuple[tuple[int, int | str], ...]:
    """Sort key of a file name: its runs of digits compare as numbers, the rest as text."""
    return tuple((0, int(part)) if part.isdigit() else (1, part) for part in re.split(r"(\d+)", name) if part)


def _shown(names: list[str], limit: int = 5) -> str:
    more = f", ... ({len(names)} in all)" if len(names) > limit else ""
    return ", ".join(names[:limit]) + more


@dataclass(frozen=True)
class DemoSource:
    """A demonstration's frames.

    Attributes:
        path: The demo's folder.
        kind: One of :data:`DEMO_KINDS`.
        num_frames: Number of frames (at least one).
        recording: The :class:`~catmanip.io.Recording` for ``"recording"`` folders (evaluation reads its
            truth through it), else None.
        intrinsics: The camera model of ``"recording"`` and ``"png_pairs"`` folders; None for ``"pcd"``
            (the points are the sensor's).
        image_size: (height, width) of every frame, pixels.
        frame_files: Per frame, its files: (colour, depth) PNGs for ``"recording"`` and ``"png_pairs"``,
            (PCD,) for ``"pcd"``.
    """

    path: Path
    kind: str
    num_frames: int
    recording: Recording | None = None
    intrinsics: CameraIntrinsics | None = None
    image_size: tuple[int, int] | None = None
    frame_files: tuple[tuple[Path, ...], ...] = ()

    @property
    def name(self) -> str:
        """The demo's folder name."""
        return self.path.name or self.path.absolute().name

    def describe_frame(self, index: int) -> str:
        """``frame 3 ('scan_0003.pcd')``: how messages name frame ``index``."""
        if 0 <= index < len(self.frame_files):
            files = self.frame_files[index]
            return f"frame {index} ('{files[-1].name}')"
        return f"frame {index}"

    def _error(self, index: int, reason: str) -> LabellingError:
        return LabellingError(f"demo '{self.name}', {self.describe_frame(index)}: {reason}")

    def read(self, index: int) -> RGBDFrame | PointCloud:
        """Frame ``index``: an :class:`~catmanip.io.RGBDFrame` with colour (recordings, PNG pairs) or an
        organized :class:`~catmanip.io.PointCloud` with colours (PCD), as
        :func:`catmanip.perception.observe_scene` takes it.

        Raises:
            LabellingError: An index out of range, or a frame that is missing, unreadable, corrupt, without
                colour, or of another size than the demo's (names the demo, the frame and the reason).
        """
        try:
            i = operator.index(index)
        except TypeError:
            raise LabellingError(
                f"demo '{self.name}': frame index: expected an integer, got {type(index).__name__}"
            ) from None
        if isinstance(index, bool) or not 0 <= i < self.num_frames:
            raise LabellingError(
                f"demo '{self.name}': frame index: expected 0..{self.num_frames - 1}, got {index!r}"
            )
        for f in self.frame_files[i] if i < len(self.frame_files) else ():
            if not f.is_file():
                raise self._error(i, f"missing file '{f}'")
        if self.kind == "pcd":
            return self._read_pcd(i)
        if self.kind in ("recording", "png_pairs"):
            return self._read_pair(i)
        raise LabellingError(f"demo '{self.name}': unknown source kind {self.kind!r}")

    def _read_pair(self, i: int) -> RGBDFrame:
        color_path, depth_path = self.frame_files[i]
        if self.intrinsics is None:
            raise LabellingError(f"demo '{self.name}': a {self.kind} source needs its intrinsics")
        try:
            depth = read_depth_png(depth_path)
            color = read_color_png(color_path)
        except CatmanipError as err:
            raise self._error(i, f"unreadable frame ({err})") from None
        if depth.shape != (self.intrinsics.height, self.intrinsics.width):
            raise self._error(
                i,
                f"the depth image '{depth_path.name}' is {depth.shape[1]}x{depth.shape[0]} pixels, the "
                f"camera.json is for {self.intrinsics.width}x{self.intrinsics.height}; every frame must "
                "match the demo's camera.json",
            )
        if color.shape[:2] != depth.shape:
            raise self._error(
                i,
                f"the colour image '{color_path.name}' is {color.shape[1]}x{color.shape[0]} pixels, its "
                f"depth image {depth.shape[1]}x{depth.shape[0]}; expected the same size",
            )
        return RGBDFrame(depth=depth, intrinsics=self.intrinsics, color=color)

    def _read_pcd(self, i: int) -> PointCloud:
        (path,) = self.frame_files[i]
        try:
            cloud = read_pcd(path)
        except CatmanipError as err:
            raise self._error(i, f"unreadable frame ({err})") from None
        return self._check_cloud(i, cloud)

    def _check_cloud(self, i: int, cloud: PointCloud) -> PointCloud:
        if not cloud.is_organized:
            raise self._error(
                i,
                f"an unorganized cloud ({cloud.width} points in one row); labelling needs organized "
                "clouds, which keep the sensor's pixel grid (HEIGHT > 1 in the PCD header)",
            )
        if self.image_size is not None and (cloud.height, cloud.width) != self.image_size:
            h, w = self.image_size
            raise self._error(
                i,
                f"a cloud of {cloud.width}x{cloud.height} points, but frame 0 is {w}x{h}; every frame of a "
                "demo must have the same size",
            )
        if cloud.colors is None:
            raise self._error(i, "no rgb or rgba field: labelling needs the colour of every point")
        return cloud


def demo_kind(path: str | Path) -> str | None:
    """Which kind of demonstration folder ``path`` looks like (by the names of its files, without reading
    them), or None. :func:`open_demo` checks it."""
    path = Path(path)
    if not path.is_dir():
        return None
    if (path / "camera.json").is_file() and (path / "depth").is_dir():
        return "recording"
    try:
        files = [p.name for p in path.iterdir() if p.is_file()]
    except OSError:
        return None
    if any(n.lower().endswith(".pcd") for n in files):
        return "pcd"
    if any(n.endswith((COLOR_SUFFIX, DEPTH_SUFFIX)) for n in files) or (
        "camera.json" in files and any(n.lower().endswith(".png") for n in files)
    ):
        return "png_pairs"
    return None


def open_demo(path: str | Path) -> DemoSource:
    """Opens a demonstration folder of any kind the module docstring describes.

    The layout is checked (camera.json, the frames' names and pairs; for PCD folders the first frame is
    read for its size); the frames themselves are read by :meth:`DemoSource.read`.

    Raises:
        LabellingError: The folder does not exist, is not a demonstration of any accepted kind (the message
            lists the kinds and what was found), or its layout is wrong (an unpaired or misnamed PNG, a
            missing or malformed camera.json, an unreadable first PCD).
    """
    path = Path(path)
    if not path.is_dir():
        what = "is a file, not a folder" if path.exists() else "does not exist"
        raise LabellingError(f"demo '{path}' {what}; expected {_ACCEPTED}")
    kind = demo_kind(path)
    if kind == "recording":
        return _open_recording(path)
    if kind == "pcd":
        return _open_pcd(path)
    if kind == "png_pairs":
        return _open_pairs(path)
    raise LabellingError(f"demo '{path}' is not a demonstration: expected {_ACCEPTED}; {_found(path)}")


def _found(path: Path) -> str:
    """What a folder that is no demonstration holds, for the message."""
    try:
        entries = sorted(path.iterdir(), key=lambda p: _natural_key(p.name))
    except OSError as err:
        return f"it cannot be listed ({err.strerror or err})"
    if not entries:
        return "it is empty"
    folders = [p for p in entries if p.is_dir()]
    if folders and any(demo_kind(p) is not None for p in folders):
        return (
            f"it holds folders of demonstrations ({_shown([p.name for p in folders])}): label them as a "
            "batch (catmanip.labelling.label_folder, or catmanip label)"
        )
    return f"found {_shown([p.name + ('/' if p.is_dir() else '') for p in entries])}"


def _open_recording(path: Path) -> DemoSource:
    try:
        rec = open_recording(path)
    except CatmanipError as err:
        raise LabellingError(
            f"demo '{path}': not a readable recording (expected camera.json with color/ and depth/ frames): "
            f"{err}"
        ) from None
    files = tuple(
        (path / "color" / frame_name(i), path / "depth" / frame_name(i)) for i in range(rec.num_frames)
    )
    return DemoSource(
        path=path,
        kind="recording",
        num_frames=rec.num_frames,
        recording=rec,
        intrinsics=rec.intrinsics,
        image_size=(rec.intrinsics.height, rec.intrinsics.width),
        frame_files=files,
    )


def _open_pairs(path: Path) -> DemoSource:
    names = sorted((p.name for p in path.iterdir() if p.is_file()), key=_natural_key)
    pngs = [n for n in names if n.lower().endswith(".png")]
    colors = {n[: -len(COLOR_SUFFIX)]: n for n in pngs if n.endswith(COLOR_SUFFIX)}
    depths = {n[: -len(DEPTH_SUFFIX)]: n for n in pngs if n.endswith(DEPTH_SUFFIX)}
    rule = f"frames must be pairs of PNGs named NAME{COLOR_SUFFIX} and NAME{DEPTH_SUFFIX}"
    misnamed = [n for n in pngs if not n.endswith((COLOR_SUFFIX, DEPTH_SUFFIX))]
    if misnamed:
        raise LabellingError(
            f"demo '{path}': {rule}; found {len(misnamed)} PNG files that follow no such name: "
            f"{_shown(misnamed)}; rename them (or move other images out of the folder)"
        )
    unpaired = [f"{n} (no {s}{COLOR_SUFFIX})" for s, n in depths.items() if s not in colors]
    unpaired += [f"{n} (no {s}{DEPTH_SUFFIX})" for s, n in colors.items() if s not in depths]
    if unpaired:
        raise LabellingError(f"demo '{path}': {rule}; unpaired: {_shown(sorted(unpaired, key=_natural_key))}")
    if not (path / "camera.json").is_file():
        raise LabellingError(
            f"demo '{path}': a folder of PNG pairs needs its camera.json (the intrinsics the depth images were "
            "taken with: width, height, fx, fy, cx, cy, depth_scale); none found"
        )
    try:
        intrinsics, _ = read_camera_json(path / "camera.json")
    except CatmanipError as err:
        raise LabellingError(f"demo '{path}': {err}") from None
    stems = sorted(colors, key=_natural_key)
    files = tuple((path / colors[s], path / depths[s]) for s in stems)
    return DemoSource(
        path=path,
        kind="png_pairs",
        num_frames=len(files),
        intrinsics=intrinsics,
        image_size=(intrinsics.height, intrinsics.width),
        frame_files=files,
    )


def _open_pcd(path: Path) -> DemoSource:
    entries = sorted(path.iterdir(), key=lambda p: _natural_key(p.name))
    pcds = [p for p in entries if p.is_file() and p.name.lower().endswith(".pcd")]
    pairs = [p.name for p in entries if p.is_file() and p.name.endswith((COLOR_SUFFIX, DEPTH_SUFFIX))]
    if pairs:
        raise LabellingError(
            f"demo '{path}' holds both PCD files and PNG pairs ({_shown(pairs)}); keep one kind of frame per "
            "demo folder"
        )
    source = DemoSource(path=path, kind="pcd", num_frames=len(pcds), frame_files=tuple((p,) for p in pcds))
    first = source._read_pcd(0)
    return DemoSource(
        path=path,
        kind="pcd",
        num_frames=len(pcds),
        image_size=(first.height, first.width),
        frame_files=source.frame_files,
    )
