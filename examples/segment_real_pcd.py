# SPDX-License-Identifier: BSD-3-Clause
"""Segment a real organized PCD (a Kinect frame from PCL's test data) into the floor and the objects on it,
and print each object's PCA frame.

Usage: python examples/segment_real_pcd.py [FRAME.pcd]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from catmanip.io import read_pcd
from catmanip.perception import SceneParams, observe_scene
from catmanip.testing import MILK_PCD

# Only the near workspace: the far carpet and the chair beyond 1.4 m are not what we manipulate.
MAX_DEPTH = 1.4


def main(path: Path) -> int:
    if not path.is_file():
        print(f"no frame at {path}; pass a PCD file (the shared data folder is absent)")
        return 0
    cloud = read_pcd(path)
    obs = observe_scene(cloud, params=SceneParams(max_depth=MAX_DEPTH))
    print(
        f"{path.name}: plane {np.round(obs.plane.coefficients, 3)}, {len(obs.objects)} objects, "
        f"{obs.timings_ms['total']:.1f} ms"
    )
    for o in obs.objects:
        x_axis = o.T_camera_object[:3, 0]
        print(
            f"  object {o.id}: {o.num_points} points, centroid {np.round(o.centroid, 3)}, "
            f"height {o.max_height:.3f} m, main axis {np.round(x_axis, 2)}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main(Path(sys.argv[1]) if len(sys.argv) > 1 else MILK_PCD))
