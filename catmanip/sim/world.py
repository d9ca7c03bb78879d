# SPDX-License-Identifier: BSD-3-Clause
"""A MuJoCo table-top world: physics for a few rigid objects and agents, rendered as an RGB-D camera.

:class:`World` compiles the model written by :mod:`catmanip.sim.mjcf`, steps and reads its physics, and
renders through :mod:`catmanip.sim.render`; the scene layout (resting poses, camera poses) is
:mod:`catmanip.sim.layout`, the GL back-end :mod:`catmanip.sim.gl`.

Frames and units:
    * Poses are 4x4 float64 homogeneous transforms ``T_a_b`` (pose of frame ``b`` in frame ``a``,
      ``p_a = T_a_b @ p_b``); metres, radians, seconds, kilograms.
    * The world frame has z up; the table top is the rectangle ``|x| <= L/2, |y| <= W/2`` at z = 0.
    * Object frames are those of :class:`catmanip.sim.types.ObjectModel` (origin at the centre of the
      footprint, z up, the object resting on z = 0).
    * The camera frame is OpenCV's (x right, y down, z forward). MuJoCo's cameras look down their -z
      axis with y up; :class:`World` converts (``R_mujoco = R_opencv @ diag(1, -1, -1)``).
    * Pixel ``(u, v)`` (column, row; pixel centres at integers) sees the ray
      ``((u - cx) / fx, (v - cy) / fy, 1)`` in the camera frame; depth is the camera-frame z of the hit
      (exact: see :mod:`catmanip.sim.render`).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from catmanip._checks import check_transform
from catmanip._geometry import rotation_from_quat
from catmanip.exceptions import InputError, RendererError
from catmanip.sim import mjcf
from catmanip.sim.gl import import_mujoco
from catmanip.sim.layout import look_at
from catmanip.sim.mjcf import quat_from_matrix, world_mjcf
from catmanip.sim.render import OffscreenRenderer, RenderOutput
from catmanip.sim.types import (
    AGENT_CATEGORIES,
    KINEMATIC_SIZES,
    ActuatedGripper,
    KinematicBody,
    KinematicGeom,
    ObjectModel,
)

if TYPE_CHECKING:
    from catmanip.io.camera import CameraIntrinsics

__all__ = ["World"]

_LOG = logging.getLogger(__name__)


def _pose(pos: np.ndarray, quat: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = rotation_from_quat(quat)
    T[:3, 3] = pos
    return T


def _bounding_radius(model: ObjectModel) -> float:
    """Radius of the bounding sphere of the model's visual mesh about its origin (metres)."""
    v = np.asarray(model.visual.vertices, dtype=np.float64)
    return float(np.max(np.linalg.norm(v, axis=1))) if len(v) else 0.0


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
    colour and depth, a second flat-colour pass (only with ``segmentation=True``) the instance ids. It needs
    an OpenGL back-end chosen before ``mujoco`` is imported: call :func:`catmanip.sim.gl.select_gl_backend`
    once first (building a World never touches the environment; the physics needs no GL).
    There is no anti-aliasing, so that depth and ids are those of the one surface seen at the pixel
    centre.

    Args:
        models: The objects, in instance order (instance id ``1 + i`` in
            :attr:`~catmanip.sim.render.RenderOutput.instance`). Names must be unique.
        poses: One (4, 4) ``T_world_object`` per model (initial pose; the mocap pose of agents).
        table_size: (length along x, width along y) of the table top, metres.
        table_thickness: Thickness of the table box, metres.
        intrinsics: Camera intrinsics (fx must equal fy); default :data:`catmanip.io.DEFAULT_INTRINSICS`
            (640x480, fx = fy = 615, cx = 319.5, cy = 239.5).
        T_world_camera: (4, 4) OpenCV camera pose; default :func:`~catmanip.sim.layout.sample_camera`'s
            pose at 1 m, elevation 50 degrees, azimuth 0.
        depth_range: (near, far) clip distances along the optical axis, metres: surfaces outside are not
            rendered.
        shadows: Let the light cast shadows in the colour image (slower).
        table_color: RGB 0-255 of the table.
        kinematic_bodies: Extra position-controlled bodies (e.g. a robot's links, see
            :mod:`catmanip.sim.execute`): mocap bodies after the objects, moved by
            :meth:`set_kinematic_poses`. Their geometries are rendered and collide with the objects (not
            the table, agents or each other); in :attr:`~catmanip.sim.render.RenderOutput.instance` they
            all have the id :attr:`kinematic_instance_id` (``1 + len(models)``). Weldable ones get a weld
            equality to every free object, named ``"weld:<body>:<object>"``, compiled after the agents'
            welds.
        gripper: A physical parallel-jaw gripper (:mod:`catmanip.sim.gripper`), written after the
            kinematic bodies: a heavy gravity-compensated hand on a free joint whose pose and velocity
            :meth:`set_gripper_motion` sets, two fingers on slide joints with force-limited position
            actuators (:meth:`command_gripper`). Its geometries collide with the objects only and have the
            instance id :attr:`kinematic_instance_id` too.

    Raises:
        InputError: bad models, poses, kinematic bodies or camera arguments, or MuJoCo rejects the
            compiled model.
    """

    VISUAL_GROUP = mjcf.VISUAL_GROUP
    COLLISION_GROUP = mjcf.COLLISION_GROUP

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
        gripper: ActuatedGripper | None = None,
    ) -> None:
        self._renderer: OffscreenRenderer | None = None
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
        self.gripper: ActuatedGripper | None = self._check_gripper(
            gripper, [*names, *(kb.name for kb in self.kinematic_bodies)]
        )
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
        self._poses0 = [check_transform(T, f"poses[{i}]") for i, T in enumerate(poses)]
        self._is_agent = [m.category in AGENT_CATEGORIES for m in models]
        self._radius = np.array([_bounding_radius(m) for m in models])
        if intrinsics is None:
            from catmanip.io.camera import DEFAULT_INTRINSICS

            intrinsics = DEFAULT_INTRINSICS
        self._intrinsics = self._check_intrinsics(intrinsics)
        if T_world_camera is None:
            el = math.radians(50.0)
            T_world_camera = look_at((0.0, -math.cos(el), math.sin(el)), (0.0, 0.0, 0.0))
        self._T_world_camera = check_transform(T_world_camera, "T_world_camera")

        self.mjcf: str
        self.mjcf, self._weld_pairs = world_mjcf(
            self.models,
            self._poses0,
            self.kinematic_bodies,
            table_size=self.table_size,
            table_thickness=self.table_thickness,
            table_color=table_color,
            intrinsics=self._intrinsics,
            T_world_camera=self._T_world_camera,
            depth_range=self.depth_range,
            shadows=self.shadows,
            gripper=self.gripper,
        )
        mj = import_mujoco()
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

    @staticmethod
    def _check_kinematic(bodies: Sequence[KinematicBody], names: list[str]) -> tuple[KinematicBody, ...]:
        out = tuple(bodies)
        seen = set(names) | {"table"}
        for i, kb in enumerate(out):
            if not isinstance(kb, KinematicBody):
                raise InputError(
                    f"kinematic_bodies[{i}]: expected a catmanip.sim.types.KinematicBody, got {type(kb).__name__}"
                )
            if not kb.name or kb.name in seen:
                raise InputError(
                    f"kinematic_bodies[{i}]: expected a non-empty name unique among the objects and kinematic "
                    f"bodies (and not 'table'), got {kb.name!r}"
                )
            seen.add(kb.name)
            check_transform(kb.T_world_body, f"kinematic_bodies[{i}].T_world_body")
            for j, g in enumerate(kb.geoms):
                what = f"kinematic_bodies[{i}] ({kb.name}).geoms[{j}]"
                if not isinstance(g, KinematicGeom) or g.kind not in KINEMATIC_SIZES:
                    raise InputError(f"{what}: expected a KinematicGeom of kind {list(KINEMATIC_SIZES)}")
                check_transform(g.T_body_geom, f"{what}.T_body_geom")
                size = np.asarray(g.size, dtype=np.float64).reshape(-1)
                if (
                    len(size) != KINEMATIC_SIZES[g.kind]
                    or not np.all(size > 0)
                    or not np.all(np.isfinite(size))
                ):
                    raise InputError(
                        f"{what}: a {g.kind} takes {KINEMATIC_SIZES[g.kind]} positive sizes, got {size.tolist()}"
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

    @classmethod
    def _check_gripper(cls, gripper: Any, names: list[str]) -> ActuatedGripper | None:
        if gripper is None:
            return None
        if not isinstance(gripper, ActuatedGripper):
            raise InputError(
                f"gripper: expected a catmanip.sim.types.ActuatedGripper, got {type(gripper).__name__}"
            )
        if not gripper.name or gripper.name in names or gripper.name == "table":
            raise InputError(
                f"gripper: expected a non-empty name unique among the objects and kinematic bodies, got {gripper.name!r}"
            )
        if not (isinstance(gripper.opening, int | float) and 0 < gripper.opening < 1):
            raise InputError(f"gripper.opening: expected metres in (0, 1), got {gripper.opening!r}")
        if not (isinstance(gripper.force, int | float) and 0 < gripper.force < 1e4):
            raise InputError(f"gripper.force: expected newtons in (0, 1e4), got {gripper.force!r}")
        if not gripper.finger_pos or not gripper.finger_neg:
            raise InputError("gripper: expected geometries on both fingers")
        check_transform(gripper.T_world_tcp, "gripper.T_world_tcp")
        probe = KinematicBody(
            gripper.name, (*gripper.palm, *gripper.link, *gripper.finger_pos, *gripper.finger_neg)
        )
        cls._check_kinematic([probe], [])
        return gripper

    def _index_model(self) -> None:
        mj = import_mujoco()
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
        self._rigid: dict[str, tuple[str, np.ndarray]] = {}
        self._kin_mocap: dict[str, int] = {}
        for kb in self.kinematic_bodies:
            b = name2id(mj.mjtObj.mjOBJ_BODY, kb.name)
            self._kin_mocap[kb.name] = int(m.body_mocapid[b])
            for j in range(len(kb.geoms)):
                geom2inst[name2id(mj.mjtObj.mjOBJ_GEOM, f"{kb.name}/geom_{j}")] = self.kinematic_instance_id
        self._finger_geoms: dict[int, np.ndarray] = {}
        g = self.gripper
        if g is not None:
            self._hand_motion: tuple[np.ndarray, np.ndarray] | None = None  # (pose, velocity) set last
            j = name2id(mj.mjtObj.mjOBJ_JOINT, f"{g.name}/free")
            self._hand_qpos, self._hand_dof = int(m.jnt_qposadr[j]), int(m.jnt_dofadr[j])
            self._hand_body = name2id(mj.mjtObj.mjOBJ_BODY, g.name)
            fingers = [name2id(mj.mjtObj.mjOBJ_JOINT, f"{g.name}/{s}") for s in ("finger_pos", "finger_neg")]
            self._finger_qpos = np.array([m.jnt_qposadr[j] for j in fingers])
            self._finger_dof = np.array([m.jnt_dofadr[j] for j in fingers])
            self._finger_act = np.array(
                [name2id(mj.mjtObj.mjOBJ_ACTUATOR, f"{g.name}/{s}") for s in ("finger_pos", "finger_neg")]
            )
            parts = (
                ("", g.palm),
                ("/link", g.link),
                ("/finger_pos", g.finger_pos),
                ("/finger_neg", g.finger_neg),
            )
            for name, geoms in parts:
                ids = [name2id(mj.mjtObj.mjOBJ_GEOM, f"{g.name}{name}/geom_{j}") for j in range(len(geoms))]
                geom2inst[ids] = self.kinematic_instance_id
                if name.startswith("/finger"):
                    self._finger_geoms[1 if name == "/finger_pos" else -1] = np.asarray(ids, dtype=np.int64)
            self._geom_side = np.zeros(m.ngeom, dtype=np.int64)  # 0 not the gripper, +-1 a finger, 2 palm
            self._geom_side[self.gripper_geom_ids()] = 2
            for side_, ids_ in self._finger_geoms.items():
                self._geom_side[ids_] = side_
            self._geom_object = np.full(m.ngeom, -1, dtype=np.int64)
            for i, o in enumerate(self.models):
                if not self._is_agent[i]:
                    self._geom_object[self._collision_geoms[o.name]] = i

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
            self._T_world_camera = check_transform(T_world_camera, "T_world_camera")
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
        m.cam_quat[self.camera_id] = quat_from_matrix(Rm)
        m.cam_fovy[self.camera_id] = math.degrees(2.0 * math.atan(k.height / (2.0 * k.fy)))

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
        """Instance id of every kinematic body's geometry in the rendered instance ids: ``1 + len(models)``."""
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
        mj = import_mujoco()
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
        """``{name: (4, 4) float64 T_world_body}`` of the kinematic bodies (their mocap poses; quaternions
        normalised, as in :meth:`object_poses`)."""
        return {n: _pose(self.data.mocap_pos[k], self.data.mocap_quat[k]) for n, k in self._kin_mocap.items()}

    def kinematic_geom_ids(self) -> np.ndarray:
        """(G,) int MuJoCo geom ids of all kinematic bodies' geometries."""
        return np.flatnonzero(self._geom2inst == self.kinematic_instance_id)

    # ---------------------------------------------------------------------------------------------- gripper

    def _need_gripper(self) -> ActuatedGripper:
        if self.gripper is None:
            raise InputError("this World has no physical gripper; build it with gripper=ActuatedGripper(...)")
        return self.gripper

    def set_gripper_motion(self, T_world_tcp: np.ndarray, T_world_tcp_next: np.ndarray, dt: float) -> None:
        """Puts the hand at ``T_world_tcp`` so that it reaches ``T_world_tcp_next`` after the next step of ``dt``
        seconds: its free joint's position, the velocity it arrived with (the last call's), and the force
        that changes that velocity into the one of this step within the step. The change of velocity is thus
        an acceleration the contact solver sees in the same step, as a real arm's would be; set as a jump
        between steps, the soft friction of a grasp would trail it and let what the fingers hold creep."""
        self._need_gripper()
        mj = import_mujoco()
        T0 = np.asarray(T_world_tcp, dtype=np.float64)
        T1 = np.asarray(T_world_tcp_next, dtype=np.float64)
        a, d = self._hand_qpos, self._hand_dof
        quat = np.empty(4)
        mj.mju_mat2Quat(quat, np.ascontiguousarray(T0[:3, :3]).ravel())
        self.data.qpos[a : a + 3] = T0[:3, 3]
        self.data.qpos[a + 3 : a + 7] = quat
        v1 = np.empty(6)
        v1[:3] = (T1[:3, 3] - T0[:3, 3]) / dt
        # angular velocity in the body frame: log(R0^T R1) / dt
        R = T0[:3, :3].T @ T1[:3, :3]
        c = float(np.clip(0.5 * (np.trace(R) - 1.0), -1.0, 1.0))
        angle = math.acos(c)
        w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
        scale = 0.5 if angle < 1e-6 else angle / (2.0 * math.sin(angle))
        v1[3:] = w * scale / dt
        prev = self._hand_motion
        v0 = v1 if prev is None or not np.allclose(prev[0], T0, atol=1e-9) else prev[1]
        self.data.qvel[d : d + 6] = v0
        # the force that takes the hand (and its fingers) from v0 to v1 over the step: M (v1 - v0) / dt
        acc = np.zeros(self.model.nv)
        acc[d : d + 6] = (v1 - v0) / dt
        force = np.zeros(self.model.nv)
        mj.mj_mulM(self.model, self.data, force, acc)
        self.data.qfrc_applied[d : d + 6] = force[d : d + 6]
        self._hand_motion = (T1.copy(), v1)

    def gripper_geom_ids(self) -> np.ndarray:
        """(G,) int MuJoCo geom ids of the physical gripper's geometries (palm and fingers)."""
        self._need_gripper()
        b = self._hand_body
        m = self.model
        bodies = {b, *(i for i in range(m.nbody) if m.body_parentid[i] == b)}
        return np.flatnonzero(np.isin(m.geom_bodyid, list(bodies)))

    def gripper_pose(self) -> np.ndarray:
        """(4, 4) world pose of the hand (tcp frame), from its free joint."""
        self._need_gripper()
        a = self._hand_qpos
        return _pose(self.data.qpos[a : a + 3], self.data.qpos[a + 3 : a + 7])

    def command_gripper(self, closed: bool) -> None:
        """Closes (target past the middle) or opens (target at the stops) the fingers."""
        from catmanip.sim.gripper import FINGER_OVERDRIVE

        g = self._need_gripper()
        self.data.ctrl[self._finger_act] = 0.5 * g.opening + FINGER_OVERDRIVE if closed else 0.0

    def finger_travel(self) -> np.ndarray:
        """(2,) inward travel of the +x and -x fingers from open, metres."""
        self._need_gripper()
        return np.asarray(self.data.qpos[self._finger_qpos], dtype=np.float64).copy()

    def finger_speed(self) -> float:
        """The faster finger's speed along its slide, m/s."""
        self._need_gripper()
        return float(np.abs(self.data.qvel[self._finger_dof]).max())

    def gripper_opening(self) -> float:
        """Distance between the finger pads, metres (the gripper's finger position reading)."""
        g = self._need_gripper()
        return float(g.opening - self.finger_travel().sum())

    def _grip_scan(self) -> tuple[dict[int, set[int]], set[int]]:
        """One pass over the contacts: the object indices each finger touches, and the objects touching
        something other than the gripper (the table, another object, the arm)."""
        by_side: dict[int, set[int]] = {1: set(), -1: set()}
        d = self.data
        if d.ncon == 0:
            return by_side, set()
        geom = np.asarray(d.contact.geom)[: d.ncon]
        side = self._geom_side[geom]
        obj = self._geom_object[geom]
        external: set[int] = set()
        for a, b in ((0, 1), (1, 0)):
            has = obj[:, a] >= 0
            for s_ in (1, -1):
                by_side[s_].update(obj[has & (side[:, b] == s_), a].tolist())
            external.update(obj[has & (side[:, b] == 0), a].tolist())
        return by_side, external

    def grip(self, name: str | None = None) -> tuple[list[str], bool]:
        """The free objects both fingers touch (object order), and whether ``name`` touches anything other
        than the gripper (the table, another object or the arm: it is being put down or dragged)."""
        self._need_gripper()
        by_side, external = self._grip_scan()
        both = by_side[1] & by_side[-1]
        pinched = [m.name for i, m in enumerate(self.models) if i in both]
        return pinched, name is not None and self.names.index(name) in external

    def pinched(self) -> list[str]:
        """The free objects both fingers touch, in object order."""
        return self.grip()[0]

    def object_pose(self, name: str) -> np.ndarray:
        """(4, 4) float64 ``T_world_object`` of one object now (an agent: its mocap pose)."""
        return self._pose_of(self._check_name(name))

    def _pose_of(self, i: int) -> np.ndarray:
        """Object ``i``'s pose from the state (an agent: its mocap pose)."""
        name = self.models[i].name
        if self._is_agent[i]:
            k = self._mocap[name]
            return _pose(self.data.mocap_pos[k], self.data.mocap_quat[k])
        a = self._qpos[name]
        return _pose(self.data.qpos[a : a + 3], self.data.qpos[a + 3 : a + 7])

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
        if not n:
            return
        mj = import_mujoco()
        if not self._rigid:
            mj.mj_step(self.model, self.data, nstep=int(n))
            return
        for _ in range(int(n)):
            mj.mj_step(self.model, self.data)
            self._carry_rigid()
        mj.mj_forward(self.model, self.data)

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
        mj = import_mujoco()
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
            from the kinematics of the previous step). The state's quaternions, which the integrator lets
            drift from unit length, are normalised before they become rotations: ``R`` is orthonormal to
            rounding (``|R^T R - I|`` about 1e-15).
        """
        return {m.name: self._pose_of(i) for i, m in enumerate(self.models)}

    def set_mocap_pose(self, name: str, T_world_agent: np.ndarray) -> None:
        """Sets the pose of an agent (hand / gripper mocap body); it takes effect at the next step or render.

        Move in small increments between steps: a welded object is pulled after the agent by a stiff
        constraint, and a large jump gives it a large velocity.
        """
        self._check_name(name, agent=True)
        T = check_transform(T_world_agent, "T_world_agent")
        k = self._mocap[name]
        self.data.mocap_pos[k] = T[:3, 3]
        self.data.mocap_quat[k] = quat_from_matrix(T[:3, :3])

    def weld(self, hand_name: str, object_name: str, *, rigid: bool = False) -> None:
        """Rigidly attaches an object to an agent, keeping their current relative pose.

        Activates the equality constraint ``weld:<hand>:<object>`` (compiled inactive for every agent /
        object pair) with its relative pose set to the present ``T_agent_object``, so the object does not
        jump. While welded, contacts between the object and agents (and kinematic bodies) are switched off (the weld alone carries
        it; fingers closing on it would otherwise fight the constraint); contacts with the table and other
        objects remain. The constraint is soft (4 ms time constant); a carried object keeps its relative
        pose to within about 0.01 mm when the agent moves 1 mm per 4 ms.

        With ``rigid``, the object is moved with the agent at every timestep besides (its pose set to the
        agent's times the relative pose, its velocity zeroed): a firm hand's grip, which the soft constraint
        alone is not for a fast hand (it trails about 1.5 cm behind a hand moving 2 m/s, and catches up
        when the hand stops).

        Args:
            hand_name: An agent (``"hand"`` / ``"gripper"`` category) or a weldable kinematic body.
            object_name: A free object.
            rigid: Carry the object with the agent exactly (see above).
        """
        self._check_welder(hand_name)
        self._check_name(object_name, agent=False)
        mj = import_mujoco()
        e = self._welds[(hand_name, object_name)]
        poses = self.object_poses()
        T_hand = poses[hand_name] if hand_name in poses else self.kinematic_poses()[hand_name]
        T_rel = np.linalg.inv(T_hand) @ poses[object_name]
        # eq_data of a weld: anchor (3), relpos (3), relquat (4), torquescale (1); relpose = pose of body2
        # in body1's frame.
        self.model.eq_data[e, 0:3] = 0.0
        self.model.eq_data[e, 3:6] = T_rel[:3, 3]
        self.model.eq_data[e, 6:10] = quat_from_matrix(T_rel[:3, :3])
        self.model.eq_data[e, 10] = 1.0
        self.data.eq_active[e] = 1
        for g in self._collision_geoms[object_name]:
            self.model.geom_conaffinity[g] = 1
        if rigid:
            self._rigid[object_name] = (hand_name, T_rel)
        mj.mj_forward(self.model, self.data)

    def _agent_pose(self, name: str) -> np.ndarray:
        if name in self._mocap and self._is_agent[self.names.index(name)]:
            k = self._mocap[name]
            return _pose(self.data.mocap_pos[k], self.data.mocap_quat[k])
        return self.kinematic_poses()[name]

    def _carry_rigid(self) -> None:
        """Puts every rigidly welded object where its agent holds it, at rest relative to it."""
        for obj, (agent, T_rel) in self._rigid.items():
            T = self._agent_pose(agent) @ T_rel
            a, v = self._qpos[obj], self._dof[obj]
            self.data.qpos[a : a + 3] = T[:3, 3]
            self.data.qpos[a + 3 : a + 7] = quat_from_matrix(T[:3, :3])
            self.data.qvel[v : v + 6] = 0.0

    def release(self, hand_name: str, object_name: str | None = None) -> None:
        """Deactivates the weld of ``object_name`` (all objects when None) to ``hand_name``."""
        self._check_welder(hand_name)
        if object_name is not None:
            self._check_name(object_name, agent=False)
        for (agent, obj), e in self._welds.items():
            if agent == hand_name and (object_name is None or obj == object_name):
                self.data.eq_active[e] = 0
                if self._rigid.get(obj, ("",))[0] == hand_name:
                    del self._rigid[obj]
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
            RendererError: the GL context could not be created (e.g. no
                :func:`~catmanip.sim.gl.select_gl_backend` before mujoco was imported), or the world is
                closed.
        """
        if self._closed:
            raise RendererError("render: this World is closed")
        if self._renderer is None:
            self._renderer = OffscreenRenderer(
                self.model, self._intrinsics, self.camera_id, self.VISUAL_GROUP
            )
        return self._renderer.render(
            self.data,
            self._intrinsics,
            self._T_world_camera,
            self.depth_range,
            self._geom2inst,
            segmentation=segmentation,
        )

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
