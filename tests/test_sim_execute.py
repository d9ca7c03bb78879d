# SPDX-License-Identifier: BSD-3-Clause
"""Executing joint trajectories in the MuJoCo world: grasp, carry, release, contacts, frames, input checks."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest

from catmanip import tasks
from catmanip.exceptions import InputError
from catmanip.io.camera import CameraIntrinsics
from catmanip.io.recording import RecordingWriter, open_recording
from catmanip.robot.model import RobotModel, load_panda
from catmanip.sim.execute import build_world, execute, execute_trajectory, judge, robot_bodies
from catmanip.sim.families import make_bottle, make_box, make_cup
from catmanip.sim.types import KinematicBody, KinematicGeom
from catmanip.sim.world import World
from catmanip.testing import planar_pose
from catmanip.testing.arm import base_pose, top_down, waypoint_trajectory

BOX = {"sx": 0.05, "sy": 0.07, "sz": 0.06}
BOX_XY = np.array([0.0, 0.1])
PLACE_XY = np.array([0.2, 0.1])
#: tcp height at the grasp: 1.5 cm below the box top.
GRASP_Z = BOX["sz"] - 0.015


def _base() -> np.ndarray:
    return base_pose()


_top_down = top_down


def _trajectory(
    robot: RobotModel, waypoints: list[np.ndarray], durations: list[float], grips: list[int]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return waypoint_trajectory(robot, waypoints, durations, grips)


def _pick_and_place(robot: RobotModel, grasp_xy: np.ndarray = BOX_XY, place_height: float = 0.0):
    """Pick the box at ``grasp_xy``, put it down at PLACE_XY with its bottom ``place_height`` + 3 mm up."""
    up = GRASP_Z + 0.1 + place_height
    waypoints = [
        _top_down(grasp_xy, up),  # above the box
        _top_down(grasp_xy, GRASP_Z),  # at the grasp
        _top_down(grasp_xy, GRASP_Z),  # close
        _top_down(grasp_xy, up),  # lifted 10 cm
        _top_down(PLACE_XY, up),  # above the place point, 20 cm away
        _top_down(PLACE_XY, GRASP_Z + place_height + 0.003),  # placed (3 mm above its support)
        _top_down(PLACE_XY, GRASP_Z + place_height + 0.003),  # open
        _top_down(PLACE_XY, up),  # retreat
    ]
    durations = [1.0, 0.2, 0.8, 1.0, 0.8, 0.2, 0.8]
    grips = [0, 0, 1, 1, 1, 1, 0, 0]
    return _trajectory(robot, waypoints, durations, grips)


@pytest.fixture(scope="module")
def pick_place(iiwa):
    return _pick_and_place(iiwa)


def _box():
    return make_box("box", BOX, (200, 40, 40))


def test_iiwa_pick_and_place(iiwa, pick_place):
    t, q, g = pick_place
    with build_world([_box()], [planar_pose(*BOX_XY)], iiwa, _base(), q[0]) as world:
        res = execute_trajectory(world, iiwa, _base(), t, q, g)
    T = res.final_poses["box"]
    assert np.linalg.norm(T[:2, 3] - PLACE_XY) < 0.01
    assert abs(T[2, 3]) < 2e-3  # resting on the table
    assert T[2, 2] > math.cos(math.radians(3.0))  # upright
    assert res.grasped == "box"
    assert res.grasp_time == pytest.approx(1.01, abs=1e-6)  # the first closed sample
    assert res.release_time == pytest.approx(3.81, abs=1e-6)  # on arrival at the place pose
    assert res.held_at_end is None
    assert res.settled
    assert res.touched == ()
    assert res.max_penetration == 0.0
    assert res.duration >= t[-1] - t[0]
    # Carried: 10 cm up while held.
    held = (res.trace_t > 2.1) & (res.trace_t < 3.0)
    assert np.all(res.trace_positions["box"][held, 2] > 0.09)


def test_close_on_nothing(iiwa):
    t, q, g = _pick_and_place(iiwa)
    elsewhere = np.array([-0.2, 0.1])
    with build_world([_box()], [planar_pose(*elsewhere)], iiwa, _base(), q[0]) as world:
        res = execute_trajectory(world, iiwa, _base(), t, q, g, settle_time=0.2)
    assert res.grasped is None
    assert len(res.events) == 1 and res.events[0].obj is None
    assert np.linalg.norm(res.final_poses["box"][:3, 3] - [*elsewhere, 0.0]) < 2e-3


def test_sweep_pushes_object(iiwa):
    z = 0.03
    waypoints = [_top_down(np.array([-0.2, 0.1]), z), _top_down(np.array([0.15, 0.1]), z)]
    t, q, g = _trajectory(iiwa, waypoints, [1.5], [0, 0])
    with build_world([_box()], [planar_pose(*BOX_XY)], iiwa, _base(), q[0]) as world:
        res = execute_trajectory(world, iiwa, _base(), t, q, g, settle_time=0.5)
    moved = np.linalg.norm(res.final_poses["box"][:2, 3] - BOX_XY)
    assert moved > 0.02
    assert res.touched == ("box",)
    assert res.max_penetration > 0.0
    assert res.grasped is None


@pytest.mark.parametrize("grasp", ["weld", "friction"])
def test_panda_picks_and_lifts(grasp):
    panda = load_panda()
    up = GRASP_Z + 0.1
    waypoints = [
        _top_down(BOX_XY, GRASP_Z + 0.05),
        _top_down(BOX_XY, GRASP_Z),
        _top_down(BOX_XY, GRASP_Z),
        _top_down(BOX_XY, up),
    ]
    t, q, g = _trajectory(panda, waypoints, [0.5, 0.1, 0.5], [0, 0, 1, 1])
    with build_world([_box()], [planar_pose(*BOX_XY)], panda, _base(), q[0], grasp=grasp) as world:
        res = execute_trajectory(world, panda, _base(), t, q, g, settle_time=0.0)
        poses = world.kinematic_poses()
        opening = world.gripper_opening() if grasp == "friction" else None
    if grasp == "weld":
        # The fingers closed on the 5 cm box from their 8 cm opening (pad centres 3 cm closer).
        T_tcp_world = np.linalg.inv(poses["robot/tcp"])
        left, right = (
            (T_tcp_world @ poses[f"robot/panda_{side}finger_0"])[:3, 3] for side in ("left", "right")
        )
        open_poses = {b.name: b.T_world_body for b in robot_bodies(panda, _base(), q[-1])}
        T0 = np.linalg.inv(open_poses["robot/tcp"])
        left0, right0 = (
            (T0 @ open_poses[f"robot/panda_{side}finger_0"])[:3, 3] for side in ("left", "right")
        )
        closed, opened = abs(left[0] - right[0]), abs(left0[0] - right0[0])
        assert opened - closed == pytest.approx(0.08 - BOX["sx"], abs=1e-3)
        assert res.grasp_mode == "weld"
    else:
        # The fingers stopped on the 5 cm box (pads pressed in by under 1.5 mm each at 40 N).
        assert opening == pytest.approx(BOX["sx"], abs=3e-3)
        assert res.grasp_mode == "friction"
        assert res.events[0].outcome == "held" and res.events[0].slip_m < 5e-3
    assert res.grasped == "box"
    assert res.held_at_end == "box"
    assert res.release_time is None
    assert res.final_poses["box"][2, 3] > 0.05 + res.trace_positions["box"][0, 2]


def test_frames_written(iiwa, tmp_path):
    waypoints = [_top_down(BOX_XY, GRASP_Z + 0.1), _top_down(BOX_XY, GRASP_Z + 0.05)]
    t, q, g = _trajectory(iiwa, waypoints, [0.6], [0, 0])
    k = CameraIntrinsics(width=160, height=120, fx=150.0, fy=150.0, cx=79.5, cy=59.5)
    with build_world([_box()], [planar_pose(*BOX_XY)], iiwa, _base(), q[0], intrinsics=k) as world:
        writer = RecordingWriter(tmp_path / "rec", k, world.T_world_camera)
        res = execute_trajectory(
            world, iiwa, _base(), t, q, g, settle_time=0.3, writer=writer, frame_period=0.1
        )
        writer.close()
    assert res.duration == pytest.approx(0.9, abs=0.005)
    assert abs(res.num_frames - res.duration / 0.1) <= 1
    rec = open_recording(tmp_path / "rec")
    assert rec.num_frames == res.num_frames
    mask = rec.mask(0)
    assert res.robot_mask_value == 3
    assert np.count_nonzero(mask == 2) > 20  # the box
    assert np.count_nonzero(mask == res.robot_mask_value) > 20  # the robot
    assert rec.frame(0).depth.max() > 0


@dataclass
class _Traj:
    t: np.ndarray
    q: np.ndarray
    gripper: np.ndarray


def test_stacking_judged_on_physics(iiwa):
    """The box is stacked on a larger box through a trajectory object; judged after it settled."""
    target = make_box("base_box", {"sx": 0.1, "sy": 0.1, "sz": 0.04}, (40, 40, 200))
    t, q, g = _pick_and_place(iiwa, place_height=0.04)
    box = _box()
    with build_world(
        [box, target], [planar_pose(*BOX_XY), planar_pose(*PLACE_XY)], iiwa, _base(), q[0]
    ) as world:
        res = execute(world, iiwa, _base(), _Traj(t, q, g))
    assert res.grasped == "box" and res.held_at_end is None and res.settled
    outcome = judge("stack_small_on_large", res, box, target)
    assert outcome.success
    assert outcome.metrics["distance"] < 0.01
    assert res.final_poses["box"][2, 3] == pytest.approx(0.04, abs=2e-3)


def _between(A: np.ndarray, B: np.ndarray, n: int) -> list[np.ndarray]:
    """n poses from A (excluded) to B (included): linear positions, slerped rotations."""
    from scipy.spatial.transform import Rotation, Slerp

    slerp = Slerp([0.0, 1.0], Rotation.from_matrix([A[:3, :3], B[:3, :3]]))
    out = []
    for s in np.linspace(0.0, 1.0, n + 1)[1:]:
        T = np.eye(4)
        T[:3, :3] = slerp(s).as_matrix()
        T[:3, 3] = (1 - s) * A[:3, 3] + s * B[:3, 3]
        out.append(T)
    return out


def test_pour_judged_while_held(iiwa):
    """A side grasp of a bottle (approach -y, from the robot's side), carried to the pouring keypose."""
    bottle = make_bottle(
        "bottle",
        {
            "body_radius": 0.03,
            "body_height": 0.12,
            "shoulder_height": 0.03,
            "neck_radius": 0.012,
            "neck_height": 0.03,
        },
        (40, 160, 40),
    )
    cup = make_cup(
        "cup",
        {
            "outer_radius": 0.045,
            "height": 0.09,
            "wall_thickness": 0.005,
            "bottom_thickness": 0.008,
            "handle_radius": 0.03,
            "handle_thickness": 0.008,
            "handle": 0,
        },
        (40, 40, 200),
    )
    T_bottle, T_cup = planar_pose(-0.12, -0.1), planar_pose(0.12, -0.1)
    grasp = np.eye(4)
    grasp[:3, :3] = np.column_stack([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
    grasp[:3, 3] = T_bottle[:3, 3] + [0.0, 0.0, 0.06]
    pre = grasp.copy()
    pre[1, 3] += 0.10
    lift = grasp.copy()
    lift[2, 3] += 0.15
    key = tasks.place_pose("pour", bottle.params, bottle.keypoints, T_bottle, cup.params, cup.height, T_cup)
    H = key @ np.linalg.inv(np.linalg.inv(grasp) @ T_bottle)  # the tcp at the keypose
    above = H.copy()
    above[2, 3] += 0.10
    # Cartesian steps while carrying: one joint-space line from lift to above would sweep the arm
    # through the cup (the IK solutions are far apart).
    carry = _between(lift, above, 24)
    waypoints = [pre, grasp, grasp, lift, *carry, H, H]
    t, q, g = _trajectory(
        iiwa, waypoints, [1.0, 0.2, 0.8, *[0.0625] * 24, 0.8, 0.3], [0, 0, 1, 1, *[1] * 24, 1, 1]
    )
    with build_world([bottle, cup], [T_bottle, T_cup], iiwa, _base(), q[0]) as world:
        res = execute_trajectory(world, iiwa, _base(), t, q, g, settle_time=0.3)
    assert res.grasped == "bottle" and res.held_at_end == "bottle"
    assert res.touched == ()
    outcome = judge("pour", res, bottle, cup)
    assert outcome.success
    assert outcome.metrics["opening_offset"] < 0.005
    assert np.linalg.norm(res.final_poses["cup"][:3, 3] - T_cup[:3, 3]) < 1e-3


def test_bad_input(iiwa, pick_place):
    t, q, g = pick_place
    with build_world([_box()], [planar_pose(*BOX_XY)], iiwa, _base(), q[0]) as world:
        with pytest.raises(InputError, match="q: expected shape"):
            execute_trajectory(world, iiwa, _base(), t, q[:, :6], g)
        with pytest.raises(InputError, match="gripper: expected shape"):
            execute_trajectory(world, iiwa, _base(), t, q, g[:-1])
        bad = q.copy()
        bad[3, 2] = np.nan
        with pytest.raises(InputError, match="finite"):
            execute_trajectory(world, iiwa, _base(), t, bad, g)
        with pytest.raises(InputError, match="non-decreasing"):
            execute_trajectory(world, iiwa, _base(), t[::-1], q, g)
        bad = q.copy()
        bad[5, 1] = iiwa.q_max[1] + 1e-3
        with pytest.raises(InputError, match="outside the iiwa14 limits"):
            execute_trajectory(world, iiwa, _base(), t, bad, g)
        with pytest.raises(InputError, match="numeric"):
            execute_trajectory(world, iiwa, _base(), t.astype(str), q, g)
        with pytest.raises(InputError, match=r"\[0, 1\]"):
            execute_trajectory(world, iiwa, _base(), t, q, 2 * g)
        with pytest.raises(InputError, match="frame_period"):
            execute_trajectory(world, iiwa, _base(), t, q, g, frame_period=0.0)
    with (
        World([_box()], [planar_pose(*BOX_XY)]) as bare,
        pytest.raises(InputError, match="kinematic bodies"),
    ):
        execute_trajectory(bare, iiwa, _base(), t, q, g)
    bodies = robot_bodies(iiwa, _base())
    assert len(bodies) == len(iiwa.collision_model.geometryObjects) + 1
    assert bodies[-1].weldable and bodies[-1].geoms == ()
    with pytest.raises(InputError, match="unique"):
        World([_box()], [planar_pose(*BOX_XY)], kinematic_bodies=[bodies[0], bodies[0]])
    with pytest.raises(InputError, match="positive sizes"):
        World(
            [_box()],
            [planar_pose(*BOX_XY)],
            kinematic_bodies=[KinematicBody("k", (KinematicGeom("box", (1.0,)),))],
        )
    with build_world([_box()], [planar_pose(*BOX_XY)], iiwa, _base(), q[0]) as world:
        with pytest.raises(InputError, match="joint_names"):
            execute(world, iiwa, _base(), _Named(t, q, g, tuple(reversed(iiwa.joint_names))))
        with pytest.raises(InputError, match="unknown kinematic body"):
            world.set_kinematic_poses(["nope"], np.eye(4)[None])


@dataclass
class _Named(_Traj):
    joint_names: tuple[str, ...]
