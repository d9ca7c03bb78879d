# SPDX-License-Identifier: BSD-3-Clause
"""Static evaluation of a policy on simulated test scenes, as in the paper (evaluation only).

A test scene of ``catmanip generate --split test`` holds two frames: the scene before the grasp (step 1
is decided on it) and the gripper holding the tool at the ideal grasp, lifted (step 2 is decided on it;
truth's ``grasped`` names the frame). Step 2's scene is :func:`catmanip.learn.observe.carried_scene`: the
gripper as the second frame shows it, the other objects as the first showed them, the held one moved by the
lift (what the robot knows of its own motion). Step 2's scene is :func:`catmanip.learn.observe.carried_scene`: the
gripper as the second frame shows it, the other objects as the first showed them, the held one moved by the
lift (what the robot knows of its own motion). The policy sees each frame as :func:`observe_test_frame` makes it:
the RGB-D image and the robot's own gripper state (its pose and geometry, which a real robot knows from its
joint states and its URDF; here read from the gripper's entry of ``truth.json``, the only entry of it the
policy's input uses). Everything else of ``truth.json`` and the instance masks are read here to judge:

- **Pair accuracy**: each observed segment is the object most of its pixels belong to (the masks); a
  step's pair is right when its tool and target may play those roles under the task's rule
  (:func:`acceptable_roles`: stacking's smallest and largest box; any bottle and any cup for pouring; any
  brush and the largest box for painting). Step 2's tool is the one the grasped frame shows held.
- **Keypose error**: the decided keypose is a pose between *observed* frames. Each observed object frame is
  tied to its model by the offset ``inv(T_camera_model) @ T_camera_observed`` in the frame it was decided
  on, so the decision gives a model pose in the world: step 1 the gripper's tcp
  (``T_world_target_observed @ T_target_tool``), step 2 the tool model where the keypose puts it. The error
  is the distance (mm) and angle (degrees) to the truth's ideal pose; a grasp is compared up to a half turn
  about its approach (a parallel-jaw grasp is the same either way), a bottle's grasp up to a turn about the
  bottle's axis (from any side it is held the same way), a box with sides within :data:`SQUARE_BOX_RATIO`
  also across its other side. None where the pair is wrong. The
  ideal pose of an object other than the truth's own (a second bottle) is made as the scenes make it.
- **Keypose accuracy**: step 1, the grasp within :data:`GRASP_TOLERANCE_M` and
  :data:`GRASP_TOLERANCE_DEG` of the ideal grasp; step 2, the tool's pose meets the task's criterion
  (:func:`catmanip.tasks.evaluate`). Only with the right pair.
- **Task success**: both steps' pairs right and both keyposes accurate.

Scenes are also split by whether they hold **same-category distractors** (another object of the tool's or
the target's category), where the choice of the pair is a real choice.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from catmanip import tasks
from catmanip._geometry import half_turn_z, rotation_about, rotation_angle
from catmanip.exceptions import CatmanipError, DataFileError, InputError
from catmanip.io.recording import Recording, open_recording
from catmanip.io.truth import SceneTruth
from catmanip.labelling.types import LabellingParams
from catmanip.learn.observe import ObservedScene, carried_scene, observe_scene_records, source_index

#: A decided grasp counts as accurate within this distance of the ideal grasp (metres) ...
GRASP_TOLERANCE_M = 0.02
#: ... and this angle (degrees, up to a half turn about the approach).
GRASP_TOLERANCE_DEG = 15.0
#: A box whose sides (sx, sy) are within this ratio may be grasped across either side (a quarter turn).
SQUARE_BOX_RATIO = 1.25


def _angle_deg(R: np.ndarray) -> float:
    return math.degrees(rotation_angle(R))


def gripper_boxes(params: dict[str, float]) -> list[tuple[np.ndarray, np.ndarray]]:
    """The collision boxes (lo, hi corners in its frame) of the scene's parallel-jaw gripper."""
    from catmanip.sim.families import make_gripper

    return [
        (b.vertices.min(axis=0), b.vertices.max(axis=0)) for b in make_gripper("gripper", params).collision
    ]


@dataclass(frozen=True, eq=False)
class EvalFrame:
    """One frame of a test scene as the policy sees it, and what judging it needs.

    Attributes:
        scene: The scene's folder name.
        frame: Frame index.
        observed: The records (the policy's input).
        owners: Per observed object, the truth object's name most of its pixels belong to (None: table or
            nothing).
        T_world_camera: (4, 4) the camera's pose.
    """

    scene: str
    frame: int
    observed: ObservedScene
    owners: tuple[str | None, ...]
    T_world_camera: np.ndarray


def gripper_state(truth: SceneTruth, frame: int) -> tuple[np.ndarray, list[tuple[np.ndarray, np.ndarray]]]:
    """The robot's own gripper in a test scene's frame: its (4, 4) ``T_world_gripper`` and its collision
    boxes. This is what a real robot knows from its joint states and its URDF; in a simulated test scene it
    is the gripper's entry of ``truth.json``, the one entry of it that the policy's input reads.

    Raises:
        DataFileError: a scene without the robot's gripper.
    """
    agent = truth.agent
    if agent is None or truth.object(agent).category != "gripper":
        raise DataFileError(f"not a test scene with the robot's gripper (its agent is {agent!r})")
    return np.asarray(truth.poses(frame)[agent], np.float64), gripper_boxes(dict(truth.object(agent).params))


def observe_frame(
    rec: Recording, truth: SceneTruth, frame: int, params: LabellingParams | None = None
) -> tuple[ObservedScene, np.ndarray]:
    """A test scene's frame as the policy sees it (the image and the gripper's state), and ``T_world_camera``.

    Raises:
        DataFileError: a scene without camera pose or gripper.
        InputError: as :func:`catmanip.learn.observe.observe_scene_records` (the gripper not in view, nothing
            but the gripper).
    """
    T_world_camera = truth.T_world_camera if truth.T_world_camera is not None else rec.T_world_camera
    if T_world_camera is None:
        raise DataFileError(f"'{rec.path}': no camera pose in camera.json or truth.json")
    try:
        T_world_gripper, boxes = gripper_state(truth, frame)
    except DataFileError as err:
        raise DataFileError(f"'{rec.path}': {err}") from None
    T_camera_gripper = np.linalg.inv(T_world_camera) @ T_world_gripper
    observed = observe_scene_records(rec.frame(frame), T_camera_gripper, boxes, params=params)
    return observed, np.asarray(T_world_camera, np.float64)


def observe_test_frame(
    rec: Recording, truth: SceneTruth, frame: int, params: LabellingParams | None = None
) -> EvalFrame:
    """:func:`observe_frame`, with each observed object's owner from the instance masks (for judging)."""
    observed, T_world_camera = observe_frame(rec, truth, frame, params)
    mask = rec.mask(frame).reshape(-1)
    by_value = {o.mask_value: o.name for o in truth.objects}
    owners = []
    for pix in observed.pixels:
        values, counts = np.unique(mask[pix], return_counts=True)
        owners.append(by_value.get(int(values[int(np.argmax(counts))])))
    return EvalFrame(rec.path.name, frame, observed, tuple(owners), T_world_camera)


@dataclass(frozen=True, eq=False)
class EvalScene:
    """Both frames of a test scene, observed, and its truth."""

    path: Path
    truth: SceneTruth
    frames: tuple[EvalFrame, EvalFrame]
    same_category: int

    @property
    def name(self) -> str:
        return self.path.name


def _same_category(truth: SceneTruth) -> int:
    """How many objects share the tool's or the target's category (besides the two)."""
    tool, target = truth.steps[1].tool, truth.steps[1].target
    cats = {truth.object(tool).category, truth.object(target).category}
    return sum(
        1 for o in truth.objects if not o.is_agent and o.name not in (tool, target) and o.category in cats
    )


def load_test_scene(path: str | Path, params: LabellingParams | None = None) -> EvalScene:
    """Reads and observes a test scene's two frames.

    Raises:
        DataFileError: not a simulated test scene with truth, or one written before test scenes held the
            grasped frame (generate it again).
        InputError: a frame the policy cannot see (see :func:`observe_test_frame`).
    """
    rec = open_recording(path)
    truth = rec.truth()
    if truth.kind != "test_scene" or len(truth.steps) != 2:
        raise DataFileError(
            f"'{rec.path}': not a test scene of catmanip generate --split test (kind {truth.kind!r})"
        )
    if truth.grasped_frame is None:
        raise DataFileError(
            f"'{rec.path}': the scene has no grasped frame (written by an older catmanip, before step 2 was "
            "evaluated on the gripper holding the tool); generate the test scenes again"
        )
    first = observe_test_frame(rec, truth, 0, params)
    grasped = observe_test_frame(rec, truth, truth.grasped_frame, params)
    carried = carried_scene(first.observed, grasped.observed, lift_motion(first.T_world_camera))
    owners = tuple(
        grasped.owners[grasped.observed.hand]
        if k == carried.hand
        else first.owners[source_index(first.observed, carried, k)]
        for k in range(len(carried.objects))
    )
    second = EvalFrame(rec.path.name, truth.grasped_frame, carried, owners, first.T_world_camera)
    return EvalScene(rec.path, truth, (first, second), _same_category(truth))


def lift_motion(T_world_camera: np.ndarray) -> np.ndarray:
    """(4, 4) camera-frame motion of the gripper between a test scene's two frames: straight up by
    :data:`catmanip.sim.demos.GRASPED_LIFT` (the robot's own motion after its grasp)."""
    from catmanip.sim.demos import GRASPED_LIFT

    up = np.eye(4)
    up[2, 3] = GRASPED_LIFT
    return np.asarray(np.linalg.inv(T_world_camera) @ up @ T_world_camera)


def scene_dirs(folder: str | Path) -> list[Path]:
    """The scene folders of a test dataset (``catmanip generate --split test``), or ``[folder]`` when it is one
    scene; folders below it that hold a truth.json, in name order."""
    folder = Path(folder)
    if not folder.is_dir():
        raise DataFileError(f"'{folder}' is not a folder of test scenes")
    if (folder / "truth.json").is_file():
        return [folder]
    dirs = sorted(p for p in folder.iterdir() if p.is_dir() and (p / "truth.json").is_file())
    if not dirs:
        raise DataFileError(
            f"'{folder}' holds no test scene (no sub-folder with a truth.json); make some with catmanip generate "
            "--split test"
        )
    return dirs


@dataclass
class SceneResult:
    """One scene's evaluation (see the module docstring); ``to_dict`` for JSON."""

    scene: str
    same_category: int
    pair_correct: list[bool] = field(default_factory=lambda: [False, False])
    error_mm: list[float | None] = field(default_factory=lambda: [None, None])
    error_deg: list[float | None] = field(default_factory=lambda: [None, None])
    keypose_correct: list[bool] = field(default_factory=lambda: [False, False])
    chosen: list[tuple[str | None, str | None]] = field(default_factory=lambda: [(None, None), (None, None)])
    scores: list[float | None] = field(default_factory=lambda: [None, None])
    metrics: dict[str, float] = field(default_factory=dict)
    error: str | None = None

    @property
    def success(self) -> bool:
        return all(self.pair_correct) and all(self.keypose_correct)

    def to_dict(self) -> dict[str, Any]:
        return {
            "scene": self.scene,
            "same_category": self.same_category,
            "success": self.success,
            "error": self.error,
            **{
                f"step{s + 1}": {
                    "tool": self.chosen[s][0],
                    "target": self.chosen[s][1],
                    "score": self.scores[s],
                    "pair_correct": self.pair_correct[s],
                    "keypose_error_mm": self.error_mm[s],
                    "keypose_error_deg": self.error_deg[s],
                    "keypose_correct": self.keypose_correct[s],
                }
                for s in (0, 1)
            },
            "metrics": self.metrics,
        }


def _offset(tf: EvalFrame, k: int, truth: SceneTruth) -> np.ndarray:
    """``inv(T_camera_model) @ T_camera_observed`` of observed object k (its owner's model)."""
    name = tf.owners[k]
    assert name is not None
    T_camera_model = np.linalg.inv(tf.T_world_camera) @ truth.poses(tf.frame)[name]
    return np.linalg.inv(T_camera_model) @ np.asarray(tf.observed.objects[k].T_camera_object, np.float64)


def acceptable_roles(truth: SceneTruth) -> tuple[set[str], set[str]]:
    """The objects that may play the tool and the target under the task's rule: stacking the smallest and
    the largest box (the truth's); pouring any bottle into any cup; painting any brush on the largest box.
    (A demonstrator who pours from one of two bottles shows nothing that tells the one from the other.)"""
    tool, target = truth.steps[1].tool, truth.steps[1].target
    if truth.task == "pour":
        cats = ({"bottle"}, {"cup"})
    elif truth.task == "paint":
        cats = ({"brush"}, set())
    else:
        cats = (set(), set())
    objects = [o for o in truth.objects if not o.is_agent]
    tools = {tool} | {o.name for o in objects if o.category in cats[0]}
    targets = {target} | {o.name for o in objects if o.category in cats[1]}
    return tools, targets


def _model(truth: SceneTruth, name: str) -> Any:
    from catmanip.sim.families import object_from_params

    o = truth.object(name)
    if o.source != "procedural":
        return None
    return object_from_params(o.category, dict(o.params), o.color, o.name)


def _ideal_grasp(truth: SceneTruth, tool: str) -> np.ndarray | None:
    """The ideal grasp (world) of ``tool`` at frame 0: the truth's for its own tool, else made as the
    scenes make it (None for a user mesh's object)."""
    from catmanip.sim.demos import grasp_pose

    poses = truth.poses(0)
    step = truth.steps[0]
    if tool == step.target:
        return np.asarray(poses[tool] @ step.T_target_tool)
    model = _model(truth, tool)
    if model is None:
        return None
    return grasp_pose(truth.task, model, np.asarray(poses[tool]), np.asarray(poses[truth.steps[1].target]))


def _about_axis(truth: SceneTruth, name: str, G_true: np.ndarray, G: np.ndarray) -> np.ndarray:
    """For a bottle (round about its axis, base to opening), the ideal grasp turned about the bottle's axis
    to the side the decided grasp is on: a grasp from any side holds it the same way."""
    o = truth.object(name)
    if o.category != "bottle" or "bottom_center" not in o.keypoints or "opening" not in o.keypoints:
        return G_true
    T = np.asarray(truth.poses(0)[name])
    base = T[:3, :3] @ np.asarray(o.keypoints["bottom_center"]) + T[:3, 3]
    u = T[:3, :3] @ (np.asarray(o.keypoints["opening"]) - np.asarray(o.keypoints["bottom_center"]))
    u /= np.linalg.norm(u)

    def radial(d: np.ndarray) -> np.ndarray:
        return d - float(d @ u) * u

    # the grasp centre is on the axis: the side is the approach's direction about the axis
    a, b = radial(G_true[:3, 2]), radial(G[:3, 2])
    if np.linalg.norm(a) < 1e-6 or np.linalg.norm(b) < 1e-6:
        return G_true
    angle = math.atan2(float(np.cross(a, b) @ u), float(a @ b))
    R = rotation_about(u, angle)
    out = np.eye(4)
    out[:3, :3] = R @ G_true[:3, :3]
    out[:3, 3] = R @ (G_true[:3, 3] - base) + base
    return out


def _judge_grasp(scene: EvalScene, choice: Any, out: SceneResult) -> None:
    tf, truth = scene.frames[0], scene.truth
    tools, _ = acceptable_roles(truth)
    j = choice.target
    chosen = tf.owners[j]
    out.chosen[0] = (truth.agent, chosen)
    out.scores[0] = choice.decision.score
    out.pair_correct[0] = chosen in tools
    G_true = _ideal_grasp(truth, chosen) if chosen in tools else None
    if G_true is None:
        return
    T_world_target_obs = tf.T_world_camera @ np.asarray(tf.observed.objects[j].T_camera_object, np.float64)
    G = T_world_target_obs @ choice.decision.T_target_tool
    G_true = _about_axis(truth, str(chosen), G_true, G)
    options = [G_true, half_turn_z(G_true)]
    o = truth.object(str(chosen))
    if o.category == "box" and {"sx", "sy"} <= set(o.params):
        sx, sy = float(o.params["sx"]), float(o.params["sy"])
        if max(sx, sy) < SQUARE_BOX_RATIO * min(sx, sy):  # a quarter turn closes across the other side
            up = np.asarray(truth.poses(0)[str(chosen)])[:3, 2]
            Q = rotation_about(up, math.pi / 2)
            quarter = G_true.copy()
            quarter[:3, :3] = Q @ G_true[:3, :3]
            options += [quarter, half_turn_z(quarter)]
    errs = [(_angle_deg(Gt[:3, :3].T @ G[:3, :3]), Gt) for Gt in options]
    deg, Gt = min(errs, key=lambda e: e[0])
    mm = 1000.0 * float(np.linalg.norm(G[:3, 3] - Gt[:3, 3]))
    out.error_mm[0], out.error_deg[0] = mm, deg
    out.keypose_correct[0] = mm <= 1000.0 * GRASP_TOLERANCE_M and deg <= GRASP_TOLERANCE_DEG


def _judge_place(scene: EvalScene, choice: Any, out: SceneResult) -> None:
    tf, truth = scene.frames[1], scene.truth
    step = truth.steps[1]
    _, targets = acceptable_roles(truth)
    i, j = choice.tool, choice.target
    out.chosen[1] = (tf.owners[i], tf.owners[j])
    out.scores[1] = choice.decision.score
    # the gripper of the grasped frame holds the truth's tool: that one is the tool
    out.pair_correct[1] = tf.owners[i] == step.tool and tf.owners[j] in targets
    if not out.pair_correct[1]:
        return
    target_name = str(tf.owners[j])
    poses = truth.poses(tf.frame)
    T_world_target_obs = tf.T_world_camera @ np.asarray(tf.observed.objects[j].T_camera_object, np.float64)
    T_world_tool = T_world_target_obs @ choice.decision.T_target_tool @ np.linalg.inv(_offset(tf, i, truth))
    tool, target = truth.object(step.tool), truth.object(target_name)
    if target_name == step.target:
        T_world_tool_true = poses[step.target] @ step.T_target_tool
    else:
        T_world_tool_true = tasks.place_pose(
            truth.task, dict(tool.params), dict(tool.keypoints), np.asarray(truth.poses(0)[step.tool]),
            dict(target.params), target.height, np.asarray(poses[target_name]),
        )  # fmt: skip
    out.error_mm[1] = 1000.0 * float(np.linalg.norm(T_world_tool[:3, 3] - T_world_tool_true[:3, 3]))
    out.error_deg[1] = _angle_deg(T_world_tool_true[:3, :3].T @ T_world_tool[:3, :3])
    outcome = tasks.evaluate(
        truth.task, dict(tool.params), dict(tool.keypoints), tool.height, T_world_tool, dict(target.params),
        target.height, poses[target_name],
    )  # fmt: skip
    out.keypose_correct[1] = bool(outcome.success)
    out.metrics = {k: float(v) for k, v in outcome.metrics.items()}


def evaluate_policy(
    policy: Any,
    scenes: Sequence[EvalScene],
    *,
    fix_tool: bool = True,
) -> list[SceneResult]:
    """Decides both steps of every scene with ``policy`` (:class:`catmanip.learn.Policy`) and judges them.

    Args:
        policy: The policy.
        scenes: Observed test scenes (:func:`load_test_scene`) of the policy's task.
        fix_tool: Step 2's tool is the object the gripper holds (the paper: "once an object is grasped,
            which is detected by the system from the point cloud input", it becomes the tool); False: the
            step-2 pair is chosen among all ordered pairs.

    Raises:
        InputError: a scene of another task than the policy's.
    """
    for s in scenes:
        if s.truth.task != policy.task:
            raise InputError(
                f"scene '{s.name}' is of task {s.truth.task!r}; the policy is for {policy.task!r}"
            )
    results = [SceneResult(s.name, s.same_category) for s in scenes]
    if not scenes:
        return results
    first = policy.choose([s.frames[0].observed for s in scenes], 1)
    tools = [s.frames[1].observed.held for s in scenes] if fix_tool else None
    second = policy.choose([s.frames[1].observed for s in scenes], 2, tools=tools)
    for s, c1, c2, out in zip(scenes, first, second, results, strict=True):
        _judge_grasp(s, c1, out)
        _judge_place(s, c2, out)
    return results


def _median(values: list[float]) -> float | None:
    return float(np.median(values)) if values else None


def summarize(results: Sequence[SceneResult], *, method: str, task: str) -> dict[str, Any]:
    """The figures of a set of scene results (the ``catmanip evaluate --json`` layout)."""

    def figures(rs: Sequence[SceneResult]) -> dict[str, Any]:
        n = len(rs)
        out: dict[str, Any] = {"scenes": n}

        def rate(values: list[bool]) -> float | None:
            return float(np.mean(values)) if values else None

        out["pair_accuracy"] = {f"step{s + 1}": rate([r.pair_correct[s] for r in rs]) for s in (0, 1)}
        out["keypose_error_mm"] = {}
        out["keypose_error_deg"] = {}
        for s in (0, 1):
            mm = [float(v) for r in rs if (v := r.error_mm[s]) is not None]
            deg = [float(v) for r in rs if (v := r.error_deg[s]) is not None]
            out["keypose_error_mm"][f"step{s + 1}"] = {
                "median": _median(mm),
                "p95": float(np.percentile(mm, 95)) if mm else None,
                "n": len(mm),
            }
            out["keypose_error_deg"][f"step{s + 1}"] = {"median": _median(deg)}
        out["keypose_accuracy"] = {f"step{s + 1}": rate([r.keypose_correct[s] for r in rs]) for s in (0, 1)}
        out["task_success"] = rate([r.success for r in rs])
        return out

    summary = {"method": method, "task": task, **figures(results)}
    summary["same_category"] = {
        "with": figures([r for r in results if r.same_category > 0]),
        "without": figures([r for r in results if r.same_category == 0]),
    }
    summary["per_scene"] = [r.to_dict() for r in results]
    return summary


def load_test_scenes(
    dirs: Sequence[str | Path],
    params: LabellingParams | None = None,
    *,
    progress: Callable[[int, int], None] | None = None,
) -> tuple[list[EvalScene], list[tuple[str, str]]]:
    """Observes every test scene; a scene that cannot be observed is reported (name, reason) and skipped."""
    scenes: list[EvalScene] = []
    skipped: list[tuple[str, str]] = []
    for k, d in enumerate(dirs):
        try:
            scenes.append(load_test_scene(d, params))
        except CatmanipError as err:
            skipped.append((Path(d).name, str(err)))
        if progress is not None:
            progress(k + 1, len(dirs))
    return scenes, skipped


def check_task(scenes: Sequence[EvalScene], task: str, what: str = "--scenes") -> None:
    """Raises InputError unless every scene is of ``task`` (a model judged on another task's scenes would
    be judged by the wrong rule)."""
    other = [s.name for s in scenes if s.truth.task != task]
    if other:
        raise InputError(
            f"{what}: {len(other)} of {len(scenes)} scenes are not of task {task!r} (first: {other[0]}, of "
            f"{scenes[[s.name for s in scenes].index(other[0])].truth.task!r}); give test scenes of that task"
        )


def format_table(summary: dict[str, Any]) -> list[str]:
    """The summary as lines of text for the terminal."""

    def pct(v: float | None) -> str:
        return f"{'-':>6}" if v is None else f"{100 * v:5.1f}%"

    def num(v: float | None) -> str:
        return f"{'-':>6}" if v is None or not math.isfinite(v) else f"{v:6.1f}"

    rows = [("all", summary)]
    rows += [(f"{k} same-category", summary["same_category"][k]) for k in ("without", "with")]
    lines = [
        f"{summary['method']} on {summary['task']}: {summary['scenes']} scenes",
        f"{'scenes':>22} {'n':>4} {'pair 1':>7} {'pair 2':>7} {'grasp mm':>8} {'place mm':>8} "
        f"{'key 1':>7} {'key 2':>7} {'success':>7}",
    ]
    for name, f in rows:
        lines.append(
            f"{name:>22} {f['scenes']:>4} {pct(f['pair_accuracy']['step1'])} {pct(f['pair_accuracy']['step2'])} "
            f"{num(f['keypose_error_mm']['step1']['median']):>8} {num(f['keypose_error_mm']['step2']['median']):>8} "
            f"{pct(f['keypose_accuracy']['step1'])} {pct(f['keypose_accuracy']['step2'])} {pct(f['task_success'])}"
        )
    return lines
