# SPDX-License-Identifier: BSD-3-Clause
"""Helpers for catmanip's tests, examples and benchmarks: where the shared sensor data lives and the
default synthetic camera. Nothing here is needed at run time."""

from __future__ import annotations

import os
from pathlib import Path

from catmanip import synthetic
from catmanip.io import CameraIntrinsics

#: Folder of data shared beside the checkout (``../shared/data``); ``CATMANIP_SHARED_DATA`` overrides it.
SHARED_DATA = Path(
    os.environ.get("CATMANIP_SHARED_DATA", Path(__file__).resolve().parents[2] / "shared" / "data")
)
MILK_PCD = SHARED_DATA / "real" / "milk_cartoon_all_small_clorox.pcd"
MUG_PCD = SHARED_DATA / "real" / "table_scene_mug_stereo_textured.pcd"

#: The synthetic RealSense-like camera: 640x480, fx = fy = 615, depth PNGs in millimetres.
INTRINSICS = CameraIntrinsics(
    width=synthetic.DEFAULT_WIDTH,
    height=synthetic.DEFAULT_HEIGHT,
    fx=synthetic.DEFAULT_FX,
    fy=synthetic.DEFAULT_FY,
    cx=synthetic.DEFAULT_CX,
    cy=synthetic.DEFAULT_CY,
    depth_scale=1000.0,
)

__all__ = ["INTRINSICS", "MILK_PCD", "MUG_PCD", "SHARED_DATA"]
