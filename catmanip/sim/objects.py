# SPDX-License-Identifier: BSD-3-Clause
"""Procedural object families of the table-top world: task objects, distractors, the hand and the gripper.

Every family is a function ``make_<category>(name, params, color) -> ObjectModel`` whose parameters (metres)
are sampled from :data:`PARAM_RANGES` (and :data:`BOX_SIZE_CLASS_RANGES` for the stacking boxes) by
:func:`sample_object`. The train and test ranges of every parameter are disjoint, and so are the hue bands
of :data:`COLOR_RANGES`, so that test objects are new in size, proportions and colour.
:func:`object_from_params` rebuilds a model exactly from the ``category``, ``params`` and ``color`` written
to truth.json.

Frames (see :mod:`catmanip.sim.types`): objects are in their own frame, origin at the centre of the
footprint on the support, resting on z = 0, z up, metres. Visual meshes are unions of closed components
(each watertight, counter-clockwise seen from outside; components may touch or interpenetrate, e.g. a
cup's handle enters its wall). Collision parts are convex hulls with outward normals.

The hand and the gripper do not rest on the table: their frame is the grasp frame of
:mod:`catmanip.tasks`, origin at the point between the fingertips where an object is held (keypoint
``"grasp_center"`` / ``"tcp"``), +z the approach direction (from the palm toward the object), +x the
closing direction (fingers at +x, thumb or second jaw at -x), y = z x x.

Collision part counts: box 1, bottle 3 (body, shoulder, neck), cup 1 + :data:`CUP_WALL_SEGMENTS` (+3 for the
handle), brush 3 (handle, ferrule, bristles), can 1, ball 1, bowl 1 + :data:`BOWL_SECTORS` *
:data:`BOWL_BANDS`, cone 1, hand 1 + n_fingers, gripper 3.
"""

from __future__ import annotations

import colorsys
import math
import numbers
from collections.abc import Callable, Mapping, Sequence

import numpy as np

from catmanip.exceptions import InputError
from catmanip.sim.meshio import check_color, convex_hull_mesh, signed_volume
from catmanip.sim.types import (
    AGENT_CATEGORIES,
    DISTRACTOR_CATEGORIES,
    SPLITS,
    TASK_CATEGORIES,
    Mesh,
    ObjectModel,
)

__all__ = [
    "BOWL_BANDS",
    "BOWL_SECTORS",
    "BOX_SIZE_CLASSES",
    "BOX_SIZE_CLASS_RANGES",
    "CATEGORIES",
    "COLOR_RANGES",
    "CUP_WALL_SEGMENTS",
    "DEFAULT_GRIPPER_PARAMS",
    "DEFAULT_HAND_PARAMS",
    "DENSITIES",
    "PARAM_RANGES",
    "RADIAL_SEGMENTS",
    "make_ball",
    "make_bottle",
    "make_bowl",
    "make_box",
    "make_brush",
    "make_can",
    "make_cone",
    "make_cup",
    "make_gripper",
    "make_hand",
    "object_from_params",
    "sample_color",
    "sample_object",
    "sample_params",
]

Range = tuple[float, float]

#: Every category made here: the task objects, the distractors, then the hand and the gripper.
CATEGORIES: tuple[str, ...] = TASK_CATEGORIES + DISTRACTOR_CATEGORIES + AGENT_CATEGORIES

#: Segments around the axis of surfaces of revolution (visual meshes).
RADIAL_SEGMENTS = 32
#: Thin wall segments in a cup's collision ring.
CUP_WALL_SEGMENTS = 16
#: Angular sectors and latitude bands of a bowl's collision shell.
BOWL_SECTORS = 12
BOWL_BANDS = 3
_COLLISION_SEGMENTS = 24  # around the axis, solid collision hulls of revolution
_TUBE_SEGMENTS = 16  # around a cup handle's tube
_HANDLE_PATH_SEGMENTS = 12  # along a cup handle's arc (a half circle)
_HANDLE_PARTS = 3

#: Sampling ranges: category -> split -> parameter -> (lo, hi), metres. Train and test are disjoint for
#: every parameter. For ``"box"`` these are the ranges of a box of no size class (e.g. painting's box);
#: stacking's boxes use :data:`BOX_SIZE_CLASS_RANGES`.
PARAM_RANGES: dict[str, dict[str, dict[str, Range]]] = {
    "box": {
        "train": {"sx": (0.060, 0.080), "sy": (0.050, 0.060), "sz": (0.040, 0.055)},
        "test": {"sx": (0.082, 0.100), "sy": (0.062, 0.070), "sz": (0.058, 0.070)},
    },
    "bottle": {
        "train": {
            "body_radius": (0.026, 0.031),
            "body_height": (0.090, 0.115),
            "shoulder_height": (0.020, 0.028),
            "neck_radius": (0.010, 0.012),
            "neck_height": (0.020, 0.028),
        },
        "test": {
            "body_radius": (0.0325, 0.037),
            "body_height": (0.120, 0.145),
            "shoulder_height": (0.030, 0.038),
            "neck_radius": (0.013, 0.015),
            "neck_height": (0.030, 0.038),
        },
    },
    "cup": {
        "train": {
            "outer_radius": (0.035, 0.040),
            "height": (0.070, 0.085),
            "wall_thickness": (0.0030, 0.0040),
            "bottom_thickness": (0.0040, 0.0055),
            "handle_radius": (0.018, 0.022),
            "handle_thickness": (0.0040, 0.0048),
        },
        "test": {
            "outer_radius": (0.042, 0.047),
            "height": (0.088, 0.100),
            "wall_thickness": (0.0042, 0.0052),
            "bottom_thickness": (0.0060, 0.0075),
            "handle_radius": (0.024, 0.028),
            "handle_thickness": (0.0050, 0.0060),
        },
    },
    "brush": {
        "train": {
            "handle_length": (0.100, 0.125),
            "handle_width": (0.020, 0.024),
            "handle_thickness": (0.016, 0.019),
            "ferrule_length": (0.018, 0.024),
            "ferrule_thickness": (0.020, 0.023),
            "bristle_length": (0.025, 0.034),
            "bristle_width": (0.028, 0.036),
        },
        "test": {
            "handle_length": (0.130, 0.160),
            "handle_width": (0.025, 0.029),
            "handle_thickness": (0.020, 0.024),
            "ferrule_length": (0.026, 0.032),
            "ferrule_thickness": (0.025, 0.028),
            "bristle_length": (0.037, 0.046),
            "bristle_width": (0.040, 0.050),
        },
    },
    "can": {
        "train": {"radius": (0.026, 0.031), "height": (0.070, 0.090)},
        "test": {"radius": (0.033, 0.038), "height": (0.095, 0.120)},
    },
    "ball": {
        "train": {"radius": (0.022, 0.028)},
        "test": {"radius": (0.030, 0.036)},
    },
    "bowl": {
        "train": {"radius": (0.050, 0.060), "wall_thickness": (0.0030, 0.0040), "foot_ratio": (0.35, 0.42)},
        "test": {"radius": (0.063, 0.075), "wall_thickness": (0.0043, 0.0055), "foot_ratio": (0.45, 0.52)},
    },
    "cone": {
        "train": {"radius": (0.028, 0.034), "height": (0.060, 0.075)},
        "test": {"radius": (0.036, 0.044), "height": (0.080, 0.100)},
    },
    "hand": {
        "train": {
            "palm_length": (0.105, 0.115),
            "palm_width": (0.075, 0.084),
            "palm_thickness": (0.022, 0.027),
            "finger_length": (0.060, 0.072),
            "finger_width": (0.016, 0.019),
        },
        "test": {
            "palm_length": (0.118, 0.130),
            "palm_width": (0.087, 0.096),
            "palm_thickness": (0.029, 0.034),
            "finger_length": (0.075, 0.088),
            "finger_width": (0.020, 0.023),
        },
    },
    "gripper": {
        "train": {
            "opening": (0.078, 0.084),
            "finger_length": (0.045, 0.050),
            "finger_width": (0.018, 0.021),
            "finger_thickness": (0.008, 0.010),
            "palm_height": (0.045, 0.055),
            "palm_depth": (0.045, 0.052),
        },
        "test": {
            "opening": (0.086, 0.092),
            "finger_length": (0.052, 0.058),
            "finger_width": (0.022, 0.025),
            "finger_thickness": (0.011, 0.013),
            "palm_height": (0.058, 0.066),
            "palm_depth": (0.055, 0.062),
        },
    },
}

#: Stacking's box size classes.
BOX_SIZE_CLASSES = ("small", "large")
#: size class -> split -> parameter -> (lo, hi), metres. Disjoint across classes and splits; every small box
#: (either split) is smaller than every large box in sx, sy and sz, so its footprint fits on the large
#: box's top. Large boxes stay graspable across y (sy <= 0.072 m).
BOX_SIZE_CLASS_RANGES: dict[str, dict[str, dict[str, Range]]] = {
    "small": {
        "train": {"sx": (0.040, 0.048), "sy": (0.036, 0.042), "sz": (0.030, 0.038)},
        "test": {"sx": (0.050, 0.058), "sy": (0.044, 0.050), "sz": (0.040, 0.046)},
    },
    "large": {
        "train": {"sx": (0.090, 0.110), "sy": (0.056, 0.063), "sz": (0.050, 0.064)},
        "test": {"sx": (0.115, 0.130), "sy": (0.065, 0.072), "sz": (0.066, 0.080)},
    },
}


def _obj_colors(train_band: int, test_band: int) -> dict[str, dict[str, Range]]:
    # 16 hue bands of 18 degrees, 22.5 degrees apart; saturated, mid-to-bright colours.
    def band(k: int) -> dict[str, Range]:
        return {"hue": (22.5 * k, 22.5 * k + 18.0), "saturation": (0.55, 0.95), "value": (0.45, 0.95)}

    return {"train": band(train_band), "test": band(test_band)}


#: Colour ranges: category -> split -> {"hue" (degrees, [0, 360)), "saturation", "value" ([0, 1])} ->
#: (lo, hi), sampled uniformly in HSV. Train and test hue bands are disjoint for every category, and the
#: (hue, saturation, value) boxes of all (category, split) pairs are pairwise disjoint: the objects use 16
#: disjoint hue bands, the hand skin tones (lower saturation), the gripper greys (saturation <= 0.12).
COLOR_RANGES: dict[str, dict[str, dict[str, Range]]] = {
    "box": _obj_colors(1, 9),
    "bottle": _obj_colors(5, 13),
    "cup": _obj_colors(0, 8),
    "brush": _obj_colors(2, 10),
    "can": _obj_colors(4, 12),
    "ball": _obj_colors(6, 14),
    "bowl": _obj_colors(3, 11),
    "cone": _obj_colors(7, 15),
    "hand": {
        "train": {"hue": (14.0, 24.0), "saturation": (0.25, 0.50), "value": (0.55, 0.95)},
        "test": {"hue": (26.0, 36.0), "saturation": (0.25, 0.50), "value": (0.35, 0.90)},
    },
    "gripper": {
        "train": {"hue": (200.0, 240.0), "saturation": (0.0, 0.12), "value": (0.15, 0.40)},
        "test": {"hue": (20.0, 60.0), "saturation": (0.0, 0.12), "value": (0.55, 0.85)},
    },
}

#: Densities, kg/m^3 (mass = density * volume of the visual mesh). Bottles are part-filled plastic, cups
#: and bowls ceramic, cans full; brush parts are wood, metal and bristles.
DENSITIES: dict[str, float] = {
    "box": 700.0,
    "bottle": 450.0,
    "cup": 2000.0,
    "brush_handle": 600.0,
    "brush_ferrule": 2000.0,
    "brush_bristles": 400.0,
    "can": 900.0,
    "ball": 300.0,
    "bowl": 2000.0,
    "cone": 400.0,
    "hand": 1000.0,
    "gripper": 1200.0,
}
#: Boxes' masses are clipped into this range, kg.
_BOX_MASS_RANGE = (0.1, 0.5)


def _mid(ranges: Mapping[str, Range]) -> dict[str, float]:
    return {k: 0.5 * (lo + hi) for k, (lo, hi) in ranges.items()}


#: The hand and gripper of :func:`make_hand` / :func:`make_gripper` when no parameters are given: the
#: middle of the train ranges (the hand with 5 fingers).
DEFAULT_HAND_PARAMS: dict[str, float] = {**_mid(PARAM_RANGES["hand"]["train"]), "n_fingers": 5.0}
DEFAULT_GRIPPER_PARAMS: dict[str, float] = _mid(PARAM_RANGES["gripper"]["train"])


# --------------------------------------------------------------------------------------------------
# Validation
# --------------------------------------------------------------------------------------------------


def _check_name(name: object) -> str:
    if not isinstance(name, str) or not name.strip():
        raise InputError(f"name: expected a non-empty string, got {name!r}")
    return name


def _check_color(color: object, category: str) -> tuple[int, int, int]:
    return check_color(color, f"{category} color")


def _check_params(
    category: str, params: object, required: Sequence[str], allow_zero: Sequence[str] = ()
) -> dict[str, float]:
    if not isinstance(params, Mapping):
        raise InputError(f"{category} params: expected a mapping of {list(required)}, got {params!r}")
    missing = [k for k in required if k not in params]
    unknown = sorted(set(params) - set(required))
    if missing or unknown:
        raise InputError(f"{category} params: expected keys {list(required)}, got {sorted(params)}")
    out: dict[str, float] = {}
    for k, v in params.items():
        if isinstance(v, bool) or not isinstance(v, numbers.Real) or not math.isfinite(float(v)):
            raise InputError(f"{category} params[{k!r}]: expected a finite number, got {v!r}")
        out[str(k)] = float(v)
    for k in required:
        if out[k] <= 0.0 and k not in allow_zero:
            raise InputError(f"{category} params[{k!r}]: expected a number > 0, got {out[k]!r}")
    return out


def _require(ok: bool, category: str, what: str, got: str) -> None:
    if not ok:
        raise InputError(f"{category} params: expected {what}, got {got}")


# --------------------------------------------------------------------------------------------------
# Mesh building blocks
# --------------------------------------------------------------------------------------------------

# Hexahedron corners indexed ix + 2 iy + 4 iz; triangles counter-clockwise seen from outside.
_HEX_FACES = np.array(
    [
        [0, 2, 3], [0, 3, 1],  # -z
        [4, 5, 7], [4, 7, 6],  # +z
        [0, 1, 5], [0, 5, 4],  # -y
        [2, 6, 7], [2, 7, 3],  # +y
        [0, 4, 6], [0, 6, 2],  # -x
        [1, 3, 7], [1, 7, 5],  # +x
    ],
    dtype=np.int32,
)  # fmt: skip


def _box_corners(lo: Sequence[float], hi: Sequence[float]) -> np.ndarray:
    return np.array(
        [
            [(lo, hi)[ix][0], (lo, hi)[iy][1], (lo, hi)[iz][2]]
            for iz in (0, 1)
            for iy in (0, 1)
            for ix in (0, 1)
        ],
        dtype=np.float64,
    )


def _hexahedron(corners: np.ndarray) -> Mesh:
    """A closed mesh of 8 corners ordered ix + 2 iy + 4 iz (a box or a convex frustum of one)."""
    return Mesh(vertices=np.asarray(corners, dtype=np.float64), faces=_HEX_FACES.copy())


def _box_mesh(lo: Sequence[float], hi: Sequence[float]) -> Mesh:
    return _hexahedron(_box_corners(lo, hi))


def _merge(meshes: Sequence[Mesh]) -> Mesh:
    """One mesh holding the given closed components."""
    vertices, faces, offset = [], [], 0
    for m in meshes:
        vertices.append(m.vertices)
        faces.append(m.faces.astype(np.int64) + offset)
        offset += m.vertices.shape[0]
    return Mesh(vertices=np.concatenate(vertices), faces=np.concatenate(faces).astype(np.int32))


def _revolve(profile: Sequence[tuple[float, float]], n: int = RADIAL_SEGMENTS) -> Mesh:
    """A closed surface of revolution about z.

    Args:
        profile: The closed polygon ``(r, z)`` in the half-plane r >= 0 (metres), without repeating the
            first point; points with r = 0 lie on the axis (poles). Either orientation.
        n: Segments around the axis.

    Returns:
        A watertight mesh with outward normals.
    """
    prof = np.asarray(profile, dtype=np.float64)
    r, z = prof[:, 0], prof[:, 1]
    if 0.5 * float(np.sum(r * np.roll(z, -1) - np.roll(r, -1) * z)) < 0.0:
        prof = prof[::-1]  # counter-clockwise in the (r, z) plane gives outward faces below
    angles = 2.0 * np.pi * np.arange(n) / n
    cos, sin = np.cos(angles), np.sin(angles)
    vertices: list[np.ndarray] = []
    rings: list[np.ndarray | int] = []
    count = 0
    for rk, zk in prof:
        if rk <= 1e-12:
            vertices.append(np.array([[0.0, 0.0, zk]]))
            rings.append(count)
            count += 1
        else:
            vertices.append(np.column_stack([rk * cos, rk * sin, np.full(n, zk)]))
            rings.append(np.arange(count, count + n))
            count += n
    faces: list[np.ndarray] = []
    m = len(prof)
    for k in range(m):
        a, b = rings[k], rings[(k + 1) % m]
        a_axis, b_axis = isinstance(a, int), isinstance(b, int)
        if a_axis and b_axis:
            continue
        if not a_axis and not b_axis:
            a1, b1 = np.roll(a, -1), np.roll(b, -1)
            faces.append(np.column_stack([a, a1, b1]))
            faces.append(np.column_stack([a, b1, b]))
        elif b_axis:
            faces.append(np.column_stack([a, np.roll(a, -1), np.full(n, b)]))
        else:
            faces.append(np.column_stack([np.full(n, a), np.roll(b, -1), b]))
    return Mesh(vertices=np.concatenate(vertices), faces=np.concatenate(faces).astype(np.int32))


def _ring(radius: float, z: float, n: int, phase: float = 0.0) -> np.ndarray:
    a = phase + 2.0 * np.pi * np.arange(n) / n
    return np.column_stack([radius * np.cos(a), radius * np.sin(a), np.full(n, z)])


def _frustum_hull(r0: float, z0: float, r1: float, z1: float, n: int = _COLLISION_SEGMENTS) -> Mesh:
    """Convex hull of two coaxial rings (a cylinder, a frustum or, with r1 = 0, a cone)."""
    top = _ring(r1, z1, n) if r1 > 0 else np.array([[0.0, 0.0, z1]])
    return convex_hull_mesh(np.concatenate([_ring(r0, z0, n), top]))


def _sector_hull(profile: Sequence[tuple[float, float]], a0: float, a1: float) -> Mesh:
    """Convex hull of a cross-section ``(r, z)`` polygon swept from angle a0 to a1 (radians)."""
    pts = [(r * math.cos(a), r * math.sin(a), z) for r, z in profile for a in (a0, a1)]
    return convex_hull_mesh(np.asarray(pts))


def _tube(path: np.ndarray, normals: np.ndarray, binormals: np.ndarray, radius: float, n: int) -> Mesh:
    """A closed tube of circular section along a path, with flat end caps.

    Args:
        path: (M, 3) centre line, metres.
        normals: (M, 3) unit vectors perpendicular to the path.
        binormals: (M, 3) unit vectors with normals x binormals = the path direction.
        radius: Tube radius, metres.
        n: Segments around the tube.
    """
    m = path.shape[0]
    phi = 2.0 * np.pi * np.arange(n) / n
    ring = (
        np.cos(phi)[None, :, None] * normals[:, None, :] + np.sin(phi)[None, :, None] * binormals[:, None, :]
    )
    vertices = (path[:, None, :] + radius * ring).reshape(-1, 3)
    idx = np.arange(m * n).reshape(m, n)
    faces = []
    for i in range(m - 1):
        a, b = idx[i], idx[i + 1]
        a1, b1 = np.roll(a, -1), np.roll(b, -1)
        faces.append(np.column_stack([a, a1, b1]))
        faces.append(np.column_stack([a, b1, b]))
    c0, c1 = m * n, m * n + 1
    faces.append(np.column_stack([np.full(n, c0), np.roll(idx[0], -1), idx[0]]))
    faces.append(np.column_stack([np.full(n, c1), idx[-1], np.roll(idx[-1], -1)]))
    vertices = np.concatenate([vertices, path[[0, -1]]])
    return Mesh(vertices=vertices, faces=np.concatenate(faces).astype(np.int32))


def _model(
    name: str,
    category: str,
    parts: Sequence[Mesh],
    collision: Sequence[Mesh],
    color: tuple[int, int, int],
    mass: float,
    params: Mapping[str, float],
    keypoints: Mapping[str, Sequence[float]],
) -> ObjectModel:
    return ObjectModel(
        name=name,
        category=category,
        visual=_merge(parts) if len(parts) > 1 else parts[0],
        collision=tuple(collision),
        color=color,
        mass=float(mass),
        params=dict(params),
        keypoints={k: np.asarray(v, dtype=np.float64) for k, v in keypoints.items()},
        source="procedural",
    )


# --------------------------------------------------------------------------------------------------
# Task objects
# --------------------------------------------------------------------------------------------------


def make_box(name: str, params: Mapping[str, float], color: Sequence[int]) -> ObjectModel:
    """A rectangular box.

    Args:
        name: Object name.
        params: ``sx``, ``sy``, ``sz``: extents along x, y, z, metres (> 0).
        color: RGB 0-255.

    Returns:
        The box ``[-sx/2, sx/2] x [-sy/2, sy/2] x [0, sz]``; keypoints ``"top_center"`` ``(0, 0, sz)`` and
        ``"bottom_center"`` (origin); one collision part; mass 700 kg/m^3 * volume clipped into 0.1..0.5 kg.

    Raises:
        InputError: Missing, unknown or non-positive parameters, or a bad colour or name.
    """
    name = _check_name(name)
    rgb = _check_color(color, "box")
    p = _check_params("box", params, ("sx", "sy", "sz"))
    sx, sy, sz = p["sx"], p["sy"], p["sz"]
    mesh = _box_mesh((-sx / 2, -sy / 2, 0.0), (sx / 2, sy / 2, sz))
    mass = float(np.clip(DENSITIES["box"] * sx * sy * sz, *_BOX_MASS_RANGE))
    keypoints = {"top_center": (0.0, 0.0, sz), "bottom_center": (0.0, 0.0, 0.0)}
    return _model(
        name,
        "box",
        [mesh],
        [_box_mesh((-sx / 2, -sy / 2, 0.0), (sx / 2, sy / 2, sz))],
        rgb,
        mass,
        p,
        keypoints,
    )


def make_bottle(name: str, params: Mapping[str, float], color: Sequence[int]) -> ObjectModel:
    """An upright bottle: a cylindrical body, a conical shoulder, a cylindrical neck with an opening.

    The opening is a shallow recess in the neck top (depth 0.4 * neck_height, lip 15 % of the neck radius,
    at least 1.5 mm).

    Args:
        name: Object name.
        params: ``body_radius``, ``body_height``, ``shoulder_height``, ``neck_radius`` (< body_radius),
            ``neck_height``; metres.
        color: RGB 0-255.

    Returns:
        The bottle of height body_height + shoulder_height + neck_height on the z axis; keypoints
        ``"opening"`` (centre of the neck top, ``(0, 0, height)``) and ``"bottom_center"`` (origin); collision
        parts body, shoulder, neck (solid convex hulls).

    Raises:
        InputError: Missing, unknown or bad parameters, or a bad colour or name.
    """
    name = _check_name(name)
    rgb = _check_color(color, "bottle")
    keys = ("body_radius", "body_height", "shoulder_height", "neck_radius", "neck_height")
    p = _check_params("bottle", params, keys)
    rb, hb, hs, rn, hn = (p[k] for k in keys)
    _require(rn < rb, "bottle", "neck_radius < body_radius", f"{rn} and {rb}")
    z1, z2, z3 = hb, hb + hs, hb + hs + hn
    lip = min(max(0.0015, 0.15 * rn), 0.5 * rn)
    depth = 0.4 * hn
    profile = [
        (0.0, 0.0),
        (rb, 0.0),
        (rb, z1),
        (rn, z2),
        (rn, z3),
        (rn - lip, z3),
        (rn - lip, z3 - depth),
        (0.0, z3 - depth),
    ]
    visual = _revolve(profile)
    collision = [_frustum_hull(rb, 0.0, rb, z1), _frustum_hull(rb, z1, rn, z2), _frustum_hull(rn, z2, rn, z3)]
    mass = DENSITIES["bottle"] * signed_volume(visual)
    keypoints = {"opening": (0.0, 0.0, z3), "bottom_center": (0.0, 0.0, 0.0)}
    return _model(name, "bottle", [visual], collision, rgb, mass, p, keypoints)


def _cup_handle(p: Mapping[str, float]) -> tuple[Mesh, list[Mesh], np.ndarray]:
    """A cup's half-torus handle on the +x side: the visual tube, its collision parts, its grasp point."""
    ro, h, t = p["outer_radius"], p["height"], p["wall_thickness"]
    a, rt = p["handle_radius"], p["handle_thickness"]
    xc, zc = ro - 0.5 * t, 0.5 * h  # the arc's centre lies in the middle of the wall
    theta = np.linspace(-0.5 * np.pi, 0.5 * np.pi, _HANDLE_PATH_SEGMENTS + 1)
    radial = np.column_stack([np.cos(theta), np.zeros_like(theta), np.sin(theta)])
    path = np.array([xc, 0.0, zc]) + a * radial
    binormal = np.tile([0.0, 1.0, 0.0], (theta.size, 1))
    tube = _tube(path, radial, binormal, rt, _TUBE_SEGMENTS)
    ring = tube.vertices[:-2].reshape(theta.size, _TUBE_SEGMENTS, 3)
    per = _HANDLE_PATH_SEGMENTS // _HANDLE_PARTS
    parts = [convex_hull_mesh(ring[k * per : (k + 1) * per + 1].reshape(-1, 3)) for k in range(_HANDLE_PARTS)]
    return tube, parts, np.array([xc + a, 0.0, zc])


def make_cup(name: str, params: Mapping[str, float], color: Sequence[int]) -> ObjectModel:
    """An open, hollow cylindrical cup, with or without a handle (a half torus on the +x side).

    Args:
        name: Object name.
        params: ``outer_radius``, ``height``, ``wall_thickness`` (< outer_radius / 2), ``bottom_thickness``
            (< height / 2), ``handle_radius`` (the arc's radius, <= 0.4 * height), ``handle_thickness`` (the
            tube's radius, < handle_radius / 2), metres, and ``handle``: 1 with a handle, 0 without.
        color: RGB 0-255.

    Returns:
        The cup on the z axis; keypoints ``"rim_center"`` ``(0, 0, height)``, ``"bottom_center"`` (origin),
        ``"inner_bottom"`` ``(0, 0, bottom_thickness)`` and, with a handle, ``"handle"`` (the outermost
        point of the tube's centre line, a grasp point). Collision: the bottom disc, then :data:`CUP_WALL_SEGMENTS` thin wall segments around the
        axis (inside left hollow), then 3 handle parts.

    Raises:
        InputError: Missing, unknown or inconsistent parameters, or a bad colour or name.
    """
    name = _check_name(name)
    rgb = _check_color(color, "cup")
    keys = (
        "outer_radius",
        "height",
        "wall_thickness",
        "bottom_thickness",
        "handle_radius",
        "handle_thickness",
    )
    p = _check_params("cup", params, (*keys, "handle"), allow_zero=("handle",))
    ro, h, t, tb, a, rt = (p[k] for k in keys)
    _require(p["handle"] in (0.0, 1.0), "cup", "handle 0 or 1", repr(p["handle"]))
    _require(t < 0.5 * ro, "cup", "wall_thickness < outer_radius / 2", f"{t} and {ro}")
    _require(tb < 0.5 * h, "cup", "bottom_thickness < height / 2", f"{tb} and {h}")
    _require(a <= 0.4 * h, "cup", "handle_radius <= 0.4 * height", f"{a} and {h}")
    _require(rt < 0.5 * a and rt < 0.5 * ro, "cup", "handle_thickness < handle_radius / 2", f"{rt} and {a}")
    ri = ro - t
    visual = _revolve([(0.0, 0.0), (ro, 0.0), (ro, h), (ri, h), (ri, tb), (0.0, tb)])
    collision = [_frustum_hull(ro, 0.0, ro, tb)]
    step = 2.0 * np.pi / CUP_WALL_SEGMENTS
    section = [(ri, tb), (ro, tb), (ro, h), (ri, h)]
    collision += [_sector_hull(section, k * step, (k + 1) * step) for k in range(CUP_WALL_SEGMENTS)]
    parts = [visual]
    keypoints: dict[str, Sequence[float]] = {
        "rim_center": (0.0, 0.0, h),
        "bottom_center": (0.0, 0.0, 0.0),
        "inner_bottom": (0.0, 0.0, tb),
    }
    if p["handle"] == 1.0:
        tube, handle_parts, outer = _cup_handle(p)
        parts.append(tube)
        collision += handle_parts
        keypoints["handle"] = outer
    mass = DENSITIES["cup"] * sum(signed_volume(m) for m in parts)
    return _model(name, "cup", parts, collision, rgb, mass, p, keypoints)


def make_brush(name: str, params: Mapping[str, float], color: Sequence[int]) -> ObjectModel:
    """A flat paint brush lying on the table, its long axis along x, the bristles at +x.

    From -x to +x: a box handle, a box ferrule (as wide as the bristles), and a bristle head tapering in
    thickness (to 40 %) and a little in width (to 90 %) toward the tip edge. Handle and ferrule rest on
    z = 0; the bristles are centred on the ferrule's mid-height (clear of the table), so the tip is at
    z = ferrule_thickness / 2. The frame's origin is the centre of the footprint, i.e. of the handle and
    ferrule's x-y bounding box: the handle starts at x = -(handle_length + ferrule_length) / 2 and the tip
    is at x = (handle_length + ferrule_length) / 2 + bristle_length.

    Args:
        name: Object name.
        params: ``handle_length``, ``handle_width`` (y), ``handle_thickness`` (z), ``ferrule_length``,
            ``ferrule_thickness`` (>= handle_thickness), ``bristle_length``, ``bristle_width`` (y, also the
            ferrule's width); metres.
        color: RGB 0-255 of the handle (the visual mesh has one colour).

    Returns:
        The brush; keypoints ``"tip"`` (centre of the bristles' far edge, the largest x), ``"handle"`` (the
        grasp point: centre of the handle), ``"ferrule"`` (centre of the ferrule), ``"handle_end"`` (centre
        of the handle's far end, the smallest x). Collision: handle, ferrule, bristles.

    Raises:
        InputError: Missing, unknown or inconsistent parameters, or a bad colour or name.
    """
    name = _check_name(name)
    rgb = _check_color(color, "brush")
    keys = (
        "handle_length",
        "handle_width",
        "handle_thickness",
        "ferrule_length",
        "ferrule_thickness",
        "bristle_length",
        "bristle_width",
    )
    p = _check_params("brush", params, keys)
    lh, wh, th, lf, tf, lb, wb = (p[k] for k in keys)
    _require(tf >= th, "brush", "ferrule_thickness >= handle_thickness", f"{tf} and {th}")
    x0, x2 = -0.5 * (lh + lf), 0.5 * (lh + lf)  # the footprint: handle and ferrule
    x1, x3 = x0 + lh, x2 + lb
    handle = _box_mesh((x0, -wh / 2, 0.0), (x1, wh / 2, th))
    ferrule = _box_mesh((x1, -wb / 2, 0.0), (x2, wb / 2, tf))
    zc, tb0, tb1, wb1 = 0.5 * tf, 0.85 * tf, 0.4 * 0.85 * tf, 0.9 * wb
    corners = np.array(
        [
            [x, sy * w / 2, zc + sz * t / 2]
            for sz in (-1, 1)
            for sy in (-1, 1)
            for x, w, t in ((x2, wb, tb0), (x3, wb1, tb1))
        ]
    )
    bristles = _hexahedron(corners)
    collision = [
        _box_mesh((x0, -wh / 2, 0.0), (x1, wh / 2, th)),
        _box_mesh((x1, -wb / 2, 0.0), (x2, wb / 2, tf)),
        convex_hull_mesh(corners),
    ]
    mass = (
        DENSITIES["brush_handle"] * signed_volume(handle)
        + DENSITIES["brush_ferrule"] * signed_volume(ferrule)
        + DENSITIES["brush_bristles"] * signed_volume(bristles)
    )
    keypoints = {
        "tip": (x3, 0.0, zc),
        "handle": (0.5 * (x0 + x1), 0.0, 0.5 * th),
        "ferrule": (0.5 * (x1 + x2), 0.0, 0.5 * tf),
        "handle_end": (x0, 0.0, 0.5 * th),
    }
    return _model(name, "brush", [handle, ferrule, bristles], collision, rgb, mass, p, keypoints)


# --------------------------------------------------------------------------------------------------
# Distractors
# --------------------------------------------------------------------------------------------------


def make_can(name: str, params: Mapping[str, float], color: Sequence[int]) -> ObjectModel:
    """An upright closed cylinder.

    Args:
        name: Object name.
        params: ``radius``, ``height``; metres.
        color: RGB 0-255.

    Returns:
        The can on the z axis; keypoints ``"top_center"``, ``"bottom_center"``; one collision part.

    Raises:
        InputError: Missing, unknown or non-positive parameters, or a bad colour or name.
    """
    name = _check_name(name)
    rgb = _check_color(color, "can")
    p = _check_params("can", params, ("radius", "height"))
    r, h = p["radius"], p["height"]
    visual = _revolve([(0.0, 0.0), (r, 0.0), (r, h), (0.0, h)])
    mass = DENSITIES["can"] * signed_volume(visual)
    keypoints = {"top_center": (0.0, 0.0, h), "bottom_center": (0.0, 0.0, 0.0)}
    return _model(name, "can", [visual], [_frustum_hull(r, 0.0, r, h)], rgb, mass, p, keypoints)


def make_ball(name: str, params: Mapping[str, float], color: Sequence[int]) -> ObjectModel:
    """A sphere resting on z = 0.

    Args:
        name: Object name.
        params: ``radius``, metres.
        color: RGB 0-255.

    Returns:
        The ball centred at ``(0, 0, radius)``; keypoints ``"center"``, ``"top"``, ``"bottom_center"``; one
        collision part.

    Raises:
        InputError: Missing, unknown or non-positive parameters, or a bad colour or name.
    """
    name = _check_name(name)
    rgb = _check_color(color, "ball")
    p = _check_params("ball", params, ("radius",))
    r = p["radius"]
    lat = np.linspace(-0.5 * np.pi, 0.5 * np.pi, RADIAL_SEGMENTS // 2 + 1)
    profile = [(r * math.cos(a), r + r * math.sin(a)) for a in lat]
    profile[0], profile[-1] = (0.0, 0.0), (0.0, 2.0 * r)  # the poles, exactly on the axis
    visual = _revolve(profile)
    mass = DENSITIES["ball"] * signed_volume(visual)
    keypoints = {"center": (0.0, 0.0, r), "top": (0.0, 0.0, 2 * r), "bottom_center": (0.0, 0.0, 0.0)}
    return _model(name, "ball", [visual], [convex_hull_mesh(visual.vertices)], rgb, mass, p, keypoints)


def _bowl_geometry(p: Mapping[str, float]) -> dict[str, float]:
    rad, t, f = p["radius"], p["wall_thickness"], p["foot_ratio"]
    zc = rad * math.sqrt(1.0 - f * f)  # sphere centre height = rim height
    tb = t  # bottom thickness
    ri = rad - t
    return {
        "R": rad,
        "t": t,
        "zc": zc,
        "tb": tb,
        "ri": ri,
        "foot": f * rad,
        "lip_w": 0.08 * rad,
        "lip_h": t,
        "r_inner_bottom": math.sqrt(max(ri * ri - (zc - tb) ** 2, 0.0)),
        "r_outer_bottom": math.sqrt(max(rad * rad - (zc - tb) ** 2, 0.0)),
    }


def make_bowl(name: str, params: Mapping[str, float], color: Sequence[int]) -> ObjectModel:
    """An open hemispherical bowl: a spherical shell on a flat foot, with a flat outward rim lip.

    The outer sphere (``radius``) is cut by the table plane at radius ``foot_ratio * radius``; its centre,
    and the rim, lie at height ``h = radius * sqrt(1 - foot_ratio^2)``. The inner sphere (radius - wall)
    shares the centre and is cut flat at the bottom thickness (= wall_thickness). The rim lip sticks out by
    8 % of the radius and is wall_thickness thick.

    Args:
        name: Object name.
        params: ``radius``, ``wall_thickness`` (< radius / 4), ``foot_ratio`` (in (0, 0.8)); metres and a
            ratio.
        color: RGB 0-255.

    Returns:
        The bowl on the z axis; keypoints ``"rim_center"`` ``(0, 0, h)``, ``"bottom_center"``,
        ``"inner_bottom"``. Collision: the bottom disc, then :data:`BOWL_SECTORS` * :data:`BOWL_BANDS` shell
        parts (sector-major), inside left hollow.

    Raises:
        InputError: Missing, unknown or inconsistent parameters, or a bad colour or name.
    """
    name = _check_name(name)
    rgb = _check_color(color, "bowl")
    p = _check_params("bowl", params, ("radius", "wall_thickness", "foot_ratio"))
    _require(p["wall_thickness"] < 0.25 * p["radius"], "bowl", "wall_thickness < radius / 4", str(p))
    _require(0.0 < p["foot_ratio"] < 0.8, "bowl", "foot_ratio in (0, 0.8)", repr(p["foot_ratio"]))
    g = _bowl_geometry(p)
    rad, zc, tb, ri = g["R"], g["zc"], g["tb"], g["ri"]
    phi_out0 = -math.asin(zc / rad)
    phi_lip = -math.asin(g["lip_h"] / rad)
    phi_in0 = -math.asin((zc - tb) / ri)
    n_arc = 12
    outer = [(rad * math.cos(a), zc + rad * math.sin(a)) for a in np.linspace(phi_out0, phi_lip, n_arc + 1)]
    inner = [(ri * math.cos(a), zc + ri * math.sin(a)) for a in np.linspace(0.0, phi_in0, n_arc + 1)]
    outer[0] = (g["foot"], 0.0)
    profile = [
        (0.0, 0.0),
        *outer,
        (rad + g["lip_w"], zc - g["lip_h"]),
        (rad + g["lip_w"], zc),
        *inner,
        (0.0, tb),
    ]
    visual = _revolve(profile)
    collision = [
        convex_hull_mesh(
            np.concatenate(
                [
                    _ring(g["foot"], 0.0, _COLLISION_SEGMENTS),
                    _ring(g["r_outer_bottom"], tb, _COLLISION_SEGMENTS),
                ]
            )
        )
    ]
    # Shell bands between the latitudes of the bottom edge and the rim, inner and outer sphere.
    phi_ob = -math.asin((zc - tb) / rad)
    step = 2.0 * np.pi / BOWL_SECTORS
    for k in range(BOWL_SECTORS):
        for j in range(BOWL_BANDS):
            s0, s1 = j / BOWL_BANDS, (j + 1) / BOWL_BANDS
            section = [
                (ri * math.cos(phi_in0 * (1 - s)), zc + ri * math.sin(phi_in0 * (1 - s))) for s in (s0, s1)
            ] + [(rad * math.cos(phi_ob * (1 - s)), zc + rad * math.sin(phi_ob * (1 - s))) for s in (s0, s1)]
            if j == BOWL_BANDS - 1:
                section += [(rad + g["lip_w"], zc - g["lip_h"]), (rad + g["lip_w"], zc)]
            collision.append(_sector_hull(section, k * step, (k + 1) * step))
    mass = DENSITIES["bowl"] * signed_volume(visual)
    keypoints = {
        "rim_center": (0.0, 0.0, zc),
        "bottom_center": (0.0, 0.0, 0.0),
        "inner_bottom": (0.0, 0.0, tb),
    }
    return _model(name, "bowl", [visual], collision, rgb, mass, p, keypoints)


def make_cone(name: str, params: Mapping[str, float], color: Sequence[int]) -> ObjectModel:
    """An upright cone standing on its base.

    Args:
        name: Object name.
        params: ``radius`` (of the base), ``height``; metres.
        color: RGB 0-255.

    Returns:
        The cone on the z axis; keypoints ``"apex"`` ``(0, 0, height)``, ``"bottom_center"``; one collision
        part.

    Raises:
        InputError: Missing, unknown or non-positive parameters, or a bad colour or name.
    """
    name = _check_name(name)
    rgb = _check_color(color, "cone")
    p = _check_params("cone", params, ("radius", "height"))
    r, h = p["radius"], p["height"]
    visual = _revolve([(0.0, 0.0), (r, 0.0), (0.0, h)])
    mass = DENSITIES["cone"] * signed_volume(visual)
    keypoints = {"apex": (0.0, 0.0, h), "bottom_center": (0.0, 0.0, 0.0)}
    return _model(name, "cone", [visual], [_frustum_hull(r, 0.0, 0.0, h)], rgb, mass, p, keypoints)


# --------------------------------------------------------------------------------------------------
# Hand and gripper (grasp frame: origin between the fingertips, +z approach, +x closing direction)
# --------------------------------------------------------------------------------------------------


def make_hand(
    name: str = "hand", params: Mapping[str, float] | None = None, color: Sequence[int] | None = None
) -> ObjectModel:
    """A demonstrator's hand in an open grasp pose, as one rigid body of boxes.

    Grasp frame (see the module docstring): origin at ``"grasp_center"``, +z the approach direction, +x the
    closing direction. The palm is a box above the fingers (z < 0), ``palm_length`` along x and
    ``palm_width`` along y; ``n_fingers - 1`` fingers hang from its +x edge (side by side along y), the
    thumb from its -x edge, all pointing +z; the grasp centre lies between them at 60 % of the finger
    length from the palm. The opening between finger and thumb is ``palm_length - 2 * finger_width``.

    Args:
        name: Object name.
        params: ``palm_length``, ``palm_width``, ``palm_thickness``, ``finger_length``, ``finger_width``
            (metres) and ``n_fingers`` (2..5, thumb included); default :data:`DEFAULT_HAND_PARAMS`.
        color: RGB 0-255; default a skin tone.

    Returns:
        The hand; keypoints ``"grasp_center"`` (origin), ``"palm"`` (centre of the palm's underside, on -z),
        ``"thumb_tip"``, ``"finger_tip"`` (centre of the tip of the thumb and of the middle finger side).
        Collision: the palm, then one box per finger (thumb last).

    Raises:
        InputError: Missing, unknown or inconsistent parameters, or a bad colour or name.
    """
    name = _check_name(name)
    rgb = _check_color((224, 172, 140) if color is None else color, "hand")
    keys = ("palm_length", "palm_width", "palm_thickness", "finger_length", "finger_width", "n_fingers")
    p = _check_params("hand", DEFAULT_HAND_PARAMS if params is None else params, keys)
    pl, pw, pt, fl, fw, nf = (p[k] for k in keys)
    _require(nf in (2.0, 3.0, 4.0, 5.0), "hand", "n_fingers in 2..5", repr(nf))
    _require(2.0 * fw < 0.8 * pl, "hand", "2 * finger_width < 0.8 * palm_length", f"{fw} and {pl}")
    g = 0.6 * fl  # palm underside at z = -g
    palm = _box_mesh((-pl / 2, -pw / 2, -g - pt), (pl / 2, pw / 2, -g))
    boxes = [palm]
    n_front = int(nf) - 1
    pitch = pw / n_front
    fy = min(fw, 0.85 * pitch)  # finger size across y: side by side without overlapping
    for k in range(n_front):
        yc = -pw / 2 + (k + 0.5) * pitch
        boxes.append(_box_mesh((pl / 2 - fw, yc - fy / 2, -g), (pl / 2, yc + fy / 2, fl - g)))
    boxes.append(_box_mesh((-pl / 2, -fw / 2, -g), (-pl / 2 + fw, fw / 2, fl - g)))  # thumb
    volume = sum(signed_volume(b) for b in boxes)
    keypoints = {
        "grasp_center": (0.0, 0.0, 0.0),
        "palm": (0.0, 0.0, -g),
        "thumb_tip": (-pl / 2 + fw / 2, 0.0, fl - g),
        "finger_tip": (pl / 2 - fw / 2, 0.0, fl - g),
    }
    collision = [_box_mesh(b.vertices.min(axis=0), b.vertices.max(axis=0)) for b in boxes]
    return _model(name, "hand", boxes, collision, rgb, DENSITIES["hand"] * volume, p, keypoints)


def make_gripper(
    name: str = "gripper", params: Mapping[str, float] | None = None, color: Sequence[int] | None = None
) -> ObjectModel:
    """A parallel-jaw gripper, open: a palm box and two finger boxes.

    Grasp frame (see the module docstring): origin at the tool centre point ``"tcp"`` between the finger
    pads, +z the approach direction, +x the closing direction. The fingers' inner faces are at
    x = +-opening / 2; they reach from the palm's underside at z = -0.75 * finger_length to
    z = 0.25 * finger_length. The palm is ``palm_depth`` along y, ``palm_height`` tall, and spans the
    fingers along x.

    Args:
        name: Object name.
        params: ``opening``, ``finger_length``, ``finger_width`` (along y), ``finger_thickness`` (along x),
            ``palm_height``, ``palm_depth``; metres. Default :data:`DEFAULT_GRIPPER_PARAMS`.
        color: RGB 0-255; default dark grey.

    Returns:
        The gripper; keypoints ``"tcp"`` (origin), ``"palm"`` (centre of the palm's underside),
        ``"finger_pos"`` and ``"finger_neg"`` (centres of the +x and -x finger pads, on the inner faces, at
        z = 0) and ``"flange"`` (centre of the palm's top, where it mounts on the arm). Collision: the palm,
        the +x finger, the -x finger.

    Raises:
        InputError: Missing, unknown or non-positive parameters, or a bad colour or name.
    """
    name = _check_name(name)
    rgb = _check_color((60, 60, 64) if color is None else color, "gripper")
    keys = ("opening", "finger_length", "finger_width", "finger_thickness", "palm_height", "palm_depth")
    p = _check_params("gripper", DEFAULT_GRIPPER_PARAMS if params is None else params, keys)
    w, fl, fwid, fth, ph, pd = (p[k] for k in keys)
    z0, z1 = -0.75 * fl, 0.25 * fl
    half = w / 2 + fth + 0.005
    palm = _box_mesh((-half, -pd / 2, z0 - ph), (half, pd / 2, z0))
    pos = _box_mesh((w / 2, -fwid / 2, z0), (w / 2 + fth, fwid / 2, z1))
    neg = _box_mesh((-w / 2 - fth, -fwid / 2, z0), (-w / 2, fwid / 2, z1))
    parts = [palm, pos, neg]
    volume = sum(signed_volume(b) for b in parts)
    keypoints = {
        "tcp": (0.0, 0.0, 0.0),
        "palm": (0.0, 0.0, z0),
        "finger_pos": (w / 2, 0.0, 0.0),
        "finger_neg": (-w / 2, 0.0, 0.0),
        "flange": (0.0, 0.0, z0 - ph),
    }
    collision = [_box_mesh(b.vertices.min(axis=0), b.vertices.max(axis=0)) for b in parts]
    return _model(name, "gripper", parts, collision, rgb, DENSITIES["gripper"] * volume, p, keypoints)


# --------------------------------------------------------------------------------------------------
# Sampling
# --------------------------------------------------------------------------------------------------

_MAKERS: dict[str, Callable[..., ObjectModel]] = {
    "box": make_box,
    "bottle": make_bottle,
    "cup": make_cup,
    "brush": make_brush,
    "can": make_can,
    "ball": make_ball,
    "bowl": make_bowl,
    "cone": make_cone,
    "hand": make_hand,
    "gripper": make_gripper,
}
_SAMPLE_OPTIONS: dict[str, tuple[str, ...]] = {
    "box": ("size_class",),
    "cup": ("handle",),
    "hand": ("n_fingers",),
}


def _check_category_split(category: object, split: object, rng: object) -> None:
    if category not in _MAKERS:
        raise InputError(f"category: expected one of {list(CATEGORIES)}, got {category!r}")
    if split not in SPLITS:
        raise InputError(f"split: expected one of {list(SPLITS)}, got {split!r}")
    if not isinstance(rng, np.random.Generator):
        raise InputError(f"rng: expected a numpy.random.Generator (np.random.default_rng(seed)), got {rng!r}")


def sample_params(category: str, split: str, rng: np.random.Generator, **options: object) -> dict[str, float]:
    """Samples a family's parameters uniformly from its split's ranges.

    Args:
        category: One of :data:`CATEGORIES`.
        split: ``"train"`` or ``"test"``.
        rng: The random generator (consumed in a fixed order: one uniform draw per range, in the ranges'
            order, then the options' draws).
        **options: ``size_class`` for boxes (``"small"``, ``"large"`` or None: :data:`BOX_SIZE_CLASS_RANGES`
            or :data:`PARAM_RANGES`); ``handle`` for cups (True, False or None: a fair coin); ``n_fingers``
            for hands (2..5, default 5).

    Returns:
        The parameters, as accepted by ``make_<category>``.

    Raises:
        InputError: An unknown category, split, option or option value, or a bad rng.
    """
    _check_category_split(category, split, rng)
    allowed = _SAMPLE_OPTIONS.get(category, ())
    unknown = sorted(set(options) - set(allowed))
    if unknown:
        raise InputError(f"{category}: expected options among {list(allowed)}, got {unknown}")
    ranges = PARAM_RANGES[category][split]
    if category == "box":
        size_class = options.get("size_class")
        if size_class is not None:
            if size_class not in BOX_SIZE_CLASSES:
                raise InputError(
                    f"size_class: expected one of {list(BOX_SIZE_CLASSES)} or None, got {size_class!r}"
                )
            ranges = BOX_SIZE_CLASS_RANGES[str(size_class)][split]
    params = {k: float(rng.uniform(lo, hi)) for k, (lo, hi) in ranges.items()}
    if category == "cup":
        handle = options.get("handle")
        if handle is not None and not isinstance(handle, bool | np.bool_):
            raise InputError(f"handle: expected True, False or None, got {handle!r}")
        coin = bool(rng.random() < 0.5)
        params["handle"] = float(coin if handle is None else bool(handle))
    elif category == "hand":
        nf = options.get("n_fingers", 5)
        if isinstance(nf, bool) or not isinstance(nf, numbers.Integral) or not 2 <= int(nf) <= 5:
            raise InputError(f"n_fingers: expected an integer in 2..5, got {nf!r}")
        params["n_fingers"] = float(nf)
    return params


def sample_color(category: str, split: str, rng: np.random.Generator) -> tuple[int, int, int]:
    """Samples a colour uniformly in the family's HSV box of :data:`COLOR_RANGES`.

    Args:
        category: One of :data:`CATEGORIES`.
        split: ``"train"`` or ``"test"``.
        rng: The random generator (three uniform draws: hue, saturation, value).

    Returns:
        RGB, 0-255.

    Raises:
        InputError: An unknown category or split, or a bad rng.
    """
    _check_category_split(category, split, rng)
    c = COLOR_RANGES[category][split]
    hue = float(rng.uniform(*c["hue"])) / 360.0
    sat = float(rng.uniform(*c["saturation"]))
    val = float(rng.uniform(*c["value"]))
    r, g, b = colorsys.hsv_to_rgb(hue % 1.0, sat, val)
    return (round(255 * r), round(255 * g), round(255 * b))


def sample_object(
    category: str, split: str, rng: np.random.Generator, name: str | None = None, **options: object
) -> ObjectModel:
    """Samples one object of a family for a split: parameters, then colour, from ``rng``.

    The same generator state gives the same object.

    Args:
        category: One of :data:`CATEGORIES`.
        split: ``"train"`` or ``"test"``.
        rng: The random generator.
        name: Object name; default the category.
        **options: See :func:`sample_params` (``size_class``, ``handle``, ``n_fingers``).

    Returns:
        The object model (``params`` hold everything :func:`object_from_params` needs).

    Raises:
        InputError: An unknown category, split or option, or a bad rng or name.
    """
    params = sample_params(category, split, rng, **options)
    color = sample_color(category, split, rng)
    return _MAKERS[category](category if name is None else name, params, color)


def object_from_params(
    category: str, params: Mapping[str, float], color: Sequence[int], name: str
) -> ObjectModel:
    """Rebuilds a procedural object exactly from its category, ``params`` and colour (as in truth.json).

    Args:
        category: One of :data:`CATEGORIES`.
        params: The model's ``params``.
        color: RGB 0-255.
        name: Object name.

    Returns:
        The same model as the one that was sampled (same meshes, keypoints and mass).

    Raises:
        InputError: An unknown category or bad parameters, colour or name.
    """
    if category not in _MAKERS:
        raise InputError(f"category: expected one of {list(CATEGORIES)}, got {category!r}")
    return _MAKERS[category](name, params, color)
