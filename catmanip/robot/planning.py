# SPDX-License-Identifier: BSD-3-Clause
"""Collision-free joint-space motion for the arm: OMPL 2.0.1 planning, shortcutting, toppra retiming.

:func:`plan_path` plans in the joint box of the robot limits with an OMPL 2.0.1 geometric planner
(RRT-Connect by default; any of :data:`PLANNERS`), checking states with
:meth:`CollisionWorld.in_collision <catmanip.robot.collision.CollisionWorld.in_collision>` and motions at
``resolution`` times the joint-space extent (OMPL's state-validity-checking resolution), then shortcuts the
path; :func:`retime` turns a waypoint polyline into a time-optimal trajectory under joint speed and
acceleration limits (toppra) and verifies it; :func:`plan_motion` does both. Every path is re-checked at
1 ms of the final timed trajectory. :class:`JointTrajectory` is the timed result (with gripper commands),
written to JSON or CSV.

Seeding: ``ompl.util.RNG.setSeed`` called right before the planner is built makes each plan reproducible,
even after sampling has started in the process (OMPL then logs "Random number generation already
started", which is silenced here, but it does reseed the generator of the seeds of every RNG created
afterwards). ``planner="builtin"`` runs a bidirectional RRT-Connect written here in numpy (Kuffner and
LaValle 2000: extend one tree toward a random sample, connect the other tree greedily, swap), kept as a
cross-check of the OMPL result.

Not thread-safe (uses the robot's mutable pinocchio data and OMPL's process-wide seed).
"""

from __future__ import annotations

import contextlib
import csv
import io
import itertools
import json
import os
import tempfile
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from catmanip.exceptions import DataFileError, InputError, PlanningError
from catmanip.robot.collision import CollisionWorld, Obstacle
from catmanip.robot.model import RobotModel

with warnings.catch_warnings():
    warnings.simplefilter("ignore", DeprecationWarning)
    import ompl.base as ob
    import ompl.geometric as og
    import ompl.util as ou

ou.setLogLevel(ou.LogLevel.LOG_WARN)  # the wheel's default is LOG_DEBUG

__all__ = [
    "MAX_FILE_DT",
    "PLANNERS",
    "CollisionWorld",
    "JointTrajectory",
    "Obstacle",
    "plan_motion",
    "plan_path",
    "retime",
]

_BC = "natural"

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


#: The most time between two samples that :meth:`JointTrajectory.to_json` / :meth:`~JointTrajectory.to_csv`
#: write, seconds.
MAX_FILE_DT = 0.02
_JSON_KEYS = ("joint_names", "t", "q", "qd", "qdd", "gripper")


def _readonly(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


def _atomic_write(path: str | os.PathLike[str], text: str) -> Path:
    """Writes ``text`` to ``path`` through a temporary file in the same folder and a rename."""
    dest = Path(path)
    if not dest.parent.is_dir():
        raise InputError(f"{dest}: the folder {dest.parent} does not exist; create it first")
    fd, tmp = tempfile.mkstemp(prefix=f".{dest.name}.", suffix=".tmp", dir=dest.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes it private; give it an ordinary file's mode
        os.replace(tmp, dest)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    return dest


@dataclass(frozen=True, eq=False)
class JointTrajectory:
    """A timed joint trajectory with a gripper command per sample (what a ROS ``JointTrajectory`` needs).

    The arrays are copied to float64 and made read-only on construction. Compare trajectories with
    ``np.allclose`` on the fields (``==`` is identity).

    Attributes:
        t: Times from the start, shape (M,), M >= 1, seconds, ``t[0] == 0``, strictly increasing.
        q: Positions, shape (M, n), radians; ``q[:, i]`` is joint ``joint_names[i]``.
        qd: Velocities, shape (M, n), rad/s.
        qdd: Accelerations, shape (M, n), rad/s^2.
        joint_names: The n joint names, or empty (unnamed).
        gripper: Gripper command per sample, shape (M,), 0.0 = open .. 1.0 = closed; None: all open (zeros).

    Raises:
        InputError: Wrong shapes, non-finite values, times not starting at 0 or not increasing, gripper
            commands outside [0, 1], or as many names as joints not given.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    joint_names: tuple[str, ...] = ()
    gripper: np.ndarray | None = None

    def __post_init__(self) -> None:
        def arr(name: str, v: object) -> np.ndarray:
            try:
                a = np.array(v, dtype=np.float64)
            except (TypeError, ValueError) as exc:
                raise InputError(
                    f"JointTrajectory.{name}: expected an array of numbers, got {v!r:.80}"
                ) from exc
            if not np.all(np.isfinite(a)):
                raise InputError(f"JointTrajectory.{name}: expected finite values, got NaN or inf")
            return a

        t = arr("t", self.t)
        if t.ndim != 1 or t.size < 1:
            raise InputError(f"JointTrajectory.t: expected shape (M,) with M >= 1 (seconds), got {t.shape}")
        if abs(t[0]) > 1e-9:
            raise InputError(
                f"JointTrajectory.t: expected times from the start (t[0] == 0), got t[0] = {t[0]!r}; "
                "subtract t[0]"
            )
        t[0] = 0.0
        if t.size > 1 and not np.all(np.diff(t) > 0):
            k = int(np.argmax(np.diff(t) <= 0))
            raise InputError(
                f"JointTrajectory.t: expected strictly increasing times, got t[{k}] = {t[k]!r} "
                f"followed by t[{k + 1}] = {t[k + 1]!r}"
            )
        m = t.size
        q = arr("q", self.q)
        if q.ndim != 2 or q.shape[0] != m or q.shape[1] < 1:
            raise InputError(f"JointTrajectory.q: expected shape ({m}, n) for {m} times, got {q.shape}")
        n = q.shape[1]
        qd, qdd = arr("qd", self.qd), arr("qdd", self.qdd)
        for name, a in (("qd", qd), ("qdd", qdd)):
            if a.shape != (m, n):
                raise InputError(f"JointTrajectory.{name}: expected shape ({m}, {n}) like q, got {a.shape}")
        g = np.zeros(m) if self.gripper is None else arr("gripper", self.gripper)
        if g.shape != (m,):
            raise InputError(
                f"JointTrajectory.gripper: expected shape ({m},) (one command per time), got {g.shape}"
            )
        if not np.all((g >= 0.0) & (g <= 1.0)):
            raise InputError(
                f"JointTrajectory.gripper: expected commands in [0, 1] (0 open, 1 closed), got values from "
                f"{g.min()!r} to {g.max()!r}"
            )
        names = self.joint_names
        if isinstance(names, str) or not all(isinstance(s, str) for s in names):
            raise InputError(f"JointTrajectory.joint_names: expected a sequence of strings, got {names!r}")
        names = tuple(names)
        if names and (len(names) != n or len(set(names)) != n):
            raise InputError(
                f"JointTrajectory.joint_names: expected {n} distinct names (or none) for {n} joints, got {names!r}"
            )
        for name, a in (("t", t), ("q", q), ("qd", qd), ("qdd", qdd), ("gripper", g)):
            object.__setattr__(self, name, _readonly(a))
        object.__setattr__(self, "joint_names", names)

    @property
    def duration(self) -> float:
        """Last time, seconds."""
        return float(self.t[-1])

    @property
    def n_joints(self) -> int:
        """Number of joints n."""
        return int(self.q.shape[1])

    def at(self, t: float | np.ndarray) -> np.ndarray:
        """Positions at arbitrary times by linear interpolation between samples, clamped to [0, duration].

        Args:
            t: A time (seconds) or times, shape (K,).

        Returns:
            Shape (n,) for a scalar ``t``, else (K, n); radians.
        """
        ts = np.asarray(t, dtype=np.float64)
        if ts.ndim > 1 or not np.all(np.isfinite(ts)):
            raise InputError(f"t: expected a finite time or shape (K,) times (seconds), got shape {ts.shape}")
        out = _lerp_columns(np.atleast_1d(ts), self.t, self.q)
        return out[0] if ts.ndim == 0 else out

    sample = at

    def resample(self, dt: float) -> JointTrajectory:
        """The trajectory at every ``dt`` seconds plus the exact end (q, qd, qdd linear between samples; the
        gripper command holds the last value at or before each time)."""
        if not (np.isfinite(dt) and dt > 0):
            raise InputError(f"dt: expected seconds > 0, got {dt!r}")
        t = _sample_times(self.duration, dt)
        k = np.clip(np.searchsorted(self.t, t + 1e-12, side="right") - 1, 0, len(self.t) - 1)
        assert self.gripper is not None
        q, qd, qdd = (_lerp_columns(t, self.t, a) for a in (self.q, self.qd, self.qdd))
        return JointTrajectory(t, q, qd, qdd, self.joint_names, self.gripper[k])

    def _check_spacing(self, what: str) -> None:
        if len(self.t) > 1:
            gaps = np.diff(self.t)
            k = int(np.argmax(gaps))
            if gaps[k] > MAX_FILE_DT + 1e-9:
                raise InputError(
                    f"{what}: samples must be at most {MAX_FILE_DT * 1e3:.0f} ms apart, got {gaps[k] * 1e3:.3g} ms "
                    f"between t = {self.t[k]:.4f} s and {self.t[k + 1]:.4f} s; resample first "
                    "(traj.resample(0.01))"
                )

    def to_dict(self) -> dict[str, list]:
        """Plain lists under the keys ``joint_names``, ``t``, ``q``, ``qd``, ``qdd``, ``gripper`` (one row per
        sample; seconds, radians, rad/s, rad/s^2, gripper command 0..1)."""
        assert self.gripper is not None
        return {
            "joint_names": list(self.joint_names),
            "t": self.t.tolist(),
            "q": self.q.tolist(),
            "qd": self.qd.tolist(),
            "qdd": self.qdd.tolist(),
            "gripper": self.gripper.tolist(),
        }

    def to_json(self, path: str | os.PathLike[str]) -> Path:
        """Writes :meth:`to_dict` as JSON (atomically: a temporary file, then a rename). Returns the path.

        Raises:
            InputError: Samples more than 20 ms apart (resample first), or the folder does not exist.
        """
        self._check_spacing("to_json")
        return _atomic_write(path, json.dumps(self.to_dict(), allow_nan=False) + "\n")

    @classmethod
    def from_json(cls, path: str | os.PathLike[str]) -> JointTrajectory:
        """Reads a file written by :meth:`to_json`.

        Raises:
            DataFileError: Missing or unreadable file, invalid JSON, missing keys, or bad shapes/values (the
                message says what was expected).
        """
        p = Path(path)
        try:
            text = p.read_text(encoding="utf-8")
        except FileNotFoundError as exc:
            raise DataFileError(
                f"{p}: no such trajectory file; write one with JointTrajectory.to_json"
            ) from exc
        except (OSError, UnicodeDecodeError) as exc:
            raise DataFileError(f"{p}: cannot read the trajectory file ({exc})") from exc
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise DataFileError(
                f"{p}: not valid JSON ({exc}); expected a JointTrajectory.to_json file"
            ) from exc
        if not isinstance(data, dict):
            raise DataFileError(
                f"{p}: expected a JSON object with keys {list(_JSON_KEYS)}, got {type(data).__name__}"
            )
        missing = [k for k in _JSON_KEYS if k not in data]
        if missing:
            raise DataFileError(f"{p}: missing keys {missing}; expected keys {list(_JSON_KEYS)}")
        names = data["joint_names"]
        if not isinstance(names, list) or not all(isinstance(s, str) for s in names):
            raise DataFileError(f"{p}: joint_names: expected a list of strings, got {names!r:.80}")
        try:
            return cls(data["t"], data["q"], data["qd"], data["qdd"], tuple(names), data["gripper"])
        except InputError as exc:
            raise DataFileError(f"{p}: {exc}") from exc

    def csv_header(self) -> list[str]:
        """``time_from_start``, the joint names, ``<joint>_velocity``..., ``<joint>_acceleration``...,
        ``gripper`` (unnamed joints are called ``joint_1``..``joint_n``)."""
        names = self.joint_names or tuple(f"joint_{i + 1}" for i in range(self.n_joints))
        return [
            "time_from_start",
            *names,
            *(f"{s}_velocity" for s in names),
            *(f"{s}_acceleration" for s in names),
            "gripper",
        ]

    def to_csv(self, path: str | os.PathLike[str]) -> Path:
        """Writes a CSV file: the :meth:`csv_header` row, then one row per sample (seconds, rad, rad/s, rad/s^2,
        gripper command 0..1); atomically. Returns the path.

        Raises:
            InputError: Samples more than 20 ms apart (resample first), or the folder does not exist.
        """
        self._check_spacing("to_csv")
        assert self.gripper is not None
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(self.csv_header())
        rows = np.column_stack([self.t, self.q, self.qd, self.qdd, self.gripper])
        w.writerows(rows.tolist())
        return _atomic_write(path, buf.getvalue())

    @classmethod
    def hold(
        cls,
        q: object,
        duration: float,
        *,
        gripper: float,
        dt: float = 0.01,
        joint_names: Sequence[str] = (),
    ) -> JointTrajectory:
        """A stationary segment at ``q`` for ``duration`` seconds with a constant gripper command (for
        closing or opening the gripper), sampled every ``dt`` plus the exact end.

        Args:
            q: Joint angles, shape (n,), radians.
            duration: Seconds >= 0 (0: one sample).
            gripper: Command 0.0 (open) .. 1.0 (closed).
        """
        qa = np.asarray(q, dtype=np.float64)
        if qa.ndim != 1 or qa.size < 1 or not np.all(np.isfinite(qa)):
            raise InputError(f"q: expected finite joint angles of shape (n,), got shape {qa.shape}")
        if not (np.isfinite(duration) and duration >= 0):
            raise InputError(f"duration: expected seconds >= 0, got {duration!r}")
        if not (np.isfinite(dt) and dt > 0):
            raise InputError(f"dt: expected seconds > 0, got {dt!r}")
        if not isinstance(gripper, int | float | np.number) or not 0.0 <= float(gripper) <= 1.0:
            raise InputError(f"gripper: expected a command in [0, 1] (0 open, 1 closed), got {gripper!r}")
        t = _sample_times(float(duration), dt)
        z = np.zeros((t.size, qa.size))
        return cls(
            t, np.tile(qa, (t.size, 1)), z, z.copy(), tuple(joint_names), np.full(t.size, float(gripper))
        )

    @classmethod
    def concatenate(cls, parts: Sequence[JointTrajectory]) -> JointTrajectory:
        """The parts one after the other, each shifted to start when the previous one ends.

        Where the last q of a part equals the first q of the next within 1e-9 rad, the duplicated boundary
        sample is dropped (the next part's first sample; its gripper command starts with its second sample).

        Raises:
            InputError: No parts, different joint counts or names, or parts that do not meet (the message
                says at which junction and how far apart).
        """
        parts = list(parts)
        if not parts or not all(isinstance(p, JointTrajectory) for p in parts):
            raise InputError(f"parts: expected one or more JointTrajectory, got {parts!r:.80}")
        n = parts[0].n_joints
        names = next((p.joint_names for p in parts if p.joint_names), ())
        for k, p in enumerate(parts):
            if p.n_joints != n or (p.joint_names and p.joint_names != names):
                raise InputError(
                    f"parts[{k}]: expected {n} joints named {names}, got {p.n_joints} named {p.joint_names}"
                )
        ts, qs, qds, qdds, gs = [parts[0].t], [parts[0].q], [parts[0].qd], [parts[0].qdd], [parts[0].gripper]
        end = parts[0].duration
        for k in range(1, len(parts)):
            prev, p = parts[k - 1], parts[k]
            gap = np.abs(p.q[0] - prev.q[-1])
            if gap.max() > 1e-9:
                j = int(np.argmax(gap))
                raise InputError(
                    f"concatenate: parts {k - 1} and {k} do not meet (junction {k}): the last q of part {k - 1} "
                    f"and the first q of part {k} differ by {gap.max():.3g} rad at joint {j} (max 1e-9); "
                    "plan the next part from where the previous one ends"
                )
            ts.append(p.t[1:] + end)
            qs.append(p.q[1:])
            qds.append(p.qd[1:])
            qdds.append(p.qdd[1:])
            gs.append(p.gripper[1:])  # type: ignore[index]
            end += p.duration
        return cls(
            np.concatenate(ts),
            np.concatenate(qs),
            np.concatenate(qds),
            np.concatenate(qdds),
            names,
            np.concatenate(gs),  # type: ignore[arg-type]
        )


def _sample_times(duration: float, dt: float) -> np.ndarray:
    """0, dt, 2 dt, ... below ``duration``, then ``duration`` itself (just 0 for a zero duration)."""
    t = np.arange(0.0, duration, dt)
    return np.r_[t, duration] if t.size == 0 or duration - t[-1] > 1e-9 else t


def _lerp_columns(t: np.ndarray, ts: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Each column of ``a`` (samples at ``ts``) linearly interpolated at times ``t``: shape (len(t), n)."""
    return np.stack([np.interp(t, ts, a[:, i]) for i in range(a.shape[1])], axis=1)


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


def _ompl_seed(seed: int) -> None:
    # OMPL wants a seed > 0 and logs an error (but reseeds all the same) once sampling has started
    level = ou.getLogLevel()
    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    try:
        ou.RNG.setSeed(seed + 1)
    finally:
        ou.setLogLevel(level)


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
    path = ta.SplineInterpolator(s, D, bc_type=_BC)
    vmax, amax = robot.v_max * vel_scale, robot.a_max * acc_scale
    cons = [
        constraint.JointVelocityConstraint(np.stack([-vmax, vmax], 1)),
        constraint.JointAccelerationConstraint(np.stack([-amax, amax], 1)),
    ]
    fine = dt if check_dt is None else min(dt, check_dt)
    for attempt in range(3):  # constraints hold at grid points only: refine the grid if samples break them
        g = grid * 2**attempt
        inst = algo.TOPPRA(
            cons, path, gridpoints=np.linspace(*path.path_interval, g), parametrizer="ParametrizeConstAccel"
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


def _sample(traj: object, T: float, dt: float, W: np.ndarray, names: tuple[str, ...] = ()) -> JointTrajectory:
    t = _sample_times(T, dt)
    q, qd, qdd = (np.asarray(traj(t, k), dtype=np.float64) for k in range(3))  # type: ignore[operator]
    q[0], q[-1] = W[0], W[-1]
    qd[0] = qd[-1] = 0.0
    return JointTrajectory(t, q, qd, qdd, names)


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
    **retime_kw: object,
) -> JointTrajectory:
    """:func:`plan_path` then :func:`retime`, re-checked against ``world`` every ``check_dt`` seconds
    (None: only at the returned samples).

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
    return retime(world.robot, W, world=world, check_dt=check_dt, **retime_kw)  # type: ignore[arg-type]
