# SPDX-License-Identifier: BSD-3-Clause
"""catmanip.robot.ik: placo IK of the tcp on the iiwa14 and the Panda; restarts, determinism, failures, input;
a solver per model, and the process environment left alone."""

from __future__ import annotations

import os
import time

import numpy as np
import pytest

from catmanip.exceptions import IKError, InputError
from catmanip.robot import ik as ik_module
from catmanip.robot import load_iiwa14, load_panda
from catmanip.robot.ik import IKResult, IKSolver, solve_ik

POS_CHECK = 1e-3  # m
ROT_CHECK = np.radians(0.5)


def _errors(T: np.ndarray, T_target: np.ndarray) -> tuple[float, float]:
    pos = float(np.linalg.norm(T[:3, 3] - T_target[:3, 3]))
    cos = np.clip(0.5 * (np.trace(T[:3, :3].T @ T_target[:3, :3]) - 1.0), -1.0, 1.0)
    return pos, float(np.arccos(cos))


def _reachable_poses(robot, n: int, seed: int) -> list[np.ndarray]:
    """FK of random in-limit, collision-free configurations."""
    rng = np.random.default_rng(seed)
    poses = []
    while len(poses) < n:
        q = rng.uniform(robot.q_min, robot.q_max)
        if not robot.self_collision(q):
            poses.append(robot.fk(q))
    return poses


def _check_solution(robot, res: IKResult, T_target: np.ndarray) -> None:
    assert isinstance(res, IKResult)
    assert res.q.shape == (7,) and res.q.dtype == np.float64
    pos, rot = _errors(robot.fk(res.q), T_target)
    assert pos <= POS_CHECK and rot <= ROT_CHECK, (pos, rot)
    assert res.position_error == pytest.approx(pos, abs=1e-9)
    assert res.rotation_error == pytest.approx(rot, abs=1e-6)
    assert robot.in_limits(res.q)
    assert not robot.self_collision(res.q)
    assert res.iterations >= 1


def test_iiwa_random_reachable_poses(iiwa):
    poses = _reachable_poses(iiwa, 30, seed=7)
    solve_ik(iiwa, poses[0])  # builds the model's placo solver outside the timing
    t0 = time.perf_counter()
    results = [solve_ik(iiwa, T) for T in poses]
    ms = 1e3 * (time.perf_counter() - t0) / len(poses)
    for T, res in zip(poses, results, strict=True):
        _check_solution(iiwa, res, T)
    print(f"iiwa14: {ms:.2f} ms per solve over {len(poses)} random reachable poses")


def test_iiwa_seeded_determinism(iiwa):
    T = _reachable_poses(iiwa, 1, seed=11)[0]
    far_seed = np.clip(-np.asarray(iiwa.q_home) + 2.5, iiwa.q_min, iiwa.q_max)
    a = solve_ik(iiwa, T, far_seed, seed=3)
    solve_ik(iiwa, _reachable_poses(iiwa, 1, seed=12)[0])  # something else in between: state must not leak
    b = solve_ik(iiwa, T, far_seed, seed=3)
    np.testing.assert_array_equal(a.q, b.q)
    assert a.iterations == b.iterations


def test_iiwa_restarts_recover_when_the_first_seed_fails(iiwa):
    """A pose the home seed alone does not solve (found by search); the seeded random restarts do."""
    q = np.array([-2.211, 0.947, -1.305, -1.296, 2.154, 0.27, -0.095])
    assert not iiwa.self_collision(q)
    T = iiwa.fk(q)
    with pytest.raises(IKError, match="1 tries"):
        solve_ik(iiwa, T, restarts=0)
    res = solve_ik(iiwa, T, restarts=4)
    _check_solution(iiwa, res, T)
    assert res.iterations > 15  # the failed first try's steps are counted too


def test_iiwa_q_seed_near_solution_converges_fast(iiwa):
    rng = np.random.default_rng(5)
    while True:
        q = rng.uniform(iiwa.q_min * 0.8, iiwa.q_max * 0.8)
        if not iiwa.self_collision(q):
            break
    T = iiwa.fk(q)
    res = solve_ik(iiwa, T, q + 0.05)
    _check_solution(iiwa, res, T)
    assert res.iterations < 30


def test_iiwa_unreachable_pose_raises_ik_error(iiwa):
    T = np.eye(4)
    T[:3, 3] = [2.0, 0.0, 0.5]  # 2 m away: the arm reaches about 1.3 m
    with pytest.raises(IKError) as info:
        solve_ik(iiwa, T)
    msg = str(info.value)
    assert "best residuals" in msg and "T_world_base" in msg and "out of reach" in msg


def test_collision_check_can_be_turned_off(iiwa):
    T = _reachable_poses(iiwa, 1, seed=31)[0]
    res = solve_ik(iiwa, T, check_collision=False)
    pos, rot = _errors(iiwa.fk(res.q), T)
    assert pos <= POS_CHECK and rot <= ROT_CHECK and iiwa.in_limits(res.q)


@pytest.mark.parametrize(
    "pose",
    [
        np.eye(3),  # wrong shape
        np.full((4, 4), np.nan),
        np.diag([1.0, 1.0, -1.0, 1.0]),  # det -1
        np.diag([2.0, 1.0, 1.0, 1.0]),  # not orthonormal
        np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [1, 0, 0, 1]], float),  # bad last row
        "not a pose",
    ],
)
def test_bad_pose_raises_input_error(iiwa, pose):
    with pytest.raises(InputError, match="T_base_tcp_target"):
        solve_ik(iiwa, pose)


def test_bad_options_raise_input_error(iiwa):
    T = iiwa.fk(iiwa.q_home)
    with pytest.raises(InputError, match="q_seed"):
        solve_ik(iiwa, T, np.zeros(6))
    with pytest.raises(InputError, match="q_seed"):
        solve_ik(iiwa, T, np.full(7, np.nan))
    with pytest.raises(InputError, match="pos_tol"):
        solve_ik(iiwa, T, pos_tol=0.0)
    with pytest.raises(InputError, match="rot_tol"):
        solve_ik(iiwa, T, rot_tol=-1.0)
    with pytest.raises(InputError, match="max_iters"):
        solve_ik(iiwa, T, max_iters=2.5)
    with pytest.raises(InputError, match="restarts"):
        solve_ik(iiwa, T, restarts=-1)
    with pytest.raises(InputError, match="seed"):
        solve_ik(iiwa, T, seed="a")


def test_panda_reachable_poses(panda):
    poses = _reachable_poses(panda, 5, seed=3)
    solve_ik(panda, poses[0])
    t0 = time.perf_counter()
    results = [solve_ik(panda, T, restarts=8) for T in poses]
    ms = 1e3 * (time.perf_counter() - t0) / len(poses)
    for T, res in zip(poses, results, strict=True):
        _check_solution(panda, res, T)
    print(f"panda: {ms:.2f} ms per solve over {len(poses)} random reachable poses")


def test_panda_unreachable_pose_raises_ik_error(panda):
    T = np.eye(4)
    T[:3, 3] = [2.0, 0.0, 0.5]
    with pytest.raises(IKError, match="best residuals"):
        solve_ik(panda, T, restarts=1)


def test_ik_leaves_the_process_environment_alone(panda, monkeypatch):
    # placo finds package:// meshes through ROS_PACKAGE_PATH only; the Panda's URDF has them, and its IK must
    # work without that variable and without setting it
    assert "package://" in panda.urdf_path.read_text(encoding="utf-8")
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    before = dict(os.environ)
    for robot in (load_panda(), load_iiwa14()):  # fresh models: their solvers are built here
        T = _reachable_poses(robot, 1, seed=5)[0]
        _check_solution(robot, solve_ik(robot, T, restarts=8), T)
        assert dict(os.environ) == before, robot.name


def test_each_model_owns_its_solver():
    a, b = load_iiwa14(), load_iiwa14()
    assert a.ik_solver is a.ik_solver and a.ik_solver.robot is a
    assert b.ik_solver is not a.ik_solver and b.ik_solver.robot is b
    # nothing kept at module level that two models could share
    shared = [
        k for k, v in vars(ik_module).items() if not k.startswith("__") and isinstance(v, dict | list | set)
    ]
    assert shared == []
    T = _reachable_poses(a, 1, seed=13)[0]
    far_seed = np.clip(-np.asarray(a.q_home) + 2.5, a.q_min, a.q_max)
    ra = solve_ik(a, T, far_seed, seed=3)
    rb = solve_ik(b, T, far_seed, seed=3)
    own = IKSolver(a).solve(T, far_seed, seed=3)  # a solver the caller owns gives the same answer
    for r in (rb, own):
        np.testing.assert_array_equal(r.q, ra.q)
        assert r.iterations == ra.iterations
