# SPDX-License-Identifier: BSD-3-Clause
"""One call for a whole frame: cloud -> support plane -> objects -> PCA frames (:func:`observe_scene`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from catmanip._native import native
from catmanip.exceptions import InputError
from catmanip.io.images import RGBDFrame
from catmanip.io.pcd import PointCloud
from catmanip.perception.core import (
    PlaneFit,
    _frozen,
    _pca_params,
    _plane_params,
    _segmentation_params,
    depth_to_cloud,
)


@dataclass(frozen=True)
class SceneParams:
    """Parameters of :func:`observe_scene` (metres and points; see the stage functions for each)."""

    distance_threshold: float = 0.01
    max_iterations: int = 200
    seed: int = 0
    plane_axis: tuple[float, float, float] | None = None
    eps_angle: float = 0.2
    min_inlier_fraction: float = 0.1
    max_samples: int = 5000
    min_height: float = 0.01
    max_height: float = 1.0
    cluster_tolerance: float = 0.025
    min_points: int = 200
    max_points: int = 10_000_000
    max_extent: float = 1.0
    max_depth: float = math.inf
    max_pixel_gap: int = 2
    bridge_radius: int = 6
    skew_threshold: float = 0.15
    up_threshold: float = 0.5
    view_threshold: float = 0.25

    def to_native(self) -> native.SceneParams:
        """The C++ parameter struct."""
        p = native.SceneParams()
        p.plane = _plane_params(
            self.distance_threshold,
            self.max_iterations,
            self.seed,
            self.plane_axis,
            self.eps_angle,
            self.min_inlier_fraction,
            self.max_samples,
        )
        p.segmentation = _segmentation_params(
            self.min_height,
            self.max_height,
            self.cluster_tolerance,
            self.min_points,
            self.max_points,
            self.max_extent,
            self.max_depth,
            self.max_pixel_gap,
            self.bridge_radius,
        )
        p.pca = _pca_params(None, self.skew_threshold, self.up_threshold, self.view_threshold)
        return p


@dataclass(frozen=True, eq=False)
class ObjectObservation:
    """One segmented object of a frame.

    Attributes:
        id: Index in :attr:`SceneObservation.objects` (and label value).
        points: (N, 3) float32 points, metres, camera frame.
        colors: (N, 3) uint8 RGB, or None.
        pixel_indices: (N,) int32 row-major pixel (or point) indices into the input, increasing.
        T_camera_object: (4, 4) float64 PCA frame (origin = centroid; see catmanip.perception.pca_frame).
        eigenvalues: (3,) PCA variances (m^2), decreasing.
        extents: (3,) size along the PCA axes (metres).
        box_center: (3,) centre of the PCA bounding box in the object frame (metres).
        min_height: Lowest point above the support plane (metres).
        max_height: Highest point above the support plane (metres).
        bbox: (u_min, v_min, u_max, v_max) inclusive pixel box, or None for unorganized input.
        image_size: (width, height) of the organized input, or None.
        crop: RGB image crop of ``bbox``, (v_max-v_min+1, u_max-u_min+1, 3) uint8, or None.
    """

    id: int
    points: np.ndarray
    colors: np.ndarray | None
    pixel_indices: np.ndarray
    T_camera_object: np.ndarray
    eigenvalues: np.ndarray
    extents: np.ndarray
    box_center: np.ndarray
    min_height: float
    max_height: float
    bbox: tuple[int, int, int, int] | None = None
    image_size: tuple[int, int] | None = None
    crop: np.ndarray | None = None

    @property
    def mask(self) -> np.ndarray | None:
        """(H, W) bool pixel mask of the object (organized input), else None. Built on each access."""
        if self.image_size is None:
            return None
        width, height = self.image_size
        mask = np.zeros(width * height, dtype=bool)
        mask[self.pixel_indices] = True
        return mask.reshape(height, width)

    @property
    def centroid(self) -> np.ndarray:
        """(3,) centroid in the camera frame, metres."""
        return self.T_camera_object[:3, 3]

    @property
    def num_points(self) -> int:
        return int(self.points.shape[0])

    def to_json_dict(self) -> dict[str, Any]:
        """JSON-ready summary (camera frame, metres)."""
        return {
            "id": self.id,
            "num_points": self.num_points,
            "centroid": self.centroid.tolist(),
            "T_camera_object": self.T_camera_object.tolist(),
            "extents": self.extents.tolist(),
            "eigenvalues": self.eigenvalues.tolist(),
            "bbox": list(self.bbox) if self.bbox is not None else None,
            "min_height": self.min_height,
            "max_height": self.max_height,
        }


@dataclass(frozen=True, eq=False)
class SceneObservation:
    """A segmented frame: the support plane and the objects on it.

    Attributes:
        plane: The support plane (normal toward the camera).
        objects: The objects, ``objects[i].id == i``.
        labels: int32 labels per pixel ((H, W)) or point ((N,)); -1 for plane and background.
        image_size: (width, height) of organized input, None otherwise.
        timings_ms: Milliseconds per stage ("plane", "segmentation", "frames", "total").
    """

    plane: PlaneFit
    objects: tuple[ObjectObservation, ...]
    labels: np.ndarray
    image_size: tuple[int, int] | None
    timings_ms: dict[str, float] = field(default_factory=dict)

    def to_json_dict(self) -> dict[str, Any]:
        """``{"plane", "num_plane_inliers", "objects": [...], "timings_ms"}``, camera frame, metres."""
        return {
            "plane": self.plane.coefficients.tolist(),
            "num_plane_inliers": self.plane.num_inliers,
            "image_size": list(self.image_size) if self.image_size else None,
            "objects": [o.to_json_dict() for o in self.objects],
            "timings_ms": dict(self.timings_ms),
        }


def _as_cloud(source: object, colors: np.ndarray | None) -> tuple[np.ndarray, np.ndarray | None]:
    if isinstance(source, RGBDFrame):
        if colors is not None:
            raise InputError("colors: an RGBDFrame carries its own colour image; pass colors=None")
        return depth_to_cloud(source.depth, source.intrinsics), source.color
    if isinstance(source, PointCloud):
        if colors is not None:
            raise InputError("colors: a PointCloud carries its own colours; pass colors=None")
        return source.points, source.colors
    if isinstance(source, np.ndarray):
        return source, colors
    raise InputError(
        f"source: expected an RGBDFrame, a PointCloud or a float32 (H, W, 3) / (N, 3) array, got {type(source).__name__}"
    )


def observe_scene(
    source: RGBDFrame | PointCloud | np.ndarray,
    colors: np.ndarray | None = None,
    *,
    params: SceneParams | None = None,
) -> SceneObservation:
    """Segments one frame into its support plane and the objects on it, each with its PCA frame.

    Args:
        source: An :class:`~catmanip.io.RGBDFrame` (depth + intrinsics + optional colour), a
            :class:`~catmanip.io.PointCloud` (e.g. from an organized PCD), or points: (H, W, 3) organized or
            (N, 3) unorganized float32 in metres, camera frame, NaN for invalid pixels.
        colors: With an array ``source`` only: uint8 RGB of the same leading shape, or None.
        params: Thresholds of the stages; defaults suit a RealSense/Kinect-like sensor at 0.4-2 m.

    Returns:
        The :class:`SceneObservation`; a frame without objects gives an empty ``objects`` tuple.

    Raises:
        PerceptionError: no support plane in view.
        InputError: bad array shapes or dtypes, or bad parameters.
    """
    params = params or SceneParams()
    if not isinstance(params, SceneParams):
        raise InputError(f"params: expected a SceneParams, got {type(params).__name__}")
    points, cols = _as_cloud(source, colors)
    if cols is not None:
        if not isinstance(cols, np.ndarray) or cols.dtype != np.uint8 or cols.shape != points.shape:
            raise InputError(
                f"colors: expected a uint8 array of shape {getattr(points, 'shape', None)}, got "
                f"{getattr(cols, 'dtype', type(cols).__name__)} {getattr(cols, 'shape', '')}"
            )
    raw = native.segment_scene(points, params.to_native())
    organized = points.ndim == 3
    flat = points.reshape(-1, 3)
    flat_colors = cols.reshape(-1, 3) if cols is not None else None
    height, width = (points.shape[0], points.shape[1]) if organized else (1, points.shape[0])
    objects = []
    for i, o in enumerate(raw["objects"]):
        idx = _frozen(o["indices"])
        bbox: tuple[int, int, int, int] | None = None
        crop = None
        if organized:
            u0, v0, u1, v1 = (int(v) for v in o["bbox"])
            bbox = (u0, v0, u1, v1)
        if bbox is not None and cols is not None:
            crop = _frozen(np.ascontiguousarray(cols[v0 : v1 + 1, u0 : u1 + 1]))
        objects.append(
            ObjectObservation(
                id=i,
                points=_frozen(np.ascontiguousarray(flat[idx])),
                colors=_frozen(np.ascontiguousarray(flat_colors[idx])) if flat_colors is not None else None,
                pixel_indices=idx,
                T_camera_object=_frozen(np.asarray(o["T_camera_object"])),
                eigenvalues=_frozen(np.asarray(o["eigenvalues"])),
                extents=_frozen(np.asarray(o["extents"])),
                box_center=_frozen(np.asarray(o["box_center"])),
                min_height=float(o["min_height"]),
                max_height=float(o["max_height"]),
                bbox=bbox,
                image_size=(width, height) if organized else None,
                crop=crop,
            )
        )
    plane = PlaneFit(
        _frozen(np.asarray(raw["plane"])),
        _frozen(raw["plane_inliers"]),
        int(raw["num_plane_inliers"]),
        float(raw["plane_rms"]),
    )
    return SceneObservation(
        plane=plane,
        objects=tuple(objects),
        labels=_frozen(raw["labels"]),
        image_size=(width, height) if organized else None,
        timings_ms={k: float(v) for k, v in raw["timings_ms"].items()},
    )
