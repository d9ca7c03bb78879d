# SPDX-License-Identifier: BSD-3-Clause
"""The robot among obstacles: primitive obstacles and a collision world checked with pinocchio and coal.

:class:`CollisionWorld` checks the robot's collision geometry (pinocchio placements) against obstacles with
coal (cached GJK guess off, contacts on: see :func:`~catmanip.robot.model.new_collision_data`) plus the
robot's self-collision.

Not thread-safe (uses the robot's mutable pinocchio data).
"""

from __future__ import annotations

import copy
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from catmanip.exceptions import InputError
from catmanip.robot.model import RobotModel, new_collision_data

with warnings.catch_warnings():
    warnings.simplefilter("ignore", DeprecationWarning)
    import pinocchio as pin
import coal

__all__ = ["CollisionWorld", "Obstacle"]

_KINDS = ("box", "cylinder", "sphere")


@dataclass(frozen=True)
class Obstacle:
    """A primitive obstacle in the robot base frame.

    Attributes:
        kind: ``"box"``, ``"cylinder"`` (axis along its local z) or ``"sphere"``.
        size: Box: half extents (3,); cylinder: (radius, length); sphere: (radius,). Metres.
        T_base_obstacle: 4x4 pose of the primitive's centre in the base frame.
        name: Label for messages.
    """

    kind: str
    size: tuple[float, ...]
    T_base_obstacle: np.ndarray = field(default_factory=lambda: np.eye(4), repr=False)
    name: str = "obstacle"

    def __post_init__(self) -> None:
        if self.kind not in _KINDS:
            raise InputError(f"Obstacle.kind: expected one of {_KINDS}, got {self.kind!r}")
        n = {"box": 3, "cylinder": 2, "sphere": 1}[self.kind]
        size = tuple(float(v) for v in np.atleast_1d(np.asarray(self.size, dtype=np.float64)))
        if len(size) != n or not all(np.isfinite(v) and v > 0 for v in size):
            raise InputError(
                f"Obstacle.size: a {self.kind} needs {n} positive sizes (metres), got {self.size!r}"
            )
        T = np.array(self.T_base_obstacle, dtype=np.float64)
        if T.shape != (4, 4) or not np.all(np.isfinite(T)):
            raise InputError(
                f"Obstacle.T_base_obstacle: expected a finite 4x4 transform, got shape {T.shape}"
            )
        T.setflags(write=False)
        object.__setattr__(self, "size", size)
        object.__setattr__(self, "T_base_obstacle", T)

    @staticmethod
    def box(half_extents: Sequence[float], T: np.ndarray | None = None, name: str = "box") -> Obstacle:
        """A box with the given half extents (metres) at pose ``T`` (default identity)."""
        return Obstacle("box", tuple(half_extents), np.eye(4) if T is None else T, name)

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
        return coal.Sphere(self.size[0])


class CollisionWorld:
    """The robot among fixed primitive obstacles.

    Args:
        robot: The arm.
        obstacles: Primitives in the base frame.
        margin: Extra clearance kept between the robot and the obstacles (coal's ``security_margin``), metres.
            Self-collision uses the robot's own model, without margin.
    """

    def __init__(self, robot: RobotModel, obstacles: Sequence[Obstacle] = (), margin: float = 0.0) -> None:
        if not np.isfinite(margin) or margin < 0:
            raise InputError(f"margin: expected a finite value >= 0 (metres), got {margin!r}")
        self.robot = robot
        self.obstacles = tuple(obstacles)
        self.margin = float(margin)
        # one geometry model: the robot's (with its self-collision pairs) plus the obstacles on the universe
        # joint, each paired with every robot geometry; pinocchio checks all pairs in C++
        gm = copy.deepcopy(robot.collision_model)
        n_robot = gm.ngeoms
        self._obstacle_ids = []
        for k, o in enumerate(self.obstacles):
            placement = pin.SE3(o.T_base_obstacle[:3, :3].copy(), o.T_base_obstacle[:3, 3].copy())
            gid = gm.addGeometryObject(
                pin.GeometryObject(f"obstacle_{k}_{o.name}", 0, placement, o.geometry())
            )
            self._obstacle_ids.append(gid)
            for i in range(n_robot):
                gm.addCollisionPair(pin.CollisionPair(i, gid))
        self.geometry_model = gm
        self.geometry_data = new_collision_data(gm)
        n_self = len(robot.collision_model.collisionPairs)
        for k, req in enumerate(self.geometry_data.collisionRequests):
            if k >= n_self:
                req.security_margin = self.margin
        self.n_checks = 0

    def padded(self, extra_margin: float) -> CollisionWorld:
        """The same world with ``extra_margin`` metres more clearance on robot-vs-environment pairs."""
        if not (np.isfinite(extra_margin) and extra_margin >= 0):
            raise InputError(f"extra_margin: expected metres >= 0, got {extra_margin!r}")
        return CollisionWorld(self.robot, self.obstacles, margin=self.margin + float(extra_margin))

    def in_collision(self, q: object) -> bool:
        """Whether the robot at ``q`` touches an obstacle (within ``margin``) or itself."""
        qa = self.robot.check_q(q)
        self.n_checks += 1
        robot = self.robot
        return bool(
            pin.computeCollisions(robot.model, robot.data, self.geometry_model, self.geometry_data, qa, True)
        )

    def colliding_pairs(self, q: object) -> list[tuple[str, str]]:
        """The geometry-name pairs in contact at ``q`` (obstacles are named ``obstacle_<k>_<name>``)."""
        qa = self.robot.check_q(q)
        gm, gd = self.geometry_model, self.geometry_data
        pin.computeCollisions(self.robot.model, self.robot.data, gm, gd, qa, False)
        objs = gm.geometryObjects
        return [
            (objs[p.first].name, objs[p.second].name)
            for p, r in zip(gm.collisionPairs, gd.collisionResults, strict=True)
            if r.isCollision()
        ]

    def check_path(self, qs: object) -> int | None:
        """Index of the first colliding configuration of ``qs`` (shape (N, 7)), or None if all are free."""
        arr = np.asarray(qs, dtype=np.float64)
        if arr.ndim != 2 or arr.shape[1] != self.robot.nq:
            raise InputError(f"qs: expected shape (N, {self.robot.nq}), got {arr.shape}")
        for i, q in enumerate(arr):
            if self.in_collision(q):
                return i
        return None
