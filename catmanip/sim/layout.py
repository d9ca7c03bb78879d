# SPDX-License-Identifier: BSD-3-Clause
"""The scene layout: where objects rest on the table and where the camera looks from.

Frames and units: the world frame has z up and the table top is the rectangle ``|x| <= L/2, |y| <= W/2``
at z = 0 (as in :class:`catmanip.sim.world.World`); poses are 4x4 float64 ``T_world_object`` /
``T_world_camera`` (OpenCV camera frame: x right, y down, z forward); metres, radians (angles given in
degrees say so). :func:`look_at` is the project's one camera-pose helper (from :mod:`catmanip._geometry`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from catmanip._geometry import look_at
from catmanip.exceptions import InputError
from catmanip.sim.types import ObjectModel

__all__ = ["look_at", "sample_camera", "sample_layout"]


def _footprint_radius(model: ObjectModel) -> float:
    """Radius of the bounding circle of the model's footprint about its origin (metres)."""
    v = np.asarray(model.visual.vertices, dtype=np.float64)
    return float(np.max(np.hypot(v[:, 0], v[:, 1]))) if len(v) else 0.0


def sample_layout(
    models: Sequence[ObjectModel],
    rng: np.random.Generator,
    table_size: tuple[float, float] = (1.2, 0.8),
    margin: float = 0.05,
    min_gap: float = 0.02,
    *,
    max_tries: int = 2000,
) -> list[np.ndarray]:
    """Random non-overlapping resting poses for objects on the table top.

    Each footprint is bounded by the circle about the object origin through its farthest visual vertex
    (so any yaw fits). Circles stay ``margin`` inside the table edge and ``min_gap`` apart. Objects are
    placed largest first by rejection sampling; after ``max_tries`` failed draws in total the layout
    starts over, at most 20 times.

    Args:
        models: The objects to place (pass those that rest on the table, not the agents).
        rng: Random generator (the layout is a pure function of its state).
        table_size: (length along x, width along y) of the table top, metres.
        margin: Clearance between a footprint circle and the table edge, metres.
        min_gap: Clearance between two footprint circles, metres.
        max_tries: Draws per attempt before starting over.

    Returns:
        One (4, 4) float64 ``T_world_object`` per model, in the order given: a random yaw about world z
        and the origin on the table top (z = 0).

    Raises:
        InputError: bad arguments, or the objects cannot be fitted ("more objects than fit on the table").
    """
    if not isinstance(rng, np.random.Generator):
        raise InputError(f"rng: expected a numpy.random.Generator, got {type(rng).__name__}")
    length, width = (float(s) for s in table_size)
    if not (length > 0 and width > 0 and margin >= 0 and min_gap >= 0):
        raise InputError(
            f"table_size must be positive and margin/min_gap non-negative, got {table_size}, {margin}, {min_gap}"
        )
    radii = np.array([_footprint_radius(m) for m in models], dtype=np.float64)
    half = np.array([length / 2 - margin, width / 2 - margin])
    too_big = [m.name for m, r in zip(models, radii, strict=True) if r > half.min()]
    if too_big:
        raise InputError(
            f"more objects than fit on the table: {too_big} do not fit on a {length} x {width} m table with a "
            f"{margin} m margin; use a larger table or smaller objects"
        )
    order = np.argsort(-radii, kind="stable")
    for _attempt in range(20):
        centres = np.zeros((len(models), 2))
        placed: list[int] = []
        tries = 0
        for i in order:
            r = radii[i]
            while tries < max_tries:
                tries += 1
                c = rng.uniform(-(half - r), half - r)
                if all(np.hypot(*(c - centres[j])) >= r + radii[j] + min_gap for j in placed):
                    centres[i] = c
                    placed.append(int(i))
                    break
            else:
                break
        if len(placed) == len(models):
            poses = []
            for i in range(len(models)):
                yaw = rng.uniform(-math.pi, math.pi)
                T = np.eye(4)
                T[:2, :2] = [[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]]
                T[:2, 3] = centres[i]
                poses.append(T)
            return poses
    raise InputError(
        f"more objects than fit on the table: could not place {len(models)} objects (footprint radii "
        f"{np.round(radii, 3).tolist()} m) {min_gap} m apart on a {length} x {width} m table with a {margin} m "
        "margin; use fewer or smaller objects, a larger table or a smaller gap"
    )


def sample_camera(
    rng: np.random.Generator,
    target: Sequence[float] = (0.0, 0.0, 0.0),
    distance: tuple[float, float] = (0.8, 1.2),
    elevation_deg: tuple[float, float] = (35.0, 65.0),
    azimuth_deg: tuple[float, float] = (-40.0, 40.0),
) -> np.ndarray:
    """A random camera looking at ``target`` from the front of the table and above.

    The camera sits at ``target + d * (cos(el) sin(az), -cos(el) cos(az), sin(el))``: azimuth 0 is the front
    (world -y side), positive azimuth moves it toward +x; elevation is above the table plane. It looks at
    the target with image "down" toward world -z, so the table is at the bottom of the image.

    Args:
        rng: Random generator.
        target: (3,) world point looked at, metres.
        distance: (min, max) distance to the target, metres (uniform).
        elevation_deg: (min, max) elevation, degrees (uniform).
        azimuth_deg: (min, max) azimuth, degrees (uniform).

    Returns:
        (4, 4) float64 ``T_world_camera`` (OpenCV camera frame).
    """
    if not isinstance(rng, np.random.Generator):
        raise InputError(f"rng: expected a numpy.random.Generator, got {type(rng).__name__}")
    d = rng.uniform(*distance)
    el = math.radians(rng.uniform(*elevation_deg))
    az = math.radians(rng.uniform(*azimuth_deg))
    if not (d > 0 and -math.pi / 2 < el <= math.pi / 2):
        raise InputError(
            f"distance must be > 0 and elevation in (-90, 90] degrees, got {d}, {math.degrees(el)}"
        )
    t = np.asarray(target, dtype=np.float64)
    eye = t + d * np.array([math.cos(el) * math.sin(az), -math.cos(el) * math.cos(az), math.sin(el)])
    return look_at(eye, t)
