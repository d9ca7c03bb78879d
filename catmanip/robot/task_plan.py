# SPDX-License-Identifier: BSD-3-Clause
"""From two decisions to one robot trajectory: grasp, lift, carry, place, release, retreat.

The low-level policy of the paper (MoveIt there). Inputs are world-frame: obstacles built from what the
camera saw (:func:`~catmanip.robot.obstacles.scene_obstacles`), the frames the decisions are expressed
in (PCA frames of observed objects, or a simulator's object frames) and the robot's calibrated placement
(:class:`RobotPlacement`).

Motions, in order (each one a :class:`Segment`):

============  ==================================================================================  =========
segment       motion                                                                              gripper
============  ==================================================================================  =========
pre-grasp     planned (OMPL) from the start configuration to ``approach`` m behind the grasp      open
approach      straight along the tcp's +z to the grasp (the hand may touch the object to grasp)   open
close         the arm holds still while the jaws close                                            closed
lift          straight up ``lift`` m, carrying the object (it may leave the table)                closed
carry         planned to ``approach`` m above the place pose, carrying the object                 closed
place         straight down to the place pose (the carried object may touch the target)           closed
open          the arm holds still while the jaws open (stacking; pouring and painting hold on)    open
retreat       straight back along the tcp's -z by ``approach`` m                                  open
============  ==================================================================================  =========

Step 1's keypose is the gripper's grasp frame in the grasped object's frame. Step 2's keypose is the tool
object's frame in the target's frame; it is combined with the grasp transform ``T_tcp_tool`` measured at the
end of step 1 (forward kinematics of the grasp configuration and the tool's observed frame, assuming no slip)
into the tcp's place pose. A parallel-jaw gripper is symmetric under a half turn about its approach axis, so
both grasps are tried and the first one whose keyposes all have collision-free IK is kept.

Every segment is retimed with toppra and re-checked densely (1 ms) against its own collision world: the table
and observed objects as convex hulls, the grasped object attached to the tcp while carried, with the contacts
a segment needs (hand and grasped object, carried object and table or target) allowed and nothing else.
"""

from __future__ import annotations

import itertools
import json
import math
import numbers
import time
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from catmanip._checks import check_json_numbers, check_transform, json_kind
from catmanip._geometry import interpolate_pose, pose, rot_z, rotation_about, rotation_angle, translated
from catmanip.decision import HAND, Decision
from catmanip.exceptions import DataFileError, IKError, InputError, PlanningError
from catmanip.robot.collision import Attachment, CollisionWorld, Obstacle
from catmanip.robot.ik import solve_ik
from catmanip.robot.model import RobotModel
from catmanip.robot.planning import PLANNERS, plan_motion
from catmanip.robot.retiming import retime
from catmanip.robot.trajectory import JointTrajectory

__all__ = [
    "DEFAULT_T_WORLD_BASE",
    "RobotPlacement",
    "Segment",
    "StagePlan",
    "TaskPlan",
    "ToolSymmetry",
    "join_stages",
    "plan_grasp",
    "plan_place",
    "plan_task",
    "task_symmetry",
]

#: Default robot placement for the simulated world: base on a pedestal level with the table top, 0.55 m
#: from the table's centre along +y (beyond its 0.4 m edge), facing the table (base x toward world -y).
DEFAULT_T_WORLD_BASE = np.array(
    [[0.0, 1.0, 0.0, 0.0], [-1.0, 0.0, 0.0, 0.55], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
)
DEFAULT_T_WORLD_BASE.setflags(write=False)

#: Keypose and straight-line configurations keep this far from the joint limits (radians): toppra's
#: spline through a point at a limit overshoots it.
LIMIT_MARGIN = 0.01
#: Time step of the dense collision re-check of every timed segment, seconds.
CHECK_DT = 0.001

#: How far :func:`plan_grasp` moves a grasp back along its approach, in turn, when the hand at it collides with
#: the table (metres): a decided grasp a few millimetres low (a thin brush handle lies 1 cm above the table)
#: is taken as high as the fingers need, as a low-level controller would.
GRASP_BACK_OFF = (0.0, 0.004, 0.008, 0.012, 0.016)
#: How much of the finger pads :func:`plan_grasp` has reach past the near side of the object between them,
#: along the approach, metres: a grasp decided shallower (its fingertips on the top edge of a box) is moved
#: deeper along the approach, by at most :data:`GRASP_DEEPEN_MAX`, before the table check moves it back. A
#: physical gripper holds nothing by its fingertips' last millimetres (a weld did).
MIN_FINGER_OVERLAP = 0.02
#: The most :func:`plan_grasp` moves a grasp deeper along its approach, or sideways to centre the object
#: between the fingers, metres.
GRASP_DEEPEN_MAX = 0.03

#: Tasks that let go of the tool at the end (stacking); pouring and painting hold it at the keypose.
RELEASING_TASKS = ("stack_small_on_large", "stack_large_on_small")


def _check_T(T: object, what: str) -> np.ndarray:
    return check_transform(T, what, tol=1e-5)


@dataclass(frozen=True)
class RobotPlacement:
    """Where the robot and the camera are, in the world frame (z up, table top at z = 0 in simulation).

    Attributes:
        T_world_base: (4, 4) pose of the robot's base frame (calibrated on a real setup).
        T_world_camera: (4, 4) OpenCV camera pose, or None when given per recording (camera.json).
        robot: ``"iiwa14"`` or ``"panda"``.
    """

    T_world_base: np.ndarray = field(default_factory=lambda: DEFAULT_T_WORLD_BASE.copy())
    T_world_camera: np.ndarray | None = None
    robot: str = "iiwa14"

    def __post_init__(self) -> None:
        if self.robot not in ("iiwa14", "panda"):
            raise InputError(f"RobotPlacement.robot: expected 'iiwa14' or 'panda', got {self.robot!r}")
        object.__setattr__(self, "T_world_base", _check_T(self.T_world_base, "T_world_base"))
        if self.T_world_camera is not None:
            object.__setattr__(self, "T_world_camera", _check_T(self.T_world_camera, "T_world_camera"))

    def to_json(self, path: str | Path) -> Path:
        """Writes ``{"robot", "T_world_base", "T_world_camera"}``."""
        path = Path(path)
        cam = None if self.T_world_camera is None else self.T_world_camera.tolist()
        path.write_text(
            json.dumps(
                {"robot": self.robot, "T_world_base": self.T_world_base.tolist(), "T_world_camera": cam}
            )
        )
        return path

    @staticmethod
    def from_json(path: str | Path) -> RobotPlacement:
        """Reads a placement file (see :meth:`to_json`).

        The file is a JSON object: ``robot`` (``"iiwa14"`` or ``"panda"``; default ``"iiwa14"``),
        ``T_world_base`` (a 4x4 list of numbers; default :data:`DEFAULT_T_WORLD_BASE`) and ``T_world_camera``
        (4x4 or null). Booleans and strings are not numbers.

        Raises:
            DataFileError: The file is missing or not JSON, or an entry is malformed (the message names it,
                says what was expected and what came).
        """
        path = Path(path)
        expected = "expected a JSON object with robot, T_world_base (4x4) and T_world_camera (4x4 or null)"
        try:
            data = json.loads(path.read_text())
        except FileNotFoundError:
            raise DataFileError(f"placement file '{path}' does not exist") from None
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
            raise DataFileError(f"'{path}': {expected}: {err}") from None
        if not isinstance(data, dict):
            raise DataFileError(f"'{path}': {expected}, got {json_kind(data)}")
        robot = data.get("robot", "iiwa14")
        try:
            if not isinstance(robot, str):
                raise InputError(f"robot: expected 'iiwa14' or 'panda', got {json_kind(robot)}")
            for key in ("T_world_base", "T_world_camera"):
                if data.get(key) is not None:
                    check_json_numbers(data[key], key)
            return RobotPlacement(
                np.asarray(data.get("T_world_base", DEFAULT_T_WORLD_BASE), dtype=np.float64),
                None if data.get("T_world_camera") is None else np.asarray(data["T_world_camera"], float),
                robot,
            )
        except (TypeError, ValueError, InputError) as err:
            raise DataFileError(f"'{path}': {expected}: {err}") from None


# ------------------------------------------------------------------------------------------------- plan


@dataclass(frozen=True)
class Segment:
    """One motion of a :class:`TaskPlan`.

    Attributes:
        name: ``"pre-grasp"``, ``"approach"``, ``"close"``, ``"lift"``, ``"carry"``, ``"place"``, ``"open"``,
            ``"hold"`` or ``"retreat"``.
        trajectory: Its timed trajectory (times from 0), with the gripper command.
        compute_ms: Wall time spent on IK, planning, retiming and the dense re-check of this segment.
    """

    name: str
    trajectory: JointTrajectory
    compute_ms: float


@dataclass(frozen=True)
class TaskPlan:
    """The whole task as one trajectory, with its parts.

    Attributes:
        robot: The robot's name.
        T_world_base: (4, 4) base pose used.
        segments: The motions in order.
        trajectory: All segments joined (times from 0, gripper commands; samples at most 10 ms apart).
        keyposes: World tcp poses (4, 4) by name: ``pre_grasp``, ``grasp``, ``lift``, ``pre_place``,
            ``place`` and ``retreat`` (when releasing).
        T_tcp_tool: (4, 4) grasp transform: the tool object's frame in the tcp frame.
        T_world_tool_place: (4, 4) the tool's frame at the place keypose.
        tool: Name of the grasped object.
        target: Name of the target object.
        release: Whether the gripper lets go at the end.
        flipped: Whether the grasp was turned half a turn about the approach axis.
        grasp_turn: Turn of the grasp about the tool's symmetry axis, radians (0 without symmetry).
        place_turn: Turn of the tool's place pose about its symmetry axis, radians.
    """

    robot: str
    T_world_base: np.ndarray
    segments: tuple[Segment, ...]
    trajectory: JointTrajectory
    keyposes: dict[str, np.ndarray]
    T_tcp_tool: np.ndarray
    T_world_tool_place: np.ndarray
    tool: str
    target: str
    release: bool
    flipped: bool
    grasp_turn: float = 0.0
    place_turn: float = 0.0

    @property
    def compute_ms(self) -> float:
        """Total planning time, milliseconds."""
        return float(sum(s.compute_ms for s in self.segments))

    def tcp_path(self, robot: RobotModel, every: int = 5) -> np.ndarray:
        """World tcp positions along the trajectory, every ``every`` samples: (K, 3) float64."""
        q = self.trajectory.q[:: max(1, int(every))]
        return np.array([(self.T_world_base @ robot.fk(qi))[:3, 3] for qi in q])


@dataclass(frozen=True)
class ToolSymmetry:
    """Turns of a tool about one of its axes that do not change the task's outcome.

    Attributes:
        axis: (3,) unit axis in the tool's decision frame.
        point: (3,) a point on the axis, same frame, metres.
        grasp_angles: Turns (radians) to try for the grasp.
        place_angles: Turns (radians) to try for the place pose.
    """

    axis: np.ndarray
    point: np.ndarray
    grasp_angles: tuple[float, ...] = (0.0,)
    place_angles: tuple[float, ...] = (0.0,)

    def __post_init__(self) -> None:
        a = np.asarray(self.axis, dtype=np.float64).reshape(-1)
        p = np.asarray(self.point, dtype=np.float64).reshape(-1)
        if (
            a.shape != (3,)
            or p.shape != (3,)
            or not np.all(np.isfinite(np.r_[a, p]))
            or np.linalg.norm(a) < 1e-9
        ):
            raise InputError(f"ToolSymmetry: expected a non-zero (3,) axis and a (3,) point, got {a}, {p}")
        object.__setattr__(self, "axis", a / np.linalg.norm(a))
        object.__setattr__(self, "point", p)


def task_symmetry(task: str, tool_keypoints: Mapping[str, object] | None = None) -> ToolSymmetry | None:
    """The tool symmetry of ``task`` in the tool object's model frame (simulator truth frames).

    Stacking: a box turned half a turn about its vertical axis; pouring: a bottle about its axis (base to
    opening), every 45 degrees for the place pose and up to 90 degrees for the grasp; painting: a brush
    about its long axis (handle to tip), every 45 degrees.
    """
    from catmanip.tasks import spec

    spec(task)
    quarter = tuple(math.radians(a) for a in range(-90, 91, 45))
    full = tuple(math.radians(a) for a in range(-135, 181, 45))
    kp = {k: np.asarray(v, dtype=np.float64) for k, v in (tool_keypoints or {}).items()}
    if task.startswith("stack"):
        return ToolSymmetry(np.array([0.0, 0.0, 1.0]), np.zeros(3), (0.0,), (0.0, math.pi))
    if task == "pour":
        bottom = kp.get("bottom_center", np.zeros(3))
        top = kp.get("opening", np.array([0.0, 0.0, 0.2]))
        return ToolSymmetry(top - bottom, bottom, quarter, full)
    handle = kp.get("handle", np.array([-0.05, 0.0, 0.01]))
    tip = kp.get("tip", np.array([0.1, 0.0, 0.01]))
    return ToolSymmetry(tip - handle, handle, (0.0,), full)


class _Planner:
    def __init__(self, robot: RobotModel, T_world_base: np.ndarray, seed: int, planner: str, timeout: float):
        self.robot = robot
        self.T_world_base = T_world_base
        self.T_base_world = np.linalg.inv(T_world_base)
        self.seed, self.planner, self.timeout = seed, planner, timeout
        self.hand = tuple(
            g.name
            for g in robot.collision_model.geometryObjects
            if g.parentJoint == robot.model.frames[robot.model.getFrameId(robot.tcp_frame)].parentJoint
        )

    def random_q(self, key: int | Sequence[int]) -> np.ndarray:
        """A configuration drawn inside the limits by ``numpy.random.default_rng(key)`` (an IK seed)."""
        return np.random.default_rng(key).uniform(self.robot.q_min, self.robot.q_max)

    def near_limit(self, q: np.ndarray) -> bool:
        r = self.robot
        return bool(np.any(q < r.q_min + LIMIT_MARGIN) or np.any(q > r.q_max - LIMIT_MARGIN))

    def ik(self, world: CollisionWorld, T_world_tcp: np.ndarray, q_seed: np.ndarray, what: str) -> np.ndarray:
        T = self.T_base_world @ T_world_tcp
        err: IKError | None = None
        colliding = at_limit = 0
        for k in range(3):
            try:
                r = solve_ik(self.robot, T, q_seed, restarts=6, seed=self.seed + 101 * k)
            except IKError as e:
                err = e
                break
            if self.near_limit(r.q):
                at_limit += 1
            elif not world.in_collision(r.q):
                return r.q
            else:
                colliding += 1
            q_seed = self.random_q(self.seed + k)
        pos = np.round(T_world_tcp[:3, 3], 4).tolist()
        if err is not None and colliding == 0:
            raise IKError(f"{what}: the tcp pose at {pos} (world) is out of reach. {err}") from None
        if colliding == 0:
            raise IKError(
                f"{what}: the tcp pose at {pos} (world) is reachable only with a joint within "
                f"{LIMIT_MARGIN} rad of its limit ({at_limit} solutions); the keypose is at the edge of reach"
            )
        raise IKError(
            f"{what}: IK solutions for the tcp pose at {pos} (world) exist but collide with the scene "
            f"({colliding} tried, e.g. {world.colliding_pairs(r.q)[:3]}); the keypose may be blocked"
        )

    def straight(
        self,
        world: CollisionWorld,
        T_world_start: np.ndarray,
        T_world_end: np.ndarray,
        q_start: np.ndarray,
        what: str,
    ) -> np.ndarray:
        """Joint waypoints moving the tcp along the straight line T_world_start -> T_world_end (world), every 1 cm / 3 deg."""
        d = float(np.linalg.norm(T_world_end[:3, 3] - T_world_start[:3, 3]))
        ang = rotation_angle(T_world_start[:3, :3].T @ T_world_end[:3, :3])
        n = max(2, math.ceil(d / 0.01), math.ceil(ang / math.radians(3)))
        W = [q_start]
        for k in range(1, n + 1):
            T = self.T_base_world @ interpolate_pose(T_world_start, T_world_end, k / n)
            try:
                r = solve_ik(self.robot, T, W[-1], restarts=0, check_collision=False)
            except IKError as err:
                raise IKError(f"{what}: the straight tcp line leaves the reachable space: {err}") from None
            if np.abs(r.q - W[-1]).max() > 0.35:
                raise PlanningError(
                    f"{what}: following the straight tcp line needs a joint jump of "
                    f"{np.abs(r.q - W[-1]).max():.2f} rad (a wrist flip); choose another keypose"
                )
            if self.near_limit(r.q):
                raise PlanningError(f"{what}: the straight tcp line runs a joint into its limit")
            W.append(r.q)
        return np.array(W)

    def segment(self, name: str, traj: JointTrajectory, t0: float, gripper: float) -> Segment:
        g = np.full(len(traj.t), float(gripper))
        traj = JointTrajectory(
            traj.t, traj.q, traj.qd, traj.qdd, joint_names=self.robot.joint_names, gripper=g
        )
        return Segment(name, traj, 1e3 * (time.perf_counter() - t0))

    def moving(
        self, name: str, world: CollisionWorld, W: np.ndarray, gripper: float, t0: float, vel_scale: float
    ) -> Segment:
        try:
            traj = retime(
                self.robot, W, world=world, check_dt=CHECK_DT, vel_scale=vel_scale, acc_scale=vel_scale
            )
        except PlanningError as err:
            pairs = world.colliding_pairs(W[0])[:2] if world.in_collision(W[0]) else []
            raise PlanningError(
                f"{name}: {err}" + (f" (it starts in contact: {pairs})" if pairs else "")
            ) from None
        return self.segment(name, traj, t0, gripper)

    def planned(
        self, name: str, world: CollisionWorld, q_a: np.ndarray, q_b: np.ndarray, gripper: float
    ) -> Segment:
        t0 = time.perf_counter()
        try:
            traj = plan_motion(
                world, q_a, q_b, planner=self.planner, timeout=self.timeout, seed=self.seed, check_dt=CHECK_DT
            )
        except (PlanningError, InputError) as err:
            raise PlanningError(f"{name}: {err}") from None
        return self.segment(name, traj, t0, gripper)

    def hold(self, name: str, q: np.ndarray, gripper: float, duration: float) -> Segment:
        t0 = time.perf_counter()
        traj = JointTrajectory.hold(q, duration, gripper=gripper, dt=0.01, joint_names=self.robot.joint_names)
        return Segment(name, traj, 1e3 * (time.perf_counter() - t0))


def plan_task(
    robot: RobotModel,
    obstacles: Sequence[Obstacle],
    grasp: Decision,
    place: Decision,
    frames: Mapping[str, np.ndarray],
    *,
    T_world_base: np.ndarray | None = None,
    q_start: object = None,
    release: bool | None = None,
    approach: float = 0.08,
    lift: float = 0.10,
    gripper_time: float = 0.5,
    planner: str = "RRTConnect",
    seed: int = 0,
    timeout: float = 2.0,
    symmetry: ToolSymmetry | None = None,
    max_plans: int = 3,
) -> TaskPlan:
    """Plans the whole task (grasp, lift, carry, place, release, retreat) as one trajectory.

    Args:
        robot: The arm (:func:`~catmanip.robot.load_iiwa14`, :func:`~catmanip.robot.load_panda`).
        obstacles: World-frame obstacles; the grasped and the target objects must be among them by name
            (see :func:`~catmanip.robot.obstacles.scene_obstacles`), so that the tool can be attached
            and its contacts allowed.
        grasp: The step-1 decision (tool :data:`~catmanip.decision.HAND`, target = the object to grasp).
        place: The step-2 decision (tool = the grasped object).
        frames: World poses (4, 4) of the objects' frames the decisions are expressed in, by name (PCA frames
            for observed objects, model frames for simulator truth).
        T_world_base: Robot base pose (default :data:`DEFAULT_T_WORLD_BASE`).
        q_start: Start configuration (default ``robot.q_home``).
        release: Open the gripper and retreat at the end; default: for stacking only.
        approach: Distance of the pre-grasp, pre-place and retreat poses, metres.
        lift: Straight lift after grasping, metres.
        gripper_time: Seconds to close or open the gripper.
        planner, seed, timeout: Passed to :func:`~catmanip.robot.planning.plan_motion`.
        symmetry: Turns of the tool about an axis that leave the task unchanged (a bottle about its axis, a
            brush about its handle): grasps and place poses turned by its angles are tried too, nearest
            first, when the decided ones are out of reach or blocked.
        max_plans: Candidate keyposes (with collision-free IK) to plan before giving up.

    Raises:
        InputError: Inconsistent decisions, objects missing from ``obstacles`` or ``frames``, start
            configuration outside the limits or in collision, bad arguments.
        IKError: A keypose is out of reach, or all its IK solutions collide (message: which and where).
        PlanningError: No collision-free path within ``timeout``, or a straight segment needs a wrist flip.
    """
    tool, target = _check_decisions(grasp, place, obstacles, frames)
    _check_planner_args(planner, timeout, seed, approach=approach, lift=lift, gripper_time=gripper_time)
    T_world_base = _check_T(DEFAULT_T_WORLD_BASE if T_world_base is None else T_world_base, "T_world_base")
    release = grasp.task in RELEASING_TASKS if release is None else bool(release)
    T_world_tool = _check_T(frames[tool], f"frames[{tool!r}]")
    T_world_target = _check_T(frames[target], f"frames[{target!r}]")
    P = _Planner(robot, T_world_base, seed, planner, timeout)
    task = _task(P, obstacles, tool, target, q_start, release, approach, lift, gripper_time)
    # keyposes first (IK only, cheap), nearest the decided ones first; the first candidate whose keyposes all
    # have collision-free IK is planned, and a planning failure moves on to the next candidate
    errors: list[Exception] = []
    candidates = _candidates(P, task, grasp, place, T_world_tool, T_world_target, symmetry, errors)
    for candidate in itertools.islice(candidates, max(1, max_plans)):
        try:
            return _plan_segments(P, task, candidate)
        except (IKError, PlanningError) as err:
            errors.append(err)
    raise _failure(errors, symmetry) from None


def _check_decisions(
    grasp: Decision, place: Decision, obstacles: Sequence[Obstacle], frames: Mapping[str, np.ndarray]
) -> tuple[str, str]:
    """The tool and the target of two consistent decisions, both among the obstacles and the frames."""
    if grasp.step != 1 or grasp.tool != HAND or place.step != 2:
        raise InputError("plan_task: expected the step-1 (hand) decision then the step-2 decision")
    if place.tool != grasp.target:
        raise InputError(
            f"plan_task: step 2 must move the grasped object {grasp.target!r}, got tool {place.tool!r}"
        )
    names = {o.name for o in obstacles}
    for nm in (place.tool, place.target):
        if nm not in names:
            raise InputError(
                f"plan_task: no obstacle named {nm!r} among {sorted(names)}: the object was not observed"
            )
        if nm not in frames:
            raise InputError(f"plan_task: no frame for {nm!r}; frames has {sorted(frames)}")
    return place.tool, place.target


@dataclass(frozen=True, eq=False)
class _Task:
    """What stays the same over the candidate keyposes of one :func:`plan_task` call."""

    base_world: CollisionWorld  # the scene (world-frame obstacles, the robot at T_world_base)
    near_tool: CollisionWorld  # the scene, the hand allowed to touch the tool
    free_tool: CollisionWorld  # the scene without the tool (it is carried)
    tool_obstacle: Obstacle  # the tool as the caller gave it
    hand_pairs: tuple[tuple[str, str], ...]
    tool: str
    target: str
    q0: np.ndarray
    release: bool
    approach: float
    lift: float
    gripper_time: float

    def carrying(self, T_world_tcp: np.ndarray, tcp_frame: str) -> CollisionWorld:
        """The scene with the tool held by the tcp at ``T_world_tcp`` (its grasp), the hand allowed to touch
        it."""
        T_tcp_obstacle = np.linalg.inv(T_world_tcp) @ self.tool_obstacle.T_world_obstacle
        held = Attachment(self.tool_obstacle, T_tcp_obstacle, frame=tcp_frame)
        return self.free_tool.attach(held).allow(*self.hand_pairs)


def _task(
    P: _Planner,
    obstacles: Sequence[Obstacle],
    tool: str,
    target: str,
    q_start: object,
    release: bool,
    approach: float,
    lift: float,
    gripper_time: float,
) -> _Task:
    """The scene's collision worlds and the checked start configuration."""
    robot = P.robot
    base_world = CollisionWorld(robot, obstacles, T_world_base=P.T_world_base)
    q0 = robot.q_home if q_start is None else robot.check_q(q_start, "q_start")
    if not robot.in_limits(q0, tol=1e-9):
        raise InputError(f"q_start: {np.round(q0, 4).tolist()} is outside the joint limits of {robot.name}")
    if base_world.in_collision(q0):
        raise InputError(
            f"q_start: the start configuration collides with the scene or itself "
            f"({base_world.colliding_pairs(q0)[:3]}); move the robot clear first"
        )
    hand_pairs = tuple((h, tool) for h in P.hand)
    free_tool = base_world.without(tool)
    near_tool = base_world.allow(*hand_pairs)
    tool_obstacle = {o.name: o for o in obstacles}[tool]
    return _Task(
        base_world, near_tool, free_tool, tool_obstacle, hand_pairs, tool, target, q0, release, approach,
        lift, gripper_time,
    )  # fmt: skip


def _candidates(
    P: _Planner,
    task: _Task,
    grasp: Decision,
    place: Decision,
    T_world_tool: np.ndarray,
    T_world_target: np.ndarray,
    symmetry: ToolSymmetry | None,
    errors: list[Exception],
) -> Iterator[_Candidate]:
    """The candidate keyposes whose IK succeeds, nearest the decided ones first (lazily: each is computed
    when the previous one failed to plan). For each grasp (the decided one turned about the tool's symmetry
    axis, and half a turn about the approach axis) that the hand reaches along its straight approach, the
    place poses (the decided one turned about the tool's symmetry axis) reachable carrying the tool. IK and
    approach failures are appended to ``errors``."""
    T_place0 = T_world_target @ place.T_target_tool
    up = np.array([0.0, 0.0, 1.0])
    for flipped, theta in _grasp_candidates(symmetry):
        T_grasp = T_world_tool @ _about(symmetry, theta) @ grasp.T_target_tool
        if flipped:
            T_grasp = T_grasp @ pose(rot_z(math.pi), np.zeros(3))
        reached = None
        # fitted to the closing fingers first (centred, deep enough); as decided when that does not reach
        T_fit = _fit_fingers(P.robot, task.tool_obstacle, T_grasp)
        for T_try in (T_fit, T_grasp) if T_fit is not T_grasp else (T_grasp,):
            T_pre = translated(T_try, -task.approach * T_try[:3, 2])
            reached = _reach_grasp(P, task, T_try, T_pre, errors)
            if reached is not None:
                T_grasp = T_try
                break
        if reached is None:
            continue
        q_grasp, q_pre, W_approach, approach_s = reached
        T_world_tcp = P.T_world_base @ P.robot.fk(q_grasp)
        T_tcp_tool = np.linalg.inv(T_world_tcp) @ T_world_tool  # measured: fk of the grasp
        carry_world = task.carrying(T_world_tcp, P.robot.tcp_frame)
        # what the tool rests on or leans against when grasped (the table, an object segmented off it) may
        # touch it while it is lifted off: the obstacles of the (held tool, obstacle) pairs in contact
        resting = tuple(sorted({b for a, b in carry_world.colliding_names(q_grasp) if a == task.tool}))
        place_world = carry_world.allow((task.tool, task.target))
        for phi in _place_angles(symmetry):
            T_world_tool_place = T_place0 @ _about(symmetry, phi)
            T_place = T_world_tool_place @ np.linalg.inv(T_tcp_tool)
            T_pre_place = translated(T_place, task.approach * up)
            try:
                q_pre_place = P.ik(carry_world, T_pre_place, q_grasp, "pre-place")
                P.ik(place_world, T_place, q_pre_place, "place")
            except IKError as err:
                errors.append(err)
                continue
            yield _Candidate(
                flipped, theta, phi, T_grasp, T_pre, T_place, T_pre_place, T_tcp_tool, T_world_tool_place,
                q_pre, q_pre_place, W_approach, approach_s, carry_world, place_world, resting,
            )  # fmt: skip


#: How far :func:`_reach_grasp` checks that the grasp's IK branch lifts straight up, metres.
_LIFT_PROBE = 0.05
_UP = np.array([0.0, 0.0, 1.0])


def _reach_grasp(
    P: _Planner, task: _Task, T_grasp: np.ndarray, T_pre: np.ndarray, errors: list[Exception]
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float] | None:
    """The grasp's IK, the pre-grasp's and the straight approach between them, trying other IK branches
    (random seeds) when the approach runs into a joint limit or needs a wrist flip: ``(q_grasp, q_pre,
    approach waypoints, seconds the approach took)``, or None (the failures appended to ``errors``)."""
    for attempt in range(3):
        seed_q = task.q0 if attempt == 0 else P.random_q([P.seed, 7919, attempt])
        try:
            q_grasp = P.ik(task.near_tool, T_grasp, seed_q, "grasp")
            q_pre = P.ik(task.base_world, T_pre, q_grasp, "pre-grasp")
            t_app = time.perf_counter()
            W = P.straight(task.near_tool, T_pre, T_grasp, q_pre, "approach")
            approach_s = time.perf_counter() - t_app
            # an IK branch at a joint limit cannot lift the tool straight up: another branch, now
            P.straight(task.free_tool, T_grasp, translated(T_grasp, _LIFT_PROBE * _UP), W[-1], "lift")
            return q_grasp, q_pre, W, approach_s
        except (IKError, PlanningError) as err:
            errors.append(err)
            if isinstance(err, IKError) and attempt == 0 and "out of reach" in str(err):
                return None  # no branch reaches it
    return None


def _failure(errors: list[Exception], symmetry: ToolSymmetry | None) -> Exception:
    """The error that says most about why no candidate could be planned, with the count and another one."""
    if not errors:  # no candidate at all (cannot happen with the defaults)
        return PlanningError("plan_task: no candidate keyposes to try")
    planning = [e for e in errors if isinstance(e, PlanningError)]
    main = planning[-1] if planning else errors[0]  # a planning failure says more than an IK one
    return type(main)(
        f"{main} [{len(errors)} candidate keyposes failed in all (the grasp turned about the approach axis"
        f"{' and the tool about its symmetry axis' if symmetry else ''}); "
        f"{'first' if main is not errors[0] else 'last'}: {errors[0] if main is not errors[0] else errors[-1]}]"
    )


def _about(symmetry: ToolSymmetry | None, angle: float) -> np.ndarray:
    """Rotation of the tool's frame by ``angle`` about its symmetry axis (identity without symmetry)."""
    if symmetry is None or angle == 0.0:
        return np.eye(4)
    R = rotation_about(symmetry.axis, angle)
    return pose(R, symmetry.point - R @ symmetry.point)


def _ordered(angles: Sequence[float]) -> list[float]:
    return sorted(dict.fromkeys(float(a) for a in angles), key=lambda a: (abs(a), -a))


def _grasp_candidates(symmetry: ToolSymmetry | None) -> list[tuple[bool, float]]:
    thetas = _ordered(symmetry.grasp_angles) if symmetry else [0.0]
    return [(f, t) for t in thetas for f in (False, True)]


def _place_angles(symmetry: ToolSymmetry | None) -> list[float]:
    return _ordered(symmetry.place_angles) if symmetry else [0.0]


@dataclass(frozen=True, eq=False)
class _Candidate:
    """One choice of keyposes whose IK succeeded (world tcp poses, configurations, the carrying world)."""

    flipped: bool
    theta: float
    phi: float
    T_grasp: np.ndarray
    T_pre: np.ndarray
    T_place: np.ndarray
    T_pre_place: np.ndarray
    T_tcp_tool: np.ndarray
    T_world_tool_place: np.ndarray
    q_pre: np.ndarray
    q_pre_place: np.ndarray
    W_approach: np.ndarray  # the straight approach, found while choosing the grasp
    approach_s: float  # the time that took
    carry_world: CollisionWorld
    place_world: CollisionWorld  # carrying, the tool allowed to touch its target
    resting: tuple[str, ...]  # what the tool rests on when grasped


def _grasp_segments(
    P: _Planner, task: _Task, T_grasp: np.ndarray, q_pre: np.ndarray, W_approach: np.ndarray,
    approach_s: float, carry_world: CollisionWorld, resting: tuple[str, ...],
) -> tuple[list[Segment], np.ndarray, np.ndarray]:  # fmt: skip
    """pre-grasp, approach, close and lift: the segments, the lift's tcp pose and its last configuration."""
    tool = task.tool
    T_lift = translated(T_grasp, task.lift * np.array([0.0, 0.0, 1.0]))
    lift_world = carry_world.allow((tool, "table"), *((tool, r) for r in resting))
    segs: list[Segment] = []
    segs.append(P.planned("pre-grasp", task.base_world, task.q0, q_pre, 0.0))
    t0 = time.perf_counter() - approach_s  # its straight-line IK ran while choosing the grasp
    segs.append(P.moving("approach", task.near_tool, W_approach, 0.0, t0, 0.3))
    q_grasp = W_approach[-1]
    segs.append(P.hold("close", q_grasp, 1.0, task.gripper_time))
    t0 = time.perf_counter()
    W = P.straight(lift_world, T_grasp, T_lift, q_grasp, "lift")
    segs.append(P.moving("lift", lift_world, W, 1.0, t0, 0.3))
    return segs, T_lift, W[-1]


def _place_segments(
    P: _Planner, task: _Task, q_from: np.ndarray, T_place: np.ndarray, T_pre_place: np.ndarray,
    q_pre_place: np.ndarray, carry_world: CollisionWorld, place_world: CollisionWorld,
) -> tuple[list[Segment], dict[str, np.ndarray]]:  # fmt: skip
    """carry, place and open + retreat (releasing) or hold: the segments and the retreat keypose (if any)."""
    tool, target = task.tool, task.target
    segs: list[Segment] = []
    segs.append(P.planned("carry", carry_world, q_from, q_pre_place, 1.0))
    t0 = time.perf_counter()
    W = P.straight(place_world, T_pre_place, T_place, q_pre_place, "place")
    segs.append(P.moving("place", place_world, W, 1.0, t0, 0.3))
    q_placed = W[-1]
    keyposes: dict[str, np.ndarray] = {}
    if task.release:
        segs.append(P.hold("open", q_placed, 0.0, task.gripper_time))
        T_ret = translated(T_place, -task.approach * T_place[:3, 2])
        keyposes["retreat"] = T_ret
        placed_obstacle = carry_world.attached[0].released(T_place)  # where the tcp lets go of it
        placed = (
            task.base_world.without(tool)
            .with_obstacles(placed_obstacle)
            .allow(*task.hand_pairs, (tool, target))
        )
        t0 = time.perf_counter()
        W = P.straight(placed, T_place, T_ret, q_placed, "retreat")
        segs.append(P.moving("retreat", placed, W, 0.0, t0, 0.5))
    else:
        segs.append(P.hold("hold", q_placed, 1.0, 1.0))
    return segs, keyposes


def _plan_segments(P: _Planner, task: _Task, c: _Candidate) -> TaskPlan:
    grasp_segs, T_lift, q_lifted = _grasp_segments(
        P, task, c.T_grasp, c.q_pre, c.W_approach, c.approach_s, c.carry_world, c.resting
    )
    place_segs, extra = _place_segments(
        P, task, q_lifted, c.T_place, c.T_pre_place, c.q_pre_place, c.carry_world, c.place_world
    )
    keyposes = {
        "pre_grasp": c.T_pre,
        "grasp": c.T_grasp,
        "lift": T_lift,
        "pre_place": c.T_pre_place,
        "place": c.T_place,
        **extra,
    }
    segs = grasp_segs + place_segs
    traj = JointTrajectory.concatenate([s.trajectory for s in segs])
    return TaskPlan(
        robot=P.robot.name,
        T_world_base=P.T_world_base,
        segments=tuple(segs),
        trajectory=traj,
        keyposes=keyposes,
        T_tcp_tool=c.T_tcp_tool,
        T_world_tool_place=c.T_world_tool_place,
        tool=task.tool,
        target=task.target,
        release=task.release,
        flipped=c.flipped,
        grasp_turn=c.theta,
        place_turn=c.phi,
    )


# ------------------------------------------------------------------------------------ closed loop: two stages


@dataclass(frozen=True)
class StagePlan:
    """One stage of a closed-loop task: the grasp (``pre-grasp``, ``approach``, ``close``, ``lift``) planned
    from the step-1 decision alone, or the placing (``carry``, ``place``, then ``open`` + ``retreat`` or
    ``hold``) planned after the robot observed what it holds (see :func:`plan_grasp`, :func:`plan_place`).

    Attributes:
        robot: The robot's name.
        T_world_base: (4, 4) base pose used.
        segments: The motions in order; trajectory: them joined (times from 0).
        keyposes: World tcp poses by name (``pre_grasp``, ``grasp``, ``lift``; ``pre_place``, ``place``,
            ``retreat``).
        tool: The grasped object's name; target: the place's target (None for a grasp).
        T_tcp_tool: (4, 4) the tool's frame in the tcp frame at the grasp (forward kinematics of the grasp
            configuration and the tool's observed frame).
        T_world_tool_place: (4, 4) the tool's frame at the place keypose (None for a grasp).
        release: Whether the gripper lets go at the end (placing only).
        flipped: The grasp turned half a turn about the approach axis; turn: the grasp's (or the place's)
            turn about the tool's symmetry axis, radians.
    """

    robot: str
    T_world_base: np.ndarray
    segments: tuple[Segment, ...]
    trajectory: JointTrajectory
    keyposes: dict[str, np.ndarray]
    tool: str
    T_tcp_tool: np.ndarray
    target: str | None = None
    T_world_tool_place: np.ndarray | None = None
    release: bool = False
    flipped: bool = False
    turn: float = 0.0

    @property
    def compute_ms(self) -> float:
        """Total planning time, milliseconds."""
        return float(sum(s.compute_ms for s in self.segments))

    @property
    def q_end(self) -> np.ndarray:
        """(7,) the last configuration."""
        return np.asarray(self.trajectory.q[-1], dtype=np.float64)


def _check_planner_args(planner: str, timeout: float, seed: int, **positive: float) -> None:
    """InputError for a non-positive distance or time of ``positive``, an unknown planner, a bad timeout or
    seed: checked as plan_path checks them, so that a bad one fails before any work, not as the failure of
    every candidate keypose."""
    for k, v in positive.items():
        if not (np.isfinite(v) and v > 0):
            raise InputError(f"{k}: expected a positive number, got {v!r}")
    if planner not in PLANNERS:
        raise InputError(f"planner: expected one of {list(PLANNERS)}, got {planner!r}")
    if (
        isinstance(timeout, bool)
        or not isinstance(timeout, numbers.Real)
        or not (np.isfinite(timeout) and timeout > 0)
    ):
        raise InputError(f"timeout: expected seconds > 0, got {timeout!r}")
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or not 0 <= seed < 2**32 - 1:
        raise InputError(f"seed: expected an int in [0, 2**32 - 1), got {seed!r}")


def _named(obstacles: Sequence[Obstacle], frames: Mapping[str, np.ndarray], *names: str) -> None:
    have = {o.name for o in obstacles}
    for nm in names:
        if nm not in have:
            raise InputError(f"no obstacle named {nm!r} among {sorted(have)}: the object was not observed")
        if nm not in frames:
            raise InputError(f"no frame for {nm!r}; frames has {sorted(frames)}")


def plan_grasp(
    robot: RobotModel,
    obstacles: Sequence[Obstacle],
    grasp: Decision,
    frames: Mapping[str, np.ndarray],
    *,
    T_world_base: np.ndarray | None = None,
    q_start: object = None,
    approach: float = 0.08,
    lift: float = 0.10,
    gripper_time: float = 0.5,
    planner: str = "RRTConnect",
    seed: int = 0,
    timeout: float = 2.0,
    symmetry: ToolSymmetry | None = None,
    max_plans: int = 3,
    lookahead: Decision | None = None,
) -> StagePlan:
    """Plans step 1 alone (pre-grasp, approach, close, lift), as a robot that decides step 2 on what it
    sees after grasping must: the grasp turned about the tool's symmetry axis and half a turn about the
    approach axis is tried nearest first, and the first whose keyposes and motions all plan is kept.

    With ``lookahead`` (a provisional step-2 decision, its target among ``obstacles`` and ``frames``), a grasp
    is kept only if the place it would lead to (turned about the tool's symmetry axis as :func:`plan_place`
    turns it) has collision-free IK, carrying the tool that way; when no grasp passes, the first one that
    reaches is kept all the same (the real step 2 is decided later, on what the robot then sees).

    Args: as :func:`plan_task` (``grasp.target`` names the object to grasp among ``obstacles`` and ``frames``).

    Raises:
        InputError: a decision that is not step 1's, the object not observed, a start in collision, bad
            arguments. IKError, PlanningError: no candidate grasp could be planned (the reasons of the first
            and the last).
    """
    if grasp.step != 1 or grasp.tool != HAND:
        raise InputError("plan_grasp: expected the step-1 decision (tool: the hand)")
    tool = grasp.target
    _named(obstacles, frames, tool)
    _check_planner_args(planner, timeout, seed, approach=approach, lift=lift, gripper_time=gripper_time)
    T_world_base = _check_T(DEFAULT_T_WORLD_BASE if T_world_base is None else T_world_base, "T_world_base")
    T_world_tool = _check_T(frames[tool], f"frames[{tool!r}]")
    P = _Planner(robot, T_world_base, seed, planner, timeout)
    task = _task(P, obstacles, tool, "", q_start, False, approach, lift, gripper_time)
    errors: list[Exception] = []
    tried = 0
    fallback: tuple | None = None  # the first grasp that reaches, when the look-ahead rules out every one
    if lookahead is not None:
        _named(obstacles, frames, lookahead.target)
    for flipped, theta in _grasp_candidates(symmetry):
        T_grasp = T_world_tool @ _about(symmetry, theta) @ grasp.T_target_tool
        if flipped:
            T_grasp = T_grasp @ pose(rot_z(math.pi), np.zeros(3))
        reached = None
        T_fit = _fit_fingers(robot, task.tool_obstacle, T_grasp)
        deeper = float(np.dot(T_fit[:3, 3] - T_grasp[:3, 3], T_grasp[:3, 2]))
        T_grasp = T_fit
        backs = GRASP_BACK_OFF if deeper <= 0.0 else tuple(np.arange(0.0, deeper + 0.0165, 0.004))
        for back in backs:  # a grasp whose fingers dig into the table is moved back along the approach
            T_try = translated(T_grasp, -back * T_grasp[:3, 2])
            T_pre = translated(T_try, -task.approach * T_try[:3, 2])
            n_errors = len(errors)
            reached = _reach_grasp(P, task, T_try, T_pre, errors)
            if reached is not None or not any("table" in str(e) for e in errors[n_errors:]):
                break
        if reached is None:
            continue
        T_grasp = T_try
        q_grasp = reached[0]
        T_world_tcp = P.T_world_base @ P.robot.fk(q_grasp)
        carry_world = task.carrying(T_world_tcp, P.robot.tcp_frame)
        if lookahead is not None and not _place_reachable(
            P, carry_world, lookahead, frames, T_world_tcp, T_world_tool, q_grasp, symmetry, errors
        ):
            if fallback is None:
                fallback = (flipped, theta, T_grasp, T_pre, reached, T_world_tcp, carry_world)
            continue
        tried += 1
        try:
            return _grasp_stage(
                P, task, T_world_tool, flipped, theta, T_grasp, T_pre, reached, T_world_tcp, carry_world
            )
        except (IKError, PlanningError) as err:
            errors.append(err)
            if tried >= max(1, max_plans):
                break
    if fallback is not None:  # no grasp leads to a reachable place: the first that reaches, planned
        try:
            return _grasp_stage(P, task, T_world_tool, *fallback)
        except (IKError, PlanningError) as err:
            errors.append(err)
    raise _failure(errors, symmetry) from None


def _grasp_stage(
    P: _Planner, task: _Task, T_world_tool: np.ndarray, flipped: bool, theta: float, T_grasp: np.ndarray,
    T_pre: np.ndarray, reached: tuple[np.ndarray, np.ndarray, np.ndarray, float], T_world_tcp: np.ndarray,
    carry_world: CollisionWorld,
) -> StagePlan:  # fmt: skip
    """Step 1's stage plan for a grasp that reaches: its segments (pre-grasp, approach, close, lift), what the
    tool rests on allowed to touch it as it is lifted off.

    Raises:
        IKError, PlanningError: a segment cannot be planned.
    """
    q_grasp, q_pre, W_approach, approach_s = reached
    tool = task.tool
    resting = tuple(sorted({b for a, b in carry_world.colliding_names(q_grasp) if a == tool}))
    segs, T_lift, _ = _grasp_segments(P, task, T_grasp, q_pre, W_approach, approach_s, carry_world, resting)
    return StagePlan(
        robot=P.robot.name, T_world_base=P.T_world_base, segments=tuple(segs),
        trajectory=JointTrajectory.concatenate([s.trajectory for s in segs]),
        keyposes={"pre_grasp": T_pre, "grasp": T_grasp, "lift": T_lift}, tool=tool,
        T_tcp_tool=np.linalg.inv(T_world_tcp) @ T_world_tool, flipped=flipped, turn=theta,
    )  # fmt: skip


def _finger_pads(robot: RobotModel) -> tuple[float, float, float, float]:
    """The open fingers in the tcp frame: ``(tip, inner, y_lo, y_hi)``: how far the fingertips reach along
    the approach (+z), the half distance between the pads' inner faces, and the y extent the pads share."""
    from catmanip.robot.self_filter import SelfFilter

    boxes = SelfFilter(robot, np.eye(4)).gripper_boxes()
    pos = [(lo, hi) for lo, hi in boxes if 0.5 * (lo[0] + hi[0]) > 0.01]
    neg = [(lo, hi) for lo, hi in boxes if 0.5 * (lo[0] + hi[0]) < -0.01]
    if not pos or not neg:
        return math.nan, math.nan, math.nan, math.nan
    tip = min(max(hi[2] for _, hi in pos), max(hi[2] for _, hi in neg))
    inner = min(min(lo[0] for lo, _ in pos), min(-hi[0] for _, hi in neg))
    y_lo = max(max(lo[1] for lo, _ in pos), max(lo[1] for lo, _ in neg))
    y_hi = min(min(hi[1] for _, hi in pos), min(hi[1] for _, hi in neg))
    return float(tip), float(inner), float(y_lo), float(y_hi)


def _line_through(eq: np.ndarray, axis: int, point: np.ndarray) -> tuple[float, float] | None:
    """Where the line through ``point`` along coordinate ``axis`` enters and leaves a convex hull given by its
    half-spaces ``eq`` (``a . p + b <= 0`` inside): ``(lo, hi)``, or None when it misses."""
    a = eq[:, axis]
    rest = [i for i in range(3) if i != axis]
    b = eq[:, rest[0]] * point[rest[0]] + eq[:, rest[1]] * point[rest[1]] + eq[:, 3]
    if np.any((np.abs(a) < 1e-12) & (b > 0)):
        return None
    neg, pos = a < -1e-12, a > 1e-12
    lo = float(np.max(-b[neg] / a[neg])) if neg.any() else -math.inf
    hi = float(np.min(-b[pos] / a[pos])) if pos.any() else math.inf
    return (lo, hi) if lo <= hi else None


def _fit_fingers(robot: RobotModel, tool: Obstacle, T_world_grasp: np.ndarray) -> np.ndarray:
    """The grasp adjusted for a closing gripper, from the tool's observed hull (the camera's view, no truth):

    - centred between the open fingers along the closing axis when the object fits between them (a grasp
      decided a centimetre or two to one side would land a finger on the object; a side grasp of a bottle
      off its axis pinches a chord, and the fingers squeeze it out), by at most :data:`GRASP_DEEPEN_MAX`;
    - moved deeper along the approach until the pads reach :data:`MIN_FINGER_OVERLAP` past the object's near
      side, by at most :data:`GRASP_DEEPEN_MAX` (the table check of :func:`plan_grasp` may move it back).

    Returns the adjusted ``T_world_grasp`` (the same when no adjustment applies)."""
    tip, inner, y_lo, y_hi = _finger_pads(robot)
    if not math.isfinite(tip) or tool.kind != "convex" or tool.vertices is None:
        return T_world_grasp
    from scipy.spatial import ConvexHull, QhullError

    T = np.linalg.inv(T_world_grasp) @ tool.T_world_obstacle
    V = np.asarray(tool.vertices) @ T[:3, :3].T + T[:3, 3]  # the hull in the tcp frame
    try:
        eq = np.asarray(ConvexHull(V).equations)
    except (QhullError, ValueError):
        return T_world_grasp
    ys = np.linspace(y_lo, y_hi, 3)
    # across the closing axis, at the depths the pads will hold (their last 2 cm before the tips)
    spans = [
        iv for y in ys for z in np.linspace(tip - MIN_FINGER_OVERLAP, tip - 0.002, 3)
        if (iv := _line_through(eq, 0, np.array([0.0, y, z]))) is not None
    ]  # fmt: skip
    shift = np.zeros(3)
    if spans:
        x_lo, x_hi = min(iv[0] for iv in spans), max(iv[1] for iv in spans)
        centre = 0.5 * (x_lo + x_hi)
        if x_hi - x_lo < 2.0 * inner - 0.004 and 0.002 < abs(centre) <= GRASP_DEEPEN_MAX:
            shift[0] = centre
    # along the approach, between the pads (after the centring)
    near = min(
        (
            iv[0] for x in np.linspace(-0.8 * inner, 0.8 * inner, 5) for y in ys
            if (iv := _line_through(eq, 2, np.array([x + shift[0], y, 0.0]))) is not None
        ),
        default=math.inf,
    )  # fmt: skip
    if math.isfinite(near):
        shift[2] = min(max(MIN_FINGER_OVERLAP - (tip - near), 0.0), GRASP_DEEPEN_MAX)
    if not shift.any():
        return T_world_grasp
    out = np.array(T_world_grasp, dtype=np.float64, copy=True)
    out[:3, 3] += T_world_grasp[:3, :3] @ shift
    return out


def _place_reachable(
    P: _Planner, carry_world: CollisionWorld, place: Decision, frames: Mapping[str, np.ndarray],
    T_world_tcp: np.ndarray, T_world_tool: np.ndarray, q_grasp: np.ndarray, symmetry: ToolSymmetry | None,
    errors: list[Exception],
) -> bool:  # fmt: skip
    """Whether carrying the tool grasped at ``T_world_tcp``, some turn of the place has collision-free IK at
    its pre-place and place poses."""
    T_tcp_tool = np.linalg.inv(T_world_tcp) @ T_world_tool
    T_place0 = _check_T(frames[place.target], f"frames[{place.target!r}]") @ place.T_target_tool
    place_world = carry_world.allow((place.tool, place.target))
    for phi in _place_angles(symmetry):
        T_place = T_place0 @ _about(symmetry, phi) @ np.linalg.inv(T_tcp_tool)
        T_pre_place = translated(T_place, 0.08 * np.array([0.0, 0.0, 1.0]))
        try:
            q_pp = P.ik(carry_world, T_pre_place, q_grasp, "pre-place (look-ahead)")
            P.ik(place_world, T_place, q_pp, "place (look-ahead)")
            return True
        except IKError as err:
            errors.append(err)
    return False


def plan_place(
    robot: RobotModel,
    obstacles: Sequence[Obstacle],
    place: Decision,
    frames: Mapping[str, np.ndarray],
    grasped: StagePlan,
    *,
    q_start: object = None,
    release: bool | None = None,
    approach: float = 0.08,
    gripper_time: float = 0.5,
    planner: str = "RRTConnect",
    seed: int = 0,
    timeout: float = 2.0,
    symmetry: ToolSymmetry | None = None,
    max_plans: int = 3,
) -> StagePlan:
    """Plans step 2 (carry, place, then open + retreat or hold) with the tool held as ``grasped`` holds it.

    The tool's obstacle (``place.tool`` among ``obstacles``, where it stood when grasped) is carried with
    the grasp of ``grasped`` (its tcp pose at the grasp); ``frames[place.tool]`` is the tool's frame at the
    grasp, the one ``grasped.T_tcp_tool`` relates to the tcp. The place pose turned about the tool's symmetry
    axis is tried nearest the decided one first.

    Args:
        q_start: The configuration the robot is in (default: ``grasped``'s last).
        Others: as :func:`plan_task`.

    Raises:
        InputError: a decision that is not step 2's or moves another object than the one grasped, objects not
            observed, a start in collision, bad arguments. IKError, PlanningError: no candidate place planned.
    """
    if place.step != 2 or place.tool != grasped.tool:
        raise InputError(
            f"plan_place: expected the step-2 decision moving the grasped object {grasped.tool!r}, got step "
            f"{place.step} moving {place.tool!r}"
        )
    tool, target = place.tool, place.target
    _named(obstacles, frames, tool, target)
    _check_planner_args(planner, timeout, seed, approach=approach, gripper_time=gripper_time)
    T_world_base = _check_T(grasped.T_world_base, "grasped.T_world_base")
    T_world_target = _check_T(frames[target], f"frames[{target!r}]")
    release = place.task in RELEASING_TASKS if release is None else bool(release)
    P = _Planner(robot, T_world_base, seed, planner, timeout)
    q0 = grasped.q_end if q_start is None else robot.check_q(q_start, "q_start")
    base_world = CollisionWorld(robot, obstacles, T_world_base=T_world_base)
    hand_pairs = tuple((h, tool) for h in P.hand)
    tool_obstacle = {o.name: o for o in obstacles}[tool]
    task = _Task(
        base_world, base_world.allow(*hand_pairs), base_world.without(tool), tool_obstacle, hand_pairs, tool,
        target, q0, release, approach, 0.0, gripper_time,
    )  # fmt: skip
    carry_world = task.carrying(grasped.keyposes["grasp"], robot.tcp_frame)
    if carry_world.in_collision(q0):
        raise InputError(
            f"q_start: carrying {tool!r}, the start configuration collides ({carry_world.colliding_pairs(q0)[:3]}); "
            "lift the object clear first"
        )
    place_world = carry_world.allow((tool, target))
    T_place0 = T_world_target @ place.T_target_tool
    up = np.array([0.0, 0.0, 1.0])
    errors: list[Exception] = []
    tried = 0
    for phi in _place_angles(symmetry):
        T_world_tool_place = T_place0 @ _about(symmetry, phi)
        T_place = T_world_tool_place @ np.linalg.inv(grasped.T_tcp_tool)
        T_pre_place = translated(T_place, task.approach * up)
        try:
            q_pre_place = P.ik(carry_world, T_pre_place, q0, "pre-place")
            P.ik(place_world, T_place, q_pre_place, "place")
        except IKError as err:
            errors.append(err)
            continue
        tried += 1
        try:
            segs, extra = _place_segments(
                P, task, q0, T_place, T_pre_place, q_pre_place, carry_world, place_world
            )
        except (IKError, PlanningError) as err:
            errors.append(err)
            if tried >= max(1, max_plans):
                break
            continue
        return StagePlan(
            robot=robot.name, T_world_base=T_world_base, segments=tuple(segs),
            trajectory=JointTrajectory.concatenate([s.trajectory for s in segs]),
            keyposes={"pre_place": T_pre_place, "place": T_place, **extra}, tool=tool,
            T_tcp_tool=grasped.T_tcp_tool, target=target, T_world_tool_place=T_world_tool_place,
            release=release, flipped=grasped.flipped, turn=phi,
        )  # fmt: skip
    raise _failure(errors, symmetry) from None


def join_stages(grasped: StagePlan, placed: StagePlan) -> TaskPlan:
    """The two stages of a closed-loop task as one :class:`TaskPlan` (for previews and files)."""
    if placed.target is None or placed.T_world_tool_place is None:
        raise InputError("join_stages: expected a grasp stage then a place stage")
    segs = grasped.segments + placed.segments
    return TaskPlan(
        robot=grasped.robot, T_world_base=grasped.T_world_base, segments=segs,
        trajectory=JointTrajectory.concatenate([s.trajectory for s in segs]),
        keyposes={**grasped.keyposes, **placed.keyposes}, T_tcp_tool=placed.T_tcp_tool,
        T_world_tool_place=placed.T_world_tool_place, tool=placed.tool, target=placed.target,
        release=placed.release, flipped=grasped.flipped, grasp_turn=grasped.turn, place_turn=placed.turn,
    )  # fmt: skip
