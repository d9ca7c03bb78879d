# SPDX-License-Identifier: BSD-3-Clause
"""Known-answer, reference and invariant tests of catmanip.perception (Python face of the C++ core)."""

from __future__ import annotations

import math
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import catmanip.perception as P
from catmanip import CatmanipError, InputError, PerceptionError
from catmanip._geometry import look_at
from catmanip.io import DEFAULT_INTRINSICS, CameraIntrinsics, RGBDFrame
from catmanip.testing import synthetic


def plane_cloud(normal, d, n=5000, noise=0.0, outliers=0.0, seed=0):
    """Points on the plane n.x + d = 0 in a 1 m square, with gaussian noise and uniform outliers."""
    rng = np.random.default_rng(seed)
    normal = np.asarray(normal, float) / np.linalg.norm(normal)
    a = np.cross(normal, [1.0, 0, 0] if abs(normal[0]) < 0.9 else [0, 1.0, 0])
    a /= np.linalg.norm(a)
    b = np.cross(normal, a)
    uv = rng.uniform(-0.5, 0.5, (n, 2))
    pts = -d * normal + uv[:, :1] * a + uv[:, 1:] * b + rng.normal(0, noise, (n, 1)) * normal
    k = int(outliers * n)
    pts[:k] = rng.uniform(-0.6, 0.6, (k, 3)) - d * normal
    return np.ascontiguousarray(pts, dtype=np.float32)


def visible_centroids(scene, frame, min_height=0.0):
    """Centroids of each object's visible surface above ``min_height`` (metres) in an exact render."""
    cloud = P.depth_to_cloud(frame.depth, DEFAULT_INTRINSICS).astype(np.float64)
    height = cloud @ scene.plane()[:3] + scene.plane()[3]
    return [
        cloud[(frame.labels == i + 1) & (height > min_height)].mean(axis=0) for i in range(len(scene.objects))
    ]


def match(found, truth):
    """Index of the found centroid nearest each true one, and the distances."""
    d = np.linalg.norm(np.asarray(found)[None, :, :] - np.asarray(truth)[:, None, :], axis=2)
    return d.argmin(axis=1), d.min(axis=1)


# ----------------------------------------------------------------------------------------- depth
def test_depth_to_cloud_known_plane():
    K = CameraIntrinsics(width=8, height=6, fx=100.0, fy=110.0, cx=3.5, cy=2.5)
    depth = np.full((6, 8), 1500, np.uint16)
    depth[0, 0] = 0
    cloud = P.depth_to_cloud(depth, K)
    assert cloud.shape == (6, 8, 3) and cloud.dtype == np.float32
    assert np.all(np.isnan(cloud[0, 0]))
    v, u = 4, 6
    np.testing.assert_allclose(cloud[v, u], [(u - 3.5) / 100 * 1.5, (v - 2.5) / 110 * 1.5, 1.5], rtol=1e-6)
    metres = P.depth_to_cloud(depth.astype(np.float32) / 1000.0, K)
    np.testing.assert_allclose(metres, cloud, rtol=1e-6, equal_nan=True)
    ranged = P.depth_to_cloud(depth, K, max_depth=1.0)
    assert np.isnan(ranged).all()


@pytest.mark.parametrize(
    "depth",
    [
        np.zeros((6, 7), np.uint16),
        np.zeros((6, 8), np.int32),
        np.zeros((6, 8, 1), np.uint16),
        np.zeros((8, 6), np.uint16).T,
        [[0] * 8] * 6,
    ],
)
def test_depth_to_cloud_rejects_bad_images(depth):
    K = CameraIntrinsics(width=8, height=6, fx=100.0, fy=100.0, cx=3.5, cy=2.5)
    with pytest.raises(InputError, match="expected"):
        P.depth_to_cloud(depth, K)


def test_all_invalid_depth_gives_no_plane_error():
    depth = np.zeros((480, 640), np.uint16)
    cloud = P.depth_to_cloud(depth, DEFAULT_INTRINSICS)
    with pytest.raises(InputError, match="at least 3 finite points"):
        P.fit_plane(cloud)
    with pytest.raises(InputError):
        P.observe_scene(RGBDFrame(depth=depth, intrinsics=DEFAULT_INTRINSICS))


# ----------------------------------------------------------------------------------------- plane
@pytest.mark.parametrize("d", [0.9, -0.9])
@pytest.mark.parametrize("normal", [(0, 0, -1), (0, -0.6, -0.8), (0.3, -0.5, -0.81), (1, 0, 0)])
def test_fit_plane_known_normal(normal, d):
    pts = plane_cloud(normal, d, n=20000, noise=0.002, outliers=0.3)
    fit = P.fit_plane(pts, distance_threshold=0.01)
    n_true = np.asarray(normal, float) / np.linalg.norm(normal)
    # The fit orients the normal toward the camera at the origin: the origin lies on the side of n_true
    # when d > 0, so the fit is (n_true, d) there and (-n_true, -d) otherwise.
    sign = 1.0 if n_true @ np.zeros(3) + d > 0 else -1.0
    angle = math.degrees(math.acos(np.clip(fit.normal @ (sign * n_true), -1.0, 1.0)))
    assert angle < 0.5
    assert fit.coefficients[3] > 0  # normal toward the camera at the origin
    assert abs(fit.coefficients[3] - d * sign) < 0.002
    assert 0.68 * 20000 < fit.num_inliers < 0.75 * 20000
    assert fit.inliers.shape == (20000,) and fit.inliers.sum() == fit.num_inliers
    assert fit.rms < 0.004


def test_fit_plane_is_seeded_and_axis_constrained():
    floor = plane_cloud((0, -1, 0), 0.5, n=6000, noise=0.001, seed=1)
    wall = plane_cloud((0, 0, -1), 2.0, n=9000, noise=0.001, seed=2)  # the larger plane
    pts = np.concatenate([floor, wall])
    a = P.fit_plane(pts, seed=7)
    b = P.fit_plane(pts, seed=7)
    np.testing.assert_array_equal(a.coefficients, b.coefficients)
    np.testing.assert_array_equal(a.inliers, b.inliers)
    assert abs(a.normal[2]) > 0.99  # the wall wins without a constraint
    c = P.fit_plane(pts, axis=(0, 1, 0), eps_angle=0.2, min_inlier_fraction=0.2)
    assert abs(c.normal[1]) > 0.999
    assert abs(c.coefficients[3] - 0.5) < 0.002


def test_fit_plane_without_plane_raises():
    rng = np.random.default_rng(0)
    cube = rng.uniform(-1, 1, (5000, 3)).astype(np.float32)
    with pytest.raises(PerceptionError, match="no plane"):
        P.fit_plane(cube, min_inlier_fraction=0.3)


# ----------------------------------------------------------------------------------- whole scene
@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_observe_scene_finds_known_objects(seed):
    scene = synthetic.default_scene(seed=seed, num_objects=5)
    exact = synthetic.render(scene)
    # Objects are what stands more than min_height (1 cm) above the plane: the reference is too.
    truth = visible_centroids(scene, exact, min_height=P.SceneParams().min_height)
    noisy = synthetic.render(scene, noise_std=0.002, seed=seed)
    obs = P.observe_scene(P.depth_to_cloud(noisy.depth, DEFAULT_INTRINSICS), noisy.color)
    assert len(obs.objects) == len(scene.objects)
    idx, dist = match([o.centroid for o in obs.objects], truth)
    assert sorted(idx.tolist()) == list(range(len(scene.objects)))  # one-to-one
    assert dist.max() < 0.003
    # The table plane of the scene, within 1 degree and 3 mm.
    plane = scene.plane()
    assert math.degrees(math.acos(min(1.0, obs.plane.normal @ plane[:3]))) < 1.0
    assert abs(obs.plane.coefficients[3] - plane[3]) < 0.003
    # Masks, crops, colours and points agree with each other and with the renderer's labels.
    for i, j in enumerate(idx):
        o = obs.objects[j]
        true_mask = noisy.labels == i + 1
        iou = (o.mask & true_mask).sum() / (o.mask | true_mask).sum()
        assert iou > 0.9
        u0, v0, u1, v1 = o.bbox
        assert o.crop.shape == (v1 - v0 + 1, u1 - u0 + 1, 3)
        assert o.points.shape == (o.num_points, 3) and o.colors.shape == (o.num_points, 3)
        assert o.min_height < 0.02 and o.max_height > 0.04


@pytest.mark.parametrize("seed", [0, 1])
def test_exact_depth_gives_whole_visible_objects(seed):
    scene = synthetic.default_scene(seed=seed, num_objects=6)
    exact = synthetic.render(scene)
    truth = visible_centroids(scene, exact)
    obs = P.observe_scene(
        P.depth_to_cloud(exact.depth, DEFAULT_INTRINSICS), params=P.SceneParams(min_height=0.002)
    )
    assert len(obs.objects) == 6
    idx, dist = match([o.centroid for o in obs.objects], truth)
    assert sorted(idx.tolist()) == list(range(6))
    assert dist.max() < 0.0015
    assert abs(obs.plane.coefficients[3] - scene.plane()[3]) < 1e-4


def test_observe_scene_from_rgbd_frame_equals_cloud_path():
    scene = synthetic.default_scene(seed=5, num_objects=3)
    frame = synthetic.render(scene, noise_std=0.002, seed=5)
    depth_mm = np.round(frame.depth * 1000).astype(np.uint16)
    rgbd = RGBDFrame(depth=depth_mm, intrinsics=DEFAULT_INTRINSICS, color=frame.color)
    a = P.observe_scene(rgbd)
    b = P.observe_scene(P.depth_to_cloud(depth_mm, DEFAULT_INTRINSICS), frame.color)
    assert len(a.objects) == len(b.objects) == 3
    for oa, ob in zip(a.objects, b.objects, strict=True):
        np.testing.assert_array_equal(oa.pixel_indices, ob.pixel_indices)
        np.testing.assert_allclose(oa.T_camera_object, ob.T_camera_object)


def test_pca_axes_match_box_axes():
    # A long box, seen by the camera: its visible points' PCA axes follow the box's own axes.
    box = synthetic.Box(center_xy=(0.0, 0.0), size=(0.20, 0.08, 0.05), yaw=0.4)
    T_camera_table = np.linalg.inv(look_at((0.0, -0.6, 0.7), (0.0, 0.0, 0.0)))
    scene = synthetic.SyntheticScene(T_camera_table=T_camera_table, objects=(box,))
    frame = synthetic.render(scene)
    obs = P.observe_scene(P.depth_to_cloud(frame.depth, DEFAULT_INTRINSICS))
    assert len(obs.objects) == 1
    R_box = scene.object_pose(0)[:3, :3]
    R = obs.objects[0].T_camera_object[:3, :3]
    assert abs(R[:, 0] @ R_box[:, 0]) > 0.99  # the long side
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-9)
    assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-9)
    assert obs.objects[0].extents[0] == pytest.approx(0.20, abs=0.01)


def test_no_objects_is_an_empty_list():
    scene = synthetic.SyntheticScene(
        T_camera_table=np.linalg.inv(look_at((0, -0.7, 0.7), (0, 0, 0))), objects=()
    )
    frame = synthetic.render(scene, noise_std=0.002, seed=0)
    obs = P.observe_scene(P.depth_to_cloud(frame.depth, DEFAULT_INTRINSICS))
    assert obs.objects == ()
    assert (obs.labels == -1).all()
    assert obs.plane.num_inliers > 100000


def test_unorganized_scene_uses_euclidean_clusters():
    scene = synthetic.default_scene(seed=2, num_objects=4)
    frame = synthetic.render(scene)
    cloud = P.depth_to_cloud(frame.depth, DEFAULT_INTRINSICS).reshape(-1, 3)
    cloud = np.ascontiguousarray(cloud[np.isfinite(cloud[:, 0])][::3])
    obs = P.observe_scene(cloud, params=P.SceneParams(min_points=50))
    assert len(obs.objects) == 4
    assert obs.image_size is None and obs.objects[0].mask is None and obs.objects[0].bbox is None
    truth = visible_centroids(scene, frame)
    idx, dist = match([o.centroid for o in obs.objects], truth)
    assert sorted(idx.tolist()) == [0, 1, 2, 3] and dist.max() < 0.005


def test_segment_objects_bridges_missing_depth():
    scene = synthetic.SyntheticScene(
        T_camera_table=np.linalg.inv(look_at((0, -0.6, 0.6), (0, 0, 0))),
        objects=(synthetic.Box(center_xy=(0, 0), size=(0.12, 0.12, 0.12)),),
    )
    frame = synthetic.render(scene)
    cloud = P.depth_to_cloud(frame.depth, DEFAULT_INTRINSICS)
    cols = np.where((frame.labels == 1).any(axis=0))[0]
    mid = cols[len(cols) // 2]
    cloud[:, mid - 2 : mid + 2] = np.nan  # a 4-pixel band of dropped depth through the box
    fit = P.fit_plane(cloud)
    _, count = P.segment_objects(cloud, fit, bridge_radius=0)
    assert count == 2
    labels, count = P.segment_objects(cloud, fit)
    assert count == 1
    assert labels.shape == (480, 640)


def test_segmentation_rejects_bad_parameters():
    cloud = np.zeros((4, 4, 3), np.float32)
    plane = np.array([0, 0, -1, 1.0])
    for kwargs in (
        {"cluster_tolerance": 0},
        {"min_height": 1, "max_height": 0.5},
        {"min_points": 0},
        {"bridge_radius": 99},
        {"max_pixel_gap": 0},
    ):
        with pytest.raises(InputError, match="expected"):
            P.segment_objects(cloud, plane, **kwargs)
    with pytest.raises(InputError, match="unit normal"):
        P.segment_objects(cloud, np.array([0, 0, 0, 1.0]))


# ------------------------------------------------------------------------------------------- knn
def brute_knn(ref, qry, k):
    d = (qry[:, None, :] - ref[None, :, :]) ** 2
    d2 = (d[..., 0] + d[..., 1]) + d[..., 2]  # the same float32 sums as the kd-tree
    order = np.lexsort((np.broadcast_to(np.arange(len(ref)), d2.shape), d2), axis=1)[:, :k]
    return order, np.take_along_axis(d2, order, axis=1)


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("k", [1, 5, 20])
def test_knn_equals_brute_force(seed, k):
    rng = np.random.default_rng(seed)
    ref = rng.normal(size=(700, 3)).astype(np.float32)
    qry = rng.normal(size=(300, 3)).astype(np.float32)
    res = P.knn(ref, k, qry)
    idx, d2 = brute_knn(ref, qry, k)
    np.testing.assert_array_equal(res.indices, idx)
    np.testing.assert_array_equal(res.sq_distances, d2)
    self_res = P.knn(ref, k)
    idx, d2 = brute_knn(ref, ref, k)
    np.testing.assert_array_equal(self_res.indices, idx)
    assert (self_res.indices[:, 0] == np.arange(700)).all()
    excl = P.knn(ref, k, exclude_self=True)
    idx, _ = brute_knn(ref, ref, k + 1)
    np.testing.assert_array_equal(excl.indices, idx[:, 1:])


def test_knn_on_structured_cloud_with_duplicates():
    grid = (
        np.stack(np.meshgrid(*[np.arange(6)] * 3, indexing="ij"), -1).reshape(-1, 3).astype(np.float32) * 0.01
    )
    pts = np.concatenate([grid, grid[:20]])  # exact duplicates and many distance ties
    res = P.knn(pts, 7)
    idx, d2 = brute_knn(pts, pts, 7)
    np.testing.assert_array_equal(res.sq_distances, d2)
    np.testing.assert_array_equal(res.indices, idx)


@pytest.mark.parametrize("k", [1, 40, 180, 190, 600, 1200])
def test_knn_large_k_equals_brute_force(k):
    """Below k*k = 30*N the kd-tree answers, above it brute force (N = 1200: k >= 190): same answers,
    up to k = N, ties by index (a tenth of the points are exact duplicates)."""
    rng = np.random.default_rng(k)
    ref = rng.normal(size=(1200, 3)).astype(np.float32)
    ref[1080:] = ref[:120]
    qry = np.concatenate([rng.normal(size=(150, 3)).astype(np.float32), ref[:50]])
    res = P.knn(ref, k, qry)
    idx, d2 = brute_knn(ref, qry, k)
    np.testing.assert_array_equal(res.indices, idx)
    np.testing.assert_array_equal(res.sq_distances, d2)
    self_res = P.knn(ref, k)
    idx, d2 = brute_knn(ref, ref, k)
    np.testing.assert_array_equal(self_res.indices, idx)
    np.testing.assert_array_equal(self_res.sq_distances, d2)
    excl = P.knn(ref, min(k, 1199), exclude_self=True)
    idx, _ = brute_knn(ref, ref, min(k, 1199) + 1)
    # leaving each point out of its own list: its duplicate (same distance 0) stays
    expected = np.array([row[row != i][: min(k, 1199)] for i, row in enumerate(idx)])
    np.testing.assert_array_equal(excl.indices, expected)


def test_knn_k_equals_n_on_a_lattice_with_ties():
    grid = (
        np.stack(np.meshgrid(*[np.arange(6)] * 3, indexing="ij"), -1).reshape(-1, 3).astype(np.float32) * 0.01
    )
    pts = np.concatenate([grid, grid[:20]])
    res = P.knn(pts, len(pts))
    idx, d2 = brute_knn(pts, pts, len(pts))
    np.testing.assert_array_equal(res.indices, idx)
    np.testing.assert_array_equal(res.sq_distances, d2)


#: A long native call in a child process: prints "computing", then exits 3 on KeyboardInterrupt.
_LONG_CALL = """
import sys, time
import numpy as np
import catmanip.perception as P
case = sys.argv[1]
rng = np.random.default_rng(0)
if case == "knn kd-tree":  # 100,000 identical points: every query scans them all (about 20 s)
    pts = np.zeros((100_000, 3), np.float32)
    call = lambda: P.knn(pts, 1)
elif case == "knn brute force":  # k = 6000 of 10^6 points for 3000 queries (about 25 s)
    pts = rng.random((1_000_000, 3), dtype=np.float32)
    call = lambda: P.knn(pts, 6000, pts[:3000].copy())
else:  # farthest point sampling, 20,000 of 10^6 points (about 20 s)
    pts = rng.random((1_000_000, 3), dtype=np.float32)
    call = lambda: P.farthest_point_sampling(pts, 20_000)
print("computing", flush=True)
try:
    call()
except KeyboardInterrupt:
    sys.exit(3)
print("finished", flush=True)
"""


@pytest.mark.parametrize("case", ["knn kd-tree", "knn brute force", "farthest point sampling"])
def test_long_native_calls_stop_on_ctrl_c(case):
    """SIGINT during a call that would take about 20 s raises KeyboardInterrupt within 2 s."""
    proc = subprocess.Popen(
        [sys.executable, "-c", _LONG_CALL, case], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        assert proc.stdout.readline().strip() == "computing"
        time.sleep(0.5)  # well inside the native call
        sent = time.monotonic()
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
        elapsed = time.monotonic() - sent
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 3, (proc.returncode, out, err)
    assert elapsed < 2.0, f"KeyboardInterrupt came {elapsed:.2f} s after SIGINT"


def test_knn_bad_input():
    pts = np.zeros((5, 3), np.float32)
    with pytest.raises(InputError, match="k <= 5"):
        P.knn(pts, 6)
    with pytest.raises(InputError, match="k <= 4"):
        P.knn(pts, 5, exclude_self=True)
    with pytest.raises(InputError, match="k"):
        P.knn(pts, 0)
    bad = pts.copy()
    bad[2, 1] = np.nan
    with pytest.raises(InputError, match="finite"):
        P.knn(bad, 2)
    with pytest.raises(InputError, match="at least 1"):
        P.knn(np.zeros((0, 3), np.float32), 1)
    with pytest.raises(InputError, match="float32"):
        P.knn(pts.astype(np.float64), 2)


# ------------------------------------------------------------------------------------------- pca
def box_surface(size, n=4000, seed=0):
    """Points uniformly on the surface of an axis-aligned box centred at the origin."""
    rng = np.random.default_rng(seed)
    half = np.asarray(size) / 2
    pts = rng.uniform(-1, 1, (n, 3)) * half
    face = rng.integers(0, 3, n)
    sign = rng.choice([-1.0, 1.0], n)
    pts[np.arange(n), face] = sign * half[face]
    return pts


def random_rotation(seed):
    q = np.random.default_rng(seed).normal(size=4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


@pytest.mark.parametrize("seed", range(5))
def test_pca_frame_known_box(seed):
    R = random_rotation(seed)
    t = np.array([0.1, -0.2, 1.0])
    pts = (box_surface((0.3, 0.15, 0.05), seed=seed) @ R.T + t).astype(np.float32)
    f = P.pca_frame(pts)
    A = f.axes
    for i in range(3):
        assert abs(A[:, i] @ R[:, i]) > 0.999
    np.testing.assert_allclose(A.T @ A, np.eye(3), atol=1e-12)
    assert np.linalg.det(A) == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(f.centroid, t, atol=0.005)
    np.testing.assert_allclose(f.extents, [0.3, 0.15, 0.05], atol=0.008)  # PCA axes are ~1 deg off
    assert np.all(np.diff(f.eigenvalues) < 0)
    # Order-free: a shuffled copy gives the same frame; small noise keeps every sign.
    g = P.pca_frame(np.ascontiguousarray(np.random.default_rng(9).permutation(pts)))
    np.testing.assert_allclose(g.T_camera_object, f.T_camera_object, atol=1e-9)
    noisy = (pts + np.random.default_rng(3).normal(0, 0.001, pts.shape)).astype(np.float32)
    h = P.pca_frame(noisy)
    assert all(h.axes[:, i] @ A[:, i] > 0.99 for i in range(3))


def test_pca_skewness_points_to_the_thin_end():
    # A cone standing on z=0: apex up; x (its axis) must point to the apex whatever the camera sees.
    rng = np.random.default_rng(0)
    h = rng.uniform(0, 1, 20000) ** 0.5  # more points near the base: (1 - z) density
    z = (1 - h) * 0.2
    r = 0.05 * h
    a = rng.uniform(0, 2 * np.pi, 20000)
    pts = np.stack([r * np.cos(a), r * np.sin(a), z], 1)
    for seed in range(3):
        R = random_rotation(seed)
        cloud = (pts @ R.T + [0, 0, 1.0]).astype(np.float32)
        f = P.pca_frame(cloud)
        assert f.axes[:, 0] @ R[:, 2] > 0.99


def test_pca_signs_stable_for_observed_objects_across_noise():
    scene = synthetic.default_scene(seed=4, num_objects=4)
    frames = [synthetic.render(scene, noise_std=0.002, seed=s) for s in range(3)]
    obs = [P.observe_scene(P.depth_to_cloud(f.depth, DEFAULT_INTRINSICS)) for f in frames]
    assert all(len(o.objects) == 4 for o in obs)
    for j in range(4):
        base = obs[0].objects[j].T_camera_object[:3, :3]
        for other in obs[1:]:
            R = other.objects[j].T_camera_object[:3, :3]
            assert np.all(np.einsum("ij,ij->j", base, R) > 0.95), "an axis flipped between noisy frames"


def test_pca_degenerate_input():
    with pytest.raises(InputError, match="at least 3"):
        P.pca_frame(np.zeros((2, 3), np.float32))
    line = np.outer(np.linspace(0, 1, 50), [1, 2, 3]).astype(np.float32)
    with pytest.raises(InputError, match="collinear"):
        P.pca_frame(line)
    with pytest.raises(InputError, match="coincident"):
        P.pca_frame(np.ones((10, 3), np.float32))
    with pytest.raises(InputError, match="non-zero"):
        P.pca_frame(box_surface((1, 1, 1)).astype(np.float32), up=(0, 0, 0))


# ---------------------------------------------------------------------------- resample and voxel
def test_farthest_point_sampling_picks_corners_first():
    rng = np.random.default_rng(0)
    corners = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], np.float32)
    inner = rng.uniform(0.2, 0.8, (500, 3)).astype(np.float32)
    pts = np.concatenate([inner, corners])
    idx = P.farthest_point_sampling(pts, 8)
    assert sorted(idx.tolist()) == list(range(500, 508))
    more = P.farthest_point_sampling(pts[:5], 12)
    assert more.shape == (12,) and sorted(more[:5].tolist()) == [0, 1, 2, 3, 4]
    np.testing.assert_array_equal(more[5:10], more[:5])
    out = P.resample(pts, 64)
    assert out.shape == (64, 3) and out.dtype == np.float32


def test_random_sampling_is_seeded():
    a = P.random_sampling(1000, 100, seed=3)
    b = P.random_sampling(1000, 100, seed=3)
    c = P.random_sampling(1000, 100, seed=4)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    assert len(set(a.tolist())) == 100 and a.min() >= 0 and a.max() < 1000
    padded = P.random_sampling(10, 25, seed=0)
    assert sorted(padded[:10].tolist()) == list(range(10)) and padded.shape == (25,)
    pts = np.random.default_rng(0).normal(size=(50, 3)).astype(np.float32)
    np.testing.assert_array_equal(
        P.resample(pts, 20, method="random", seed=1), pts[P.random_sampling(50, 20, 1)]
    )
    with pytest.raises(InputError, match="method"):
        P.resample(pts, 20, method="poisson")
    with pytest.raises(InputError, match="count"):
        P.farthest_point_sampling(pts, 0)


def test_voxel_grid_known_voxels():
    pts = np.array(
        [[0.01, 0.01, 0.01], [0.03, 0.03, 0.03], [0.11, 0.01, 0.01], [np.nan, 0, 0], [0.19, 0.09, 0.01]],
        np.float32,
    )
    cols = np.array([[0, 0, 0], [100, 50, 10], [10, 20, 30], [1, 1, 1], [30, 40, 50]], np.uint8)
    res = P.voxel_grid(pts, 0.1, cols)
    np.testing.assert_allclose(res.points, [[0.02, 0.02, 0.02], [0.15, 0.05, 0.01]], atol=1e-7)
    np.testing.assert_array_equal(res.colors, [[50, 25, 5], [20, 30, 40]])
    assert P.voxel_grid(pts, 0.1).colors is None
    with pytest.raises(InputError, match="leaf_size"):
        P.voxel_grid(pts, 0.0)
    with pytest.raises(InputError, match="too small"):
        P.voxel_grid(np.array([[0, 0, 0], [1e4, 0, 0]], np.float32), 1e-4)


# ------------------------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    "points",
    [
        np.zeros((10, 2), np.float32),
        np.zeros((10, 3), np.float64),
        np.zeros((10, 3), np.float32)[::2],
        np.zeros((3, 10), np.float32).T,
        np.zeros(30, np.float32),
        "points",
        None,
    ],
)
def test_point_functions_reject_bad_arrays(points):
    for call in (
        lambda: P.fit_plane(points),
        lambda: P.pca_frame(points),
        lambda: P.knn(points, 1),
        lambda: P.farthest_point_sampling(points, 2),
        lambda: P.voxel_grid(points, 0.01),
        lambda: P.observe_scene(points),
    ):
        with pytest.raises(InputError, match="expected"):
            call()


def test_colors_must_match_points():
    pts = np.zeros((10, 3), np.float32)
    with pytest.raises(InputError, match="one RGB colour per point"):
        P.voxel_grid(pts, 0.01, np.zeros((9, 3), np.uint8))
    with pytest.raises(InputError, match="uint8"):
        P.observe_scene(np.zeros((4, 4, 3), np.float32), np.zeros((4, 4, 3), np.float32))


def test_nan_and_inf_points():
    rng = np.random.default_rng(0)
    pts = rng.normal(size=(100, 3)).astype(np.float32)
    pts[7] = [np.nan, 0, 0]
    pts[9] = [0, np.inf, 0]
    for call in (lambda: P.pca_frame(pts), lambda: P.farthest_point_sampling(pts, 5), lambda: P.knn(pts, 3)):
        with pytest.raises(InputError, match="finite"):
            call()
    # Plane fitting, voxel grid and clustering skip invalid points instead.
    plane = plane_cloud((0, 0, -1), 1.0, n=2000)
    plane[::10] = np.nan
    fit = P.fit_plane(plane)
    assert fit.num_inliers == 1800 and not fit.inliers[::10].any()
    assert P.voxel_grid(plane, 0.05).points.shape[0] > 100
    labels, count = P.euclidean_clusters(plane, None, min_points=10, cluster_tolerance=0.1)
    assert count == 1 and (labels[::10] == -1).all()


def test_empty_clouds():
    empty = np.zeros((0, 3), np.float32)
    with pytest.raises(InputError, match="at least 3 finite points"):
        P.fit_plane(empty)
    with pytest.raises(InputError, match="at least 3 points"):
        P.pca_frame(empty)
    with pytest.raises(InputError, match="at least 1"):
        P.farthest_point_sampling(empty, 4)
    res = P.voxel_grid(empty, 0.01)
    assert res.points.shape == (0, 3)
    labels, count = P.euclidean_clusters(empty)
    assert labels.shape == (0,) and count == 0


def _says_what_came(message: str) -> None:
    """A message must not contradict itself: "expected 0 points, got 0", "expected (3, 3), got (3, 3)"."""
    import re

    same = re.search(r"expected (?:width\*height = )?(\S+) points, got (\S+)\b", message)
    assert not (same and same.group(1) == same.group(2)), message


def test_messages_do_not_contradict_themselves(tmp_path):
    from catmanip.io import write_pcd

    for empty in (np.zeros((0, 3), np.float32), np.zeros((0, 5, 3), np.float32)):
        with pytest.raises(InputError, match="at least one point, got an empty one") as err:
            P.observe_scene(empty)
        _says_what_came(str(err.value))
    with pytest.raises(CatmanipError, match="at least one point, got an empty one") as err:
        write_pcd(tmp_path / "e.pcd", np.zeros((0, 3), np.float32))
    _says_what_came(str(err.value))
    with pytest.raises(InputError, match="at least 1x1 pixels, got 0x5") as err:
        P.segment_objects(np.zeros((5, 0, 3), np.float32), np.array([0, 0, -1, 1.0]))
    # NaN reference axes: the shape is right, the entries are not
    pts = box_surface((0.2, 0.1, 0.05)).astype(np.float32)
    pose = np.eye(4)
    pose[0, 1] = np.inf
    for bad in (np.full((3, 3), np.nan), pose):
        with pytest.raises(InputError, match="finite entries, got NaN or inf") as err:
            P.pca_frame(pts, reference_axes=bad)
        assert "got shape" not in str(err.value)
    with pytest.raises(InputError, match=r"got shape \(2, 3\)"):
        P.pca_frame(pts, reference_axes=np.eye(3)[:2])


def test_counts_are_never_truncated():
    pts = np.random.default_rng(0).normal(size=(50, 3)).astype(np.float32)
    with pytest.raises(InputError, match=r"count: expected an integer from 1 to 268435456, got 5.7"):
        P.farthest_point_sampling(pts, 5.7)
    with pytest.raises(InputError, match="count"):
        P.resample(pts, 5.7)
    with pytest.raises(InputError, match="count"):
        P.random_sampling(50, 5.5, 0)
    np.testing.assert_array_equal(P.farthest_point_sampling(pts, 5.0), P.farthest_point_sampling(pts, 5))


def test_segment_objects_refuses_the_zero_plane():
    """Both paths (organized and not) need a plane with a unit normal; (0, 0, 0, 0) used to mean "no plane"
    to the unorganized one, every point a candidate."""
    cloud = plane_cloud([0, 0, 1], -1.0, n=400)
    for pts in (cloud, cloud.reshape(20, 20, 3)):
        for plane in (np.zeros(4), np.array([0, 0, 0, 1.0]), np.array([np.nan, 0, 1, 0])):
            with pytest.raises(InputError, match="unit normal"):
                P.segment_objects(pts, plane)
        with pytest.raises(InputError, match="got None"):
            P.segment_objects(pts, None)
    with pytest.raises(InputError, match="pass plane=None for no plane"):
        P.euclidean_clusters(cloud, np.zeros(4))
    labels, _ = P.euclidean_clusters(cloud, None, min_points=10, cluster_tolerance=0.2)  # all are candidates
    assert (labels >= 0).any()


def test_random_resampling_refuses_nan_points():
    pts = np.random.default_rng(0).normal(size=(50, 3)).astype(np.float32)
    pts[7] = np.nan
    for method in ("random", "fps"):
        with pytest.raises(InputError, match="finite"):
            P.resample(pts, 10, method=method)
    assert np.isfinite(P.resample(pts[8:], 10, method="random")).all()


@pytest.mark.parametrize("yaw", [0.0, 0.3, 1.1])
def test_pca_vertical_axis_points_up_from_every_view(yaw):
    # A tall box: its long axis is vertical. Seen from low and from high above the skewness of the visible
    # points changes sign and size; the up rule keeps the axis pointing up for every view.
    box = synthetic.Box(center_xy=(0.0, 0.0), size=(0.06, 0.05, 0.20), yaw=yaw)
    for eye in [(0, -0.8, 0.35), (0.2, -0.5, 0.8), (-0.3, -0.6, 0.5), (0.05, -0.25, 0.9)]:
        scene = synthetic.SyntheticScene(
            T_camera_table=np.linalg.inv(look_at(eye, (0, 0, 0.05))), objects=(box,)
        )
        frame = synthetic.render(scene, noise_std=0.002, seed=1)
        (obj,) = P.observe_scene(P.depth_to_cloud(frame.depth, DEFAULT_INTRINSICS)).objects
        assert obj.T_camera_object[:3, 0] @ scene.plane()[:3] > 0.97, f"view from {eye}"


def test_pca_reference_axes_keep_a_tracked_object_from_flipping():
    # A bar rotating in the image plane through the point where rule 4 (sensor x) would flip its sign.
    rng = np.random.default_rng(0)
    bar = np.stack(
        [rng.uniform(-0.1, 0.1, 3000), rng.uniform(-0.01, 0.01, 3000), rng.uniform(-0.01, 0.01, 3000)], 1
    )
    previous = None
    for angle in np.linspace(0.0, np.pi, 13):
        c, s = np.cos(angle), np.sin(angle)
        R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
        pts = (bar @ R.T + [0, 0, 1.0]).astype(np.float32)
        free = P.pca_frame(pts)
        tracked = P.pca_frame(pts, reference_axes=previous if previous is not None else free.T_camera_object)
        assert tracked.axes[:, 0] @ R[:, 0] > 0.99  # keeps the sense it started with through 180 degrees
        previous = tracked.T_camera_object
    assert free.axes[:, 0] @ R[:, 0] < -0.99  # without the reference the last frame would have flipped
    with pytest.raises(InputError, match="reference_axes"):
        P.pca_frame(pts, reference_axes=np.eye(2))
    with pytest.raises(InputError, match="orthonormal"):
        P.pca_frame(pts, reference_axes=2 * np.eye(3))
