# SPDX-License-Identifier: BSD-3-Clause
"""The Python face of catmanip's C++ perception core (PCL + Eigen).

Every function takes C-contiguous float32 points, ``(N, 3)`` or organized ``(H, W, 3)`` with NaN for
invalid pixels, in metres in the sensor (camera) frame, and raises :class:`catmanip.InputError` for a
wrong shape, dtype or value and :class:`catmanip.PerceptionError` when a result cannot be found. The long
calls (kNN, farthest point sampling, voxel grid, segmentation, :func:`observe_scene`) release the GIL and
stop with ``KeyboardInterrupt`` on Ctrl-C.

Stages: :func:`depth_to_cloud` -> :func:`fit_plane` -> :func:`segment_objects` -> :func:`pca_frame`;
:func:`observe_scene` runs them all on one frame and returns a :class:`SceneObservation`.
"""

from catmanip.perception.core import (
    KnnResult,
    PcaFrame,
    PlaneFit,
    VoxelGridResult,
    depth_to_cloud,
    euclidean_clusters,
    farthest_point_sampling,
    fit_plane,
    knn,
    pca_frame,
    random_sampling,
    resample,
    segment_objects,
    voxel_grid,
)
from catmanip.perception.scene import ObjectObservation, SceneObservation, SceneParams, observe_scene

__all__ = [
    "KnnResult",
    "ObjectObservation",
    "PcaFrame",
    "PlaneFit",
    "SceneObservation",
    "SceneParams",
    "VoxelGridResult",
    "depth_to_cloud",
    "euclidean_clusters",
    "farthest_point_sampling",
    "fit_plane",
    "knn",
    "observe_scene",
    "pca_frame",
    "random_sampling",
    "resample",
    "segment_objects",
    "voxel_grid",
]
