# SPDX-License-Identifier: BSD-3-Clause
"""Scripted demonstrations of the four tasks and static test scenes, written in the recording layout.

A demonstration: the hand (an object in the scene like any other) moves to the object to grasp, closes on
it (a weld: see :meth:`World.weld`), lifts it, carries it to the task's keypose relative to the target,
then finishes the task: a stacked box is released and settles; a bottle (pouring) or a brush (painting) is
held at the keypose, then put back down where it came from. The camera records ``frames`` RGB-D frames.

Grasps follow the task: boxes from the top, the bottle from the side (the side away from the cup), the
brush by its handle from above. Grasp and placement vary by a few millimetres and degrees per demo.

truth.json (evaluation only) holds, per frame, every object's pose; the objects' categories, parameters,
colours and instance ids; the two steps with their tool, target, key frame and keypose ``T_target_tool``
(object-model frames, see :mod:`catmanip.sim.types`); and whether the result meets the task's criterion.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from catmanip import tasks
from catmanip._geometry import interpolate_pose, pose, rot_z, translated
from catmanip.exceptions import InputError
from catmanip.io.camera import DEFAULT_INTRINSICS
from catmanip.io.recording import RecordingWriter
from catmanip.sim.families import DEFAULT_GRIPPER_PARAMS, make_gripper
from catmanip.sim.sampling import sample_object
from catmanip.sim.types import DISTRACTOR_CATEGORIES, TASK_CATEGORIES, ObjectModel

#: Frames of a demonstration.
DEMO_FRAMES = 40
#: Physics steps (2 ms) between two recorded frames.
STEPS_PER_FRAME = 20
#: Grasp and placement variation: position (metres) and angle (radians) standard deviations.
POSITION_JITTER = 0.003
ANGLE_JITTER = math.radians(2.0)
#: Objects are laid out in this central part of the 1.2 x 0.8 m table (x, y extents, metres).
LAYOUT_AREA = (0.8, 0.5)
#: Gap between the objects' footprint circles: more than perception's clustering distance (2.5 cm), so the
#: objects stand physically separated as the paper assumes.
MIN_GAP = 0.05


@dataclass(frozen=True, eq=False)
class SceneSetup:
    """A sampled scene: models (agent first), initial poses, camera, tool and target."""

    models: tuple[ObjectModel, ...]
    poses: tuple[np.ndarray, ...]
    T_world_camera: np.ndarray
    agent: str
    tool: str
    target: str


def _jitter(T: np.ndarray, rng: np.random.Generator, scale: float = 1.0) -> np.ndarray:
    """T perturbed by a small random rotation about z and translation."""
    J = pose(rot_z(rng.normal(0, ANGLE_JITTER * scale)), rng.normal(0, POSITION_JITTER * scale, 3))
    return T @ J


def as_role(model: ObjectModel, category: str) -> ObjectModel:
    """A user mesh made fit for a task role: the parameters and keypoints the demonstrator and the task
    criteria read, measured on its mesh (object frame: resting on z = 0, footprint centred at the origin).

    - box: ``sx, sy, sz`` (bounding box) and ``top_center``;
    - bottle: ``body_radius`` (largest radius about z), ``body_height`` (half the height), ``opening``
      (centre of the top) and ``bottom_center``;
    - cup: ``outer_radius``, ``height``, ``rim_center``;
    - brush: ``tip`` (the +x end at its mean height), ``handle`` (a quarter of the length from the -x end).
    """
    v = np.asarray(model.visual.vertices, float)
    lo, hi = v.min(axis=0), v.max(axis=0)
    height = float(hi[2])
    params = dict(model.params)
    kp = {k: np.asarray(x, float) for k, x in model.keypoints.items()}
    params.update(sx=float(hi[0] - lo[0]), sy=float(hi[1] - lo[1]), sz=height)
    radius = float(np.max(np.hypot(v[:, 0], v[:, 1])))
    if category == "box":
        kp["top_center"] = np.array([0.0, 0.0, height])
    elif category == "bottle":
        params.update(body_radius=radius, body_height=0.5 * height)
        kp.update(opening=np.array([0.0, 0.0, height]), bottom_center=np.zeros(3))
    elif category == "cup":
        params.update(outer_radius=radius, height=height)
        kp.update(rim_center=np.array([0.0, 0.0, height]), bottom_center=np.zeros(3))
    elif category == "brush":
        end = v[v[:, 0] > hi[0] - 0.1 * (hi[0] - lo[0])]
        kp.update(
            tip=np.array([hi[0], 0.0, float(end[:, 2].mean())]),
            handle=np.array([lo[0] + 0.25 * (hi[0] - lo[0]), 0.0, float(np.median(v[:, 2]))]),
        )
    else:
        raise InputError(f"as_role: expected a task category (box, bottle, cup, brush), got {category!r}")
    return replace(model, category=category, params=params, keypoints=kp)


#: Stacking and painting tell boxes apart by volume (:func:`catmanip.tasks.choose_pair`): the box a task
#: picks as the smallest or the largest is at least this factor smaller or larger than every other box of
#: the scene, so that measured sizes decide the roles without a near tie.
VOLUME_RATIO = 1.15


def _volume(model: ObjectModel) -> float:
    p = model.params
    return float(p.get("sx", 0.0) * p.get("sy", 0.0) * p.get("sz", 0.0))


def roles_decidable(task: str, models: list[ObjectModel] | tuple[ObjectModel, ...]) -> bool:
    """Whether the task's rule picks its boxes among ``models`` without a near tie of volumes.

    Stacking: the smallest and the largest box are each :data:`VOLUME_RATIO` apart from the next one;
    painting: the largest box from the next one (a single box always is); pouring picks no box by size.
    """
    volumes = sorted(_volume(m) for m in models if m.category == "box")
    if task.startswith("stack"):
        return len(volumes) >= 2 and (
            volumes[1] >= VOLUME_RATIO * volumes[0] and volumes[-1] >= VOLUME_RATIO * volumes[-2]
        )
    if task == "paint" and len(volumes) >= 2:
        return volumes[-1] >= VOLUME_RATIO * volumes[-2]
    return True


def name_by_role(task: str, models: list[ObjectModel]) -> tuple[list[ObjectModel], str, str]:
    """The task-category ``models`` renamed after their measured roles, and the task's (tool, target).

    Tool and target are :func:`catmanip.tasks.choose_pair`'s over these models (boxes compared by the
    volume of ``sx, sy, sz``), whatever their order or where they came from (procedural or a user mesh).
    Names: stacking's smallest box ``box_small`` and largest ``box_large``; painting's largest box ``box``;
    the first brush, bottle or cup (the one the rule picks) its category's name; every other one
    ``<category>_<k>`` (k = 1, 2, ... per category, in list order).

    Returns:
        (models in the same order, renamed), tool name, target name.
    """
    boxes = sorted((i for i, m in enumerate(models) if m.category == "box"), key=lambda i: _volume(models[i]))
    fixed: dict[int, str] = {}
    if task.startswith("stack") and len(boxes) >= 2:
        fixed = {boxes[0]: "box_small", boxes[-1]: "box_large"}
    elif boxes:
        fixed = {boxes[-1]: "box"}
    seen: dict[str, int] = {}
    out = []
    for i, m in enumerate(models):
        if i in fixed:
            name = fixed[i]
        else:
            k = seen.get(m.category, 1 if m.category == "box" else 0)
            seen[m.category] = k + 1
            name = m.category if k == 0 else f"{m.category}_{k}"
        out.append(replace(m, name=name))
    tool, target = tasks.choose_pair(task, {m.name: (m.category, dict(m.params)) for m in out})
    return out, tool, target


def task_models(
    task: str, split: str, rng: np.random.Generator, user: tuple[ObjectModel, ...] = ()
) -> tuple[list[ObjectModel], str, str]:
    """The task's own objects for ``split``: (models, tool name, target name).

    A user mesh of a role's category takes that role with probability 1/2 (see :func:`as_role`), each user
    mesh at most once a scene, unless its measured size would make the task's rule undecidable (a box
    within :data:`VOLUME_RATIO` of the other box of a stacking scene: see :func:`roles_decidable`). The
    roles then follow the measured sizes by the task's rule (:func:`name_by_role`): a user box larger than
    the other box is stacking's large box whichever slot it took.
    """
    models = _procedural_task_models(task, split, rng)
    free = list(user)
    for i, m in enumerate(models):
        mine = [u for u in free if u.category == m.category]
        if mine and rng.random() < 0.5:
            pick = mine[int(rng.integers(len(mine)))]
            trial = [*models[:i], replace(as_role(pick, m.category), name=m.name), *models[i + 1 :]]
            if roles_decidable(task, trial):
                models = trial
                free.remove(pick)
    return name_by_role(task, models)


def _procedural_task_models(task: str, split: str, rng: np.random.Generator) -> list[ObjectModel]:
    tasks.spec(task)
    if task.startswith("stack"):
        return [
            sample_object("box", split, rng, name="box_small", size_class="small"),
            sample_object("box", split, rng, name="box_large", size_class="large"),
        ]
    if task == "pour":
        return [
            sample_object("bottle", split, rng, name="bottle"),
            sample_object("cup", split, rng, name="cup"),
        ]
    box = sample_object(
        "box", split, rng, name="box", size_class="large"
    )  # drawn first, the brush listed first
    return [sample_object("brush", split, rng, name="brush"), box]


#: Most same-category objects a scene takes, and the range drawn when the number is not given.
MAX_SAME_CATEGORY = 4
DEFAULT_SAME_CATEGORY = (0, 2)
#: Draws of one same-category box before giving up on a size the task's rule can tell apart.
_SAME_CATEGORY_TRIES = 50


def check_same_category(value: object, what: str = "same_category") -> int:
    """``value`` as a number of same-category objects (an integer in 0..:data:`MAX_SAME_CATEGORY`), or
    :class:`InputError` naming ``what``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise InputError(f"{what}: expected an integer in 0..{MAX_SAME_CATEGORY}, got {value!r}")
    if not 0 <= int(value) <= MAX_SAME_CATEGORY:
        raise InputError(f"{what}: expected 0..{MAX_SAME_CATEGORY}, got {int(value)}")
    return int(value)


def same_category_models(
    task: str, split: str, rng: np.random.Generator, models: list[ObjectModel], count: int
) -> tuple[list[ObjectModel], str, str]:
    """``models`` (the task's objects) with ``count`` more objects of the task's own categories.

    Each extra takes a category among the task's tool and target categories (boxes for stacking; a bottle
    or a cup for pouring; a brush or a box for painting) and is sampled for ``split`` with its own size
    and colour. An extra box is drawn from the boxes of no size class, and drawn again while it would make
    the task's rule undecidable (within :data:`VOLUME_RATIO` of the smallest or largest box the rule picks:
    :func:`roles_decidable`). The roles then follow the task's rule over all of them
    (:func:`name_by_role`): the demonstrator picks stacking's smallest and largest box, painting's largest
    box, and the first brush, bottle or cup listed (the task's own: the extras come after it).

    Returns:
        (models, renamed by role), tool name, target name.

    Raises:
        InputError: no box size the rule can tell apart in :data:`_SAME_CATEGORY_TRIES` draws (user boxes
            that leave no room between them).
    """
    spec = tasks.spec(task)
    categories = tuple(dict.fromkeys((spec.tool_category, spec.target_category)))
    out = list(models)
    for _ in range(count):
        category = categories[int(rng.integers(len(categories)))] if len(categories) > 1 else categories[0]
        out.append(_same_category_object(task, category, split, rng, out))
    return name_by_role(task, out)


def _same_category_object(
    task: str, category: str, split: str, rng: np.random.Generator, models: list[ObjectModel]
) -> ObjectModel:
    """One more ``category`` object for a scene of ``models`` (a box the task's rule tells apart from them)."""
    for _ in range(_SAME_CATEGORY_TRIES):
        extra = sample_object(category, split, rng, name=f"{category}_extra")
        if category != "box" or roles_decidable(task, [*models, extra]):
            return extra
    raise InputError(
        f"{task}: no box size that the task's rule tells apart from the scene's boxes (volumes {VOLUME_RATIO}x "
        f"apart) in {_SAME_CATEGORY_TRIES} draws; use fewer same-category objects (--same-category)"
    )


def sample_scene(
    task: str,
    split: str,
    rng: np.random.Generator,
    *,
    extra: tuple[ObjectModel, ...] = (),
    num_distractors: int | None = None,
    same_category: int | None = None,
    agent: str = "hand",
) -> SceneSetup:
    """A random scene of ``task``: its objects, same-category objects, distractors, ``extra`` user objects
    and the agent.

    Args:
        task: One of :data:`catmanip.tasks.TASKS`.
        split: ``"train"`` or ``"test"``.
        rng: The random generator.
        extra: User objects: those of a task category take roles (:func:`task_models`), the others join
            as distractors with probability 1/2 each.
        num_distractors: Distractors (can, ball, bowl, cone), 0..8; default at random, 1 to 5 less the
            same-category objects beyond the first (at least 1 to 2), so that the scene stays feasible.
        same_category: Extra objects of the task's own categories (:func:`same_category_models`), 0..4;
            default 0 to 2 at random. Tool and target are chosen among all of them by the task's rule.
        agent: ``"hand"`` (demonstrations) or ``"gripper"`` (test scenes).

    A scene that does not fit on the table, or that no camera draw sees whole, drops random distractors
    (``num_distractors`` None) one by one down to one, then turns its extra paint brushes into boxes, last
    first, before it gives up.

    Raises:
        InputError: a bad count, or a scene that cannot be laid out or seen whole.
    """
    if same_category is not None:
        same_category = check_same_category(same_category)
    roles = tuple(m for m in extra if m.category in TASK_CATEGORIES)
    others = [m for m in extra if m.category not in TASK_CATEGORIES]
    models, tool, target = task_models(task, split, rng, roles)
    if same_category is None:
        same_category = int(rng.integers(DEFAULT_SAME_CATEGORY[0], DEFAULT_SAME_CATEGORY[1] + 1))
    if same_category:
        models, tool, target = same_category_models(task, split, rng, models, same_category)
    n = int(rng.integers(1, max(3, 6 - same_category))) if num_distractors is None else int(num_distractors)
    if not 0 <= n <= 8:
        raise InputError(f"num_distractors: expected 0..8, got {n}")
    distractors = []
    for i in range(n):
        category = DISTRACTOR_CATEGORIES[int(rng.integers(len(DISTRACTOR_CATEGORIES)))]
        distractors.append(sample_object(category, split, rng, name=f"{category}_{i}"))
    joined = [m for m in others if rng.random() < 0.5]  # each joins with probability 1/2
    agent_model = sample_object("hand", split, rng, name=agent) if agent == "hand" else make_gripper(agent)
    rest = pose(np.diag([1.0, -1.0, -1.0]), np.array([0.32, -0.22, 0.22]))  # at the side, fingers down
    # A scene that does not fit on the table (or cannot be seen whole) loses its random distractors one by
    # one, down to one; then an extra paint brush (the largest footprint there is: a second test brush
    # leaves little room) becomes an extra box.
    n_task = len(models) - same_category
    while True:
        placed = [*models, *distractors, *joined]
        try:
            poses, T_world_camera = _lay_out(placed, rest, rng)
            break
        except InputError:
            brushes = [k for k in range(n_task, len(models)) if models[k].category == "brush"]
            if num_distractors is None and len(distractors) > 1:
                distractors.pop()
            elif brushes:
                kept = [m for k, m in enumerate(models) if k != brushes[-1]]
                models[brushes[-1]] = _same_category_object(task, "box", split, rng, kept)
                models, tool, target = name_by_role(task, models)
            else:
                raise
    return SceneSetup(
        tuple([agent_model, *placed]), tuple([rest, *poses]), T_world_camera, agent, tool, target
    )


def _lay_out(
    models: list[ObjectModel], rest: np.ndarray, rng: np.random.Generator
) -> tuple[list[np.ndarray], np.ndarray]:
    """Resting poses of ``models`` and a camera that sees every object (and the agent's rest pose) with a
    margin: a few layouts, each with many camera draws, moving the camera back a little after each layout.

    Raises:
        InputError: the objects do not fit on the table, or no camera draw sees them all.
    """
    from catmanip.sim.layout import sample_camera, sample_layout

    for attempt in range(6):
        poses = sample_layout(models, rng, table_size=LAYOUT_AREA, min_gap=MIN_GAP)
        centre = np.mean([T[:3, 3] for T in poses], axis=0)
        points = [T[:3, 3] + np.array([0.0, 0.0, m.height]) for m, T in zip(models, poses, strict=True)]
        points += [T[:3, 3] for T in poses] + [rest[:3, 3]]
        distance = (0.8 + 0.05 * attempt, 1.2 + 0.1 * attempt)
        for _ in range(60):
            T_world_camera = sample_camera(rng, target=(centre[0], centre[1], 0.05), distance=distance)
            if _all_visible(T_world_camera, np.array(points)):
                return poses, T_world_camera
    raise InputError(
        "no camera pose sees every object of the scene; use fewer objects (--distractors, --same-category)"
    )


def _all_visible(T_world_camera: np.ndarray, points: np.ndarray, margin: float = 40.0) -> bool:
    """Whether all (N, 3) world points project inside the default image with ``margin`` pixels to spare."""
    K = DEFAULT_INTRINSICS
    p = (np.linalg.inv(T_world_camera) @ np.c_[points, np.ones(len(points))].T)[:3]
    if np.any(p[2] < 0.1):
        return False
    u = K.fx * p[0] / p[2] + K.cx
    v = K.fy * p[1] / p[2] + K.cy
    return bool(np.all((u > margin) & (u < K.width - margin) & (v > margin) & (v < K.height - margin)))


#: Downward pitch of the approach of a bottle's side grasp (radians).
GRASP_PITCH = math.radians(35.0)
#: How far the default gripper's fingertips reach past its grasp centre, and the clearance kept above the
#: table when grasping a brush's handle (metres).
FINGERTIP_REACH = 0.25 * DEFAULT_GRIPPER_PARAMS["finger_length"]
FINGERTIP_CLEARANCE = 0.004


def grasp_pose(
    task: str, tool: ObjectModel, T_world_tool: np.ndarray, T_world_target: np.ndarray
) -> np.ndarray:
    """The hand pose (grasp frame, see :mod:`catmanip.tasks`) that grasps ``tool`` for ``task``.

    Built from the tool's pose read back from physics (a rotation) and the world's vertical, each axis made
    orthogonal to the approach, so that the result is a rigid transform even for a tool that settled tilted.
    """
    R_tool = T_world_tool[:3, :3]
    if tool.category == "box":
        sx, sy, sz = (tool.params[k] for k in ("sx", "sy", "sz"))
        # From the top, closing across the narrower side; grasp centre 1.5 cm below the top.
        close_axis = R_tool[:, 1] if sy <= sx else R_tool[:, 0]
        z = np.array([0.0, 0.0, -1.0])
        x = close_axis - np.dot(close_axis, z) * z
        x /= np.linalg.norm(x)
        centre = T_world_tool[:3, 3] + np.array([0.0, 0.0, max(sz / 2, sz - 0.015)])
        return pose(np.column_stack([x, np.cross(z, x), z]), centre)
    if tool.category == "bottle":
        # From the side away from the cup, at mid-body height, closing horizontally; the approach dips
        # GRASP_PITCH below the horizontal so that a robot's wrist stays clear of the table.
        d = T_world_target[:2, 3] - T_world_tool[:2, 3]
        u = np.array([d[0], d[1], 0.0]) / (np.linalg.norm(d) + 1e-12)
        z = math.cos(GRASP_PITCH) * u - math.sin(GRASP_PITCH) * np.array([0.0, 0.0, 1.0])
        x = np.cross([0.0, 0.0, 1.0], z)
        x /= np.linalg.norm(x)
        centre = T_world_tool[:3, 3] + np.array([0.0, 0.0, 0.5 * tool.params["body_height"]])
        return pose(np.column_stack([x, np.cross(z, x), z]), centre)
    if tool.category == "brush":
        handle = T_world_tool[:3, :3] @ np.asarray(tool.keypoints["handle"], float) + T_world_tool[:3, 3]
        # From the top; raised if needed so that the fingertips stay FINGERTIP_CLEARANCE above the table.
        handle[2] = max(handle[2], T_world_tool[2, 3] + FINGERTIP_REACH + FINGERTIP_CLEARANCE)
        # Closing across the handle: the brush's y made horizontal. A brush at rest is tilted a little (a
        # user mesh whose mass sits off its axis settles 0.01-0.02 degrees from flat), and its y axis taken
        # as it is would not be orthogonal to the vertical approach: the grasp would be no rotation.
        z = np.array([0.0, 0.0, -1.0])
        y_tool = R_tool[:, 1]
        x = np.array([y_tool[0], y_tool[1], 0.0]) / np.linalg.norm(y_tool[:2])
        return pose(np.column_stack([x, np.cross(z, x), z]), handle)
    raise InputError(f"grasp_pose: no grasp defined for a {tool.category!r}")


def _smooth(s: float) -> float:
    return 0.5 - 0.5 * math.cos(math.pi * s)


def _truth_objects(world, setup: SceneSetup) -> list[dict]:
    return [
        {
            "name": m.name,
            "category": m.category,
            "instance_id": i + 1,
            "mask_value": i + 2,
            "params": m.params,
            "color": list(m.color),
            "keypoints": {k: np.asarray(v).tolist() for k, v in m.keypoints.items()},
            "height": m.height,
            "source": m.source,
        }
        for i, m in enumerate(world.models)
    ]


class _Recorder:
    """Moves the agent smoothly between poses, steps physics and records frames."""

    def __init__(
        self, world, setup: SceneSetup, writer: RecordingWriter | None, noise_rng: np.random.Generator | None
    ):
        from catmanip.sim.noise import apply_depth_noise

        self.world = world
        self.setup = setup
        self.writer = writer
        self.noise_rng = noise_rng
        self._noise = apply_depth_noise
        self.pose = world.object_poses()[setup.agent]
        self.frames: list[dict[str, list]] = []

    def record(self) -> int:
        out = self.world.render(segmentation=True)
        depth = self._noise(out.depth, self.noise_rng) if self.noise_rng is not None else out.depth
        if self.writer is not None:
            mask = (out.instance + 1).astype(np.uint16)  # 0 nothing, 1 table, 2 + i object i
            self.writer.add_frame(out.color, depth, mask)
        self.frames.append({n: T.tolist() for n, T in self.world.object_poses().items()})
        return len(self.frames) - 1

    def move(self, target: np.ndarray, frames: int) -> int:
        start = self.pose
        for f in range(frames):
            for k in range(STEPS_PER_FRAME):
                s = _smooth((f * STEPS_PER_FRAME + k + 1) / (frames * STEPS_PER_FRAME))
                self.world.set_mocap_pose(self.setup.agent, interpolate_pose(start, target, s))
                self.world.step(1)
            self.record()
        self.pose = target
        return len(self.frames) - 1

    def hold(self, frames: int) -> int:
        return self.move(self.pose, frames)


def run_demo(
    task: str,
    split: str,
    rng: np.random.Generator,
    writer: RecordingWriter | None = None,
    *,
    noise: bool = True,
    extra: tuple[ObjectModel, ...] = (),
    num_distractors: int | None = None,
    same_category: int | None = None,
) -> dict:
    """Samples a scene of ``task`` and performs it with the hand, recording frames into ``writer``.

    ``extra``, ``num_distractors`` and ``same_category`` are :func:`sample_scene`'s; the hand grasps the
    tool the task's rule picks among all objects of the task's categories.

    Returns:
        The truth dictionary (also written to ``truth.json`` by :func:`write_item`).
    """
    from catmanip.sim.world import World

    seeds = rng.spawn(3)
    setup = sample_scene(
        task, split, seeds[0], extra=extra, num_distractors=num_distractors, same_category=same_category
    )
    jitter, noise_rng = seeds[1], (seeds[2] if noise else None)
    by_name = {m.name: m for m in setup.models}
    tool, target = by_name[setup.tool], by_name[setup.target]
    world = World(setup.models, setup.poses, T_world_camera=setup.T_world_camera)
    if writer is not None:
        writer.intrinsics.check_image((world.intrinsics.height, world.intrinsics.width), "camera")
    try:
        world.settle(max_time=1.0)
        rec = _Recorder(world, setup, writer, noise_rng)
        rec.record()
        poses0 = world.object_poses()
        T_tool0, T_target = poses0[tool.name], poses0[target.name]
        G = _jitter(grasp_pose(task, tool, T_tool0, T_target), jitter)
        approach = G[:3, 2]
        pre = translated(G, -0.10 * approach + np.array([0.0, 0.0, 0.05]))
        rec.move(pre, 7)
        rec.move(G, 4)
        world.weld(setup.agent, tool.name, rigid=True)  # a hand holds firmly, however fast it moves
        poses = world.object_poses()
        T_hand_tool = np.linalg.inv(poses[setup.agent]) @ poses[tool.name]
        grasp_frame = rec.hold(1)
        step1 = {
            "step": 1,
            "tool": setup.agent,
            "target": tool.name,
            "key_frame": grasp_frame,
            "T_target_tool": (np.linalg.inv(poses[tool.name]) @ poses[setup.agent]).tolist(),
        }
        lift = translated(G, np.array([0.0, 0.0, max(0.12, 0.28 - G[2, 3])]))
        rec.move(lift, 4)
        P_tool = tasks.place_pose(
            task, tool.params, tool.keypoints, T_tool0, target.params, target.height, T_target
        )
        if task.startswith("stack"):
            P_tool = translated(P_tool, np.array([0.0, 0.0, 0.003]))  # release just above the top face
        P_tool = _jitter(P_tool, jitter)
        H_place = P_tool @ np.linalg.inv(T_hand_tool)
        rec.move(translated(H_place, np.array([0.0, 0.0, 0.10])), 8)
        rec.move(H_place, 5)
        key = rec.hold(2)
        poses = world.object_poses()
        step2 = {
            "step": 2,
            "tool": tool.name,
            "target": target.name,
            "key_frame": key,
            "T_target_tool": (np.linalg.inv(poses[target.name]) @ poses[tool.name]).tolist(),
        }
        if task.startswith("stack"):
            world.release(setup.agent, tool.name)
            rec.move(translated(H_place, np.array([0.0, 0.0, 0.12])), 4)
            rec.move(setup.poses[0], 5)
            world.settle(max_time=1.0)
            rec.record()
            judged = world.object_poses()
        else:
            judged = poses  # pouring and painting are judged at the keypose, while held
            rec.move(translated(H_place, np.array([0.0, 0.0, 0.10])), 3)
            rec.move(lift, 5)
            rec.move(translated(G, np.array([0.0, 0.0, 0.01])), 4)
            world.release(setup.agent, tool.name)
            rec.move(pre, 3)
            rec.move(setup.poses[0], 3)
        outcome = tasks.evaluate(
            task,
            tool.params,
            tool.keypoints,
            tool.height,
            judged[tool.name],
            target.params,
            target.height,
            judged[target.name],
        )
        truth = {
            "task": task,
            "split": split,
            "kind": "demonstration",
            "agent": setup.agent,
            "camera": {"T_world_camera": world.T_world_camera.tolist(), **world.intrinsics.to_dict()},
            "objects": _truth_objects(world, setup),
            "frames": rec.frames,
            "steps": [step1, step2],
            "ideal_place": {"T_target_tool": (np.linalg.inv(T_target) @ P_tool).tolist()},
            "success": outcome.success,
            "metrics": outcome.metrics,
        }
        return truth
    finally:
        world.close()


#: How far the gripper lifts the grasped tool in a test scene's second frame (metres).
GRASPED_LIFT = 0.10


def run_test_scene(
    task: str,
    split: str,
    rng: np.random.Generator,
    writer: RecordingWriter | None = None,
    *,
    noise: bool = True,
    extra: tuple[ObjectModel, ...] = (),
    num_distractors: int | None = None,
    same_category: int | None = None,
) -> dict:
    """A static scene of ``task`` with the robot's gripper and the ideal keyposes of both steps in truth.

    Two frames: frame 0 the scene before the grasp (step 1 is decided on it), frame 1 the gripper holding
    the tool at the ideal grasp keypose, lifted by :data:`GRASPED_LIFT` (step 2 is decided on it; truth's
    ``grasped`` names the frame, the tool and its pose in the gripper's frame). Scenes written before
    this hold frame 0 alone and no ``grasped``.

    ``extra``, ``num_distractors`` and ``same_category`` are :func:`sample_scene`'s.
    """
    from catmanip.sim.world import World

    seeds = rng.spawn(3)
    setup = sample_scene(
        task,
        split,
        seeds[0],
        extra=extra,
        agent="gripper",
        num_distractors=num_distractors,
        same_category=same_category,
    )
    by_name = {m.name: m for m in setup.models}
    tool, target = by_name[setup.tool], by_name[setup.target]
    world = World(setup.models, setup.poses, T_world_camera=setup.T_world_camera)
    try:
        world.settle(max_time=1.0)
        rec = _Recorder(world, setup, writer, seeds[2] if noise else None)
        rec.record()
        poses = world.object_poses()
        T_tool, T_target = poses[tool.name], poses[target.name]
        G = grasp_pose(task, tool, T_tool, T_target)
        P = tasks.place_pose(
            task, tool.params, tool.keypoints, T_tool, target.params, target.height, T_target
        )
        # The second state, where step 2 is decided: the gripper holding the tool at the ideal grasp,
        # lifted by GRASPED_LIFT (frame 1).
        world.set_mocap_pose(setup.agent, G)
        world.weld(setup.agent, tool.name, rigid=True)
        world.set_mocap_pose(setup.agent, translated(G, np.array([0.0, 0.0, GRASPED_LIFT])))
        world.step(1)
        grasped_frame = rec.record()
        held = world.object_poses()
        return {
            "task": task,
            "split": split,
            "kind": "test_scene",
            "grasped": {
                "frame": grasped_frame,
                "tool": tool.name,
                "T_gripper_tool": (np.linalg.inv(held[setup.agent]) @ held[tool.name]).tolist(),
            },
            "agent": setup.agent,
            "camera": {"T_world_camera": world.T_world_camera.tolist(), **world.intrinsics.to_dict()},
            "objects": _truth_objects(world, setup),
            "frames": rec.frames,
            "steps": [
                {
                    "step": 1,
                    "tool": setup.agent,
                    "target": tool.name,
                    "T_target_tool": (np.linalg.inv(T_tool) @ G).tolist(),
                },
                {
                    "step": 2,
                    "tool": tool.name,
                    "target": target.name,
                    "T_target_tool": (np.linalg.inv(T_target) @ P).tolist(),
                },
            ],
        }
    finally:
        world.close()


def write_item(
    task: str,
    split: str,
    seed: int,
    index: int,
    folder: str | Path,
    *,
    noise: bool = True,
    objects_json: str | Path | None = None,
    overwrite: bool = False,
    num_distractors: int | None = None,
    same_category: int | None = None,
) -> bool | None:
    """Generates item ``index`` of a batch (seed sequence ``(seed, index)``) into ``folder``.

    ``num_distractors`` fixes the number of distractors (0..8; default: 1 to 5 at random, fewer with
    same-category objects), ``same_category`` the number of extra objects of the task's own categories
    (0..4; default 0 to 2 at random): see :func:`sample_scene`.

    Train items are demonstrations (returns whether the demonstration met the task criterion); test items
    are static scenes (returns None).
    """
    from catmanip.sim.meshio import load_objects_json

    rng = np.random.default_rng([int(seed), int(index)])
    extra: tuple[ObjectModel, ...] = ()
    if objects_json is not None:
        extra = tuple(load_objects_json(objects_json))
    intrinsics = DEFAULT_INTRINSICS
    run = run_demo if split == "train" else run_test_scene
    from catmanip.io.camera import write_camera_json

    with RecordingWriter(folder, intrinsics, overwrite=overwrite) as writer:  # an error leaves NAME.partial
        truth = run(
            task,
            split,
            rng,
            writer,
            noise=noise,
            extra=extra,
            num_distractors=num_distractors,
            same_category=same_category,
        )
        # camera.json gets the pose too (the writer was opened before the camera was sampled).
        write_camera_json(
            writer.partial / "camera.json", intrinsics, np.asarray(truth["camera"]["T_world_camera"])
        )
        writer.write_truth(truth)
    return truth.get("success")
