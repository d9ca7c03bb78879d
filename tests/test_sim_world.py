# SPDX-License-Identifier: BSD-3-Clause
"""The MuJoCo world: exact depth and instance rendering, physics, welds, layouts, camera sampling, depth
noise, and the perception core on a rendered noisy scene."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import time

import numpy as np
import pytest

from catmanip.exceptions import InputError, RendererError
from catmanip.sim.gl import select_gl_backend

# MuJoCo reads MUJOCO_GL on its first import: choose the backend before anything imports it.
try:
    os.environ.setdefault("MUJOCO_GL", select_gl_backend())
except RendererError as _err:  # pragma: no cover - machines without EGL / OSMesa
    pytest.skip(f"no headless OpenGL backend for MuJoCo: {_err}", allow_module_level=True)

from catmanip.io.camera import DEFAULT_INTRINSICS, CameraIntrinsics
from catmanip.perception import depth_to_cloud, observe_scene
from catmanip.sim.layout import look_at, sample_camera, sample_layout
from catmanip.sim.noise import apply_depth_noise
from catmanip.sim.render import RenderOutput
from catmanip.sim.types import Mesh, ObjectModel
from catmanip.sim.world import World
from catmanip.testing import planar_pose

TABLE = (1.2, 0.8)
DEFAULT_K = DEFAULT_INTRINSICS
OFF_CENTRE_K = CameraIntrinsics(640, 480, 540.0, 540.0, 281.25, 266.75)
SMALL_K = CameraIntrinsics(320, 240, 300.0, 300.0, 200.0, 100.0)


# ------------------------------------------------------------------------------------------------ helpers


def box_model(
    name: str,
    size: tuple[float, float, float],
    *,
    category: str = "box",
    color: tuple[int, int, int] = (200, 60, 50),
    mass: float = 0.2,
) -> ObjectModel:
    """A box ``size`` = (x, y, z) metres standing on z = 0, centred on the origin in x and y."""
    sx, sy, sz = size
    # Vertex index 4 * ix + 2 * iy + iz.
    v = np.array([[x, y, z] for x in (-sx / 2, sx / 2) for y in (-sy / 2, sy / 2) for z in (0.0, sz)])
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    faces = np.array([t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))], dtype=np.int32)
    mesh = Mesh(vertices=v, faces=faces)
    params = {"sx": sx, "sy": sy, "sz": sz}
    return ObjectModel(name, category, mesh, (mesh,), color, mass, params=params)


def test_box_helper_faces_point_outward() -> None:
    m = box_model("b", (0.1, 0.2, 0.3))
    v, f = m.visual.vertices, m.visual.faces
    normals = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    centre_to_face = v[f].mean(axis=1) - np.array([0, 0, 0.15])
    assert np.all(np.einsum("ij,ij->i", normals, centre_to_face) > 0)


def box_surface_distance(points_obj: np.ndarray, size: tuple[float, float, float]) -> np.ndarray:
    """Unsigned distance (metres) of (N, 3) object-frame points to the surface of a :func:`box_model` box."""
    half = np.asarray(size) / 2
    q = np.abs(points_obj - np.array([0.0, 0.0, half[2]])) - half
    outside = np.linalg.norm(np.maximum(q, 0.0), axis=1)
    inside = np.minimum(q.max(axis=1), 0.0)
    return np.abs(outside + inside)


def world_points(depth: np.ndarray, K: CameraIntrinsics, T_world_camera: np.ndarray) -> np.ndarray:
    """(H, W, 3) float64 world points of a depth image (NaN where invalid)."""
    cloud = depth_to_cloud(np.ascontiguousarray(depth, dtype=np.float32), K).astype(np.float64)
    return cloud @ T_world_camera[:3, :3].T + T_world_camera[:3, 3]


def analytic_table_depth(K: CameraIntrinsics, T_world_camera: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """z-depth of the table-top plane z = 0 along every pixel's ray, and where the ray hits the top."""
    v, u = np.mgrid[0 : K.height, 0 : K.width].astype(np.float64)
    rays_cam = np.stack([(u - K.cx) / K.fx, (v - K.cy) / K.fy, np.ones_like(u)], axis=-1)
    rays_world = rays_cam @ T_world_camera[:3, :3].T
    origin = T_world_camera[:3, 3]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = -origin[2] / rays_world[..., 2]  # the camera-frame ray has z = 1, so t is the z-depth
    hit = origin + t[..., None] * rays_world
    on_top = (t > 0) & (np.abs(hit[..., 0]) <= TABLE[0] / 2) & (np.abs(hit[..., 1]) <= TABLE[1] / 2)
    return t, on_top


CAMERA_POSES = [
    look_at((0.0, -0.6, 0.8), (0.0, 0.0, 0.0)),
    look_at((0.35, -0.5, 0.6), (0.05, 0.05, 0.0)),
    look_at((-0.3, -0.9, 0.5), (0.1, 0.0, 0.05)),
    look_at((0.0, 0.0, 1.1), (0.0, 0.0, 0.0)),  # straight down
]


@pytest.fixture(scope="module")
def empty_world() -> World:
    with World([], [], table_size=TABLE) as world:
        yield world


# ------------------------------------------------------------------------------------------------ backend


def test_gl_backend_is_set_and_mujoco_imports() -> None:
    assert os.environ["MUJOCO_GL"] in ("egl", "osmesa", "glfw", "glx")
    assert select_gl_backend() == os.environ["MUJOCO_GL"]


def test_select_gl_backend_names_what_it_tried(monkeypatch: pytest.MonkeyPatch) -> None:
    from catmanip.sim import gl as gl_module

    monkeypatch.delenv("MUJOCO_GL")
    monkeypatch.delitem(sys.modules, "mujoco", raising=False)  # as if mujoco had not been imported yet
    monkeypatch.setattr(gl_module, "_probe_backend", lambda name, timeout=60.0: (False, "no library"))
    with pytest.raises(RendererError) as info:
        select_gl_backend()
    message = str(info.value)
    for part in ("MUJOCO_GL=egl", "MUJOCO_GL=osmesa", "libegl1 libgl1-mesa-dri", "libosmesa6"):
        assert part in message
    monkeypatch.setattr(gl_module, "_probe_backend", lambda name, timeout=60.0: (name == "osmesa", "no"))
    assert select_gl_backend() == "osmesa"
    assert os.environ["MUJOCO_GL"] == "osmesa"


def test_select_gl_backend_refuses_after_mujoco_was_imported(monkeypatch: pytest.MonkeyPatch) -> None:
    import mujoco  # noqa: F401  (already imported by the tests above)

    monkeypatch.delenv("MUJOCO_GL")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(RendererError, match="imported before MUJOCO_GL"):
        select_gl_backend()


#: Run in a fresh interpreter without MUJOCO_GL or a display: imports every package of catmanip and every sim
#: module, builds and steps a world, prints the environment variables that changed, then renders (which must
#: fail, saying what to call). OpenCV, which adds its library folder to LD_LIBRARY_PATH when imported, is
#: imported by catmanip only when an image is read or written.
_ENV_PROBE = """
import json, os
before = dict(os.environ)
import numpy as np
import catmanip, catmanip.cli, catmanip.decision, catmanip.io, catmanip.perception, catmanip.pipeline
import catmanip.robot, catmanip.sim, catmanip.tasks, catmanip.viz
from catmanip.exceptions import RendererError
from catmanip.sim import demos, execute, families, generate, gl, layout, mjcf, render, run_plan, sampling, world
box = families.make_box("box", {"sx": 0.05, "sy": 0.05, "sz": 0.05}, (200, 50, 50))
w = world.World([box], [np.eye(4)])
w.step(10)
changed = sorted(k for k in set(before) | set(os.environ) if before.get(k) != os.environ.get(k))
try:
    w.render()
    message = None
except RendererError as err:
    message = str(err)
print(json.dumps({"changed": changed, "render": message}))
"""


def test_importing_sim_and_building_a_world_leave_the_environment_alone() -> None:
    hidden = ("MUJOCO_GL", "PYOPENGL_PLATFORM", "DISPLAY", "WAYLAND_DISPLAY")
    env = {k: v for k, v in os.environ.items() if k not in hidden}
    proc = subprocess.run(
        [sys.executable, "-W", "ignore", "-c", _ENV_PROBE],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["changed"] == []
    # Without the set-up call MuJoCo fell back to glfw, which has no display here: the error names the call.
    assert out["render"] is not None and "catmanip.sim.gl.select_gl_backend()" in out["render"]


# ------------------------------------------------------------------------------------------------ rendering


@pytest.mark.parametrize("K", [DEFAULT_K, OFF_CENTRE_K, SMALL_K], ids=["centred", "off-centre", "small"])
@pytest.mark.parametrize("cam", range(len(CAMERA_POSES)))
def test_table_depth_matches_ray_plane_intersection(
    empty_world: World, K: CameraIntrinsics, cam: int
) -> None:
    T = CAMERA_POSES[cam]
    empty_world.set_camera(T, K)
    out = empty_world.render()
    assert out.depth.shape == (K.height, K.width) and out.instance.shape == (K.height, K.width)
    expected, on_top = analytic_table_depth(K, T)
    seen = out.instance == 0
    # Every pixel whose ray hits the top sees the table, up to the one-pixel rim of the silhouette.
    assert np.count_nonzero(on_top & ~seen) <= 2 * (K.width + K.height)
    check = on_top & seen
    assert np.count_nonzero(check) > 0.3 * K.width * K.height
    err = np.abs(out.depth[check].astype(np.float64) - expected[check])
    assert err.max() < 1e-3
    assert np.median(err) < 1e-4
    # Depth is 0 exactly where nothing is hit.
    np.testing.assert_array_equal(out.depth > 0, out.instance >= 0)


def test_principal_point_sign() -> None:
    """A point on the optical axis of an off-centre camera lands on pixel (cx, cy), not its mirror."""
    K = CameraIntrinsics(640, 480, 600.0, 600.0, 250.0, 300.0)
    marker = box_model("marker", (0.02, 0.02, 0.02), color=(255, 255, 0))
    T_cam = look_at((0.0, 0.0, 0.8), (0.0, 0.0, 0.01))
    with World([marker], [planar_pose()], intrinsics=K, T_world_camera=T_cam) as world:
        out = world.render()
    v, u = np.nonzero(out.instance == 1)
    assert abs(u.mean() - K.cx) < 1.0 and abs(v.mean() - K.cy) < 1.0


BOXES = [
    ((0.10, 0.06, 0.08), planar_pose(0.08, 0.05, yaw=0.4)),
    ((0.05, 0.12, 0.15), planar_pose(-0.15, -0.02, yaw=-1.1)),
]


@pytest.fixture(scope="module")
def box_world() -> World:
    models = [box_model(f"box_{i}", size, color=(200, 60 + 90 * i, 50)) for i, (size, _) in enumerate(BOXES)]
    with World(models, [T for _, T in BOXES], table_size=TABLE) as world:
        yield world


@pytest.mark.parametrize("K", [DEFAULT_K, OFF_CENTRE_K], ids=["centred", "off-centre"])
@pytest.mark.parametrize("cam", range(3))
def test_object_depth_back_projects_onto_its_box(box_world: World, K: CameraIntrinsics, cam: int) -> None:
    T_world_camera = CAMERA_POSES[cam]
    box_world.set_camera(T_world_camera, K)
    out = box_world.render()
    pts = world_points(out.depth, K, T_world_camera)
    for i, (size, T_world_box) in enumerate(BOXES):
        mask = out.instance == 1 + i
        assert np.count_nonzero(mask) > 500
        p_obj = (pts[mask] - T_world_box[:3, 3]) @ T_world_box[:3, :3]
        assert box_surface_distance(p_obj, size).max() < 1e-3


@pytest.mark.parametrize("K", [DEFAULT_K, OFF_CENTRE_K], ids=["centred", "off-centre"])
@pytest.mark.parametrize("cam", range(3))
def test_instance_masks_match_projected_boxes(box_world: World, K: CameraIntrinsics, cam: int) -> None:
    T_world_camera = CAMERA_POSES[cam]
    box_world.set_camera(T_world_camera, K)
    out = box_world.render()
    pts = world_points(out.depth, K, T_world_camera)
    valid = out.depth > 0
    for i, (size, T_world_box) in enumerate(BOXES):
        on_box = np.zeros(valid.shape, dtype=bool)
        p_obj = (pts[valid] - T_world_box[:3, 3]) @ T_world_box[:3, :3]
        on_box[valid] = box_surface_distance(p_obj, size) < 1e-3
        mask = out.instance == 1 + i
        iou = np.count_nonzero(mask & on_box) / np.count_nonzero(mask | on_box)
        assert iou > 0.95


def test_render_output_types_and_segmentation_switch(box_world: World) -> None:
    box_world.set_camera(CAMERA_POSES[0], DEFAULT_K)
    full = box_world.render()
    fast = box_world.render(segmentation=False)
    assert isinstance(full, RenderOutput) and fast.instance is None
    assert full.color.dtype == np.uint8 and full.color.shape == (480, 640, 3)
    assert full.depth.dtype == np.float32 and full.instance.dtype == np.int32
    np.testing.assert_array_equal(full.depth, fast.depth)
    np.testing.assert_array_equal(full.color, fast.color)
    assert set(np.unique(full.instance).tolist()) == {-1, 0, 1, 2}
    # The boxes differ in colour from the table in the colour image.
    table_rgb = np.median(full.color[full.instance == 0], axis=0)
    box_rgb = np.median(full.color[full.instance == 1], axis=0)
    assert np.abs(table_rgb - box_rgb).max() > 30


def test_render_speed_smoke() -> None:
    rng = np.random.default_rng(3)
    models = [
        box_model(
            f"b{i}", tuple(rng.uniform(0.04, 0.12, 3)), color=tuple(int(c) for c in rng.integers(0, 256, 3))
        )
        for i in range(8)
    ]
    with World(models, sample_layout(models, rng), T_world_camera=sample_camera(rng)) as world:
        world.render()
        times = {}
        for seg in (False, True):
            start = time.perf_counter()
            for _ in range(5):
                out = world.render(segmentation=seg)
            times[seg] = (time.perf_counter() - start) / 5
            assert out.color.shape == (480, 640, 3) and out.color.dtype == np.uint8
            assert out.depth.shape == (480, 640) and out.depth.dtype == np.float32
            if seg:
                assert out.instance.shape == (480, 640) and out.instance.dtype == np.int32
                assert out.instance.max() <= 8
    assert all(t > 0 for t in times.values())  # timings are not asserted


def test_odd_names_and_growing_the_image() -> None:
    models = [
        box_model('mug "1" <&>', (0.05, 0.05, 0.05)),
        box_model("hand:left", (0.04, 0.04, 0.02), category="hand"),
    ]
    with World(
        models, [planar_pose(), planar_pose(z=0.3)], intrinsics=SMALL_K, T_world_camera=CAMERA_POSES[0]
    ) as world:
        assert world.render().depth.shape == (240, 320)
        world.set_camera(intrinsics=DEFAULT_K)
        out = world.render()
        assert out.depth.shape == (480, 640) and np.count_nonzero(out.instance == 1) > 100
        assert set(world.object_poses()) == {'mug "1" <&>', "hand:left"}
        world.weld("hand:left", 'mug "1" <&>')
        assert world.welded() == [("hand:left", 'mug "1" <&>')]


def test_close_and_context_manager() -> None:
    world = World([box_model("b", (0.05, 0.05, 0.05))], [planar_pose()])
    with world:
        world.render(segmentation=False)
    world.close()  # idempotent
    with pytest.raises(RendererError):
        world.render()
    world.step(5)  # physics still works


def test_bad_arguments_raise_input_error() -> None:
    b = box_model("b", (0.05, 0.05, 0.05))
    with pytest.raises(InputError):
        World([b], [])
    with pytest.raises(InputError):
        World([b, b], [planar_pose(), planar_pose()])
    with pytest.raises(InputError):
        World([b], [np.eye(3)])
    with pytest.raises(InputError, match="fx must equal fy"):
        World([b], [planar_pose()], intrinsics=CameraIntrinsics(640, 480, 600.0, 610.0, 320.0, 240.0))
    with World([b], [planar_pose()]) as world:
        bad = np.eye(4)
        bad[0, 0] = 2.0
        with pytest.raises(InputError):
            world.set_camera(bad)
        with pytest.raises(InputError):
            world.set_mocap_pose("b", np.eye(4))  # not an agent


# ------------------------------------------------------------------------------------------------ physics


def test_dropped_box_settles_on_the_table() -> None:
    b = box_model("b", (0.08, 0.06, 0.1), mass=0.3)
    with World([b], [planar_pose(0.1, -0.05, 0.05, yaw=0.3)]) as world:
        assert world.settle(max_time=2.0)
        T = world.object_poses()["b"]
    assert abs(T[2, 3] - 0.0) < 1e-3  # the box frame is at its base: resting height 0
    assert abs(T[0, 3] - 0.1) < 2e-3 and abs(T[1, 3] + 0.05) < 2e-3
    assert T[2, 2] > 0.9999  # upright


def test_poses_read_from_physics_are_rotations() -> None:
    # The integrator's quaternions drift from unit length; object_poses and kinematic_poses turn them into
    # rotations all the same (the quaternion is normalised before it is converted).
    from catmanip._checks import check_transform
    from catmanip.sim.types import KinematicBody

    b = box_model("b", (0.08, 0.06, 0.1))
    hand = box_model("hand", (0.05, 0.05, 0.03), category="hand")
    kin = KinematicBody("link", T_world_body=planar_pose(0.3, 0.2, 0.3))
    with World([b, hand], [planar_pose(), planar_pose(z=0.3)], kinematic_bodies=[kin]) as world:
        q = np.array([0.9, 0.2, -0.3, 0.1])  # |q| = 0.99: not a unit quaternion
        world.data.qpos[3:7] = q
        world.data.mocap_quat[:] = 1.3 * q
        poses = {**world.object_poses(), **world.kinematic_poses()}
    for name, T in poses.items():
        check_transform(T, name, tol=1e-9)
        assert np.abs(T[:3, :3].T @ T[:3, :3] - np.eye(3)).max() < 1e-12, name
        np.testing.assert_allclose(T[:3, :3], poses["b"][:3, :3], atol=1e-12)  # the same rotation for all


def test_timestep_and_step() -> None:
    with World([box_model("b", (0.05, 0.05, 0.05))], [planar_pose(z=0.2)]) as world:
        assert world.model.opt.timestep == pytest.approx(0.002)
        world.step(50)
        assert world.time == pytest.approx(0.1)
        assert world.object_poses()["b"][2, 3] < 0.2 - 0.5 * 9.81 * 0.1**2 + 0.01


def test_weld_carries_object_with_mocap_hand_and_release_drops_it() -> None:
    b = box_model("b", (0.06, 0.06, 0.1), mass=0.2)
    hand = box_model("hand", (0.05, 0.05, 0.03), category="hand", mass=0.5, color=(220, 200, 180))
    T_hand = planar_pose(0.0, 0.0, 0.25)
    with World([b, hand], [planar_pose(), T_hand]) as world:
        assert world.settle()
        assert world.object_poses()["hand"][2, 3] == pytest.approx(0.25)  # mocap: no gravity
        T_hand = planar_pose(0.0, 0.0, 0.1)  # resting on the box's top face
        world.set_mocap_pose("hand", T_hand)
        world.step(5)
        before = world.object_poses()
        world.weld("hand", "b")
        assert world.welded() == [("hand", "b")]
        world.step(1)
        assert np.abs(world.object_poses()["b"] - before["b"]).max() < 1e-4  # no jump on activation
        T_rel = np.linalg.inv(before["hand"]) @ before["b"]
        for k in range(150):  # lift by 0.15 m and move 0.15 m along x, turning 0.3 rad
            T_hand = planar_pose(0.001 * (k + 1), 0.0, 0.1 + 0.001 * (k + 1), yaw=0.002 * (k + 1))
            world.set_mocap_pose("hand", T_hand)
            world.step(2)
        world.step(50)
        now = world.object_poses()
        assert np.abs(np.linalg.inv(now["hand"]) @ now["b"] - T_rel).max() < 2e-3
        assert now["b"][2, 3] > 0.14
        out = world.render()
        assert np.count_nonzero(out.instance == 1) > 100 and np.count_nonzero(out.instance == 2) > 100
        world.release("hand")
        assert world.welded() == []
        assert world.settle(max_time=2.0)
        final = world.object_poses()["b"]
    assert abs(final[2, 3]) < 1e-3  # fell back onto the table
    assert abs(final[0, 3] - 0.15) < 0.01


def test_rigid_weld_holds_a_fast_hand_s_object_exactly() -> None:
    """A hand moving 2 m/s: the soft weld lets the object trail by a centimetre (it catches up once the hand
    stops), a rigid weld keeps it where the hand holds it at every step; release frees it as before."""
    trails = {}
    for rigid in (False, True):
        b = box_model("b", (0.06, 0.06, 0.1), mass=0.2)
        hand = box_model("hand", (0.05, 0.05, 0.03), category="hand", mass=0.5, color=(220, 200, 180))
        with World([b, hand], [planar_pose(), planar_pose(0.0, 0.0, 0.1)]) as world:
            assert world.settle()
            before = world.object_poses()
            T_rel = np.linalg.inv(before["hand"]) @ before["b"]
            world.weld("hand", "b", rigid=rigid)
            worst = 0.0
            for k in range(60):  # 4 mm a 2 ms step, up and along x, turning
                world.set_mocap_pose(
                    "hand", planar_pose(0.004 * (k + 1), 0.0, 0.1 + 0.002 * (k + 1), yaw=0.01 * k)
                )
                world.step(1)
                now = world.object_poses()
                worst = max(
                    worst, float(np.linalg.norm((np.linalg.inv(now["hand"]) @ now["b"] - T_rel)[:3, 3]))
                )
            trails[rigid] = worst
            world.release("hand", "b")
            assert world.welded() == []
            assert world.settle(max_time=2.0)
            assert world.object_poses()["b"][2, 3] < 0.035  # fell onto the table (upright or on a side)
    assert trails[False] > 5e-3  # the soft constraint alone trails a fast hand
    assert trails[True] < 1e-6


# ------------------------------------------------------------------------------------------------ sampling


def test_sample_layout_is_valid_and_seeded() -> None:
    models = [box_model(f"b{i}", (0.08, 0.05 + 0.01 * i, 0.1)) for i in range(6)]
    poses = sample_layout(models, np.random.default_rng(7), TABLE, margin=0.05, min_gap=0.02)
    again = sample_layout(models, np.random.default_rng(7), TABLE, margin=0.05, min_gap=0.02)
    assert all(np.array_equal(a, b) for a, b in zip(poses, again, strict=True))
    radii = [float(np.max(np.hypot(*m.visual.vertices[:, :2].T))) for m in models]
    for i, (Ti, ri) in enumerate(zip(poses, radii, strict=True)):
        assert Ti.shape == (4, 4) and Ti[2, 3] == 0.0 and Ti[2, 2] == pytest.approx(1.0)
        assert abs(Ti[0, 3]) <= TABLE[0] / 2 - 0.05 - ri + 1e-12
        assert abs(Ti[1, 3]) <= TABLE[1] / 2 - 0.05 - ri + 1e-12
        for Tj, rj in zip(poses[i + 1 :], radii[i + 1 :], strict=True):
            assert np.hypot(*(Ti[:2, 3] - Tj[:2, 3])) >= ri + rj + 0.02 - 1e-12


def test_sample_layout_raises_for_too_many_objects() -> None:
    models = [box_model(f"b{i}", (0.2, 0.2, 0.1)) for i in range(40)]
    with pytest.raises(InputError, match="more objects than fit on the table"):
        sample_layout(models, np.random.default_rng(0), TABLE)
    with pytest.raises(InputError, match="more objects than fit on the table"):
        sample_layout([box_model("huge", (1.0, 1.0, 0.1))], np.random.default_rng(0), TABLE)


def test_sample_camera_looks_at_target_with_table_at_the_bottom() -> None:
    rng = np.random.default_rng(11)
    target = np.array([0.05, -0.02, 0.03])
    for _ in range(20):
        T = sample_camera(rng, target=tuple(target))
        R, eye = T[:3, :3], T[:3, 3]
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
        assert np.linalg.det(R) == pytest.approx(1.0)
        d = np.linalg.norm(target - eye)
        assert 0.8 - 1e-9 <= d <= 1.2 + 1e-9
        elevation = np.degrees(np.arcsin((eye - target)[2] / d))
        assert 35 - 1e-9 <= elevation <= 65 + 1e-9
        np.testing.assert_allclose(R[:, 2], (target - eye) / d, atol=1e-12)  # optical axis at the target
        assert R[2, 1] == pytest.approx(-math.cos(math.radians(elevation)))  # image down is world down
        assert abs(R[2, 0]) < 1e-12  # image right is horizontal
        assert eye[1] < target[1]  # in front of the table


# ------------------------------------------------------------------------------------------------ noise


def _exact_depth() -> np.ndarray:
    depth = np.full((120, 160), 1.0, dtype=np.float32)
    depth[40:80, 50:110] = 0.8  # an object 20 cm in front
    depth[:10] = 0.0  # nothing hit
    return depth


def test_noise_is_seeded_pure_and_keeps_invalid_pixels_zero() -> None:
    depth = _exact_depth()
    original = depth.copy()
    a = apply_depth_noise(depth, np.random.default_rng(5))
    b = apply_depth_noise(depth, np.random.default_rng(5))
    c = apply_depth_noise(depth, np.random.default_rng(6))
    np.testing.assert_array_equal(depth, original)  # pure
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    assert a.dtype == np.float32 and a.shape == depth.shape
    assert np.all(a[depth == 0] == 0)
    assert np.all(a >= 0)
    np.testing.assert_allclose(a[a > 0] * 1000, np.round(a[a > 0] * 1000), atol=1e-3)  # whole millimetres


def test_noise_parts_switch_off_and_behave() -> None:
    depth = _exact_depth()
    rng = np.random.default_rng
    off = dict(edge_dropout=False, holes=False, quantize_mm=False)
    np.testing.assert_array_equal(apply_depth_noise(depth, rng(0), sigma_at_1m=0.0, **off), depth)
    q = apply_depth_noise(depth + 0.0004, rng(0), sigma_at_1m=0.0, edge_dropout=False, holes=False)
    np.testing.assert_allclose(q[depth > 0], depth[depth > 0], atol=1e-6)
    # Axial noise: std ~ sigma_at_1m * z**2.
    flat = np.full((400, 400), 2.0, dtype=np.float32)
    noisy = apply_depth_noise(flat, rng(1), sigma_at_1m=0.0015, **off)
    assert np.std(noisy - flat) == pytest.approx(0.0015 * 4.0, rel=0.03)
    # Edge dropout removes pixels only next to the 20 cm step or the invalid band.
    drop = apply_depth_noise(
        depth, rng(2), sigma_at_1m=0.0, edge_dropout=True, holes=False, quantize_mm=False
    )
    lost = (drop == 0) & (depth > 0)
    assert 0 < np.count_nonzero(lost) < 600
    v, u = np.nonzero(lost)
    near_step = (
        (np.abs(v - 39.5) <= 1) | (np.abs(v - 79.5) <= 1) | (np.abs(u - 49.5) <= 1) | (np.abs(u - 109.5) <= 1)
    )
    assert np.all(near_step | (v == 10))
    # Holes: some pixels away from edges are dropped.
    holes = apply_depth_noise(
        depth, rng(3), sigma_at_1m=0.0, edge_dropout=False, holes=True, quantize_mm=False
    )
    assert np.count_nonzero((holes == 0) & (depth > 0)) > 0


def test_noise_rejects_bad_input() -> None:
    with pytest.raises(InputError):
        apply_depth_noise(np.zeros((4, 4), dtype=np.uint16), np.random.default_rng(0))
    with pytest.raises(InputError):
        apply_depth_noise(np.zeros((4, 4), dtype=np.float32), 0)


# ------------------------------------------------------------------------------------------------ perception


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_perception_segments_rendered_noisy_scene(seed: int) -> None:
    rng = np.random.default_rng(seed)
    models = [
        box_model(f"b{i}", (*rng.uniform(0.05, 0.1, 2), rng.uniform(0.05, 0.12)), color=(60 * i, 200, 100))
        for i in range(4)
    ]
    poses = sample_layout(models, rng, table_size=(0.8, 0.6), min_gap=0.06)
    with World(models, poses, T_world_camera=sample_camera(rng)) as world:
        out = world.render()
        K = world.intrinsics
    noisy = apply_depth_noise(out.depth, rng)
    observation = observe_scene(depth_to_cloud(noisy, K))
    assert len(observation.objects) == 4
    exact = depth_to_cloud(out.depth, K)
    truth = np.array([exact[out.instance == 1 + i].mean(axis=0) for i in range(4)])
    found = np.array([o.centroid for o in observation.objects])
    dist = np.linalg.norm(truth[:, None] - found[None], axis=2)
    assert np.all(dist.min(axis=1) < 0.01)
    assert sorted(dist.argmin(axis=1).tolist()) == [0, 1, 2, 3]  # one observed object per box
