# SPDX-License-Identifier: BSD-3-Clause
"""catmanip.robot.obstacles: obstacles from an observed frame; robot placement; catmanip.decision."""

from __future__ import annotations

import json

import coal
import numpy as np
import pytest

import catmanip.testing.synthetic as syn
from catmanip._geometry import look_at
from catmanip.decision import HAND, Decision, decisions_from_truth
from catmanip.exceptions import DataFileError, InputError
from catmanip.io.camera import DEFAULT_INTRINSICS
from catmanip.io.truth import SceneTruth
from catmanip.perception import observe_scene
from catmanip.robot.obstacles import scene_obstacles
from catmanip.robot.task_plan import DEFAULT_T_WORLD_BASE, RobotPlacement
from catmanip.testing import depth_points


def _inside(obstacle, p: np.ndarray) -> bool:
    probe = coal.Sphere(1e-4)
    T1 = coal.Transform3s(obstacle.T_world_obstacle[:3, :3].copy(), obstacle.T_world_obstacle[:3, 3].copy())
    T2 = coal.Transform3s(np.eye(3), np.asarray(p, dtype=np.float64))
    return bool(
        coal.collide(obstacle.geometry(), T1, probe, T2, coal.CollisionRequest(), coal.CollisionResult())
    )


@pytest.fixture(scope="module")
def box_scene():
    boxes = (
        syn.Box((0.1, 0.05), (0.08, 0.12, 0.1), yaw=0.3),
        syn.Box((-0.15, -0.05), (0.06, 0.06, 0.15), yaw=-0.2),
    )
    T_world_camera = look_at((0.0, -0.7, 0.6), (0.0, 0.0, 0.05))  # the table frame is the world
    scene = syn.SyntheticScene(np.linalg.inv(T_world_camera), boxes)
    frame = syn.render(scene)
    points = np.ascontiguousarray(depth_points(frame.depth, DEFAULT_INTRINSICS).astype(np.float32))
    obs = observe_scene(points, frame.color)
    return boxes, T_world_camera, obs, points


def test_scene_obstacles_cover_the_boxes_and_the_table(box_scene):
    boxes, T_world_camera, obs, points = box_scene
    assert len(obs.objects) == 2
    obstacles = scene_obstacles(obs, T_world_camera, cloud=points)
    assert [o.name for o in obstacles] == ["table", "object_0", "object_1"]
    table = obstacles[0]
    # the table's top face lies on z = 0 (within the plane fit), and it spans the visible table
    top = table.T_world_obstacle[:3, 3] + table.T_world_obstacle[:3, 2] * table.size[2]
    assert abs(top[2]) < 2e-3 and abs(table.T_world_obstacle[2, 2] - 1) < 1e-4
    assert table.size[0] > 0.3 and table.size[1] > 0.2
    for o in obstacles[1:]:
        V = o.vertices
        assert V.min(axis=0)[2] < 0.003  # reaches down to the table
        # the observed hull holds the box's visible centre: centre of the front half of its top face
        centre = V.mean(axis=0)
        match = min(boxes, key=lambda b: np.hypot(b.center_xy[0] - centre[0], b.center_xy[1] - centre[1]))
        assert abs(V.max(axis=0)[2] - match.size[2]) < 4e-3  # top height of the box
        assert _inside(o, np.array([*match.center_xy, match.size[2] * 0.5]) + np.array([0, -0.01, 0]))
        assert not _inside(o, np.array([*match.center_xy, match.size[2] + 0.02]))
    # without the cloud the table spans the objects' footprint plus the margin
    loose = scene_obstacles(obs, T_world_camera, table_margin=0.2)[0]
    assert 2 * loose.size[0] > 0.4 + 0.3  # half extents: footprint (> 0.3 m in x) plus 0.2 m each side


def test_scene_obstacles_names_and_errors(box_scene):
    _, T_world_camera, obs, points = box_scene
    named = scene_obstacles(obs, T_world_camera, names={1: "tall_box"})
    assert [o.name for o in named] == ["table", "object_0", "tall_box"]
    with pytest.raises(InputError, match="SceneObservation"):
        scene_obstacles("nope", T_world_camera)
    with pytest.raises(InputError, match="4x4"):
        scene_obstacles(obs, np.eye(3))
    with pytest.raises(InputError, match="points the observation"):
        scene_obstacles(obs, T_world_camera, cloud=points[:10])
    # an object whose points go below the table plane: intersecting the table is refused
    import dataclasses

    sunk = dataclasses.replace(obs.objects[0], min_height=-0.05)
    bad = dataclasses.replace(obs, objects=(sunk, *obs.objects[1:]))
    with pytest.raises(InputError, match="below the table plane"):
        scene_obstacles(bad, T_world_camera)


def test_placement_round_trip(tmp_path):
    p = RobotPlacement(T_world_camera=look_at((0, -1, 1), (0, 0, 0)), robot="panda")
    q = RobotPlacement.from_json(p.to_json(tmp_path / "placement.json"))
    assert q.robot == "panda" and np.allclose(q.T_world_camera, p.T_world_camera)
    assert np.allclose(q.T_world_base, DEFAULT_T_WORLD_BASE)
    (tmp_path / "bad.json").write_text("{not json")
    with pytest.raises(DataFileError):
        RobotPlacement.from_json(tmp_path / "bad.json")
    with pytest.raises(DataFileError, match="does not exist"):
        RobotPlacement.from_json(tmp_path / "missing.json")
    with pytest.raises(InputError, match="robot"):
        RobotPlacement(robot="ur5")


def test_placement_file_entries_are_checked(tmp_path):
    good = json.loads(
        RobotPlacement(T_world_camera=syn.look_at((0, -1, 1), (0, 0, 0)))
        .to_json(tmp_path / "p.json")
        .read_text()
    )
    for data, match in [
        ([1, 2, 3], r"expected a JSON object with robot, T_world_base .*, got a list of 3"),
        ({**good, "robot": 5}, r"robot: expected 'iiwa14' or 'panda', got 5"),
        ({**good, "robot": "ur5"}, r"RobotPlacement\.robot: expected 'iiwa14' or 'panda', got 'ur5'"),
        (
            {**good, "T_world_base": [[1, 0, 0, "0.5"], *good["T_world_base"][1:]]},
            r'T_world_base\[0\]\[3\]: expected a number, got "0.5" \(a string\)',
        ),
        (
            {**good, "T_world_camera": [*good["T_world_camera"][:3], [0, 0, 0, True]]},
            r"T_world_camera\[3\]\[3\]: expected a number, got true \(a boolean\)",
        ),
        ({**good, "T_world_base": [[1, 0], [0, 1]]}, r"T_world_base: expected a finite 4x4"),
    ]:
        (tmp_path / "bad.json").write_text(json.dumps(data))
        with pytest.raises(DataFileError, match=match) as err:
            RobotPlacement.from_json(tmp_path / "bad.json")
        assert "bad.json" in str(err.value)
    with pytest.raises(InputError, match="rotation"):
        RobotPlacement(np.diag([1.0, 1.0, 2.0, 1.0]))


def test_decision_validation_and_truth(tmp_path):
    d = Decision("pour", 1, HAND, "bottle_0", np.eye(4))
    assert d.T_target_tool.flags.writeable is False
    with pytest.raises(InputError, match="task"):
        Decision("juggle", 1, HAND, "x", np.eye(4))
    with pytest.raises(InputError, match="step"):
        Decision("pour", 3, HAND, "x", np.eye(4))
    with pytest.raises(InputError, match="not the hand"):
        Decision("pour", 2, HAND, "x", np.eye(4))
    with pytest.raises(InputError, match="rotation"):
        Decision("pour", 1, HAND, "x", np.diag([1.0, 1.0, -1.0, 1.0]))
    with pytest.raises(InputError, match="different"):
        Decision("pour", 2, "x", "x", np.eye(4))
    truth = {
        "task": "pour",
        "objects": [
            {"name": n, "category": c, "params": {}, "color": [1, 2, 3], "height": 0.1}
            for n, c in (("gripper", "gripper"), ("bottle_0", "bottle"), ("cup_0", "cup"))
        ],
        "frames": [{n: np.eye(4).tolist() for n in ("gripper", "bottle_0", "cup_0")}],
        "steps": [
            {"step": 1, "tool": "gripper", "target": "bottle_0", "T_target_tool": np.eye(4).tolist()},
            {"step": 2, "tool": "bottle_0", "target": "cup_0", "T_target_tool": np.eye(4).tolist()},
        ],
    }
    path = tmp_path / "truth.json"
    path.write_text(json.dumps(truth))
    g, p = decisions_from_truth(path)
    assert (g.tool, g.target, p.tool, p.target) == (HAND, "bottle_0", "bottle_0", "cup_0")
    assert decisions_from_truth(tmp_path)[1].target == "cup_0"  # the folder holding truth.json
    with pytest.raises(DataFileError, match="two steps"):
        decisions_from_truth(SceneTruth.from_dict({**truth, "steps": []}))
    with pytest.raises(DataFileError, match="two steps"):
        decisions_from_truth(SceneTruth.from_dict({**truth, "steps": truth["steps"][::-1]}))
    with pytest.raises(DataFileError, match="does not exist"):
        decisions_from_truth(tmp_path / "none.json")
    truth["steps"][1]["T_target_tool"] = [[1, 2]]
    path.write_text(json.dumps(truth))
    with pytest.raises(DataFileError, match=r"steps\[1\]\.T_target_tool"):
        decisions_from_truth(path)
