# SPDX-License-Identifier: BSD-3-Clause
"""Arm trajectories for the execution tests: a fixed base beside the table, top-down tcp poses and IK through
waypoints (tests and benchmarks only)."""

from __future__ import annotations

import math

import numpy as np

from catmanip.robot.ik import solve_ik
from catmanip.robot.model import RobotModel
from catmanip.testing import planar_pose

__all__ = ["Q_SEED", "base_pose", "top_down", "waypoint_trajectory"]

#: IK seed of the first waypoint: the arm reaching forward and down.
Q_SEED = np.array([0.0, 0.5, 0.0, -1.5, 0.0, 1.2, 0.0])


def base_pose() -> np.ndarray:
    """The robot base at (0, 0.55, 0), turned -90 deg about z (facing -y, toward the table centre)."""
    T = np.eye(4)
    T[:3, 3] = [0.0, 0.55, 0.0]
    return T @ planar_pose(yaw=-math.pi / 2)


def top_down(xy: np.ndarray, z: float) -> np.ndarray:
    """tcp pose: z = world -z (approach downward), x = world x (the closing axis), origin at (x, y, z)."""
    T = np.eye(4)
    T[:3, :3] = np.column_stack([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])
    T[:3, 3] = [xy[0], xy[1], z]
    return T


def waypoint_trajectory(
    robot: RobotModel, waypoints: list[np.ndarray], durations: list[float], grips: list[int],
    T_world_base: np.ndarray | None = None, *, max_tcp_speed: float = 1.0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
    """IK at each world tcp waypoint (seeded from the previous), linear joint interpolation at 10 ms.

    The gripper command of waypoint i holds over the segment that ends at it. The trajectory is checked to
    be one a real arm could follow: no IK branch jump whips the tcp faster than ``max_tcp_speed`` m/s
    (physical grasps fling what they hold at such speeds; welds do not).

    Returns:
        ``(t, q, gripper)``: (M,) seconds, (M, 7) radians, (M,) commands.

    Raises:
        AssertionError: the tcp would move faster than ``max_tcp_speed``.
    """
    T_base_world = np.linalg.inv(base_pose() if T_world_base is None else T_world_base)
    qs, q = [], Q_SEED
    for T in waypoints:
        q = solve_ik(robot, T_base_world @ T, q_seed=q).q
        qs.append(q)
    t, Q, G = [0.0], [qs[0]], [grips[0]]
    for i in range(1, len(qs)):
        n = max(1, round(durations[i - 1] / 0.01))
        for k in range(1, n + 1):
            w = k / n
            t.append(t[-1] + 0.01)
            Q.append((1 - w) * qs[i - 1] + w * qs[i])
            G.append(grips[i])
    ta, qa = np.array(t), np.array(Q)
    tcp = np.array([robot.fk(qq)[:3, 3] for qq in qa])
    speed = float(np.max(np.linalg.norm(np.diff(tcp, axis=0), axis=1) / np.diff(ta))) if len(ta) > 1 else 0.0
    assert speed < max_tcp_speed, f"the tcp would move at {speed:.2f} m/s; add waypoints"
    return ta, qa, np.array(G, dtype=np.float64)
