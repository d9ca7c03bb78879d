# SPDX-License-Identifier: BSD-3-Clause
"""Inverse kinematics of the tcp frame with placo, checked against the exact pinocchio/coal model.

:func:`solve_ik` loops placo's differential-IK step (one QP per step) on a soft frame task, with joint limits
and joint speed limits on (``dt`` = 0.1 s, so a step moves a joint at most ``v_max * 0.1`` rad: without this
step limit placo takes full Gauss-Newton steps and jams joints at their limits). When the first seed does not
converge it restarts from seeded random configurations inside the limits. A returned solution is within the
tolerances (measured with :meth:`RobotModel.fk`, not placo's own error, which lags one step), inside the joint
limits and, by default, free of self-collision.

placo always adds a floating base; it is masked, and the arm joints are located in ``state.q`` by name (the
Panda's finger joints are masked and held open at :data:`~catmanip.robot.model.PANDA_FINGER_OPENING`). One
placo robot and solver is built per (URDF, tcp frame) and cached, so repeated calls cost only the QP steps.
Like :class:`RobotModel`, the cache is not thread-safe.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from catmanip._checks import check_transform
from catmanip.exceptions import IKError, InputError
from catmanip.robot.model import PANDA_FINGER_OPENING, RobotModel

__all__ = ["IKResult", "solve_ik"]

#: placo's integration step, seconds: with speed limits on it bounds each step to ``v_max * dt``.
_DT = 0.1
#: Weight of placo's regularisation task (measured best with the step limit: lowlevel_feasibility.md).
_REGULARIZATION = 1e-4
#: A try stops early when the position error improved by less than this over ``_STALL_WINDOW`` steps.
_STALL_EPS = 1e-7
_STALL_WINDOW = 15


@dataclass(frozen=True)
class IKResult:
    """A solution of :func:`solve_ik`.

    Attributes:
        q: Joint angles, shape (7,), float64, radians (inside the limits).
        position_error: ``|p_fk(q) - p_target|``, metres.
        rotation_error: Angle of ``R_fk(q)^T R_target``, radians.
        iterations: placo steps taken over all tries (restarts included).
    """

    q: np.ndarray
    position_error: float
    rotation_error: float
    iterations: int


class _PlacoIK:
    """A placo robot and solver for one :class:`RobotModel`, reused across calls."""

    def __init__(self, robot: RobotModel) -> None:
        import placo  # local import: placo is only needed here

        if robot.package_dirs:  # placo resolves package:// URIs through ROS_PACKAGE_PATH only
            paths = os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep)
            missing = [d for d in robot.package_dirs if d not in paths]
            if missing:
                os.environ["ROS_PACKAGE_PATH"] = os.pathsep.join([*missing, *[p for p in paths if p]])
        self.wrapper = placo.RobotWrapper(str(robot.urdf_path), placo.Flags.ignore_collisions)
        w = self.wrapper
        placo_joints = list(w.joint_names())
        absent = [n for n in robot.joint_names if n not in placo_joints]
        if absent:
            raise InputError(f"{robot.name}: placo's model of {robot.urdf_path} lacks joints {absent}")
        self.idx = np.array([w.get_joint_offset(n) for n in robot.joint_names], dtype=np.intp)
        for name, lo, hi, v in zip(robot.joint_names, robot.q_min, robot.q_max, robot.v_max, strict=True):
            w.set_joint_limits(name, float(lo), float(hi))
            w.set_velocity_limit(name, float(v))
        self.extra = [n for n in placo_joints if n not in robot.joint_names]  # e.g. Panda fingers

        # The task frame: the tcp itself if placo's model has it, else the frame it is attached to (the
        # Panda's tcp is added by load_panda), with the fixed offset between the two.
        m = robot.model
        tcp_id = m.getFrameId(robot.tcp_frame)
        placo_frames = set(w.frame_names())
        fid = tcp_id
        while m.frames[fid].name not in placo_frames:
            parent = int(m.frames[fid].parentFrame)
            if parent == fid:
                raise InputError(f"{robot.name}: no ancestor of {robot.tcp_frame!r} is in placo's model")
            fid = parent
        self.frame = m.frames[fid].name
        q0 = np.asarray(robot.q_home, dtype=np.float64)
        T_base_tcp = robot.fk(q0)
        T_base_frame = robot.frame_pose(q0, self.frame)
        self.T_frame_tcp = np.linalg.solve(T_base_frame, T_base_tcp)
        self.T_tcp_frame = np.linalg.inv(self.T_frame_tcp)

        self.solver = placo.KinematicsSolver(w)
        s = self.solver
        s.mask_fbase(True)
        for n in self.extra:
            s.mask_dof(n)
        s.enable_joint_limits(True)
        s.enable_velocity_limits(True)
        s.dt = _DT
        self.task = s.add_frame_task(self.frame, np.eye(4))
        self.task.configure(self.frame, "soft", 1.0, 1.0)
        s.add_regularization_task(_REGULARIZATION)

    def set_q(self, q: np.ndarray) -> None:
        w = self.wrapper
        w.state.q[:7] = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]
        w.state.q[self.idx] = q
        for n in self.extra:
            w.set_joint(n, PANDA_FINGER_OPENING)
        w.update_kinematics()

    def get_q(self) -> np.ndarray:
        return np.array(self.wrapper.state.q[self.idx], dtype=np.float64)

    def tcp_pose(self) -> np.ndarray:
        return np.asarray(self.wrapper.get_T_world_frame(self.frame)) @ self.T_frame_tcp


_CACHE: dict[tuple[str, str, str], _PlacoIK] = {}


def _placo_for(robot: RobotModel) -> _PlacoIK:
    key = (str(robot.urdf_path), robot.name, robot.tcp_frame)
    ik = _CACHE.get(key)
    if ik is None:
        ik = _CACHE[key] = _PlacoIK(robot)
    return ik


def _errors(T: np.ndarray, T_target: np.ndarray) -> tuple[float, float]:
    pos = float(np.linalg.norm(T[:3, 3] - T_target[:3, 3]))
    R = T[:3, :3].T @ T_target[:3, :3]
    # angle from both sin and cos: accurate near 0 and near pi
    s = 0.5 * np.linalg.norm([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    c = 0.5 * (np.trace(R) - 1.0)
    return pos, float(np.arctan2(s, c))


def _check_pose(T: object) -> np.ndarray:
    return check_transform(T, "T_base_tcp_target")


def _check_positive(value: object, name: str, integer: bool = False) -> None:
    ok = isinstance(value, int | float | np.integer | np.floating) and not isinstance(value, bool)
    if ok and integer:
        ok = float(value).is_integer()
    if not ok or not np.isfinite(value) or value <= 0:
        kind = "a positive integer" if integer else "a positive number"
        raise InputError(f"{name}: expected {kind}, got {value!r}")


def solve_ik(
    robot: RobotModel,
    T_base_tcp_target: object,
    q_seed: object = None,
    *,
    pos_tol: float = 1e-3,
    rot_tol: float = 1e-2,
    max_iters: int = 200,
    restarts: int = 4,
    seed: int = 0,
    check_collision: bool = True,
) -> IKResult:
    """Joint angles that put the tcp at ``T_base_tcp_target``.

    The first try starts from ``q_seed`` (default ``robot.q_home``); up to ``restarts`` more start from
    random configurations drawn uniformly inside the joint limits with ``numpy.random.default_rng(seed)``, so
    a call is deterministic. Each try runs at most ``max_iters`` placo steps and stops early once within a
    tenth of the tolerances (then accepted at the tolerances) or when it stalls.

    Args:
        robot: The arm (see :func:`~catmanip.robot.model.load_iiwa14`, :func:`~catmanip.robot.model.load_panda`).
        T_base_tcp_target: Target pose of the tcp in the robot's base frame, 4x4, metres.
        q_seed: Start configuration, shape (7,), radians; clipped into the limits.
        pos_tol: Accepted position error, metres.
        rot_tol: Accepted rotation error, radians.
        max_iters: placo steps per try.
        restarts: Random restarts after the first try (0 for none).
        seed: Seed of the restarts.
        check_collision: Reject self-colliding solutions (and keep searching).

    Returns:
        The first accepted solution.

    Raises:
        InputError: Bad pose (shape, NaN, not a rotation), bad ``q_seed`` or bad option.
        IKError: No try reached the tolerances inside the limits without self-collision; the message gives
            the best residuals.
    """
    T_target = _check_pose(T_base_tcp_target)
    q0 = robot.q_home if q_seed is None else robot.check_q(q_seed, "q_seed")
    _check_positive(pos_tol, "pos_tol")
    _check_positive(rot_tol, "rot_tol")
    _check_positive(max_iters, "max_iters", integer=True)
    if isinstance(restarts, bool) or not isinstance(restarts, int | np.integer) or restarts < 0:
        raise InputError(f"restarts: expected a non-negative integer, got {restarts!r}")
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer):
        raise InputError(f"seed: expected an integer, got {seed!r}")

    ik = _placo_for(robot)
    ik.task.T_world_frame = T_target @ ik.T_tcp_frame
    rng = np.random.default_rng(seed)
    q_min, q_max = np.asarray(robot.q_min), np.asarray(robot.q_max)
    total_iters = 0
    best = (np.inf, np.inf)
    reasons = {"not_converged": 0, "in_collision": 0}
    for attempt in range(int(restarts) + 1):
        start = np.clip(q0, q_min, q_max) if attempt == 0 else rng.uniform(q_min, q_max)
        ik.set_q(start)
        history: list[float] = []
        for _ in range(int(max_iters)):
            ik.solver.solve(True)
            ik.wrapper.update_kinematics()
            total_iters += 1
            pos, rot = _errors(ik.tcp_pose(), T_target)
            if pos < 0.1 * pos_tol and rot < 0.1 * rot_tol:
                break
            history.append(pos + 0.1 * rot)
            if len(history) > _STALL_WINDOW and history[-_STALL_WINDOW - 1] - history[-1] < _STALL_EPS:
                break
        q = np.clip(ik.get_q(), q_min, q_max)
        pos, rot = _errors(robot.fk(q), T_target)
        if pos + 0.1 * rot < best[0] + 0.1 * best[1]:
            best = (pos, rot)
        if pos > pos_tol or rot > rot_tol:
            reasons["not_converged"] += 1
            continue
        if check_collision and robot.self_collision(q):
            reasons["in_collision"] += 1
            continue
        return IKResult(q=q, position_error=pos, rotation_error=rot, iterations=total_iters)
    raise IKError(
        f"{robot.name}: no IK solution for the tcp target at {np.round(T_target[:3, 3], 4).tolist()} m "
        f"after {restarts + 1} tries ({reasons['not_converged']} not converged, {reasons['in_collision']} "
        f"self-colliding); best residuals {best[0]:.4g} m and {best[1]:.4g} rad against tolerances "
        f"{pos_tol:g} m and {rot_tol:g} rad. The pose may be out of reach: check T_world_base (the target "
        "must be in the robot's base frame) and the approach direction, or raise restarts / max_iters."
    )
