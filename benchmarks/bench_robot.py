#!/usr/bin/env python3
# SPDX-License-Identifier: BSD-3-Clause
"""Robot chain benchmark: IK + planning + retiming + dense check per motion, against the stock OMPL recipe;
collision and limit audit of every timed trajectory; task execution in simulation with truth keyposes.

Part 1, motions (one core, see ``_one_core.py``). ``--problems`` random reachable pick-and-place problems
(100; 6 with ``--quick``), seeded. Each is an observed-like scene: the table as a box, 3 to 6 obstacles
(convex hulls of random boxes and cylinders standing on it, as
:func:`~catmanip.robot.obstacles.scene_obstacles` makes them), the box to pick and the box to place it
on, with the iiwa14 at :data:`~catmanip.robot.task_plan.DEFAULT_T_WORLD_BASE`. Two motions per problem:

- pick: from ``q_home`` to the pre-grasp 8 cm above a top-down grasp of the box (the box is an obstacle);
- place: from the pre-grasp to 8 cm above the place pose on the target box, carrying the picked box
  (attached to the tcp, the target an obstacle).

Each motion is timed for two methods, interleaved, from the same IK goal and the same collision world:

- catmanip: ``solve_ik`` of the goal (checked collision-free, several seeds) then ``plan_motion``
  (OMPL RRTConnect seeded, 2 cm planning margin, shortcutting, vertex reduction, toppra with limits
  scaled by 0.9, sampling at 10 ms and the dense re-check every 1 ms);
- stock recipe (the peer): the same IK, then OMPL ``SimpleSetup`` RRTConnect on the same validity checker and
  resolution, ``simplifySolution()``, the path densified to 0.05 rad, toppra on 1000 grid points with the
  full limits and ``ParametrizeConstAccel``, sampled at 10 ms and re-checked every 1 ms
  (``shared/notes/lowlevel_feasibility.md``, section 6).

A problem counts only when the IK goals of both motions exist (reachable). Every returned trajectory is
then audited independently: its configuration every 0.5 ms (linear between its 10 ms samples) is checked
with the exhaustive narrow phase (every pair, no broad phase) against the exact world (no margin), and its
samples against the joint position, speed (1 + 1e-3) and acceleration (1.05) limits. Target: catmanip's median per motion <= 150 ms; zero collisions and zero limit violations.

Part 2, execution (not pinned). ``--scenes`` simulated test scenes per task (20; 1 with ``--quick``),
generated with ``write_item(task, "test", seed, i)``, for the iiwa14 and the Panda (``--robot``); each is
planned from its first frame with the truth keyposes (:func:`~catmanip.pipeline.plan_recording`) and the same
plan is executed in MuJoCo twice, side by side (:func:`~catmanip.sim.run_plan.execute_plan`): with friction
grasps (the physical gripper of :mod:`catmanip.sim.gripper`, the default) and with welds (the object glued
to the tcp at the close, the peer). A scene whose keyposes have no IK solution (or whose tool the first frame does not show) is unreachable (counted
apart); a reachable scene succeeds when the planned tool was grasped and the task's criterion holds on the
final physical state. Targets: friction grasps >= 95 % of the reachable scenes on each task, each robot; the
whole executed task (grasp, carry, place, settle) with friction <= 2x the weld's time (median ratio).
"""

from __future__ import annotations

from _one_core import PINNED as _PINNED  # first: restricts the process to one core

# isort: split
import argparse
import math
import statistics
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

warnings.simplefilter("ignore", DeprecationWarning)

from catmanip.exceptions import IKError, InputError, PlanningError  # noqa: E402
from catmanip.robot import load_iiwa14, plan_motion, solve_ik  # noqa: E402
from catmanip.robot.collision import Attachment, CollisionWorld, Obstacle  # noqa: E402
from catmanip.robot.task_plan import DEFAULT_T_WORLD_BASE  # noqa: E402
from catmanip.robot.trajectory import JointTrajectory  # noqa: E402
from catmanip.tasks import TASKS  # noqa: E402

MOTION_TARGET_MS = 150.0
SUCCESS_TARGET = 0.95
TIME_RATIO_TARGET = 2.0
MODES = ("weld", "friction")
APPROACH = 0.08


def _box_corners(half: np.ndarray) -> np.ndarray:
    s = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=np.float64)
    return s * half


def _cylinder_points(r: float, h: float, n: int = 16) -> np.ndarray:
    a = np.linspace(0, 2 * math.pi, n, endpoint=False)
    ring = np.c_[r * np.cos(a), r * np.sin(a)]
    return np.vstack([np.c_[ring, np.zeros(n)], np.c_[ring, np.full(n, h)]])


def _pose(yaw: float, xyz: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    c, s = math.cos(yaw), math.sin(yaw)
    T[:2, :2] = [[c, -s], [s, c]]
    T[:3, 3] = xyz
    return T


class Problem:
    """A random table scene with a box to pick and a box to place it on (world frame)."""

    def __init__(self, rng: np.random.Generator) -> None:
        self.table = Obstacle.box((0.6, 0.4, 0.02), _pose(0.0, np.array([0.0, 0.0, -0.02])), name="table")
        placed: list[tuple[np.ndarray, float]] = []

        def spot(radius: float) -> np.ndarray:
            for _ in range(200):
                p = np.array([rng.uniform(-0.35, 0.35), rng.uniform(-0.22, 0.22)])
                if all(np.linalg.norm(p - q) > radius + r + 0.04 for q, r in placed):
                    placed.append((p, radius))
                    return p
            raise RuntimeError("no room")

        self.tool_half = np.array(
            [rng.uniform(0.02, 0.035), rng.uniform(0.02, 0.035), rng.uniform(0.025, 0.05)]
        )
        self.target_half = np.array(
            [rng.uniform(0.05, 0.08), rng.uniform(0.05, 0.08), rng.uniform(0.02, 0.06)]
        )
        p = spot(0.06)
        self.T_tool = _pose(rng.uniform(-math.pi, math.pi), np.r_[p, 0.0])
        p = spot(0.11)
        self.T_target = _pose(rng.uniform(-math.pi, math.pi), np.r_[p, 0.0])
        self.others = []
        for k in range(int(rng.integers(3, 7))):
            if rng.random() < 0.5:
                half = np.array([rng.uniform(0.02, 0.06), rng.uniform(0.02, 0.06), rng.uniform(0.03, 0.12)])
                pts = _box_corners(half) + [0, 0, half[2]]
                radius = float(np.linalg.norm(half[:2]))
            else:
                r, h = rng.uniform(0.025, 0.05), rng.uniform(0.05, 0.2)
                pts = _cylinder_points(r, h)
                radius = r
            T = _pose(rng.uniform(-math.pi, math.pi), np.r_[spot(radius), 0.0])
            self.others.append(Obstacle.hull(pts, T, name=f"obstacle_{k}"))
        self.tool = Obstacle.hull(
            _box_corners(self.tool_half) + [0, 0, self.tool_half[2]], self.T_tool, "tool"
        )
        self.target = Obstacle.hull(
            _box_corners(self.target_half) + [0, 0, self.target_half[2]], self.T_target, "target"
        )

    def grasp(self) -> np.ndarray:
        """Top-down, closing across the narrower side, 1.5 cm below the top."""
        R = self.T_tool[:3, :3]
        x = R[:, 1] if self.tool_half[1] <= self.tool_half[0] else R[:, 0]
        z = np.array([0.0, 0.0, -1.0])
        T = np.eye(4)
        T[:3, :3] = np.column_stack([x, np.cross(z, x), z])
        T[:3, 3] = self.T_tool[:3, 3] + [0, 0, max(self.tool_half[2], 2 * self.tool_half[2] - 0.015)]
        return T

    def place(self, T_tcp_tool: np.ndarray) -> np.ndarray:
        """The tcp pose that puts the tool on the target's centre (yaw of the target)."""
        T_tool = self.T_target.copy()
        T_tool[2, 3] = 2 * self.target_half[2]
        return T_tool @ np.linalg.inv(T_tcp_tool)


def _ik(world: CollisionWorld, T_base: np.ndarray, seed_q: np.ndarray) -> np.ndarray | None:
    r = world.robot
    for k in range(4):
        try:
            res = solve_ik(r, T_base, seed_q if k == 0 else None, restarts=6, seed=k)
        except IKError:
            return None
        if (
            not world.in_collision(res.q)
            and np.all(res.q > r.q_min + 0.01)
            and np.all(res.q < r.q_max - 0.01)
        ):
            return res.q
    return None


def stock_motion(world: CollisionWorld, qs: np.ndarray, qg: np.ndarray, seed: int) -> JointTrajectory:
    """The feasibility note's recipe: OMPL RRTConnect, simplifySolution, densify, toppra, dense re-check."""
    import toppra as ta
    import toppra.algorithm as algo
    import toppra.constraint as constraint
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    from catmanip.robot.retiming import _densify

    robot = world.robot
    padded = world.padded(0.02)
    if padded.in_collision(qs) or padded.in_collision(qg):
        padded = world
    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    ou.RNG.setSeed(seed + 1)
    ou.setLogLevel(ou.LogLevel.LOG_WARN)
    space = ob.RealVectorStateSpace(7)
    b = ob.RealVectorBounds(7)
    for i in range(7):
        b.setLow(i, float(robot.q_min[i]))
        b.setHigh(i, float(robot.q_max[i]))
    space.setBounds(b)
    ss = og.SimpleSetup(space)
    ss.setStateValidityChecker(lambda s: not padded.in_collision(np.array(s[0:7])))
    ss.getSpaceInformation().setStateValidityCheckingResolution(0.002)
    a, g = space.allocState(), space.allocState()
    a[0:7] = qs.tolist()
    g[0:7] = qg.tolist()
    ss.setStartAndGoalStates(a, g)
    ss.setPlanner(og.RRTConnect(ss.getSpaceInformation()))
    ss.solve(2.0)
    if not ss.haveExactSolutionPath():
        raise PlanningError("stock: no path")
    ss.simplifySolution(0.5)
    W = np.array([s[0:7] for s in ss.getSolutionPath().getStates()])
    W[0], W[-1] = qs, qg
    D = _densify(W, 0.05)
    keep = np.r_[True, np.linalg.norm(np.diff(D, axis=0), axis=1) > 1e-12]
    D = D[keep]
    s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(D, axis=0), axis=1))]
    s /= s[-1]
    path = ta.SplineInterpolator(s, D, bc_type="clamped")
    cons = [
        constraint.JointVelocityConstraint(np.stack([-robot.v_max, robot.v_max], 1)),
        constraint.JointAccelerationConstraint(np.stack([-robot.a_max, robot.a_max], 1)),
    ]
    inst = algo.TOPPRA(
        cons, path, gridpoints=np.linspace(*path.path_interval, 1000), parametrizer="ParametrizeConstAccel"
    )
    traj = inst.compute_trajectory(0, 0)
    if traj is None:
        raise PlanningError("stock: toppra failed")
    T = float(traj.duration)
    fine = np.r_[np.arange(0.0, T, 0.001), T]
    if world.check_path(np.asarray(traj(fine))) is not None:
        raise PlanningError("stock: the timed trajectory collides")
    t = np.r_[np.arange(0.0, T, 0.01), T]
    return JointTrajectory(t, np.asarray(traj(t)), np.asarray(traj(t, 1)), np.asarray(traj(t, 2)))


def audit(world: CollisionWorld, traj: JointTrajectory) -> tuple[int, int]:
    """(colliding samples at 0.5 ms with the exhaustive check, limit-violating samples)."""
    r = world.robot
    ts = np.arange(0.0, traj.duration, 0.0005)
    q = np.array([traj.at(t) for t in ts])
    coll = sum(world.in_collision_exhaustive(qi) for qi in q)
    bad = (
        (traj.q < r.q_min - 1e-9)
        | (traj.q > r.q_max + 1e-9)
        | (np.abs(traj.qd) > r.v_max * (1 + 1e-3))
        | (np.abs(traj.qdd) > r.a_max * 1.05)
    )
    return int(coll), int(np.any(bad, axis=1).sum())


def part_motions(n: int, seed: int) -> bool:
    robot = load_iiwa14()
    T_base_world = np.linalg.inv(DEFAULT_T_WORLD_BASE)
    rng = np.random.default_rng(seed)
    times: dict[str, list[float]] = {"catmanip": [], "stock": []}
    ik_ms: list[float] = []
    audits = {"catmanip": [0, 0], "stock": [0, 0]}
    failures = {"catmanip": 0, "stock": 0}
    durations: dict[str, list[float]] = {"catmanip": [], "stock": []}
    solved = tried = 0
    warm = False
    while solved < n:
        tried += 1
        try:
            pb = Problem(rng)
        except RuntimeError:
            continue
        scene = [pb.table, *pb.others, pb.target]
        pick_world = CollisionWorld(robot, [*scene, pb.tool], T_world_base=DEFAULT_T_WORLD_BASE)
        T_grasp = pb.grasp()
        T_pre = T_grasp.copy()
        T_pre[2, 3] += APPROACH
        t0 = time.perf_counter()
        q_grasp = _ik(
            pick_world.allow(("gripper_*", "tool"), ("iiwa_link_7*", "tool")),
            T_base_world @ T_grasp,
            robot.q_home,
        )
        q_pre = None if q_grasp is None else _ik(pick_world, T_base_world @ T_pre, q_grasp)
        if q_pre is None:
            continue
        T_tcp_tool = np.linalg.inv(T_grasp) @ pb.T_tool
        T_place = pb.place(T_tcp_tool)
        T_pre_place = T_place.copy()
        T_pre_place[2, 3] += APPROACH
        held = Attachment(pb.tool, np.linalg.inv(T_grasp) @ pb.tool.T_world_obstacle)  # T_grasp: world tcp
        carry_world = CollisionWorld(robot, scene, attached=[held], T_world_base=DEFAULT_T_WORLD_BASE)
        q_pre_place = _ik(carry_world, T_base_world @ T_pre_place, q_pre)
        ik_ms.append(1e3 * (time.perf_counter() - t0) / 3)
        if q_pre_place is None:
            continue
        if not warm:  # imports (toppra), caches: one untimed run of each method
            plan_motion(pick_world, robot.q_home, q_pre, seed=0)
            stock_motion(pick_world, robot.q_home, q_pre, 0)
            warm = True
        solved += 1
        motions = (
            (pick_world, robot.q_home, T_base_world @ T_pre, robot.q_home),
            (carry_world, q_pre, T_base_world @ T_pre_place, q_pre),
        )
        for world, qa, T_goal, q_seed in motions:
            for name in ("catmanip", "stock"):
                t0 = time.perf_counter()
                try:
                    q_goal = _ik(world, T_goal, q_seed)  # the goal's IK from the motion's start, timed
                    if q_goal is None:
                        raise PlanningError("no IK for the goal")
                    if name == "catmanip":
                        traj = plan_motion(world, qa, q_goal, seed=solved)
                    else:
                        traj = stock_motion(world, qa, q_goal, solved)
                except (PlanningError, InputError) as err:
                    failures[name] += 1
                    print(f"  problem {solved} {name}: {err}")
                    continue
                times[name].append(1e3 * (time.perf_counter() - t0))
                durations[name].append(traj.duration)
                c, v = audit(world, traj)
                audits[name][0] += c
                audits[name][1] += v
        if solved % 10 == 0 or solved == n:
            print(
                f"  {solved}/{n} problems: catmanip median {statistics.median(times['catmanip']):.1f} ms, "
                f"stock {statistics.median(times['stock']):.1f} ms"
            )
    med = {k: statistics.median(v) for k, v in times.items()}
    print(
        f"RESULT motions: {solved} reachable problems ({tried} drawn), {len(times['catmanip'])} catmanip motions, "
        f"{failures['catmanip']} failed; IK per keypose median {statistics.median(ik_ms):.2f} ms"
    )
    print(
        f"RESULT catmanip IK+plan+retime+check per motion: median {med['catmanip']:.1f} ms, "
        f"p90 {np.percentile(times['catmanip'], 90):.1f} ms, motion duration median "
        f"{statistics.median(durations['catmanip']):.2f} s; target <= {MOTION_TARGET_MS:.0f} ms: "
        f"{'PASS' if med['catmanip'] <= MOTION_TARGET_MS else 'FAIL'}"
    )
    print(
        f"RESULT stock recipe per motion: median {med['stock']:.1f} ms ({failures['stock']} failed), duration "
        f"median {statistics.median(durations['stock']):.2f} s; stock / catmanip = {med['stock'] / med['catmanip']:.2f}x"
    )
    ok = audits["catmanip"] == [0, 0]
    print(
        f"RESULT audit at 0.5 ms, exact world: catmanip {audits['catmanip'][0]} colliding samples, "
        f"{audits['catmanip'][1]} limit violations; stock {audits['stock'][0]} and {audits['stock'][1]}; "
        f"target zero: {'PASS' if ok else 'FAIL'}"
    )
    return ok


def part_execution(per_task: int, seed: int, robot_names: tuple[str, ...]) -> bool:
    from catmanip.pipeline import plan_recording
    from catmanip.robot import load_panda
    from catmanip.sim.demos import write_item
    from catmanip.sim.gl import select_gl_backend
    from catmanip.sim.run_plan import execute_plan

    select_gl_backend()  # the scenes are rendered: an offscreen GL back-end before mujoco loads

    ok_all = True
    with tempfile.TemporaryDirectory() as tmp:
        scenes: dict[str, list[Path]] = {task: [] for task in TASKS}
        for task in TASKS:
            for i in range(per_task):
                path = Path(tmp) / f"{task}_{i}"
                try:
                    write_item(task, "test", seed, i, path)
                except InputError as err:
                    print(f"  {task} {i}: scene not generated ({err})")
                    continue
                scenes[task].append(path)
        for robot_name in robot_names:
            robot = load_iiwa14() if robot_name == "iiwa14" else load_panda()
            # rows: (task, status, plan seconds, {mode: (success, execution seconds, grasp outcome)})
            rows: list[tuple[str, str, float, dict[str, tuple[bool, float, str]]]] = []
            for task in TASKS:
                for i, path in enumerate(scenes[task]):
                    t0 = time.perf_counter()
                    try:
                        planned = plan_recording(path, robot, seed=i)
                    except IKError as err:
                        rows.append((task, "unreachable", 0.0, {}))
                        print(f"  {robot.name} {task} {i}: unreachable ({str(err)[:120]})")
                        continue
                    except PlanningError as err:
                        rows.append((task, "plan failed", 0.0, {}))
                        print(f"  {robot.name} {task} {i}: planning failed ({str(err)[:160]})")
                        continue
                    except InputError as err:  # e.g. the tool hidden in the first frame: no truth plan
                        rows.append((task, "unreachable", 0.0, {}))
                        print(f"  {robot.name} {task} {i}: not planned ({str(err)[:160]})")
                        continue
                    plan_s = time.perf_counter() - t0
                    runs: dict[str, tuple[bool, float, str]] = {}
                    for mode in MODES:  # side by side on the same plan, interleaved
                        t1 = time.perf_counter()
                        done = execute_plan(path, planned.plan, robot, grasp=mode)
                        e = done.result.events[0] if done.result.events else None
                        outcome = "none" if e is None else e.outcome
                        runs[mode] = (done.success, time.perf_counter() - t1, outcome)
                        if not done.success:
                            slip = (
                                ""
                                if e is None
                                else f", moved {1000 * e.slip_m:.1f} mm / {e.slip_deg:.1f} deg"
                            )
                            print(
                                f"  {robot.name} {task} {i} {mode}: FAILED, grasped {done.result.grasped} "
                                f"({outcome}{slip}), {done.outcome.metrics}"
                            )
                    rows.append((task, "planned", plan_s, runs))
            for task in (*TASKS, "all"):
                sel = [r for r in rows if task in ("all", r[0])]
                reach = [r for r in sel if r[1] != "unreachable"]
                plan_t = [r[2] for r in reach if r[1] == "planned"]
                parts = []
                rates = {}
                for mode in MODES:
                    succ = sum(1 for r in reach if r[1] == "planned" and r[3][mode][0])
                    rates[mode] = succ / len(reach) if reach else math.nan
                    parts.append(f"{mode} {succ}/{len(reach)}")
                held = [r[3]["friction"][2] for r in reach if r[1] == "planned"]
                slips = {k: held.count(k) for k in ("held", "slipped", "missed", "dropped") if held.count(k)}
                ratio = [r[3]["friction"][1] / r[3]["weld"][1] for r in reach if r[1] == "planned"]
                t_f = [r[3]["friction"][1] for r in reach if r[1] == "planned"]
                t_w = [r[3]["weld"][1] for r in reach if r[1] == "planned"]
                line = (
                    f"RESULT execution {robot.name} {task}: {', '.join(parts)} reachable scenes succeeded "
                    f"({len(sel) - len(reach)} unreachable or not observed of {len(sel)}); friction grasps "
                    f"{', '.join(f'{k} {v}' for k, v in slips.items()) or '-'}; whole-task execution median "
                    f"friction {statistics.median(t_f) if t_f else math.nan:.2f} s, weld "
                    f"{statistics.median(t_w) if t_w else math.nan:.2f} s, friction / weld = "
                    f"{statistics.median(ratio) if ratio else math.nan:.2f}x; planning median "
                    f"{statistics.median(plan_t) if plan_t else math.nan:.2f} s"
                )
                if task != "all":
                    ok = bool(reach) and rates["friction"] >= SUCCESS_TARGET
                    ok_all &= ok
                    line += f"; target friction >= {SUCCESS_TARGET:.0%}: {'PASS' if ok else 'FAIL'}"
                else:
                    fast = bool(ratio) and statistics.median(ratio) <= TIME_RATIO_TARGET
                    ok_all &= fast
                    line += (
                        f"; target friction / weld <= {TIME_RATIO_TARGET:.0f}x: {'PASS' if fast else 'FAIL'}"
                    )
                print(line)
    return ok_all


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="6 problems, 1 scene per task")
    ap.add_argument("--problems", type=int, default=None, help="random pick-and-place problems (100)")
    ap.add_argument("--scenes", type=int, default=None, help="simulated test scenes per task (20)")
    ap.add_argument(
        "--robot", choices=("iiwa14", "panda", "both"), default="both", help="robot(s) of part 2 (both)"
    )
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--skip-execution", action="store_true", help="part 1 only")
    ap.add_argument("--skip-motions", action="store_true", help="part 2 only")
    args = ap.parse_args()
    n = args.problems if args.problems is not None else (6 if args.quick else 100)
    scenes = args.scenes if args.scenes is not None else (1 if args.quick else 20)
    print(f"bench_robot: part 1 {_PINNED}; {n} problems; part 2 {scenes} scenes per task")
    ok = True if args.skip_motions else part_motions(n, args.seed)
    if not args.skip_execution:
        import os

        if hasattr(os, "sched_setaffinity"):  # part 2 is not a one-core measurement
            os.sched_setaffinity(0, range(os.cpu_count() or 1))
        robots = ("iiwa14", "panda") if args.robot == "both" else (args.robot,)
        ok_exec = part_execution(scenes, args.seed, robots)
        ok = ok and (ok_exec or args.quick)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
