# SPDX-License-Identifier: BSD-3-Clause
"""A learned policy run closed loop with the robot in the simulated world: observe, decide, grasp, observe
again, decide, place, judge.

One trial on a test scene (:meth:`ClosedLoop.run`):

1. The scene's objects are rebuilt in MuJoCo at their frame-0 poses (procedural objects from their
   parameters, user meshes from their files), with the robot at its placement; the robot starts with its
   gripper where the test scene put the gripper (the scripted gripper of a test scene stands for the robot's),
   reached by IK. The camera renders RGB-D as a test scene's frames were rendered (the same depth noise),
   stored as 16-bit millimetres as a RealSense gives them.
2. **Observe**: the arm's points are dropped from the frame (:class:`catmanip.robot.self_filter.SelfFilter`:
   points within a margin of the arm's collision geometry at the joint states the robot reports), the frame
   is segmented and each segment becomes a record; the points inside the gripper's geometry at its pose are the
   hand (:func:`catmanip.learn.observe.observe_scene_records`).
3. **Step 1**: the policy picks the object to grasp and the grasp keypose (tool = the hand);
   :func:`catmanip.robot.task_plan.plan_grasp` plans pre-grasp, approach, close and lift against the
   observed obstacles (hulls of the segments, the gripper's left out), and the robot executes it.
4. **Observe again** with the object held: the grasped object is the record seen before the grasp, moved
   with the gripper since the grasp (:func:`catmanip.learn.observe.carried_scene`, as the static evaluation
   sees it); the policy picks the target and the keypose (tool = the grasped object);
   :func:`catmanip.robot.task_plan.plan_place` plans carry, place, release or hold, retreat; it executes.
5. Physics settles and :func:`catmanip.tasks.evaluate` judges the final state.

Only the judging reads the simulator's truth (which objects the decided segments are, their final poses);
everything the policy and the planner see is the camera's frame, its calibration and the robot's joint
states. A failure at any stage ends the trial as a failure with its reason (:data:`FAILURES`), never the
batch (:func:`run_trials`).
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from catmanip.decision import HAND, Decision
from catmanip.exceptions import CatmanipError, DataFileError, IKError, InputError, PlanningError

if TYPE_CHECKING:
    from catmanip.io.recording import RecordingWriter
    from catmanip.io.truth import SceneTruth
    from catmanip.learn.observe import ObservedScene
    from catmanip.perception import SceneObservation
    from catmanip.robot.model import RobotModel
    from catmanip.robot.task_plan import StagePlan, TaskPlan
    from catmanip.sim.world import World

__all__ = ["FAILURES", "ClosedLoop", "Trial", "run_trials", "scene_objects"]

#: The reasons a trial fails, in the order of the stages.
FAILURES = (
    "start out of reach",  # the robot cannot bring its gripper where the scene's gripper was
    "perception",  # no table, the gripper not in view, nothing but the gripper
    "no pair",  # the policy found no candidate pair
    "grasp out of reach",  # no IK for the grasp (or its pre-grasp)
    "no grasp path",  # no collision-free motion to the grasp, or the approach or lift is blocked
    "missed grasp",  # the fingers closed on nothing, or on another object than the one decided
    "slipped",  # the fingers closed on the object but it moved in them by more than 5 mm / 5 deg in the lift
    "place out of reach",
    "no place path",
    "dropped",  # the object left the gripper before the task's end
    "wrong pair",  # the task was done with objects the task's rule does not pick
    "missed keypose",  # the final state fails the task's criterion
    "error",  # anything else (the message says what)
)
#: A carried object that moved this much in the fingers (metres, degrees) and missed its keypose failed by
#: "slipped"; less, the keypose was missed (the message gives the motion in the fingers).
CARRY_SLIP_M = 0.02
CARRY_SLIP_DEG = 10.0
#: The trial's stages, timed.
STAGES = (
    "setup",
    "render_1",
    "observe_1",
    "decide_1",
    "plan_1",
    "execute_1",
    "render_2",
    "observe_2",
    "decide_2",
    "plan_2",
    "execute_2",
    "judge",
)


class _Failed(Exception):
    """Ends a trial: ``reason`` one of :data:`FAILURES`."""

    def __init__(self, reason: str, message: str) -> None:
        super().__init__(message)
        self.reason = reason


@dataclass
class Trial:
    """One closed-loop trial.

    Attributes:
        scene: The scene folder's name.
        task: The task.
        success: The task done with the objects its rule picks, the criterion met on the final state.
        failure: None, or one of :data:`FAILURES`; message: what happened, in words.
        grasped: The simulator's name of the object the gripper held after the grasp (evaluation), or None.
        decided: The simulator's names of the decided objects (``grasp``: step 1's target, ``target``: step 2's).
        scores: The two pairs' probabilities (NaN for a step not reached).
        metrics: The task criterion's numbers on the final state.
        timings_s: Seconds per stage (:data:`STAGES`), wall time (``render_k``: the camera's frame; ``observe_k``:
            from that frame to the records the policy reads, the arm filtered out).
        plan: The two stages joined (for previews and files), or None when step 2 was not planned.
        stages: The stage plans made.
        observation: The first frame's segmentation (for previews), T_world_camera its camera pose.
        num_frames: Frames recorded.
        start_shift: How far the gripper's start was moved toward the base to be in reach, metres.
        retried: Whether step 1 was tried again (the fingers had closed on nothing: the robot opened them,
            looked again and grasped anew); retry_reason: why, in words.
        grasp_mode: ``"friction"`` or ``"weld"`` (:mod:`catmanip.sim.gripper`).
    """

    scene: str
    task: str
    success: bool = False
    failure: str | None = None
    message: str = ""
    grasped: str | None = None
    decided: dict[str, str | None] = field(default_factory=dict)
    scores: tuple[float, float] = (math.nan, math.nan)
    metrics: dict[str, float] = field(default_factory=dict)
    timings_s: dict[str, float] = field(default_factory=dict)
    plan: TaskPlan | None = None
    stages: tuple[StagePlan, ...] = ()
    observation: SceneObservation | None = None
    T_world_camera: np.ndarray | None = None
    num_frames: int = 0
    start_shift: float = 0.0
    retried: bool = False
    retry_reason: str = ""
    grasp_mode: str = "friction"

    @property
    def total_s(self) -> float:
        """Seconds over all stages."""
        return float(sum(self.timings_s.values()))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary."""
        return {
            "scene": self.scene,
            "task": self.task,
            "success": self.success,
            "failure": self.failure,
            "message": self.message,
            "grasped": self.grasped,
            "decided": dict(self.decided),
            "scores": [None if math.isnan(s) else round(float(s), 6) for s in self.scores],
            "metrics": {k: float(v) for k, v in self.metrics.items()},
            "timings_s": {k: round(v, 4) for k, v in self.timings_s.items()},
            "total_s": round(self.total_s, 4),
            "num_frames": self.num_frames,
            "start_shift_m": round(self.start_shift, 3),
            "retried": self.retried,
            "retry_reason": self.retry_reason,
            "grasp_mode": self.grasp_mode,
        }


def scene_objects(truth: SceneTruth, frame: int = 0) -> tuple[list[Any], list[np.ndarray]]:
    """The scene's objects (agents left out) and their world poses at ``frame``
    (:func:`catmanip.sim.run_plan.scene_models`: user meshes from their files too)."""
    from catmanip.sim.run_plan import scene_models

    return scene_models(truth, frame)


class ClosedLoop:
    """Runs a policy closed loop on test scenes with one robot.

    Args:
        policy: A :class:`catmanip.learn.policy.Policy` (anything with ``task``, ``labelling_params`` and
            ``choose(scenes, step, tools=None)``).
        robot: The arm (iiwa14 by default).
        T_world_base: Its base pose (default :data:`catmanip.robot.task_plan.DEFAULT_T_WORLD_BASE`).
        seed: Seed of the planners and the depth noise.
        planner, timeout: OMPL planner and its budget per motion, seconds.
        noise: Render depth with the test scenes' noise model.
        margin: The self-filter's margin, metres.
        settle_time: Seconds of physics after the last motion.
        complete_gripper: Draw the gripper in where the arm hides it from the camera (see :meth:`observe`).
        grasp: ``"friction"`` (the physical gripper, grasps hold by friction) or ``"weld"`` (the object
            between the pads is glued to the tcp at the close); :func:`catmanip.sim.execute.build_world`.
        retry: When the fingers close on nothing (their opening says so), open them, look again and grasp
            anew, once.
    """

    def __init__(
        self,
        policy: Any,
        robot: RobotModel | None = None,
        *,
        T_world_base: np.ndarray | None = None,
        seed: int = 0,
        planner: str = "RRTConnect",
        timeout: float = 2.0,
        noise: bool = True,
        margin: float | None = None,
        settle_time: float = 1.0,
        complete_gripper: bool = True,
        grasp: str = "friction",
        retry: bool = True,
    ) -> None:
        from catmanip.robot import load_iiwa14
        from catmanip.robot.self_filter import DEFAULT_MARGIN, SelfFilter
        from catmanip.robot.task_plan import DEFAULT_T_WORLD_BASE
        from catmanip.sim.gl import select_gl_backend

        select_gl_backend()  # the frames are rendered: fail early, with the fix, if no offscreen GL works
        self.policy = policy
        self.robot = robot if robot is not None else load_iiwa14()
        self.T_world_base = np.asarray(DEFAULT_T_WORLD_BASE if T_world_base is None else T_world_base, float)
        self.filter = SelfFilter(self.robot, self.T_world_base, DEFAULT_MARGIN if margin is None else margin)
        self.boxes = self.filter.gripper_boxes()
        self.seed = int(seed)
        self.planner, self.timeout = planner, float(timeout)
        self.noise = bool(noise)
        self.settle_time = float(settle_time)
        self.complete_gripper = bool(complete_gripper)
        from catmanip.sim.execute import _check_grasp

        self.grasp = _check_grasp(grasp)
        self.retry = bool(retry)

    # ------------------------------------------------------------------------------------------ pieces

    def start_configuration(self, T_world_gripper: np.ndarray) -> tuple[np.ndarray, float]:
        """A configuration with the tcp at ``T_world_gripper``, or, where that is out of reach, at the nearest
        pose moved toward the robot's base (same orientation, in 2 cm steps up to 30 cm), and how far it moved.

        Raises:
            IKError: none of them reachable.
        """
        from catmanip.robot.ik import solve_ik

        T_goal = np.asarray(T_world_gripper, float)
        toward = self.T_world_base[:3, 3] - T_goal[:3, 3]
        toward[2] = 0.0
        toward /= max(float(np.linalg.norm(toward)), 1e-9)
        base_inv = np.linalg.inv(self.T_world_base)
        err: IKError | None = None
        for shift in np.arange(0.0, 0.301, 0.02):
            T = T_goal.copy()
            T[:3, 3] += shift * toward
            try:
                r = solve_ik(self.robot, base_inv @ T, self.robot.q_home, restarts=4, seed=self.seed)
            except IKError as e:
                err = e
                continue
            return np.asarray(r.q, dtype=np.float64), float(shift)
        assert err is not None
        raise err

    def render(self, world: World, rng: np.random.Generator | None) -> tuple[Any, np.ndarray]:
        """The camera's frame now, as a RealSense gives it (uint16 depth), and the (H, W) instance mask
        (evaluation only: ``instance + 1``)."""
        from catmanip.io.images import RGBDFrame
        from catmanip.io.recording import depth_to_png_units
        from catmanip.sim.noise import apply_depth_noise

        out = world.render(segmentation=True)
        depth = apply_depth_noise(out.depth, rng) if rng is not None else out.depth
        intr = world.intrinsics
        frame = RGBDFrame(depth_to_png_units(depth, intr.depth_scale), intr, out.color)
        assert out.instance is not None
        return frame, (out.instance + 1).astype(np.int64)

    def observe(
        self, frame: Any, q: np.ndarray, T_world_camera: np.ndarray, *, held_only: bool = False
    ) -> tuple[ObservedScene, Any, np.ndarray]:
        """The frame as the policy sees it with the robot at ``q``: the records (hand among them; with
        ``held_only`` the hand's and the held object's alone), the filtered frame, and the (H, W) mask of the
        arm's pixels dropped.

        Raises:
            InputError, PerceptionError: as :func:`catmanip.learn.observe.observe_scene_records`.
        """
        from catmanip.learn.observe import observe_scene_records

        filtered, arm = self.filter.filter_frame(frame, q, T_world_camera)
        if self.complete_gripper:
            filtered = self._complete_gripper(filtered, arm, q, T_world_camera)
        T_camera_tcp = np.linalg.inv(T_world_camera) @ self.filter.T_world_tcp(q)
        scene = observe_scene_records(
            filtered, T_camera_tcp, self.boxes, params=self.policy.labelling_params, held_only=held_only
        )
        return scene, filtered, arm

    def _complete_gripper(
        self, frame: Any, arm: np.ndarray, q: np.ndarray, T_world_camera: np.ndarray
    ) -> Any:
        """The frame with the gripper drawn in where the arm hid it: at the arm's pixels whose ray meets the
        gripper's own geometry (:func:`catmanip.robot.self_filter.gripper_view`), its depth there and the
        colour of the gripper's visible pixels. The hand is then seen whole, as a hand without an arm (the
        demonstrations' and the static test scenes') is seen."""
        from catmanip.io.images import RGBDFrame
        from catmanip.robot.self_filter import gripper_view

        view = gripper_view(self.filter, q, T_world_camera, frame.intrinsics)
        fill = arm & np.isfinite(view)
        if not arm.any() or frame.color is None:
            return frame
        seen = np.isfinite(view) & ~arm & (frame.depth > 0)
        real = frame.depth.astype(np.float64) / frame.intrinsics.depth_scale
        seen &= np.abs(real - view) < 0.01  # the gripper's own visible pixels (not an object in front)
        color = frame.color.copy()
        depth = frame.depth.copy()
        grey = np.median(frame.color[seen], axis=0) if seen.sum() >= 20 else np.array([60, 60, 64])
        depth[fill] = np.round(view[fill] * frame.intrinsics.depth_scale).astype(depth.dtype)
        color[fill] = grey.astype(np.uint8)
        # the rest of the arm's pixels: what lies behind is unknown; the colour of most of the view (the
        # table), so that no crop around an object shows the arm
        rest = arm & ~fill
        if rest.any():
            backdrop = np.median(frame.color[(frame.depth > 0) & ~arm][::97], axis=0)
            color[rest] = backdrop.astype(np.uint8)
        return RGBDFrame(depth, frame.intrinsics, color)

    # ------------------------------------------------------------------------------------------ a trial

    def run(
        self,
        scene: str | Path,
        *,
        writer: RecordingWriter | None = None,
        frame_period: float = 0.1,
    ) -> Trial:
        """One trial on a test scene (see the module docstring). Never raises for a failure of the task (the
        trial says why); raises only for a folder that is not a test scene.

        Args:
            scene: A test scene's folder (``catmanip generate --split test``).
            writer: Record the execution's frames there (demo format).
            frame_period: Seconds between recorded frames.

        Raises:
            DataFileError: not a readable scene with truth.json and a camera pose.
            InputError: a scene of another task than the policy's.
        """
        from catmanip.io.recording import open_recording

        rec = open_recording(scene)
        truth = rec.truth()
        if truth.task != self.policy.task:
            raise InputError(
                f"'{rec.path}' is a scene of {truth.task!r}; the policy is for {self.policy.task!r}"
            )
        T_world_camera = truth.T_world_camera if truth.T_world_camera is not None else rec.T_world_camera
        if T_world_camera is None:
            raise DataFileError(f"'{rec.path}': no camera pose in camera.json or truth.json")
        trial = Trial(
            scene=rec.path.name,
            task=truth.task,
            T_world_camera=np.asarray(T_world_camera, float),
            grasp_mode=self.grasp,
        )
        world = None
        try:
            world = self._trial(rec.path, truth, trial, writer, frame_period)
        except _Failed as f:
            trial.failure, trial.message = f.reason, str(f)
        except CatmanipError as err:
            trial.failure, trial.message = "error", f"{type(err).__name__}: {err}"
        finally:
            if world is not None:
                world.close()
        trial.success = trial.failure is None
        return trial

    def _timed(self, trial: Trial, stage: str, fn: Callable[[], Any]) -> Any:
        t0 = time.perf_counter()
        try:
            return fn()
        finally:
            trial.timings_s[stage] = trial.timings_s.get(stage, 0.0) + time.perf_counter() - t0

    def _trial(
        self, path: Path, truth: SceneTruth, trial: Trial, writer: RecordingWriter | None, frame_period: float
    ) -> World:
        from catmanip.learn.act import observed_symmetry
        from catmanip.learn.observe import carried_scene, source_index
        from catmanip.robot.task_plan import join_stages, plan_place
        from catmanip.robot.trajectory import JointTrajectory
        from catmanip.sim.execute import Execution, build_world

        task = truth.task
        Tc = trial.T_world_camera
        assert Tc is not None

        def setup() -> tuple[World, np.ndarray]:
            models, poses = scene_objects(truth, 0)
            agent = truth.agent
            if agent is None:
                raise DataFileError(f"'{path}': a scene without the robot's gripper; not a test scene")
            try:
                q0, shift = self.start_configuration(truth.poses(0)[agent])
                trial.start_shift = shift
            except IKError as err:
                raise _Failed("start out of reach", f"the gripper's start pose: {err}") from None
            w = build_world(
                models,
                poses,
                self.robot,
                self.T_world_base,
                q0,
                T_world_camera=Tc,
                intrinsics=truth.intrinsics,
                grasp=self.grasp,
            )
            return w, q0

        world, q0 = self._timed(trial, "setup", setup)
        models = {m.name: m for m in world.models}
        names_by_value = {2 + i: m.name for i, m in enumerate(world.models)}
        rng = np.random.default_rng([self.seed, 11]) if self.noise else None
        execution = Execution(world, self.robot, self.T_world_base, writer=writer, frame_period=frame_period)

        # ---------------------------------------------------------------------------------------- step 1
        q_start = q0
        for attempt in range(2 if self.retry else 1):
            before, owners, c1, F_tool, g, obstacles_of = self._grasp_stage(
                trial, world, execution, q_start, rng, names_by_value, Tc, task
            )
            if execution.gripper_holds or attempt == 1 or not self.retry:
                break
            # The fingers closed on nothing (what their opening says): open them, look again, grasp anew.
            opening = execution.gripper_opening
            trial.retried = True
            trial.retry_reason = (
                "missed grasp: the fingers closed on nothing"
                + ("" if opening is None else f" (opening {1000 * opening:.1f} mm)")
                + "; opened them, looked again and grasped anew"
            )
            release = JointTrajectory.hold(
                g.q_end, 0.5, gripper=0.0, dt=0.01, joint_names=self.robot.joint_names
            )
            self._timed(trial, "execute_1", functools.partial(execution.run, release))
            q_start = g.q_end

        # ---------------------------------------------------------------------------------------- step 2
        T_world_grasp = g.keyposes["grasp"]
        q1 = g.q_end

        frame2, _ = self._timed(trial, "render_2", lambda: self.render(world, rng))

        def observe2() -> Any:
            frame = frame2
            try:
                after, _, _ = self.observe(frame, q1, Tc, held_only=True)  # the rest is remembered
            except (InputError, CatmanipError) as err:
                raise _Failed("perception", f"the frame after the grasp: {err}") from None
            if not execution.gripper_holds:
                raise _Failed("missed grasp", "the fingers closed on nothing")
            T_motion = np.linalg.inv(Tc) @ self.filter.T_world_tcp(q1) @ np.linalg.inv(T_world_grasp) @ Tc
            # the object the camera sees held; where the gripper hides it, the one the robot went for
            carried = carried_scene(
                before, after, T_motion, grasped=c1.target if after.held is None else None
            )
            assert carried.held is not None
            if source_index(before, carried, carried.held) != c1.target:
                raise _Failed("missed grasp", "the gripper holds another object than the one it went for")
            return carried

        carried = self._timed(trial, "observe_2", observe2)

        def decide2() -> Any:
            try:
                return self.policy.choose([carried], 2, tools=[carried.held])[0]
            except InputError as err:
                raise _Failed("no pair", f"step 2: {err}") from None

        c2 = self._timed(trial, "decide_2", decide2)
        k_target = source_index(before, carried, c2.target)
        trial.decided["target"] = owners[k_target]
        trial.scores = (trial.scores[0], float(c2.decision.score or 0.0))
        F_target = Tc @ np.asarray(carried.objects[c2.target].T_camera_object, float)

        def plan2() -> StagePlan:
            try:
                obstacles = obstacles_of(
                    {"tool": before.pixels[c1.target], "target": before.pixels[k_target]}
                )
            except InputError as err:
                raise _Failed("perception", f"step 2: {err}") from None
            place = Decision(task, 2, "tool", "target", c2.decision.T_target_tool, c2.decision.score)
            sym = observed_symmetry(task, F_tool, T_world_grasp)
            try:
                return plan_place(
                    self.robot, obstacles, place, {"tool": F_tool, "target": F_target}, g, q_start=q1,
                    planner=self.planner, seed=self.seed, timeout=self.timeout, symmetry=sym,
                )  # fmt: skip
            except IKError as err:
                raise _Failed("place out of reach", f"step 2: {err}") from None
            except PlanningError as err:
                raise _Failed("no place path", f"step 2: {err}") from None
            except InputError as err:
                raise _Failed("no place path", f"step 2: {err}") from None

        p = self._timed(trial, "plan_2", plan2)
        trial.stages = (g, p)
        trial.plan = join_stages(g, p)

        def execute2() -> None:
            execution.run(p.trajectory)
            execution.settle(self.settle_time)

        self._timed(trial, "execute_2", execute2)
        trial.num_frames = execution.result().num_frames

        # ---------------------------------------------------------------------------------------- judge
        def judge() -> None:
            from catmanip.learn.evaluate import acceptable_roles
            from catmanip.sim.execute import judge as judge_state

            result = execution.result()
            tool, target = trial.decided.get("grasp"), trial.decided.get("target")
            if tool is None or target is None or tool not in models or target not in models:
                raise _Failed(
                    "wrong pair", f"the decided segments are not objects of the scene ({tool}, {target})"
                )
            outcome = judge_state(task, result, models[tool], models[target])
            trial.metrics = dict(outcome.metrics)
            tools, targets = acceptable_roles(truth)
            last = result.events[-1] if result.events else None
            if result.grasped != tool:
                if last is not None and last.pinched == tool and last.outcome == "slipped":
                    raise _Failed(
                        "slipped",
                        f"the fingers closed on {tool} but it moved {_moved(last)} in them over the lift",
                    )
                raise _Failed("missed grasp", f"the gripper closed on {result.grasped}, not {tool}")
            if not p.release and result.held_at_end != tool:
                raise _Failed("dropped", f"{tool} left the gripper before the end")
            carried_slip = (
                last is not None
                and last.outcome in ("slipped", "dropped")
                and (
                    last.outcome == "dropped" or last.slip_m > CARRY_SLIP_M or last.slip_deg > CARRY_SLIP_DEG
                )
            )
            if not outcome.success and carried_slip:
                assert last is not None
                raise _Failed(
                    last.outcome,
                    f"{tool} {'slid' if last.outcome == 'slipped' else 'fell'} in the gripper while carried "
                    f"({_moved(last)}): {_numbers(trial.metrics)}",
                )
            if tool not in tools or target not in targets:
                raise _Failed(
                    "wrong pair",
                    f"{tool} -> {target}; the task's rule picks {sorted(tools)} -> {sorted(targets)}",
                )
            if not outcome.success:
                moved = (
                    ""
                    if last is None or last.outcome == "held"
                    else f"; it moved {_moved(last)} in the fingers"
                )
                raise _Failed(
                    "missed keypose",
                    f"{tool} -> {target}: the criterion fails ({_numbers(trial.metrics)}){moved}",
                )
            trial.message = f"{tool} -> {target}: {_numbers(trial.metrics)}"

        self._timed(trial, "judge", judge)
        return world

    def _grasp_stage(
        self, trial: Trial, world: World, execution: Any, q_start: np.ndarray, rng: Any,
        names_by_value: dict[int, str], Tc: np.ndarray, task: str,
    ) -> tuple[ObservedScene, list[str | None], Any, np.ndarray, StagePlan, Callable[..., Any]]:  # fmt: skip
        """Step 1 from ``q_start``: render, observe, decide, plan the grasp and execute it."""
        from catmanip.learn.act import observed_symmetry
        from catmanip.robot.task_plan import plan_grasp

        frame1, instance1 = self._timed(trial, "render_1", lambda: self.render(world, rng))

        def observe1() -> tuple[Any, Any, np.ndarray, Any]:
            frame, instance = frame1, instance1
            try:
                seen, filtered, _ = self.observe(frame, q_start, Tc)
            except (InputError, CatmanipError) as err:
                raise _Failed("perception", f"the first frame: {err}") from None
            return seen, filtered, instance, frame

        before, filtered1, instance1, _ = self._timed(trial, "observe_1", observe1)
        owners = [_owner(instance1, pix, names_by_value) for pix in before.pixels]

        def decide1() -> Any:
            try:
                return self.policy.choose([before], 1)[0]
            except InputError as err:
                raise _Failed("no pair", f"step 1: {err}") from None

        c1 = self._timed(trial, "decide_1", decide1)
        trial.decided["grasp"] = owners[c1.target]
        trial.scores = (float(c1.decision.score or 0.0), math.nan)
        F_tool = Tc @ np.asarray(before.objects[c1.target].T_camera_object, float)

        def plan1() -> tuple[StagePlan, Any, list[Any], np.ndarray]:
            obs, obstacles_of = self._obstacles(filtered1, Tc, before)
            trial.observation = obs
            obstacles = obstacles_of({"tool": before.pixels[c1.target]})
            grasp = Decision(task, 1, HAND, "tool", c1.decision.T_target_tool, c1.decision.score)
            T_tcp_goal = F_tool @ np.asarray(c1.decision.T_target_tool, float)
            sym = observed_symmetry(task, F_tool, T_tcp_goal)
            frames = {"tool": F_tool}
            look = self._lookahead(task, before, c1.target, Tc, obstacles_of, frames)
            if look is not None:
                obstacles, place = look
            try:
                g = plan_grasp(
                    self.robot, obstacles, grasp, frames, T_world_base=self.T_world_base, q_start=q_start,
                    planner=self.planner, seed=self.seed, timeout=self.timeout, symmetry=sym,
                    lookahead=None if look is None else place,
                )  # fmt: skip
            except IKError as err:
                raise _Failed("grasp out of reach", f"step 1: {err}") from None
            except PlanningError as err:
                raise _Failed("no grasp path", f"step 1: {err}") from None
            except InputError as err:  # the chosen segment is not an object the robot can reach for
                raise _Failed("no grasp path", f"step 1: {err}") from None
            return g, obstacles_of, obstacles, sym

        g, obstacles_of, _, _ = self._timed(trial, "plan_1", plan1)
        trial.stages = (g,)
        self._timed(trial, "execute_1", lambda: execution.run(g.trajectory))
        trial.grasped = execution.held
        return before, owners, c1, F_tool, g, obstacles_of

    def _lookahead(
        self, task: str, before: ObservedScene, grasped: int, Tc: np.ndarray,
        obstacles_of: Callable[[dict[str, np.ndarray]], list[Any]], frames: dict[str, np.ndarray],
    ) -> tuple[list[Any], Decision] | None:  # fmt: skip
        """A provisional step 2 decided on the first frame, the decided object lifted as the grasp will lift
        it (so that the grasp can be chosen among its turns for a place the arm can reach): the obstacles
        with its target named, and the decision; None when the policy finds none (the grasp is then chosen
        without it). ``frames`` gets the target's frame."""
        from catmanip.learn.observe import carried_scene, source_index

        up = np.eye(4)
        up[2, 3] = 0.10  # plan_grasp's lift
        try:
            prov = carried_scene(before, before, np.linalg.inv(Tc) @ up @ Tc, grasped=grasped)
            assert prov.held is not None
            c = self.policy.choose([prov], 2, tools=[prov.held])[0]
            k = source_index(before, prov, c.target)
            if k == grasped:
                return None
            obstacles = obstacles_of({"tool": before.pixels[grasped], "target": before.pixels[k]})
        except InputError:
            return None
        frames["target"] = Tc @ np.asarray(before.objects[k].T_camera_object, float)
        return obstacles, Decision(task, 2, "tool", "target", c.decision.T_target_tool, c.decision.score)

    def _obstacles(
        self, filtered: Any, Tc: np.ndarray, seen: ObservedScene
    ) -> tuple[SceneObservation, Callable[[dict[str, np.ndarray]], list[Any]]]:
        """The planning segmentation of the (self-filtered) first frame, and a function naming the decided
        objects' segments by their records' pixels and returning the obstacles (the gripper's segment left
        out: the robot's own geometry is the planner's)."""
        from catmanip.labelling.labeller import MIN_SEGMENT_PIXELS
        from catmanip.perception import SceneParams, depth_to_cloud, observe_scene
        from catmanip.pipeline import _names_by_pixels
        from catmanip.robot.obstacles import scene_obstacles

        cloud = depth_to_cloud(filtered.depth, filtered.intrinsics)
        # segmented as the records were (their height above the table, their smallest segment), so that every
        # record the policy may choose is a segment here too (an object half hidden by the arm included)
        lp = self.policy.labelling_params
        params = SceneParams(min_height=lp.min_height, min_points=MIN_SEGMENT_PIXELS, seed=lp.seed)
        obs = observe_scene(cloud, filtered.color, params=params)
        labels = np.asarray(obs.labels).reshape(-1)
        hand_pix = seen.pixels[seen.hand]
        hand_ids = set()
        for o in obs.objects:
            mine = np.count_nonzero(labels == o.id)
            if mine and np.count_nonzero(labels[hand_pix] == o.id) > 0.5 * mine:
                hand_ids.add(o.id)

        def obstacles_of(pixels: dict[str, np.ndarray]) -> list[Any]:
            names = _names_by_pixels(obs.labels, pixels)
            out = scene_obstacles(obs, Tc, names=names, cloud=cloud)
            drop = {names.get(i, f"object_{i}") for i in hand_ids} - set(pixels)
            return [o for o in out if o.name not in drop]

        return obs, obstacles_of


def _owner(instance: np.ndarray, pixels: np.ndarray, names: dict[int, str]) -> str | None:
    """The simulator's object most of ``pixels`` show (evaluation only)."""
    values, counts = np.unique(instance.reshape(-1)[pixels], return_counts=True)
    return names.get(int(values[int(np.argmax(counts))])) if len(values) else None


def _moved(event: Any) -> str:
    """How far a grasp event's object moved in the fingers, in words."""
    return f"{1000 * event.slip_m:.1f} mm / {event.slip_deg:.1f} deg"


def _numbers(metrics: dict[str, float]) -> str:
    return ", ".join(f"{k} {v:.3g}" for k, v in metrics.items())


def run_trials(
    loop: ClosedLoop,
    scenes: Sequence[str | Path],
    *,
    progress: bool = False,
    on_trial: Callable[[Trial], None] | None = None,
) -> list[Trial]:
    """Runs ``loop`` on every scene; a scene that cannot be read becomes a failed trial ("error"), the batch
    goes on. ``on_trial`` is called after each (to write results as they come)."""
    from tqdm import tqdm

    trials = []
    for scene in tqdm(
        list(scenes), desc=f"closed loop {loop.policy.task}", unit="trial", disable=not progress
    ):
        try:
            t = loop.run(scene)
        except CatmanipError as err:
            t = Trial(scene=Path(scene).name, task=loop.policy.task, failure="error", message=str(err))
        trials.append(t)
        if on_trial is not None:
            on_trial(t)
    return trials


def failure_counts(trials: Sequence[Trial]) -> dict[str, int]:
    """How many trials failed for each reason (reasons in :data:`FAILURES` order)."""
    counts = {r: 0 for r in FAILURES}
    for t in trials:
        if t.failure is not None:
            counts[t.failure] = counts.get(t.failure, 0) + 1
    return {k: v for k, v in counts.items() if v}
