# SPDX-License-Identifier: BSD-3-Clause
"""Known-answer tests of the analytic synthetic RGB-D renderer."""

from __future__ import annotations

import math

import numpy as np
import pytest

import catmanip.testing.synthetic as syn
from catmanip._geometry import look_at
from catmanip.exceptions import InputError
from catmanip.io import DEFAULT_INTRINSICS
from catmanip.testing import depth_points

W, H = 640, 480
FX, FY, CX, CY = 615.0, 615.0, 319.5, 239.5


def _to_frame(T_camera_obj: np.ndarray, p_camera: np.ndarray) -> np.ndarray:
    T_obj_camera = np.linalg.inv(T_camera_obj)
    return p_camera @ T_obj_camera[:3, :3].T + T_obj_camera[:3, 3]


def _top_down_scene(objects: tuple = (), height: float = 1.0) -> syn.SyntheticScene:
    return syn.SyntheticScene(np.linalg.inv(look_at((0.0, 0.0, height), (0.0, 0.0, 0.0))), objects)


# ------------------------------------------------------------------------------------------------
# scene geometry (look_at itself: tests/test_geometry.py)
# ------------------------------------------------------------------------------------------------


def test_plane_and_object_pose() -> None:
    box = syn.Box((0.1, -0.05), (0.08, 0.06, 0.1), yaw=0.3)
    cyl = syn.Cylinder((-0.1, 0.05), 0.04, 0.12)
    scene = syn.SyntheticScene(np.linalg.inv(look_at((0.0, -0.6, 0.7), (0.0, 0.0, 0.0))), (box, cyl))
    plane = scene.plane()
    assert plane.shape == (4,) and plane.dtype == np.float64
    assert np.linalg.norm(plane[:3]) == pytest.approx(1.0, abs=1e-12)
    assert plane[3] == pytest.approx(0.7, abs=1e-12)  # camera height above the table
    T_box = scene.object_pose(0)
    T_table_box = np.linalg.inv(scene.T_camera_table) @ T_box
    np.testing.assert_allclose(T_table_box[:3, 3], [0.1, -0.05, 0.05], atol=1e-12)
    np.testing.assert_allclose(T_table_box[:2, 0], [math.cos(0.3), math.sin(0.3)], atol=1e-12)
    T_table_cyl = np.linalg.inv(scene.T_camera_table) @ scene.object_pose(1)
    np.testing.assert_allclose(
        T_table_cyl, [[1, 0, 0, -0.1], [0, 1, 0, 0.05], [0, 0, 1, 0.06], [0, 0, 0, 1]], atol=1e-12
    )
    # Object centre is half its height above the plane.
    assert plane[:3] @ T_box[:3, 3] + plane[3] == pytest.approx(0.05, abs=1e-12)


# ------------------------------------------------------------------------------------------------
# (1) top-down empty table
# ------------------------------------------------------------------------------------------------


def test_top_down_empty_table_depth_is_exact() -> None:
    frame = syn.render(_top_down_scene())
    assert frame.depth.shape == (H, W) and frame.depth.dtype == np.float32
    assert frame.color.shape == (H, W, 3) and frame.color.dtype == np.uint8
    assert frame.labels.shape == (H, W) and frame.labels.dtype == np.int32
    # At 1 m the 1.2 x 0.8 m table covers the whole 640x480 view (0.52 x 0.39 m half-extents).
    assert np.all(frame.labels == 0)
    assert np.max(np.abs(frame.depth - 1.0)) <= 1e-6
    # Flat, uniformly lit plane: a single colour.
    assert len(np.unique(frame.color.reshape(-1, 3), axis=0)) == 1


def test_top_down_table_edges() -> None:
    # From 1.9 m the 1.2 x 0.8 m table covers |u - cx| <= 0.6 * fx / 1.9, |v - cy| <= 0.4 * fy / 1.9.
    frame = syn.render(_top_down_scene(height=1.9))
    v, u = np.nonzero(frame.labels == 0)
    half_u, half_v = 0.6 * FX / 1.9, 0.4 * FY / 1.9
    assert u.min() == math.ceil(CX - half_u) == 126 and u.max() == math.floor(CX + half_u) == 513
    assert v.min() == math.ceil(CY - half_v) == 111 and v.max() == math.floor(CY + half_v) == 368
    nothing = frame.labels == -1
    assert nothing.sum() == W * H - (513 - 126 + 1) * (368 - 111 + 1)
    assert np.all(frame.depth[nothing] == 0.0)
    assert np.all(frame.color[nothing] == 0)
    assert np.max(np.abs(frame.depth[~nothing] - 1.9)) <= 1e-6


def test_top_down_box_top_face_depth() -> None:
    box = syn.Box((0.0, 0.0), (0.1, 0.2, 0.3))
    frame = syn.render(_top_down_scene((box,)))
    mask = frame.labels == 1
    # Top face at z = 0.3 m above the table: depth 0.7 m; footprint |x| <= 0.05, |y| <= 0.1 at 0.7 m.
    assert np.max(np.abs(frame.depth[mask] - 0.7)) <= 1e-6
    v, u = np.nonzero(mask)
    half_u = 0.05 * FX / 0.7
    half_v = 0.1 * FY / 0.7
    assert u.min() == math.ceil(CX - half_u) and u.max() == math.floor(CX + half_u)
    assert v.min() == math.ceil(CY - half_v) and v.max() == math.floor(CY + half_v)


def test_top_down_cylinder_cap_depth() -> None:
    # Camera inside the cylinder's (infinite) column: the top cap is hit, at depth 1 - height.
    cyl = syn.Cylinder((0.0, 0.0), 0.05, 0.2)
    frame = syn.render(_top_down_scene((cyl,)))
    mask = frame.labels == 1
    assert np.max(np.abs(frame.depth[mask] - 0.8)) <= 1e-6
    v, u = np.nonzero(mask)
    r_px = np.hypot(u - CX, v - CY)
    assert r_px.max() <= 0.05 * FX / 0.8
    # Every pixel whose ray passes within the cap disc is labelled.
    inside = np.hypot(*np.meshgrid((np.arange(W) - CX) / FX, (np.arange(H) - CY) / FY)) * 0.8 < 0.05 - 1e-9
    assert np.array_equal(inside, mask)


# ------------------------------------------------------------------------------------------------
# (2) object pixels lie on the object surfaces
# ------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_box_pixels_on_box_surface(seed: int) -> None:
    scene = syn.default_scene(seed, num_objects=5)
    frame = syn.render(scene)
    for i, obj in enumerate(scene.objects):
        if not isinstance(obj, syn.Box):
            continue
        mask = frame.labels == i + 1
        assert mask.sum() > 200
        p = _to_frame(scene.object_pose(i), depth_points(frame.depth, DEFAULT_INTRINSICS)[mask])
        half = 0.5 * np.array(obj.size)
        assert np.all(np.abs(p) <= half + 1e-5)
        on_face = np.min(np.abs(np.abs(p) - half), axis=1)
        assert np.max(on_face) <= 1e-5
        # Some pixels see the top face (z = +half), none the bottom.
        assert np.any(np.abs(p[:, 2] - half[2]) <= 1e-5)
        assert not np.any(np.abs(p[:, 2] + half[2]) <= 1e-7)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_cylinder_pixels_on_cylinder_surface(seed: int) -> None:
    scene = syn.default_scene(seed, num_objects=5)
    frame = syn.render(scene)
    for i, obj in enumerate(scene.objects):
        if not isinstance(obj, syn.Cylinder):
            continue
        mask = frame.labels == i + 1
        assert mask.sum() > 200
        p = _to_frame(scene.object_pose(i), depth_points(frame.depth, DEFAULT_INTRINSICS)[mask])
        rho = np.hypot(p[:, 0], p[:, 1])
        hz = 0.5 * obj.height
        assert np.all(rho <= obj.radius + 1e-5)
        assert np.all(np.abs(p[:, 2]) <= hz + 1e-5)
        on_side = np.abs(rho - obj.radius) <= 1e-5
        on_top = np.abs(p[:, 2] - hz) <= 1e-5
        assert np.all(on_side | on_top)
        assert on_side.sum() > 20 and on_top.sum() > 20


def test_tilted_box_grazing_view() -> None:
    # Camera level with the table plane: only sides are visible, rays nearly parallel to faces.
    box = syn.Box((0.0, 0.0), (0.1, 0.1, 0.1), yaw=math.pi / 4)
    scene = syn.SyntheticScene(np.linalg.inv(look_at((0.0, -0.8, 0.05), (0.0, 0.0, 0.05))), (box,))
    frame = syn.render(scene)
    mask = frame.labels == 1
    assert mask.sum() > 100
    p = _to_frame(scene.object_pose(0), depth_points(frame.depth, DEFAULT_INTRINSICS)[mask])
    half = 0.5 * np.array(box.size)
    assert np.all(np.abs(p) <= half + 1e-5)
    assert np.max(np.min(np.abs(np.abs(p) - half), axis=1)) <= 1e-5


# ------------------------------------------------------------------------------------------------
# (3) table pixels lie on scene.plane()
# ------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", [0, 3, 7])
def test_table_pixels_on_plane(seed: int) -> None:
    scene = syn.default_scene(seed, num_objects=4)
    frame = syn.render(scene)
    mask = frame.labels == 0
    assert mask.sum() > 100_000
    p = depth_points(frame.depth, DEFAULT_INTRINSICS)[mask]
    plane = scene.plane()
    assert plane[3] > 0.0
    assert np.max(np.abs(p @ plane[:3] + plane[3])) <= 1e-5
    # ... and inside the table rectangle.
    q = _to_frame(scene.T_camera_table, p)
    assert np.all(np.abs(q[:, 0]) <= 0.6 + 1e-5) and np.all(np.abs(q[:, 1]) <= 0.4 + 1e-5)
    # Object pixels are above the plane (toward the camera).
    obj = frame.labels > 0
    assert np.all(depth_points(frame.depth, DEFAULT_INTRINSICS)[obj] @ plane[:3] + plane[3] > -1e-5)


# ------------------------------------------------------------------------------------------------
# (4) default_scene determinism and clearance
# ------------------------------------------------------------------------------------------------


def _dist_to_footprint(obj: syn.Box | syn.Cylinder, pts: np.ndarray) -> np.ndarray:
    """Exact distance of table-plane points (N, 2) to an object's footprint (0 inside)."""
    c = np.asarray(obj.center_xy)
    if isinstance(obj, syn.Cylinder):
        return np.maximum(np.linalg.norm(pts - c, axis=1) - obj.radius, 0.0)
    cs, sn = math.cos(obj.yaw), math.sin(obj.yaw)
    rel = pts - c
    local = np.stack([cs * rel[:, 0] + sn * rel[:, 1], -sn * rel[:, 0] + cs * rel[:, 1]], axis=1)
    excess = np.maximum(np.abs(local) - 0.5 * np.array(obj.size[:2]), 0.0)
    return np.linalg.norm(excess, axis=1)


def _footprint_distance(a: syn.Box | syn.Cylinder, b: syn.Box | syn.Cylinder) -> float:
    """Exact distance between two convex footprints (0 if they overlap)."""
    if isinstance(a, syn.Cylinder):
        return float(max(_dist_to_footprint(b, np.array([a.center_xy]))[0] - a.radius, 0.0))
    if isinstance(b, syn.Cylinder):
        return _footprint_distance(b, a)
    # Box-box: minimise the (convex) distance to b along each edge of a by ternary search.
    cs, sn = math.cos(a.yaw), math.sin(a.yaw)
    hx, hy = 0.5 * a.size[0], 0.5 * a.size[1]
    local = [(-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy)]
    corners = [np.array(a.center_xy) + [cs * x - sn * y, sn * x + cs * y] for x, y in local]
    best = math.inf
    for k in range(4):
        p0, p1 = corners[k], corners[(k + 1) % 4]
        lo, hi = 0.0, 1.0
        for _ in range(200):
            m1, m2 = lo + (hi - lo) / 3, hi - (hi - lo) / 3
            d1, d2 = _dist_to_footprint(b, np.array([p0 + m1 * (p1 - p0), p0 + m2 * (p1 - p0)]))
            if d1 < d2:
                hi = m2
            else:
                lo = m1
        best = min(best, float(_dist_to_footprint(b, np.array([p0 + lo * (p1 - p0)]))[0]))
    return best


@pytest.mark.parametrize("seed", [0, 1, 5, 11])
def test_default_scene_deterministic_and_clear(seed: int) -> None:
    a = syn.default_scene(seed, num_objects=6)
    b = syn.default_scene(seed, num_objects=6)
    assert a == b
    assert np.array_equal(a.T_camera_table, b.T_camera_table)
    assert a.objects == b.objects
    np.testing.assert_array_equal(syn.render(a).depth, syn.render(b).depth)
    assert syn.default_scene(seed + 100, num_objects=6) != a

    assert len(a.objects) == 6
    for i, obj in enumerate(a.objects):
        assert isinstance(obj, syn.Box if i % 2 == 0 else syn.Cylinder)
        if isinstance(obj, syn.Box):
            assert all(0.04 <= s <= 0.12 for s in obj.size[:2]) and 0.05 <= obj.size[2] <= 0.15
        else:
            assert 0.025 <= obj.radius <= 0.05 and 0.06 <= obj.height <= 0.20
        assert abs(obj.center_xy[0]) <= 0.3 and abs(obj.center_xy[1]) <= 0.2
    for i in range(len(a.objects)):
        for j in range(i + 1, len(a.objects)):
            assert _footprint_distance(a.objects[i], a.objects[j]) >= 0.06 - 1e-9
    colors = [o.color for o in a.objects] + [a.table_color]
    assert len(set(colors)) == len(colors)

    # Camera 0.9-1.1 m from the table centre, elevated 45-60 degrees.
    eye = np.linalg.inv(a.T_camera_table)[:3, 3]
    assert 0.9 - 1e-9 <= np.linalg.norm(eye) <= 1.1 + 1e-9
    elev = math.degrees(math.asin(eye[2] / np.linalg.norm(eye)))
    assert 45.0 - 1e-9 <= elev <= 60.0 + 1e-9


@pytest.mark.parametrize("seed", [0, 2, 4])
def test_default_scene_objects_fully_visible(seed: int) -> None:
    scene = syn.default_scene(seed, num_objects=8)
    frame = syn.render(scene)
    border = np.zeros((H, W), dtype=bool)
    border[:2] = border[-2:] = True
    border[:, :2] = border[:, -2:] = True
    for i in range(len(scene.objects)):
        mask = frame.labels == i + 1
        assert mask.sum() > 100
        assert not np.any(mask & border)


def test_default_scene_too_many_objects_raises() -> None:
    with pytest.raises(InputError, match="expected"):
        syn.default_scene(0, num_objects=60)


# ------------------------------------------------------------------------------------------------
# (5) noise
# ------------------------------------------------------------------------------------------------


def test_noise_is_seeded_and_keeps_invalid_zero() -> None:
    scene = syn.default_scene(3, num_objects=4)
    clean = syn.render(scene)
    n1 = syn.render(scene, noise_std=0.01, seed=7)
    n2 = syn.render(scene, noise_std=0.01, seed=7)
    n3 = syn.render(scene, noise_std=0.01, seed=8)
    np.testing.assert_array_equal(n1.depth, n2.depth)
    assert not np.array_equal(n1.depth, n3.depth)
    invalid = clean.labels == -1
    assert invalid.sum() > 1000
    for n in (n1, n3):
        assert np.all(n.depth[invalid] == 0.0)
        assert np.all(n.depth[~invalid] > 0.0)
        np.testing.assert_array_equal(n.labels, clean.labels)
        np.testing.assert_array_equal(n.color, clean.color)
    # Noise std scales as noise_std * z^2.
    z = clean.depth[~invalid].astype(np.float64)
    r = (n1.depth[~invalid] - clean.depth[~invalid]) / (0.01 * z * z)
    assert abs(float(np.mean(r))) < 0.02
    assert float(np.std(r)) == pytest.approx(1.0, abs=0.02)
    assert np.array_equal(syn.render(scene, noise_std=0.0, seed=1).depth, clean.depth)


# ------------------------------------------------------------------------------------------------
# (6) input validation
# ------------------------------------------------------------------------------------------------


def _scene() -> syn.SyntheticScene:
    return _top_down_scene((syn.Box((0.0, 0.0), (0.1, 0.1, 0.1)),))


@pytest.mark.parametrize(
    "kwargs",
    [
        {"fx": 0.0},
        {"fy": -1.0},
        {"fx": float("nan")},
        {"cx": float("inf")},
        {"width": 0},
        {"height": -3},
        {"width": 64.0},
        {"noise_std": -0.1},
        {"seed": -1},
    ],
)
def test_render_bad_input_raises(kwargs: dict) -> None:
    with pytest.raises(InputError, match="expected"):
        syn.render(_scene(), **kwargs)


def test_render_bad_scene_raises() -> None:
    with pytest.raises(InputError, match="expected"):
        syn.render("not a scene")  # type: ignore[arg-type]


@pytest.mark.parametrize(
    "T",
    [
        np.eye(3),
        np.diag([2.0, 1.0, 1.0, 1.0]),  # scaled
        np.diag([-1.0, 1.0, 1.0, 1.0]),  # reflection
        np.array([[1.0, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 1, 1]]),  # bad last row
        np.full((4, 4), np.nan),
    ],
)
def test_scene_bad_transform_raises(T: np.ndarray) -> None:
    with pytest.raises(InputError, match="expected"):
        syn.SyntheticScene(T, ())


def test_bad_objects_raise() -> None:
    with pytest.raises(InputError, match="expected"):
        syn.Box((0.0, 0.0), (0.1, 0.0, 0.1))
    with pytest.raises(InputError, match="expected"):
        syn.Box((0.0, 0.0), (0.1, 0.1))  # type: ignore[arg-type]
    with pytest.raises(InputError, match="expected"):
        syn.Cylinder((0.0, 0.0), -0.1, 0.1)
    with pytest.raises(InputError, match="expected"):
        syn.Cylinder((0.0, 0.0), 0.1, 0.0)
    with pytest.raises(InputError, match="expected"):
        syn.Box((0.0, 0.0), (0.1, 0.1, 0.1), color=(0, 0, 300))
    with pytest.raises(InputError, match="expected"):
        syn.SyntheticScene(np.eye(4), ("box",))  # type: ignore[arg-type]
    with pytest.raises(InputError, match="expected"):
        syn.SyntheticScene(np.eye(4), (), table_size=(1.0, 0.0))
    with pytest.raises(InputError, match="expected"):
        _scene().object_pose(1)
    with pytest.raises(InputError, match="expected"):
        syn.default_scene(0, num_objects=-1)
    assert issubclass(InputError, ValueError)


def test_scene_stores_readonly_copy() -> None:
    T = np.linalg.inv(look_at((0.0, 0.0, 1.0), (0.0, 0.0, 0.0)))
    scene = syn.SyntheticScene(T, [syn.Cylinder((0.0, 0.0), 0.05, 0.1)])  # type: ignore[arg-type]
    T[0, 3] = 5.0
    assert scene.T_camera_table[0, 3] == 0.0
    assert isinstance(scene.objects, tuple)
    with pytest.raises(ValueError):
        scene.T_camera_table[0, 0] = 2.0
