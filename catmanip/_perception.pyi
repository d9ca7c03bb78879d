"""
Private bindings of the catmanip C++ perception core; use catmanip.perception.
"""

from __future__ import annotations
import numpy
import numpy.typing
import typing

__all__: list[str] = [
    "PcaParams",
    "PlaneFitParams",
    "SceneParams",
    "SegmentationParams",
    "depth_to_cloud",
    "euclidean_clusters",
    "farthest_point_sampling",
    "fit_plane",
    "knn",
    "knn_self",
    "pca_frame",
    "random_sampling",
    "read_pcd",
    "segment_organized",
    "segment_scene",
    "stock_pcl_pipeline",
    "voxel_grid",
    "write_pcd",
]

class PlaneFitParams:
    def __init__(self) -> None: ...
    @property
    def axis(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"] | None: ...
    @axis.setter
    def axis(
        self, arg0: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[3, 1]"] | None
    ) -> None: ...
    @property
    def distance_threshold(self) -> float: ...
    @distance_threshold.setter
    def distance_threshold(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None: ...
    @property
    def eps_angle(self) -> float: ...
    @eps_angle.setter
    def eps_angle(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None: ...
    @property
    def max_iterations(self) -> int: ...
    @max_iterations.setter
    def max_iterations(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None: ...
    @property
    def max_samples(self) -> int: ...
    @max_samples.setter
    def max_samples(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None: ...
    @property
    def min_inlier_fraction(self) -> float: ...
    @min_inlier_fraction.setter
    def min_inlier_fraction(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None: ...
    @property
    def seed(self) -> int: ...
    @seed.setter
    def seed(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None: ...

class SegmentationParams:
    def __init__(self) -> None: ...
    @property
    def bridge_radius(self) -> int: ...
    @bridge_radius.setter
    def bridge_radius(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None: ...
    @property
    def cluster_tolerance(self) -> float: ...
    @cluster_tolerance.setter
    def cluster_tolerance(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None: ...
    @property
    def max_depth(self) -> float: ...
    @max_depth.setter
    def max_depth(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None: ...
    @property
    def max_extent(self) -> float: ...
    @max_extent.setter
    def max_extent(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None: ...
    @property
    def max_height(self) -> float: ...
    @max_height.setter
    def max_height(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None: ...
    @property
    def max_pixel_gap(self) -> int: ...
    @max_pixel_gap.setter
    def max_pixel_gap(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None: ...
    @property
    def max_points(self) -> int: ...
    @max_points.setter
    def max_points(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None: ...
    @property
    def min_height(self) -> float: ...
    @min_height.setter
    def min_height(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None: ...
    @property
    def min_points(self) -> int: ...
    @min_points.setter
    def min_points(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None: ...

class PcaParams:
    def __init__(self) -> None: ...
    @property
    def reference_axes(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 3]"] | None: ...
    @reference_axes.setter
    def reference_axes(
        self, arg0: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[3, 3]"] | None
    ) -> None: ...
    @property
    def reference_threshold(self) -> float: ...
    @reference_threshold.setter
    def reference_threshold(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None: ...
    @property
    def skew_threshold(self) -> float: ...
    @skew_threshold.setter
    def skew_threshold(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None: ...
    @property
    def up(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"] | None: ...
    @up.setter
    def up(self, arg0: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[3, 1]"] | None) -> None: ...
    @property
    def up_threshold(self) -> float: ...
    @up_threshold.setter
    def up_threshold(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None: ...
    @property
    def view_threshold(self) -> float: ...
    @view_threshold.setter
    def view_threshold(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None: ...

class SceneParams:
    pca: PcaParams
    plane: PlaneFitParams
    segmentation: SegmentationParams
    def __init__(self) -> None: ...

def depth_to_cloud(
    depth: typing.Any,
    width: typing.SupportsInt | typing.SupportsIndex,
    height: typing.SupportsInt | typing.SupportsIndex,
    fx: typing.SupportsFloat | typing.SupportsIndex,
    fy: typing.SupportsFloat | typing.SupportsIndex,
    cx: typing.SupportsFloat | typing.SupportsIndex,
    cy: typing.SupportsFloat | typing.SupportsIndex,
    depth_scale: typing.SupportsFloat | typing.SupportsIndex,
    min_depth: typing.SupportsFloat | typing.SupportsIndex = 0.0,
    max_depth: typing.SupportsFloat | typing.SupportsIndex = 1000000000.0,
) -> numpy.ndarray:
    """
    Back-projects a (H, W) depth image to an organized (H, W, 3) float32 cloud (NaN where invalid).
    """

def euclidean_clusters(
    points: typing.Any, plane: typing.Any, params: SegmentationParams
) -> tuple[numpy.ndarray, int]:
    """
    PCL Euclidean clustering: ((N,) int32 labels, -1 for none; number of objects).
    """

def farthest_point_sampling(
    points: typing.Any, count: typing.SupportsInt | typing.SupportsIndex
) -> numpy.ndarray:
    """
    Farthest point sampling: (count,) int64 indices.
    """

def fit_plane(
    points: typing.Any, params: PlaneFitParams
) -> tuple[typing.Annotated[numpy.typing.NDArray[numpy.float64], "[4, 1]"], numpy.ndarray, int, float]:
    """
    RANSAC plane: ((4,) float64 plane, inlier mask (bool), number of inliers, rms).
    """

def knn(reference: typing.Any, queries: typing.Any, k: typing.SupportsInt | typing.SupportsIndex) -> tuple:
    """
    Exact kNN of queries among reference: ((Q, k) int32 indices, (Q, k) float32 squared distances); a kd-tree
    for small k, brute force for large k; Ctrl-C interrupts it.
    """

def knn_self(
    points: typing.Any, k: typing.SupportsInt | typing.SupportsIndex, exclude_self: bool = False
) -> tuple:
    """
    Exact kNN of every point among the same points.
    """

def pca_frame(
    points: typing.Any, params: PcaParams
) -> tuple[
    typing.Annotated[numpy.typing.NDArray[numpy.float64], "[4, 4]"],
    typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"],
    typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"],
    typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"],
]:
    """
    PCA frame: ((4, 4) T_camera_object, (3,) eigenvalues, (3,) extents, (3,) box centre).
    """

def random_sampling(
    num_points: typing.SupportsInt | typing.SupportsIndex,
    count: typing.SupportsInt | typing.SupportsIndex,
    seed: typing.SupportsInt | typing.SupportsIndex,
) -> numpy.ndarray:
    """
    Seeded random sampling: (count,) int64 indices.
    """

def read_pcd(path: str) -> tuple[numpy.ndarray, typing.Any]:
    """
    Reads a PCD: ((H, W, 3) float32 points, (H, W, 3) uint8 colours or None).
    """

def segment_organized(
    points: typing.Any, plane: typing.Any, params: SegmentationParams
) -> tuple[numpy.ndarray, int]:
    """
    Organized segmentation: ((H, W) int32 labels, -1 for none; number of objects).
    """

def segment_scene(points: typing.Any, params: SceneParams) -> dict:
    """
    Whole-frame segmentation (raw results; see catmanip.perception).
    """

def stock_pcl_pipeline(
    points: typing.Any,
    leaf_size: typing.SupportsFloat | typing.SupportsIndex,
    distance_threshold: typing.SupportsFloat | typing.SupportsIndex,
    min_height: typing.SupportsFloat | typing.SupportsIndex,
    cluster_tolerance: typing.SupportsFloat | typing.SupportsIndex,
    min_points: typing.SupportsInt | typing.SupportsIndex,
) -> tuple[
    typing.Annotated[numpy.typing.NDArray[numpy.float64], "[4, 1]"],
    typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, n]"],
    list[int],
]:
    """
    Reference: stock PCL VoxelGrid + SACSegmentation + EuclideanClusterExtraction + PCA.
    """

def voxel_grid(
    points: typing.Any, colors: typing.Any, leaf_size: typing.SupportsFloat | typing.SupportsIndex
) -> tuple[numpy.ndarray, typing.Any]:
    """
    Voxel-grid filter: (points (M, 3) float32, colors (M, 3) uint8 or None).
    """

def write_pcd(path: str, points: typing.Any, colors: typing.Any, format: str) -> None:
    """
    Writes a PCD file.
    """
