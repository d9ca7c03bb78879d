# SPDX-License-Identifier: BSD-3-Clause
"""Procedural object families of the table-top world: task objects, distractors, the hand and the gripper.

Every family is a function ``make_<category>(name, params, color) -> ObjectModel`` whose parameters (metres)
are sampled from :data:`~catmanip.sim.ranges.PARAM_RANGES` (and
:data:`~catmanip.sim.ranges.BOX_SIZE_CLASS_RANGES` for the stacking boxes) by
:func:`catmanip.sim.sampling.sample_object`. :func:`object_from_params` rebuilds a model exactly from the
``category``, ``params`` and ``color`` written to truth.json.

Frames (see :mod:`catmanip.sim.types`): objects are in their own frame, origin at the centre of the
footprint on the support, resting on z = 0, z up, metres. Visual meshes are unions of closed components
(each watertight, counter-clockwise seen from outside; components may touch or interpenetrate, e.g. a
cup's handle enters its wall), built from :mod:`catmanip.sim.primitives`. Collision parts are convex hulls
with outward normals.

The hand and the gripper do not rest on the table: their frame is the grasp frame of
:mod:`catmanip.tasks`, origin at the point between the fingertips where an object is held (keypoint
``"grasp_center"`` / ``"tcp"``), +z the approach direction (from the palm toward the object), +x the
closing direction (fingers at +x, thumb or second jaw at -x), y = z x x.

Collision part counts: box 1, bottle 3 (body, shoulder, neck), cup 1 + :data:`CUP_WALL_SEGMENTS` (+3 for the
handle), brush 3 (handle, ferrule, bristles), can 1, ball 1, bowl 1 + :data:`BOWL_SECTORS` *
:data:`BOWL_BANDS`, cone 1, hand 1 + n_fingers, gripper 3.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Mapping, Sequence

import numpy as np

from catmanip.exceptions import InputError
from catmanip.sim.meshio import check_color, convex_hull_mesh, signed_volume
from catmanip.sim.primitives import (
    COLLISION_SEGMENTS,
    RADIAL_SEGMENTS,
    box_mesh,
    frustum_hull,
    hexahedron,
    merge_meshes,
    revolve,
    ring_points,
    sector_hull,
    tube_mesh,
)
from catmanip.sim.ranges import PARAM_RANGES, Range
from catmanip.sim.types import AGENT_CATEGORIES, DISTRACTOR_CATEGORIES, TASK_CATEGORIES, Mesh, ObjectModel

__all__ = [
    "BOWL_BANDS",
    "BOWL_SECTORS",
    "CATEGORIES",
    "CUP_WALL_SEGMENTS",
    "DEFAULT_GRIPPER_PARAMS",
    "DEFAULT_HAND_PARAMS",
    "DENSITIES",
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
]

#: Every category made here: the task objects, the distractors, then the hand and the gripper.
CATEGORIES: tuple[str, ...] = TASK_CATEGORIES + DISTRACTOR_CATEGORIES + AGENT_CATEGORIES

#: Thin wall segments in a cup's collision ring.
CUP_WALL_SEGMENTS = 16
#: Angular sectors and latitude bands of a bowl's collision shell.
BOWL_SECTORS = 12
BOWL_BANDS = 3
_TUBE_SEGMENTS = 16  # around a cup handle's tube
_HANDLE_PATH_SEGMENTS = 12  # along a cup handle's arc (a half circle)
_HANDLE_PARTS = 3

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


def _model(
    name: str,
    category: str,
    parts: Sequence[Mesh],
    collision: Sequence[Mesh],
    color: tuple[int, int, int],
    mass: float,
    params: Mapping[str, float],
    keypoints: Mapping[str, Sequence[float] | np.ndarray],
) -> ObjectModel:
    return ObjectModel(
        name=name,
        category=category,
        visual=merge_meshes(parts) if len(parts) > 1 else parts[0],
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
    mesh = box_mesh((-sx / 2, -sy / 2, 0.0), (sx / 2, sy / 2, sz))
    mass = float(np.clip(DENSITIES["box"] * sx * sy * sz, *_BOX_MASS_RANGE))
    keypoints = {"top_center": (0.0, 0.0, sz), "bottom_center": (0.0, 0.0, 0.0)}
    return _model(
        name,
        "box",
        [mesh],
        [box_mesh((-sx / 2, -sy / 2, 0.0), (sx / 2, sy / 2, sz))],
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
    visual = revolve(profile)
    collision = [frustum_hull(rb, 0.0, rb, z1), frustum_hull(rb, z1, rn, z2), frustum_hull(rn, z2, rn, z3)]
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
    tube = tube_mesh(path, radial, binormal, rt, _TUBE_SEGMENTS)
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
    visual = revolve([(0.0, 0.0), (ro, 0.0), (ro, h), (ri, h), (ri, tb), (0.0, tb)])
    collision = [frustum_hull(ro, 0.0, ro, tb)]
    step = 2.0 * np.pi / CUP_WALL_SEGMENTS
    section = [(ri, tb), (ro, tb), (ro, h), (ri, h)]
    collision += [sector_hull(section, k * step, (k + 1) * step) for k in range(CUP_WALL_SEGMENTS)]
    parts = [visual]
    keypoints: dict[str, Sequence[float] | np.ndarray] = {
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
    handle = box_mesh((x0, -wh / 2, 0.0), (x1, wh / 2, th))
    ferrule = box_mesh((x1, -wb / 2, 0.0), (x2, wb / 2, tf))
    zc, tb0, tb1, wb1 = 0.5 * tf, 0.85 * tf, 0.4 * 0.85 * tf, 0.9 * wb
    corners = np.array(
        [
            [x, sy * w / 2, zc + sz * t / 2]
            for sz in (-1, 1)
            for sy in (-1, 1)
            for x, w, t in ((x2, wb, tb0), (x3, wb1, tb1))
        ]
    )
    bristles = hexahedron(corners)
    collision = [
        box_mesh((x0, -wh / 2, 0.0), (x1, wh / 2, th)),
        box_mesh((x1, -wb / 2, 0.0), (x2, wb / 2, tf)),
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
    visual = revolve([(0.0, 0.0), (r, 0.0), (r, h), (0.0, h)])
    mass = DENSITIES["can"] * signed_volume(visual)
    keypoints = {"top_center": (0.0, 0.0, h), "bottom_center": (0.0, 0.0, 0.0)}
    return _model(name, "can", [visual], [frustum_hull(r, 0.0, r, h)], rgb, mass, p, keypoints)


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
    visual = revolve(profile)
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
    visual = revolve(profile)
    collision = [
        convex_hull_mesh(
            np.concatenate(
                [
                    ring_points(g["foot"], 0.0, COLLISION_SEGMENTS),
                    ring_points(g["r_outer_bottom"], tb, COLLISION_SEGMENTS),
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
            collision.append(sector_hull(section, k * step, (k + 1) * step))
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
    visual = revolve([(0.0, 0.0), (r, 0.0), (0.0, h)])
    mass = DENSITIES["cone"] * signed_volume(visual)
    keypoints = {"apex": (0.0, 0.0, h), "bottom_center": (0.0, 0.0, 0.0)}
    return _model(name, "cone", [visual], [frustum_hull(r, 0.0, 0.0, h)], rgb, mass, p, keypoints)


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
    palm = box_mesh((-pl / 2, -pw / 2, -g - pt), (pl / 2, pw / 2, -g))
    boxes = [palm]
    n_front = int(nf) - 1
    pitch = pw / n_front
    fy = min(fw, 0.85 * pitch)  # finger size across y: side by side without overlapping
    for k in range(n_front):
        yc = -pw / 2 + (k + 0.5) * pitch
        boxes.append(box_mesh((pl / 2 - fw, yc - fy / 2, -g), (pl / 2, yc + fy / 2, fl - g)))
    boxes.append(box_mesh((-pl / 2, -fw / 2, -g), (-pl / 2 + fw, fw / 2, fl - g)))  # thumb
    volume = sum(signed_volume(b) for b in boxes)
    keypoints = {
        "grasp_center": (0.0, 0.0, 0.0),
        "palm": (0.0, 0.0, -g),
        "thumb_tip": (-pl / 2 + fw / 2, 0.0, fl - g),
        "finger_tip": (pl / 2 - fw / 2, 0.0, fl - g),
    }
    collision = [box_mesh(b.vertices.min(axis=0), b.vertices.max(axis=0)) for b in boxes]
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
    palm = box_mesh((-half, -pd / 2, z0 - ph), (half, pd / 2, z0))
    pos = box_mesh((w / 2, -fwid / 2, z0), (w / 2 + fth, fwid / 2, z1))
    neg = box_mesh((-w / 2 - fth, -fwid / 2, z0), (-w / 2, fwid / 2, z1))
    parts = [palm, pos, neg]
    volume = sum(signed_volume(b) for b in parts)
    keypoints = {
        "tcp": (0.0, 0.0, 0.0),
        "palm": (0.0, 0.0, z0),
        "finger_pos": (w / 2, 0.0, 0.0),
        "finger_neg": (-w / 2, 0.0, 0.0),
        "flange": (0.0, 0.0, z0 - ph),
    }
    collision = [box_mesh(b.vertices.min(axis=0), b.vertices.max(axis=0)) for b in parts]
    return _model(name, "gripper", parts, collision, rgb, DENSITIES["gripper"] * volume, p, keypoints)


# --------------------------------------------------------------------------------------------------
# By category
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
