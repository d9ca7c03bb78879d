# SPDX-License-Identifier: BSD-3-Clause
"""Collision-free joint-space paths for the arm: OMPL 2.0.1 planning and shortcutting, and
:func:`plan_motion`, a path retimed.

:func:`plan_path` plans in the joint box of the robot limits with an OMPL 2.0.1 geometric planner
(RRT-Connect by default; any of :data:`PLANNERS`), checking states with
:meth:`CollisionWorld.in_collision <catmanip.robot.collision.CollisionWorld.in_collision>` and motions at
``resolution`` times the joint-space extent (OMPL's state-validity-checking resolution), then shortcuts the
path; :func:`plan_motion` plans a path and retimes it with :func:`catmanip.robot.retiming.retime` (toppra),
re-checking the timed trajectory every 1 ms. The result is a
:class:`~catmanip.robot.trajectory.JointTrajectory`.

Seeding: ``ompl.util.RNG.setSeed`` called right before the planner is built makes each plan reproducible,
even after sampling has started in the process (OMPL then logs "Random number generation already
started", which is silenced here, but it does reseed the generator of the seeds of every RNG created
afterwards). ``planner="builtin"`` runs a bidirectional RRT-Connect written here in numpy (Kuffner and
LaValle 2000: extend one tree toward a random sample, connect the other tree greedily, swap), kept as a
cross-check of the OMPL result.

OMPL's log level (the wheel's default is LOG_DEBUG) is left as the caller set it: while a plan is made it is
raised to LOG_WARN, then restored, so that importing this module changes nothing in OMPL.

Not thread-safe (uses the robot's mutable pinocchio data and OMPL's process-wide seed and log level).
"""

from __future__ import annotations

import contextlib
import time
import warnings
from collections.abc import Iterator
from typing import Any

import numpy as np

from catmanip.exceptions import InputError, PlanningError
from catmanip.robot.collision import CollisionWorld
from catmanip.robot.retiming import retime
from catmanip.robot.trajectory import JointTrajectory

with warnings.catch_warnings():
    warnings.simplefilter("ignore", DeprecationWarning)
    import ompl.base as ob
    import ompl.geometric as og
    import ompl.util as ou

__all__ = ["PLANNERS", "plan_motion", "plan_path"]

#: OMPL 2.0.1 geometric planners that solve a single query within a time budget. RRTConnect, RRT and the
#: KPIECE family stop at the first exact solution; PRM and the asymptotically optimal ones (RRTstar,
#: InformedRRTstar, SORRTstar, PRMstar, BITstar, AORRTC) keep improving the path for the whole budget.
#: FMT and BFMT are left out: they draw a fixed batch of samples and overrun or ignore the budget.
#: Measured on the iiwa14 wall detour (tests/test_robot_planning.py): RRTConnect finds a path in 3-10 ms;
#: PRM, the KPIECE family, PRMstar, BITstar and AORRTC within 0.3 s for every seed tried; RRT and the RRT*
#: family (one tree, in 7-D) often find no exact solution even in 2 s.
_OMPL_PLANNERS = (
    "RRTConnect",
    "RRT",
    "PRM",
    "KPIECE1",
    "BKPIECE1",
    "LBKPIECE1",
    "RRTstar",
    "InformedRRTstar",
    "SORRTstar",
    "PRMstar",
    "BITstar",
    "AORRTC",
)
#: Valid ``planner`` names of :func:`plan_path`: the OMPL planners present in this OMPL build, plus
#: ``"builtin"`` (the numpy RRT-Connect of this module).
PLANNERS: tuple[str, ...] = (*(n for n in _OMPL_PLANNERS if hasattr(og, n)), "builtin")


def _check_endpoint(world: CollisionWorld, q: object, name: str) -> np.ndarray:
    robot = world.robot
    qa = robot.check_q(q, name)
    if not robot.in_limits(qa):
        bad = [i for i in range(robot.nq) if not robot.q_min[i] <= qa[i] <= robot.q_max[i]]
        raise InputError(
            f"{name}: outside the joint limits of {robot.name} at joints {bad} "
            f"(q={qa[bad].tolist()}, limits {robot.q_min[bad].tolist()}..{robot.q_max[bad].tolist()})"
        )
    if world.in_collision(qa):
        raise InputError(f"{name}: configuration {qa.tolist()} is in collision (obstacles or self)")
    return qa


class _EdgeChecker:
    def __init__(self, world: CollisionWorld, step: float) -> None:
        self.world, self.step = world, step
        self._orders: dict[int, list[int]] = {}

    def _order(self, n: int) -> list[int]:
        # 1..n with the end point first, then breadth-first midpoints (as OMPL's discrete motion validator):
        # a colliding edge is usually rejected after a few checks
        order = self._orders.get(n)
        if order is None:
            order, seen, spans = [n], {n}, [(0, n)]
            while spans:
                nxt = []
                for lo, hi in spans:
                    if hi - lo > 1:
                        mid = (lo + hi) // 2
                        if mid not in seen:
                            seen.add(mid)
                            order.append(mid)
                        nxt += [(lo, mid), (mid, hi)]
                spans = nxt
            self._orders[n] = order
        return order

    def free(self, a: np.ndarray, b: np.ndarray) -> bool:
        """Whether the segment a..b is free (a assumed free; b and every ``step`` between checked)."""
        d = float(np.linalg.norm(b - a))
        n = max(1, int(np.ceil(d / self.step)))
        for k in self._order(n):
            if self.world.in_collision(a + (b - a) * (k / n)):
                return False
        return True


def _rrt_connect(
    world: CollisionWorld,
    qs: np.ndarray,
    qg: np.ndarray,
    rng: np.random.Generator,
    deadline: float,
    step: float,
) -> list[np.ndarray] | None:
    robot = world.robot
    lo, hi = robot.q_min, robot.q_max
    extent = float(np.linalg.norm(hi - lo))
    rng_max = 0.2 * extent  # OMPL's default range
    edges = _EdgeChecker(world, step)
    # trees: node arrays + parent lists
    trees = [([qs], [-1]), ([qg], [-1])]
    arrays = [np.array([qs]), np.array([qg])]

    def add(t: int, q: np.ndarray, parent: int) -> int:
        trees[t][0].append(q)
        trees[t][1].append(parent)
        arrays[t] = np.vstack([arrays[t], q])
        return len(trees[t][0]) - 1

    def nearest(t: int, q: np.ndarray) -> int:
        return int(np.argmin(np.sum((arrays[t] - q) ** 2, axis=1)))

    def extend(t: int, q: np.ndarray) -> tuple[str, int]:
        i = nearest(t, q)
        qn = trees[t][0][i]
        d = float(np.linalg.norm(q - qn))
        reached = d <= rng_max
        qnew = q if reached else qn + (q - qn) * (rng_max / d)
        if not edges.free(qn, qnew):
            return "trapped", i
        j = add(t, qnew, i)
        return ("reached" if reached else "advanced"), j

    def branch(t: int, j: int) -> list[np.ndarray]:
        out = []
        while j >= 0:
            out.append(trees[t][0][j])
            j = trees[t][1][j]
        return out

    if edges.free(qs, qg):
        return [qs, qg]
    a = 0
    while time.perf_counter() < deadline:
        qr = rng.uniform(lo, hi)
        status, j = extend(a, qr)
        if status != "trapped":
            qnew = trees[a][0][j]
            b = 1 - a
            while True:
                st2, k = extend(b, qnew)
                if st2 != "advanced" or time.perf_counter() >= deadline:
                    break
            if st2 == "reached":
                pa, pb = branch(a, j), branch(b, k)
                path = pa[::-1] + pb[1:] if a == 0 else pb[::-1] + pa[1:]
                return path
        a = 1 - a
    return None


def _reduce_vertices(pts: list[np.ndarray], edges: _EdgeChecker) -> list[np.ndarray]:
    i = 0
    while i < len(pts) - 2:
        if edges.free(pts[i], pts[i + 2]):
            del pts[i + 1]
        else:
            i += 1
    return pts


def _shortcut(
    path: list[np.ndarray], edges: _EdgeChecker, rng: np.random.Generator, deadline: float, tries: int
) -> list[np.ndarray]:
    # greedy vertex reduction, random shortcuts between points on segments, vertex reduction again (a shortcut
    # ending near a vertex leaves a corner with a tiny segment, which the retiming spline turns into an
    # acceleration spike)
    pts = _reduce_vertices(list(path), edges)
    for _ in range(tries):
        if len(pts) < 3 or time.perf_counter() >= deadline:
            break
        i, j = sorted(rng.choice(len(pts) - 1, size=2, replace=len(pts) - 1 < 2))
        if i == j:
            continue
        u, v = rng.uniform(), rng.uniform()
        a = pts[i] + u * (pts[i + 1] - pts[i])
        b = pts[j] + v * (pts[j + 1] - pts[j])
        old = sum(np.linalg.norm(pts[k + 1] - pts[k]) for k in range(i + 1, j))
        old += np.linalg.norm(pts[i + 1] - a) + np.linalg.norm(b - pts[j])
        if np.linalg.norm(b - a) < old - 1e-9 and edges.free(a, b):
            pts = pts[: i + 1] + [a, b] + pts[j + 1 :]
    pts = _reduce_vertices(pts, edges)
    # drop near-duplicate points
    out = [pts[0]]
    for p in pts[1:]:
        if np.linalg.norm(p - out[-1]) > 1e-9:
            out.append(p)
    if len(out) == 1:
        out.append(pts[-1])
    return out


@contextlib.contextmanager
def _ompl_log_level(level: ou.LogLevel) -> Iterator[None]:
    """OMPL's process-wide log level set to ``level`` inside the block, restored after it."""
    previous = ou.getLogLevel()
    ou.setLogLevel(level)
    try:
        yield
    finally:
        ou.setLogLevel(previous)


def _ompl_seed(seed: int) -> None:
    # OMPL wants a seed > 0 and logs an error (but reseeds all the same) once sampling has started
    with _ompl_log_level(ou.LogLevel.LOG_NONE):
        ou.RNG.setSeed(seed + 1)


def _ompl_plan(
    world: CollisionWorld, qs: np.ndarray, qg: np.ndarray, planner: str, timeout: float, resolution: float
) -> tuple[list[np.ndarray] | None, str, int]:
    """Runs the OMPL planner: (waypoints or None without an exact solution, status text, validity checks)."""
    robot = world.robot
    nq = robot.nq
    space = ob.RealVectorStateSpace(nq)
    bounds = ob.RealVectorBounds(nq)
    for i in range(nq):
        bounds.setLow(i, float(robot.q_min[i]))
        bounds.setHigh(i, float(robot.q_max[i]))
    space.setBounds(bounds)
    ss = og.SimpleSetup(space)
    checks = [0]

    def valid(state: ob.State) -> bool:
        checks[0] += 1
        return not world.in_collision(np.array(state[0:nq]))

    ss.setStateValidityChecker(valid)
    si = ss.getSpaceInformation()
    si.setStateValidityCheckingResolution(resolution)
    start, goal = space.allocState(), space.allocState()  # uninitialised memory: every coordinate is set
    start[0:nq] = qs.tolist()
    goal[0:nq] = qg.tolist()
    ss.setStartAndGoalStates(start, goal)
    ss.setPlanner(getattr(og, planner)(si))
    status = ss.solve(timeout)
    text = status.asString()
    if not ss.haveExactSolutionPath():
        return None, text, checks[0]
    path = [np.array(s[0:nq], dtype=np.float64) for s in ss.getSolutionPath().getStates()]
    return path, text, checks[0]


def plan_path(
    world: CollisionWorld,
    q_start: object,
    q_goal: object,
    *,
    planner: str = "RRTConnect",
    timeout: float = 2.0,
    seed: int = 0,
    resolution: float = 0.002,
    shortcut_tries: int = 100,
) -> np.ndarray:
    """A collision-free joint-space polyline from ``q_start`` to ``q_goal``.

    An OMPL 2.0.1 geometric planner (or the numpy RRT-Connect with ``planner="builtin"``) inside the joint
    limits, accepting exact solutions only, then vertex reduction and ``shortcut_tries`` random shortcuts.
    Deterministic for a given ``seed`` (unless ``timeout`` cuts it short; PRM and the asymptotically
    optimal planners use the whole ``timeout``, so their result depends on the machine's speed).

    Args:
        world: Robot and obstacles.
        q_start, q_goal: Joint angles, shape (nq,), radians; inside the limits and collision-free.
        planner: One of :data:`PLANNERS` (OMPL planner class name, or ``"builtin"``).
        timeout: Planning budget, seconds (the shortcutting gets the same again at most).
        seed: Seed of the sampler and of the shortcutting, an int in [0, 2**32 - 1) (OMPL gets ``seed + 1``).
        resolution: Edge checking step as a fraction of the joint box diagonal (0.002: 0.028 rad on iiwa14).
        shortcut_tries: Random shortcut attempts after the vertex reduction, >= 0.

    Returns:
        Waypoints, shape (K, nq), float64, radians, K >= 2, first ``q_start``, last ``q_goal``, segments
        checked at ``resolution``.

    Raises:
        InputError: Start or goal out of limits or in collision (the message names which), bad arguments.
        PlanningError: No exact solution within ``timeout`` (the message gives the planner's status).
    """
    if planner not in PLANNERS:
        raise InputError(f"planner: expected one of {list(PLANNERS)}, got {planner!r}")
    if not (np.isfinite(timeout) and timeout > 0):
        raise InputError(f"timeout: expected seconds > 0, got {timeout!r}")
    if not (np.isfinite(resolution) and 0 < resolution < 0.1):
        raise InputError(f"resolution: expected a fraction in (0, 0.1), got {resolution!r}")
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or not 0 <= seed < 2**32 - 1:
        raise InputError(f"seed: expected an int in [0, 2**32 - 1), got {seed!r}")
    if (
        isinstance(shortcut_tries, bool)
        or not isinstance(shortcut_tries, int | np.integer)
        or shortcut_tries < 0
    ):
        raise InputError(f"shortcut_tries: expected an int >= 0, got {shortcut_tries!r}")
    seed = int(seed)
    qs = _check_endpoint(world, q_start, "q_start")
    qg = _check_endpoint(world, q_goal, "q_goal")
    robot = world.robot
    step = resolution * float(np.linalg.norm(robot.q_max - robot.q_min))
    rng = np.random.default_rng(seed)
    t0 = time.perf_counter()
    if planner == "builtin":
        n0 = world.n_checks
        path = _rrt_connect(world, qs, qg, rng, t0 + timeout, step)
        status, checks = ("Exact solution" if path is not None else "Timeout"), world.n_checks - n0
    else:
        with _ompl_log_level(ou.LogLevel.LOG_WARN):  # OMPL's planner objects die inside the block
            _ompl_seed(seed)
            path, status, checks = _ompl_plan(world, qs, qg, planner, timeout, resolution)
    if path is None:
        raise PlanningError(
            f"plan_path: no collision-free path from q_start to q_goal found by {planner} in {timeout:.3g} s "
            f"(status: {status}; {checks} validity checks; {len(world.obstacles)} obstacles, margin "
            f"{world.margin} m). Give more time, remove obstacles or lower the margin, or check that the goal "
            "is not enclosed"
        )
    path = _shortcut(path, _EdgeChecker(world, step), rng, time.perf_counter() + timeout, int(shortcut_tries))
    out = np.array(path)
    out[0], out[-1] = qs, qg
    return out


def plan_motion(
    world: CollisionWorld,
    q_start: object,
    q_goal: object,
    *,
    check_dt: float | None = 0.001,
    planner: str = "RRTConnect",
    timeout: float = 2.0,
    seed: int = 0,
    resolution: float = 0.002,
    plan_margin: float = 0.02,
    **retime_kw: Any,
) -> JointTrajectory:
    """:func:`plan_path` then :func:`~catmanip.robot.retiming.retime`, re-checked against ``world`` every
    ``check_dt`` seconds (None: only at the returned samples).

    The path is planned with ``plan_margin`` metres of extra clearance (the edge checks are discrete and the
    spline leaves the polyline by a few mrad), unless the start or goal lies inside that padding; the timed
    trajectory is checked against ``world`` itself.

    ``planner``, ``timeout``, ``seed`` and ``resolution`` go to :func:`plan_path`, the rest to :func:`retime`.
    Returns the trajectory sampled at ``retime_kw['dt']`` (default 0.01 s), with ``joint_names`` of the robot
    and the gripper open. Raises as those two do.
    """
    if not (np.isfinite(plan_margin) and plan_margin >= 0):
        raise InputError(f"plan_margin: expected metres >= 0, got {plan_margin!r}")
    padded = world.padded(plan_margin) if plan_margin else world
    qs = _check_endpoint(world, q_start, "q_start")
    qg = _check_endpoint(world, q_goal, "q_goal")
    if padded is not world and (padded.in_collision(qs) or padded.in_collision(qg)):
        padded = world  # an endpoint inside the padding: plan against the exact world, re-check all the same
    W = plan_path(padded, qs, qg, planner=planner, timeout=timeout, seed=seed, resolution=resolution)
    return retime(world.robot, W, world=world, check_dt=check_dt, **retime_kw)
