# SPDX-License-Identifier: BSD-3-Clause
"""Helpers for catmanip's tests, examples and benchmarks: where the shared sensor data lives and the
default synthetic camera. Nothing here is needed at run time."""

from __future__ import annotations

import os
from pathlib import Path

from catmanip import synthetic

#: Folder of data shared beside the checkout (``../shared/data``); ``CATMANIP_SHARED_DATA`` overrides it.
SHARED_DATA = Path(
    os.environ.get("CATMANIP_SHARED_DATA", Path(__file__).resolve().parents[2] / "shared" / "data")
)
MILK_PCD = SHARED_DATA / "real" / "milk_cartoon_all_small_clorox.pcd"
MUG_PCD = SHARED_DATA / "real" / "table_scene_mug_stereo_textured.pcd"

#: The synthetic RealSense-like camera: 640x480, fx = fy = 615, depth PNGs in millimetres.
INTRINSICS = synthetic.default_intrinsics()

__all__ = ["INTRINSICS", "MILK_PCD", "MUG_PCD", "SHARED_DATA"]
