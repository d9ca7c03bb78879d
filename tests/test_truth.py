# SPDX-License-Identifier: BSD-3-Clause
"""catmanip.io.truth: the one reader of truth.json (known answers, a generated scene, malformed files)."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest

from catmanip.exceptions import DataFileError, InputError
from catmanip.io import DEFAULT_INTRINSICS, open_recording
from catmanip.io.recording import RecordingWriter
from catmanip.io.truth import SceneTruth, read_truth


def _pose(x: float, yaw: float = 0.0) -> list[list[float]]:
    c, s = np.cos(yaw), np.sin(yaw)
    return [[c, -s, 0.0, x], [s, c, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]


def _demo() -> dict:
    """A small demonstration's truth with known numbers (the schema catmanip.sim.demos writes)."""
    objects = [
        ("hand", "hand", {"palm_length": 0.1}, {"palm": [0.0, 0.0, -0.04]}, 0.03),
        ("box", "box", {"sx": 0.05, "sy": 0.06, "sz": 0.07}, {"top_center": [0.0, 0.0, 0.07]}, 0.07),
        ("cup", "cup", {"outer_radius": 0.04, "height": 0.09}, {"rim_center": [0.0, 0.0, 0.09]}, 0.09),
    ]
    return {
        "task": "stack_small_on_large",
        "split": "train",
        "kind": "demonstration",
        "agent": "hand",
        "camera": {"T_world_camera": _pose(0.5, 0.3), **DEFAULT_INTRINSICS.to_dict()},
        "objects": [
            {
                "name": n,
                "category": c,
                "instance_id": i + 1,
                "mask_value": i + 2,
                "params": p,
                "color": [10 * i, 20, 30],
                "keypoints": kp,
                "height": h,
                "source": "procedural",
            }
            for i, (n, c, p, kp, h) in enumerate(objects)
        ],
        "frames": [{n: _pose(0.1 * k + 0.01 * f) for k, (n, *_) in enumerate(objects)} for f in range(3)],
        "steps": [
            {"step": 1, "tool": "hand", "target": "box", "key_frame": 1, "T_target_tool": _pose(0.0, 1.0)},
            {"step": 2, "tool": "box", "target": "cup", "key_frame": 2, "T_target_tool": _pose(0.2)},
        ],
        "ideal_place": {"T_target_tool": _pose(0.25)},
        "success": True,
        "metrics": {"distance": 0.004},
    }


def test_known_answers_round_trip_through_a_recording(tmp_path):
    data = _demo()
    with RecordingWriter(tmp_path / "demo", DEFAULT_INTRINSICS) as w:
        w.add_frame(np.zeros((480, 640, 3), np.uint8), np.ones((480, 640), np.float32))
        w.write_truth({**data, "frames": [{n: np.array(T) for n, T in f.items()} for f in data["frames"]]})
    truth = open_recording(tmp_path / "demo").truth()
    assert isinstance(truth, SceneTruth)
    assert (truth.task, truth.split, truth.kind, truth.agent) == (
        "stack_small_on_large",
        "train",
        "demonstration",
        "hand",
    )
    assert truth.num_frames == 3 and truth.agents == ("hand",)
    assert [o.name for o in truth.objects] == ["hand", "box", "cup"]
    box = truth.object("box")
    assert box.category == "box" and dict(box.params) == {"sx": 0.05, "sy": 0.06, "sz": 0.07}
    assert box.color == (10, 20, 30) and box.height == 0.07 and box.source == "procedural"
    assert (box.instance_id, box.mask_value) == (2, 3) and not box.is_agent and truth.object("hand").is_agent
    np.testing.assert_array_equal(box.keypoints["top_center"], [0.0, 0.0, 0.07])
    for f in range(3):
        for n, T in truth.poses(f).items():
            assert T.dtype == np.float64 and T.shape == (4, 4)
            np.testing.assert_array_equal(T, np.array(data["frames"][f][n]))
    step1, step2 = truth.steps
    assert (step1.step, step1.tool, step1.target, step1.key_frame) == (1, "hand", "box", 1)
    assert (step2.step, step2.tool, step2.target, step2.key_frame) == (2, "box", "cup", 2)
    np.testing.assert_array_equal(step1.T_target_tool, np.array(_pose(0.0, 1.0)))
    np.testing.assert_array_equal(truth.T_target_tool_ideal, np.array(_pose(0.25)))
    assert truth.intrinsics == DEFAULT_INTRINSICS
    np.testing.assert_array_equal(truth.T_world_camera, np.array(_pose(0.5, 0.3)))
    assert truth.success is True and dict(truth.metrics) == {"distance": 0.004}
    # the same through read_truth, from the file or its folder, and from the parsed dictionary
    for other in (read_truth(tmp_path / "demo"), read_truth(tmp_path / "demo" / "truth.json")):
        np.testing.assert_array_equal(other.poses(2)["cup"], truth.poses(2)["cup"])
    assert SceneTruth.from_dict(data).steps[1].target == "cup"


def test_truth_is_read_only():
    truth = SceneTruth.from_dict(_demo())
    arrays = [truth.T_world_camera, truth.T_target_tool_ideal, *(s.T_target_tool for s in truth.steps)]
    arrays += [T for f in truth.frames for T in f.values()]
    arrays += [p for o in truth.objects for p in o.keypoints.values()]
    for a in arrays:
        with pytest.raises(ValueError, match="read-only"):
            a[(0,) * a.ndim] = 5.0
    with pytest.raises(TypeError):
        truth.poses(0)["box"] = np.eye(4)  # type: ignore[index]
    with pytest.raises(TypeError):
        truth.object("box").params["sx"] = 1.0  # type: ignore[index]
    with pytest.raises(AttributeError):
        truth.task = "pour"  # type: ignore[misc]


def test_optional_entries_and_lookups():
    data = _demo()
    for key in ("camera", "split", "kind", "agent", "ideal_place", "success", "metrics"):
        del data[key]
    for o in data["objects"]:
        for key in ("keypoints", "source", "instance_id", "mask_value"):
            del o[key]
    for s in data["steps"]:
        del s["key_frame"]
    truth = SceneTruth.from_dict(data)
    assert truth.intrinsics is None and truth.T_world_camera is None and truth.agent is None
    assert truth.success is None and dict(truth.metrics) == {} and truth.T_target_tool_ideal is None
    assert [(o.instance_id, o.mask_value, o.source) for o in truth.objects][2] == (3, 4, "procedural")
    assert truth.steps[0].key_frame is None and dict(truth.objects[0].keypoints) == {}
    with pytest.raises(InputError, match="no object named"):
        truth.object("bottle")
    with pytest.raises(InputError, match=r"0\.\.2"):
        truth.poses(3)


def test_a_generated_test_scene(tmp_path):
    from catmanip import tasks
    from catmanip.sim.demos import write_item
    from catmanip.sim.families import object_from_params

    write_item("pour", "test", 3, 0, tmp_path / "scene", num_distractors=2)
    rec = open_recording(tmp_path / "scene")
    truth = rec.truth()
    raw = json.loads((tmp_path / "scene" / "truth.json").read_text())
    assert truth.task == "pour" and truth.kind == "test_scene" and truth.split == "test"
    assert (
        truth.agents == ("gripper",) and len(truth.objects) == 5 and truth.num_frames == rec.num_frames == 2
    )
    np.testing.assert_array_equal(truth.T_world_camera, rec.T_world_camera)
    assert truth.intrinsics == rec.intrinsics
    for o, r in zip(truth.objects, raw["objects"], strict=True):
        assert (o.name, o.category, dict(o.params), list(o.color), o.height) == (
            r["name"],
            r["category"],
            r["params"],
            r["color"],
            r["height"],
        )
        np.testing.assert_array_equal(truth.poses(0)[o.name], np.array(raw["frames"][0][o.name]))
        # the model rebuilt from what truth holds is the one that was rendered
        model = object_from_params(o.category, dict(o.params), o.color, o.name)
        assert model.height == o.height and model.keypoints.keys() == o.keypoints.keys()
        for k, p in o.keypoints.items():
            np.testing.assert_array_equal(model.keypoints[k], p)
    grasp, place = truth.steps
    assert grasp.tool == "gripper" and grasp.target == place.tool == "bottle" and place.target == "cup"
    tool, target = truth.object("bottle"), truth.object("cup")
    poses = truth.poses(0)
    out = tasks.evaluate(
        "pour",
        dict(tool.params),
        dict(tool.keypoints),
        tool.height,
        poses["cup"] @ place.T_target_tool,
        dict(target.params),
        target.height,
        poses["cup"],
    )
    assert out.success, out.metrics


def _set(data: dict, path: tuple, value: object) -> dict:
    out = copy.deepcopy(data)
    node = out
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    return out


def _drop(data: dict, path: tuple) -> dict:
    out = copy.deepcopy(data)
    node = out
    for key in path[:-1]:
        node = node[key]
    del node[path[-1]]
    return out


MALFORMED = [
    ([1, 2, 3], r"expected a JSON object with task, objects, frames and steps, got a list of 3"),
    ({}, r"missing \['task', 'objects', 'frames', 'steps'\]"),
    ("frames=[]", r"frames: expected a list of at least one frame of object poses, got a list of 0"),
    ("objects=[]", r"objects: expected a non-empty list"),
    ("task=juggle", r"task: expected one of \['stack_small_on_large'"),
    ("no objects.1.height", r"objects\[1\]: missing keys \['height'\]"),
    ("objects.1.color=[1, 2]", r"object 'box' color: expected \[r, g, b\] integers 0\.\.255"),
    ("objects.1.params.sx=big", r"object 'box' params\.sx: expected a finite number"),
    ("objects.1.keypoints.top_center=[0, 0]", r"object 'box' keypoints\.top_center: expected a point"),
    ("objects.1.height=-1", r"object 'box' height: expected metres >= 0"),
    ("objects.1.name=hand", r"expected unique names"),
    ("no frames.1.cup", r"frames\[1\]: expected a pose for every object .*missing \['cup'\]"),
    ("frames.1.ghost=eye", r"frames\[1\]: .*poses of unknown objects \['ghost'\]"),
    ("frames.2.box=scaled", r"frames\[2\]\['box'\]: the rotation part is not a proper rotation"),
    ("frames.0.box=[[1, 2]]", r"frames\[0\]\['box'\]: expected a finite 4x4"),
    ("steps=none", r"steps: expected a list of steps, got NoneType"),
    ("steps.1.step=3", r"steps\[1\]\.step: expected 1 or 2, got int 3"),
    ("steps.1.target=bottle", r"steps\[1\]\.target: 'bottle' is not one of the objects"),
    ("steps.1.key_frame=3", r"steps\[1\]\.key_frame: expected a frame index below 3"),
    ("no steps.0.T_target_tool", r"steps\[0\]: missing keys \['T_target_tool'\]"),
    ("camera.fx=-1", r"the camera entry does not describe a camera"),
    ("no camera.width", r"the camera entry does not describe a camera"),
    ("camera.T_world_camera=[[1]]", r"camera\.T_world_camera: expected a finite 4x4"),
    (
        "camera.fx=true",
        r'the camera entry does not describe a camera \(camera: "fx": expected .*true \(a boolean\)',
    ),
    ("camera.fx='615'", r'the camera entry does not describe a camera \(camera: "fx": .*"615" \(a string\)'),
    (
        "camera.width='640'",
        r'camera: "width": expected a positive integer \(pixels\), got "640" \(a string\)',
    ),
    ("frames.1.box=eye-string", r"frames\[1\]\['box'\]\[0\]\[3\]: expected a number, got \"0\" \(a string\)"),
    ("steps.0.T_target_tool=eye-bool", r"steps\[0\]\.T_target_tool\[3\]\[3\]: expected a number, got true"),
    (
        "objects.1.keypoints.top_center=[0, 0, true]",
        r"object 'box' keypoints\.top_center: expected a finite number",
    ),
    ("agent=robot", r"agent: 'robot' is not one of the objects"),
    ("success=yes", r"success: expected true, false or null"),
    ("metrics.distance=none", r"metrics\.distance: expected a finite number"),
    ("ideal_place={}", r"ideal_place: expected an object with T_target_tool"),
]

_EYE = np.eye(4).tolist()
_VALUES = {
    "none": None,
    "eye": _EYE,
    "scaled": np.diag([2.0, 1, 1, 1]).tolist(),
    "{}": {},
    "true": True,
    "'615'": "615",
    "'640'": "640",
    "eye-string": [[1.0, 0.0, 0.0, "0"], *_EYE[1:]],  # a string is not a number, even one that reads as one
    "eye-bool": [*_EYE[:3], [0.0, 0.0, 0.0, True]],  # nor is true 1
}


def _malformed(spec: object) -> object:
    if not isinstance(spec, str):
        return spec
    data = _demo()
    drop = spec.startswith("no ")
    where, _, value = spec.removeprefix("no ").partition("=")
    path = tuple(int(k) if k.isdigit() else k for k in where.split("."))
    if drop:
        return _drop(data, path)
    return _set(
        data,
        path,
        _VALUES[value] if value in _VALUES else json.loads(value) if value[0] in "[-0123456789" else value,
    )


@pytest.mark.parametrize(("spec", "match"), MALFORMED, ids=[str(m[0])[:40] for m in MALFORMED])
def test_malformed_truth_is_a_clear_data_file_error(spec, match, tmp_path):
    path = tmp_path / "truth.json"
    path.write_text(json.dumps(_malformed(spec)))
    with pytest.raises(DataFileError, match=match) as err:
        read_truth(path)
    assert str(path) in str(err.value) and "catmanip generate" in str(err.value)  # where, and what to do


def test_unreadable_files(tmp_path):
    with pytest.raises(DataFileError, match="does not exist"):
        read_truth(tmp_path / "truth.json")
    (tmp_path / "truth.json").write_text("{not json")
    with pytest.raises(DataFileError, match="not valid JSON"):
        read_truth(tmp_path)


JUNK = (None, True, -1, 2.5, "x", [], [1, 2, 3], {}, {"a": 1}, [[1, 2], [3]])


def _paths(node: object, prefix: tuple = ()):
    yield prefix
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, (*prefix, k))
    elif isinstance(node, list) and not (node and isinstance(node[0], float)):  # not into numbers
        for k, v in enumerate(node):
            yield from _paths(v, (*prefix, k))


def test_any_value_replaced_by_junk_reads_or_raises_data_file_error():
    """Every entry of a valid truth replaced by values of other types: the reader either accepts it (an
    optional entry, or a value of a type that fits) or raises DataFileError, never TypeError, KeyError..."""
    data = _demo()
    paths = [p for p in _paths(data) if p]
    assert len(paths) > 100
    rejected = 0
    for path in paths:
        for junk in JUNK:
            try:
                SceneTruth.from_dict(_set(data, path, junk))
            except DataFileError:
                rejected += 1
    assert rejected > 0.8 * len(paths) * len(JUNK)
