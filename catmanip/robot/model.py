# SPDX-License-Identifier: BSD-3-Clause
"""Robot models for the low-level chain: kinematics, limits and self-collision (pinocchio + coal).

Two arms load here: the Kuka LBR iiwa 14 R820 of ``robots/iiwa14/iiwa14.urdf`` (written from public
kinematic facts, with a fixed parallel-jaw gripper; see ``robots/README.md``) and the Franka Panda of
example-robot-data with its hand (fingers locked open). Both expose the same ``tcp`` frame convention, that
of :func:`catmanip.sim.families.make_gripper` and the hand frame of :mod:`catmanip.tasks`: origin at the point
between the finger pads, +z the approach direction (away from the arm along the flange axis), +x the closing
direction.

Conventions: ``q`` is the arm's joint vector, shape ``(7,)``, float64, radians. Poses are ``T_base_frame``,
4x4 float64 homogeneous transforms in metres, from the frame to the robot's base frame (the URDF root).

Collision: pinocchio's :class:`pinocchio.GeometryData` turns coal's cached GJK guess on (with contacts off),
which silently misses real collisions. Every :class:`pinocchio.GeometryData` made here comes from
:func:`new_collision_data`, which turns it off and turns contacts on (the cached guess off alone still
misses rare deep overlaps) on every request; make yours with it too.

A :class:`RobotModel` holds one mutable :class:`pinocchio.Data` and, once IK has been solved with it, its own
placo IK solver (:attr:`RobotModel.ik_solver`): it is not thread-safe.
"""

from __future__ import annotations

import functools
import json
import os
import sys
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from catmanip.exceptions import DataFileError, InputError

with warnings.catch_warnings():  # pinocchio imports hppfcl, which warns "update your imports to coal"
    warnings.simplefilter("ignore", DeprecationWarning)
    import pinocchio as pin
import coal

if TYPE_CHECKING:
    from catmanip.robot.ik import IKSolver

__all__ = [
    "PANDA_FINGER_OPENING",
    "ROBOTS_DIR",
    "RobotModel",
    "find_robot_data_share",
    "find_robots_dir",
    "load_iiwa14",
    "load_panda",
    "new_collision_data",
]


def find_robots_dir() -> Path:
    """The folder of robot descriptions: ``$CATMANIP_ROBOTS_DIR`` if set, else the copy installed with the
    package (``catmanip/robots`` in a wheel), else the repository's ``robots/`` (editable installs)."""
    env = os.environ.get("CATMANIP_ROBOTS_DIR")
    if env:
        return Path(env).expanduser().resolve()
    here = Path(__file__).resolve()
    installed = here.parents[1] / "robots"
    if (installed / "iiwa14").is_dir():
        return installed
    return here.parents[2] / "robots"


#: The robot descriptions folder at import time (see :func:`find_robots_dir`, which the loaders call).
ROBOTS_DIR: Path = find_robots_dir()

#: Each Panda finger is locked this far open, metres (its upper limit: 8 cm between the fingers).
PANDA_FINGER_OPENING = 0.04

#: iiwa14 joint names, base to flange.
_IIWA_JOINTS = tuple(f"iiwa_joint_{i}" for i in range(1, 8))
_PANDA_JOINTS = tuple(f"panda_joint{i}" for i in range(1, 8))
#: Panda acceleration limits, rad/s^2 (Franka's published joint-space limits: 15, 7.5, 10, 12.5, 15, 20, 20).
_PANDA_A_MAX = (15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0)


def new_collision_data(geom_model: pin.GeometryModel) -> pin.GeometryData:
    """A :class:`pinocchio.GeometryData` whose collision requests neither use coal's cached GJK guess nor
    skip contact computation.

    pinocchio's default (cached guess on, contacts off) reports overlapping shapes as free depending on the
    previous query. Turning the cached guess off is not enough: in a smooth random walk of two cylinders
    (coal 3.0.2) it still reported 3 of 20,605 real collisions free, some centimetres deep; with contacts on
    (GJK then EPA) none were missed, at about twice the cost (3 us instead of 1.5 us per pair). So both the
    deprecated flag ``enable_cached_gjk_guess`` and ``gjk_initial_guess`` are reset (coal overrides the
    latter when the former is set) and ``enable_contact`` is turned on.

    Args:
        geom_model: Collision model; its collision pairs must be final (a GeometryData is sized on them).
    """
    gdata = pin.GeometryData(geom_model)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        for req in gdata.collisionRequests:
            req.enable_cached_gjk_guess = False
            req.gjk_initial_guess = coal.GJKInitialGuess.DefaultGuess
            req.enable_contact = True
    return gdata


def _readonly(a: Sequence[float] | np.ndarray) -> np.ndarray:
    out = np.array(a, dtype=np.float64)
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False)
class RobotModel:
    """A fixed-base 7-joint arm with a gripper: kinematics, limits, self-collision.

    Attributes:
        name: ``"iiwa14"`` or ``"panda"``.
        urdf_path: The URDF it was built from.
        model: pinocchio model of the arm, ``nq == 7`` (grippers fixed or locked).
        data: pinocchio data of ``model`` (mutable scratch, used by the methods).
        collision_model: Collision geometry (coal primitives or meshes) with the self-collision pairs.
        collision_data: Its data, made by :func:`new_collision_data`.
        joint_names: The 7 arm joints, base to flange; ``q[i]`` is ``joint_names[i]``.
        q_min, q_max: Joint position limits, shape (7,), radians.
        v_max: Joint speed limits, shape (7,), rad/s.
        a_max: Joint acceleration limits, shape (7,), rad/s^2 (iiwa14: our choice, robots/iiwa14/limits.json).
        tcp_frame: Name of the tool centre point frame (``"tcp"``, convention in the module docstring).
        flange_frame: Name of the flange frame (the gripper mounts there).
        q_home: A collision-free home configuration, shape (7,), radians.
        package_dirs: Directories ``package://`` URIs were resolved against.
    """

    name: str
    urdf_path: Path
    model: pin.Model = field(repr=False)
    data: pin.Data = field(repr=False)
    collision_model: pin.GeometryModel = field(repr=False)
    collision_data: pin.GeometryData = field(repr=False)
    joint_names: tuple[str, ...]
    q_min: np.ndarray = field(repr=False)
    q_max: np.ndarray = field(repr=False)
    v_max: np.ndarray = field(repr=False)
    a_max: np.ndarray = field(repr=False)
    tcp_frame: str = "tcp"
    flange_frame: str = "flange"
    q_home: np.ndarray = field(default_factory=lambda: _readonly(np.zeros(7)), repr=False)
    package_dirs: tuple[str, ...] = ()

    @functools.cached_property
    def ik_solver(self) -> IKSolver:
        """This model's placo IK solver (:class:`~catmanip.robot.ik.IKSolver`), built on first use and kept by
        the model: every model has its own, and :func:`~catmanip.robot.ik.solve_ik` uses it."""
        from catmanip.robot.ik import IKSolver  # placo is imported only when IK is solved

        return IKSolver(self)

    @property
    def nq(self) -> int:
        """Number of arm joints (7)."""
        return int(self.model.nq)

    @property
    def frame_names(self) -> tuple[str, ...]:
        """Every frame of the model (links, joints, ``tcp``, ...)."""
        return tuple(f.name for f in self.model.frames)

    @property
    def collision_pairs(self) -> tuple[tuple[str, str], ...]:
        """The geometry-name pairs :meth:`self_collision` tests."""
        objs = self.collision_model.geometryObjects
        return tuple((objs[p.first].name, objs[p.second].name) for p in self.collision_model.collisionPairs)

    def check_q(self, q: object, name: str = "q") -> np.ndarray:
        """``q`` as a float64 array of shape (nq,), or :class:`InputError` (wrong shape, non-finite)."""
        try:
            arr = np.asarray(q, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise InputError(f"{name}: expected {self.nq} joint angles (radians), got {q!r}") from exc
        if arr.shape != (self.nq,):
            raise InputError(f"{name}: expected shape ({self.nq},) for {self.name}, got shape {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise InputError(f"{name}: expected finite joint angles, got {arr.tolist()}")
        return arr

    def _frame_id(self, frame: object) -> int:
        if not isinstance(frame, str) or not self.model.existFrame(frame):
            raise InputError(
                f"frame: expected one of the {self.name} frames (e.g. {self.tcp_frame!r}, "
                f"{self.flange_frame!r}; see frame_names), got {frame!r}"
            )
        return int(self.model.getFrameId(frame))

    def frame_pose(self, q: object, frame: str) -> np.ndarray:
        """``T_base_frame`` at ``q``: 4x4 float64, metres.

        Args:
            q: Joint angles, shape (7,), radians.
            frame: A frame name (see :attr:`frame_names`).

        Raises:
            InputError: Bad ``q`` or unknown frame.
        """
        qa = self.check_q(q)
        fid = self._frame_id(frame)
        pin.forwardKinematics(self.model, self.data, qa)
        return np.array(pin.updateFramePlacement(self.model, self.data, fid).homogeneous)

    def fk(self, q: object) -> np.ndarray:
        """``T_base_tcp`` at ``q``: 4x4 float64, metres (the tcp frame of the module docstring)."""
        return self.frame_pose(q, self.tcp_frame)

    def in_limits(self, q: object, tol: float = 0.0) -> bool:
        """Whether ``q_min - tol <= q <= q_max + tol`` for every joint (``tol`` in radians)."""
        qa = self.check_q(q)
        return bool(np.all(qa >= self.q_min - tol) and np.all(qa <= self.q_max + tol))

    def self_collision(self, q: object) -> bool:
        """Whether the arm (with its gripper) touches itself at ``q`` (adjacent links are not tested)."""
        qa = self.check_q(q)
        return bool(
            pin.computeCollisions(self.model, self.data, self.collision_model, self.collision_data, qa, True)
        )

    def colliding_pairs(self, q: object) -> list[tuple[str, str]]:
        """The geometry-name pairs in contact at ``q`` (for diagnostics; slower than :meth:`self_collision`)."""
        qa = self.check_q(q)
        pin.computeCollisions(self.model, self.data, self.collision_model, self.collision_data, qa, False)
        names = self.collision_pairs
        return [names[k] for k, r in enumerate(self.collision_data.collisionResults) if r.isCollision()]


# --------------------------------------------------------------------------------------------------
# iiwa14
# --------------------------------------------------------------------------------------------------


def load_iiwa14(robots_dir: str | os.PathLike[str] | None = None) -> RobotModel:
    """The Kuka LBR iiwa 14 R820 with its fixed parallel-jaw gripper (``robots/iiwa14/``).

    Self-collision pairs: every pair of geometries whose parent joints are more than one apart (links
    that share or neighbour a joint are never tested). Acceleration limits come from
    ``robots/iiwa14/limits.json`` (our choice: KUKA does not publish them).

    Args:
        robots_dir: Folder holding ``iiwa14/``; default :func:`find_robots_dir`.

    Raises:
        DataFileError: The URDF or limits file is missing.
    """
    root = Path(robots_dir) if robots_dir is not None else find_robots_dir()
    urdf = root / "iiwa14" / "iiwa14.urdf"
    limits_path = root / "iiwa14" / "limits.json"
    for p in (urdf, limits_path):
        if not p.is_file():
            raise DataFileError(f"iiwa14: expected {p} (set CATMANIP_ROBOTS_DIR to the robots/ folder)")
    model = pin.buildModelFromUrdf(str(urdf))
    geom = pin.buildGeomFromUrdf(model, str(urdf), pin.COLLISION)
    names = tuple(model.names[i] for i in range(1, model.njoints))
    if names != _IIWA_JOINTS:
        raise DataFileError(f"iiwa14: expected joints {list(_IIWA_JOINTS)} in {urdf}, got {list(names)}")
    objs = geom.geometryObjects
    for i in range(len(objs)):
        for j in range(i + 1, len(objs)):
            if abs(int(objs[i].parentJoint) - int(objs[j].parentJoint)) > 1:
                geom.addCollisionPair(pin.CollisionPair(i, j))
    limits = json.loads(limits_path.read_text())
    a_max = limits["acceleration_limit_rad_s2"]
    if len(a_max) != 7:
        raise DataFileError(f"iiwa14: expected 7 acceleration limits in {limits_path}, got {a_max!r}")
    return RobotModel(
        name="iiwa14",
        urdf_path=urdf,
        model=model,
        data=model.createData(),
        collision_model=geom,
        collision_data=new_collision_data(geom),
        joint_names=names,
        q_min=_readonly(model.lowerPositionLimit),
        q_max=_readonly(model.upperPositionLimit),
        v_max=_readonly(model.velocityLimit),
        a_max=_readonly(a_max),
        tcp_frame="tcp",
        flange_frame="flange",
        q_home=_readonly(np.zeros(7)),
    )


# --------------------------------------------------------------------------------------------------
# Panda (example-robot-data)
# --------------------------------------------------------------------------------------------------


def find_robot_data_share() -> Path:
    """The ``cmeel.prefix/share`` folder holding ``example-robot-data`` (the root of its package:// URIs).

    Raises:
        DataFileError: example-robot-data is not installed.
    """
    candidates = [Path(pin.__file__).resolve().parents[4] / "share"]
    candidates += [Path(p) / "cmeel.prefix" / "share" for p in sys.path if p]
    for c in candidates:
        if (c / "example-robot-data" / "robots" / "panda_description").is_dir():
            return c
    raise DataFileError(
        "panda: expected example-robot-data under <site-packages>/cmeel.prefix/share, found none "
        "(pip install example-robot-data)"
    )


def load_panda(share_dir: str | os.PathLike[str] | None = None) -> RobotModel:
    """The Franka Panda of example-robot-data with its hand, fingers locked open (8 cm between them).

    The model is reduced to the 7 arm joints. ``tcp`` is added between the fingers, 0.1034 m past the hand
    base (at example-robot-data's ``panda_hand_tcp``), turned +90 deg about z so that +x is the fingers'
    closing axis (the hand's y) and +z the approach. Self-collision pairs: all pairs less those the SRDF
    disables. Limits: the URDF's positions and speeds, Franka's published accelerations.

    Args:
        share_dir: The folder holding ``example-robot-data/``; default :func:`find_robot_data_share`.

    Raises:
        DataFileError: example-robot-data or its panda files are missing.
    """
    share = Path(share_dir) if share_dir is not None else find_robot_data_share()
    desc = share / "example-robot-data" / "robots" / "panda_description"
    urdf, srdf = desc / "urdf" / "panda.urdf", desc / "srdf" / "panda.srdf"
    for p in (urdf, srdf):
        if not p.is_file():
            raise DataFileError(f"panda: expected {p}")
    full = pin.buildModelFromUrdf(str(urdf))
    geom_full = pin.buildGeomFromUrdf(full, str(urdf), pin.COLLISION, package_dirs=[str(share)])
    q_ref = pin.neutral(full)
    lock = []
    for jn in ("panda_finger_joint1", "panda_finger_joint2"):
        jid = full.getJointId(jn)
        q_ref[full.joints[jid].idx_q] = PANDA_FINGER_OPENING
        lock.append(jid)
    model, (geom,) = pin.buildReducedModel(full, [geom_full], lock, q_ref)
    names = tuple(model.names[i] for i in range(1, model.njoints))
    if names != _PANDA_JOINTS:
        raise DataFileError(f"panda: expected joints {list(_PANDA_JOINTS)} in {urdf}, got {list(names)}")
    hand_tcp = model.frames[model.getFrameId("panda_hand_tcp")]
    R = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # Rz(+90): tcp x = hand y
    placement = hand_tcp.placement * pin.SE3(R, np.zeros(3))
    model.addFrame(
        pin.Frame(
            "tcp",
            hand_tcp.parentJoint,
            model.getFrameId("panda_hand_tcp"),
            placement,
            pin.FrameType.OP_FRAME,
        )
    )
    geom.addAllCollisionPairs()
    pin.removeCollisionPairs(model, geom, str(srdf))
    q_home = np.zeros(7)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        pin.loadReferenceConfigurations(model, str(srdf), False)
    if "default" in model.referenceConfigurations:
        q_home = np.array(model.referenceConfigurations["default"], dtype=np.float64)
    return RobotModel(
        name="panda",
        urdf_path=urdf,
        model=model,
        data=model.createData(),
        collision_model=geom,
        collision_data=new_collision_data(geom),
        joint_names=names,
        q_min=_readonly(model.lowerPositionLimit),
        q_max=_readonly(model.upperPositionLimit),
        v_max=_readonly(model.velocityLimit),
        a_max=_readonly(_PANDA_A_MAX),
        tcp_frame="tcp",
        flange_frame="panda_link8",
        q_home=_readonly(q_home),
        package_dirs=(str(share),),
    )
