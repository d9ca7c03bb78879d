# SPDX-License-Identifier: BSD-3-Clause
"""Exact, analytic ray-caster for synthetic table-top RGB-D frames.

The renderer intersects one pinhole ray per pixel with a finite table rectangle and a set of
primitive objects standing on it (boxes and upright cylinders). Every intersection is computed in
closed form and vectorised over pixels, so the rendered depth is exact up to float32 rounding. The
frames serve as known-answer inputs for plane fitting, segmentation and object-frame estimation in
the tests, the examples, the benchmarks and ``catmanip demo``; the library itself never imports it.

Conventions:
    * Poses are 4x4 float64 homogeneous transforms ``T_a_b`` (pose of frame ``b`` expressed in
      frame ``a``), so that ``p_a = T_a_b @ p_b``. Units are metres and radians.
    * The camera frame follows the OpenCV pinhole convention: x right, y down, z forward.
    * Pixel ``(u, v)`` (``u`` the column, ``v`` the row, pixel centres at integer coordinates) has
      the ray direction ``((u - cx) / fx, (v - cy) / fy, 1)`` in the camera frame.
    * Depth is the camera-frame z coordinate of the hit point (not the ray length).
    * The table frame has z up and the table surface at z = 0, centred at the table origin. A camera
      placed with ``catmanip._geometry.look_at(eye_table, target_table)`` (which gives
      ``T_table_camera``) has ``T_camera_table = np.linalg.inv(look_at(...))``.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from catmanip._geometry import look_at
from catmanip.exceptions import InputError
from catmanip.io.camera import DEFAULT_INTRINSICS

__all__ = [
    "Box",
    "Cylinder",
    "RenderedFrame",
    "SyntheticScene",
    "default_scene",
    "render",
]

# The default image: catmanip.io.DEFAULT_INTRINSICS (640x480, fx = fy = 615, principal point at the centre).
_K = DEFAULT_INTRINSICS

_RIGID_TOL = 1e-6
_AMBIENT = 0.55
# Unit vector from a surface toward the (directional) light, camera frame: up-left of and behind
# the camera, so surfaces facing the camera are lit.
_LIGHT_DIR = np.array([-0.3, -0.6, -1.0]) / math.sqrt(0.3**2 + 0.6**2 + 1.0)
_PALETTE: tuple[tuple[int, int, int], ...] = (
    (200, 60, 40),
    (40, 120, 200),
    (60, 170, 70),
    (220, 190, 40),
    (150, 70, 190),
    (230, 120, 30),
    (40, 180, 180),
    (200, 60, 140),
    (110, 80, 40),
    (90, 90, 220),
    (170, 200, 60),
    (240, 240, 240),
)


# --------------------------------------------------------------------------------------------------
# Validation helpers
# --------------------------------------------------------------------------------------------------


def _finite_float(value: object, name: str, *, positive: bool = False, nonnegative: bool = False) -> float:
    """Convert ``value`` to a finite float, raising InputError otherwise.

    Args:
        value: The value to convert (a real number, not a bool).
        name: Name used in the error message.
        positive: Require ``value > 0``.
        nonnegative: Require ``value >= 0``.

    Returns:
        The value as a Python float.

    Raises:
        InputError: If the value is not a finite real number or violates the sign constraint.
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InputError(f"expected {name} to be a real number, got {value!r}")
    out = float(value)
    if not math.isfinite(out):
        raise InputError(f"expected {name} to be finite, got {out!r}")
    if positive and not out > 0.0:
        raise InputError(f"expected {name} > 0, got {out!r}")
    if nonnegative and not out >= 0.0:
        raise InputError(f"expected {name} >= 0, got {out!r}")
    return out


def _float_tuple(value: object, n: int, name: str, *, positive: bool = False) -> tuple[float, ...]:
    """Convert a length-``n`` sequence to a tuple of finite floats.

    Args:
        value: A sequence (tuple, list, 1-D array) of ``n`` real numbers.
        n: Required length.
        name: Name used in the error message.
        positive: Require every element to be > 0.

    Returns:
        Tuple of ``n`` Python floats.

    Raises:
        InputError: On a wrong length or a non-finite / non-positive element.
    """
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if not isinstance(value, Sequence) or isinstance(value, str) or len(value) != n:
        raise InputError(f"expected {name} to be a sequence of {n} real numbers, got {value!r}")
    return tuple(_finite_float(x, f"{name}[{k}]", positive=positive) for k, x in enumerate(value))


def _color_tuple(value: object, name: str) -> tuple[int, int, int]:
    """Convert an RGB triple to a tuple of ints in [0, 255].

    Args:
        value: A sequence of three integers in [0, 255].
        name: Name used in the error message.

    Returns:
        ``(r, g, b)`` as Python ints.

    Raises:
        InputError: If ``value`` is not three integers in [0, 255].
    """
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if not isinstance(value, Sequence) or isinstance(value, str) or len(value) != 3:
        raise InputError(f"expected {name} to be 3 integers in [0, 255], got {value!r}")
    out = []
    for x in value:
        if isinstance(x, bool) or not isinstance(x, numbers.Integral) or not 0 <= int(x) <= 255:
            raise InputError(f"expected {name} to be 3 integers in [0, 255], got {value!r}")
        out.append(int(x))
    return (out[0], out[1], out[2])


def _as_rigid_transform(value: object, name: str) -> np.ndarray:
    """Validate a 4x4 rigid transform and return a read-only float64 copy.

    Args:
        value: Array-like of shape (4, 4): rotation block orthonormal with determinant +1, last
            row ``[0, 0, 0, 1]``, all entries finite.
        name: Name used in the error message.

    Returns:
        (4, 4) float64 read-only copy of the transform.

    Raises:
        InputError: If the value is not a proper rigid transform (within 1e-6).
    """
    try:
        T = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InputError(f"expected {name} to be a (4, 4) float array, got {value!r}") from exc
    if T.shape != (4, 4):
        raise InputError(f"expected {name} to have shape (4, 4), got {T.shape}")
    if not np.all(np.isfinite(T)):
        raise InputError(f"expected {name} to be finite, got non-finite entries")
    if not np.allclose(T[3], [0.0, 0.0, 0.0, 1.0], rtol=0.0, atol=_RIGID_TOL):
        raise InputError(f"expected {name} last row to be [0, 0, 0, 1], got {T[3].tolist()}")
    R = T[:3, :3]
    ortho_err = float(np.max(np.abs(R.T @ R - np.eye(3))))
    det = float(np.linalg.det(R))
    if ortho_err > _RIGID_TOL or abs(det - 1.0) > _RIGID_TOL:
        raise InputError(
            f"expected {name} rotation to be orthonormal with det +1 (tol {_RIGID_TOL}), "
            f"got max |R^T R - I| = {ortho_err:.3g}, det = {det:.6g}"
        )
    T.setflags(write=False)
    return T


def _rigid_inverse(T: np.ndarray) -> np.ndarray:
    """Invert a rigid transform.

    Args:
        T: (4, 4) float64 rigid transform ``T_a_b``.

    Returns:
        (4, 4) float64 ``T_b_a``.
    """
    R = T[:3, :3]
    out = np.eye(4)
    out[:3, :3] = R.T
    out[:3, 3] = -R.T @ T[:3, 3]
    return out


# --------------------------------------------------------------------------------------------------
# Scene description
# --------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Box:
    """A rectangular box standing on the table (its bottom face lies on the table plane z = 0).

    Attributes:
        center_xy: ``(x, y)`` of the box centre on the table, table frame, metres.
        size: Full extents ``(sx, sy, sz)`` along the box's own x, y, z axes, metres, all > 0;
            z is up (the box's z axis equals the table's).
        yaw: Rotation of the box about the table z axis, radians.
        color: RGB colour, three ints in [0, 255].
    """

    center_xy: tuple[float, float]
    size: tuple[float, float, float]
    yaw: float = 0.0
    color: tuple[int, int, int] = (200, 60, 40)

    def __post_init__(self) -> None:
        """Validate and normalise the fields.

        Raises:
            InputError: On non-finite values, non-positive sizes or an invalid colour.
        """
        object.__setattr__(self, "center_xy", _float_tuple(self.center_xy, 2, "Box.center_xy"))
        object.__setattr__(self, "size", _float_tuple(self.size, 3, "Box.size", positive=True))
        object.__setattr__(self, "yaw", _finite_float(self.yaw, "Box.yaw"))
        object.__setattr__(self, "color", _color_tuple(self.color, "Box.color"))

    @property
    def height(self) -> float:
        """Full height of the box along table z, metres."""
        return self.size[2]

    def footprint_radius(self) -> float:
        """Radius of the smallest disc (centred at ``center_xy``) containing the footprint, metres."""
        return 0.5 * math.hypot(self.size[0], self.size[1])

    def half_extents(self) -> np.ndarray:
        """Half extents along the box's own axes.

        Returns:
            (3,) float64 ``(sx/2, sy/2, sz/2)``, metres, object frame.
        """
        return 0.5 * np.asarray(self.size, dtype=np.float64)

    def T_table_object(self) -> np.ndarray:
        """Pose of the box frame in the table frame.

        The box frame has its origin at the centre of the box volume (``sz/2`` above the table)
        and its axes along the box edges (z up).

        Returns:
            (4, 4) float64 ``T_table_object``.
        """
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        T = np.eye(4)
        T[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
        T[:3, 3] = [self.center_xy[0], self.center_xy[1], 0.5 * self.size[2]]
        return T


@dataclass(frozen=True)
class Cylinder:
    """An upright cylinder standing on the table (its bottom cap lies on the table plane z = 0).

    Attributes:
        center_xy: ``(x, y)`` of the cylinder axis on the table, table frame, metres.
        radius: Radius, metres, > 0.
        height: Full height along table z, metres, > 0.
        color: RGB colour, three ints in [0, 255].
    """

    center_xy: tuple[float, float]
    radius: float
    height: float
    color: tuple[int, int, int] = (40, 120, 200)

    def __post_init__(self) -> None:
        """Validate and normalise the fields.

        Raises:
            InputError: On non-finite values, non-positive dimensions or an invalid colour.
        """
        object.__setattr__(self, "center_xy", _float_tuple(self.center_xy, 2, "Cylinder.center_xy"))
        object.__setattr__(self, "radius", _finite_float(self.radius, "Cylinder.radius", positive=True))
        object.__setattr__(self, "height", _finite_float(self.height, "Cylinder.height", positive=True))
        object.__setattr__(self, "color", _color_tuple(self.color, "Cylinder.color"))

    def footprint_radius(self) -> float:
        """Radius of the footprint disc, metres."""
        return self.radius

    def half_extents(self) -> np.ndarray:
        """Half extents of the cylinder's bounding box in its own frame.

        Returns:
            (3,) float64 ``(r, r, h/2)``, metres, object frame.
        """
        return np.array([self.radius, self.radius, 0.5 * self.height])

    def T_table_object(self) -> np.ndarray:
        """Pose of the cylinder frame in the table frame.

        The cylinder frame has its origin on the axis, ``height/2`` above the table, and its axes
        parallel to the table's (z up).

        Returns:
            (4, 4) float64 ``T_table_object``.
        """
        T = np.eye(4)
        T[:3, 3] = [self.center_xy[0], self.center_xy[1], 0.5 * self.height]
        return T


@dataclass(frozen=True)
class SyntheticScene:
    """A camera looking at a finite table with objects standing on it.

    Two scenes compare equal when all fields are equal (the transform compared exactly).

    Attributes:
        T_camera_table: (4, 4) float64 pose of the table frame in the camera frame (table frame: z
            up, table surface at z = 0, table centred at the origin). Stored as a read-only copy.
        objects: The objects on the table, each a :class:`Box` or :class:`Cylinder`. Object ``i``
            gets label ``1 + i`` in rendered frames.
        table_size: Full extents ``(sx, sy)`` of the table-top rectangle along table x and y,
            metres, centred at the table origin; outside it there is nothing.
        table_color: RGB colour of the table, three ints in [0, 255].
    """

    T_camera_table: np.ndarray
    objects: tuple[Box | Cylinder, ...]
    table_size: tuple[float, float] = (1.2, 0.8)
    table_color: tuple[int, int, int] = (150, 140, 120)

    def __post_init__(self) -> None:
        """Validate and normalise the fields.

        Raises:
            InputError: If the transform is not rigid, an object is not a Box / Cylinder, or the
                table size / colour is invalid.
        """
        object.__setattr__(self, "T_camera_table", _as_rigid_transform(self.T_camera_table, "T_camera_table"))
        objects = self.objects
        if isinstance(objects, (Box, Cylinder)) or not isinstance(objects, (Sequence, np.ndarray)):
            raise InputError(f"expected objects to be a sequence of Box / Cylinder, got {objects!r}")
        objects = tuple(objects)
        for k, obj in enumerate(objects):
            if not isinstance(obj, (Box, Cylinder)):
                raise InputError(f"expected objects[{k}] to be a Box or Cylinder, got {type(obj).__name__}")
        object.__setattr__(self, "objects", objects)
        object.__setattr__(self, "table_size", _float_tuple(self.table_size, 2, "table_size", positive=True))
        object.__setattr__(self, "table_color", _color_tuple(self.table_color, "table_color"))

    def __eq__(self, other: object) -> bool:
        """Field-wise equality (exact comparison of the transform)."""
        if not isinstance(other, SyntheticScene):
            return NotImplemented
        return (
            np.array_equal(self.T_camera_table, other.T_camera_table)
            and self.objects == other.objects
            and self.table_size == other.table_size
            and self.table_color == other.table_color
        )

    def __hash__(self) -> int:
        """Hash consistent with :meth:`__eq__`."""
        return hash((self.T_camera_table.tobytes(), self.objects, self.table_size, self.table_color))

    def _check_index(self, i: int) -> int:
        if isinstance(i, bool) or not isinstance(i, numbers.Integral) or not 0 <= int(i) < len(self.objects):
            raise InputError(f"expected object index in [0, {len(self.objects)}), got {i!r}")
        return int(i)

    def object_pose(self, i: int) -> np.ndarray:
        """Pose of object ``i`` in the camera frame.

        The object frame has its origin at the geometric centre of the object's volume (half its
        height above the table) and its axes along the object's own axes (box: its edges, z up;
        cylinder: z up along the axis, x and y parallel to the table's).

        Args:
            i: Object index in ``[0, len(objects))``.

        Returns:
            (4, 4) float64 ``T_camera_object``.

        Raises:
            InputError: If ``i`` is out of range.
        """
        obj = self.objects[self._check_index(i)]
        return self.T_camera_table @ obj.T_table_object()

    def plane(self) -> np.ndarray:
        """The table plane in the camera frame.

        Returns:
            (4,) float64 ``(a, b, c, d)`` with ``a x + b y + c z + d = 0`` for camera-frame points
            ``(x, y, z)`` (metres) on the table plane; ``(a, b, c)`` is a unit normal pointing toward
            the camera, so ``d`` (the camera's distance to the plane) is > 0 unless the camera lies
            in the plane (then ``d == 0`` and the normal is the table's +z axis).
        """
        n = self.T_camera_table[:3, 2].copy()
        d = -float(n @ self.T_camera_table[:3, 3])
        if d < 0.0:
            n, d = -n, -d
        return np.array([n[0], n[1], n[2], d], dtype=np.float64)


@dataclass(frozen=True, eq=False)
class RenderedFrame:
    """A rendered RGB-D frame with ground-truth labels (compared by identity).

    Attributes:
        depth: (H, W) float32 camera-frame z of the visible surface, metres; 0 where no surface.
        color: (H, W, 3) uint8 RGB image; (0, 0, 0) where no surface.
        labels: (H, W) int32 per-pixel label: -1 nothing, 0 table, ``1 + i`` object ``i``.
    """

    depth: np.ndarray
    color: np.ndarray
    labels: np.ndarray


# --------------------------------------------------------------------------------------------------
# Projection
# --------------------------------------------------------------------------------------------------


def _project_points(
    points_camera: np.ndarray, fx: float, fy: float, cx: float, cy: float
) -> tuple[np.ndarray, np.ndarray]:
    """Pinhole projection.

    Args:
        points_camera: (N, 3) float64 points, camera frame, metres.
        fx: Focal length along u, pixels.
        fy: Focal length along v, pixels.
        cx: Principal point column, pixels.
        cy: Principal point row, pixels.

    Returns:
        ``(uv, z)``: (N, 2) float64 pixel coordinates ``(u, v)`` and (N,) float64 depths, metres.
        ``uv`` is meaningless where ``z <= 0``.
    """
    z = points_camera[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = fx * points_camera[:, 0] / z + cx
        v = fy * points_camera[:, 1] / z + cy
    return np.stack([u, v], axis=1), z


def _bounding_corners_camera(T_camera_object: np.ndarray, half: np.ndarray) -> np.ndarray:
    """Corners of an object's bounding box in the camera frame.

    Args:
        T_camera_object: (4, 4) float64 object pose in the camera frame.
        half: (3,) float64 half extents of the bounding box, object frame, metres.

    Returns:
        (8, 3) float64 corners, camera frame, metres.
    """
    signs = np.array([[sx, sy, sz] for sx in (-1.0, 1.0) for sy in (-1.0, 1.0) for sz in (-1.0, 1.0)])
    corners = signs * half
    return corners @ T_camera_object[:3, :3].T + T_camera_object[:3, 3]


# --------------------------------------------------------------------------------------------------
# Default scene
# --------------------------------------------------------------------------------------------------

_REGION_HALF = (0.3, 0.2)  # objects' footprints lie within the central 0.6 x 0.4 m
_CLEARANCE = 0.06
_VISIBILITY_MARGIN_PX = 8.0
_PLACE_TRIES = 300
_SCENE_RESTARTS = 40
_CAMERA_TRIES = 50


def _sample_colors(
    rng: np.random.Generator, n: int, table_color: tuple[int, int, int]
) -> list[tuple[int, int, int]]:
    """Pick ``n`` distinct object colours (distinct from each other and the table).

    Args:
        rng: Random generator.
        n: Number of colours.
        table_color: RGB of the table.

    Returns:
        List of ``n`` RGB triples (ints in [0, 255]).
    """
    order = rng.permutation(len(_PALETTE))
    colors = [_PALETTE[k] for k in order[: min(n, len(_PALETTE))]]
    for _ in range(100_000):
        if len(colors) >= n:
            return colors
        cand = tuple(int(c) for c in rng.integers(0, 256, size=3))
        if all(
            sum(abs(a - b) for a, b in zip(cand, other, strict=True)) >= 60
            for other in [*colors, table_color]
        ):
            colors.append((cand[0], cand[1], cand[2]))
    raise InputError(f"expected a number of objects that can get distinct colours, got {n}")


def _place_objects(rng: np.random.Generator, num_objects: int) -> list[Box | Cylinder] | None:
    """Rejection-sample non-overlapping objects (colour assigned later).

    Footprints are bounded by discs; two discs keep ``_CLEARANCE`` between them, which guarantees
    at least that clearance between the actual footprints. Each disc lies within the central
    region.

    Args:
        rng: Random generator.
        num_objects: Number of objects (even indices boxes, odd indices cylinders).

    Returns:
        The objects, or None if one could not be placed within the try budget.
    """
    placed: list[Box | Cylinder] = []
    for i in range(num_objects):
        for _ in range(_PLACE_TRIES):
            if i % 2 == 0:
                sx, sy = rng.uniform(0.04, 0.12, size=2)
                sz = rng.uniform(0.05, 0.15)
                yaw = rng.uniform(0.0, math.pi)
                radius = 0.5 * math.hypot(sx, sy)
            else:
                r = rng.uniform(0.025, 0.05)
                h = rng.uniform(0.06, 0.20)
                radius = r
            lim_x, lim_y = _REGION_HALF[0] - radius, _REGION_HALF[1] - radius
            x = rng.uniform(-lim_x, lim_x)
            y = rng.uniform(-lim_y, lim_y)
            if all(
                math.hypot(x - o.center_xy[0], y - o.center_xy[1])
                >= radius + o.footprint_radius() + _CLEARANCE
                for o in placed
            ):
                if i % 2 == 0:
                    placed.append(Box((x, y), (sx, sy, sz), yaw))
                else:
                    placed.append(Cylinder((x, y), r, h))
                break
        else:
            return None
    return placed


def _objects_visible(
    T_camera_table: np.ndarray,
    objects: Sequence[Box | Cylinder],
    width: int,
    height: int,
    fx: float,
    fy: float,
    cx: float,
    cy: float,
    margin: float,
) -> bool:
    """Whether every object's bounding-box corners project inside the image with a margin.

    Args:
        T_camera_table: (4, 4) float64 table pose in the camera frame.
        objects: Objects to check.
        width: Image width, pixels.
        height: Image height, pixels.
        fx: Focal length along u, pixels.
        fy: Focal length along v, pixels.
        cx: Principal point column, pixels.
        cy: Principal point row, pixels.
        margin: Required distance of every projected corner from the image border, pixels.

    Returns:
        True if all corners are in front of the camera and inside ``[margin, W-1-margin] x
        [margin, H-1-margin]``.
    """
    for obj in objects:
        corners = _bounding_corners_camera(T_camera_table @ obj.T_table_object(), obj.half_extents())
        uv, z = _project_points(corners, fx, fy, cx, cy)
        if np.any(z <= 1e-6):
            return False
        if np.any(uv[:, 0] < margin) or np.any(uv[:, 0] > width - 1 - margin):
            return False
        if np.any(uv[:, 1] < margin) or np.any(uv[:, 1] > height - 1 - margin):
            return False
    return True


def default_scene(seed: int | None = 0, num_objects: int = 4) -> SyntheticScene:
    """A reproducible random table-top scene.

    The camera is 0.9-1.1 m from the table centre, elevated 45-60 degrees above the table plane,
    on the table's -y side (azimuth jitter +-15 degrees) and looking exactly at the table centre,
    so image right is roughly table +x. Objects alternate box (even indices; sides 4-12 cm, height
    5-15 cm, random yaw) and cylinder (odd indices; radius 2.5-5 cm, height 6-20 cm). Footprints lie
    within the central 0.6 x 0.4 m of the default 1.2 x 0.8 m table and keep at least 6 cm
    clearance from each other; colours are distinct. Every object's bounding box projects inside a
    640x480 image (fx = fy = 615, cx = 319.5, cy = 239.5) with an 8-pixel margin (objects may still
    partly occlude each other).

    Args:
        seed: Seed of the random generator; the same seed gives the same scene. None draws fresh
            entropy.
        num_objects: Number of objects, >= 0.

    Returns:
        The scene.

    Raises:
        InputError: If ``num_objects`` is invalid or the objects cannot be placed within the
            bounded number of rejection-sampling tries (too many objects).
    """
    if isinstance(num_objects, bool) or not isinstance(num_objects, numbers.Integral) or num_objects < 0:
        raise InputError(f"expected num_objects to be an integer >= 0, got {num_objects!r}")
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0):
        raise InputError(f"expected seed to be None or an integer >= 0, got {seed!r}")
    rng = np.random.default_rng(seed)
    table_color = (150, 140, 120)
    for _ in range(_SCENE_RESTARTS):
        placed = _place_objects(rng, int(num_objects))
        if placed is None:
            continue
        colors = _sample_colors(rng, len(placed), table_color)
        objects: list[Box | Cylinder] = []
        for obj, col in zip(placed, colors, strict=True):
            if isinstance(obj, Box):
                objects.append(Box(obj.center_xy, obj.size, obj.yaw, col))
            else:
                objects.append(Cylinder(obj.center_xy, obj.radius, obj.height, col))
        for _ in range(_CAMERA_TRIES):
            dist = rng.uniform(0.9, 1.1)
            elev = math.radians(rng.uniform(45.0, 60.0))
            azim = math.radians(rng.uniform(-15.0, 15.0))
            eye = dist * np.array(
                [math.cos(elev) * math.sin(azim), -math.cos(elev) * math.cos(azim), math.sin(elev)]
            )
            T_camera_table = _rigid_inverse(look_at(eye, (0.0, 0.0, 0.0)))
            if _objects_visible(
                T_camera_table,
                objects,
                _K.width,
                _K.height,
                _K.fx,
                _K.fy,
                _K.cx,
                _K.cy,
                _VISIBILITY_MARGIN_PX,
            ):
                return SyntheticScene(T_camera_table, tuple(objects), (1.2, 0.8), table_color)
    raise InputError(
        f"expected a number of objects that fits the central 0.6 x 0.4 m with {_CLEARANCE} m clearance "
        f"and stays visible, got num_objects={num_objects} "
        f"(placement failed after {_SCENE_RESTARTS} restarts)"
    )


# --------------------------------------------------------------------------------------------------
# Ray casting
# --------------------------------------------------------------------------------------------------


def _slab(o: float, d: np.ndarray, half: float) -> tuple[np.ndarray, np.ndarray]:
    """Parameter interval of a ray family inside the slab ``|o + t d| <= half``.

    Args:
        o: Ray origin coordinate along the slab axis, metres.
        d: (h, w) float64 ray direction component along the slab axis (per unit camera z).
        half: Slab half width, metres.

    Returns:
        ``(t0, t1)``: (h, w) float64 entry / exit parameters (``t0 > t1`` means empty; +-inf for rays
        parallel to the slab).
    """
    d_safe = np.where(d == 0.0, 1e-300, d)
    ta = (-half - o) / d_safe
    tb = (half - o) / d_safe
    return np.minimum(ta, tb), np.maximum(ta, tb)


def _ray_directions(
    R_object_camera: np.ndarray, dx: np.ndarray, dy: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rotate camera-frame pixel rays ``(dx, dy, 1)`` into another frame.

    Args:
        R_object_camera: (3, 3) float64 rotation from the camera frame to the target frame.
        dx: (1, w) float64 ``(u - cx) / fx`` per column.
        dy: (h, 1) float64 ``(v - cy) / fy`` per row.

    Returns:
        Three (h, w) float64 arrays: the x, y, z components of the rays in the target frame.
    """
    R = R_object_camera
    return (
        R[0, 0] * dx + R[0, 1] * dy + R[0, 2],
        R[1, 0] * dx + R[1, 1] * dy + R[1, 2],
        R[2, 0] * dx + R[2, 1] * dy + R[2, 2],
    )


def _hit_box(
    T_object_camera: np.ndarray, half: np.ndarray, dx: np.ndarray, dy: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Intersect pixel rays with a box centred at its frame origin (slab method, all 6 faces).

    Args:
        T_object_camera: (4, 4) float64 camera pose in the box frame.
        half: (3,) float64 half extents, box frame, metres.
        dx: (1, w) float64 ``(u - cx) / fx`` per column.
        dy: (h, 1) float64 ``(v - cy) / fy`` per row.

    Returns:
        ``(t, cos_light)``: (h, w) float64 hit depth (camera z, metres; inf where missed) and the
        cosine between the camera-facing surface normal and the light direction.
    """
    R = T_object_camera[:3, :3]
    o = T_object_camera[:3, 3]
    ds = _ray_directions(R, dx, dy)
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        slabs = [_slab(float(o[k]), ds[k], float(half[k])) for k in range(3)]
    t0 = np.maximum(np.maximum(slabs[0][0], slabs[1][0]), slabs[2][0])
    t1 = np.minimum(np.minimum(slabs[0][1], slabs[1][1]), slabs[2][1])
    hit = (t0 <= t1) & (t0 > 0.0)
    t = np.where(hit, t0, np.inf)
    # Entry face: the axis whose entry parameter is the largest; its normal faces the camera.
    axis = np.where(
        (slabs[0][0] >= slabs[1][0]) & (slabs[0][0] >= slabs[2][0]),
        0,
        np.where(slabs[1][0] >= slabs[2][0], 1, 2),
    )
    light = R @ _LIGHT_DIR  # light direction in the object frame
    d_axis = np.choose(axis, ds)
    cos_light = -np.sign(d_axis) * light[axis]
    return t, cos_light


def _hit_cylinder(
    T_object_camera: np.ndarray, radius: float, half_height: float, dx: np.ndarray, dy: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Intersect pixel rays with a closed upright cylinder centred at its frame origin.

    The solid is the intersection of the infinite cylinder ``x^2 + y^2 <= r^2`` with the slab
    ``|z| <= h/2``; the entry point lies either on the side surface or on a cap.

    Args:
        T_object_camera: (4, 4) float64 camera pose in the cylinder frame.
        radius: Radius, metres.
        half_height: Half height, metres.
        dx: (1, w) float64 ``(u - cx) / fx`` per column.
        dy: (h, 1) float64 ``(v - cy) / fy`` per row.

    Returns:
        ``(t, cos_light)``: (h, w) float64 hit depth (camera z, metres; inf where missed) and the
        cosine between the camera-facing surface normal and the light direction.
    """
    R = T_object_camera[:3, :3]
    ox, oy, oz = (float(v) for v in T_object_camera[:3, 3])
    ddx, ddy, ddz = _ray_directions(R, dx, dy)
    a = ddx * ddx + ddy * ddy
    b = ox * ddx + oy * ddy  # half of the linear coefficient
    c = ox * ox + oy * oy - radius * radius
    disc = b * b - a * c
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        sq = np.sqrt(np.maximum(disc, 0.0))
        q = -(b + np.copysign(sq, b))  # numerically stable roots: q / a and c / q
        r0 = q / a
        r1 = c / q
        ts0 = np.fmin(r0, r1)
        ts1 = np.fmax(r0, r1)
        parallel = a <= 1e-18
        inside_axis = c <= 0.0
        ts0 = np.where(parallel, np.where(inside_axis, -np.inf, np.inf), np.where(disc < 0.0, np.inf, ts0))
        ts1 = np.where(parallel, np.where(inside_axis, np.inf, -np.inf), np.where(disc < 0.0, -np.inf, ts1))
        tz0, tz1 = _slab(oz, ddz, half_height)
    t0 = np.maximum(ts0, tz0)
    t1 = np.minimum(ts1, tz1)
    hit = (t0 <= t1) & (t0 > 0.0)
    t = np.where(hit, t0, np.inf)
    light = R @ _LIGHT_DIR  # light direction in the object frame
    side = ts0 >= tz0
    with np.errstate(invalid="ignore"):
        px = ox + t0 * ddx
        py = oy + t0 * ddy
        cos_side = (px * light[0] + py * light[1]) / radius
    cos_cap = -np.sign(ddz) * light[2]
    cos_light = np.where(side, cos_side, cos_cap)
    return t, cos_light


def _hit_table(
    T_table_camera: np.ndarray, table_half: tuple[float, float], dx: np.ndarray, dy: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Intersect pixel rays with the finite table rectangle (plane z = 0 of the table frame).

    Args:
        T_table_camera: (4, 4) float64 camera pose in the table frame.
        table_half: Half extents of the table rectangle along table x and y, metres.
        dx: (1, w) float64 ``(u - cx) / fx`` per column.
        dy: (h, 1) float64 ``(v - cy) / fy`` per row.

    Returns:
        ``(t, cos_light)``: (h, w) float64 hit depth (camera z, metres; inf where missed) and the
        cosine between the camera-facing surface normal and the light direction.
    """
    R = T_table_camera[:3, :3]
    ox, oy, oz = (float(v) for v in T_table_camera[:3, 3])
    ddx, ddy, ddz = _ray_directions(R, dx, dy)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = -oz / ddz
    with np.errstate(invalid="ignore"):
        px = ox + t * ddx
        py = oy + t * ddy
    hit = (ddz != 0.0) & (t > 0.0) & (np.abs(px) <= table_half[0]) & (np.abs(py) <= table_half[1])
    t = np.where(hit, t, np.inf)
    light_z = float(R[:, 2] @ _LIGHT_DIR)  # table z axis in camera frame, dotted with the light
    cos_light = -np.sign(ddz) * light_z
    return t, cos_light


def _roi(
    T_camera_object: np.ndarray,
    half: np.ndarray,
    width: int,
    height: int,
    fx: float,
    fy: float,
    cx: float,
    cy: float,
) -> tuple[int, int, int, int] | None:
    """Conservative pixel rectangle that contains every pixel whose ray can hit an object.

    Args:
        T_camera_object: (4, 4) float64 object pose in the camera frame.
        half: (3,) float64 half extents of the object's bounding box, object frame, metres.
        width: Image width, pixels.
        height: Image height, pixels.
        fx: Focal length along u, pixels.
        fy: Focal length along v, pixels.
        cx: Principal point column, pixels.
        cy: Principal point row, pixels.

    Returns:
        ``(u0, u1, v0, v1)`` half-open column / row ranges, the whole image if the bounding box is
        not entirely in front of the camera, or None if it projects outside the image.
    """
    corners = _bounding_corners_camera(T_camera_object, half)
    uv, z = _project_points(corners, fx, fy, cx, cy)
    if np.any(z <= 1e-9):
        return 0, width, 0, height
    u0 = max(math.floor(float(uv[:, 0].min())) - 1, 0)
    u1 = min(math.ceil(float(uv[:, 0].max())) + 2, width)
    v0 = max(math.floor(float(uv[:, 1].min())) - 1, 0)
    v1 = min(math.ceil(float(uv[:, 1].max())) + 2, height)
    if u0 >= u1 or v0 >= v1:
        return None
    return u0, u1, v0, v1


def render(
    scene: SyntheticScene,
    width: int = _K.width,
    height: int = _K.height,
    fx: float = _K.fx,
    fy: float = _K.fy,
    cx: float = _K.cx,
    cy: float = _K.cy,
    *,
    noise_std: float = 0.0,
    seed: int | None = None,
) -> RenderedFrame:
    """Ray-cast an RGB-D frame of a scene with exact analytic intersections.

    For every pixel the ray ``t * ((u - cx)/fx, (v - cy)/fy, 1)`` (camera frame, ``t`` = camera z)
    is intersected with the table rectangle, every box (all six faces) and every cylinder (side
    and caps); the nearest hit with ``t > 0`` is kept. Solids are seen from outside only (a camera
    inside an object does not see that object); the table is a two-sided rectangle. Surfaces are
    Lambert-shaded with a fixed directional light plus an ambient term (deterministic).

    The default image size and intrinsics are :data:`catmanip.io.DEFAULT_INTRINSICS`'s.

    Args:
        scene: The scene to render.
        width: Image width W, pixels, >= 1.
        height: Image height H, pixels, >= 1.
        fx: Focal length along u, pixels, > 0.
        fy: Focal length along v, pixels, > 0.
        cx: Principal point column, pixels.
        cy: Principal point row, pixels.
        noise_std: If > 0, zero-mean gaussian noise with standard deviation ``noise_std * z**2``
            (``noise_std`` in 1/metres, ``z`` the exact depth in metres) is added to valid pixels
            only; noisy depths are clamped to at least 1e-6 m so valid pixels stay valid.
        seed: Seed of the noise generator (same seed, same noise); None draws fresh entropy.

    Returns:
        The rendered frame: depth (H, W) float32 metres (0 where no surface), color (H, W, 3) uint8
        RGB, labels (H, W) int32 (-1 nothing, 0 table, ``1 + i`` object ``i``).

    Raises:
        InputError: On an invalid scene, image size, intrinsics, noise level or seed.
    """
    if not isinstance(scene, SyntheticScene):
        raise InputError(f"expected scene to be a SyntheticScene, got {type(scene).__name__}")
    for name, value in (("width", width), ("height", height)):
        if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 1:
            raise InputError(f"expected {name} to be an integer >= 1, got {value!r}")
    width, height = int(width), int(height)
    fx = _finite_float(fx, "fx", positive=True)
    fy = _finite_float(fy, "fy", positive=True)
    cx = _finite_float(cx, "cx")
    cy = _finite_float(cy, "cy")
    noise_std = _finite_float(noise_std, "noise_std", nonnegative=True)
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0):
        raise InputError(f"expected seed to be None or an integer >= 0, got {seed!r}")

    dx_all = ((np.arange(width, dtype=np.float64) - cx) / fx)[None, :]
    dy_all = ((np.arange(height, dtype=np.float64) - cy) / fy)[:, None]

    T_camera_table = scene.T_camera_table
    T_table_camera = _rigid_inverse(T_camera_table)
    half_table = (0.5 * scene.table_size[0], 0.5 * scene.table_size[1])
    depth, cos_light = _hit_table(T_table_camera, half_table, dx_all, dy_all)
    labels = np.where(np.isfinite(depth), 0, -1).astype(np.int32)

    for i, obj in enumerate(scene.objects):
        T_camera_object = T_camera_table @ obj.T_table_object()
        half = obj.half_extents()
        roi = _roi(T_camera_object, half, width, height, fx, fy, cx, cy)
        if roi is None:
            continue
        u0, u1, v0, v1 = roi
        dx = dx_all[:, u0:u1]
        dy = dy_all[v0:v1, :]
        T_object_camera = _rigid_inverse(T_camera_object)
        if isinstance(obj, Box):
            t, cl = _hit_box(T_object_camera, half, dx, dy)
        else:
            t, cl = _hit_cylinder(T_object_camera, obj.radius, 0.5 * obj.height, dx, dy)
        win = t < depth[v0:v1, u0:u1]
        depth[v0:v1, u0:u1][win] = t[win]
        cos_light[v0:v1, u0:u1][win] = cl[win]
        labels[v0:v1, u0:u1][win] = i + 1

    valid = labels >= 0
    depth = np.where(valid, depth, 0.0)
    if noise_std > 0.0:
        rng = np.random.default_rng(seed)
        z = depth[valid]
        depth[valid] = np.maximum(z + noise_std * z * z * rng.standard_normal(z.shape[0]), 1e-6)

    palette = np.array(
        [(0, 0, 0), scene.table_color, *(obj.color for obj in scene.objects)], dtype=np.float64
    )
    shade = np.where(valid, _AMBIENT + (1.0 - _AMBIENT) * np.clip(cos_light, 0.0, 1.0), 0.0)
    color = np.clip(np.rint(palette[labels + 1] * shade[:, :, None]), 0, 255).astype(np.uint8)
    return RenderedFrame(
        depth=depth.astype(np.float32),
        color=color,
        labels=labels,
    )
