# SPDX-License-Identifier: BSD-3-Clause
"""Mesh files (OBJ, STL) and user objects for the simulated world, without external mesh packages.

:func:`load_mesh` reads Wavefront OBJ (``v`` and ``f`` statements; polygons are fan-triangulated; ``f v``,
``f v/vt``, ``f v//vn`` and ``f v/vt/vn`` forms; negative indices) and STL (ASCII and binary; coincident
facet corners are merged into shared vertices). :func:`user_object` turns a mesh into an
:class:`~catmanip.sim.types.ObjectModel` in the object-frame convention of :mod:`catmanip.sim.types`, and
:func:`load_objects_json` reads an ``OBJECTS.json`` list of user meshes.

Units: the file's units times ``scale`` are taken as metres.
"""

from __future__ import annotations

import json
import math
import numbers
import struct
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from catmanip.exceptions import DataFileError, InputError
from catmanip.sim.types import Mesh, ObjectModel

__all__ = [
    "DEFAULT_USER_COLOR",
    "DEFAULT_USER_DENSITY",
    "MIN_USER_EXTENT",
    "convex_hull_mesh",
    "load_mesh",
    "load_objects_json",
    "mass_properties",
    "signed_volume",
    "user_object",
]

#: Smallest extent (along x, y and z, after scaling) of a user object, metres. Below it the camera cannot see
#: the object as one: the segmentation gives the lowest 1 cm of every object to the table
#: (:attr:`catmanip.perception.SceneParams.min_height`), and 1 cm spans about 5 pixels from the simulated
#: camera (fx = 615 pixels, 0.8 to 1.2 m from the table's centre). A mesh in millimetres read with
#: ``scale`` 1 (or a ``scale`` 100 times too small) is caught here; the smallest procedural object is 2 cm.
MIN_USER_EXTENT: float = 0.01
#: Colour of a user object whose colour is not given (RGB, 0-255).
DEFAULT_USER_COLOR: tuple[int, int, int] = (150, 150, 150)
#: Density of user objects, kg/m^3 (applied to the volume of the collision hulls).
DEFAULT_USER_DENSITY: float = 500.0

_STL_HEADER = 80
_STL_RECORD = 50
#: Meshes with fewer vertices than this get a single collision hull.
_SMALL_MESH_VERTICES = 64
_DEFAULT_SLABS = 3
_OBJECT_KEYS = frozenset({"path", "category", "scale", "color", "name"})


# --------------------------------------------------------------------------------------------------
# Mesh helpers
# --------------------------------------------------------------------------------------------------


def signed_volume(mesh: Mesh) -> float:
    """Signed volume of a closed triangle mesh (divergence theorem), m^3.

    Positive when the faces are counter-clockwise seen from outside (outward normals). For a mesh made of
    several closed components the volumes add up (overlaps count twice).

    Args:
        mesh: A triangle mesh; (V, 3) float64 vertices, (F, 3) int faces.

    Returns:
        The signed volume in the cube of the vertices' unit.
    """
    v = np.asarray(mesh.vertices, dtype=np.float64)
    f = np.asarray(mesh.faces, dtype=np.int64)
    if f.size == 0:
        return 0.0
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def mass_properties(mesh: Mesh, mass: float) -> tuple[np.ndarray, np.ndarray]:
    """Centre of mass and inertia of a closed mesh of uniform density and the given total mass.

    For a mesh of several closed components (see :mod:`catmanip.sim.families`) overlaps count twice.

    Args:
        mesh: A closed mesh with outward normals (positive signed volume), metres.
        mass: Total mass, kg (> 0).

    Returns:
        ``(com, inertia)``: (3,) float64 centre of mass in the mesh frame, metres, and the (3, 3) float64
        inertia tensor about the centre of mass, axes of the mesh frame, kg m^2.

    Raises:
        InputError: If the mesh has no positive volume or the mass is not > 0.
    """
    if isinstance(mass, bool) or not isinstance(mass, numbers.Real) or not math.isfinite(mass) or mass <= 0:
        raise InputError(f"mass: expected a finite number > 0 (kg), got {mass!r}")
    v = np.asarray(mesh.vertices, dtype=np.float64)
    f = np.asarray(mesh.faces, dtype=np.int64)
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    vol = np.einsum("ij,ij->i", a, np.cross(b, c)) / 6.0  # signed tetrahedra with the origin
    total = float(vol.sum())
    if not total > 0.0:
        raise InputError(
            f"mesh: expected a closed mesh with outward normals (volume > 0), got volume {total!r}"
        )
    com = (vol[:, None] * (a + b + c)).sum(axis=0) / (4.0 * total)
    s = a + b + c
    second = (
        np.einsum("t,ti,tj->ij", vol, a, a)
        + np.einsum("t,ti,tj->ij", vol, b, b)
        + np.einsum("t,ti,tj->ij", vol, c, c)
        + np.einsum("t,ti,tj->ij", vol, s, s)
    ) / 20.0  # integral of x x^T over the solid
    second = second * (mass / total) - mass * np.outer(com, com)
    inertia = np.trace(second) * np.eye(3) - second
    return com, 0.5 * (inertia + inertia.T)


def convex_hull_mesh(points: np.ndarray) -> Mesh:
    """The convex hull of a point set as a closed triangle mesh with outward normals.

    Args:
        points: (N, 3) float array, N >= 4, not all coplanar.

    Returns:
        A :class:`Mesh` holding only the hull's vertices (float64) and its triangles (int32), counter-
        clockwise seen from outside.

    Raises:
        InputError: If the points are fewer than 4, not finite, or span no volume.
    """
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3 or p.shape[0] < 4:
        raise InputError(f"expected (N, 3) points with N >= 4 for a convex hull, got shape {p.shape}")
    if not np.all(np.isfinite(p)):
        raise InputError("expected finite points for a convex hull, got NaN or inf")
    try:
        hull = ConvexHull(p)
    except QhullError as exc:
        raise InputError(
            f"expected points spanning a volume for a convex hull, got a flat set ({exc})"
        ) from exc
    simplices = hull.simplices.copy()
    a, b, c = p[simplices[:, 0]], p[simplices[:, 1]], p[simplices[:, 2]]
    normals = np.cross(b - a, c - a)
    flip = np.einsum("ij,ij->i", normals, hull.equations[:, :3]) < 0.0
    simplices[flip] = simplices[flip][:, ::-1]
    used = np.unique(simplices)
    remap = np.full(p.shape[0], -1, dtype=np.int64)
    remap[used] = np.arange(used.size)
    return Mesh(vertices=p[used].copy(), faces=remap[simplices].astype(np.int32))


# --------------------------------------------------------------------------------------------------
# Readers
# --------------------------------------------------------------------------------------------------


def _obj_index(token: str, n_vertices: int, path: Path, lineno: int) -> int:
    head = token.split("/", 1)[0]
    try:
        idx = int(head)
    except ValueError as exc:
        raise DataFileError(
            f"{path}:{lineno}: expected a face vertex index like '3', '3/1', '3//2' or '3/1/2', got {token!r}"
        ) from exc
    if idx > 0:
        out = idx - 1
    elif idx < 0:
        out = n_vertices + idx
    else:
        raise DataFileError(f"{path}:{lineno}: expected a non-zero (1-based) vertex index, got 0")
    if not 0 <= out < n_vertices:
        raise DataFileError(
            f"{path}:{lineno}: expected a vertex index in 1..{n_vertices} (or -{n_vertices}..-1), got {idx}"
        )
    return out


def _read_obj(path: Path, data: bytes) -> tuple[np.ndarray, np.ndarray]:
    text = data.decode("utf-8", errors="replace")
    vertices: list[tuple[float, float, float]] = []
    faces: list[tuple[int, int, int]] = []
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        tokens = line.split()
        key = tokens[0]
        if key == "v":
            if len(tokens) < 4:
                raise DataFileError(f"{path}:{lineno}: expected 'v x y z', got {raw.strip()!r}")
            try:
                xyz = (float(tokens[1]), float(tokens[2]), float(tokens[3]))
            except ValueError as exc:
                raise DataFileError(
                    f"{path}:{lineno}: expected three numbers after 'v', got {raw.strip()!r}"
                ) from exc
            vertices.append(xyz)
        elif key == "f":
            if len(tokens) < 4:
                raise DataFileError(
                    f"{path}:{lineno}: expected a face with at least 3 vertices, got {raw.strip()!r}"
                )
            idx = [_obj_index(t, len(vertices), path, lineno) for t in tokens[1:]]
            faces.extend((idx[0], idx[k], idx[k + 1]) for k in range(1, len(idx) - 1))
        # other statements (vt, vn, o, g, s, usemtl, ...) are skipped; a file without faces is rejected
    if not vertices or not faces:
        raise DataFileError(
            f"{path}: expected an OBJ mesh with 'v' and 'f' lines, got {len(vertices)} vertices and "
            f"{len(faces)} faces"
        )
    return np.asarray(vertices, dtype=np.float64), np.asarray(faces, dtype=np.int64)


def _read_stl_binary(data: bytes, count: int) -> np.ndarray:
    dtype = np.dtype(
        [("normal", "<f4", (3,)), ("corners", "<f4", (3, 3)), ("attr", "<u2")]
    )  # 50 bytes a facet
    records = np.frombuffer(data, dtype=dtype, count=count, offset=_STL_HEADER + 4)
    return records["corners"].astype(np.float64).reshape(-1, 3)


def _read_stl_ascii(path: Path, data: bytes) -> np.ndarray:
    text = data.decode("ascii", errors="replace")
    corners: list[tuple[float, float, float]] = []
    for lineno, raw in enumerate(text.splitlines(), start=1):
        tokens = raw.split()
        if not tokens or tokens[0] != "vertex":
            continue
        if len(tokens) != 4:
            raise DataFileError(f"{path}:{lineno}: expected 'vertex x y z', got {raw.strip()!r}")
        try:
            corners.append((float(tokens[1]), float(tokens[2]), float(tokens[3])))
        except ValueError as exc:
            raise DataFileError(
                f"{path}:{lineno}: expected three numbers after 'vertex', got {raw.strip()!r}"
            ) from exc
    if len(corners) % 3:
        raise DataFileError(
            f"{path}: expected 3 'vertex' lines per facet in an ASCII STL, got {len(corners)} in all"
        )
    return np.asarray(corners, dtype=np.float64).reshape(-1, 3)


def _looks_ascii_stl(data: bytes) -> bool:
    return data.lstrip()[:5].lower() == b"solid" and data.isascii() and b"vertex" in data


def _read_stl(path: Path, data: bytes) -> tuple[np.ndarray, np.ndarray]:
    binary_count = None
    if len(data) >= _STL_HEADER + 4:
        (n,) = struct.unpack_from("<I", data, _STL_HEADER)
        # An ASCII file whose size happens to fit is still read as ASCII.
        if len(data) == _STL_HEADER + 4 + _STL_RECORD * n and not (_looks_ascii_stl(data)):
            binary_count = n
    if binary_count is not None:
        corners = _read_stl_binary(data, binary_count)
    elif data.lstrip()[:5].lower() == b"solid":
        corners = _read_stl_ascii(path, data)
    else:
        raise DataFileError(
            f"{path}: expected an ASCII STL (starting with 'solid') or a binary STL of 84 + 50 * n bytes, "
            f"got {len(data)} bytes that are neither (truncated or not an STL file)"
        )
    if corners.shape[0] == 0:
        raise DataFileError(f"{path}: expected an STL with at least one facet, got none")
    if not np.all(np.isfinite(corners)):
        raise DataFileError(f"{path}: expected finite vertex coordinates, got NaN or inf")
    vertices, inverse = np.unique(corners, axis=0, return_inverse=True)
    return vertices, inverse.reshape(-1, 3).astype(np.int64)


def load_mesh(path: str | Path) -> Mesh:
    """Reads a triangle mesh from an OBJ or STL file (chosen by the suffix, case-insensitive).

    Faces with a repeated vertex index are dropped. Coordinates are returned as in the file.

    Args:
        path: An ``.obj`` or ``.stl`` file (ASCII or binary STL).

    Returns:
        A :class:`Mesh`: (V, 3) float64 vertices (file units), (F, 3) int32 faces in the file's winding.

    Raises:
        DataFileError: The file is missing, unreadable, of another format, empty, garbled, or holds no
            non-degenerate triangle.
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in (".obj", ".stl"):
        raise DataFileError(f"{p}: expected a mesh file ending in .obj or .stl, got suffix {p.suffix!r}")
    if not p.is_file():
        raise DataFileError(f"{p}: expected an existing mesh file, got a missing path")
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise DataFileError(f"{p}: expected a readable mesh file, got {exc}") from exc
    if not data.strip():
        raise DataFileError(f"{p}: expected a mesh, got an empty file")
    vertices, faces = _read_obj(p, data) if suffix == ".obj" else _read_stl(p, data)
    if not np.all(np.isfinite(vertices)):
        raise DataFileError(f"{p}: expected finite vertex coordinates, got NaN or inf")
    keep = (faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 0] != faces[:, 2])
    faces = faces[keep]
    if faces.shape[0] == 0:
        raise DataFileError(f"{p}: expected at least one non-degenerate triangle, got none")
    return Mesh(vertices=vertices, faces=faces.astype(np.int32))


# --------------------------------------------------------------------------------------------------
# User objects
# --------------------------------------------------------------------------------------------------


def check_color(color: object, what: str) -> tuple[int, int, int]:
    """An RGB colour as three ints in 0..255; raises InputError naming ``what`` otherwise."""
    if isinstance(color, np.ndarray):
        color = color.tolist()
    if (
        not isinstance(color, Sequence)
        or isinstance(color, str)
        or len(color) != 3
        or any(
            isinstance(c, bool) or not isinstance(c, numbers.Integral) or not 0 <= int(c) <= 255
            for c in color
        )
    ):
        raise InputError(f"{what}: expected 3 integers in 0..255 (RGB), got {color!r}")
    return (int(color[0]), int(color[1]), int(color[2]))


def _slab_points(vertices: np.ndarray, faces: np.ndarray, z_lo: float, z_hi: float) -> np.ndarray:
    """Vertices with z in [z_lo, z_hi] plus the points where mesh edges cross z_lo and z_hi."""
    pts = [vertices[(vertices[:, 2] >= z_lo) & (vertices[:, 2] <= z_hi)]]
    edges = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    edges = np.unique(np.sort(edges, axis=1), axis=0)
    a, b = vertices[edges[:, 0]], vertices[edges[:, 1]]
    for zc in (z_lo, z_hi):
        cross = (np.minimum(a[:, 2], b[:, 2]) < zc) & (np.maximum(a[:, 2], b[:, 2]) > zc)
        if np.any(cross):
            pa, pb = a[cross], b[cross]
            t = (zc - pa[:, 2]) / (pb[:, 2] - pa[:, 2])
            pts.append(pa + t[:, None] * (pb - pa))
    return np.concatenate(pts)


def _slab_hulls(vertices: np.ndarray, faces: np.ndarray, n_slabs: int) -> list[Mesh]:
    """Convex hulls of ``n_slabs`` horizontal slices of equal height, stacked along z.

    A slice too thin or flat for a hull is merged into the slice above it (the top one into the one below).
    """
    height = float(vertices[:, 2].max())
    bounds = np.linspace(0.0, height, n_slabs + 1)
    hulls: list[tuple[int, Mesh]] = []  # (index of the lower bound, hull)
    lo = 0
    for k in range(1, n_slabs + 1):
        try:
            hulls.append(
                (lo, convex_hull_mesh(_slab_points(vertices, faces, float(bounds[lo]), float(bounds[k]))))
            )
        except InputError:
            continue  # too flat: grow this slice into the next one
        lo = k
    if lo < n_slabs:  # the top slices were too flat: merge them into the last hull (or make one hull)
        start = hulls.pop()[0] if hulls else 0
        hulls.append((start, convex_hull_mesh(_slab_points(vertices, faces, float(bounds[start]), height))))
    return [h for _, h in hulls]


def user_object(
    path: str | Path,
    category: str,
    scale: float = 1.0,
    color: Sequence[int] | None = None,
    name: str | None = None,
    *,
    n_slabs: int | None = None,
    density: float = DEFAULT_USER_DENSITY,
) -> ObjectModel:
    """An object model from a user's OBJ or STL mesh.

    The mesh is scaled, then translated so that it rests on z = 0 with its footprint centre at the origin:
    the footprint is the set of vertices within ``max(1 mm, 2 % of the height)`` of the lowest one, and its
    centre is the centre of their x-y bounding box. No rotation is applied: the file's z is taken as up. A
    closed mesh with inward normals (negative signed volume) has its faces reversed.

    Collision: ``n_slabs`` horizontal slices of equal height, each replaced by the convex hull of the mesh
    vertices in it plus the points where mesh edges cross its bounding planes (so the hulls together cover
    the mesh). By default one slice (a single hull) for meshes of fewer than 64 vertices, else 3.

    Args:
        path: An ``.obj`` or ``.stl`` file.
        category: The object's category (any non-empty string, e.g. ``"bottle"``).
        scale: Factor from file units to metres, > 0.
        color: RGB 0-255; default :data:`DEFAULT_USER_COLOR`.
        name: Object name; default the file's stem.
        n_slabs: Number of collision slices, 1..16; default as above.
        density: kg/m^3; mass = density * total volume of the collision hulls.

    Returns:
        An :class:`ObjectModel` with ``source`` the path, ``params`` ``{"scale", "sx", "sy", "sz"}`` (the
        scale and the extents in metres) and keypoints ``"bottom_center"`` (origin) and ``"top_center"``
        (``(0, 0, height)``).

    Raises:
        InputError: A bad ``category``, ``scale``, ``color``, ``name``, ``n_slabs`` or ``density``, or an
            object smaller than :data:`MIN_USER_EXTENT` (1 cm) along x, y or z once scaled.
        DataFileError: The file is missing, garbled, or the mesh is degenerate (spans no volume).
    """
    if not isinstance(category, str) or not category.strip():
        raise InputError(f"category: expected a non-empty string, got {category!r}")
    if (
        isinstance(scale, bool)
        or not isinstance(scale, numbers.Real)
        or not math.isfinite(scale)
        or scale <= 0
    ):
        raise InputError(f"scale: expected a finite number > 0, got {scale!r}")
    if (
        isinstance(density, bool)
        or not isinstance(density, numbers.Real)
        or not math.isfinite(density)
        or density <= 0
    ):
        raise InputError(f"density: expected a finite number > 0 (kg/m^3), got {density!r}")
    if n_slabs is not None and (
        isinstance(n_slabs, bool) or not isinstance(n_slabs, numbers.Integral) or not 1 <= n_slabs <= 16
    ):
        raise InputError(f"n_slabs: expected an integer in 1..16 or None, got {n_slabs!r}")
    rgb = DEFAULT_USER_COLOR if color is None else check_color(color, "color")
    p = Path(path)
    if name is not None and (not isinstance(name, str) or not name.strip()):
        raise InputError(f"name: expected a non-empty string or None, got {name!r}")
    mesh = load_mesh(p)
    v = mesh.vertices * float(scale)
    faces = mesh.faces.astype(np.int64)
    used = np.unique(faces)
    lo = v[used].min(axis=0)
    hi = v[used].max(axis=0)
    extent = hi - lo
    if not np.all(extent > 1e-9):
        raise DataFileError(
            f"{p}: expected a mesh spanning a volume, got extents {extent.tolist()} m (flat or a point)"
        )
    if extent.min() < MIN_USER_EXTENT:
        raise InputError(
            f"{p}: expected an object at least {100 * MIN_USER_EXTENT:g} cm along x, y and z (smaller ones the "
            f"camera cannot see: 1 cm spans about 5 pixels at 1.2 m, and the lowest 1 cm counts as table), got "
            f"extents {np.round(extent * 1000, 2).tolist()} mm with scale {float(scale):g}; check the file's "
            "units and the scale (file units times scale are metres)"
        )
    v = v - np.array([0.0, 0.0, lo[2]])
    height = float(extent[2])
    band = max(1e-3, 0.02 * height)
    foot = v[used][v[used][:, 2] <= band]
    centre_xy = 0.5 * (foot[:, :2].min(axis=0) + foot[:, :2].max(axis=0))
    v[:, 0] -= centre_xy[0]
    v[:, 1] -= centre_xy[1]
    # Keep only the vertices the faces use, so stray points affect neither hulls nor bounds.
    remap = np.full(v.shape[0], -1, dtype=np.int64)
    remap[used] = np.arange(used.size)
    v = v[used]
    faces = remap[faces]
    visual = Mesh(vertices=v, faces=faces.astype(np.int32))
    if signed_volume(visual) < 0.0:
        visual = Mesh(vertices=v, faces=faces[:, ::-1].astype(np.int32))
    slabs = n_slabs if n_slabs is not None else (1 if used.size < _SMALL_MESH_VERTICES else _DEFAULT_SLABS)
    try:
        collision = _slab_hulls(v, faces, int(slabs)) if slabs > 1 else [convex_hull_mesh(v)]
    except InputError as exc:
        raise DataFileError(f"{p}: expected a mesh spanning a volume, got a degenerate one ({exc})") from exc
    if not collision:
        raise DataFileError(f"{p}: expected a mesh spanning a volume, got a degenerate one")
    volume = sum(signed_volume(h) for h in collision)
    return ObjectModel(
        name=name if name is not None else p.stem,
        category=category,
        visual=visual,
        collision=tuple(collision),
        color=rgb,
        mass=float(density * volume),
        params={
            "scale": float(scale),
            "sx": float(extent[0]),
            "sy": float(extent[1]),
            "sz": float(extent[2]),
        },
        keypoints={
            "bottom_center": np.zeros(3),
            "top_center": np.array([0.0, 0.0, height]),
        },
        source=str(p),
    )


def load_objects_json(path: str | Path) -> list[ObjectModel]:
    """Reads an ``OBJECTS.json`` list of user meshes.

    The file holds a JSON list of objects ``{"path": str, "category": str, "scale": number (default 1),
    "color": [r, g, b] or null (default grey), "name": str (optional)}``; relative paths are resolved
    against the JSON file's folder. Default names are the files' stems, made unique with ``_2``, ``_3``...

    Args:
        path: The JSON file.

    Returns:
        One :class:`ObjectModel` per entry (see :func:`user_object`), in file order.

    Raises:
        DataFileError: The JSON file or a mesh is missing or garbled, an entry is not an object, has
            unknown or missing keys or a bad value, or two entries have the same explicit name.
    """
    p = Path(path)
    if not p.is_file():
        raise DataFileError(f"{p}: expected an existing OBJECTS.json file, got a missing path")
    try:
        entries = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise DataFileError(f"{p}: expected a JSON list of objects, got unreadable JSON ({exc})") from exc
    if not isinstance(entries, list):
        raise DataFileError(
            f"{p}: expected a JSON list of objects at the top level, got {type(entries).__name__}"
        )
    models: list[ObjectModel] = []
    names: set[str] = set()
    for i, entry in enumerate(entries):
        where = f"{p}: entry {i}"
        if not isinstance(entry, Mapping):
            raise DataFileError(f"{where}: expected an object with 'path' and 'category', got {entry!r}")
        unknown = sorted(set(entry) - _OBJECT_KEYS)
        if unknown:
            raise DataFileError(f"{where}: expected keys among {sorted(_OBJECT_KEYS)}, got unknown {unknown}")
        for key in ("path", "category"):
            if not isinstance(entry.get(key), str) or not entry[key].strip():
                raise DataFileError(
                    f"{where}: expected '{key}' to be a non-empty string, got {entry.get(key)!r}"
                )
        scale = entry.get("scale", 1.0)
        if (
            isinstance(scale, bool)
            or not isinstance(scale, numbers.Real)
            or not math.isfinite(scale)
            or scale <= 0
        ):
            raise DataFileError(f"{where}: expected 'scale' to be a number > 0, got {scale!r}")
        color = entry.get("color")
        if color is not None:
            try:
                color = check_color(color, f"{where}: 'color'")
            except InputError as exc:
                raise DataFileError(str(exc)) from exc
        name = entry.get("name")
        mesh_path = Path(entry["path"])
        if not mesh_path.is_absolute():
            mesh_path = p.parent / mesh_path
        if name is not None:
            if not isinstance(name, str) or not name.strip():
                raise DataFileError(f"{where}: expected 'name' to be a non-empty string, got {name!r}")
            if name in names:
                raise DataFileError(f"{where}: expected unique names, got {name!r} twice")
        else:
            base = mesh_path.stem
            name, k = base, 2
            while name in names:
                name, k = f"{base}_{k}", k + 1
        names.add(name)
        try:
            models.append(user_object(mesh_path, entry["category"], float(scale), color, name))
        except DataFileError:
            raise
        except InputError as exc:
            raise DataFileError(f"{where}: {exc}") from exc
    return models
