# SPDX-License-Identifier: BSD-3-Clause
"""The simulator's ground truth of a recording (``truth.json``), read into a frozen :class:`SceneTruth`.

Ground truth is what the simulator knows and a camera does not: every object's category, generating
parameters, colour and keypoints, its pose in every frame, and the ideal decisions of the task's two steps.
It is read only by evaluation (judging a result, naming observed objects after the simulator's) and by
planning on simulated test scenes with the ideal keyposes; never by labelling or learning, which see only
what a camera gives (colour, depth, intrinsics). Real recordings have no truth.json.

The file (written by :mod:`catmanip.sim.demos`) is one JSON object::

    task        one of catmanip.tasks.TASKS
    split       "train" or "test"                     kind   "demonstration" or "test_scene"
    agent       name of the object that acts (the hand or the gripper; step 1's tool)
    camera      {"width", "height", "fx", "fy", "cx", "cy", "depth_scale"[, "T_world_camera"]}
    objects     [{"name", "category", "instance_id", "mask_value", "params", "color", "keypoints",
                  "height", "source"}, ...]   (mask_value 2 + i is object i's value in masks/)
    frames      [{name: T_world_object (4x4), ...}, ...]   one entry per recorded frame, every object
    steps       [{"step", "tool", "target", "T_target_tool" (4x4)[, "key_frame"]}, ...]
    ideal_place {"T_target_tool"}   demonstrations: the step-2 keypose the demonstrator aimed at
    success, metrics                demonstrations: the task's criterion on the result

Object frames are the object models' own (origin at the footprint centre, resting on z = 0, z up); poses
are (4, 4) float64 ``T_a_b``, metres. Every array of a :class:`SceneTruth` is read-only.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from catmanip._checks import check_json_transform
from catmanip.exceptions import DataFileError, InputError
from catmanip.io.camera import CameraIntrinsics
from catmanip.tasks import AGENT_CATEGORIES, TASKS

__all__ = ["SceneTruth", "TruthObject", "TruthStep", "read_truth"]

#: Tolerance of the rigid-transform check on the poses of truth.json (they are written at full precision).
POSE_TOL = 1e-6

_FIX = "write it again with catmanip generate"


@dataclass(frozen=True, eq=False)
class TruthObject:
    """One object of a simulated scene.

    Attributes:
        name: Unique in the scene.
        category: ``"box"``, ``"bottle"``, ..., ``"hand"`` or ``"gripper"`` (agents), or a user mesh's.
        params: The generating parameters (metres, proportions), read-only.
        color: RGB, 0-255.
        height: Height of the model above its base, metres.
        keypoints: Named (3,) float64 read-only points in the object frame, metres.
        source: ``"procedural"`` or the path of a user mesh.
        instance_id: Its instance id in the simulator (1 + its index).
        mask_value: Its value in the recording's instance masks (2 + its index).
    """

    name: str
    category: str
    params: Mapping[str, float]
    color: tuple[int, int, int]
    height: float
    keypoints: Mapping[str, np.ndarray]
    source: str
    instance_id: int
    mask_value: int

    @property
    def is_agent(self) -> bool:
        """Whether it is the scene's hand or gripper (:data:`catmanip.tasks.AGENT_CATEGORIES`)."""
        return self.category in AGENT_CATEGORIES


@dataclass(frozen=True, eq=False)
class TruthStep:
    """The ideal decision of one step, in object-model frames.

    Attributes:
        step: 1 (the agent grasps the tool) or 2 (the tool relative to the target).
        tool: Name of the tool object (step 1: the agent).
        target: Name of the target object (step 1: the object grasped).
        T_target_tool: (4, 4) float64 read-only pose of the tool's frame in the target's frame.
        key_frame: Demonstrations: the frame at which the step's keypose is reached; None in test scenes.
    """

    step: int
    tool: str
    target: str
    T_target_tool: np.ndarray
    key_frame: int | None = None


@dataclass(frozen=True, eq=False)
class SceneTruth:
    """The ground truth of one simulated recording (see the module's description of ``truth.json``).

    Attributes:
        task: The task.
        objects: Every object of the scene, in instance order (agents included).
        frames: Per recorded frame, every object's (4, 4) float64 read-only ``T_world_object`` by name.
        steps: The ideal decisions of the steps (two in scenes from catmanip generate).
        intrinsics: The camera's intrinsics, or None when truth.json has no camera.
        T_world_camera: (4, 4) float64 read-only camera pose, or None.
        split: ``"train"`` or ``"test"``, or None when not recorded.
        kind: ``"demonstration"`` or ``"test_scene"``, or None.
        agent: Name of the agent object, or None.
        T_target_tool_ideal: Demonstrations: (4, 4) read-only, the step-2 keypose the demonstrator aimed at
            (the task's ideal keypose with the demonstration's variation; ``steps[1]`` holds the one
            reached), or None.
        success: Demonstrations: whether the result met the task's criterion; None in test scenes.
        metrics: Demonstrations: the criterion's measures, read-only.
        grasped_frame: Test scenes: the frame in which the gripper holds the tool (step 2 is decided on
            it), or None (demonstrations, and test scenes written before it existed).
    """

    task: str
    objects: tuple[TruthObject, ...]
    frames: tuple[Mapping[str, np.ndarray], ...]
    steps: tuple[TruthStep, ...]
    intrinsics: CameraIntrinsics | None = None
    T_world_camera: np.ndarray | None = None
    split: str | None = None
    kind: str | None = None
    agent: str | None = None
    T_target_tool_ideal: np.ndarray | None = None
    success: bool | None = None
    metrics: Mapping[str, float] = field(default_factory=lambda: MappingProxyType({}))
    grasped_frame: int | None = None

    @property
    def num_frames(self) -> int:
        """Number of recorded frames."""
        return len(self.frames)

    @property
    def agents(self) -> tuple[str, ...]:
        """Names of the agent objects (the hand, the gripper)."""
        return tuple(o.name for o in self.objects if o.is_agent)

    def object(self, name: str) -> TruthObject:
        """The object named ``name``; :class:`InputError` when there is none."""
        for o in self.objects:
            if o.name == name:
                return o
        raise InputError(f"truth: no object named {name!r}; the scene has {[o.name for o in self.objects]}")

    def poses(self, frame: int = 0) -> Mapping[str, np.ndarray]:
        """Every object's (4, 4) ``T_world_object`` at ``frame``; :class:`InputError` for a frame out of range."""
        if (
            isinstance(frame, bool)
            or not isinstance(frame, int | np.integer)
            or not 0 <= frame < len(self.frames)
        ):
            raise InputError(
                f"frame: expected an index 0..{len(self.frames) - 1} into truth's frames, got {frame!r}"
            )
        return self.frames[int(frame)]

    @staticmethod
    def from_dict(data: Any, where: str = "truth") -> SceneTruth:
        """Validates a parsed ``truth.json`` and builds the :class:`SceneTruth`.

        Args:
            data: The parsed JSON.
            where: Where it came from, for messages (a path).

        Raises:
            DataFileError: Anything that does not match the schema, saying where and what was expected.
        """
        return _parse(data, where)


def read_truth(path: str | Path) -> SceneTruth:
    """Reads a ``truth.json`` (or the one in a recording folder).

    Raises:
        DataFileError: The file is missing, is not JSON, or does not match the schema.
    """
    path = Path(path)
    file = path / "truth.json" if path.is_dir() else path
    try:
        text = file.read_text()
    except FileNotFoundError:
        raise DataFileError(
            f"'{file}' does not exist: expected a simulated scene's truth.json (real recordings have none)"
        ) from None
    except (OSError, UnicodeDecodeError) as err:
        raise DataFileError(f"'{file}' is not readable ({err})") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as err:
        raise DataFileError(f"'{file}' is not valid JSON ({err}); {_FIX}") from None
    return _parse(data, f"'{file}'")


# ----------------------------------------------------------------------------------------------- parsing


def _kind(value: object) -> str:
    if isinstance(value, dict):
        return "an object"
    if isinstance(value, list):
        return f"a list of {len(value)}"
    return f"{type(value).__name__} {value!r:.60}"


def _fail(where: str, what: str, expected: str, got: object) -> DataFileError:
    return DataFileError(f"{where}: {what}: expected {expected}, got {_kind(got)}; {_FIX}")


def _str(where: str, what: str, value: object) -> str:
    if not isinstance(value, str) or not value:
        raise _fail(where, what, "a non-empty string", value)
    return value


def _int(where: str, what: str, value: object, low: int = 0) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise _fail(where, what, f"an integer >= {low}", value)
    return value


def _number(where: str, what: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise _fail(where, what, "a finite number", value)
    return float(value)


def _pose(where: str, what: str, value: object) -> np.ndarray:
    try:
        return check_json_transform(value, what, tol=POSE_TOL, readonly=True)
    except InputError as err:
        raise DataFileError(f"{where}: {err}; {_FIX}") from None


def _point(where: str, what: str, value: object) -> np.ndarray:
    if not isinstance(value, list) or len(value) != 3:
        raise _fail(where, what, "a point [x, y, z] (metres)", value)
    p = np.array([_number(where, what, v) for v in value], dtype=np.float64)
    p.setflags(write=False)
    return p


def _object(where: str, k: int, raw: object) -> TruthObject:
    what = f"objects[{k}]"
    if not isinstance(raw, dict):
        raise _fail(where, what, "an object with name, category, params, color, height", raw)
    missing = [key for key in ("name", "category", "params", "color", "height") if key not in raw]
    if missing:
        raise DataFileError(f"{where}: {what}: missing keys {missing}; {_FIX}")
    name = _str(where, f"{what}.name", raw["name"])
    what = f"object {name!r}"
    params, color, keypoints = raw["params"], raw["color"], raw.get("keypoints", {})
    if not isinstance(params, dict):
        raise _fail(where, f"{what} params", "an object of numbers", params)
    if (
        not isinstance(color, list)
        or len(color) != 3
        or not all(isinstance(c, int) and not isinstance(c, bool) and 0 <= c <= 255 for c in color)
    ):
        raise _fail(where, f"{what} color", "[r, g, b] integers 0..255", color)
    if not isinstance(keypoints, dict):
        raise _fail(where, f"{what} keypoints", "an object of points", keypoints)
    height = _number(where, f"{what} height", raw["height"])
    if height < 0:
        raise _fail(where, f"{what} height", "metres >= 0", raw["height"])
    return TruthObject(
        name=name,
        category=_str(where, f"{what} category", raw["category"]),
        params=MappingProxyType({str(p): _number(where, f"{what} params.{p}", v) for p, v in params.items()}),
        color=(color[0], color[1], color[2]),
        height=height,
        keypoints=MappingProxyType(
            {str(p): _point(where, f"{what} keypoints.{p}", v) for p, v in keypoints.items()}
        ),
        source=_str(where, f"{what} source", raw.get("source", "procedural")),
        instance_id=_int(where, f"{what} instance_id", raw.get("instance_id", k + 1), 1),
        mask_value=_int(where, f"{what} mask_value", raw.get("mask_value", k + 2), 2),
    )


def _frame(where: str, f: int, raw: object, names: list[str]) -> Mapping[str, np.ndarray]:
    what = f"frames[{f}]"
    if not isinstance(raw, dict):
        raise _fail(where, what, "an object of 4x4 poses by object name", raw)
    if set(raw) != set(names):
        missing = sorted(set(names) - set(raw))
        extra = sorted(set(raw) - set(names))
        raise DataFileError(
            f"{where}: {what}: expected a pose for every object {names}, "
            f"{'missing ' + str(missing) if missing else ''}{' and ' if missing and extra else ''}"
            f"{'poses of unknown objects ' + str(extra) if extra else ''}; {_FIX}"
        )
    return MappingProxyType({n: _pose(where, f"{what}[{n!r}]", raw[n]) for n in names})


def _step(where: str, k: int, raw: object, names: list[str], num_frames: int) -> TruthStep:
    what = f"steps[{k}]"
    if not isinstance(raw, dict):
        raise _fail(where, what, "an object with step, tool, target, T_target_tool", raw)
    missing = [key for key in ("step", "tool", "target", "T_target_tool") if key not in raw]
    if missing:
        raise DataFileError(f"{where}: {what}: missing keys {missing}; {_FIX}")
    step = raw["step"]
    if isinstance(step, bool) or not isinstance(step, int) or step not in (1, 2):
        raise _fail(where, f"{what}.step", "1 or 2", step)
    tool = _str(where, f"{what}.tool", raw["tool"])
    target = _str(where, f"{what}.target", raw["target"])
    for role, name in (("tool", tool), ("target", target)):
        if name not in names:
            raise DataFileError(f"{where}: {what}.{role}: {name!r} is not one of the objects {names}; {_FIX}")
    key_frame = raw.get("key_frame")
    if key_frame is not None:
        key_frame = _int(where, f"{what}.key_frame", key_frame)
        if key_frame >= num_frames:
            raise _fail(where, f"{what}.key_frame", f"a frame index below {num_frames}", key_frame)
    return TruthStep(
        step, tool, target, _pose(where, f"{what}.T_target_tool", raw["T_target_tool"]), key_frame
    )


def _optional_str(where: str, data: dict, key: str) -> str | None:
    return None if data.get(key) is None else _str(where, key, data[key])


def _parse(data: object, where: str) -> SceneTruth:
    if not isinstance(data, dict):
        raise _fail(where, "truth", "a JSON object with task, objects, frames and steps", data)
    missing = [key for key in ("task", "objects", "frames", "steps") if key not in data]
    if missing:
        raise DataFileError(
            f"{where}: expected the keys task, objects, frames and steps of a simulated scene's truth, "
            f"missing {missing}; {_FIX}"
        )
    task = data["task"]
    if task not in TASKS:
        raise _fail(where, "task", f"one of {list(TASKS)}", task)
    raw_objects, raw_frames, raw_steps = data["objects"], data["frames"], data["steps"]
    if not isinstance(raw_objects, list) or not raw_objects:
        raise _fail(where, "objects", "a non-empty list of objects", raw_objects)
    objects = tuple(_object(where, k, o) for k, o in enumerate(raw_objects))
    names = [o.name for o in objects]
    if len(set(names)) != len(names):
        raise DataFileError(f"{where}: objects: expected unique names, got {names}; {_FIX}")
    if not isinstance(raw_frames, list) or not raw_frames:
        raise _fail(where, "frames", "a list of at least one frame of object poses", raw_frames)
    frames = tuple(_frame(where, f, raw, names) for f, raw in enumerate(raw_frames))
    if not isinstance(raw_steps, list):
        raise _fail(where, "steps", "a list of steps", raw_steps)
    steps = tuple(_step(where, k, s, names, len(frames)) for k, s in enumerate(raw_steps))
    intrinsics, T_world_camera = _camera(where, data.get("camera"))
    agent = _optional_str(where, data, "agent")
    if agent is not None and agent not in names:
        raise DataFileError(f"{where}: agent: {agent!r} is not one of the objects {names}; {_FIX}")
    ideal = data.get("ideal_place")
    if ideal is not None and not (isinstance(ideal, dict) and "T_target_tool" in ideal):
        raise _fail(where, "ideal_place", "an object with T_target_tool", ideal)
    success = data.get("success")
    if success is not None and not isinstance(success, bool):
        raise _fail(where, "success", "true, false or null", success)
    metrics = data.get("metrics", {})
    if not isinstance(metrics, dict):
        raise _fail(where, "metrics", "an object of numbers", metrics)
    grasped = data.get("grasped")
    grasped_frame = None
    if grasped is not None:
        if not isinstance(grasped, dict) or "frame" not in grasped:
            raise _fail(where, "grasped", "an object with frame, tool, T_gripper_tool", grasped)
        grasped_frame = _int(where, "grasped.frame", grasped["frame"])
        if grasped_frame >= len(frames):
            raise DataFileError(
                f"{where}: grasped.frame: expected a frame index 0..{len(frames) - 1}, got {grasped_frame}; {_FIX}"
            )
    return SceneTruth(
        task=task,
        objects=objects,
        frames=frames,
        steps=steps,
        intrinsics=intrinsics,
        T_world_camera=T_world_camera,
        split=_optional_str(where, data, "split"),
        kind=_optional_str(where, data, "kind"),
        agent=agent,
        T_target_tool_ideal=None
        if ideal is None
        else _pose(where, "ideal_place.T_target_tool", ideal["T_target_tool"]),
        success=success,
        metrics=MappingProxyType({str(k): _number(where, f"metrics.{k}", v) for k, v in metrics.items()}),
        grasped_frame=grasped_frame,
    )


def _camera(where: str, raw: object) -> tuple[CameraIntrinsics | None, np.ndarray | None]:
    if raw is None:
        return None, None
    if not isinstance(raw, dict):
        raise _fail(where, "camera", "an object with the camera.json keys", raw)
    try:
        intrinsics = CameraIntrinsics.from_dict(raw)
    except InputError as err:
        raise DataFileError(f"{where}: the camera entry does not describe a camera ({err}); {_FIX}") from None
    pose = raw.get("T_world_camera")
    return intrinsics, None if pose is None else _pose(where, "camera.T_world_camera", pose)
