# SPDX-License-Identifier: BSD-3-Clause
"""Scripted demonstrations and test scenes: task criteria met, determinism, on-disk layout, perception."""

from __future__ import annotations

import hashlib
import itertools
import json
from pathlib import Path

import numpy as np
import pytest

from catmanip import InputError, tasks
from catmanip.io import open_recording
from catmanip.io.truth import read_truth
from catmanip.perception import observe_scene
from catmanip.sim.gl import select_gl_backend

select_gl_backend()

from catmanip.sim import demos  # noqa: E402
from catmanip.sim.generate import generate_dataset  # noqa: E402


def digest(folder: Path) -> dict[str, str]:
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


@pytest.mark.parametrize("task", tasks.TASKS)
def test_demonstration_meets_the_task_criterion(task, tmp_path):
    success = demos.write_item(task, "train", 11, 0, tmp_path / "d")
    assert success is True
    rec = open_recording(tmp_path / "d")
    truth = rec.truth()
    assert 30 <= rec.num_frames <= 60 and truth.num_frames == rec.num_frames
    assert truth.success and truth.kind == "demonstration"
    step1, step2 = truth.steps
    assert (
        step1.tool == "hand"
        and step2.target
        == tasks.choose_pair(
            task, {o.name: (o.category, dict(o.params)) for o in truth.objects if o.category != "hand"}
        )[1]
    )
    assert step1.target == step2.tool and 0 < step1.key_frame < step2.key_frame < rec.num_frames
    # The grasped object moves with the hand between the two key frames: its pose in the hand is constant.
    f1, f2 = truth.poses(step1.key_frame), truth.poses(step2.key_frame)
    rel = [np.linalg.inv(f["hand"]) @ f[step2.tool] for f in (f1, f2)]
    np.testing.assert_allclose(rel[0], rel[1], atol=3e-3)  # the weld is soft: a few mrad under load
    # Camera.json carries the pose; frames are the renderer's size.
    assert rec.T_world_camera is not None and rec.frame(0).depth.shape == (480, 640)


@pytest.mark.slow
def test_demonstrations_vary_and_are_deterministic(tmp_path):
    a = generate_dataset("stack_small_on_large", "train", 2, 5, tmp_path / "a", workers=1)
    b = generate_dataset("stack_small_on_large", "train", 2, 5, tmp_path / "b", workers=2)
    assert all(r.ok and r.success for r in a + b)
    da, db = digest(tmp_path / "a"), digest(tmp_path / "b")
    assert da == db  # same seed, same files, whatever the number of workers
    t0, t1 = (read_truth(tmp_path / "a" / f"demo_000{i}") for i in (0, 1))
    assert not np.array_equal(t0.steps[1].T_target_tool, t1.steps[1].T_target_tool)  # natural variation
    index = json.loads((tmp_path / "a" / "index.json").read_text())
    assert [i["name"] for i in index["items"]] == ["demo_0000", "demo_0001"]


@pytest.mark.parametrize("task", tasks.TASKS)
def test_test_scene_truth_holds_ideal_keyposes(task, tmp_path):
    # The scenes this test was written on (no same-category objects; see the test below for them).
    assert demos.write_item(task, "test", 2, 0, tmp_path / "s", same_category=0) is None
    rec = open_recording(tmp_path / "s")
    truth = rec.truth()
    assert rec.num_frames == 2 and truth.kind == "test_scene" and truth.agent == "gripper"
    assert truth.agents == ("gripper",) and truth.success is None
    poses = truth.poses(0)
    step1, step2 = truth.steps
    assert step1.key_frame is None and step2.key_frame is None
    tool, target = truth.object(step2.tool), truth.object(step2.target)
    placed = poses[target.name] @ step2.T_target_tool
    out = tasks.evaluate(
        task,
        dict(tool.params),
        dict(tool.keypoints),
        tool.height,
        placed,
        dict(target.params),
        target.height,
        poses[target.name],
    )
    assert out.success, out.metrics
    grasp = poses[tool.name] @ step1.T_target_tool
    assert np.linalg.norm(grasp[:3, 3] - poses[tool.name][:3, 3]) < 0.15  # the gripper at the tool
    # Frame 1: the gripper holds the tool at the ideal grasp, lifted 10 cm; nothing else moved.
    raw = json.loads((tmp_path / "s" / "truth.json").read_text())
    assert raw["grasped"]["frame"] == 1 and raw["grasped"]["tool"] == tool.name
    held = truth.poses(1)
    lift = held["gripper"][:3, 3] - grasp[:3, 3]
    np.testing.assert_allclose(lift, [0.0, 0.0, demos.GRASPED_LIFT], atol=1e-6)
    np.testing.assert_allclose(held["gripper"][:3, :3], grasp[:3, :3], atol=1e-6)
    np.testing.assert_allclose(
        held[tool.name], held["gripper"] @ np.array(raw["grasped"]["T_gripper_tool"]), atol=1e-6
    )
    np.testing.assert_allclose(
        np.linalg.inv(grasp) @ poses[tool.name], raw["grasped"]["T_gripper_tool"], atol=1e-6
    )
    for name in poses:
        if name not in (tool.name, "gripper"):
            assert np.linalg.norm(held[name][:3, 3] - poses[name][:3, 3]) < 2e-3, name
    # The perception core finds every object of the scene (the gripper included) near its true place.
    obs = observe_scene(rec.frame(0))
    assert len(obs.objects) == len(truth.objects)
    T_world_camera = rec.T_world_camera
    found = np.array([(T_world_camera @ np.r_[o.centroid, 1.0])[:3] for o in obs.objects])
    for name, T in poses.items():
        d = np.linalg.norm(found[:, :2] - T[:2, 3], axis=1).min()
        assert d < 0.06, f"{name} not found near {T[:3, 3]}"


def test_bad_requests(tmp_path):
    with pytest.raises(InputError, match="expected one of"):
        generate_dataset("juggle", "train", 1, 0, tmp_path / "x")
    with pytest.raises(InputError, match="--split"):
        generate_dataset("pour", "validation", 1, 0, tmp_path / "x")
    with pytest.raises(InputError, match="--count"):
        generate_dataset("pour", "train", 0, 0, tmp_path / "x")
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "keep.txt").write_text("data")
    with pytest.raises(InputError, match="already holds data"):
        generate_dataset("pour", "test", 1, 0, tmp_path / "full")
    assert (tmp_path / "full" / "keep.txt").is_file()
    # The user's own folder is never replaced, not even with overwrite (issue 9); a dataset folder is.
    with pytest.raises(InputError, match="already holds data that catmanip did not write"):
        generate_dataset("pour", "test", 1, 0, tmp_path / "full", overwrite=True)
    assert [p.name for p in (tmp_path / "full").iterdir()] == ["keep.txt"]
    assert generate_dataset("pour", "test", 1, 0, tmp_path / "ds")[0].ok
    res = generate_dataset("pour", "test", 1, 0, tmp_path / "ds", overwrite=True)
    assert res[0].ok and (tmp_path / "ds" / "scene_0000").is_dir()
    with pytest.raises(InputError, match="does not exist"):
        generate_dataset("pour", "test", 1, 0, tmp_path / "y", objects_json=tmp_path / "none.json")
    with pytest.raises(InputError, match=r"0\.\.8"):
        demos.sample_scene("pour", "train", np.random.default_rng(0), num_distractors=20)


def test_user_meshes_join_scenes(tmp_path):
    obj = tmp_path / "cube.obj"
    v = [(x, y, z) for x in (0, 1) for y in (0, 1) for z in (0, 1)]
    faces = [(1, 3, 4, 2), (5, 6, 8, 7), (1, 2, 6, 5), (3, 7, 8, 4), (1, 5, 7, 3), (2, 4, 8, 6)]
    obj.write_text(
        "".join(f"v {a} {b} {c}\n" for a, b, c in v) + "".join(f"f {' '.join(map(str, f))}\n" for f in faces)
    )
    spec = tmp_path / "objects.json"
    spec.write_text(
        json.dumps([{"path": "cube.obj", "category": "block", "scale": 0.05, "color": [10, 20, 200]}])
    )
    res = generate_dataset("pour", "test", 4, 1, tmp_path / "out", objects_json=spec, same_category=0)
    assert all(r.ok for r in res)
    sources = [[o.source for o in read_truth(tmp_path / "out" / r.name).objects] for r in res]
    with_cube = [s for s in sources if any(x.endswith("cube.obj") for x in s)]
    assert 0 < len(with_cube) < 4  # each user object joins a scene with probability 1/2


def test_masks_match_objects_and_perception(tmp_path):
    demos.write_item(
        "stack_small_on_large", "test", 4, 0, tmp_path / "s", noise=False, num_distractors=3, same_category=0
    )
    rec = open_recording(tmp_path / "s")
    truth, mask, frame = rec.truth(), rec.mask(0), rec.frame(0)
    assert mask.shape == (480, 640) and mask.dtype == np.uint16
    assert len(truth.objects) == 6  # gripper + 2 boxes + 3 distractors
    # Every object's mask pixels back-project onto points within its bounding sphere.
    from catmanip.perception import depth_to_cloud

    cloud = depth_to_cloud(frame.depth, rec.intrinsics).reshape(-1, 3).astype(np.float64)
    world = (rec.T_world_camera @ np.c_[cloud, np.ones(len(cloud))].T).T[:, :3]
    poses = truth.poses(0)
    for i, o in enumerate(truth.objects):
        assert (o.instance_id, o.mask_value) == (i + 1, i + 2)
        sel = (mask.reshape(-1) == o.mask_value) & np.isfinite(world[:, 0])
        assert sel.sum() > 200, o.name
        centre = poses[o.name][:3, 3]
        assert np.linalg.norm(world[sel] - centre, axis=1).max() < 0.2, o.name
    # Perception's objects coincide with the masks (IoU against the best-overlapping object mask).
    obs = observe_scene(frame)
    assert len(obs.objects) == 6
    for ob in obs.objects:
        values, counts = np.unique(mask[ob.mask], return_counts=True)
        best = values[np.argmax(counts)]
        inter = counts.max()
        union = ob.mask.sum() + (mask == best).sum() - inter
        assert inter / union > 0.7  # the lowest 1 cm of each object belongs to the table


def test_more_objects_than_fit_is_a_clear_error():
    from catmanip.sim.sampling import sample_object

    rng = np.random.default_rng(0)
    from dataclasses import replace

    big = [sample_object("box", "train", rng, name=f"big_{i}", size_class="large") for i in range(40)]
    extra = tuple(replace(m, category="block") for m in big)  # user objects that join as distractors
    with pytest.raises(InputError, match="fit"):
        demos.sample_scene("pour", "train", rng, extra=extra)


def _revolved_obj(path: Path, profile: list[tuple[float, float]], segments: int = 24) -> None:
    """A closed surface of revolution about z from (radius, z) points, bottom to top, as an OBJ file."""
    lines, rings = [], []
    for r, z in profile:
        ring = []
        for k in range(segments):
            a = 2 * np.pi * k / segments
            lines.append(f"v {r * np.cos(a):.6f} {r * np.sin(a):.6f} {z:.6f}")
            ring.append(len(lines))
        rings.append(ring)
    lines.append(f"v 0 0 {profile[0][1]}")
    bottom = len(lines)
    lines.append(f"v 0 0 {profile[-1][1]}")
    top = len(lines)
    for lo, hi in itertools.pairwise(rings):
        for k in range(segments):
            a, b, c, d = lo[k], lo[(k + 1) % segments], hi[(k + 1) % segments], hi[k]
            lines.append(f"f {a} {b} {c} {d}")
    for k in range(segments):
        lines.append(f"f {bottom} {rings[0][(k + 1) % segments]} {rings[0][k]}")
        lines.append(f"f {top} {rings[-1][k]} {rings[-1][(k + 1) % segments]}")
    path.write_text("\n".join(lines) + "\n")


@pytest.mark.slow
def test_user_mesh_takes_a_task_role(tmp_path):
    # A user's own bottle (body, shoulder, neck) becomes the tool of some pouring demonstrations.
    _revolved_obj(tmp_path / "my_bottle.obj", [(0.03, 0.0), (0.03, 0.12), (0.012, 0.16), (0.012, 0.2)])
    spec = tmp_path / "objects.json"
    spec.write_text(json.dumps([{"path": "my_bottle.obj", "category": "bottle", "scale": 1.0}]))
    res = generate_dataset("pour", "train", 4, 3, tmp_path / "out", objects_json=spec)
    assert all(r.ok for r in res)
    used = []
    for r in res:
        truth = read_truth(tmp_path / "out" / r.name / "truth.json")
        bottle = truth.object("bottle")
        if bottle.source.endswith("my_bottle.obj"):
            used.append(truth.success)
            assert bottle.keypoints["opening"] == pytest.approx([0.0, 0.0, 0.2], abs=1e-6)
    assert used and all(used)  # it took the role at least once, and the demonstrations still succeed


def _box_obj(path: Path, size: tuple[float, float, float]) -> None:
    """A closed box of ``size`` (metres, x y z) as an OBJ file, outward faces."""
    sx, sy, sz = size
    v = [(x * sx, y * sy, z * sz) for x in (0, 1) for y in (0, 1) for z in (0, 1)]
    faces = [(1, 3, 4, 2), (5, 6, 8, 7), (1, 2, 6, 5), (3, 7, 8, 4), (1, 5, 7, 3), (2, 4, 8, 6)]
    path.write_text(
        "".join(f"v {a} {b} {c}\n" for a, b, c in v) + "".join(f"f {' '.join(map(str, f))}\n" for f in faces)
    )


@pytest.fixture
def user_boxes(tmp_path) -> Path:
    """OBJECTS.json of two user boxes: 13 x 11 x 9 cm (larger than every procedural box) and 6 x 5 x 4 cm
    (larger than stacking's small boxes, smaller than its large ones)."""
    _box_obj(tmp_path / "big.obj", (0.13, 0.11, 0.09))
    _box_obj(tmp_path / "little.obj", (0.06, 0.05, 0.04))
    spec = tmp_path / "objects.json"
    spec.write_text(
        json.dumps([{"path": "big.obj", "category": "box"}, {"path": "little.obj", "category": "box"}])
    )
    return spec


def _volumes(objects) -> dict[str, float]:
    return {o.name: o.params["sx"] * o.params["sy"] * o.params["sz"] for o in objects if o.category == "box"}


def test_box_roles_follow_measured_sizes(user_boxes):
    # A user box takes the small or the large slot at random; the roles follow the measured volumes by the
    # task's rule, so the 13 x 11 x 9 cm box is never the small box and the 6 x 5 x 4 cm one is the large box
    # only beside a smaller box.
    from catmanip.sim.meshio import load_objects_json

    extra = tuple(load_objects_json(user_boxes))
    for task in ("stack_small_on_large", "stack_large_on_small", "paint"):
        roles: set[tuple[str, str]] = set()
        for seed in range(40):
            setup = demos.sample_scene(task, "train", np.random.default_rng(seed), extra=extra)
            boxes = [m for m in setup.models if m.category == "box"]
            volume = {m.name: m.params["sx"] * m.params["sy"] * m.params["sz"] for m in boxes}
            smallest, largest = min(volume, key=volume.get), max(volume, key=volume.get)
            assert (setup.tool, setup.target) == tasks.choose_pair(
                task, {m.name: (m.category, m.params) for m in setup.models}
            )
            if task == "stack_small_on_large":
                assert (setup.tool, setup.target) == (smallest, largest) == ("box_small", "box_large")
            elif task == "stack_large_on_small":
                assert (setup.tool, setup.target) == (largest, smallest) == ("box_large", "box_small")
            else:
                assert setup.target == largest == "box"
            roles |= {(m.name, Path(m.source).stem) for m in boxes}
        if task.startswith("stack"):
            # Both user boxes took roles, the 6 x 5 x 4 cm one as either; the 13 x 11 x 9 cm one only as large.
            assert {("box_large", "big"), ("box_large", "little"), ("box_small", "little")} <= roles
            assert ("box_small", "big") not in roles


@pytest.mark.slow
def test_generated_stacking_with_user_boxes_picks_by_size(user_boxes, tmp_path):
    # Through catmanip generate --objects: in demonstrations and test scenes the tool of step 2 (the object
    # grasped in step 1) is the smallest box by volume, the target the largest, and demonstrations succeed.
    from catmanip.cli import main

    used = 0
    for split, count in (("train", 4), ("test", 6)):
        out = tmp_path / split
        argv = ["generate", "--task", "stack_small_on_large", "--split", split, "--count", str(count)]
        assert main([*argv, "--seed", "3", "--out", str(out), "--objects", str(user_boxes), "--quiet"]) == 0
        for item in sorted(out.glob("*_0*")):
            truth = read_truth(item / "truth.json")
            volume = _volumes(truth.objects)
            step1, step2 = truth.steps
            assert step1.target == step2.tool == min(volume, key=volume.get)
            assert step2.target == max(volume, key=volume.get)
            assert volume[step2.target] > 1.15 * volume[step2.tool]
            if split == "train":
                assert truth.success
            used += any(o.source.endswith(".obj") for o in truth.objects if o.category == "box")
    assert used >= 3  # the user boxes took roles


def _user_brush(folder: Path) -> Path:
    """OBJECTS.json of a flat user brush: a 12 x 2.2 x 1.5 cm handle and a 5 x 4.5 x 2 cm head off its axis
    (wider on +y), two closed boxes. It rests on both and settles tilted by about 0.01 degrees about x and y
    (MuJoCo's soft contacts give way more under the heavier side)."""
    parts = [(0.0, -0.010, 0.0, 0.12, 0.012, 0.015), (0.12, -0.020, 0.0, 0.17, 0.025, 0.020)]
    lines, faces = [], []
    for x0, y0, z0, x1, y1, z1 in parts:
        base = len(lines)
        lines += [f"v {x} {y} {z}" for x in (x0, x1) for y in (y0, y1) for z in (z0, z1)]
        for f in [(1, 3, 4, 2), (5, 6, 8, 7), (1, 2, 6, 5), (3, 7, 8, 4), (1, 5, 7, 3), (2, 4, 8, 6)]:
            faces.append("f " + " ".join(str(base + i) for i in f))
    (folder / "flat_brush.obj").write_text("\n".join(lines + faces) + "\n")
    spec = folder / "brush.json"
    spec.write_text(json.dumps([{"path": "flat_brush.obj", "category": "brush", "color": [200, 30, 30]}]))
    return spec


def _rigidity(T) -> float:
    R = np.asarray(T, float)[:3, :3]
    return float(np.abs(R.T @ R - np.eye(3)).max())


def test_grasp_of_a_tilted_brush_is_a_rotation(tmp_path):
    # The reproduction: the flat user brush settles a little tilted, and its grasp (closing along the
    # brush's y, approaching straight down) was |R^T R - I| = 8e-5 off a rotation, which set_mocap_pose and
    # truth.json's readers refuse.
    from catmanip._checks import check_transform
    from catmanip.sim.meshio import load_objects_json
    from catmanip.sim.world import World

    brush = demos.as_role(load_objects_json(_user_brush(tmp_path))[0], "brush")
    with World([brush], [np.eye(4)]) as world:
        world.settle(max_time=1.0)
        T_brush = world.object_poses()[brush.name]
    assert _rigidity(T_brush) < 1e-12
    assert abs(T_brush[2, 1]) > 2e-5  # tilted about its long axis: y is not horizontal
    G = demos.grasp_pose("paint", brush, T_brush, np.eye(4))
    check_transform(G, "grasp", tol=1e-9)
    assert _rigidity(G) < 1e-12 and abs(np.linalg.det(G[:3, :3]) - 1) < 1e-12
    np.testing.assert_allclose(G[:3, 2], [0.0, 0.0, -1.0], atol=1e-15)  # straight down
    assert abs(G[2, 0]) < 1e-15 and G[:3, 0] @ T_brush[:3, 1] > np.cos(1e-3)  # closing across the handle


@pytest.mark.slow
def test_demos_and_scenes_with_a_tilted_user_brush_are_written_and_planned(tmp_path, iiwa):
    # Through catmanip generate --objects: no demonstration is skipped, every pose of truth.json is a
    # rotation to 1e-9, and a test scene with the user brush plans on its truth.
    from catmanip.cli import main
    from catmanip.pipeline import plan_recording

    spec = _user_brush(tmp_path)
    used = 0
    for split in ("train", "test"):
        out = tmp_path / split
        argv = ["generate", "--task", "paint", "--split", split, "--count", "4", "--seed", "0"]
        assert main([*argv, "--out", str(out), "--objects", str(spec), "--quiet"]) == 0
        for item in sorted(out.glob("*_0*")):
            raw = json.loads((item / "truth.json").read_text())
            poses = [T for frame in raw["frames"] for T in frame.values()]
            poses += [s["T_target_tool"] for s in raw["steps"]]
            assert max(_rigidity(T) for T in poses) < 1e-9, item.name
            brush = next(o for o in raw["objects"] if o["category"] == "brush")
            if brush["source"].endswith("flat_brush.obj"):
                used += 1
                if split == "train":
                    assert raw["success"]
                else:
                    ps = plan_recording(item, iiwa, seed=0)
                    assert (ps.plan.tool, ps.plan.target) == (
                        raw["steps"][1]["tool"],
                        raw["steps"][1]["target"],
                    )
    assert used >= 2  # the user brush took the role in demonstrations and test scenes


def _own(task: str, models) -> list:
    spec = tasks.spec(task)
    return [m for m in models if m.category in (spec.tool_category, spec.target_category)]


def _check_same_category_scene(task: str, setup, count: int | None) -> int:
    """Checks a scene's same-category objects; returns their number."""
    own = _own(task, setup.models)
    extras = len(own) - 2
    assert extras == count if count is not None else 0 <= extras <= 2
    names = [m.name for m in setup.models]
    assert len(set(names)) == len(names)
    # The demonstrator picks by the task's rule among all of them, and the boxes' sizes decide it.
    assert (setup.tool, setup.target) == tasks.choose_pair(
        task, {m.name: (m.category, m.params) for m in own}
    )
    volumes = sorted(m.params["sx"] * m.params["sy"] * m.params["sz"] for m in own if m.category == "box")
    if task.startswith("stack"):
        assert volumes[1] >= 1.15 * volumes[0] and volumes[-1] >= 1.15 * volumes[-2]
    elif task == "paint" and len(volumes) > 1:
        assert volumes[-1] >= 1.15 * volumes[-2]
    # Other sizes and colours than the task's own objects of their category.
    for m in own[2:]:
        for first in own[:2]:
            if first.category == m.category:
                assert first.params != m.params and first.color != m.color
    return extras


@pytest.mark.parametrize("task", tasks.TASKS)
def test_same_category_objects_join_scenes(task):
    seen = set()
    for seed in range(12):
        rng = np.random.default_rng(seed)
        seen.add(_check_same_category_scene(task, demos.sample_scene(task, "train", rng), None))
    assert seen == {0, 1, 2}  # the default: 0 to 2 at random
    for count in range(5):
        # Paint's brushes take much room: four more objects on a test scene's table rarely fit.
        for split in ("train", "test") if task != "paint" or count < 3 else ("train",):
            setup = demos.sample_scene(task, split, np.random.default_rng(count), same_category=count)
            _check_same_category_scene(task, setup, count)
    categories = {
        m.category
        for seed in range(6)
        for m in demos.sample_scene(task, "train", np.random.default_rng(seed), same_category=2).models[3:5]
    }
    spec = tasks.spec(task)
    assert {spec.tool_category, spec.target_category} <= categories  # both of the task's categories


def test_same_category_is_checked():
    rng = np.random.default_rng(0)
    for bad in (5, -1, True, 1.5, "2"):
        with pytest.raises(InputError, match=r"same_category: expected"):
            demos.sample_scene("pour", "train", rng, same_category=bad)
    with pytest.raises(InputError, match=r"--same-category: expected 0\.\.4, got 7"):
        generate_dataset("pour", "test", 1, 0, "unused", same_category=7)


@pytest.mark.slow
def test_scenes_with_same_category_objects_are_demonstrated_and_planned(tmp_path, iiwa):
    # N = 2 in demonstrations and test scenes of every task: the hand grasps what the rule picks and the
    # demonstration succeeds; the test scene plans on its truth (plan_recording, as catmanip plan --truth).
    from catmanip.pipeline import plan_recording

    for task in tasks.TASKS:
        assert demos.write_item(task, "train", 5, 0, tmp_path / task / "demo", same_category=2) is True
        assert demos.write_item(task, "test", 5, 0, tmp_path / task / "scene", same_category=2) is None
        for item in ("demo", "scene"):
            truth = read_truth(tmp_path / task / item)
            own = [
                o
                for o in truth.objects
                if o.category in (tasks.spec(task).tool_category, tasks.spec(task).target_category)
            ]
            assert len(own) == 4
            pair = tasks.choose_pair(task, {o.name: (o.category, dict(o.params)) for o in own})
            assert (truth.steps[0].target, truth.steps[1].tool, truth.steps[1].target) == (pair[0], *pair)
        ps = plan_recording(tmp_path / task / "scene", iiwa, seed=0)
        assert (ps.plan.tool, ps.plan.target) == pair
