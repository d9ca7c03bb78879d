# SPDX-License-Identifier: BSD-3-Clause
"""Executing a robot's joint trajectory in the simulated world: grasp, carry, release, settle, judge.

The robot in MuJoCo (the choice): **kinematic replay**. Every collision geometry of the arm and its
gripper becomes one MuJoCo mocap body (a :class:`~catmanip.sim.types.KinematicBody`) whose pose is set
from the forward kinematics of ``q(t)`` before every 2 ms physics step, ``q`` interpolated linearly
between the trajectory's samples. The arm is thus position-controlled and infinitely stiff: it follows
the trajectory exactly, whatever it touches, and an arm that sweeps through an object pushes it out of
the way (the contact solver resolves the penetration of a teleported mocap body within a few steps).
The alternative, the URDF as an articulated MuJoCo body driven by high-gain position actuators, would
add tracking error, gain tuning and the need for the links' inertias without telling the caller more
about whether a planned trajectory works; the replay is exact, simple and robust.

Geometry: coal primitives map one to one -- ``Box(halfSide)`` to a MuJoCo box of half-sizes ``halfSide``,
``Cylinder(radius, halfLength)`` (centred, axis z, as in MuJoCo) to a cylinder of size
``(radius, halfLength)``, ``Sphere(radius)`` to a sphere; meshes (the Panda's BVH models / convex hulls
read from STL) become MuJoCo mesh geoms from their vertices, of which MuJoCo renders and collides the
convex hull. Robot geometries collide with the objects, not with the table (the base may stand beside
or on it) and not with each other (self-collision is the planner's business). They are rendered in
``robot_color`` and all carry the instance id :attr:`World.kinematic_instance_id` (``1 + len(models)``),
so the instance mask written per frame (``instance + 1``, the demo format) holds ``2 + len(models)`` on
the robot: 0 nothing, 1 table, ``2 + i`` object i, ``2 + len(models)`` the robot.

The gripper, two ways (``grasp`` of :func:`build_world`):

- ``"friction"`` (the default): the physical gripper of :mod:`catmanip.sim.gripper`. The gripper's
  geometries and those of the arm's last link ride on one hand body (a free joint whose pose is set from the
  kinematics at every step, its change of velocity applied as a force within the step) with the fingers on
  slide joints and force-limited actuators; a close command drives them in, friction holds what they
  pinch. Each close command's outcome (:class:`GraspEvent`) is judged from the physics: the object both
  fingers touch once they have stopped, held when it moves with the tcp (5 mm / 5 degrees) over the first
  5 cm of the lift; ``missed`` (nothing between the fingers), ``slipped`` or ``dropped`` otherwise.
- ``"weld"``: the models' fingers are fixed open. At a 0 -> 1 transition of the gripper command the object
  whose collision geometry overlaps the space between the finger pads (a box in the tcp frame spanning the
  pads' inner faces and their common extent along y and z) is welded to a bare kinematic body at the tcp,
  keeping its present relative pose (:meth:`World.weld`; while welded its contacts with the robot are
  off). The test is geometric, on the object's convex collision parts: points on a grid in that box inside a
  part, or a part's vertex inside the box; the one with the most grid points inside wins. The finger bodies
  then move in until they touch the object (``close_fingers``, visual only). At a 1 -> 0 transition the weld
  is released and the object falls under gravity and contacts.

Frames, units: poses 4x4 float64 ``T_a_b``; metres, radians, seconds. ``T_world_base`` is the robot
base (the root of the URDF) in the world frame of :class:`~catmanip.sim.world.World` (z up, table top at
z = 0). The tcp and grasp frame convention is :mod:`catmanip.tasks`' (+z approach, +x closing, origin
between the finger pads).
"""

from __future__ import annotations

import copy
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from catmanip import tasks
from catmanip._checks import check_transform
from catmanip.exceptions import InputError, RendererError
from catmanip.robot.model import pin  # imported there, its hppfcl warning silenced
from catmanip.sim import gripper as G
from catmanip.sim.gl import import_mujoco
from catmanip.sim.gripper import GRASP_MODES
from catmanip.sim.types import AGENT_CATEGORIES, ActuatedGripper, KinematicBody, KinematicGeom, ObjectModel
from catmanip.sim.world import World

if TYPE_CHECKING:
    from catmanip.io.recording import RecordingWriter
    from catmanip.robot.model import RobotModel

__all__ = [
    "Execution",
    "ExecutionResult",
    "GraspEvent",
    "build_world",
    "execute",
    "execute_trajectory",
    "judge",
    "robot_bodies",
    "robot_gripper",
    "set_robot_pose",
]

#: Default colour of the robot's geometry (RGB 0-255).
ROBOT_COLOR = (235, 125, 40)
#: Default colour of its gripper's geometry: the dark grey of the demonstrations' gripper
#: (:func:`catmanip.sim.families.make_gripper`), whose boxes the iiwa14's gripper shares, so that the policies
#: see at test time the hand they learnt from.
GRIPPER_COLOR = (60, 60, 64)
#: Tolerance on the joint limits, radians.
LIMIT_TOL = 1e-6
#: Grid points per axis of the box between the finger pads (the grasp test).
_GRID = 7


# --------------------------------------------------------------------------------------------------
# Robot geometry as kinematic bodies
# --------------------------------------------------------------------------------------------------


def _geom_of(obj: Any) -> KinematicGeom:
    """MuJoCo geometry of one pinocchio GeometryObject (in its own frame)."""
    g = obj.geometry
    kind = type(g).__name__
    scale = np.asarray(getattr(obj, "meshScale", np.ones(3)), dtype=np.float64)
    if kind == "Box":
        return KinematicGeom("box", tuple(float(v) for v in np.asarray(g.halfSide) * scale))
    if kind == "Cylinder":
        return KinematicGeom("cylinder", (float(g.radius), float(g.halfLength)))
    if kind == "Sphere":
        return KinematicGeom("sphere", (float(g.radius),))
    if hasattr(g, "vertices"):
        v = np.asarray(g.vertices() if callable(g.vertices) else g.vertices, dtype=np.float64)
        if v.ndim == 2 and v.shape[1] == 3 and len(v) >= 4:
            return KinematicGeom("mesh", (), vertices=v * scale)
    raise InputError(
        f"robot geometry {obj.name!r}: coal type {kind} is not supported (expected Box, Cylinder, Sphere or a "
        "mesh with vertices)"
    )


def _is_gripper(obj: Any) -> bool:
    """Whether a collision geometry is the gripper's (its name holds ``gripper``, ``finger``, ``hand`` or
    ``palm``)."""
    from catmanip.robot.self_filter import GRIPPER_WORDS

    return any(w in str(obj.name).lower() for w in GRIPPER_WORDS)


def _in_hand(robot: RobotModel, obj: Any) -> bool:
    """Whether a collision geometry rides on the physical gripper's hand body: the gripper's, and every other
    geometry of the joint the tcp hangs on (the last link, which what the hand holds may lean on)."""
    tcp_joint = robot.model.frames[robot.model.getFrameId(robot.tcp_frame)].parentJoint
    return _is_gripper(obj) or int(obj.parentJoint) == int(tcp_joint)


def _check_grasp(grasp: Any) -> str:
    if grasp not in GRASP_MODES:
        raise InputError(f"grasp: expected one of {list(GRASP_MODES)}, got {grasp!r}")
    return str(grasp)


class _Kinematics:
    """Forward kinematics of a robot's collision geometries and tcp, placed in the world.

    Args:
        robot: The arm.
        T_world_base: (4, 4) base pose in the world.
        prefix: Body name prefix.
    """

    def __init__(
        self, robot: RobotModel, T_world_base: np.ndarray, prefix: str, *, hand: bool = False
    ) -> None:
        self.robot = robot
        self.T_world_base = T_world_base
        self.prefix = prefix
        self._data = robot.model.createData()
        self._gdata = pin.GeometryData(robot.collision_model)
        self._tcp = int(robot.model.getFrameId(robot.tcp_frame))
        objs = robot.collision_model.geometryObjects
        #: Indices of the geometries that are kinematic bodies (all; with ``hand``, those of the physical
        #: gripper's hand body are not: the gripper's and the last link's, :func:`_in_hand`).
        self.index = [i for i, o in enumerate(objs) if not (hand and _in_hand(robot, o))]

    @property
    def geom_names(self) -> list[str]:
        objs = self.robot.collision_model.geometryObjects
        return [f"{self.prefix}/{objs[i].name}" for i in self.index]

    @property
    def tcp_name(self) -> str:
        return f"{self.prefix}/tcp"

    @property
    def names(self) -> list[str]:
        return [*self.geom_names, self.tcp_name]

    def poses(self, q: np.ndarray) -> np.ndarray:
        """(G + 1, 4, 4) world poses of the collision geometries of :attr:`index`, then the tcp."""
        m, d, gd = self.robot.model, self._data, self._gdata
        pin.forwardKinematics(m, d, q)
        pin.updateGeometryPlacements(m, d, self.robot.collision_model, gd)
        tcp = pin.updateFramePlacement(m, d, self._tcp).homogeneous
        out = np.empty((len(self.index) + 1, 4, 4))
        oMg = gd.oMg
        for k, i in enumerate(self.index):
            out[k] = oMg[i].homogeneous
        out[-1] = tcp
        return np.einsum("ij,njk->nik", self.T_world_base, out)


def robot_bodies(
    robot: RobotModel,
    T_world_base: np.ndarray,
    q: Any = None,
    *,
    color: tuple[int, int, int] = ROBOT_COLOR,
    prefix: str = "robot",
    gripper_color: tuple[int, int, int] | None = GRIPPER_COLOR,
    hand: bool = True,
) -> tuple[KinematicBody, ...]:
    """The robot's collision geometry as kinematic bodies for :class:`~catmanip.sim.world.World`.

    One body per geometry object of ``robot.collision_model`` (named ``"<prefix>/<geometry name>"``, its
    geometry at the body origin), then a bare body ``"<prefix>/tcp"`` at the tcp (weldable with ``hand``: the
    weld grasps hold objects there).

    Args:
        robot: The arm (:func:`~catmanip.robot.model.load_iiwa14`, :func:`~catmanip.robot.model.load_panda`).
        T_world_base: (4, 4) pose of the robot base in the world.
        q: (7,) initial joint angles, radians; default ``robot.q_home``.
        color: RGB 0-255 of the robot's geometry.
        prefix: Body name prefix (must not clash with object names).
        gripper_color: RGB 0-255 of the gripper's geometries (names holding ``gripper``, ``finger``, ``hand``
            or ``palm``); None: ``color``.
        hand: Include the gripper's geometries (the weld grasps' fixed gripper); without, they are left to
            :func:`robot_gripper` (the physical gripper).

    Returns:
        The bodies, geometries first, tcp last.

    Raises:
        InputError: bad pose or ``q``, or an unsupported geometry type.
    """
    T = check_transform(T_world_base, "T_world_base")
    qa = robot.q_home if q is None else robot.check_q(q)
    kin = _Kinematics(robot, T, prefix, hand=not hand)
    poses = kin.poses(np.asarray(qa, dtype=np.float64))
    objs = robot.collision_model.geometryObjects

    def colour_of(o: Any) -> tuple[int, int, int]:
        return gripper_color if gripper_color is not None and _is_gripper(o) else color

    bodies = [
        KinematicBody(name, (_geom_of(objs[i]),), poses[k], color=colour_of(objs[i]))
        for k, (name, i) in enumerate(zip(kin.geom_names, kin.index, strict=True))
    ]
    bodies.append(KinematicBody(kin.tcp_name, (), poses[-1], color=color, weldable=hand))
    return tuple(bodies)


def robot_gripper(
    robot: RobotModel,
    T_world_base: np.ndarray,
    q: Any = None,
    *,
    prefix: str = "robot",
    color: tuple[int, int, int] = GRIPPER_COLOR,
    force: float | None = None,
    link_color: tuple[int, int, int] = ROBOT_COLOR,
) -> ActuatedGripper:
    """The robot's gripper as a physical gripper (:mod:`catmanip.sim.gripper`) for
    :class:`~catmanip.sim.world.World`: its palm geometries fixed in a hand body at the tcp, its finger
    geometries (names holding ``finger``; the side of each by its centre's x in the tcp frame) on two slide
    joints, open as the model has them.

    Args:
        robot: The arm; T_world_base: its base pose in the world; q: (7,) initial joint angles (default
            ``q_home``).
        prefix: The hand is ``"<prefix>/hand"``.
        color: RGB 0-255 of its geometries.
        force: Most force of each finger, N; default :data:`catmanip.sim.gripper.FINGER_FORCE`.
        link_color: RGB 0-255 of the last link's geometries, which ride on the hand too (what the hand holds
            may lean on them; as mocap bodies they would hold it back, having no velocity in the solver).

    Raises:
        InputError: bad pose or ``q``, no finger geometries on both sides, or an unsupported geometry type.
    """
    T = check_transform(T_world_base, "T_world_base")
    qa = robot.q_home if q is None else robot.check_q(q)
    lo, hi, side_of = _finger_box(robot)
    kin = _Kinematics(robot, np.eye(4), "r")
    poses = kin.poses(np.asarray(robot.q_home, dtype=np.float64))
    T_tcp_base = np.linalg.inv(poses[-1])
    palm: list[KinematicGeom] = []
    link: list[KinematicGeom] = []
    fingers: dict[int, list[KinematicGeom]] = {1: [], -1: []}
    for i, o in enumerate(robot.collision_model.geometryObjects):
        if not _in_hand(robot, o):
            continue
        g = _geom_of(o)
        g = KinematicGeom(g.kind, g.size, T_tcp_base @ poses[i], g.vertices)
        if i in side_of:
            fingers[side_of[i]].append(g)
        else:
            (palm if _is_gripper(o) else link).append(g)
    T_world_tcp = _Kinematics(robot, T, prefix).poses(np.asarray(qa, dtype=np.float64))[-1]
    return ActuatedGripper(
        f"{prefix}/hand",
        tuple(palm),
        tuple(fingers[1]),
        tuple(fingers[-1]),
        float(hi[0] - lo[0]),
        T_world_tcp,
        color=color,
        force=G.FINGER_FORCE if force is None else float(force),
        link=tuple(link),
        link_color=link_color,
    )


def build_world(
    models: Sequence[ObjectModel],
    poses: Sequence[np.ndarray],
    robot: RobotModel,
    T_world_base: np.ndarray,
    q0: Any = None,
    *,
    robot_color: tuple[int, int, int] = ROBOT_COLOR,
    prefix: str = "robot",
    grasp: str = "friction",
    **world_kwargs: Any,
) -> World:
    """A :class:`~catmanip.sim.world.World` of the objects with the robot in it.

    Args:
        models: The objects (see :class:`World`).
        poses: Their initial (4, 4) ``T_world_object``.
        robot: The arm.
        T_world_base: (4, 4) robot base pose in the world.
        q0: (7,) initial joint angles (the trajectory's first sample is a good choice); default ``q_home``.
        robot_color: RGB 0-255 of the robot.
        prefix: Name prefix of the robot's bodies.
        grasp: ``"friction"``: the physical gripper (:func:`robot_gripper`), grasps hold by friction;
            ``"weld"``: the fixed gripper, a close command welds the object between the pads to the tcp.
        **world_kwargs: Passed on to :class:`World` (camera, table size, ...).

    Returns:
        The world (close it, or use it as a context manager).
    """
    mode = _check_grasp(grasp)
    bodies = robot_bodies(robot, T_world_base, q0, color=robot_color, prefix=prefix, hand=mode == "weld")
    gripper = (
        robot_gripper(robot, T_world_base, q0, prefix=prefix, link_color=robot_color)
        if mode == "friction"
        else None
    )
    return World(models, poses, kinematic_bodies=bodies, gripper=gripper, **world_kwargs)


def set_robot_pose(
    world: World, robot: RobotModel, T_world_base: np.ndarray, q: Any, *, prefix: str = "robot"
) -> None:
    """Puts the robot of a world built by :func:`build_world` at ``q`` (7,), still: the arm's bodies and,
    with the physical gripper, its hand (the fingers keep their state). Call ``mujoco.mj_forward`` (or step)
    before rendering.

    Raises:
        InputError: bad ``q`` or pose, or a world without the robot's bodies.
    """
    T = check_transform(T_world_base, "T_world_base")
    qa = np.asarray(robot.check_q(q), dtype=np.float64)
    kin = _Kinematics(robot, T, prefix, hand=world.gripper is not None)
    poses = kin.poses(qa)
    world.set_kinematic_poses(kin.names, poses)
    if world.gripper is not None:
        world.set_gripper_motion(poses[-1], poses[-1], float(world.model.opt.timestep))


# --------------------------------------------------------------------------------------------------
# The grasp test
# --------------------------------------------------------------------------------------------------


def _finger_box(robot: RobotModel) -> tuple[np.ndarray, np.ndarray, dict[int, int]]:
    """The box between the finger pads (from the fingers' geometry) and the fingers' sides.

    The fingers are the collision geometries whose name contains ``"finger"``; the side of each is the
    sign of its centre's x in the tcp frame. The box spans, along x, from the -x finger's innermost point to
    the +x finger's, and along y and z the extent the two fingers share.

    Returns:
        (lo, hi): (3,) corners of the box, tcp frame, metres; and ``{geometry index: +1 or -1}`` of the
        finger geometries.
    """
    q = np.asarray(robot.q_home, dtype=np.float64)
    kin = _Kinematics(robot, np.eye(4), "r")
    poses = kin.poses(q)
    T_tcp_base = np.linalg.inv(poses[-1])
    sides: dict[int, list[np.ndarray]] = {1: [], -1: []}
    side_of: dict[int, int] = {}
    for i, obj in enumerate(robot.collision_model.geometryObjects):
        if "finger" not in obj.name:
            continue
        g = _geom_of(obj)
        if g.kind == "box":
            h = np.asarray(g.size)
            pts = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * h
        elif g.kind == "mesh":
            pts = np.asarray(g.vertices)
        else:
            r = g.size[0]
            hl = g.size[1] if g.kind == "cylinder" else r
            pts = np.array([[sx * r, sy * r, sz * hl] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        T = T_tcp_base @ poses[i]
        p = pts @ T[:3, :3].T + T[:3, 3]
        side_of[i] = 1 if p[:, 0].mean() > 0 else -1
        sides[side_of[i]].append(p)
    if not sides[1] or not sides[-1]:
        raise InputError(
            f"{robot.name}: expected finger collision geometries (names containing 'finger') on both sides "
            "of the tcp's x axis"
        )
    pos, neg = np.vstack(sides[1]), np.vstack(sides[-1])
    lo = np.array(
        [neg[:, 0].max(), max(pos[:, 1].min(), neg[:, 1].min()), max(pos[:, 2].min(), neg[:, 2].min())]
    )
    hi = np.array(
        [pos[:, 0].min(), min(pos[:, 1].max(), neg[:, 1].max()), min(pos[:, 2].max(), neg[:, 2].max())]
    )
    if not np.all(hi > lo):
        raise InputError(f"{robot.name}: the finger pads do not face each other across the tcp's x axis")
    return lo, hi, side_of


def _inside(points: np.ndarray, parts: list[tuple[np.ndarray, np.ndarray | None]]) -> np.ndarray:
    """(N,) whether each of (N, 3) points (object frame) lies in one of the object's convex parts."""
    inside = np.zeros(len(points), dtype=bool)
    for _, eq in parts:
        if eq is not None:
            inside |= np.all(points @ eq[:, :3].T + eq[:, 3] <= 1e-9, axis=1)
    return inside


def _hull_halfspaces(vertices: np.ndarray) -> np.ndarray | None:
    """(K, 4) outward half-spaces ``a . p + b <= 0`` of the convex hull of (V, 3) points (None if flat)."""
    from scipy.spatial import ConvexHull, QhullError

    try:
        return np.asarray(ConvexHull(vertices).equations)
    except (QhullError, ValueError):
        return None


def _overlap_score(T_tcp_object: np.ndarray, parts: list[tuple[np.ndarray, np.ndarray | None]], box) -> int:
    """How much of an object lies between the finger pads.

    Args:
        T_tcp_object: (4, 4) the object's pose in the tcp frame.
        parts: Its convex collision parts: (V, 3) vertices and (K, 4) half-spaces, object frame.
        box: (lo, hi, grid): the box between the pads, tcp frame, and (N, 3) grid points in it.

    Returns:
        The number of grid points inside a part; else 1 when a part's vertex lies in the box (a thin object
        between grid points); else 0.
    """
    lo, hi, grid = box
    T_obj_tcp = np.linalg.inv(T_tcp_object)
    grid_o = grid @ T_obj_tcp[:3, :3].T + T_obj_tcp[:3, 3]
    inside = _inside(grid_o, parts)
    any_vertex = False
    for verts, _ in parts:
        v = verts @ T_tcp_object[:3, :3].T + T_tcp_object[:3, 3]
        any_vertex |= bool(np.any(np.all((v >= lo) & (v <= hi), axis=1)))
    n = int(inside.sum())
    return n if n else int(any_vertex)


# --------------------------------------------------------------------------------------------------
# Results
# --------------------------------------------------------------------------------------------------


#: What a close command came to (:attr:`GraspEvent.outcome`): the object was held; nothing was held (the
#: fingers closed on nothing, or let it go in the lift); it moved in the fingers by more than the tolerance
#: after the lift (:data:`~catmanip.sim.gripper.HOLD_TOLERANCE_M`, ``_DEG``); the fingers lost it while closed.
GRASP_OUTCOMES = ("held", "missed", "slipped", "dropped")


@dataclass(frozen=True)
class GraspEvent:
    """One close command and what it did.

    Attributes:
        obj: The object grasped (weld: welded to the gripper; friction: it moved with the gripper over the
            lift, see :mod:`catmanip.sim.gripper`), or None.
        close_time: Trajectory time of the 0 -> 1 transition, seconds.
        open_time: Trajectory time of the following 1 -> 0 transition, or None if it was still closed at
            the end.
        outcome: One of :data:`GRASP_OUTCOMES`.
        pinched: The object both fingers touched when the lift began (friction), or ``obj`` (weld).
        opening: The finger opening when the lift began, metres (friction; None with welds).
        slip_m: Largest translation of the object relative to the tcp from the lift's start while closed,
            metres (0 with welds).
        slip_deg: Largest rotation of it, degrees.
    """

    obj: str | None
    close_time: float
    open_time: float | None
    outcome: str = "held"
    pinched: str | None = None
    opening: float | None = None
    slip_m: float = 0.0
    slip_deg: float = 0.0


def _weld_event(open_event: tuple[str | None, float], open_time: float | None) -> GraspEvent:
    """A weld grasp's event: held when the close welded an object, missed when nothing was between the pads."""
    obj, close_time = open_event
    return GraspEvent(obj, close_time, open_time, "held" if obj else "missed", obj)


def _rotation_deg(R: np.ndarray) -> float:
    """Angle of a rotation matrix, degrees."""
    return math.degrees(math.acos(float(np.clip(0.5 * (np.trace(R) - 1.0), -1.0, 1.0))))


#: Physics steps in a row without both fingers on the object after which it is lost (50 ms).
_LOST_STEPS = 25
#: The fingers have stopped (on an object) below this speed, m/s.
_SETTLED_FINGER_SPEED = 2e-3


class _GripWatch:
    """A physical grasp in progress (see :mod:`catmanip.sim.gripper`): the object the fingers pinch when the
    tcp starts to move after the close, judged over the first :data:`~catmanip.sim.gripper.LIFT_WINDOW_M` of
    the motion (held, or missed / slipped), then watched while closed (slipped, dropped)."""

    def __init__(self, close_time: float, T_world_tcp: np.ndarray) -> None:
        self.close_time = close_time
        self.T_close = T_world_tcp.copy()
        self.lifting = False  # the tcp has left the close pose
        self.judged = False  # the lift window is over
        self.obj: str | None = None  # the pinched object at the lift's start
        self.ref: np.ndarray | None = None  # its pose in the tcp frame then
        self.opening: float | None = None
        self.slip_m = 0.0
        self.slip_deg = 0.0
        self.lost = False  # the fingers let go of it
        self.unpinched = 0  # steps in a row without both fingers on it
        self.held: str | None = None  # the object grasped, once judged

    def _start(self, world: World, T_world_tcp: np.ndarray) -> None:
        self.lifting = True
        self.opening = world.gripper_opening()
        pinched = world.pinched()
        if pinched and self.opening > G.CLOSED_OPENING:
            self.obj = pinched[0]
            self.ref = np.linalg.inv(T_world_tcp) @ world.object_pose(self.obj)

    def _track(self, world: World, T_world_tcp: np.ndarray) -> None:
        if self.obj is None or self.ref is None or self.lost:
            return
        pinched, external = world.grip(self.obj)
        if self.obj not in pinched:
            self.unpinched += 1  # contacts flicker: lost after LOST_STEPS steps in a row without both fingers
            self.lost = self.unpinched >= _LOST_STEPS
            return
        self.unpinched = 0
        T = np.linalg.inv(T_world_tcp) @ world.object_pose(self.obj)
        if external and self.judged:
            # Put down on (or pushed by) something: the grip gives, as it should; the slip of the carry is
            # measured from where it is when it hangs free again.
            self.ref = T
            return
        D = np.linalg.inv(self.ref) @ T
        self.slip_m = max(self.slip_m, float(np.linalg.norm(T[:3, 3] - self.ref[:3, 3])))
        self.slip_deg = max(self.slip_deg, _rotation_deg(D[:3, :3]))

    def _within(self) -> bool:
        return self.slip_m <= G.HOLD_TOLERANCE_M and self.slip_deg <= G.HOLD_TOLERANCE_DEG

    def _judge(self) -> None:
        self.judged = True
        self.held = self.obj if self.obj is not None and not self.lost and self._within() else None

    def update(self, world: World, T_world_tcp: np.ndarray) -> None:
        """After a physics step, with the tcp's pose."""
        if not self.lifting:
            moved = float(np.linalg.norm(T_world_tcp[:3, 3] - self.T_close[:3, 3]))
            # The grasp starts when the fingers have stopped on something (force balance), or when the tcp
            # has gone the whole lift window without that (closed on nothing: missed).
            settled = world.finger_speed() < _SETTLED_FINGER_SPEED and bool(world.pinched())
            if not settled and moved < G.LIFT_WINDOW_M:
                return
            self._start(world, T_world_tcp)
            self.T_close = T_world_tcp.copy()  # the lift window counts from here
            if self.obj is None:
                self._judge()
                return
        self._track(world, T_world_tcp)
        moved = float(np.linalg.norm(T_world_tcp[:3, 3] - self.T_close[:3, 3]))
        if not self.judged and (moved >= G.LIFT_WINDOW_M or self.lost):
            self._judge()

    def event(self, world: World, T_world_tcp: np.ndarray, open_time: float | None) -> GraspEvent:
        """The event so far (judged now when the lift window is not over: the tcp never moved, or not far);
        the watch itself is left as it is."""
        w = copy.copy(self)
        if not w.lifting:
            w._start(world, T_world_tcp)
        if not w.judged:
            w._judge()
        return w._event(open_time)

    def _event(self, open_time: float | None) -> GraspEvent:
        if self.obj is None:
            outcome = "missed"
        elif self.held is None:
            outcome = "slipped"
        elif self.lost:
            outcome = "dropped"
        elif not self._within():
            outcome = "slipped"
        else:
            outcome = "held"
        return GraspEvent(
            self.held, self.close_time, open_time, outcome, self.obj, self.opening, self.slip_m, self.slip_deg
        )


@dataclass(frozen=True, eq=False)
class ExecutionResult:
    """What happened when a trajectory was executed.

    Attributes:
        final_poses: ``{name: (4, 4) T_world_object}`` of every object at the end (after settling).
        grasped: The first object grasped, or None if no close command grasped anything.
        grasp_time: Trajectory time it was grasped, seconds (None if nothing was).
        release_time: Trajectory time it was released, seconds (None if never, or still held).
        held_at_end: The object the gripper still holds at the end, or None.
        events: Every close command in order (one per 0 -> 1 transition).
        max_penetration: Deepest contact of the robot with a non-grasped object over the run, metres
            (0 when it never touched one).
        touched: The objects the robot touched while they were not held, in object order.
        num_frames: Frames added to the writer (0 without one).
        duration: Simulated seconds, trajectory plus settling.
        settled: Whether the free objects came to rest (point speeds below 2 mm/s for 0.1 s) within
            ``settle_time`` after the trajectory ended.
        trace_t: (K,) times of the trace, seconds from the trajectory's start (every ``frame_period``).
        trace_positions: ``{name: (K, 3)}`` object origin positions, world frame, metres, at ``trace_t``.
        robot_mask_value: The robot's value in the written instance masks (``2 + len(models)``).
        grasp_mode: ``"friction"`` or ``"weld"`` (:data:`~catmanip.sim.gripper.GRASP_MODES`).
    """

    final_poses: dict[str, np.ndarray]
    grasped: str | None
    grasp_time: float | None
    release_time: float | None
    held_at_end: str | None
    events: tuple[GraspEvent, ...]
    max_penetration: float
    touched: tuple[str, ...]
    num_frames: int
    duration: float
    settled: bool
    trace_t: np.ndarray
    trace_positions: dict[str, np.ndarray]
    robot_mask_value: int
    grasp_mode: str = "weld"

    @property
    def grasp_failure(self) -> str | None:
        """How the first grasp that failed went: ``"missed"``, ``"slipped"`` or ``"dropped"``; None when every
        grasp held."""
        return next((e.outcome for e in self.events if e.outcome != "held"), None)


# --------------------------------------------------------------------------------------------------
# Input checks
# --------------------------------------------------------------------------------------------------


def _check_inputs(
    robot: RobotModel, t: Any, q: Any, gripper: Any
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    arrays = []
    for name, value in (("t", t), ("q", q), ("gripper", gripper)):
        try:
            a = np.asarray(value)
            if a.dtype == object or not (np.issubdtype(a.dtype, np.number) or a.dtype == bool):
                raise TypeError
            a = a.astype(np.float64)
        except (TypeError, ValueError):
            raise InputError(
                f"{name}: expected a numeric array, got {type(value).__name__}; pass numpy arrays "
                "t (M,) seconds, q (M, 7) radians, gripper (M,) 0 open / 1 closed"
            ) from None
        arrays.append(a)
    ta, qa, ga = arrays
    nq = robot.nq
    if ta.ndim != 1 or len(ta) < 1:
        raise InputError(f"t: expected shape (M,) with M >= 1 sample times in seconds, got shape {ta.shape}")
    m = len(ta)
    if qa.shape != (m, nq):
        raise InputError(
            f"q: expected shape ({m}, {nq}) (one {robot.name} configuration per t), got {qa.shape}"
        )
    if ga.shape != (m,):
        raise InputError(
            f"gripper: expected shape ({m},) (one command per t, 0 open / 1 closed), got {ga.shape}"
        )
    for name, a in (("t", ta), ("q", qa), ("gripper", ga)):
        if not np.all(np.isfinite(a)):
            bad = np.argwhere(~np.isfinite(a))[0].tolist()
            raise InputError(f"{name}: expected finite values, got {a[tuple(bad)]} at index {bad}")
    if m > 1 and np.any(np.diff(ta) < 0):
        k = int(np.flatnonzero(np.diff(ta) < 0)[0])
        raise InputError(
            f"t: expected non-decreasing times, got t[{k}] = {ta[k]} > t[{k + 1}] = {ta[k + 1]}; sort the samples"
        )
    if np.any((ga < 0) | (ga > 1)):
        raise InputError(
            f"gripper: expected values in [0, 1] (0 open, 1 closed), got {ga.min()} .. {ga.max()}"
        )
    lo, hi = np.asarray(robot.q_min), np.asarray(robot.q_max)
    out = (qa < lo - LIMIT_TOL) | (qa > hi + LIMIT_TOL)
    if np.any(out):
        k, j = (int(v) for v in np.argwhere(out)[0])
        raise InputError(
            f"q[{k}, {j}] ({robot.joint_names[j]}) = {qa[k, j]:.6g} rad is outside the {robot.name} limits "
            f"[{lo[j]:.6g}, {hi[j]:.6g}] (tolerance {LIMIT_TOL:g}); plan within the limits or clip q"
        )
    return ta, qa, ga


# --------------------------------------------------------------------------------------------------
# Execution
# --------------------------------------------------------------------------------------------------

#: Free objects are at rest when no point moves faster than this, m/s.
_REST_SPEED = 2e-3
#: Physics steps between two rest checks while settling.
_SETTLE_CHUNK = 10


def _check_seconds(settle_time: Any, frame_period: Any) -> None:
    """Raises InputError unless ``settle_time`` >= 0 and ``frame_period`` > 0 are finite seconds."""
    for name, value, lo_ok in (("settle_time", settle_time, 0.0), ("frame_period", frame_period, None)):
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
            raise InputError(f"{name}: expected a finite number of seconds, got {value!r}")
        if (lo_ok is None and value <= 0) or (lo_ok is not None and value < lo_ok):
            raise InputError(
                f"{name}: expected {'>= 0' if lo_ok is not None else '> 0'} seconds, got {value}"
            )


def _joint_angles_at(ta: np.ndarray, qa: np.ndarray, s: float) -> np.ndarray:
    """Joint angles at trajectory time ``s`` (after ``ta[0]``).

    Args:
        ta: (M,) non-decreasing sample times, seconds.
        qa: (M, 7) joint angles, radians.
        s: The time, seconds.

    Returns:
        (7,) joint angles, radians: linear between the samples around ``s``, the last sample after the end.
    """
    j = int(np.searchsorted(ta, s, side="right")) - 1
    if j >= len(ta) - 1:
        return qa[-1]
    span = ta[j + 1] - ta[j]
    w = 0.0 if span <= 0 else (s - ta[j]) / span
    return (1.0 - w) * qa[j] + w * qa[j + 1]


class _Replay:
    """One execution in progress: the robot's pose and gripper, what it holds and touched, what was recorded.

    The steps of :func:`execute_trajectory` are its methods: :meth:`follow` replays the trajectory (at a
    change of the gripper command :meth:`close_gripper` or :meth:`open_gripper`; for each 2 ms physics step
    :meth:`pose_robot` before and :meth:`note_contacts` after it; :meth:`record` every ``frame_period``),
    :meth:`settle` runs the physics on with the robot still, and :meth:`finish` sums it all up.

    Args:
        world: A world with the robot's kinematic bodies (the caller has checked them).
        robot: The arm.
        kin: The robot's kinematics in the world, with the world's body names.
        writer: Where frames go, or None (see :func:`execute_trajectory`).
        frame_period: Seconds between frames and between trace samples, > 0.
        close_fingers: Move the fingers in on a grasp (see :func:`execute_trajectory`).
    """

    def __init__(
        self,
        world: World,
        robot: RobotModel,
        kin: _Kinematics,
        *,
        writer: RecordingWriter | None,
        frame_period: float,
        close_fingers: bool,
    ) -> None:
        self.world = world
        self.kin = kin
        self.names = kin.names
        self.writer = writer
        self.frame_period = frame_period
        self.close_fingers = close_fingers
        self.dt = float(world.model.opt.timestep)
        # The gripper: the box between the finger pads (tcp frame), grid points in it, the fingers' sides.
        box_lo, box_hi, self.finger_sides = _finger_box(robot)
        self.finger_shift = {1: 0.0, -1: 0.0}  # inward travel of the +x / -x fingers, metres
        axes = [np.linspace(box_lo[i], box_hi[i], _GRID) for i in range(3)]
        grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
        self.finger_box = (box_lo, box_hi, grid)
        # The free objects: their convex collision parts (object frame) and geom ids.
        self.free = [m.name for m in world.models if m.category not in AGENT_CATEGORIES]
        free_models = {m.name: m for m in world.models if m.name in self.free}
        self.hulls: dict[str, list[tuple[np.ndarray, np.ndarray | None]]] = {
            n: [
                (
                    np.asarray(p.vertices, dtype=np.float64),
                    _hull_halfspaces(np.asarray(p.vertices, dtype=np.float64)),
                )
                for p in free_models[n].collision
            ]
            for n in self.free
        }
        self.robot_geoms = world.kinematic_geom_ids()
        self.hand_geoms = set(world.gripper_geom_ids().tolist()) if world.gripper is not None else set()
        self.geom_owner = {g: n for n in self.free for g in world.collision_geom_ids(n)}
        # What happened so far.
        self.held: str | None = None
        self.events: list[GraspEvent] = []
        self.open_event: tuple[str | None, float] | None = None  # (object, close time) until the release
        self.max_penetration = 0.0
        self.touched: set[str] = set()
        self.trace_t: list[float] = []
        self.trace_p: dict[str, list[np.ndarray]] = {n: [] for n in world.names}
        self.frames = 0
        self.next_frame = 0.0
        self.closed = False  # the gripper's last command
        self.clock = 0.0  # simulated seconds since the first trajectory's start
        self.q: np.ndarray | None = None  # the robot's configuration after the last trajectory
        # The physical gripper (friction grasps): the grasp being watched, the hand's pose now.
        self.friction = world.gripper is not None
        self.watch: _GripWatch | None = None
        self.handled: str | None = (
            None  # the object of the last physical grasp (its hand contacts are handling)
        )
        self.tcp_now: np.ndarray | None = None

    def pose_robot(self, q: np.ndarray, *, start: bool = False) -> None:
        """Sets the robot's bodies to the configuration ``q`` (7,) (weld: the fingers moved in by their
        travel). The physical gripper's hand is put where the tcp is now, moving so as to reach ``q``'s tcp
        after one step (``start``: put at ``q``'s tcp, still)."""
        poses = self.kin.poses(q)
        if self.friction:
            T = poses[-1]
            self.world.set_gripper_motion(T if start or self.tcp_now is None else self.tcp_now, T, self.dt)
            self.tcp_now = T
        else:
            for i, side in self.finger_sides.items():
                poses[i, :3, 3] -= side * self.finger_shift[side] * poses[-1, :3, 0]
        self.world.set_kinematic_poses(self.names, poses)

    def hold_hand(self) -> None:
        """Keeps the physical gripper's hand still where it is (before a step with the robot still)."""
        if self.friction and self.tcp_now is not None:
            self.world.set_gripper_motion(self.tcp_now, self.tcp_now, self.dt)

    def after_step(self) -> None:
        """Notes contacts and, with a physical grasp, watches it."""
        self.note_contacts()
        if self.watch is not None and self.tcp_now is not None:
            self.watch.update(self.world, self.tcp_now)
            self.held = self.watch.held if self.watch.judged and not self.watch.lost else None

    def record(self, elapsed: float) -> None:
        """Adds a trace sample (and a frame with a writer) if ``elapsed`` seconds reached the next period."""
        if elapsed + 1e-9 < self.next_frame:
            return
        self.next_frame += self.frame_period
        poses = self.world.object_poses()
        self.trace_t.append(elapsed)
        for n in self.world.names:
            self.trace_p[n].append(poses[n][:3, 3].copy())
        if self.writer is not None:
            out = self.world.render()
            if out.instance is None:
                raise RendererError("the world rendered no instance ids although they were asked for")
            mask = (out.instance + 1).astype(np.uint16)
            self.writer.add_frame(out.color, out.depth, mask)
            self.frames += 1

    def note_contacts(self) -> None:
        """Notes the free objects the robot touches (not the held one) and the deepest penetration."""
        d = self.world.data
        if d.ncon == 0:
            return
        geom = np.asarray(d.contact.geom)[: d.ncon]
        dist = np.asarray(d.contact.dist)[: d.ncon]
        is_robot = np.isin(geom, self.robot_geoms)
        hit = is_robot[:, 0] ^ is_robot[:, 1]
        for k in np.flatnonzero(hit):
            mine, other = (
                (int(geom[k, 0]), int(geom[k, 1])) if is_robot[k, 0] else (int(geom[k, 1]), int(geom[k, 0]))
            )
            obj = self.geom_owner.get(other)
            if obj is None or obj == self.held:
                continue
            if self.friction and mine in self.hand_geoms and (self.closed or obj == self.handled):
                continue  # the fingers grasping, holding or letting go
            self.touched.add(obj)
            self.max_penetration = max(self.max_penetration, float(-dist[k]))

    def close_gripper(self, now: float) -> None:
        """Weld: grasps the object most between the finger pads, if any (a weld to the tcp body); friction:
        commands the fingers closed and starts watching the grasp. Opens an event."""
        world, kin = self.world, self.kin
        if self.friction:
            assert self.tcp_now is not None
            world.command_gripper(True)
            self.watch = _GripWatch(now, self.tcp_now)
            self.open_event = (None, now)
            return
        import_mujoco().mj_kinematics(world.model, world.data)
        T_world_tcp = world.kinematic_poses()[kin.tcp_name]
        T_tcp_world = np.linalg.inv(T_world_tcp)
        poses = world.object_poses()
        best, best_score = None, 0
        for n in self.free:
            score = _overlap_score(T_tcp_world @ poses[n], self.hulls[n], self.finger_box)
            if score > best_score:
                best, best_score = n, score
        if best is not None:
            world.weld(kin.tcp_name, best)
            self.held = best
            if self.close_fingers:
                self._fingers_onto(T_tcp_world @ poses[best], self.hulls[best])
        self.open_event = (best, now)

    def _fingers_onto(
        self, T_tcp_object: np.ndarray, parts: list[tuple[np.ndarray, np.ndarray | None]]
    ) -> None:
        """Sets the fingers' travel so that they touch the object (its extent along x between the pads)."""
        box_lo, box_hi, _ = self.finger_box
        xs = np.linspace(box_lo[0], box_hi[0], 161)
        ys = np.linspace(box_lo[1], box_hi[1], _GRID)
        zs = np.linspace(box_lo[2], box_hi[2], _GRID)
        pts = np.stack(np.meshgrid(xs, ys, zs, indexing="ij"), axis=-1).reshape(-1, 3)
        T_obj_tcp = np.linalg.inv(T_tcp_object)
        inside = _inside(pts @ T_obj_tcp[:3, :3].T + T_obj_tcp[:3, 3], parts)
        if inside.any():
            self.finger_shift[1] = max(0.0, float(box_hi[0] - pts[inside, 0].max()))
            self.finger_shift[-1] = max(0.0, float(pts[inside, 0].min() - box_lo[0]))

    def open_gripper(self, now: float) -> None:
        """Releases the held object, opens the fingers and closes the open grasp event at ``now``."""
        if self.friction:
            self.world.command_gripper(False)
            if self.watch is not None:
                assert self.tcp_now is not None
                event = self.watch.event(self.world, self.tcp_now, now)
                self.events.append(event)
                self.handled = event.pinched
                self.watch = None
            self.held = None
            self.open_event = None
            return
        if self.held is not None:
            self.world.release(self.kin.tcp_name, self.held)
            self.held = None
        self.finger_shift[1] = self.finger_shift[-1] = 0.0
        if self.open_event is not None:
            self.events.append(_weld_event(self.open_event, now))
            self.open_event = None

    def follow(self, ta: np.ndarray, qa: np.ndarray, ga: np.ndarray) -> float:
        """Replays the trajectory from ``ta[0]`` to ``ta[-1]``, one physics step at a time.

        The robot starts at ``qa[0]``. Before each step the gripper follows the command of the last sample
        at or before the step's start (closed when >= 0.5) and the robot is posed at the step's end. A
        second trajectory continues the first: the clock (:attr:`clock`) and the gripper's state carry on.

        Args:
            ta: (M,) sample times, seconds; qa: (M, 7) joint angles, radians; ga: (M,) gripper commands.

        Returns:
            The simulated seconds since the first trajectory's start (the clock).
        """
        world, dt = self.world, self.dt
        self.pose_robot(qa[0], start=True)
        import_mujoco().mj_forward(world.model, world.data)
        t0, t_end = float(ta[0]), float(ta[-1])
        n_steps = math.floor((t_end - t0) / dt + 1e-9)
        seg = 0
        for k in range(n_steps + 1):
            s = t0 + k * dt
            while seg + 1 < len(ta) and ta[seg + 1] <= s + 1e-12:
                seg += 1
            want_closed = bool(ga[seg] >= 0.5)
            if want_closed and not self.closed:
                self.close_gripper(self.clock + s - t0)
            elif self.closed and not want_closed:
                self.open_gripper(self.clock + s - t0)
            self.closed = want_closed
            self.record(self.clock + s - t0)
            if k == n_steps:
                break
            self.pose_robot(_joint_angles_at(ta, qa, s + dt))
            world.step(1)
            self.after_step()
        self.clock += n_steps * dt
        self.q = np.asarray(qa[-1], dtype=np.float64).copy()
        return self.clock

    def settle(self, q_end: np.ndarray, settle_time: float, elapsed: float) -> tuple[bool, float]:
        """Runs the physics with the robot still at ``q_end`` for up to ``settle_time`` seconds.

        The objects are at rest after 0.1 s without a point faster than 2 mm/s (checked every 10 steps); the
        run stops then, unless frames are being written (they cover the whole ``settle_time``).

        Args:
            q_end: (7,) the trajectory's last joint angles, radians.
            settle_time: Most seconds, >= 0.
            elapsed: Simulated seconds so far (the trace's clock).

        Returns:
            Whether the objects came to rest, and the simulated seconds at the end.
        """
        world, dt = self.world, self.dt
        self.pose_robot(q_end)
        calm, need = 0, max(1, round(0.1 / (_SETTLE_CHUNK * dt)))
        settled = settle_time == 0 and world.max_object_speed() < _REST_SPEED
        steps_left = round(settle_time / dt)
        while steps_left > 0:
            n = min(_SETTLE_CHUNK, steps_left)
            for _ in range(n):
                self.hold_hand()
                world.step(1)
                self.after_step()
                elapsed += dt
                self.record(elapsed)
            steps_left -= n
            calm = calm + 1 if world.max_object_speed() < _REST_SPEED else 0
            if calm >= need:
                settled = True
                if self.writer is None:
                    break
        self.clock = elapsed
        return bool(settled), elapsed

    def finish(self, elapsed: float, settled: bool) -> ExecutionResult:
        """Closes a grasp event still open (held at the end) and sums the execution up."""
        if self.friction and self.watch is not None:
            assert self.tcp_now is not None
            self.events.append(self.watch.event(self.world, self.tcp_now, None))
            self.open_event = None
        if self.open_event is not None:
            self.events.append(_weld_event(self.open_event, None))
            self.open_event = None
        first = next((e for e in self.events if e.obj is not None), None)
        world = self.world
        poses = world.object_poses()
        return ExecutionResult(
            final_poses={n: poses[n] for n in world.names},
            grasped=None if first is None else first.obj,
            grasp_time=None if first is None else first.close_time,
            release_time=None if first is None else first.open_time,
            held_at_end=self.held,
            events=tuple(self.events),
            max_penetration=self.max_penetration,
            touched=tuple(n for n in self.free if n in self.touched),
            num_frames=self.frames,
            duration=elapsed,
            settled=settled,
            trace_t=np.asarray(self.trace_t),
            trace_positions={n: np.asarray(v).reshape(-1, 3) for n, v in self.trace_p.items()},
            robot_mask_value=world.kinematic_instance_id + 1,
            grasp_mode="friction" if self.friction else "weld",
        )


def execute_trajectory(
    world: World,
    robot: RobotModel,
    T_world_base: np.ndarray,
    t: Any,
    q: Any,
    gripper: Any,
    *,
    settle_time: float = 1.0,
    writer: RecordingWriter | None = None,
    frame_period: float = 0.1,
    prefix: str = "robot",
    close_fingers: bool = True,
) -> ExecutionResult:
    """Replays a joint trajectory with gripper commands in a world that holds the robot, then settles.

    The world must have been built with the robot's bodies (:func:`build_world`, or :class:`World` with
    ``kinematic_bodies=robot_bodies(robot, T_world_base, prefix=prefix)``). The robot is moved to ``q[0]``
    first; then for each 2 ms physics step, in trajectory time ``s`` from ``t[0]`` to ``t[-1]``, the robot
    follows ``q`` interpolated linearly between samples, and the gripper command is that of the last
    sample at or before ``s`` (closed when >= 0.5): a change to closed grasps the object between the
    fingers, a change to open releases it (see the module docstring). After ``t[-1]`` the robot holds
    still and the physics runs up to ``settle_time`` more seconds (the whole ``settle_time`` when writing
    frames), so that released objects come to rest. Objects still held stay held.

    Args:
        world: A world with the robot's kinematic bodies.
        robot: The arm.
        T_world_base: (4, 4) robot base pose in the world (the one the world was built with).
        t: (M,) sample times, seconds, non-decreasing.
        q: (M, 7) joint angles, radians, within the robot's limits (tolerance :data:`LIMIT_TOL`).
        gripper: (M,) commands, 0 open, 1 closed (values in [0, 1]).
        settle_time: Most seconds of physics after the trajectory, >= 0.
        writer: If given, a frame (colour, depth, instance mask ``instance + 1``) is rendered and added
            every ``frame_period`` seconds, starting at the trajectory's start.
        frame_period: Seconds between frames and between trace samples, > 0.
        prefix: Name prefix of the robot's bodies in the world.
        close_fingers: On a grasp, move the finger bodies in along the tcp's x axis until they touch the
            object (its extent along x between the pads, to 0.5 mm; visual only, the weld holds it); they
            open again on release.

    Returns:
        An :class:`ExecutionResult`.

    Raises:
        InputError: bad shapes, dtypes, NaN, decreasing times, gripper values outside [0, 1], joint angles
            outside the limits, bad options, or a world without the robot's bodies.
    """
    if not isinstance(world, World):
        raise InputError(f"world: expected a catmanip.sim.world.World, got {type(world).__name__}")
    T_base = check_transform(T_world_base, "T_world_base")
    ta, qa, ga = _check_inputs(robot, t, q, gripper)
    _check_seconds(settle_time, frame_period)
    kin = _Kinematics(robot, T_base, prefix, hand=world.gripper is not None)
    missing = [n for n in kin.names if n not in world.kinematic_names]
    if missing:
        raise InputError(
            f"world: it lacks the robot's kinematic bodies {missing[:3]}{' ...' if len(missing) > 3 else ''}; "
            "build it with "
            f"catmanip.sim.execute.build_world (or kinematic_bodies=robot_bodies(robot, T_world_base, prefix={prefix!r}))"
        )
    replay = _Replay(world, robot, kin, writer=writer, frame_period=frame_period, close_fingers=close_fingers)
    elapsed = replay.follow(ta, qa, ga)
    settled, elapsed = replay.settle(qa[-1], settle_time, elapsed)
    return replay.finish(elapsed, settled)


def execute(
    world: World, robot: RobotModel, T_world_base: np.ndarray, trajectory: Any, **kwargs: Any
) -> ExecutionResult:
    """:func:`execute_trajectory` for any object with attributes ``t`` (M,), ``q`` (M, 7), ``gripper`` (M,).

    A trajectory without ``gripper`` (or with None) keeps the gripper open throughout; one with
    ``joint_names`` must name the robot's joints in order.

    Args:
        world: A world with the robot's kinematic bodies.
        robot: The arm.
        T_world_base: (4, 4) robot base pose in the world.
        trajectory: E.g. a :class:`~catmanip.robot.trajectory.JointTrajectory`.
        **kwargs: Options of :func:`execute_trajectory`.
    """
    for attr in ("t", "q"):
        if not hasattr(trajectory, attr):
            raise InputError(
                f"trajectory: expected an object with attributes t, q and gripper, got {type(trajectory).__name__} "
                f"without {attr!r}"
            )
    joint_names = getattr(trajectory, "joint_names", None)
    if joint_names is not None and tuple(joint_names) != tuple(robot.joint_names):
        raise InputError(
            f"trajectory: its joint_names {list(joint_names)} are not the {robot.name}'s {list(robot.joint_names)}; "
            "execute it with the robot it was planned for"
        )
    g = getattr(trajectory, "gripper", None)
    t = np.asarray(trajectory.t)
    if g is None:
        g = np.zeros(t.shape[:1])
    return execute_trajectory(world, robot, T_world_base, t, trajectory.q, g, **kwargs)


class Execution:
    """A robot executing trajectories one after another in a world, with the world observed in between:
    the closed loop's execution (:mod:`catmanip.closed_loop`). Each :meth:`run` continues the last (the
    clock, the gripper's state and what it holds carry on); :meth:`settle` lets physics run with the robot
    still; :meth:`result` sums everything up as :func:`execute_trajectory` does.

    Args:
        world: A world with the robot's kinematic bodies (:func:`build_world`).
        robot: The arm; T_world_base: its base pose (the one the world was built with).
        writer, frame_period, prefix, close_fingers: As :func:`execute_trajectory`.

    Raises:
        InputError: as :func:`execute_trajectory`.
    """

    def __init__(
        self,
        world: World,
        robot: RobotModel,
        T_world_base: np.ndarray,
        *,
        writer: RecordingWriter | None = None,
        frame_period: float = 0.1,
        prefix: str = "robot",
        close_fingers: bool = True,
    ) -> None:
        if not isinstance(world, World):
            raise InputError(f"world: expected a catmanip.sim.world.World, got {type(world).__name__}")
        _check_seconds(0.0, frame_period)
        self.robot = robot
        self.T_world_base = check_transform(T_world_base, "T_world_base")
        kin = _Kinematics(robot, self.T_world_base, prefix, hand=world.gripper is not None)
        missing = [n for n in kin.names if n not in world.kinematic_names]
        if missing:
            raise InputError(
                f"world: it lacks the robot's kinematic bodies {missing[:3]}; build it with "
                "catmanip.sim.execute.build_world"
            )
        self._replay = _Replay(
            world, robot, kin, writer=writer, frame_period=frame_period, close_fingers=close_fingers
        )
        self._settled = False

    @property
    def held(self) -> str | None:
        """The object the gripper holds now, or None."""
        return self._replay.held

    @property
    def gripper_holds(self) -> bool:
        """Whether the closed fingers stopped on something (what a gripper's finger position reports: neither
        fully closed nor still fully open, within :data:`~catmanip.sim.gripper.CLOSED_OPENING`); False while
        open."""
        r = self._replay
        if r.friction:
            g = r.world.gripper
            assert g is not None
            opening = r.world.gripper_opening()
            # closed on nothing (fully closed), or stalled open (the fingers stuck on the object's top)
            return r.closed and G.CLOSED_OPENING < opening < g.opening - G.CLOSED_OPENING
        return r.closed and r.held is not None

    @property
    def gripper_opening(self) -> float | None:
        """The distance between the finger pads now, metres (None with welds: the fingers are fixed)."""
        r = self._replay
        return r.world.gripper_opening() if r.friction else None

    @property
    def last_grasp(self) -> GraspEvent | None:
        """The last close command's event so far (judged now if its lift is not over), or None."""
        r = self._replay
        if r.friction and r.watch is not None:
            assert r.tcp_now is not None
            return r.watch.event(r.world, r.tcp_now, None)
        if r.open_event is not None:
            return _weld_event(r.open_event, None)
        return r.events[-1] if r.events else None

    @property
    def clock(self) -> float:
        """Simulated seconds so far."""
        return self._replay.clock

    def run(self, trajectory: Any) -> None:
        """Executes a trajectory (attributes ``t``, ``q``, ``gripper``; see :func:`execute`) from where the
        robot is."""
        g = getattr(trajectory, "gripper", None)
        t = np.asarray(trajectory.t)
        ta, qa, ga = _check_inputs(self.robot, t, trajectory.q, np.zeros(t.shape[:1]) if g is None else g)
        self._replay.follow(ta, qa, ga)

    def settle(self, settle_time: float = 1.0) -> bool:
        """Runs physics with the robot still for up to ``settle_time`` seconds; whether the objects came to
        rest."""
        _check_seconds(settle_time, 1.0)
        if self._replay.q is None:
            raise InputError("Execution.settle: run a trajectory first")
        self._settled, _ = self._replay.settle(self._replay.q, settle_time, self._replay.clock)
        return self._settled

    def result(self) -> ExecutionResult:
        """What happened so far (an open grasp is closed in the summary, not in the world)."""
        r = self._replay
        events, open_event = list(r.events), r.open_event
        out = r.finish(r.clock, self._settled)
        r.events, r.open_event = events, open_event
        return out


def judge(
    task: str, result: ExecutionResult, tool_model: ObjectModel, target_model: ObjectModel
) -> tasks.Outcome:
    """The task's success criterion (:func:`catmanip.tasks.evaluate`) on the final physical poses.

    For stacking the tool was released and has settled on the target; for pouring and painting the bottle
    or brush is typically still held at the end. Either way the poses judged are those physics left.

    Args:
        task: A task name of :mod:`catmanip.tasks`.
        result: The execution's result.
        tool_model: The tool object (its name must be in ``result.final_poses``).
        target_model: The target object.

    Raises:
        InputError: unknown task or object names.
    """
    for m in (tool_model, target_model):
        if m.name not in result.final_poses:
            raise InputError(f"{m.name!r} is not in the executed world ({list(result.final_poses)})")
    return tasks.evaluate(
        task,
        tool_model.params,
        tool_model.keypoints,
        tool_model.height,
        result.final_poses[tool_model.name],
        target_model.params,
        target_model.height,
        result.final_poses[target_model.name],
    )
