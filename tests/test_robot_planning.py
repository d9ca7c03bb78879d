# SPDX-License-Identifier: BSD-3-Clause
"""catmanip.robot.planning and catmanip.robot.retiming (on the same obstacle worlds): OMPL and builtin
RRT-Connect with shortcutting, toppra retiming, plan_motion, checks, errors, OMPL's log level."""

from __future__ import annotations

import itertools
import subprocess
import sys
import time

import numpy as np
import pytest

from catmanip.exceptions import InputError, PlanningError
from catmanip.robot.collision import CollisionWorld, Obstacle
from catmanip.robot.planning import PLANNERS, plan_motion, plan_path
from catmanip.robot.retiming import retime
from catmanip.robot.trajectory import JointTrajectory

Q_A = np.array([-0.9, 0.7, 0.0, -1.2, 0.0, 1.0, 0.0])
Q_B = np.array([0.9, 0.7, 0.0, -1.2, 0.0, 1.0, 0.0])


@pytest.fixture(scope="module")
def wall_world(iiwa):
    wall = Obstacle.box((0.3, 0.03, 0.25), Obstacle.at((0.65, 0.0, 0.25)), name="wall")
    return CollisionWorld(iiwa, [wall])


@pytest.mark.parametrize("planner", ["RRTConnect", "builtin"])
def test_straight_line_collides_and_planned_motion_is_free(iiwa, wall_world, planner):
    assert not wall_world.in_collision(Q_A) and not wall_world.in_collision(Q_B)
    line = np.linspace(Q_A, Q_B, 200)
    assert wall_world.check_path(line) is not None
    plan_motion(wall_world, Q_A, Q_B, planner=planner, seed=99)  # warm-up (toppra import)
    times = []
    for seed in range(5):
        t0 = time.perf_counter()
        traj = plan_motion(wall_world, Q_A, Q_B, planner=planner, seed=seed, dt=0.01)
        times.append(1e3 * (time.perf_counter() - t0))
        assert wall_world.check_path(traj.q) is None
    print(
        f"plan_motion {planner} (wall detour, iiwa14, plan + shortcut + retime + 1 ms re-check): "
        f"median {np.median(times):.0f} ms, max {np.max(times):.0f} ms over 5 seeds"
    )
    traj = plan_motion(wall_world, Q_A, Q_B, planner=planner, seed=1, dt=0.001)
    assert isinstance(traj, JointTrajectory)
    assert traj.joint_names == iiwa.joint_names
    np.testing.assert_array_equal(traj.gripper, np.zeros(len(traj.t)))
    assert np.allclose(np.diff(traj.t)[:-1], 0.001)
    assert traj.q.shape == traj.qd.shape == traj.qdd.shape == (len(traj.t), 7)
    assert wall_world.check_path(traj.q) is None  # 1 ms density, exact model (no margin)
    assert np.abs(traj.q[0] - Q_A).max() <= 1e-6 and np.abs(traj.q[-1] - Q_B).max() <= 1e-6
    assert np.abs(traj.qd[0]).max() <= 1e-6 and np.abs(traj.qd[-1]).max() <= 1e-6
    assert np.all(np.abs(traj.qd) <= iiwa.v_max * (1 + 1e-3))
    assert np.all(np.abs(traj.qdd) <= iiwa.a_max * 1.05)
    assert np.all((traj.q >= iiwa.q_min) & (traj.q <= iiwa.q_max))
    # the detour is longer than the blocked straight line (1.8 rad on joint 0)
    assert np.sum(np.linalg.norm(np.diff(traj.q, axis=0), axis=1)) > np.linalg.norm(Q_B - Q_A)


@pytest.mark.parametrize("planner", ["RRTConnect", "builtin"])
def test_plan_path_is_deterministic_per_seed(wall_world, planner):
    a = plan_path(wall_world, Q_A, Q_B, planner=planner, seed=7)
    plan_path(wall_world, Q_B, Q_A, planner=planner, seed=3)  # sampling in between changes nothing
    b = plan_path(wall_world, Q_A, Q_B, planner=planner, seed=7)
    assert a.shape[1] == 7 and len(a) >= 3  # a detour has at least one corner
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(a[0], Q_A)
    np.testing.assert_array_equal(a[-1], Q_B)


@pytest.mark.parametrize("planner", ["RRTConnect", "builtin"])
def test_different_seeds_give_different_raw_paths(wall_world, planner):
    raws = [plan_path(wall_world, Q_A, Q_B, planner=planner, seed=s, shortcut_tries=0) for s in range(4)]
    assert all(len(r) >= 3 for r in raws)
    distinct = {r.tobytes() for r in raws}
    assert len(distinct) >= 3


def test_planner_names(wall_world):
    assert PLANNERS[0] == "RRTConnect" and "builtin" in PLANNERS
    assert {"RRT", "PRM", "KPIECE1", "BKPIECE1", "LBKPIECE1", "RRTstar", "BITstar", "AORRTC"} <= set(PLANNERS)
    with pytest.raises(InputError, match=r"planner: expected one of .*RRTConnect.*builtin.*got 'EST'"):
        plan_path(wall_world, Q_A, Q_B, planner="EST")
    with pytest.raises(InputError, match="planner"):
        plan_motion(wall_world, Q_A, Q_B, planner="rrtconnect")
    for bad in (-1, 1.5, True, "0", 2**32):
        with pytest.raises(InputError, match="seed"):
            plan_path(wall_world, Q_A, Q_B, seed=bad)
    with pytest.raises(InputError, match="shortcut_tries"):
        plan_path(wall_world, Q_A, Q_B, shortcut_tries=-1)


# found within 0.3 s on this problem for every seed tried (0..5); RRT and the RRT* family (single tree in
# 7-D) often find no exact solution even in 2 s, so for them only the budget and the outcome's form are tested
_FAST_OMPL = ("PRM", "KPIECE1", "BKPIECE1", "LBKPIECE1", "PRMstar", "BITstar", "AORRTC")
_SLOW_OMPL = ("RRT", "RRTstar", "InformedRRTstar", "SORRTstar")


def test_planner_groups_cover_ompl_planners():
    assert set(PLANNERS) == {"RRTConnect", "builtin", *_FAST_OMPL, *_SLOW_OMPL}


def _assert_free_detour(iiwa, world, W):
    assert W.shape[1] == 7 and len(W) >= 3
    np.testing.assert_array_equal(W[[0, -1]], np.stack([Q_A, Q_B]))
    dense = np.concatenate([np.linspace(a, b, 50) for a, b in itertools.pairwise(W)])
    assert world.check_path(dense) is None
    assert np.all((W >= iiwa.q_min) & (W <= iiwa.q_max))


@pytest.mark.parametrize("planner", _FAST_OMPL)
def test_other_ompl_planners_find_a_free_detour(iiwa, wall_world, planner):
    t0 = time.perf_counter()
    W = plan_path(wall_world.padded(0.02), Q_A, Q_B, planner=planner, timeout=0.5, seed=1)
    assert time.perf_counter() - t0 < 0.5 + 1.0  # budget plus shortcutting
    _assert_free_detour(iiwa, wall_world, W)


@pytest.mark.parametrize("planner", _SLOW_OMPL)
def test_slow_ompl_planners_keep_the_budget(iiwa, wall_world, planner):
    t0 = time.perf_counter()
    try:
        W = plan_path(wall_world.padded(0.02), Q_A, Q_B, planner=planner, timeout=0.3, seed=1)
    except PlanningError as exc:
        assert f"by {planner} in 0.3 s" in str(exc) and "status: " in str(exc)
    else:
        _assert_free_detour(iiwa, wall_world, W)
    assert time.perf_counter() - t0 < 0.3 + 1.0


def test_plan_path_with_margin_is_free_between_checks(iiwa, wall_world):
    # edges are checked every resolution step only: plan with a margin, re-check densely without one
    padded = CollisionWorld(iiwa, wall_world.obstacles, margin=0.02)
    W = plan_path(padded, Q_A, Q_B, seed=2)
    dense = np.concatenate([np.linspace(a, b, 50) for a, b in itertools.pairwise(W)])
    assert wall_world.check_path(dense) is None


def test_free_straight_line_is_one_segment(iiwa):
    world = CollisionWorld(iiwa, [])
    W = plan_path(world, Q_A, Q_B)
    assert W.shape == (2, 7)


def test_start_in_collision_names_start(iiwa, wall_world):
    blocker = Obstacle("sphere", (0.1,), iiwa.fk(Q_A), name="blocker")
    world = CollisionWorld(iiwa, [blocker])
    with pytest.raises(InputError, match="q_start"):
        plan_path(world, Q_A, Q_B)
    with pytest.raises(InputError, match="q_goal"):
        plan_motion(world, Q_B, Q_A)


def test_goal_outside_limits(wall_world, iiwa):
    q = Q_B.copy()
    q[1] = iiwa.q_max[1] + 0.1
    with pytest.raises(InputError, match=r"q_goal.*limits"):
        plan_path(wall_world, Q_A, q)
    with pytest.raises(InputError):
        plan_path(wall_world, Q_A, np.zeros(6))


def _split_world(iiwa) -> CollisionWorld:
    """The plane y = 0 walled off except a slot around the base below z = 0.6: the elbow cannot cross."""
    obstacles = [
        Obstacle.box((0.93, 0.01, 1.25), Obstacle.at((1.07, 0.0, 0.75)), name="wall_pos_x"),
        Obstacle.box((0.93, 0.01, 1.25), Obstacle.at((-1.07, 0.0, 0.75)), name="wall_neg_x"),
        Obstacle.box((0.14, 0.01, 0.7), Obstacle.at((0.0, 0.0, 1.3)), name="lintel"),
    ]
    return CollisionWorld(iiwa, obstacles)


#: Start and goal on either side of the split world's walls.
_SPLIT_ENDS = (
    np.array([np.pi / 2, 0.7, 0.0, -1.2, 0.0, 1.0, 0.0]),
    np.array([-np.pi / 2, 0.7, 0.0, -1.2, 0.0, 1.0, 0.0]),
)


@pytest.mark.parametrize("planner", ["RRTConnect", "KPIECE1", "builtin"])
def test_impossible_problem_raises_planning_error_in_time(iiwa, planner):
    world = _split_world(iiwa)
    qs, qg = _SPLIT_ENDS
    assert not world.in_collision(qs) and not world.in_collision(qg)
    t0 = time.perf_counter()
    with pytest.raises(PlanningError, match="no collision-free path") as info:
        plan_path(world, qs, qg, planner=planner, timeout=0.2)
    elapsed = time.perf_counter() - t0
    assert 0.2 <= elapsed < 1.0
    msg = str(info.value)
    assert f"by {planner} in 0.2 s" in msg
    assert "status: Timeout" in msg or "status: Approximate solution" in msg
    checks = int(msg.split(" validity checks")[0].rsplit(" ", 1)[1])
    assert checks > 100
    assert "more time" in msg and "enclosed" in msg
    with pytest.raises(PlanningError, match=planner):
        plan_motion(world, qs, qg, planner=planner, timeout=0.05)


def test_deep_overlap_is_reported_despite_cached_gjk_pitfall(iiwa):
    # link 3 is a cylinder of radius 0.07 m on the z axis at q = 0, centre at z = 0.6445 m
    box = Obstacle.box((0.05, 0.05, 0.05), Obstacle.at((0.07 + 0.05 - 0.03, 0.0, 0.6445)), name="bite")
    world = CollisionWorld(iiwa, [box])
    far = CollisionWorld(
        iiwa, [Obstacle.box((0.05, 0.05, 0.05), Obstacle.at((0.07 + 0.05 + 0.01, 0, 0.6445)))]
    )
    hits = 0
    for q1 in np.linspace(-2.5, 2.5, 300):  # joint 1 spins link 3 about its own axis: the overlap stays 3 cm
        q = np.zeros(7)
        q[0] = q1
        assert not far.in_collision(q)
        hits += world.in_collision(q)
    assert hits == 300
    assert any("bite" in b for _, b in world.colliding_pairs(np.zeros(7)))


def test_margin_inflates_obstacles(iiwa):
    box = Obstacle.box((0.05, 0.05, 0.05), Obstacle.at((0.07 + 0.05 + 0.01, 0.0, 0.6445)))
    assert not CollisionWorld(iiwa, [box]).in_collision(np.zeros(7))
    assert CollisionWorld(iiwa, [box], margin=0.02).in_collision(np.zeros(7))


def test_importing_the_planner_leaves_ompl_log_level_alone():
    code = (
        "import ompl.util as ou\n"
        "before = ou.getLogLevel()\n"
        "import catmanip.robot.planning\n"
        "print(before.name, ou.getLogLevel().name)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["LOG_DEBUG", "LOG_DEBUG"]  # the wheel's default, unchanged


def test_a_plan_restores_the_callers_ompl_log_level(iiwa, wall_world):
    import ompl.util as ou

    caller = ou.getLogLevel()
    try:
        for level in (ou.LogLevel.LOG_INFO, ou.LogLevel.LOG_ERROR):
            ou.setLogLevel(level)
            plan_path(wall_world, Q_A, Q_B, seed=1)
            assert ou.getLogLevel() == level
            with pytest.raises(PlanningError):  # restored when the plan fails, too
                plan_path(_split_world(iiwa), *_SPLIT_ENDS, timeout=0.05)
            assert ou.getLogLevel() == level
    finally:
        ou.setLogLevel(caller)


def test_retime_straight_segment_and_inputs(iiwa):
    traj = retime(iiwa, np.stack([Q_A, Q_B]), dt=0.001)
    assert np.abs(traj.q[-1] - Q_B).max() <= 1e-6
    assert np.all(np.abs(traj.qd) <= iiwa.v_max * (1 + 1e-3))
    assert np.all(np.abs(traj.qdd) <= iiwa.a_max * 1.05)
    # joint 0 moves 1.8 rad at <= 0.9 v_max: at least 1.8 / (0.9 * 1.4835) s
    assert traj.duration >= 1.8 / (0.9 * iiwa.v_max[0])
    with pytest.raises(InputError):
        retime(iiwa, Q_A[None, :])
    with pytest.raises(InputError):
        retime(iiwa, np.stack([Q_A, Q_B]), vel_scale=1.5)


def test_retime_detects_collision_of_unchecked_path(iiwa, wall_world):
    with pytest.raises(PlanningError, match="collides"):
        retime(iiwa, np.stack([Q_A, Q_B]), world=wall_world)


def test_obstacle_validation():
    with pytest.raises(InputError):
        Obstacle("cone", (1.0,))
    with pytest.raises(InputError):
        Obstacle("box", (0.1, 0.1))
    with pytest.raises(InputError):
        Obstacle("sphere", (-1.0,))
    cyl = Obstacle("cylinder", (0.1, 0.5))
    assert cyl.size == (0.1, 0.5)
