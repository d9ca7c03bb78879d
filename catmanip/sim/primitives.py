# SPDX-License-Identifier: BSD-3-Clause
"""Mesh building blocks of the procedural objects: boxes, surfaces of revolution, tubes, convex hulls.

Meshes are :class:`~catmanip.sim.types.Mesh`: (V, 3) float64 vertices in metres and (F, 3) int32 faces,
counter-clockwise seen from outside (outward normals). Every builder returns one closed (watertight)
component; :func:`merge_meshes` puts several in one mesh.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from catmanip.sim.meshio import convex_hull_mesh
from catmanip.sim.types import Mesh

__all__ = [
    "COLLISION_SEGMENTS",
    "RADIAL_SEGMENTS",
    "box_mesh",
    "frustum_hull",
    "hexahedron",
    "merge_meshes",
    "revolve",
    "ring_points",
    "sector_hull",
    "tube_mesh",
]

#: Segments around the axis of surfaces of revolution (visual meshes).
RADIAL_SEGMENTS = 32
#: Segments around the axis of solid collision hulls of revolution.
COLLISION_SEGMENTS = 24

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
    """(8, 3) corners of the box between ``lo`` and ``hi``, ordered ix + 2 iy + 4 iz."""
    return np.array(
        [
            [(lo, hi)[ix][0], (lo, hi)[iy][1], (lo, hi)[iz][2]]
            for iz in (0, 1)
            for iy in (0, 1)
            for ix in (0, 1)
        ],
        dtype=np.float64,
    )


def hexahedron(corners: np.ndarray) -> Mesh:
    """A closed mesh of 8 corners ordered ix + 2 iy + 4 iz (a box or a convex frustum of one)."""
    return Mesh(vertices=np.asarray(corners, dtype=np.float64), faces=_HEX_FACES.copy())


def box_mesh(lo: Sequence[float], hi: Sequence[float]) -> Mesh:
    """The closed axis-aligned box between the (3,) corners ``lo`` and ``hi``, metres."""
    return hexahedron(_box_corners(lo, hi))


def merge_meshes(meshes: Sequence[Mesh]) -> Mesh:
    """One mesh holding the given closed components."""
    vertices, faces, offset = [], [], 0
    for m in meshes:
        vertices.append(m.vertices)
        faces.append(m.faces.astype(np.int64) + offset)
        offset += m.vertices.shape[0]
    return Mesh(vertices=np.concatenate(vertices), faces=np.concatenate(faces).astype(np.int32))


def revolve(profile: Sequence[tuple[float, float]], n: int = RADIAL_SEGMENTS) -> Mesh:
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


def ring_points(radius: float, z: float, n: int, phase: float = 0.0) -> np.ndarray:
    """(n, 3) points on the circle of ``radius`` about the z axis at height ``z`` (metres), from ``phase``."""
    a = phase + 2.0 * np.pi * np.arange(n) / n
    return np.column_stack([radius * np.cos(a), radius * np.sin(a), np.full(n, z)])


def frustum_hull(r0: float, z0: float, r1: float, z1: float, n: int = COLLISION_SEGMENTS) -> Mesh:
    """Convex hull of two coaxial rings (a cylinder, a frustum or, with r1 = 0, a cone)."""
    top = ring_points(r1, z1, n) if r1 > 0 else np.array([[0.0, 0.0, z1]])
    return convex_hull_mesh(np.concatenate([ring_points(r0, z0, n), top]))


def sector_hull(profile: Sequence[tuple[float, float]], a0: float, a1: float) -> Mesh:
    """Convex hull of a cross-section ``(r, z)`` polygon swept from angle a0 to a1 (radians)."""
    pts = [(r * math.cos(a), r * math.sin(a), z) for r, z in profile for a in (a0, a1)]
    return convex_hull_mesh(np.asarray(pts))


def tube_mesh(path: np.ndarray, normals: np.ndarray, binormals: np.ndarray, radius: float, n: int) -> Mesh:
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
