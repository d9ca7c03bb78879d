# SPDX-License-Identifier: BSD-3-Clause
"""PCD point clouds through PCL's pcl_io (the C++ core)."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from catmanip._native import native
from catmanip.exceptions import DataFileError, InputError, PerceptionError

PCD_FORMATS = ("ascii", "binary", "binary_compressed")


@dataclass(frozen=True, eq=False)
class PointCloud:
    """A point cloud as read from a PCD file.

    Attributes:
        points: (H, W, 3) float32 metres in the sensor frame, NaN where invalid; H == 1 for an unorganized
            cloud.
        colors: (H, W, 3) uint8 RGB, or None.
    """

    points: np.ndarray
    colors: np.ndarray | None = None

    @property
    def is_organized(self) -> bool:
        """True when the cloud keeps the sensor's pixel grid (height > 1)."""
        return self.points.shape[0] > 1

    @property
    def height(self) -> int:
        return int(self.points.shape[0])

    @property
    def width(self) -> int:
        return int(self.points.shape[1])


def _path(path: object) -> Path:
    """``path`` as a Path, or InputError for what is not a file name (a number, bytes, a NUL character)."""
    name = os.fspath(path) if isinstance(path, str | os.PathLike) else None
    if not isinstance(name, str):
        raise InputError(f"path: expected a file path (str or os.PathLike), got {type(path).__name__}")
    if "\x00" in name:
        raise InputError(f"path: expected a file path, got one with a NUL character: {name!r}")
    return Path(name)


def read_pcd(path: str | Path) -> PointCloud:
    """Reads a PCD file (ascii, binary or binary_compressed; x y z with optional rgb/rgba).

    Raises:
        DataFileError: missing, unreadable, truncated or malformed file.
        InputError: ``path`` is not a file path.
    """
    path = _path(path)
    if not path.is_file():
        raise DataFileError(f"PCD file '{path}' does not exist")
    try:
        points, colors = native.read_pcd(str(path))
    except PerceptionError as err:
        raise DataFileError(str(err)) from None
    points.setflags(write=False)
    if colors is not None:
        colors.setflags(write=False)
    return PointCloud(points=points, colors=colors)


def write_pcd(
    path: str | Path,
    points: np.ndarray,
    colors: np.ndarray | None = None,
    *,
    format: str = "binary_compressed",
) -> None:
    """Writes points ((N, 3) or organized (H, W, 3) float32) and optional uint8 colours as PCD.

    Args:
        path: Output file.
        points: (N, 3) or (H, W, 3) float32, metres; NaN rows are kept (organized clouds need them).
        colors: None or uint8 RGB with one row per point; written as XYZRGBA with alpha 255.
        format: One of ``ascii``, ``binary``, ``binary_compressed``.
    """
    path = _path(path)
    if not isinstance(format, str) or format not in PCD_FORMATS:
        raise InputError(f"format: expected one of {PCD_FORMATS}, got {format!r}")
    try:
        native.write_pcd(str(path), points, colors, format)
    except PerceptionError as err:
        raise DataFileError(str(err)) from None
