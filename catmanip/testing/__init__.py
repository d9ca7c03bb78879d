# SPDX-License-Identifier: BSD-3-Clause
"""Helpers for catmanip's tests, examples and benchmarks: where the shared sensor data lives, colour masks,
and the analytic ray-caster of synthetic RGB-D frames (:mod:`catmanip.testing.synthetic`). No library
module imports this package (only the ``catmanip demo`` command, which is glue); the default camera is
:data:`catmanip.io.DEFAULT_INTRINSICS`."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

#: Folder of data shared beside the checkout (``../shared/data``); ``CATMANIP_SHARED_DATA`` overrides it.
SHARED_DATA = Path(
    os.environ.get("CATMANIP_SHARED_DATA", Path(__file__).resolve().parents[3] / "shared" / "data")
)
MILK_PCD = SHARED_DATA / "real" / "milk_cartoon_all_small_clorox.pcd"
MUG_PCD = SHARED_DATA / "real" / "table_scene_mug_stereo_textured.pcd"

__all__ = ["MILK_PCD", "MUG_PCD", "SHARED_DATA", "color_mask", "robot_link_color"]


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
