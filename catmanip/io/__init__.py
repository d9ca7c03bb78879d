# SPDX-License-Identifier: BSD-3-Clause
"""Readers and writers of catmanip's file formats.

- ``camera.json``: :class:`CameraIntrinsics` (``width, height, fx, fy, cx, cy, depth_scale``; optional
  ``T_world_camera``); :data:`DEFAULT_INTRINSICS` is the default RealSense-like camera (640x480, fx = fy = 615,
  depth in millimetres).
- Images: 8-bit RGB PNG and 16-bit depth PNG (``depth_scale`` units per metre, 1000 for millimetres,
  0 = no measurement).
- Recordings: a folder of numbered colour and depth PNGs with camera.json (:mod:`catmanip.io.recording`).
- Simulator ground truth (``truth.json`` of simulated recordings, for evaluation only):
  :mod:`catmanip.io.truth`.
- Point clouds: PCD (ascii, binary, binary_compressed; XYZ or XYZRGBA) through PCL's pcl_io.
- Writing outputs (every command's): checks before the work, staged files renamed together, folder locks,
  markers of folders catmanip wrote: :mod:`catmanip.io.outputs`.
"""

from catmanip.io.camera import DEFAULT_INTRINSICS, CameraIntrinsics, read_camera_json, write_camera_json
from catmanip.io.images import (
    RGBDFrame,
    read_color_png,
    read_depth_png,
    read_rgbd,
    write_color_png,
    write_depth_png,
)
from catmanip.io.pcd import PointCloud, read_pcd, write_pcd
from catmanip.io.recording import Recording, RecordingWriter, open_recording

__all__ = [
    "DEFAULT_INTRINSICS",
    "CameraIntrinsics",
    "PointCloud",
    "RGBDFrame",
    "Recording",
    "RecordingWriter",
    "open_recording",
    "read_camera_json",
    "read_color_png",
    "read_depth_png",
    "read_pcd",
    "read_rgbd",
    "write_camera_json",
    "write_color_png",
    "write_depth_png",
    "write_pcd",
]
