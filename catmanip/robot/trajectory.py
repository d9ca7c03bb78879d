# SPDX-License-Identifier: BSD-3-Clause
"""The timed joint trajectory that planning produces and that execution and previews consume.

:class:`JointTrajectory` holds times, positions, velocities, accelerations and a gripper command per sample,
validated and read-only, and reads and writes the JSON and CSV trajectory files. This module needs numpy
only (no planner, no retimer, no robot model): a reader of trajectory files, the simulator and the meshcat
preview import it without loading OMPL or toppra.
"""

from __future__ import annotations

import csv
import io
import json
import os
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from catmanip._checks import check_json_numbers
from catmanip._files import finish_atomic_write
from catmanip.exceptions import DataFileError, InputError

__all__ = ["MAX_FILE_DT", "JointTrajectory", "sample_times"]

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
    finish_atomic_write(fd, tmp, dest, text)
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
        t = sample_times(self.duration, dt)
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
            for key in ("t", "q", "qd", "qdd", "gripper"):
                if key != "gripper" or data[key] is not None:
                    check_json_numbers(data[key], key)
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
        t = sample_times(float(duration), dt)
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
        ts, qs, qds, qdds = [parts[0].t], [parts[0].q], [parts[0].qd], [parts[0].qdd]
        gs = [_commands(parts[0])]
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
            gs.append(_commands(p)[1:])
            end += p.duration
        return cls(
            np.concatenate(ts),
            np.concatenate(qs),
            np.concatenate(qds),
            np.concatenate(qdds),
            names,
            np.concatenate(gs),
        )


def sample_times(duration: float, dt: float) -> np.ndarray:
    """The sample times of a trajectory of ``duration`` seconds: 0, dt, 2 dt, ... below ``duration``, then
    ``duration`` itself (just 0 for a zero duration). Shape (M,), float64, seconds; ``dt`` > 0."""
    t = np.arange(0.0, duration, dt)
    return np.r_[t, duration] if t.size == 0 or duration - t[-1] > 1e-9 else t


def _lerp_columns(t: np.ndarray, ts: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Each column of ``a`` (samples at ``ts``) linearly interpolated at times ``t``: shape (len(t), n)."""
    return np.stack([np.interp(t, ts, a[:, i]) for i in range(a.shape[1])], axis=1)


def _commands(trajectory: JointTrajectory) -> np.ndarray:
    """The gripper command of every sample (a validated trajectory always has them; None reads as open)."""
    g = trajectory.gripper
    return np.zeros(trajectory.t.size) if g is None else g
