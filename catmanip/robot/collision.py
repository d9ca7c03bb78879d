# SPDX-License-Identifier: BSD-3-Clause
"""The robot among obstacles: primitive obstacles and a collision world checked with pinocchio and coal.

:class:`CollisionWorld` checks the robot's collision geometry (pinocchio placements) against obstacles with
coal (cached GJK guess off, contacts on: see :func:`~catmanip.robot.model.new_collision_data`) plus the
robot's self-collision.

Not thread-safe (uses the robot's mutable pinocchio data).
"""

from __future__ import annotations

import copy
import fnmatch
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from catmanip._checks import check_transform
from catmanip.exceptions import InputError
from catmanip.robot.model import RobotModel, new_collision_data

with warnings.catch_warnings():
    warnings.simplefilter("ignore", DeprecationWarning)
    import pinocchio as pin
import coal

__all__ = ["Attachment", "CollisionWorld", "Obstacle"]

_KINDS = ("box", "cylinder", "sphere", "convex")


def _check_pose(T: object, what: str) -> np.ndarray:
    """A read-only float64 copy of a finite (4, 4) transform (shapes may be placed by any rigid pose)."""
    try:
        out = np.array(T, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"{what}: expected a finite 4x4 transform, got {type(T).__name__}") from None
    if out.shape != (4, 4) or not np.all(np.isfinite(out)):
        raise InputError(f"{what}: expected a finite 4x4 transform, got shape {out.shape}")
    out.setflags(write=False)
    return out


@dataclass(frozen=True)
class Obstacle:
    """An obstacle shape at a pose in the world frame.

    A :class:`CollisionWorld` places the robot in the world by its ``T_world_base`` (identity by default:
    the world is the robot's base frame). An obstacle carried by the robot is placed in a robot frame by
    its :class:`Attachment` instead.

    Attributes:
        kind: ``"box"``, ``"cylinder"`` (axis along its local z), ``"sphere"`` or ``"convex"`` (the convex
            hull of ``vertices``).
        size: Box: half extents (3,); cylinder: (radius, length); sphere: (radius,); convex: (). Metres.
        T_world_obstacle: (4, 4) float64 read-only pose of the shape's frame in the world frame.
        name: Label for messages and for :class:`CollisionWorld`'s ``allowed`` patterns.
        vertices: Convex only: (N, 3) float64 points in the shape's frame, N >= 4, not all in one plane.
    """

    kind: str
    size: tuple[float, ...]
    T_world_obstacle: np.ndarray = field(default_factory=lambda: np.eye(4), repr=False)
    name: str = "obstacle"
    vertices: np.ndarray | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        if self.kind not in _KINDS:
            raise InputError(f"Obstacle.kind: expected one of {_KINDS}, got {self.kind!r}")
        n = {"box": 3, "cylinder": 2, "sphere": 1, "convex": 0}[self.kind]
        size = tuple(float(v) for v in np.atleast_1d(np.asarray(self.size, dtype=np.float64)))
        if len(size) != n or not all(np.isfinite(v) and v > 0 for v in size):
            raise InputError(
                f"Obstacle.size: a {self.kind} needs {n} positive sizes (metres), got {self.size!r}"
            )
        object.__setattr__(self, "size", size)
        object.__setattr__(
            self, "T_world_obstacle", _check_pose(self.T_world_obstacle, "Obstacle.T_world_obstacle")
        )
        if self.kind == "convex":
            V = np.array(self.vertices if self.vertices is not None else np.zeros((0, 3)), dtype=np.float64)
            if V.ndim != 2 or V.shape[1] != 3 or len(V) < 4 or not np.all(np.isfinite(V)):
                raise InputError(
                    f"Obstacle {self.name!r}: a convex obstacle needs finite vertices of shape (N>=4, 3), got "
                    f"{V.shape}; use a box for fewer points"
                )
            sv = np.linalg.svd(V - V.mean(axis=0), compute_uv=False)
            if sv[2] < 1e-6 * max(sv[0], 1e-12):
                raise InputError(
                    f"Obstacle {self.name!r}: the {len(V)} vertices lie in one plane (or line); a convex hull "
                    "needs volume: add points off the plane or use a thin box"
                )
            V.setflags(write=False)
            object.__setattr__(self, "vertices", V)
        elif self.vertices is not None:
            raise InputError(
                f"Obstacle {self.name!r}: vertices are for kind 'convex' only, got a {self.kind}"
            )

    @staticmethod
    def box(half_extents: Sequence[float], T: np.ndarray | None = None, name: str = "box") -> Obstacle:
        """A box with the given half extents (metres) at the world pose ``T`` (default identity)."""
        return Obstacle("box", tuple(half_extents), np.eye(4) if T is None else T, name)

    @staticmethod
    def hull(points: object, T: np.ndarray | None = None, name: str = "hull") -> Obstacle:
        """The convex hull of (N, 3) ``points`` (metres, in the frame that the world pose ``T`` places; default
        the world frame).

        Only the hull's vertices are kept (a few dozen for an observed object of thousands of points)."""
        first = Obstacle(
            "convex", (), np.eye(4) if T is None else T, name, np.asarray(points, dtype=np.float64)
        )
        hull = first.geometry()
        V = np.array([hull.point(i) for i in range(hull.num_points)], dtype=np.float64)
        out = Obstacle("convex", (), first.T_world_obstacle, name, V)
        object.__setattr__(out, "_hull", hull)
        return out

    @staticmethod
    def at(position: Sequence[float]) -> np.ndarray:
        """A 4x4 pose with identity rotation at ``position`` (metres)."""
        T = np.eye(4)
        T[:3, 3] = position
        return T

    def geometry(self) -> coal.CollisionGeometry:
        """The coal shape."""
        if self.kind == "box":
            return coal.Box(*(2.0 * v for v in self.size))
        if self.kind == "cylinder":
            return coal.Cylinder(self.size[0], self.size[1])
        if self.kind == "sphere":
            return coal.Sphere(self.size[0])
        cached = self.__dict__.get("_hull")
        if cached is None:
            if self.vertices is None:  # __post_init__ gives every convex obstacle its vertices
                raise InputError(f"Obstacle {self.name!r}: a convex obstacle without vertices")
            cached = _convex_hull(self.vertices)
            object.__setattr__(self, "_hull", cached)  # shapes are immutable: built once, shared
        return cached

    def moved(self, T: np.ndarray, name: str | None = None) -> Obstacle:
        """The same shape at the world pose ``T`` (and optionally another name)."""
        out = Obstacle(self.kind, self.size, T, self.name if name is None else name, self.vertices)
        if "_hull" in self.__dict__:
            object.__setattr__(out, "_hull", self.__dict__["_hull"])
        return out


def _convex_hull(vertices: np.ndarray) -> coal.ConvexBase:
    pts = coal.StdVec_Vec3s()
    for p in vertices:
        pts.append(np.ascontiguousarray(p))
    return coal.Convex.convexHull(pts, False, None)


@dataclass(frozen=True)
class Attachment:
    """An object carried by the robot: it moves with ``frame`` and collides with the obstacles and with the
    robot's links except those it may touch.

    Attributes:
        obstacle: Its shape (and name); its world pose ``T_world_obstacle`` is not used while it is carried.
        T_frame_obstacle: (4, 4) float64 read-only pose of the shape's frame in ``frame``.
        frame: A robot frame (default the tool centre point ``"tcp"``).
        touch: fnmatch patterns of robot geometry names allowed to touch it; empty: the geometries on the
            same joint as ``frame`` (the hand, its fingers and the last link).
    """

    obstacle: Obstacle
    T_frame_obstacle: np.ndarray = field(repr=False)
    frame: str = "tcp"
    touch: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "T_frame_obstacle", _check_pose(self.T_frame_obstacle, "Attachment.T_frame_obstacle")
        )

    def released(self, T_world_frame: np.ndarray) -> Obstacle:
        """The obstacle left where it is when ``frame`` is at the world pose ``T_world_frame``."""
        return self.obstacle.moved(T_world_frame @ self.T_frame_obstacle)


def _matches(name: str, patterns: Sequence[str]) -> bool:
    return any(fnmatch.fnmatchcase(name, p) for p in patterns)


class CollisionWorld:
    """The robot among fixed obstacles, optionally carrying objects.

    Args:
        robot: The arm.
        obstacles: Shapes in the world frame (:attr:`Obstacle.T_world_obstacle`).
        margin: Extra clearance kept between the robot (and what it carries) and the obstacles (coal's
            ``security_margin``), metres. Self-collision uses the robot's own model, without margin.
        attached: Objects carried by the robot (see :class:`Attachment`).
        allowed: Pairs of fnmatch patterns ``(a, b)``: a pair of geometries whose names match ``a`` and ``b``
            (either order) is not checked. Names: robot geometries as in the robot's collision model,
            obstacles and attachments by their ``name``. E.g. ``("gripper_*", "box_0")`` lets the hand touch
            the box it is about to grasp, ``("box_0", "table")`` lets a grasped box leave the table.
        T_world_base: (4, 4) pose of the robot's base in the world frame; None: identity (the world is the
            base frame). The robot's configurations and frames are in its base frame as always.

    Raises:
        InputError: A bad margin or base pose, an unknown attachment frame, or a malformed ``allowed`` entry.
    """

    def __init__(
        self,
        robot: RobotModel,
        obstacles: Sequence[Obstacle] = (),
        margin: float = 0.0,
        *,
        attached: Sequence[Attachment] = (),
        allowed: Sequence[tuple[str, str]] = (),
        T_world_base: np.ndarray | None = None,
    ) -> None:
        if not np.isfinite(margin) or margin < 0:
            raise InputError(f"margin: expected a finite value >= 0 (metres), got {margin!r}")
        for k, o in enumerate(obstacles):
            if not isinstance(o, Obstacle):
                raise InputError(f"obstacles[{k}]: expected an Obstacle, got {type(o).__name__}")
        for k, a in enumerate(attached):
            if not isinstance(a, Attachment):
                raise InputError(f"attached[{k}]: expected an Attachment, got {type(a).__name__}")
            if not robot.model.existFrame(a.frame):
                raise InputError(f"attached[{k}]: {robot.name} has no frame {a.frame!r}")
        pairs = tuple(tuple(p) for p in allowed)
        if not all(len(p) == 2 and all(isinstance(x, str) for x in p) for p in pairs):
            raise InputError(f"allowed: expected (pattern, pattern) string pairs, got {pairs!r}")
        self.robot = robot
        self.T_world_base = (
            None
            if T_world_base is None
            else check_transform(T_world_base, "T_world_base", tol=1e-5, readonly=True)
        )
        T_base_world = None if self.T_world_base is None else np.linalg.inv(self.T_world_base)
        self.obstacles = tuple(obstacles)
        self.attached = tuple(attached)
        self.allowed: tuple[tuple[str, str], ...] = tuple((str(a), str(b)) for a, b in pairs)
        self.margin = float(margin)
        # one geometry model: the robot's (with its self-collision pairs), the obstacles on the universe joint
        # and the attachments on their frames' joints; pinocchio checks all pairs in C++
        gm = copy.deepcopy(robot.collision_model)
        # names and joints copied out: references into the geometry vector dangle once it grows
        robot_names = [g.name for g in gm.geometryObjects]
        robot_joints = [int(g.parentJoint) for g in gm.geometryObjects]
        n_robot = len(robot_names)

        def skip(a: str, b: str) -> bool:
            return any(
                (fnmatch.fnmatchcase(a, p) and fnmatch.fnmatchcase(b, r))
                or (fnmatch.fnmatchcase(b, p) and fnmatch.fnmatchcase(a, r))
                for p, r in allowed
            )

        env_pairs: list[tuple[int, int]] = []
        self._obstacle_ids = []
        for k, o in enumerate(self.obstacles):
            T = o.T_world_obstacle if T_base_world is None else T_base_world @ o.T_world_obstacle
            placement = pin.SE3(T[:3, :3].copy(), T[:3, 3].copy())
            gid = gm.addGeometryObject(
                pin.GeometryObject(f"obstacle_{k}_{o.name}", 0, placement, o.geometry())
            )
            self._obstacle_ids.append(gid)
            # geometries of the fixed base (joint 0) never move: their pairs with obstacles are left out
            env_pairs += [
                (i, gid) for i in range(n_robot) if robot_joints[i] != 0 and not skip(robot_names[i], o.name)
            ]
        for k, a in enumerate(self.attached):
            fid = robot.model.getFrameId(a.frame)
            frame = robot.model.frames[fid]
            T = a.T_frame_obstacle
            placement = frame.placement * pin.SE3(T[:3, :3].copy(), T[:3, 3].copy())
            gid = gm.addGeometryObject(
                pin.GeometryObject(
                    f"attached_{k}_{a.obstacle.name}",
                    frame.parentJoint,
                    fid,
                    placement,
                    a.obstacle.geometry(),
                )
            )
            for i, (gname, joint) in enumerate(zip(robot_names, robot_joints, strict=True)):
                touching = _matches(gname, a.touch) if a.touch else joint == frame.parentJoint
                if not touching and not skip(gname, a.obstacle.name):
                    env_pairs.append((i, gid))
            for j, o in enumerate(self.obstacles):
                if not skip(a.obstacle.name, o.name):
                    env_pairs.append((gid, self._obstacle_ids[j]))
        # self pairs first (no margin), then the environment pairs (margin); allowed filters self pairs too
        keep_self = [
            (int(p.first), int(p.second))
            for p in gm.collisionPairs
            if not skip(robot_names[p.first], robot_names[p.second])
        ]
        gm.removeAllCollisionPairs()
        for i, j in keep_self + env_pairs:
            gm.addCollisionPair(pin.CollisionPair(i, j))
        self.geometry_model = gm
        # the name each geometry answers to: the robot's own, then the obstacles' and attachments' names
        self._names = (
            robot_names + [o.name for o in self.obstacles] + [a.obstacle.name for a in self.attached]
        )
        self.geometry_data = new_collision_data(gm)
        n_self = len(keep_self)
        for k, req in enumerate(self.geometry_data.collisionRequests):
            if k >= n_self:
                req.security_margin = self.margin
        # broad phase (a dynamic AABB tree over the placed geometries) before the narrow phase: the same answers
        # as checking every pair (tested), several times faster among many obstacles
        self._broadphase = pin.BroadPhaseManager_DynamicAABBTreeCollisionManager(
            robot.model, self.geometry_model, self.geometry_data
        )
        self.n_checks = 0

    def _with(self, **changes: Any) -> CollisionWorld:
        kw: dict[str, Any] = {
            "obstacles": self.obstacles,
            "margin": self.margin,
            "attached": self.attached,
            "allowed": self.allowed,
            "T_world_base": self.T_world_base,
        }
        kw.update(changes)
        return CollisionWorld(self.robot, **kw)

    def padded(self, extra_margin: float) -> CollisionWorld:
        """The same world with ``extra_margin`` metres more clearance on robot-vs-environment pairs."""
        if not (np.isfinite(extra_margin) and extra_margin >= 0):
            raise InputError(f"extra_margin: expected metres >= 0, got {extra_margin!r}")
        return self._with(margin=self.margin + float(extra_margin))

    def without(self, *names: str) -> CollisionWorld:
        """The same world without the obstacles named ``names`` (all must exist)."""
        have = {o.name for o in self.obstacles}
        missing = [n for n in names if n not in have]
        if missing:
            raise InputError(f"without: no obstacles named {missing}; the world has {sorted(have)}")
        return self._with(obstacles=tuple(o for o in self.obstacles if o.name not in names))

    def with_obstacles(self, *obstacles: Obstacle) -> CollisionWorld:
        """The same world with more obstacles."""
        return self._with(obstacles=self.obstacles + tuple(obstacles))

    def attach(self, attachment: Attachment) -> CollisionWorld:
        """The same world with the robot carrying ``attachment`` too."""
        return self._with(attached=self.attached + (attachment,))

    def detach(self) -> CollisionWorld:
        """The same world with nothing carried."""
        return self._with(attached=())

    def allow(self, *pairs: tuple[str, str]) -> CollisionWorld:
        """The same world with more unchecked pairs (see the ``allowed`` argument)."""
        return self._with(allowed=self.allowed + tuple(pairs))

    def in_collision(self, q: object) -> bool:
        """Whether the robot at ``q`` (or what it carries) touches an obstacle (within ``margin``) or itself."""
        qa = self.robot.check_q(q)
        self.n_checks += 1
        robot = self.robot
        return bool(pin.computeCollisions(robot.model, robot.data, self._broadphase, qa, True))

    def in_collision_exhaustive(self, q: object) -> bool:
        """:meth:`in_collision` checking every pair with the narrow phase (the reference; slower)."""
        qa = self.robot.check_q(q)
        robot = self.robot
        return bool(
            pin.computeCollisions(robot.model, robot.data, self.geometry_model, self.geometry_data, qa, True)
        )

    def _colliding_ids(self, q: object) -> list[tuple[int, int]]:
        qa = self.robot.check_q(q)
        gm, gd = self.geometry_model, self.geometry_data
        pin.computeCollisions(self.robot.model, self.robot.data, gm, gd, qa, False)
        return [
            (int(p.first), int(p.second))
            for p, r in zip(gm.collisionPairs, gd.collisionResults, strict=True)
            if r.isCollision()
        ]

    def colliding_pairs(self, q: object) -> list[tuple[str, str]]:
        """The geometry-name pairs in contact at ``q`` (obstacles are named ``obstacle_<k>_<name>``,
        attachments ``attached_<k>_<name>``)."""
        objs = self.geometry_model.geometryObjects
        return [(objs[i].name, objs[j].name) for i, j in self._colliding_ids(q)]

    def colliding_names(self, q: object) -> list[tuple[str, str]]:
        """The pairs in contact at ``q`` by the names given (robot geometry, ``Obstacle.name`` of obstacles
        and attachments), in the order robot, obstacles, attachments of each pair's geometry ids."""
        return [(self._names[i], self._names[j]) for i, j in self._colliding_ids(q)]

    def check_path(self, qs: object) -> int | None:
        """Index of the first colliding configuration of ``qs`` (shape (N, 7)), or None if all are free."""
        arr = np.asarray(qs, dtype=np.float64)
        if arr.ndim != 2 or arr.shape[1] != self.robot.nq:
            raise InputError(f"qs: expected shape (N, {self.robot.nq}), got {arr.shape}")
        for i, q in enumerate(arr):
            if self.in_collision(q):
                return i
        return None
