# SPDX-License-Identifier: BSD-3-Clause
"""Render a synthetic RGB-D frame, write it as PNGs + camera.json, read it back and segment it: the path a
RealSense recording takes through catmanip.

Usage: python examples/synthetic_frame_to_objects.py [OUT_DIR]
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

from catmanip.io import DEFAULT_INTRINSICS, read_rgbd, write_camera_json, write_color_png, write_depth_png
from catmanip.perception import observe_scene, resample
from catmanip.testing import synthetic

SEED = 3
NUM_OBJECTS = 4
POINTS_PER_OBJECT = 512  # the fixed size a point-cloud network takes


def main(out: Path) -> int:
    scene = synthetic.default_scene(seed=SEED, num_objects=NUM_OBJECTS)
    frame = synthetic.render(scene, noise_std=0.002, seed=SEED)
    (out / "depth").mkdir(parents=True, exist_ok=True)
    (out / "color").mkdir(parents=True, exist_ok=True)
    write_depth_png(out / "depth" / "000000.png", np.round(frame.depth * 1000).astype(np.uint16))
    write_color_png(out / "color" / "000000.png", frame.color)
    write_camera_json(out / "camera.json", DEFAULT_INTRINSICS, np.linalg.inv(scene.T_camera_table))

    rgbd = read_rgbd(out / "depth" / "000000.png", out / "camera.json", out / "color" / "000000.png")
    obs = observe_scene(rgbd)
    print(f"{len(obs.objects)} of {NUM_OBJECTS} objects found in {obs.timings_ms['total']:.1f} ms")
    for o in obs.objects:
        fixed = resample(o.points, POINTS_PER_OBJECT)
        print(
            f"  object {o.id}: extents {np.round(o.extents, 3)} m, crop {o.crop.shape}, "
            f"resampled to {fixed.shape}"
        )
    return 0 if len(obs.objects) == NUM_OBJECTS else 1


if __name__ == "__main__":
    if len(sys.argv) > 1:
        raise SystemExit(main(Path(sys.argv[1])))
    with tempfile.TemporaryDirectory() as tmp:
        raise SystemExit(main(Path(tmp)))
