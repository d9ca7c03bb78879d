# SPDX-License-Identifier: BSD-3-Clause
"""Pinhole camera intrinsics, the default camera and ``camera.json``."""

from __future__ import annotations

import json
import math
import numbers
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from catmanip._checks import check_json_numbers, json_kind
from catmanip.exceptions import DataFileError, InputError

_KEYS = ("width", "height", "fx", "fy", "cx", "cy")
_EXPECTED = {
    "width": "a positive integer (pixels)",
    "height": "a positive integer (pixels)",
    "fx": "a number > 0 (pixels)",
    "fy": "a number > 0 (pixels)",
    "cx": "a number (pixels)",
    "cy": "a number (pixels)",
    "depth_scale": "a number > 0 (depth units per metre, 1000 for millimetres)",
}


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics, OpenCV convention (x right, y down, z forward; pixel centres at integers).

    Attributes:
        width: Image width in pixels.
        height: Image height in pixels.
        fx: Focal length along u (columns), pixels.
        fy: Focal length along v (rows), pixels.
        cx: Principal point u, pixels.
        cy: Principal point v, pixels.
        depth_scale: Units of the 16-bit depth PNG per metre (1000 for millimetres).
    """

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    depth_scale: float = 1000.0

    def __post_init__(self) -> None:
        for key in ("width", "height"):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
                raise InputError(f"CameraIntrinsics.{key}: expected a positive integer, got {value!r}")
            object.__setattr__(self, key, int(value))
        for key in ("fx", "fy", "cx", "cy", "depth_scale"):
            value = getattr(self, key)
            # A boolean or a string is not a number here (float(True) is 1.0, float("615") 615.0).
            if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Real):
                raise InputError(f"CameraIntrinsics.{key}: expected a number, got {value!r}")
            number = float(value)
            if not math.isfinite(number) or (key in ("fx", "fy", "depth_scale") and number <= 0.0):
                raise InputError(
                    f"CameraIntrinsics.{key}: expected a finite {'positive ' if key in ('fx', 'fy', 'depth_scale') else ''}number, got {value!r}"
                )
            object.__setattr__(self, key, number)

    @property
    def K(self) -> np.ndarray:
        """(3, 3) float64 camera matrix."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    def check_image(self, shape: tuple[int, ...], what: str = "image") -> None:
        """Raises InputError unless an image of ``shape`` (H, W, ...) matches width and height."""
        if len(shape) < 2 or shape[0] != self.height or shape[1] != self.width:
            raise InputError(
                f"{what}: the intrinsics are for {self.width}x{self.height} (width x height) images, got an "
                f"image of shape {tuple(shape)}; use the camera.json recorded with this image"
            )

    def to_dict(self) -> dict[str, float | int]:
        """The ``camera.json`` keys."""
        return {key: getattr(self, key) for key in (*_KEYS, "depth_scale")}

    @classmethod
    def from_dict(cls, data: dict) -> CameraIntrinsics:
        """Builds intrinsics from a ``camera.json``-style mapping (``depth_scale`` defaults to 1000).

        Every value must be a JSON number of the right kind: ``width`` and ``height`` positive integers,
        ``fx``, ``fy`` and ``depth_scale`` finite numbers > 0, ``cx`` and ``cy`` finite numbers; a boolean or
        a string (``"fx": "615"``) is refused, naming the key.
        """
        if not isinstance(data, dict):
            raise InputError(
                f"camera: expected a JSON object with keys {list(_KEYS)}, got {type(data).__name__}"
            )
        missing = [key for key in _KEYS if key not in data]
        if missing:
            raise InputError(f"camera: expected keys {list(_KEYS)} (+ depth_scale), missing {missing}")
        values = {key: data[key] for key in _KEYS} | {"depth_scale": data.get("depth_scale", 1000.0)}
        for key, value in values.items():
            expected = _EXPECTED[key]
            kind_ok = isinstance(value, int) if key in ("width", "height") else isinstance(value, int | float)
            if isinstance(value, bool) or not kind_ok:
                raise InputError(f'camera: "{key}": expected {expected}, got {json_kind(value)}')
        return cls(**values)


DEFAULT_INTRINSICS = CameraIntrinsics(
    width=640, height=480, fx=615.0, fy=615.0, cx=319.5, cy=239.5, depth_scale=1000.0
)
"""The default camera, close to a RealSense D435's colour stream at 640x480: fx = fy = 615 pixels, the
principal point at the image centre (319.5, 239.5), depth PNGs in millimetres (``depth_scale`` 1000). The
simulated world renders with it unless given other intrinsics, and the synthetic test frames use it."""


def read_camera_json(path: str | Path) -> tuple[CameraIntrinsics, np.ndarray | None]:
    """Reads ``camera.json``.

    Returns:
        The intrinsics and ``T_world_camera`` ((4, 4) float64) if the file has one, else None.

    Raises:
        DataFileError: the file is missing or not valid JSON, or a key is missing or wrong.
    """
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise DataFileError(
            f"camera file '{path}' does not exist; expected the camera.json (intrinsics) recorded with the images"
        ) from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise DataFileError(f"camera file '{path}' is not readable JSON ({err})") from None
    try:
        intrinsics = CameraIntrinsics.from_dict(data)
    except InputError as err:
        raise DataFileError(f"camera file '{path}': {err}") from None
    pose = data.get("T_world_camera")
    if pose is None:
        return intrinsics, None
    try:
        check_json_numbers(pose, "T_world_camera")
        T = np.asarray(pose, dtype=np.float64)
    except (InputError, ValueError) as err:
        raise DataFileError(
            f"camera file '{path}': expected T_world_camera as a 4x4 matrix ({err})"
        ) from None
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise DataFileError(
            f"camera file '{path}': expected T_world_camera as a 4x4 matrix, got shape {T.shape}"
        )
    return intrinsics, T


def write_camera_json(
    path: str | Path, intrinsics: CameraIntrinsics, T_world_camera: np.ndarray | None = None
) -> None:
    """Writes ``camera.json`` (intrinsics and, if given, the (4, 4) ``T_world_camera``)."""
    data: dict = intrinsics.to_dict()
    if T_world_camera is not None:
        T = np.asarray(T_world_camera, dtype=np.float64)
        if T.shape != (4, 4):
            raise InputError(f"T_world_camera: expected shape (4, 4), got {T.shape}")
        data["T_world_camera"] = T.tolist()
    Path(path).write_text(json.dumps(data, indent=2) + "\n")
