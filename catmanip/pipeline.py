# SPDX-License-Identifier: BSD-3-Clause
"""A recording planned end to end: frame → observation → obstacles → task plan.

Glue above the stages, in the order of the data flow: one frame of a recording (:mod:`catmanip.io`) is
segmented (:mod:`catmanip.perception`), the collision world is built from what the camera saw
(:func:`catmanip.robot.scene_obstacles`) and the two decisions (:mod:`catmanip.decision`) are planned into
one trajectory (:func:`catmanip.robot.plan_task`).

The decisions are given (in the observed objects' PCA frames, as the learned policies will give them) or,
on simulated test scenes, taken from the scene's ground truth: then the observed objects are named after
the simulator's objects (:func:`match_truth_objects`) and the scene's own gripper is left out of the
obstacles, since the robot takes its place. Truth is read here for evaluation and test-scene planning
only; the stages below never read it.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from catmanip._checks import check_transform
from catmanip.decision import Decision, decisions_from_truth
from catmanip.exceptions import DataFileError, InputError
from catmanip.io.recording import open_recording
from catmanip.io.truth import SceneTruth
from catmanip.perception import SceneObservation, SceneParams, depth_to_cloud, observe_scene
from catmanip.robot.collision import Obstacle
from catmanip.robot.model import RobotModel
from catmanip.robot.obstacles import scene_obstacles
from catmanip.robot.task_plan import RobotPlacement, TaskPlan, plan_task, task_symmetry

__all__ = ["PlannedScene", "match_truth_objects", "plan_recording"]


@dataclass(frozen=True)
class PlannedScene:
    """A recording planned end to end (see :func:`plan_recording`).

    Attributes:
        plan: The task plan.
        observation: The segmented frame the collision world came from (camera frame).
        T_world_camera: (4, 4) camera pose.
        obstacles: The world-frame obstacles (table first).
        names: Obstacle name of each observed object id.
        frames: World frames (4, 4) the decisions are expressed in, by object name.
        decisions: The (grasp, place) decisions.
        source: ``"truth"`` or ``"decisions"``.
    """

    plan: TaskPlan
    observation: SceneObservation
    T_world_camera: np.ndarray
    obstacles: tuple[Obstacle, ...]
    names: dict[int, str]
    frames: dict[str, np.ndarray]
    decisions: tuple[Decision, Decision]
    source: str


def match_truth_objects(
    observation: SceneObservation,
    T_world_camera: np.ndarray,
    truth: SceneTruth,
    frame: int = 0,
    tolerance: float = 0.05,
) -> dict[int, str]:
    """Names of the observed objects after the simulator's objects.

    Each truth object's visible centre (its frame origin raised by half its height; for an agent, whose
    frame is at its grasp point, its frame origin less 0.1 m) is matched to the nearest observed centroid
    (world frame, within ``tolerance`` metres, one to one, nearest pairs first).

    Args:
        observation: The segmented frame (camera frame).
        T_world_camera: (4, 4) camera pose.
        truth: The scene's ground truth (:meth:`~catmanip.io.Recording.truth`).
        frame: The frame whose object poses are matched.
        tolerance: Largest centre distance of a match, metres.

    Returns:
        The truth name of each matched observed object id; unmatched observations keep no name.
    """
    T_world_camera = check_transform(T_world_camera, "T_world_camera", tol=1e-5)
    poses = truth.poses(frame)
    cand = []
    for o in observation.objects:
        c = T_world_camera[:3, :3] @ o.centroid + T_world_camera[:3, 3]
        for t in truth.objects:
            T = poses[t.name]
            centre = T[:3, 3] + T[:3, 2] * 0.5 * t.height
            d = float(np.linalg.norm(c - centre))
            if t.is_agent:  # its frame is at the grasp point, its body around
                d = max(0.0, float(np.linalg.norm(c - T[:3, 3])) - 0.1)
            cand.append((d, o.id, t.name))
    names: dict[int, str] = {}
    used: set[str] = set()
    for d, oid, nm in sorted(cand):
        if d <= tolerance and oid not in names and nm not in used:
            names[oid] = nm
            used.add(nm)
    return names


def _names_by_pixels(labels: np.ndarray, pixels: Mapping[str, np.ndarray]) -> dict[int, str]:
    """Each named pixel set's name given to the observed object that holds most of its pixels."""
    flat = np.asarray(labels).reshape(-1)
    names: dict[int, str] = {}
    for name, pix in pixels.items():
        ids = flat[np.asarray(pix, dtype=np.int64)]
        ids = ids[ids >= 0]
        if len(ids) == 0:
            raise InputError(f"the object {name!r} is not among the objects segmented for planning")
        best = int(np.bincount(ids).argmax())
        if best in names:
            raise InputError(f"the objects {names[best]!r} and {name!r} are one segment for planning")
        names[best] = name
    return names


def plan_recording(
    path: str | Path,
    robot: RobotModel,
    *,
    decisions: tuple[Decision, Decision] | None = None,
    placement: RobotPlacement | None = None,
    frame: int = 0,
    params: SceneParams | None = None,
    frames: Mapping[str, np.ndarray] | None = None,
    object_pixels: Mapping[str, np.ndarray] | None = None,
    exclude_pixels: np.ndarray | None = None,
    **plan_kw: Any,
) -> PlannedScene:
    """Segments frame ``frame`` of a recording, builds the collision world and plans the task.

    Args:
        path: A recording folder (camera.json with ``T_world_camera``, depth/, color/).
        robot: The arm.
        decisions: The (grasp, place) decisions in the observed objects' PCA frames, with objects named
            ``"object_<id>"``; None: the ideal decisions of the scene's ``truth.json`` (simulated test scenes;
            the objects are then named after truth by :func:`match_truth_objects`, and observations of the
            scene's own gripper or hand are left out, since the robot takes its place).
        placement: Robot placement; default :class:`~catmanip.robot.RobotPlacement` with the recording's
            camera pose.
        frame: Frame index.
        params: Segmentation parameters (default :class:`~catmanip.perception.SceneParams`).
        frames: With ``decisions``: the world frames their objects are expressed in, by name, instead of
            the observed objects' PCA frames (a learned policy's, :func:`catmanip.learn.act.decide_scene`).
        object_pixels: With ``frames``: the pixels (row-major indices) of each named object in ``frame``;
            the observed object holding most of an entry's pixels gets its name.
        exclude_pixels: Pixels of a body the robot replaces (a test scene's own gripper): observed objects
            mostly made of them are left out of the obstacles.
        **plan_kw: Passed to :func:`~catmanip.robot.plan_task` (``seed``, ``planner``, ``timeout``,
            ``q_start``, ...).

    Raises:
        DataFileError: Unreadable recording or truth.
        InputError: No camera pose, no objects observed, the task's objects not observed.
        PerceptionError: No support plane in view.
        IKError, PlanningError: As :func:`~catmanip.robot.plan_task`.
    """
    rec = open_recording(path)
    placement = placement or RobotPlacement()
    T_world_camera = placement.T_world_camera if placement.T_world_camera is not None else rec.T_world_camera
    if T_world_camera is None:
        raise InputError(
            f"'{path}': no camera pose: camera.json has no T_world_camera and the placement gives none; "
            "calibrate the camera and pass it in the placement file"
        )
    rgbd = rec.frame(frame)
    cloud = depth_to_cloud(rgbd.depth, rgbd.intrinsics)
    obs = observe_scene(cloud, rgbd.color, params=params)
    if not obs.objects:
        raise InputError(f"'{path}' frame {frame}: no objects on the table, nothing to manipulate")
    if decisions is None:
        truth = rec.truth()
        names = match_truth_objects(obs, T_world_camera, truth, frame)
        agents = set(truth.agents)
        try:
            decisions = decisions_from_truth(truth)
        except DataFileError as err:  # the steps of the scene's truth.json: name the file
            raise DataFileError(f"'{rec.path / 'truth.json'}': {err}") from None
        tool_kp = truth.object(decisions[1].tool).keypoints
        plan_kw.setdefault("symmetry", task_symmetry(decisions[0].task, tool_kp))
        frames = dict(truth.poses(frame))
        source = "truth"
    elif frames is not None:
        names, source = _names_by_pixels(obs.labels, object_pixels or {}), "decisions"
        agents = set()
        if exclude_pixels is not None and len(exclude_pixels):
            labels = np.asarray(obs.labels).reshape(-1)
            for o in obs.objects:
                mine = np.count_nonzero(labels == o.id)
                if mine and np.count_nonzero(labels[exclude_pixels] == o.id) > 0.5 * mine:
                    agents.add(names.get(o.id, f"object_{o.id}"))
        frames = dict(frames)
    else:
        names, agents, source = {}, set(), "decisions"
        frames = {f"object_{o.id}": T_world_camera @ o.T_camera_object for o in obs.objects}
    obstacles = scene_obstacles(obs, T_world_camera, names=names, cloud=cloud)
    obstacles = [o for o in obstacles if o.name not in agents]
    plan = plan_task(
        robot, obstacles, decisions[0], decisions[1], frames, T_world_base=placement.T_world_base, **plan_kw
    )
    return PlannedScene(plan, obs, T_world_camera, tuple(obstacles), names, frames, decisions, source)
