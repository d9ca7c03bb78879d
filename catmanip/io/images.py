# SPDX-License-Identifier: BSD-3-Clause
"""Colour and depth PNGs (OpenCV)."""

from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

import numpy as np

from catmanip.exceptions import DataFileError, InputError
from catmanip.io.camera import CameraIntrinsics, read_camera_json


def _cv2() -> ModuleType:
    """OpenCV, imported on first use: importing cv2 rewrites the process's LD_LIBRARY_PATH, which merely
    importing catmanip must not do."""
    import cv2

    return cv2


@dataclass(frozen=True, eq=False)
class RGBDFrame:
    """One RGB-D frame as a camera gives it.

    Attributes:
        depth: (H, W) uint16 in ``intrinsics.depth_scale`` units per metre (0 = invalid), or float32 metres.
        intrinsics: The camera model; its size matches the images.
        color: (H, W, 3) uint8 RGB, or None.
    """

    depth: np.ndarray
    intrinsics: CameraIntrinsics
    color: np.ndarray | None = None

    def __post_init__(self) -> None:
        if (
            not isinstance(self.depth, np.ndarray)
            or self.depth.ndim != 2
            or self.depth.dtype not in (np.uint16, np.float32)
        ):
            raise InputError(
                f"RGBDFrame.depth: expected a (H, W) uint16 or float32 array, got {_describe(self.depth)}"
            )
        self.intrinsics.check_image(self.depth.shape, "depth")
        if self.color is not None:
            if (
                not isinstance(self.color, np.ndarray)
                or self.color.shape != (*self.depth.shape, 3)
                or self.color.dtype != np.uint8
            ):
                raise InputError(
                    f"RGBDFrame.color: expected a uint8 array of shape {(*self.depth.shape, 3)}, got {_describe(self.color)}"
                )


def _describe(a: object) -> str:
    if isinstance(a, np.ndarray):
        return f"array of dtype {a.dtype} and shape {a.shape}"
    return type(a).__name__


#: The first eight bytes of every PNG file.
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def _check_png(data: bytes, path: Path, what: str) -> None:
    """Raises DataFileError unless ``data`` (a file's bytes), where it starts as a PNG, is a whole one: its
    chunks complete, their CRCs right, IHDR first, image data (IDAT) present, IEND last.

    libpng and OpenCV print their own complaints about a damaged PNG on stderr before ``imdecode`` returns
    None; checked here first, a damaged file is reported once, by its path. The CRCs catch a damaged byte
    anywhere; the compressed image data is not inflated here (that would decode every frame twice): data
    that is damaged under correct CRCs is left to libpng, and still ends as a DataFileError. Data that does
    not start with the PNG signature is left to OpenCV as before.
    """
    if not data.startswith(PNG_SIGNATURE):
        return

    def bad(why: str) -> DataFileError:
        return DataFileError(f"{what} '{path}' is not a readable PNG ({why})")

    pos, first, idat = len(PNG_SIGNATURE), True, False
    while True:
        if pos + 12 > len(data):
            raise bad(f"truncated at byte {len(data)}: no IEND chunk")
        length, raw_kind = struct.unpack(">I4s", data[pos : pos + 8])
        kind = raw_kind.decode("latin-1")
        end = pos + 12 + length
        if end > len(data):
            raise bad(f"truncated at byte {len(data)}: the {kind} chunk at byte {pos} is incomplete")
        crc = zlib.crc32(memoryview(data)[pos + 4 : end - 4])
        if crc != struct.unpack(">I", data[end - 4 : end])[0]:
            raise bad(f"the {kind} chunk at byte {pos} is damaged: its CRC does not match")
        if first and kind != "IHDR":
            raise bad(f"the first chunk is {kind!r}, not IHDR")
        first = False
        idat |= kind == "IDAT"
        if kind == "IEND":
            break
        pos = end
    if not idat:
        raise bad("its image data (IDAT) is missing or incomplete")


def _read(path: Path, flags: int, what: str) -> np.ndarray:
    if not path.is_file():
        raise DataFileError(f"{what} '{path}' does not exist")
    data = path.read_bytes()
    _check_png(data, path, what)
    cv2 = _cv2()
    image = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), flags) if data else None
    if image is None:
        raise DataFileError(f"{what} '{path}' is not a readable PNG (truncated or of another format)")
    return image


def read_depth_png(path: str | Path) -> np.ndarray:
    """Reads a 16-bit depth PNG as a (H, W) uint16 array (units of the camera's depth_scale)."""
    path = Path(path)
    depth = _read(path, _cv2().IMREAD_UNCHANGED, "depth image")
    if depth.ndim != 2 or depth.dtype != np.uint16:
        raise DataFileError(
            f"depth image '{path}': expected a single-channel 16-bit PNG, got {depth.dtype} with shape {depth.shape}"
        )
    return depth


def read_color_png(path: str | Path) -> np.ndarray:
    """Reads an 8-bit colour PNG as a (H, W, 3) uint8 RGB array."""
    path = Path(path)
    image = _read(path, _cv2().IMREAD_COLOR, "colour image")
    return _cv2().cvtColor(image, _cv2().COLOR_BGR2RGB)


def write_depth_png(path: str | Path, depth: np.ndarray) -> None:
    """Writes a (H, W) uint16 depth array as a 16-bit PNG."""
    if not isinstance(depth, np.ndarray) or depth.ndim != 2 or depth.dtype != np.uint16:
        raise InputError(f"depth: expected a (H, W) uint16 array, got {_describe(depth)}")
    if not _cv2().imwrite(str(path), depth):
        raise DataFileError(f"cannot write '{path}' (check that the folder exists)")


def write_color_png(path: str | Path, color: np.ndarray) -> None:
    """Writes a (H, W, 3) uint8 RGB array as an 8-bit PNG."""
    if not isinstance(color, np.ndarray) or color.ndim != 3 or color.shape[2] != 3 or color.dtype != np.uint8:
        raise InputError(f"color: expected a (H, W, 3) uint8 array, got {_describe(color)}")
    if not _cv2().imwrite(str(path), np.ascontiguousarray(color[:, :, ::-1])):
        raise DataFileError(f"cannot write '{path}' (check that the folder exists)")


def read_rgbd(
    depth_path: str | Path, camera_path: str | Path, color_path: str | Path | None = None
) -> RGBDFrame:
    """Reads a depth PNG, its ``camera.json`` and optionally a colour PNG into an :class:`RGBDFrame`."""
    intrinsics, _ = read_camera_json(camera_path)
    depth = read_depth_png(depth_path)
    color = read_color_png(color_path) if color_path is not None else None
    intrinsics.check_image(depth.shape, f"depth image '{depth_path}' with camera file '{camera_path}'")
    if color is not None and color.shape[:2] != depth.shape:
        raise InputError(
            f"colour image '{color_path}' is {color.shape[1]}x{color.shape[0]}, depth is "
            f"{depth.shape[1]}x{depth.shape[0]}; expected the same size"
        )
    return RGBDFrame(depth=depth, intrinsics=intrinsics, color=color)
