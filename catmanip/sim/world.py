# SPDX-License-Identifier: BSD-3-Clause
"""A MuJoCo table-top world: physics for a few rigid objects and exact RGB-D + instance rendering.

Frames and units:
    * Poses are 4x4 float64 homogeneous transforms ``T_a_b`` (pose of frame ``b`` in frame ``a``,
      ``p_a = T_a_b @ p_b``); metres, radians, seconds, kilograms.
    * The world frame has z up; the table top is the rectangle ``|x| <= L/2, |y| <= W/2`` at z = 0.
    * Object frames are those of :class:`catmanip.sim.types.ObjectModel` (origin at the centre of the
      footprint, z up, the object resting on z = 0).
    * The camera frame is OpenCV's (x right, y down, z forward). MuJoCo's cameras look down their -z
      axis with y up; :class:`World` converts (``R_mujoco = R_opencv @ diag(1, -1, -1)``).
    * Pixel ``(u, v)`` (column, row; pixel centres at integers) sees the ray
      ``((u - cx) / fx, (v - cy) / fy, 1)`` in the camera frame; depth is the camera-frame z of the hit.

The GL backend: MuJoCo picks its OpenGL platform from the environment variable ``MUJOCO_GL`` when it is
first imported, so this module imports ``mujoco`` lazily (:func:`_mujoco`) after :func:`select_gl_backend`
has set the variable.

Exact depth (the MuJoCo pitfall): :class:`mujoco.Renderer` linearises its depth buffer with the near and
far planes ``model.vis.map.znear/zfar * model.stat.extent``, where ``stat.extent`` is derived at compile
time from the model's geometry unless ``<statistic extent>`` is given, and it returns the *far plane*
(``50 * extent`` by default, e.g. 141.78 m for an extent of 2.84 m) -- not 0 -- wherever no geometry is
hit. :class:`World` therefore fixes the clip planes itself (``depth_range``), sets the projection of the
scene camera from the intrinsics on every frame, reads the reversed-z float depth buffer once per frame
together with the colour image and maps "nothing hit" (buffer value 0) to depth 0.
"""

from __future__ import annotations

import logging
import math
import os
import subprocess
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from html import escape
from types import ModuleType
from typing import TYPE_CHECKING, Any

import numpy as np

from catmanip._checks import check_transform
from catmanip.exceptions import InputError, RendererError
from catmanip.sim.types import AGENT_CATEGORIES, Mesh, ObjectModel

if TYPE_CHECKING:
    from catmanip.io.camera import CameraIntrinsics

__all__ = [
    "KinematicBody",
    "KinematicGeom",
    "RenderOutput",
    "World",
    "look_at",
    "sample_camera",
    "sample_layout",
    "select_gl_backend",
]

_LOG = logging.getLogger(__name__)


# --------------------------------------------------------------------------------------------------
# GL backend selection and the lazy mujoco import
# --------------------------------------------------------------------------------------------------

#: The headless backends tried in order, with the Debian packages each needs.
_BACKENDS: tuple[tuple[str, str], ...] = (("egl", "libegl1 libgl1-mesa-dri"), ("osmesa", "libosmesa6"))

_PROBE_CODE = """
import mujoco
xml = '<mujoco><visual><global offwidth="8" offheight="8"/></visual><worldbody><geom size="1"/></worldbody></mujoco>'
model = mujoco.MjModel.from_xml_string(xml)
ctx = mujoco.GLContext(8, 8)
ctx.make_current()
con = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_100)
con.free()
ctx.free()
"""


def _probe_backend(name: str, timeout: float = 60.0) -> tuple[bool, str]:
    """Creates a GL context and a MuJoCo render context with ``MUJOCO_GL=name`` in a subprocess."""
    env = dict(os.environ, MUJOCO_GL=name)
    env.pop("PYOPENGL_PLATFORM", None)
    try:
        proc = subprocess.run(
            [sys.executable, "-c", _PROBE_CODE],
            env=env,
            capture_output=True,
            text=True,
            timeout=timeout,
            check=False,
        )
    except (OSError, subprocess.TimeoutExpired) as err:
        return False, str(err)
    if proc.returncode == 0:
        return True, ""
    lines = [line for line in proc.stderr.strip().splitlines() if line.strip()]
    return False, lines[-1] if lines else f"exit status {proc.returncode}"


def select_gl_backend() -> str:
    """Chooses MuJoCo's OpenGL platform and puts it into ``os.environ["MUJOCO_GL"]``.

    A value already in ``MUJOCO_GL`` is kept as it is (and not checked). Otherwise ``"egl"`` and then
    ``"osmesa"`` are probed, each in a subprocess that creates an offscreen context, and the first that
    works is set. Call this before anything imports ``mujoco``: MuJoCo reads the variable only on its first
    import. Once set, the variable is the answer: a second call returns it without probing again.

    Returns:
        The backend name, e.g. ``"egl"``.

    Raises:
        RendererError: no backend works (the message names the values tried, why each failed and the
            Debian packages to install), or ``mujoco`` was already imported without ``MUJOCO_GL`` on a
            machine without a display.
    """
    current = os.environ.get("MUJOCO_GL", "").strip()
    if current:
        return current
    if "mujoco" in sys.modules:
        if os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"):
            return "glfw"
        raise RendererError(
            "mujoco was imported before MUJOCO_GL was set, so it cannot use a headless GL backend any more; "
            "call catmanip.sim.world.select_gl_backend() (or set MUJOCO_GL=egl / osmesa) before importing mujoco"
        )
    failures = []
    for name, packages in _BACKENDS:
        ok, why = _probe_backend(name)
        if ok:
            os.environ["MUJOCO_GL"] = name
            _LOG.info("MuJoCo GL backend: %s", name)
            return name
        failures.append(f"MUJOCO_GL={name} failed ({why}); it needs the Debian packages: {packages}")
    raise RendererError(
        "no headless OpenGL backend works for MuJoCo's renderer; tried "
        + "; ".join(failures)
        + ". Install one of them (apt-get install libegl1 libgl1-mesa-dri, or libosmesa6) or set MUJOCO_GL."
    )


def _mujoco() -> ModuleType:
    """Imports ``mujoco`` after the GL backend has been chosen (:func:`select_gl_backend`)."""
    if "mujoco" not in sys.modules:
        select_gl_backend()
    import mujoco

    return mujoco


# --------------------------------------------------------------------------------------------------
# Small geometry helpers
# --------------------------------------------------------------------------------------------------


def _check_pose(T: Any, what: str) -> np.ndarray:
    """A validated (4, 4) float64 rigid transform."""
    return check_transform(T, what)


def _quat_from_matrix(R: np.ndarray) -> np.ndarray:
    """(4,) unit quaternion (w, x, y, z) of a (3, 3) rotation matrix."""
    q = np.empty(4)
    _mujoco().mju_mat2Quat(q, np.ascontiguousarray(R, dtype=np.float64).ravel())
    return q


def _matrix_from_quat(q: np.ndarray) -> np.ndarray:
    """(3, 3) rotation matrix of a quaternion (w, x, y, z); normalises it."""
    w, x, y, z = np.asarray(q, dtype=np.float64) / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def _pose(pos: np.ndarray, quat: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = _matrix_from_quat(quat)
    T[:3, 3] = pos
    return T


def _floats(values: np.ndarray) -> str:
    """Space-separated shortest round-trip floats for MJCF attributes."""
    return " ".join(repr(float(v)) for v in np.asarray(values, dtype=np.float64).ravel())


def _hull_volume(vertices: np.ndarray) -> float:
    """Volume of the convex hull of (N, 3) points (0 when degenerate)."""
    from scipy.spatial import ConvexHull, QhullError

    try:
        return float(ConvexHull(vertices).volume)
    except (QhullError, ValueError):
        return 0.0


def _footprint_radius(model: ObjectModel) -> float:
    """Radius of the bounding circle of the model's footprint about its origin (metres)."""
    v = np.asarray(model.visual.vertices, dtype=np.float64)
    return float(np.max(np.hypot(v[:, 0], v[:, 1]))) if len(v) else 0.0


def _bounding_radius(model: ObjectModel) -> float:
    """Radius of the bounding sphere of the model's visual mesh about its origin (metres)."""
    v = np.asarray(model.visual.vertices, dtype=np.float64)
    return float(np.max(np.linalg.norm(v, axis=1))) if len(v) else 0.0


def _check_mesh(mesh: Mesh, what: str) -> tuple[np.ndarray, np.ndarray]:
    if not isinstance(mesh, Mesh):
        raise InputError(f"{what}: expected a catmanip.sim.types.Mesh, got {type(mesh).__name__}")
    v = np.asarray(mesh.vertices, dtype=np.float64)
    f = np.asarray(mesh.faces)
    if v.ndim != 2 or v.shape[1] != 3 or len(v) < 4 or not np.all(np.isfinite(v)):
        raise InputError(f"{what}: expected (V >= 4, 3) finite vertices, got shape {v.shape}")
    if f.ndim != 2 or f.shape[1] != 3 or len(f) < 1 or f.min() < 0 or f.max() >= len(v):
        raise InputError(f"{what}: expected (F, 3) faces indexing the {len(v)} vertices, got shape {f.shape}")
    return v, f.astype(np.int64)


# --------------------------------------------------------------------------------------------------
# Layout and camera sampling
# --------------------------------------------------------------------------------------------------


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


def look_at(eye: Sequence[float] | np.ndarray, target: Sequence[float] | np.ndarray) -> np.ndarray:
    """OpenCV camera pose at ``eye`` looking at ``target``, image "down" as close as possible to world -z.

    Args:
        eye: (3,) camera position, world frame, metres.
        target: (3,) point looked at, world frame, metres.

    Returns:
        (4, 4) float64 ``T_world_camera`` (camera +z toward the target). Looking straight down, image right
        is world +x.

    Raises:
        InputError: the points coincide or are not finite 3-vectors.
    """
    e = np.asarray(eye, dtype=np.float64).reshape(-1)
    t = np.asarray(target, dtype=np.float64).reshape(-1)
    if e.shape != (3,) or t.shape != (3,) or not (np.all(np.isfinite(e)) and np.all(np.isfinite(t))):
        raise InputError(f"eye/target: expected finite 3-vectors, got {e.tolist()} and {t.tolist()}")
    f = t - e
    if not np.linalg.norm(f) > 1e-12:
        raise InputError(f"eye and target must differ, got both {e.tolist()}")
    z = f / np.linalg.norm(f)
    down = np.array([0.0, 0.0, -1.0])
    y = down - (down @ z) * z
    if np.linalg.norm(y) < 1e-9:
        y = np.array([0.0, -1.0, 0.0]) - z[1] * z
    y /= np.linalg.norm(y)
    x = np.cross(y, z)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, y, z, e
    return T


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


# --------------------------------------------------------------------------------------------------
# Rendering
# --------------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class RenderOutput:
    """One rendered frame.

    Attributes:
        color: (H, W, 3) uint8 RGB.
        depth: (H, W) float32 camera-frame z of the visible surface, metres; 0 where nothing is hit.
        instance: (H, W) int32 instance ids: -1 background, 0 table, ``1 + i`` for ``World.models[i]``;
            None when rendered with ``segmentation=False``.
    """

    color: np.ndarray
    depth: np.ndarray
    instance: np.ndarray | None


class _Renderer:
    """One offscreen GL context with a MuJoCo render context, reused for every frame."""

    def __init__(self, world: World) -> None:
        mj = _mujoco()
        k = world.intrinsics
        self.width, self.height = k.width, k.height
        model = world.model
        model.vis.global_.offwidth = max(int(model.vis.global_.offwidth), k.width)
        model.vis.global_.offheight = max(int(model.vis.global_.offheight), k.height)
        self.gl = None
        self.con = None
        try:
            self.gl = mj.GLContext(k.width, k.height)
            self.gl.make_current()
            self.con = mj.MjrContext(model, mj.mjtFontScale.mjFONTSCALE_100.value)
        except Exception as err:
            self.close()
            raise RendererError(
                f"could not create an offscreen OpenGL context with MUJOCO_GL={os.environ.get('MUJOCO_GL')!r}: "
                f"{err}; install libegl1 libgl1-mesa-dri (egl) or libosmesa6 (osmesa)"
            ) from err
        mj.mjr_setBuffer(mj.mjtFramebuffer.mjFB_OFFSCREEN.value, self.con)
        self.con.readDepthMap = mj.mjtDepthMap.mjDEPTH_ZEROFAR
        self.scene = mj.MjvScene(model, maxgeom=model.ngeom + 16)
        self.option = mj.MjvOption()
        self.option.geomgroup[:] = 0
        self.option.geomgroup[World.VISUAL_GROUP] = 1
        self.camera = mj.MjvCamera()
        self.camera.type = mj.mjtCamera.mjCAMERA_FIXED.value
        self.camera.fixedcamid = world.camera_id
        self.rect = mj.MjrRect(0, 0, k.width, k.height)
        self.rgb = np.empty((k.height, k.width, 3), dtype=np.uint8)
        self.raw_depth = np.empty((k.height, k.width), dtype=np.float32)
        self.seg = np.empty((k.height, k.width, 3), dtype=np.uint8)

    def close(self) -> None:
        if self.con is not None:
            if self.gl is not None:
                self.gl.make_current()
            self.con.free()
            self.con = None
        if self.gl is not None:
            self.gl.free()
            self.gl = None


# --------------------------------------------------------------------------------------------------
# Kinematic (position-controlled) bodies, e.g. the links of a robot arm
# --------------------------------------------------------------------------------------------------

#: Primitive kinds of :class:`KinematicGeom` and the number of ``size`` values each takes.
_KINEMATIC_SIZES = {"box": 3, "cylinder": 2, "sphere": 1, "mesh": 0}


@dataclass(frozen=True, eq=False)
class KinematicGeom:
    """One geometry of a :class:`KinematicBody`, in MuJoCo's conventions.

    Attributes:
        kind: ``"box"``, ``"cylinder"``, ``"sphere"`` or ``"mesh"``.
        size: MuJoCo's sizes, metres: box half-extents (3), cylinder (radius, half-length) with the axis
            along the geom's z, centred on its origin (2), sphere (radius,) (1); empty for a mesh.
        T_body_geom: (4, 4) pose of the geometry in its body's frame.
        vertices: (V >= 4, 3) mesh vertices in the geometry frame (metres), only for ``"mesh"``; MuJoCo
            renders and collides their convex hull.
    """

    kind: str
    size: tuple[float, ...] = ()
    T_body_geom: np.ndarray = field(default_factory=lambda: np.eye(4))
    vertices: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class KinematicBody:
    """A body whose pose is set, never simulated: a MuJoCo mocap body with contact geometry.

    It is infinitely stiff: it pushes objects it moves into (contacts with objects and agents' targets,
    like the agents' collision geometry: not with the table or other kinematic bodies) and is rendered in
    ``color``. Gravity and contacts do not move it; :meth:`World.set_kinematic_poses` does.

    Attributes:
        name: Unique among the world's objects and kinematic bodies (e.g. ``"robot/iiwa_link_3_0"``).
        geoms: Its geometries (none for a bare frame, e.g. a grasp frame objects are welded to).
        T_world_body: (4, 4) initial pose.
        color: RGB 0-255 of its geometries.
        weldable: Compile a weld equality to every free object, so that :meth:`World.weld` can attach
            objects to it.
    """

    name: str
    geoms: tuple[KinematicGeom, ...] = ()
    T_world_body: np.ndarray = field(default_factory=lambda: np.eye(4))
    color: tuple[int, int, int] = (235, 125, 40)
    weldable: bool = False


# --------------------------------------------------------------------------------------------------
# The world
# --------------------------------------------------------------------------------------------------


class World:
    """A table, rigid objects and mocap agents in MuJoCo, with one OpenCV-convention RGB-D camera.

    Model (MJCF, see :attr:`mjcf`):
        * The table is a box ``table_size`` x ``table_thickness`` whose top is at z = 0 (geom ``"table"``).
        * Every object becomes a body named after it. Ordinary objects get a free joint and fall under
          gravity; ``"hand"`` / ``"gripper"`` objects (:data:`~catmanip.sim.types.AGENT_CATEGORIES`) are
          mocap bodies, moved only by :meth:`set_mocap_pose` (gravity and contacts do not move them).
        * Each object has one visual mesh geom (group :attr:`VISUAL_GROUP`, no contacts, no mass) that is
          rendered and segmented, and one collision mesh geom per part of ``ObjectModel.collision``
          (group :attr:`COLLISION_GROUP`, hidden; MuJoCo collides the convex hull of each part). The
          object's ``mass`` is split over its parts in proportion to their hull volumes.
        * Contacts: objects touch the table, each other and the agents; agents do not touch the table or
          each other. Elliptic friction cones, ``impratio`` 10, torsional friction (condim 4) and friction
          1.0 (agents 1.5) hold grasped objects; ``multiccd`` gives flat faces several contact points.
        * For every (agent, object) pair an equality ``weld`` constraint ``"weld:<agent>:<object>"`` is
          compiled inactive (see :meth:`weld`).
        * Optional kinematic bodies (``kinematic_bodies``, e.g. a robot's links) are mocap bodies too,
          with box / cylinder / sphere / mesh geoms that are rendered and collide with the objects only;
          :meth:`set_kinematic_poses` moves them and weldable ones can hold objects like agents.
        * The timestep is 2 ms (implicit-fast integrator).

    Rendering uses one offscreen GL context, created on the first :meth:`render` and reused: one pass gives
    colour and depth, a second flat-colour pass (only with ``segmentation=True``) the instance ids.
    There is no anti-aliasing, so that depth and ids are those of the one surface seen at the pixel
    centre.

    Args:
        models: The objects, in instance order (instance id ``1 + i`` in :attr:`RenderOutput.instance`).
            Names must be unique.
        poses: One (4, 4) ``T_world_object`` per model (initial pose; the mocap pose of agents).
        table_size: (length along x, width along y) of the table top, metres.
        table_thickness: Thickness of the table box, metres.
        intrinsics: Camera intrinsics (fx must equal fy); default :data:`catmanip.io.DEFAULT_INTRINSICS`
            (640x480, fx = fy = 615, cx = 319.5, cy = 239.5).
        T_world_camera: (4, 4) OpenCV camera pose; default :func:`sample_camera`'s pose at 1 m, elevation
            50 degrees, azimuth 0.
        depth_range: (near, far) clip distances along the optical axis, metres: surfaces outside are not
            rendered.
        shadows: Let the light cast shadows in the colour image (slower).
        table_color: RGB 0-255 of the table.
        kinematic_bodies: Extra position-controlled bodies (e.g. a robot's links, see
            :mod:`catmanip.sim.execute`): mocap bodies after the objects, moved by
            :meth:`set_kinematic_poses`. Their geometries are rendered and collide with the objects (not
            the table, agents or each other); in :attr:`RenderOutput.instance` they all have the id
            :attr:`kinematic_instance_id` (``1 + len(models)``). Weldable ones get a weld equality to every
            free object, named ``"weld:<body>:<object>"``, compiled after the agents' welds.

    Raises:
        InputError: bad models, poses, kinematic bodies or camera arguments, or MuJoCo rejects the
            compiled model.
    """

    VISUAL_GROUP = 0
    COLLISION_GROUP = 3

    def __init__(
        self,
        models: Sequence[ObjectModel],
        poses: Sequence[np.ndarray],
        *,
        table_size: tuple[float, float] = (1.2, 0.8),
        table_thickness: float = 0.04,
        intrinsics: CameraIntrinsics | None = None,
        T_world_camera: np.ndarray | None = None,
        depth_range: tuple[float, float] = (0.02, 10.0),
        shadows: bool = False,
        table_color: tuple[int, int, int] = (150, 111, 82),
        kinematic_bodies: Sequence[KinematicBody] = (),
    ) -> None:
        self._renderer: _Renderer | None = None
        self._closed = False
        models = list(models)
        poses = list(poses)
        for i, m in enumerate(models):
            if not isinstance(m, ObjectModel):
                raise InputError(
                    f"models[{i}]: expected a catmanip.sim.types.ObjectModel, got {type(m).__name__}"
                )
        if len(poses) != len(models):
            raise InputError(f"poses: expected one pose per model ({len(models)}), got {len(poses)}")
        names = [m.name for m in models]
        if len(set(names)) != len(names) or "table" in names or any(not n for n in names):
            raise InputError(f"models: expected unique non-empty names other than 'table', got {names}")
        self.models: tuple[ObjectModel, ...] = tuple(models)
        self.kinematic_bodies: tuple[KinematicBody, ...] = self._check_kinematic(kinematic_bodies, names)
        self.table_size = (float(table_size[0]), float(table_size[1]))
        self.table_thickness = float(table_thickness)
        if not (self.table_size[0] > 0 and self.table_size[1] > 0 and self.table_thickness > 0):
            raise InputError(
                f"table_size and table_thickness must be positive, got {table_size}, {table_thickness}"
            )
        near, far = (float(v) for v in depth_range)
        if not (0 < near < far and math.isfinite(far)):
            raise InputError(f"depth_range: expected 0 < near < far, got {depth_range}")
        self.depth_range = (near, far)
        self.shadows = bool(shadows)
        self._poses0 = [_check_pose(T, f"poses[{i}]") for i, T in enumerate(poses)]
        self._is_agent = [m.category in AGENT_CATEGORIES for m in models]
        self._radius = np.array([_bounding_radius(m) for m in models])
        if intrinsics is None:
            from catmanip.io.camera import DEFAULT_INTRINSICS

            intrinsics = DEFAULT_INTRINSICS
        self._intrinsics = self._check_intrinsics(intrinsics)
        if T_world_camera is None:
            el = math.radians(50.0)
            T_world_camera = look_at((0.0, -math.cos(el), math.sin(el)), (0.0, 0.0, 0.0))
        self._T_world_camera = _check_pose(T_world_camera, "T_world_camera")

        self.mjcf: str = self._build_mjcf(table_color)
        mj = _mujoco()
        try:
            self.model = mj.MjModel.from_xml_string(self.mjcf)
        except ValueError as err:
            raise InputError(f"MuJoCo rejected the world model: {err}") from None
        self.data = mj.MjData(self.model)
        self._index_model()
        self._apply_camera()
        mj.mj_forward(self.model, self.data)

    # ---------------------------------------------------------------------------------------------- build

    @staticmethod
    def _check_intrinsics(intrinsics: Any) -> CameraIntrinsics:
        from catmanip.io.camera import CameraIntrinsics

        if not isinstance(intrinsics, CameraIntrinsics):
            raise InputError(f"intrinsics: expected a CameraIntrinsics, got {type(intrinsics).__name__}")
        if abs(intrinsics.fx - intrinsics.fy) > 1e-9 * intrinsics.fx:
            raise InputError(
                f"intrinsics: MuJoCo renders square pixels only, so fx must equal fy; got fx={intrinsics.fx}, "
                f"fy={intrinsics.fy}"
            )
        return intrinsics

    def _build_mjcf(self, table_color: tuple[int, int, int]) -> str:
        k = self._intrinsics
        near, far = self.depth_range
        L, W = self.table_size
        t = self.table_thickness
        vis, col = self.VISUAL_GROUP, self.COLLISION_GROUP
        rgba_table = _floats([*(c / 255.0 for c in table_color), 1.0])
        assets: list[str] = []
        bodies: list[str] = []
        welds: list[str] = []
        agents = [escape(m.name, quote=True) for m, a in zip(self.models, self._is_agent, strict=True) if a]
        self._weld_pairs: list[tuple[str, str]] = []
        for i, (m, T) in enumerate(zip(self.models, self._poses0, strict=True)):
            n = escape(m.name, quote=True)  # the name as an XML attribute value
            v, f = _check_mesh(m.visual, f"models[{i}].visual")
            assets.append(
                f'<mesh name="{n}/visual" vertex="{_floats(v)}" face="{" ".join(map(str, f.ravel().tolist()))}"/>'
            )
            if not m.collision:
                raise InputError(f"models[{i}] ({m.name}): expected at least one collision part")
            parts = [np.asarray(p.vertices, dtype=np.float64) for p in m.collision]
            vols = np.array([_hull_volume(p) for p in parts])
            shares = vols / vols.sum() if vols.sum() > 0 else np.full(len(parts), 1.0 / len(parts))
            if not (m.mass > 0):
                raise InputError(f"models[{i}] ({m.name}): expected a positive mass, got {m.mass}")
            rgba = _floats([*(c / 255.0 for c in m.color), 1.0])
            agent = self._is_agent[i]
            geoms = [
                f'<geom name="{n}/visual" type="mesh" mesh="{n}/visual" rgba="{rgba}" group="{vis}" '
                'contype="0" conaffinity="0" mass="0"/>'
            ]
            for j, p in enumerate(parts):
                if p.ndim != 2 or p.shape[1] != 3 or len(p) < 4 or not np.all(np.isfinite(p)):
                    raise InputError(f"models[{i}].collision[{j}]: expected (V >= 4, 3) finite vertices")
                assets.append(f'<mesh name="{n}/collision_{j}" vertex="{_floats(p)}" inertia="convex"/>')
                # Bits: table 1/1, objects contype 1 conaffinity 1|2, agents contype 2 conaffinity 0.
                contact = (
                    'contype="2" conaffinity="0" friction="1.5 0.02 0.0001"'
                    if agent
                    else 'contype="1" conaffinity="3" friction="1.0 0.01 0.0001"'
                )
                geoms.append(
                    f'<geom name="{n}/collision_{j}" type="mesh" mesh="{n}/collision_{j}" '
                    f'group="{col}" {contact} condim="4" mass="{float(m.mass * shares[j])!r}" rgba="0.5 0.5 0.5 0.3"/>'
                )
            pos, quat = _floats(T[:3, 3]), _floats(_quat_from_matrix(T[:3, :3]))
            head = f'<body name="{n}" pos="{pos}" quat="{quat}"' + (' mocap="true">' if agent else ">")
            joint = "" if agent else f'<freejoint name="{n}/free"/>'
            bodies.append(head + joint + "".join(geoms) + "</body>")
            if not agent:
                self._weld_pairs += [
                    (o.name, m.name) for o, a in zip(self.models, self._is_agent, strict=True) if a
                ]
                for a in agents:
                    welds.append(
                        f'<weld name="weld:{a}:{n}" body1="{a}" body2="{n}" active="false" '
                        'solref="0.004 1" solimp="0.95 0.99 0.001"/>'
                    )
        kin_assets, kin_bodies, kin_welds = self._kinematic_mjcf()
        assets += kin_assets
        bodies += kin_bodies
        welds += kin_welds
        Rm = self._T_world_camera[:3, :3] @ np.diag([1.0, -1.0, -1.0])
        fovy = math.degrees(2.0 * math.atan(k.height / (2.0 * k.fy)))
        light_shadow = "true" if self.shadows else "false"
        return "".join(
            [
                '<mujoco model="catmanip_world">',
                '<compiler angle="radian" autolimits="true" inertiagrouprange="3 3"/>',
                '<option timestep="0.002" integrator="implicitfast" cone="elliptic" impratio="10">'
                '<flag multiccd="enable"/></option>',
                # Fixed extent: the clip planes (map.znear/zfar * extent) no longer depend on the geometry.
                '<statistic extent="1" center="0 0 0"/>',
                f'<visual><global offwidth="{k.width}" offheight="{k.height}"/>'
                f'<map znear="{near!r}" zfar="{far!r}" shadowclip="2"/><quality shadowsize="{2048 if self.shadows else 0}" '
                'offsamples="0"/><headlight ambient="0.35 0.35 0.35" diffuse="0.35 0.35 0.35" '
                'specular="0.1 0.1 0.1"/></visual>',
                "<asset>",
                *assets,
                "</asset>",
                "<worldbody>",
                f'<light name="top" directional="true" pos="0 0 3" dir="0 0.3 -1" castshadow="{light_shadow}" '
                'diffuse="0.6 0.6 0.6"/>',
                f'<geom name="table" type="box" size="{L / 2!r} {W / 2!r} {t / 2!r}" pos="0 0 {-t / 2!r}" '
                f'rgba="{rgba_table}" group="{vis}" contype="1" conaffinity="1" condim="4" '
                'friction="1.0 0.01 0.0001"/>',
                f'<camera name="camera" pos="{_floats(self._T_world_camera[:3, 3])}" '
                f'quat="{_floats(_quat_from_matrix(Rm))}" fovy="{fovy!r}"/>',
                *bodies,
                "</worldbody>",
                "<equality>",
                *welds,
                "</equality>",
                "</mujoco>",
            ]
        )

    @staticmethod
    def _check_kinematic(bodies: Sequence[KinematicBody], names: list[str]) -> tuple[KinematicBody, ...]:
        out = tuple(bodies)
        seen = set(names) | {"table"}
        for i, kb in enumerate(out):
            if not isinstance(kb, KinematicBody):
                raise InputError(
                    f"kinematic_bodies[{i}]: expected a catmanip.sim.world.KinematicBody, got {type(kb).__name__}"
                )
            if not kb.name or kb.name in seen:
                raise InputError(
                    f"kinematic_bodies[{i}]: expected a non-empty name unique among the objects and kinematic "
                    f"bodies (and not 'table'), got {kb.name!r}"
                )
            seen.add(kb.name)
            _check_pose(kb.T_world_body, f"kinematic_bodies[{i}].T_world_body")
            for j, g in enumerate(kb.geoms):
                what = f"kinematic_bodies[{i}] ({kb.name}).geoms[{j}]"
                if not isinstance(g, KinematicGeom) or g.kind not in _KINEMATIC_SIZES:
                    raise InputError(f"{what}: expected a KinematicGeom of kind {list(_KINEMATIC_SIZES)}")
                _check_pose(g.T_body_geom, f"{what}.T_body_geom")
                size = np.asarray(g.size, dtype=np.float64).reshape(-1)
                if (
                    len(size) != _KINEMATIC_SIZES[g.kind]
                    or not np.all(size > 0)
                    or not np.all(np.isfinite(size))
                ):
                    raise InputError(
                        f"{what}: a {g.kind} takes {_KINEMATIC_SIZES[g.kind]} positive sizes, got {size.tolist()}"
                    )
                if g.kind == "mesh":
                    v = None if g.vertices is None else np.asarray(g.vertices, dtype=np.float64)
                    if (
                        v is None
                        or v.ndim != 2
                        or v.shape[1] != 3
                        or len(v) < 4
                        or not np.all(np.isfinite(v))
                    ):
                        raise InputError(f"{what}: a mesh needs (V >= 4, 3) finite vertices")
        return out

    def _kinematic_mjcf(self) -> tuple[list[str], list[str], list[str]]:
        """Assets, bodies and weld equalities of the kinematic bodies."""
        assets: list[str] = []
        bodies: list[str] = []
        welds: list[str] = []
        free = [m.name for m, a in zip(self.models, self._is_agent, strict=True) if not a]
        for kb in self.kinematic_bodies:
            n = escape(kb.name, quote=True)
            rgba = _floats([*(c / 255.0 for c in kb.color), 1.0])
            geoms = []
            for j, g in enumerate(kb.geoms):
                gp, gq = _floats(g.T_body_geom[:3, 3]), _floats(_quat_from_matrix(g.T_body_geom[:3, :3]))
                if g.kind == "mesh":
                    assets.append(f'<mesh name="{n}/mesh_{j}" vertex="{_floats(np.asarray(g.vertices))}"/>')
                    shape = f'type="mesh" mesh="{n}/mesh_{j}"'
                else:
                    shape = f'type="{g.kind}" size="{_floats(np.asarray(g.size))}"'
                geoms.append(
                    f'<geom name="{n}/geom_{j}" {shape} pos="{gp}" quat="{gq}" rgba="{rgba}" '
                    f'group="{self.VISUAL_GROUP}" contype="2" conaffinity="0" condim="4" '
                    'friction="1.5 0.02 0.0001" mass="0"/>'
                )
            T = np.asarray(kb.T_world_body, dtype=np.float64)
            pos, quat = _floats(T[:3, 3]), _floats(_quat_from_matrix(T[:3, :3]))
            bodies.append(
                f'<body name="{n}" pos="{pos}" quat="{quat}" mocap="true">' + "".join(geoms) + "</body>"
            )
            if kb.weldable:
                for o in free:
                    self._weld_pairs.append((kb.name, o))
                    welds.append(
                        f'<weld name="weld:{n}:{escape(o, quote=True)}" body1="{n}" body2="{escape(o, quote=True)}" '
                        'active="false" solref="0.004 1" solimp="0.95 0.99 0.001"/>'
                    )
        return assets, bodies, welds

    def _index_model(self) -> None:
        mj = _mujoco()
        m = self.model
        name2id = lambda kind, name: mj.mj_name2id(m, kind, name)  # noqa: E731
        self.camera_id = name2id(mj.mjtObj.mjOBJ_CAMERA, "camera")
        self._body = [name2id(mj.mjtObj.mjOBJ_BODY, o.name) for o in self.models]
        self._mocap = {o.name: int(m.body_mocapid[b]) for o, b in zip(self.models, self._body, strict=True)}
        self._qpos = {}
        self._dof = {}
        for o, agent in zip(self.models, self._is_agent, strict=True):
            if not agent:
                j = name2id(mj.mjtObj.mjOBJ_JOINT, f"{o.name}/free")
                self._qpos[o.name] = int(m.jnt_qposadr[j])
                self._dof[o.name] = int(m.jnt_dofadr[j])
        geom2inst = np.full(m.ngeom, -1, dtype=np.int32)
        geom2inst[name2id(mj.mjtObj.mjOBJ_GEOM, "table")] = 0
        for i, o in enumerate(self.models):
            geom2inst[name2id(mj.mjtObj.mjOBJ_GEOM, f"{o.name}/visual")] = 1 + i
        self._geom2inst = geom2inst
        self._collision_geoms = {
            o.name: [
                name2id(mj.mjtObj.mjOBJ_GEOM, f"{o.name}/collision_{j}") for j in range(len(o.collision))
            ]
            for o in self.models
        }
        self._welds: dict[tuple[str, str], int] = {
            (a, o): name2id(mj.mjtObj.mjOBJ_EQUALITY, f"weld:{a}:{o}") for a, o in self._weld_pairs
        }
        self._kin_mocap: dict[str, int] = {}
        for kb in self.kinematic_bodies:
            b = name2id(mj.mjtObj.mjOBJ_BODY, kb.name)
            self._kin_mocap[kb.name] = int(m.body_mocapid[b])
            for j in range(len(kb.geoms)):
                geom2inst[name2id(mj.mjtObj.mjOBJ_GEOM, f"{kb.name}/geom_{j}")] = self.kinematic_instance_id

    # ---------------------------------------------------------------------------------------------- camera

    @property
    def intrinsics(self) -> CameraIntrinsics:
        """The camera intrinsics."""
        return self._intrinsics

    @property
    def T_world_camera(self) -> np.ndarray:
        """(4, 4) float64 pose of the OpenCV camera frame in the world (a copy)."""
        return self._T_world_camera.copy()

    def set_camera(
        self, T_world_camera: np.ndarray | None = None, intrinsics: CameraIntrinsics | None = None
    ) -> None:
        """Moves the camera and/or changes its intrinsics (a new image size re-creates the GL context).

        Args:
            T_world_camera: (4, 4) pose of the OpenCV camera frame (x right, y down, z forward), or None.
            intrinsics: New intrinsics (fx == fy), or None.
        """
        if T_world_camera is not None:
            self._T_world_camera = _check_pose(T_world_camera, "T_world_camera")
        if intrinsics is not None:
            intrinsics = self._check_intrinsics(intrinsics)
            resized = (intrinsics.width, intrinsics.height) != (
                self._intrinsics.width,
                self._intrinsics.height,
            )
            self._intrinsics = intrinsics
            if resized and self._renderer is not None:
                self._renderer.close()
                self._renderer = None
        self._apply_camera()

    def _apply_camera(self) -> None:
        m, k = self.model, self._intrinsics
        Rm = self._T_world_camera[:3, :3] @ np.diag([1.0, -1.0, -1.0])
        m.cam_pos[self.camera_id] = self._T_world_camera[:3, 3]
        m.cam_quat[self.camera_id] = _quat_from_matrix(Rm)
        m.cam_fovy[self.camera_id] = math.degrees(2.0 * math.atan(k.height / (2.0 * k.fy)))

    def _set_frustum(self, scene: Any) -> None:
        """Writes the OpenCV pinhole projection into the scene's (mono) camera.

        The image spans u in [-0.5, W - 0.5] and v in [-0.5, H - 0.5] (pixel centres at integers). At the
        near plane n, OpenGL's window x runs from n (-0.5 - cx) / fx to n (W - 0.5 - cx) / fx and its y (up)
        from -n (H - 0.5 - cy) / fy (bottom) to n (cy + 0.5) / fy (top). MuJoCo derives the horizontal
        extent from the vertical one and the viewport's aspect, so only its centre is set (fx == fy).
        """
        k = self._intrinsics
        near, far = self.depth_range
        T = self._T_world_camera
        pos, forward, up = T[:3, 3], T[:3, 2], -T[:3, 1]
        for cam in (scene.camera[0], scene.camera[1]):
            cam.pos[:] = pos
            cam.forward[:] = forward
            cam.up[:] = up
            cam.orthographic = 0
            cam.frustum_near = near
            cam.frustum_far = far
            cam.frustum_center = near * ((k.width - 1) / 2.0 - k.cx) / k.fx
            cam.frustum_width = near * k.width / (2.0 * k.fx)
            cam.frustum_bottom = -near * (k.height - 0.5 - k.cy) / k.fy
            cam.frustum_top = near * (k.cy + 0.5) / k.fy

    # ---------------------------------------------------------------------------------------------- physics

    @property
    def names(self) -> tuple[str, ...]:
        """Object names in instance order."""
        return tuple(m.name for m in self.models)

    def _check_name(self, name: str, *, agent: bool | None = None) -> int:
        try:
            i = self.names.index(name)
        except ValueError:
            raise InputError(f"unknown object {name!r}; the world has {list(self.names)}") from None
        if agent is True and not self._is_agent[i]:
            raise InputError(
                f"{name!r} is not an agent (category in {AGENT_CATEGORIES}), so it has no mocap pose"
            )
        if agent is False and self._is_agent[i]:
            raise InputError(f"{name!r} is an agent; expected an object with a free joint")
        return i

    @property
    def kinematic_instance_id(self) -> int:
        """Instance id of every kinematic body's geometry in :attr:`RenderOutput.instance`: ``1 + len(models)``."""
        return 1 + len(self.models)

    @property
    def kinematic_names(self) -> tuple[str, ...]:
        """Names of the kinematic bodies, in the order given."""
        return tuple(kb.name for kb in self.kinematic_bodies)

    def set_kinematic_poses(self, names: Sequence[str], T_world_bodies: np.ndarray) -> None:
        """Sets the poses of kinematic bodies; they take effect at the next step or render.

        Like agents, they are teleported: move them in small increments between steps (an object they
        penetrate is pushed out by the contact, harder the deeper).

        Args:
            names: N kinematic body names.
            T_world_bodies: (N, 4, 4) poses, world frame (rotations are not re-orthonormalised; pass
                proper rotations).

        Raises:
            InputError: unknown name or wrong shape / non-finite poses.
        """
        T = np.asarray(T_world_bodies, dtype=np.float64)
        names = list(names)
        if T.shape != (len(names), 4, 4) or not np.all(np.isfinite(T)):
            raise InputError(
                f"T_world_bodies: expected finite poses of shape ({len(names)}, 4, 4), got {T.shape}"
            )
        mj = _mujoco()
        quat = np.empty(4)
        for name, Ti in zip(names, T, strict=True):
            k = self._kin_mocap.get(name)
            if k is None:
                raise InputError(
                    f"unknown kinematic body {name!r}; the world has {list(self.kinematic_names)}"
                )
            self.data.mocap_pos[k] = Ti[:3, 3]
            mj.mju_mat2Quat(quat, np.ascontiguousarray(Ti[:3, :3]).ravel())
            self.data.mocap_quat[k] = quat

    def kinematic_poses(self) -> dict[str, np.ndarray]:
        """``{name: (4, 4) float64 T_world_body}`` of the kinematic bodies (their mocap poses)."""
        return {n: _pose(self.data.mocap_pos[k], self.data.mocap_quat[k]) for n, k in self._kin_mocap.items()}

    def kinematic_geom_ids(self) -> np.ndarray:
        """(G,) int MuJoCo geom ids of all kinematic bodies' geometries."""
        return np.flatnonzero(self._geom2inst == self.kinematic_instance_id)

    def collision_geom_ids(self, name: str) -> list[int]:
        """MuJoCo geom ids of an object's collision parts (in the order of ``ObjectModel.collision``)."""
        self._check_name(name)
        return list(self._collision_geoms[name])

    def max_object_speed(self) -> float:
        """Upper bound of the speed of any point of any free object (``|v| + |omega| r``), m/s."""
        return self._max_point_speed()

    def step(self, n: int = 1) -> None:
        """Advances the physics by ``n`` timesteps (2 ms each)."""
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 0:
            raise InputError(f"n: expected a non-negative integer, got {n!r}")
        if n:
            _mujoco().mj_step(self.model, self.data, nstep=int(n))

    @property
    def time(self) -> float:
        """Simulated time, seconds."""
        return float(self.data.time)

    def _max_point_speed(self) -> float:
        """Upper bound of the speed of any point of any free (not welded) object, m/s."""
        qvel = self.data.qvel
        speed = 0.0
        for i, m in enumerate(self.models):
            if self._is_agent[i]:
                continue
            a = self._dof[m.name]
            v = (
                float(np.linalg.norm(qvel[a : a + 3]))
                + float(np.linalg.norm(qvel[a + 3 : a + 6])) * self._radius[i]
            )
            speed = max(speed, v)
        return speed

    def settle(self, max_time: float = 2.0, tol: float = 2e-3, *, check_every: int = 10) -> bool:
        """Steps the physics until the objects have come to rest, or for at most ``max_time``.

        At rest means: for 0.1 s (checked every ``check_every`` steps) no point of any free object moves
        faster than ``tol`` (bounded by ``|v| + |omega| * r`` with r the object's bounding radius).

        Args:
            max_time: Most simulated seconds to step.
            tol: Speed threshold, m/s.
            check_every: Steps between checks.

        Returns:
            True if the objects came to rest within ``max_time``.
        """
        mj = _mujoco()
        dt = float(self.model.opt.timestep)
        end = self.data.time + float(max_time)
        need = max(1, round(0.1 / (dt * check_every)))
        calm = 0
        while self.data.time < end - 0.5 * dt:
            mj.mj_step(self.model, self.data, nstep=int(check_every))
            calm = calm + 1 if self._max_point_speed() < tol else 0
            if calm >= need:
                return True
        _LOG.debug(
            "settle: objects still moving after %.3f s (max point speed %.4f m/s)",
            max_time,
            self._max_point_speed(),
        )
        return False

    def object_poses(self) -> dict[str, np.ndarray]:
        """Current poses of all objects (agents: their mocap pose).

        Returns:
            ``{name: (4, 4) float64 T_world_object}`` in instance order, read from the state itself (not
            from the kinematics of the previous step).
        """
        out = {}
        for i, m in enumerate(self.models):
            if self._is_agent[i]:
                k = self._mocap[m.name]
                out[m.name] = _pose(self.data.mocap_pos[k], self.data.mocap_quat[k])
            else:
                a = self._qpos[m.name]
                out[m.name] = _pose(self.data.qpos[a : a + 3], self.data.qpos[a + 3 : a + 7])
        return out

    def set_mocap_pose(self, name: str, T_world_agent: np.ndarray) -> None:
        """Sets the pose of an agent (hand / gripper mocap body); it takes effect at the next step or render.

        Move in small increments between steps: a welded object is pulled after the agent by a stiff
        constraint, and a large jump gives it a large velocity.
        """
        self._check_name(name, agent=True)
        T = _check_pose(T_world_agent, "T_world_agent")
        k = self._mocap[name]
        self.data.mocap_pos[k] = T[:3, 3]
        self.data.mocap_quat[k] = _quat_from_matrix(T[:3, :3])

    def weld(self, hand_name: str, object_name: str) -> None:
        """Rigidly attaches an object to an agent, keeping their current relative pose.

        Activates the equality constraint ``weld:<hand>:<object>`` (compiled inactive for every agent /
        object pair) with its relative pose set to the present ``T_agent_object``, so the object does not
        jump. While welded, contacts between the object and agents (and kinematic bodies) are switched off (the weld alone carries
        it; fingers closing on it would otherwise fight the constraint); contacts with the table and other
        objects remain. The constraint is soft (4 ms time constant); a carried object keeps its relative
        pose to within about 0.01 mm when the agent moves 1 mm per 4 ms.

        Args:
            hand_name: An agent (``"hand"`` / ``"gripper"`` category) or a weldable kinematic body.
            object_name: A free object.
        """
        self._check_welder(hand_name)
        self._check_name(object_name, agent=False)
        mj = _mujoco()
        e = self._welds[(hand_name, object_name)]
        poses = self.object_poses()
        T_hand = poses[hand_name] if hand_name in poses else self.kinematic_poses()[hand_name]
        T_rel = np.linalg.inv(T_hand) @ poses[object_name]
        # eq_data of a weld: anchor (3), relpos (3), relquat (4), torquescale (1); relpose = pose of body2
        # in body1's frame.
        self.model.eq_data[e, 0:3] = 0.0
        self.model.eq_data[e, 3:6] = T_rel[:3, 3]
        self.model.eq_data[e, 6:10] = _quat_from_matrix(T_rel[:3, :3])
        self.model.eq_data[e, 10] = 1.0
        self.data.eq_active[e] = 1
        for g in self._collision_geoms[object_name]:
            self.model.geom_conaffinity[g] = 1
        mj.mj_forward(self.model, self.data)

    def release(self, hand_name: str, object_name: str | None = None) -> None:
        """Deactivates the weld of ``object_name`` (all objects when None) to ``hand_name``."""
        self._check_welder(hand_name)
        if object_name is not None:
            self._check_name(object_name, agent=False)
        for (agent, obj), e in self._welds.items():
            if agent == hand_name and (object_name is None or obj == object_name):
                self.data.eq_active[e] = 0
                if not any(self.data.eq_active[e2] for (_, o2), e2 in self._welds.items() if o2 == obj):
                    for g in self._collision_geoms[obj]:
                        self.model.geom_conaffinity[g] = 3

    def _check_welder(self, name: str) -> None:
        """An agent, or a weldable kinematic body."""
        if any(kb.name == name and kb.weldable for kb in self.kinematic_bodies):
            return
        self._check_name(name, agent=True)

    def welded(self) -> list[tuple[str, str]]:
        """The active (agent, object) welds."""
        return [pair for pair, e in self._welds.items() if self.data.eq_active[e]]

    # ---------------------------------------------------------------------------------------------- render

    def render(self, segmentation: bool = True) -> RenderOutput:
        """Renders the current state from the camera.

        Args:
            segmentation: Also render the instance ids (a second, flat-colour pass).

        Returns:
            A :class:`RenderOutput`; depth is exact up to float32 rounding of the reversed-z depth buffer
            (well below 0.1 mm at 1 m).

        Raises:
            RendererError: the GL context could not be created.
        """
        if self._closed:
            raise RendererError("render: this World is closed")
        mj = _mujoco()
        if self._renderer is None:
            self._renderer = _Renderer(self)
        r = self._renderer
        m, d, scn = self.model, self.data, r.scene
        mj.mj_kinematics(m, d)
        mj.mj_camlight(m, d)
        r.gl.make_current()
        mj.mjv_updateScene(m, d, r.option, None, r.camera, mj.mjtCatBit.mjCAT_ALL.value, scn)
        self._set_frustum(scn)
        mj.mjr_render(r.rect, scn, r.con)
        mj.mjr_readPixels(r.rgb, r.raw_depth, r.rect, r.con)
        color = r.rgb[::-1].copy()
        raw = r.raw_depth[::-1].astype(np.float64)
        near, far = float(scn.camera[0].frustum_near), float(scn.camera[0].frustum_far)
        # Reversed z: buffer 1 at the near plane, 0 at the far plane (and where nothing was drawn).
        hit = raw > 0.0
        depth = np.zeros(raw.shape, dtype=np.float32)
        depth[hit] = (far * near / (raw[hit] * (far - near) + near)).astype(np.float32)
        instance = None
        if segmentation:
            flags = scn.flags
            seg_flags = (mj.mjtRndFlag.mjRND_SEGMENT, mj.mjtRndFlag.mjRND_IDCOLOR)
            old = [flags[f] for f in seg_flags]
            for f in seg_flags:
                flags[f] = 1
            try:
                mj.mjr_render(r.rect, scn, r.con)
                mj.mjr_readPixels(r.seg, None, r.rect, r.con)
            finally:
                for f, v in zip(seg_flags, old, strict=True):
                    flags[f] = v
            ng = scn.ngeom
            lut = np.full(max(ng + 1, 256), -1, dtype=np.int32)
            geom_type = int(mj.mjtObj.mjOBJ_GEOM)
            for g in range(ng):
                sg = scn.geoms[g]
                if sg.segid >= 0 and sg.objtype == geom_type:
                    lut[sg.segid + 1] = self._geom2inst[sg.objid]
            seg = r.seg[::-1]
            if ng + 1 < 256:
                instance = lut[seg[..., 0]]
            else:
                ids = (
                    seg[..., 0].astype(np.int64)
                    | (seg[..., 1].astype(np.int64) << 8)
                    | (seg[..., 2].astype(np.int64) << 16)
                )
                instance = lut[np.minimum(ids, len(lut) - 1)]
            instance = np.ascontiguousarray(instance, dtype=np.int32)
        return RenderOutput(color=color, depth=depth, instance=instance)

    # ---------------------------------------------------------------------------------------------- lifetime

    def close(self) -> None:
        """Frees the GL context (idempotent). The physics stays usable; rendering does not."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        self._closed = True

    def __enter__(self) -> World:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # interpreter shutdown: GL libraries may already be gone
            pass
