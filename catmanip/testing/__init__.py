# SPDX-License-Identifier: BSD-3-Clause
"""Helpers for catmanip's tests, examples and benchmarks: where the shared sensor data lives, colour masks,
and the analytic ray-caster of synthetic RGB-D frames (:mod:`catmanip.testing.synthetic`). No library
module imports this package (only the ``catmanip demo`` command, which is glue); the default camera is
:data:`catmanip.io.DEFAULT_INTRINSICS`."""

from __future__ import annotations

import math
import os
import re
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from catmanip.io.camera import CameraIntrinsics

#: Folder of data shared beside the checkout (``../shared/data``); ``CATMANIP_SHARED_DATA`` overrides it.
SHARED_DATA = Path(
    os.environ.get("CATMANIP_SHARED_DATA", Path(__file__).resolve().parents[3] / "shared" / "data")
)
MILK_PCD = SHARED_DATA / "real" / "milk_cartoon_all_small_clorox.pcd"
MUG_PCD = SHARED_DATA / "real" / "table_scene_mug_stereo_textured.pcd"

__all__ = [
    "MILK_PCD",
    "MUG_PCD",
    "SHARED_DATA",
    "color_mask",
    "depth_points",
    "learning_data",
    "planar_pose",
    "positive",
    "result_line",
    "robot_link_color",
]


def planar_pose(x: float = 0.0, y: float = 0.0, z: float = 0.0, yaw: float = 0.0) -> np.ndarray:
    """(4, 4) float64 pose at ``(x, y, z)`` (metres) turned by ``yaw`` radians about z."""
    T = np.eye(4)
    c, s = math.cos(yaw), math.sin(yaw)
    T[:2, :2] = [[c, -s], [s, c]]
    T[:3, 3] = [x, y, z]
    return T


def depth_points(depth: np.ndarray, intrinsics: CameraIntrinsics) -> np.ndarray:
    """Camera-frame points of a depth image by the pinhole formula in numpy (a reference independent of
    :func:`catmanip.perception.depth_to_cloud`).

    Args:
        depth: (H, W) depth in metres (camera z), any float dtype; 0 or less where there is no surface.
        intrinsics: The camera of the image.

    Returns:
        (H, W, 3) float64 points, metres, camera frame (x right, y down, z forward); NaN where depth <= 0.
    """
    k = intrinsics
    v, u = np.mgrid[0 : depth.shape[0], 0 : depth.shape[1]]
    z = np.asarray(depth, dtype=np.float64)
    pts = np.stack([(u - k.cx) / k.fx * z, (v - k.cy) / k.fy * z, z], axis=-1)
    pts[z <= 0] = np.nan
    return pts


def result_line(lines: list[str], pattern: str) -> re.Match[str]:
    """The match of ``pattern`` in the one line of a benchmark's ``RESULT`` ``lines`` that has it (asserts
    that exactly one has)."""
    hits = [m for m in (re.search(pattern, ln) for ln in lines) if m]
    assert len(hits) == 1, f"expected one RESULT line matching {pattern!r}, got {len(hits)}:\n" + "\n".join(
        lines
    )
    return hits[0]


def positive(text: str) -> float:
    """``text`` as a float, asserting that it is finite and > 0 (a time or a rate a benchmark printed)."""
    v = float(text)
    assert math.isfinite(v) and v > 0, text
    return v


def robot_link_color(urdf_path: str | Path) -> np.ndarray:
    """The RGB (0..255, float) of the first orange material of a URDF (the iiwa14's links)."""
    import xml.etree.ElementTree as ET

    for color in ET.parse(urdf_path).iter("color"):
        rgba = [float(v) for v in (color.get("rgba") or "").split()]
        if len(rgba) == 4 and rgba[0] > 0.8 and rgba[2] < 0.3:
            return np.array(rgba[:3]) * 255.0
    raise AssertionError(f"no orange material in {urdf_path}")


def color_mask(image: np.ndarray, rgb: np.ndarray) -> np.ndarray:
    """(H, W) bool: pixels of ``image`` (H, W, 3) whose colour is ``rgb`` up to Lambert shading (the same
    direction of the RGB vector, bright enough, red above green as for orange)."""
    img = np.asarray(image, dtype=np.float64)[..., :3]
    norm = np.linalg.norm(img, axis=-1)
    cos = (img @ rgb) / np.maximum(norm * np.linalg.norm(rgb), 1e-9)
    return (cos > 0.985) & (norm > 80) & (img[..., 0] > img[..., 1] + 40)


def learning_data(root: str | Path, *, seed: int, task: str = "pour", demos: int = 3, scenes: int = 2,
                  points: int = 64) -> dict[str, Path]:  # fmt: skip
    """A tiny learning dataset made with the commands themselves under ``root``: ``demos`` generated and
    labelled (``points`` a record) demonstrations and ``scenes`` test scenes of ``task``. Returns the folders
    ``{"demos", "scenes", "labels"}``.

    Raises:
        RuntimeError: a command failed (its exit status).
    """
    from catmanip.cli import main

    root = Path(root)
    out = {"demos": root / "demos", "scenes": root / "scenes", "labels": root / "labels"}
    for split, count, folder in (("train", demos, out["demos"]), ("test", scenes, out["scenes"])):
        args = ["generate", "--task", task, "--split", split, "--count", str(count), "--seed", str(seed)]
        if main([*args, "--out", str(folder), "--quiet"]) != 0:
            raise RuntimeError(f"learning_data: catmanip generate --split {split} failed")
    if (
        main(["label", str(out["demos"]), "--out", str(out["labels"]), "--points", str(points), "--quiet"])
        != 0
    ):
        raise RuntimeError("learning_data: catmanip label failed")
    return out
