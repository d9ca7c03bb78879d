# SPDX-License-Identifier: BSD-3-Clause
"""Inverse kinematics of the tcp frame with placo, checked against the exact pinocchio/coal model.

:func:`solve_ik` loops placo's differential-IK step (one QP per step) on a soft frame task, with joint limits
and joint speed limits on (``dt`` = 0.1 s, so a step moves a joint at most ``v_max * 0.1`` rad: without this
step limit placo takes full Gauss-Newton steps and jams joints at their limits). When the first seed does not
converge it restarts from seeded random configurations inside the limits. A returned solution is within the
tolerances (measured with :meth:`RobotModel.fk`, not placo's own error, which lags one step), inside the joint
limits and, by default, free of self-collision.

placo always adds a floating base; it is masked, and the arm joints are located in ``state.q`` by name (the
Panda's finger joints are masked and held open at :data:`~catmanip.robot.model.PANDA_FINGER_OPENING`).

State: an :class:`IKSolver` holds one placo robot and solver for one :class:`RobotModel`, so that repeated
solves cost only the QP steps. Each model owns one, built on first use (:attr:`RobotModel.ik_solver
<catmanip.robot.model.RobotModel.ik_solver>`), and :func:`solve_ik` uses it; nothing is shared between models
through this module. Like :class:`RobotModel`, a solver is not thread-safe.

placo finds the meshes of ``package://`` URIs only through ``ROS_PACKAGE_PATH``: instead of setting it, the
solver gives placo the URDF text with every such URI found under :attr:`RobotModel.package_dirs
<catmanip.robot.model.RobotModel.package_dirs>` replaced by the absolute path of the file, so the process
environment is never changed. (URIs not found there are left for placo, which then reads the caller's own
``ROS_PACKAGE_PATH``.)
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from catmanip._checks import check_transform
from catmanip.exceptions import IKError, InputError
from catmanip.robot.model import PANDA_FINGER_OPENING, RobotModel

__all__ = ["IKResult", "IKSolver", "solve_ik"]

#: placo's integration step, seconds: with speed limits on it bounds each step to ``v_max * dt``.
_DT = 0.1
#: Weight of placo's regularisation task (measured best with the step limit: lowlevel_feasibility.md).
_REGULARIZATION = 1e-4
#: A try stops early when the position error improved by less than this over ``_STALL_WINDOW`` steps.
_STALL_EPS = 1e-7
_STALL_WINDOW = 15
#: A ``package://`` URI in a URDF attribute: the path after the scheme is group 1.
_PACKAGE_URI = re.compile(r"package://([^\"'<>\s]+)")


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
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        ok, number = False, math.nan
    else:
        number = float(value)
        ok = number.is_integer() or not integer
    if not ok or not math.isfinite(number) or number <= 0:
        kind = "a positive integer" if integer else "a positive number"
        raise InputError(f"{name}: expected {kind}, got {value!r}")


def _resolved_urdf(robot: RobotModel) -> str:
    """The URDF text with each ``package://`` URI found under ``robot.package_dirs`` replaced by the file's
    absolute path, or ``""`` when there is nothing to replace (placo then reads the file itself)."""
    if not robot.package_dirs:
        return ""
    text = robot.urdf_path.read_text(encoding="utf-8")

    def absolute(match: re.Match[str]) -> str:
        for root in robot.package_dirs:
            candidate = Path(root) / match.group(1)
            if candidate.is_file():
                return str(candidate.resolve())
        return match.group(0)

    resolved = _PACKAGE_URI.sub(absolute, text)
    return resolved if resolved != text else ""


class IKSolver:
    """placo's differential IK for one :class:`RobotModel`: a placo robot and solver built once and reused by
    every :meth:`solve`.

    A model owns one (:attr:`RobotModel.ik_solver <catmanip.robot.model.RobotModel.ik_solver>`, which
    :func:`solve_ik` uses); build another to keep its state apart. ``package://`` URIs are resolved against
    ``robot.package_dirs`` before placo reads the URDF (module docstring); the environment is not changed.
    Not thread-safe.

    Args:
        robot: The arm; its joint limits and speed limits are given to placo.

    Raises:
        InputError: placo's model of the URDF lacks an arm joint or every ancestor frame of the tcp.
    """

    def __init__(self, robot: RobotModel) -> None:
        import placo  # local import: placo is only needed here

        self._robot = robot
        self._wrapper = placo.RobotWrapper(
            str(robot.urdf_path), placo.Flags.ignore_collisions, _resolved_urdf(robot)
        )
        w = self._wrapper
        placo_joints = list(w.joint_names())
        absent = [n for n in robot.joint_names if n not in placo_joints]
        if absent:
            raise InputError(f"{robot.name}: placo's model of {robot.urdf_path} lacks joints {absent}")
        self._idx = np.array([w.get_joint_offset(n) for n in robot.joint_names], dtype=np.intp)
        for name, lo, hi, v in zip(robot.joint_names, robot.q_min, robot.q_max, robot.v_max, strict=True):
            w.set_joint_limits(name, float(lo), float(hi))
            w.set_velocity_limit(name, float(v))
        self._extra = [n for n in placo_joints if n not in robot.joint_names]  # e.g. Panda fingers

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
        self._frame = m.frames[fid].name
        q0 = np.asarray(robot.q_home, dtype=np.float64)
        T_base_tcp = robot.fk(q0)
        T_base_frame = robot.frame_pose(q0, self._frame)
        self._T_frame_tcp = np.linalg.solve(T_base_frame, T_base_tcp)
        self._T_tcp_frame = np.linalg.inv(self._T_frame_tcp)

        self._solver = placo.KinematicsSolver(w)
        s = self._solver
        s.mask_fbase(True)
        for n in self._extra:
            s.mask_dof(n)
        s.enable_joint_limits(True)
        s.enable_velocity_limits(True)
        s.dt = _DT
        self._task = s.add_frame_task(self._frame, np.eye(4))
        self._task.configure(self._frame, "soft", 1.0, 1.0)
        s.add_regularization_task(_REGULARIZATION)

    @property
    def robot(self) -> RobotModel:
        """The model this solver was built for."""
        return self._robot

    def _set_q(self, q: np.ndarray) -> None:
        w = self._wrapper
        w.state.q[:7] = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]
        w.state.q[self._idx] = q
        for n in self._extra:
            w.set_joint(n, PANDA_FINGER_OPENING)
        w.update_kinematics()

    def _get_q(self) -> np.ndarray:
        return np.array(self._wrapper.state.q[self._idx], dtype=np.float64)

    def _tcp_pose(self) -> np.ndarray:
        return np.asarray(self._wrapper.get_T_world_frame(self._frame)) @ self._T_frame_tcp

    def solve(
        self,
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
        """Joint angles that put the tcp at ``T_base_tcp_target``: :func:`solve_ik` on this solver (same
        arguments, result and errors, without the robot)."""
        robot = self._robot
        T_target = _check_pose(T_base_tcp_target)
        q0 = robot.q_home if q_seed is None else robot.check_q(q_seed, "q_seed")
        _check_positive(pos_tol, "pos_tol")
        _check_positive(rot_tol, "rot_tol")
        _check_positive(max_iters, "max_iters", integer=True)
        if isinstance(restarts, bool) or not isinstance(restarts, int | np.integer) or restarts < 0:
            raise InputError(f"restarts: expected a non-negative integer, got {restarts!r}")
        if isinstance(seed, bool) or not isinstance(seed, int | np.integer):
            raise InputError(f"seed: expected an integer, got {seed!r}")

        self._task.T_world_frame = T_target @ self._T_tcp_frame
        rng = np.random.default_rng(seed)
        q_min, q_max = np.asarray(robot.q_min), np.asarray(robot.q_max)
        total_iters = 0
        best = (np.inf, np.inf)
        reasons = {"not_converged": 0, "in_collision": 0}
        for attempt in range(int(restarts) + 1):
            start = np.clip(q0, q_min, q_max) if attempt == 0 else rng.uniform(q_min, q_max)
            self._set_q(start)
            history: list[float] = []
            for _ in range(int(max_iters)):
                self._solver.solve(True)
                self._wrapper.update_kinematics()
                total_iters += 1
                pos, rot = _errors(self._tcp_pose(), T_target)
                if pos < 0.1 * pos_tol and rot < 0.1 * rot_tol:
                    break
                history.append(pos + 0.1 * rot)
                if len(history) > _STALL_WINDOW and history[-_STALL_WINDOW - 1] - history[-1] < _STALL_EPS:
                    break
            q = np.clip(self._get_q(), q_min, q_max)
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
    """Joint angles that put the tcp at ``T_base_tcp_target``, solved with the model's own
    :class:`IKSolver` (:attr:`robot.ik_solver <catmanip.robot.model.RobotModel.ik_solver>`).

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
    return robot.ik_solver.solve(
        T_base_tcp_target,
        q_seed,
        pos_tol=pos_tol,
        rot_tol=rot_tol,
        max_iters=max_iters,
        restarts=restarts,
        seed=seed,
        check_collision=check_collision,
    )
