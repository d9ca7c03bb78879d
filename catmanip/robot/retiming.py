# SPDX-License-Identifier: BSD-3-Clause
"""Retiming: a joint-space polyline to a time-optimal :class:`~catmanip.robot.trajectory.JointTrajectory`.

:func:`retime` densifies the polyline, fits a spline through it and parametrises it with toppra under the
robot's joint speed and acceleration limits, then samples and verifies the result (limits, and collisions
against a :class:`~catmanip.robot.collision.CollisionWorld` when one is given). toppra is imported on the
first call (its import takes about a second).
"""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np

from catmanip.exceptions import InputError, PlanningError
from catmanip.robot.collision import CollisionWorld
from catmanip.robot.model import RobotModel
from catmanip.robot.trajectory import JointTrajectory, sample_times

__all__ = ["retime"]

_SPLINE_BOUNDARY = "natural"


def _densify(W: np.ndarray, max_step: float) -> np.ndarray:
    pts = [W[0]]
    for a, b in itertools.pairwise(W):
        n = max(1, int(np.ceil(np.max(np.abs(b - a)) / max_step)))
        for k in range(1, n + 1):
            pts.append(a + (b - a) * (k / n))
    return np.array(pts)


def retime(
    robot: RobotModel,
    waypoints: object,
    *,
    vel_scale: float = 0.9,
    acc_scale: float = 0.9,
    grid: int = 1000,
    dt: float = 0.01,
    max_step: float = 0.05,
    world: CollisionWorld | None = None,
    check_dt: float | None = None,
) -> JointTrajectory:
    """A time-optimal trajectory along the polyline ``waypoints`` under joint speed/acceleration limits (toppra).

    The polyline is densified (at most ``max_step`` rad per joint per step) so that the cubic spline through it
    stays within a few mrad of the polyline; toppra runs on ``grid`` grid points with the limits scaled by
    ``vel_scale``/``acc_scale`` (headroom: constraints hold only at the grid points). The result is sampled at
    ``dt`` (plus the exact end time) and verified: within ``v_max``/``a_max`` (+5 % on acceleration) and, with
    ``world``, collision-free at every sample (and also at every ``check_dt`` seconds, when given and finer).

    Args:
        robot: Limits come from it.
        waypoints: Shape (K, 7), K >= 2, radians.

    Raises:
        InputError: Bad arguments.
        PlanningError: toppra failed, or the result breaks a limit or collides.
    """
    import toppra as ta
    import toppra.algorithm as algo
    import toppra.constraint as constraint

    W = np.asarray(waypoints, dtype=np.float64)
    if W.ndim != 2 or W.shape[0] < 2 or W.shape[1] != robot.nq or not np.all(np.isfinite(W)):
        raise InputError(f"waypoints: expected finite shape (K>=2, {robot.nq}), got {W.shape}")
    for nm, v in (("vel_scale", vel_scale), ("acc_scale", acc_scale)):
        if not 0 < v <= 1:
            raise InputError(f"{nm}: expected a value in (0, 1], got {v!r}")
    if grid < 10 or not dt > 0:
        raise InputError(f"grid >= 10 and dt > 0 expected, got grid={grid!r}, dt={dt!r}")
    D = _densify(W, max_step)
    seg = np.linalg.norm(np.diff(D, axis=0), axis=1)
    keep = np.r_[True, seg > 1e-12]
    D = D[keep]
    if len(D) < 2:  # start == goal: a zero-length trajectory
        z = np.zeros((1, robot.nq))
        return JointTrajectory(np.zeros(1), W[:1].copy(), z, z.copy(), robot.joint_names)
    s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(D, axis=0), axis=1))]
    s /= s[-1]
    path = ta.SplineInterpolator(s, D, bc_type=_SPLINE_BOUNDARY)
    vmax, amax = robot.v_max * vel_scale, robot.a_max * acc_scale
    cons = [
        constraint.JointVelocityConstraint(np.stack([-vmax, vmax], 1)),
        constraint.JointAccelerationConstraint(np.stack([-amax, amax], 1)),
    ]
    fine = dt if check_dt is None else min(dt, check_dt)
    for attempt in range(3):  # constraints hold at grid points only: refine the grid if samples break them
        g = grid * 2**attempt
        inst = algo.TOPPRA(
            cons,
            path,
            gridpoints=np.linspace(path.path_interval[0], path.path_interval[1], g),
            parametrizer="ParametrizeConstAccel",
        )
        traj = inst.compute_trajectory(0, 0)
        if traj is None:
            raise PlanningError(
                f"retime: toppra found no feasible parametrisation of the {len(W)}-waypoint path ({g} grid points)"
            )
        T = float(traj.duration)
        dense = _sample(traj, T, fine, W, robot.joint_names)
        if _limit_violation(robot, dense) is None:
            break
    msg = _limit_violation(robot, dense)
    if msg is not None:
        raise PlanningError(f"retime: trajectory breaks the limits with {g} grid points: {msg}")
    if world is not None:
        i = world.check_path(dense.q)
        if i is not None:
            raise PlanningError(f"retime: timed trajectory collides at t = {dense.t[i]:.4f} s (sample {i})")
    return dense if fine == dt else _sample(traj, T, dt, W, robot.joint_names)


def _limit_violation(robot: RobotModel, traj: JointTrajectory) -> str | None:
    vr = float(np.max(np.abs(traj.qd) / robot.v_max))
    ar = float(np.max(np.abs(traj.qdd) / robot.a_max))
    if vr > 1.0 + 1e-3 or ar > 1.05:
        return f"max |qd|/v_max {vr:.4f}, max |qdd|/a_max {ar:.4f}"
    if not np.all((traj.q >= robot.q_min - 1e-6) & (traj.q <= robot.q_max + 1e-6)):
        return "leaves the joint position limits"
    return None


def _sample(traj: Any, T: float, dt: float, W: np.ndarray, names: tuple[str, ...] = ()) -> JointTrajectory:
    t = sample_times(T, dt)
    q, qd, qdd = (np.asarray(traj(t, k), dtype=np.float64) for k in range(3))
    q[0], q[-1] = W[0], W[-1]
    qd[0] = qd[-1] = 0.0
    return JointTrajectory(t, q, qd, qdd, names)
