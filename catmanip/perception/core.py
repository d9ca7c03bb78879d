# SPDX-License-Identifier: BSD-3-Clause
"""Typed wrappers of the perception core's building blocks."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, NamedTuple

import numpy as np

from catmanip._native import native
from catmanip.exceptions import InputError
from catmanip.io.camera import CameraIntrinsics
from catmanip.perception._args import INT_MAX, integer, real

#: Largest ``count`` the samplers accept (the core's kMaxSampleCount, 2^28).
MAX_SAMPLE_COUNT = 2**28


def _frozen(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


def _vector3(v: object, name: str) -> np.ndarray | None:
    if v is None:
        return None
    try:
        a = np.asarray(v, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"{name}: expected a finite non-zero 3-vector, got {v!r}") from None
    if a.shape != (3,) or not np.all(np.isfinite(a)) or np.linalg.norm(a) < 1e-12:
        raise InputError(f"{name}: expected a finite non-zero 3-vector, got {v!r}")
    return a


def depth_to_cloud(
    depth: np.ndarray, intrinsics: CameraIntrinsics, *, min_depth: float = 0.0, max_depth: float = math.inf
) -> np.ndarray:
    """Back-projects a depth image into an organized cloud.

    Args:
        depth: (H, W) uint16 in ``intrinsics.depth_scale`` units per metre (0 = no measurement), or
            (H, W) float32 in metres (0, negative or non-finite = no measurement). C-contiguous.
        intrinsics: Pinhole model of the same size as the image.
        min_depth: Depths below this (metres) become invalid.
        max_depth: Depths above this (metres) become invalid.

    Returns:
        (H, W, 3) float32 points in the camera frame (metres), NaN where invalid.
    """
    if not isinstance(intrinsics, CameraIntrinsics):
        raise InputError(f"intrinsics: expected a CameraIntrinsics, got {type(intrinsics).__name__}")
    min_depth = real(min_depth, "min_depth", low=0.0, unit="metres")
    max_depth = real(max_depth, "max_depth", low=min_depth, low_open=True, finite=False, unit="metres")
    scale = intrinsics.depth_scale if isinstance(depth, np.ndarray) and depth.dtype == np.uint16 else 1.0
    k = intrinsics
    return native.depth_to_cloud(
        depth, k.width, k.height, k.fx, k.fy, k.cx, k.cy, scale, min_depth, min(max_depth, 1e9)
    )


class VoxelGridResult(NamedTuple):
    """Output of :func:`voxel_grid`: (M, 3) float32 centroids and (M, 3) uint8 mean colours or None."""

    points: np.ndarray
    colors: np.ndarray | None


def voxel_grid(points: np.ndarray, leaf_size: float, colors: np.ndarray | None = None) -> VoxelGridResult:
    """Voxel-grid filter: one centroid (and mean colour) per occupied cubic voxel of edge ``leaf_size``.

    Args:
        points: (N, 3) or (H, W, 3) float32, metres; NaN points are skipped.
        leaf_size: Voxel edge in metres, > 0.
        colors: None or uint8 RGB, one row per point.

    Returns:
        Points and colours in the order in which each voxel's first point appears.
    """
    pts, cols = native.voxel_grid(
        points, colors, real(leaf_size, "leaf_size", low=0.0, low_open=True, unit="metres")
    )
    return VoxelGridResult(pts, cols)


@dataclass(frozen=True, eq=False)
class PlaneFit:
    """A support plane.

    Attributes:
        coefficients: (4,) float64 (a, b, c, d), a*x + b*y + c*z + d = 0, unit normal toward the sensor.
        inliers: bool mask of the input's shape without the last axis ((N,) or (H, W)).
        num_inliers: Number of inliers.
        rms: RMS distance of the inliers to the plane, metres.
    """

    coefficients: np.ndarray
    inliers: np.ndarray
    num_inliers: int
    rms: float

    @property
    def normal(self) -> np.ndarray:
        """(3,) unit normal pointing toward the sensor."""
        return self.coefficients[:3]

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """Height of (..., 3) points above the plane (metres, positive on the sensor's side)."""
        return np.asarray(points, dtype=np.float64) @ self.coefficients[:3] + self.coefficients[3]


def _plane_params(
    distance_threshold: float,
    max_iterations: int,
    seed: int,
    axis: object,
    eps_angle: float,
    min_inlier_fraction: float,
    max_samples: int,
) -> native.PlaneFitParams:
    p = native.PlaneFitParams()
    p.distance_threshold = real(
        distance_threshold, "distance_threshold", low=0.0, low_open=True, unit="metres"
    )
    p.max_iterations = integer(max_iterations, "max_iterations", 1, INT_MAX)
    p.seed = integer(seed, "seed", 0, 2**32 - 1)
    p.axis = _vector3(axis, "axis")
    # the angle matters only with an axis (and is checked only then, as before)
    p.eps_angle = (
        real(eps_angle, "eps_angle", low=0.0, low_open=True, high=math.pi / 2, unit="radians")
        if axis is not None
        else real(eps_angle, "eps_angle", finite=False)
    )
    p.min_inlier_fraction = real(min_inlier_fraction, "min_inlier_fraction", low=0.0, high=1.0)
    p.max_samples = integer(max_samples, "max_samples", 3, INT_MAX)
    return p


def fit_plane(
    points: np.ndarray,
    *,
    distance_threshold: float = 0.01,
    max_iterations: int = 200,
    seed: int = 0,
    axis: np.ndarray | None = None,
    eps_angle: float = 0.2,
    min_inlier_fraction: float = 0.1,
    max_samples: int = 5000,
) -> PlaneFit:
    """Fits the dominant (support) plane with RANSAC (PCL sample consensus) and least-squares refinement.

    Args:
        points: (N, 3) or (H, W, 3) float32, metres; NaN points are ignored.
        distance_threshold: Inlier distance, metres.
        max_iterations: RANSAC iterations (it stops earlier once 99 % confident).
        seed: Seed of the sampler; the same seed gives the same plane.
        axis: Optional (3,) direction the normal must be within ``eps_angle`` radians of (either sign).
        eps_angle: Angular tolerance for ``axis``, radians.
        min_inlier_fraction: Below this fraction of the finite points the plane counts as not found.
        max_samples: RANSAC hypotheses are scored on at most this many evenly strided points.

    Returns:
        The plane, normal toward the sensor at the origin.

    Raises:
        PerceptionError: no plane with enough inliers.
        InputError: bad array or parameter, fewer than 3 finite points.
    """
    params = _plane_params(
        distance_threshold, max_iterations, seed, axis, eps_angle, min_inlier_fraction, max_samples
    )
    coeffs, mask, count, rms = native.fit_plane(points, params)
    return PlaneFit(_frozen(np.asarray(coeffs)), _frozen(mask), int(count), float(rms))


def _segmentation_params(
    min_height: float,
    max_height: float,
    cluster_tolerance: float,
    min_points: int,
    max_points: int,
    max_extent: float,
    max_depth: float,
    max_pixel_gap: int = 2,
    bridge_radius: int = 6,
) -> native.SegmentationParams:
    p = native.SegmentationParams()
    p.min_height = real(min_height, "min_height", unit="metres")
    p.max_height = real(
        max_height, "max_height", low=p.min_height, low_open=True, unit="metres (above min_height)"
    )
    p.cluster_tolerance = real(cluster_tolerance, "cluster_tolerance", low=0.0, low_open=True, unit="metres")
    p.min_points = integer(min_points, "min_points", 1, INT_MAX)
    p.max_points = integer(max_points, "max_points", p.min_points, INT_MAX)
    p.max_extent = real(max_extent, "max_extent", low=0.0, low_open=True, finite=False, unit="metres")
    p.max_depth = real(max_depth, "max_depth", low=0.0, low_open=True, finite=False, unit="metres")
    p.max_pixel_gap = integer(max_pixel_gap, "max_pixel_gap", 1, 4)
    p.bridge_radius = integer(bridge_radius, "bridge_radius", 0, 16)
    return p


def _plane_array(plane: PlaneFit | np.ndarray, none_is: str = "") -> np.ndarray:
    """(4,) float64 coefficients with a finite unit normal; ``none_is`` names what None means where it is
    allowed (in the message for a zero plane)."""
    if isinstance(plane, PlaneFit):
        return np.asarray(plane.coefficients, dtype=np.float64)
    try:
        a = np.asarray(plane, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"plane: expected (a, b, c, d) of shape (4,), got {type(plane).__name__}") from None
    if a.shape != (4,):
        raise InputError(f"plane: expected (a, b, c, d) of shape (4,), got shape {a.shape}")
    if not np.all(np.isfinite(a)) or abs(float(np.linalg.norm(a[:3])) - 1.0) > 1e-3:
        hint = f"; pass plane=None for {none_is}" if none_is and not np.any(a[:3]) else ""
        raise InputError(
            f"plane: expected (a, b, c, d) with a finite unit normal (a, b, c), got {tuple(a.tolist())}{hint}"
        )
    return a


def segment_objects(
    points: np.ndarray,
    plane: PlaneFit | np.ndarray,
    *,
    min_height: float = 0.01,
    max_height: float = 1.0,
    cluster_tolerance: float = 0.025,
    min_points: int = 200,
    max_points: int = 10_000_000,
    max_extent: float = 1.0,
    max_depth: float = math.inf,
    max_pixel_gap: int = 2,
    bridge_radius: int = 6,
) -> tuple[np.ndarray, int]:
    """Splits what stands on the plane into objects.

    Organized (H, W, 3) clouds use connected components over the pixel grid with a 3D distance test;
    (N, 3) clouds use PCL Euclidean clustering (:func:`euclidean_clusters`).

    Args:
        points: (H, W, 3) or (N, 3) float32, metres.
        plane: The support plane (normal toward the objects' side).
        min_height: Points closer to the plane (metres) belong to it.
        max_height: Points higher above it are ignored.
        cluster_tolerance: Neighbours closer than this (metres) belong to the same object.
        min_points: Smaller clusters are dropped.
        max_points: Larger clusters are dropped.
        max_extent: Clusters with a bounding-box diagonal above this (metres) are dropped (walls, people).
        max_depth: Points farther than this from the sensor (metres) are ignored.
        max_pixel_gap: Organized path: pixel distance up to which grid neighbours are compared (1..4).
        bridge_radius: Organized path: window radius (pixels) over which object borders are joined across
            missing depth (0..16, 0 = off).

    Returns:
        Labels (int32, shape of the input without its last axis; -1 = not an object) and their count.
        Organized labels follow the row-major order of each object's first pixel; Euclidean labels follow
        decreasing size.
    """
    params = _segmentation_params(
        min_height,
        max_height,
        cluster_tolerance,
        min_points,
        max_points,
        max_extent,
        max_depth,
        max_pixel_gap,
        bridge_radius,
    )
    if plane is None:
        raise InputError("plane: expected the support plane (a PlaneFit or (a, b, c, d)), got None")
    plane_arr = _plane_array(plane)
    if isinstance(points, np.ndarray) and points.ndim == 3:
        labels, count = native.segment_organized(points, plane_arr, params)
    else:
        labels, count = native.euclidean_clusters(points, plane_arr, params)
    return labels, int(count)


def euclidean_clusters(
    points: np.ndarray,
    plane: PlaneFit | np.ndarray | None = None,
    *,
    min_height: float = 0.01,
    max_height: float = 1.0,
    cluster_tolerance: float = 0.025,
    min_points: int = 100,
    max_points: int = 10_000_000,
    max_extent: float = math.inf,
    max_depth: float = math.inf,
) -> tuple[np.ndarray, int]:
    """PCL Euclidean clustering (kd-tree) of (N, 3) float32 points above ``plane`` (all points if None).

    Returns:
        (N,) int32 labels (-1 = none) numbered by decreasing cluster size, and the number of clusters.
    """
    params = _segmentation_params(
        min_height, max_height, cluster_tolerance, min_points, max_points, max_extent, max_depth
    )
    params.max_extent = min(params.max_extent, 1e30)
    plane_arr = None if plane is None else _plane_array(plane, none_is="no plane (every point a candidate)")
    labels, count = native.euclidean_clusters(points, plane_arr, params)
    return labels, int(count)


class KnnResult(NamedTuple):
    """Exact kNN: (Q, k) int32 ``indices`` into the reference points and (Q, k) float32 ``sq_distances``
    (m^2), each row sorted by increasing distance, ties by increasing index."""

    indices: np.ndarray
    sq_distances: np.ndarray


def knn(
    reference: np.ndarray, k: int, queries: np.ndarray | None = None, *, exclude_self: bool = False
) -> KnnResult:
    """Exact k-nearest neighbours: a kd-tree for small k, brute force with a partial sort when k is a large
    fraction of N (k * k >= 30 * N, the measured crossover); both give the same answers.

    ``indices[i, j]`` is the index in ``reference`` of the j-th nearest neighbour of query i (of
    reference point i when ``queries`` is None, the point itself first unless ``exclude_self``).

    Args:
        reference: (N, 3) float32, finite.
        k: Neighbours per query, 1 <= k <= N (N - 1 with ``exclude_self``).
        queries: (Q, 3) float32, finite, or None for the reference points themselves.
        exclude_self: Only without ``queries``: leave each point out of its own neighbours.
    """
    k = integer(k, "k", 1, INT_MAX)  # at most the number of points, which the core checks
    if not isinstance(exclude_self, bool | np.bool_):
        raise InputError(f"exclude_self: expected True or False, got {exclude_self!r}")
    if queries is None:
        idx, d2 = native.knn_self(reference, int(k), bool(exclude_self))
    else:
        if exclude_self:
            raise InputError("exclude_self: only meaningful without queries (self kNN)")
        idx, d2 = native.knn(reference, queries, int(k))
    return KnnResult(idx, d2)


@dataclass(frozen=True, eq=False)
class PcaFrame:
    """A PCA frame of a point set.

    Attributes:
        T_camera_object: (4, 4) float64 object frame in the camera (sensor) frame of the points; origin at
            the centroid, columns 0..2 the axes by decreasing variance, right-handed, signs by the rule of
            :func:`pca_frame`.
        eigenvalues: (3,) variances along the axes (m^2), decreasing.
        extents: (3,) size of the points along each axis (max - min), metres.
        box_center: (3,) centre of that box in the object frame, metres.
    """

    T_camera_object: np.ndarray
    eigenvalues: np.ndarray
    extents: np.ndarray
    box_center: np.ndarray

    @property
    def centroid(self) -> np.ndarray:
        """(3,) centroid in the camera frame."""
        return self.T_camera_object[:3, 3]

    @property
    def axes(self) -> np.ndarray:
        """(3, 3) axes as columns."""
        return self.T_camera_object[:3, :3]


def _pca_params(
    up: object,
    skew_threshold: float,
    up_threshold: float,
    view_threshold: float,
    reference_axes: object = None,
    reference_threshold: float = 0.5,
) -> native.PcaParams:
    p = native.PcaParams()
    p.up = _vector3(up, "up")
    if reference_axes is not None:
        try:
            R = np.asarray(reference_axes, dtype=np.float64)
        except (TypeError, ValueError):
            raise InputError(
                f"reference_axes: expected a (3, 3) rotation or a (4, 4) pose, got {type(reference_axes).__name__}"
            ) from None
        if R.shape == (4, 4):
            R = R[:3, :3]
        if R.shape != (3, 3):
            raise InputError(
                f"reference_axes: expected a (3, 3) rotation or a (4, 4) pose, got shape {R.shape}"
            )
        if not np.all(np.isfinite(R)):
            raise InputError(f"reference_axes: expected finite entries, got NaN or inf in {R.tolist()}")
        p.reference_axes = R
    p.reference_threshold = real(reference_threshold, "reference_threshold", low=0.0, low_open=True, high=1.0)
    p.skew_threshold = real(skew_threshold, "skew_threshold", low=0.0, low_open=True, finite=False)
    p.up_threshold = real(up_threshold, "up_threshold", low=0.0, low_open=True, high=1.0)
    p.view_threshold = real(view_threshold, "view_threshold", low=0.0, low_open=True, high=1.0)
    return p


def pca_frame(
    points: np.ndarray,
    *,
    up: np.ndarray | None = None,
    reference_axes: np.ndarray | None = None,
    up_threshold: float = 0.5,
    skew_threshold: float = 0.15,
    view_threshold: float = 0.25,
    reference_threshold: float = 0.5,
) -> PcaFrame:
    """PCA frame of an object's points, with a deterministic sign rule.

    The axes are the covariance eigenvectors by decreasing eigenvalue; z = x cross y. The signs of x and y
    are set, each on its own, by the first rule that applies:

    0. continuity: if ``reference_axes`` (the same object's axes in the previous frame of a video) is given
       and ``|axis . ref| >= reference_threshold`` for the same column, the axis keeps the reference's sense;
    1. up: if ``up`` (the support normal) is given and ``|axis . up| >= up_threshold``, it points up (an
       upright bottle's axis to its opening, a box's vertical axis to its top);
    2. skewness: if the standardized third moment of the points along the axis has magnitude at least
       ``skew_threshold``, the axis points toward the long thin tail (a lying bottle's axis to its neck);
    3. view: if ``|axis . v| >= view_threshold``, v the unit vector from the centroid to the sensor, it points
       toward the sensor;
    4. otherwise its first non-zero component along the sensor's x, y, z is positive.

    Only order-free statistics are used, so the frame does not depend on the order of the points.

    Args:
        points: (N, 3) float32, finite, N >= 3, not collinear. Metres, sensor frame.
        up: Optional (3,) support-plane normal in the sensor frame.
        reference_axes: Optional (3, 3) axes as columns, or a (4, 4) pose, of the same object in the
            previous frame (sensor frame).
        up_threshold: See rule 1.
        skew_threshold: See rule 2.
        view_threshold: See rule 3.
        reference_threshold: See rule 0.

    Raises:
        InputError: fewer than 3 points, non-finite points, coincident or collinear points, bad parameters.
    """
    params = _pca_params(
        up, skew_threshold, up_threshold, view_threshold, reference_axes, reference_threshold
    )
    T, ev, ext, centre = native.pca_frame(points, params)
    return PcaFrame(
        _frozen(np.asarray(T)), _frozen(np.asarray(ev)), _frozen(np.asarray(ext)), _frozen(np.asarray(centre))
    )


def farthest_point_sampling(points: np.ndarray, count: int) -> np.ndarray:
    """Farthest point sampling.

    Starts at the point farthest from the centroid and adds, one at a time, the point farthest from those
    chosen. With ``count`` > N all N points come first, then the same order repeated.

    Returns:
        (count,) int64 indices into ``points``.
    """
    return native.farthest_point_sampling(points, integer(count, "count", 1, MAX_SAMPLE_COUNT))


def random_sampling(num_points: int, count: int, seed: int) -> np.ndarray:
    """Seeded uniform sampling of ``count`` indices from ``range(num_points)``, without replacement (with
    replacement only for the part beyond ``num_points``). Returns (count,) int64."""
    return native.random_sampling(
        integer(num_points, "num_points", 1, 2**31),
        integer(count, "count", 1, MAX_SAMPLE_COUNT),
        integer(seed, "seed", 0, 2**64 - 1),
    )


def resample(
    points: np.ndarray, count: int, *, method: Literal["fps", "random"] = "fps", seed: int = 0
) -> np.ndarray:
    """Resamples (N, 3) float32 points to exactly ``count`` points ((count, 3) float32).

    ``method`` is ``"fps"`` (farthest point sampling, deterministic) or ``"random"`` (seeded).
    """
    seed = integer(seed, "seed", 0, 2**64 - 1)
    if method == "fps":
        idx = farthest_point_sampling(points, count)
    elif method == "random":
        if (
            not isinstance(points, np.ndarray)
            or points.ndim != 2
            or points.shape[1] != 3
            or points.dtype != np.float32
        ):
            raise InputError("points: expected a (N, 3) float32 array")
        if points.shape[0] == 0:
            raise InputError("points: expected at least 1 point, got 0")
        bad = np.flatnonzero(~np.isfinite(points).all(axis=1))
        if bad.size:
            raise InputError(
                f"points: expected finite points, got a non-finite value in row {int(bad[0])} "
                f"({bad.size} such rows); drop NaN points first"
            )
        idx = random_sampling(points.shape[0], count, seed)
    else:
        raise InputError(f"method: expected 'fps' or 'random', got {method!r}")
    return np.ascontiguousarray(points[idx])
