# SPDX-License-Identifier: BSD-3-Clause
"""catmanip.pipeline and catmanip.robot.task_plan end to end on simulated test scenes: plan from the observed
frame with the truth keyposes, check the trajectory, execute it in MuJoCo, judge the task; and the errors."""

from __future__ import annotations

import numpy as np
import pytest

from catmanip import tasks
from catmanip.decision import decisions_from_truth
from catmanip.exceptions import IKError, InputError, PlanningError
from catmanip.io.camera import write_camera_json
from catmanip.io.recording import RecordingWriter, open_recording
from catmanip.pipeline import plan_recording
from catmanip.robot import load_panda
from catmanip.robot.collision import CollisionWorld
from catmanip.robot.task_plan import RobotPlacement
from catmanip.robot.trajectory import JointTrajectory
from catmanip.sim.demos import write_item
from catmanip.sim.run_plan import execute_plan

SEGMENTS_RELEASE = ["pre-grasp", "approach", "close", "lift", "carry", "place", "open", "retreat"]
SEGMENTS_HOLD = ["pre-grasp", "approach", "close", "lift", "carry", "place", "hold"]


@pytest.fixture(scope="module")
def scenes(tmp_path_factory):
    root = tmp_path_factory.mktemp("scenes")
    out = {}
    for task in ("stack_small_on_large", "pour"):
        write_item(task, "test", 0, 0, root / task)
        out[task] = root / task
    return out


def _tcp_world(plan, robot, q):
    return plan.T_world_base @ robot.fk(q)


def _pose_error(A, B):
    dR = A[:3, :3].T @ B[:3, :3]
    return float(np.linalg.norm(A[:3, 3] - B[:3, 3])), float(
        np.arccos(np.clip((np.trace(dR) - 1) / 2, -1, 1))
    )


def _check_trajectory(traj: JointTrajectory, robot) -> None:
    assert traj.joint_names == robot.joint_names
    assert np.all(np.diff(traj.t) > 0) and np.diff(traj.t).max() <= 0.0101
    assert np.all((traj.q >= robot.q_min - 1e-9) & (traj.q <= robot.q_max + 1e-9))
    assert np.all(np.abs(traj.qd) <= robot.v_max * (1 + 1e-3))
    assert np.all(np.abs(traj.qdd) <= robot.a_max * 1.05)
    assert np.abs(np.diff(traj.q, axis=0)).max() < 0.03  # continuous: no jumps between samples


def test_stacking_plan_meets_the_keyposes_and_succeeds_in_simulation(iiwa, scenes, tmp_path):
    path = scenes["stack_small_on_large"]
    ps = plan_recording(path, iiwa, seed=0)
    plan = ps.plan
    truth = open_recording(path).truth()
    grasp, place = decisions_from_truth(truth)
    assert ps.source == "truth" and (plan.tool, plan.target) == (place.tool, place.target)
    assert plan.tool in ps.names.values() and plan.target in ps.names.values()
    assert "gripper" not in [o.name for o in ps.obstacles]  # the scene's own gripper is the robot
    assert [s.name for s in plan.segments] == SEGMENTS_RELEASE and plan.release
    traj = plan.trajectory
    _check_trajectory(traj, iiwa)
    # gripper: open until the close segment, closed while carrying, open from the open segment on
    ends = np.cumsum([len(s.trajectory.t) for s in plan.segments])
    g = [s.trajectory.gripper for s in plan.segments]
    assert all(np.all(x == 0) for x in g[:2]) and all(np.all(x == 1) for x in g[2:6])
    assert all(np.all(x == 0) for x in g[6:])
    assert set(np.unique(traj.gripper)) == {0.0, 1.0} and len(traj.t) <= ends[-1]
    # the tcp reaches the grasp keypose at the end of the approach (the truth grasp, or its half turn)
    q_grasp = plan.segments[1].trajectory.q[-1]
    T_truth_grasp = truth.poses(0)[plan.tool] @ grasp.T_target_tool
    d, a = _pose_error(_tcp_world(plan, iiwa, q_grasp), plan.keyposes["grasp"])
    assert d < 2e-3 and a < 0.01
    assert np.allclose(plan.keyposes["grasp"][:3, 3], T_truth_grasp[:3, 3], atol=1e-9)
    assert abs(abs(plan.keyposes["grasp"][:3, 0] @ T_truth_grasp[:3, 0]) - 1) < 1e-9  # same closing axis
    # at the end of the place segment the tool (carried at the measured grasp transform) is at its keypose,
    # which meets the task's criterion
    q_place = plan.segments[5].trajectory.q[-1]
    T_tool = _tcp_world(plan, iiwa, q_place) @ plan.T_tcp_tool
    d, a = _pose_error(T_tool, plan.T_world_tool_place)
    assert d < 2e-3 and a < 0.01
    tool, target = truth.object(plan.tool), truth.object(plan.target)
    T_target = truth.poses(0)[plan.target]
    ok = tasks.evaluate(
        "stack_small_on_large", dict(tool.params), dict(tool.keypoints), tool.height, T_tool,
        dict(target.params), target.height, T_target,
    )  # fmt: skip
    assert ok.success
    # dense re-check of the whole trajectory against the obstacles the tool and target are not part of
    others = [o for o in ps.obstacles if o.name not in (plan.tool, plan.target)]
    world = CollisionWorld(iiwa, others, T_world_base=plan.T_world_base)
    assert world.check_path(traj.resample(0.002).q) is None
    # written in the JSON layout, and back
    back = JointTrajectory.from_json(traj.to_json(tmp_path / "traj.json"))
    assert np.allclose(back.q, traj.q) and np.array_equal(back.gripper, traj.gripper)
    # executed in MuJoCo: the box is grasped, carried, released and stays on the large box
    ex = execute_plan(path, plan, iiwa)
    assert ex.result.grasped == plan.tool and ex.result.release_time is not None and ex.result.settled
    assert ex.result.held_at_end is None and ex.success, ex.outcome.metrics
    assert ex.outcome.metrics["distance"] < tasks.STACK_TOLERANCE / 3
    assert ex.result.touched == ()  # the arm never touched an object it was not holding


def test_pour_holds_the_bottle_tilted_above_the_cup(iiwa, scenes, tmp_path):
    path = scenes["pour"]
    ps = plan_recording(path, iiwa, seed=1)
    assert [s.name for s in ps.plan.segments] == SEGMENTS_HOLD and not ps.plan.release
    _check_trajectory(ps.plan.trajectory, iiwa)
    writer = RecordingWriter(tmp_path / "run", open_recording(path).intrinsics)
    ex = execute_plan(path, ps.plan, iiwa, writer=writer, frame_period=0.25)
    write_camera_json(writer.partial / "camera.json", writer.intrinsics, ps.T_world_camera)
    writer.close()
    assert ex.result.held_at_end == ps.plan.tool and ex.success, ex.outcome.metrics
    assert ex.outcome.metrics["axis_angle"] < tasks.POUR_AXIS_TOLERANCE
    # the execution's frames are a recording in the demo format
    rec = open_recording(tmp_path / "run")
    assert rec.num_frames == ex.result.num_frames >= ps.plan.trajectory.duration / 0.25 - 1
    assert rec.frame(0).depth.shape == (480, 640)


def test_panda_runs_the_same_keyposes(scenes):
    panda = load_panda()
    ps = plan_recording(scenes["stack_small_on_large"], panda, seed=0)
    _check_trajectory(ps.plan.trajectory, panda)
    ex = execute_plan(scenes["stack_small_on_large"], ps.plan, panda)
    assert ex.success, ex.outcome.metrics


def test_plans_are_reproducible(iiwa, scenes):
    a = plan_recording(scenes["stack_small_on_large"], iiwa, seed=3).plan.trajectory
    b = plan_recording(scenes["stack_small_on_large"], iiwa, seed=3).plan.trajectory
    assert np.array_equal(a.q, b.q) and np.array_equal(a.t, b.t)


def test_unreachable_start_in_collision_and_timeouts(iiwa, scenes):
    path = scenes["stack_small_on_large"]
    far = np.eye(4)
    far[:3, 3] = (3.0, 0.0, 0.0)
    with pytest.raises(IKError, match="out of reach"):
        plan_recording(path, iiwa, placement=RobotPlacement(far))
    q_down = np.array([0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0])  # the arm folded down into the table
    with pytest.raises(InputError, match="start configuration collides"):
        plan_recording(path, iiwa, q_start=q_down)
    with pytest.raises(InputError, match="outside the joint limits"):
        plan_recording(path, iiwa, q_start=np.full(7, 3.1))
    with pytest.raises(PlanningError, match="Timeout"):
        plan_recording(path, iiwa, timeout=1e-5)


def test_planner_options_are_input_errors_before_any_work(iiwa, scenes):
    path = scenes["stack_small_on_large"]
    for kwargs, match in [
        ({"planner": "Foo"}, r"planner: expected one of \['RRTConnect'"),
        ({"timeout": 0.0}, r"timeout: expected seconds > 0, got 0\.0"),
        ({"timeout": float("nan")}, r"timeout: expected seconds > 0, got nan"),
        ({"seed": -1}, r"seed: expected an int in \[0, 2\*\*32 - 1\), got -1"),
        ({"seed": 2**32}, r"seed: expected an int"),
    ]:
        with pytest.raises(InputError, match=match) as err:  # not a PlanningError of every candidate
            plan_recording(path, iiwa, **kwargs)
        assert "candidate" not in str(err.value)


def test_empty_scene_and_missing_camera(iiwa, tmp_path):
    import catmanip.testing.synthetic as syn
    from catmanip._geometry import look_at
    from catmanip.io.camera import DEFAULT_INTRINSICS

    T_world_camera = look_at((0.0, -0.7, 0.7), (0.0, 0.0, 0.0))
    frame = syn.render(syn.SyntheticScene(np.linalg.inv(T_world_camera), ()))
    k = DEFAULT_INTRINSICS
    for name, pose in (("empty", T_world_camera), ("nopose", None)):
        w = RecordingWriter(tmp_path / name, k)
        w.add_frame(frame.color, frame.depth)
        write_camera_json(w.partial / "camera.json", k, pose)
        w.close()
    with pytest.raises(InputError, match="no objects"):
        plan_recording(tmp_path / "empty", iiwa)
    with pytest.raises(InputError, match="no camera pose"):
        plan_recording(tmp_path / "nopose", iiwa)


def test_decisions_in_pca_frames_give_the_same_world_keyposes(iiwa, scenes):
    """Keyposes expressed in the observed objects' PCA frames (what the learned policies will output) are
    turned into the same world poses as the truth keyposes in the object-model frames."""
    from catmanip.decision import HAND, Decision

    path = scenes["stack_small_on_large"]
    ref = plan_recording(path, iiwa, seed=0)
    truth = open_recording(path).truth()
    grasp, place = ref.decisions
    by_name = {v: k for k, v in ref.names.items()}
    T_world_camera = ref.T_world_camera
    pca = {n: T_world_camera @ ref.observation.objects[i].T_camera_object for n, i in by_name.items()}
    model = {n: truth.poses(0)[n] for n in (grasp.target, place.target)}
    tool, target = place.tool, place.target
    # step 1: the grasp in the tool's PCA frame; step 2: the tool's PCA frame (carried rigidly from its
    # observed pose to the placed model pose) in the target's PCA frame
    T_world_grasp = model[tool] @ grasp.T_target_tool
    T_world_tool_place = model[target] @ place.T_target_tool
    T_world_tool_pca_place = T_world_tool_place @ np.linalg.inv(model[tool]) @ pca[tool]
    g2 = Decision(grasp.task, 1, HAND, f"object_{by_name[tool]}", np.linalg.inv(pca[tool]) @ T_world_grasp)
    p2 = Decision(
        place.task, 2, f"object_{by_name[tool]}", f"object_{by_name[target]}",
        np.linalg.inv(pca[target]) @ T_world_tool_pca_place,
    )  # fmt: skip
    out = plan_recording(
        path, iiwa, decisions=(g2, p2), seed=0, symmetry=ref_symmetry(ref, truth, pca, model)
    )
    assert out.source == "decisions"
    for name in ("grasp", "pre_grasp", "place", "pre_place"):
        d, a = _pose_error(out.plan.keyposes[name], ref.plan.keyposes[name])
        # equal up to the IK residual of the grasp, through which the grasp transform is measured
        assert d < 1e-3 and a < 1e-3, (name, d, a)
    assert (out.plan.flipped, out.plan.place_turn) == (ref.plan.flipped, ref.plan.place_turn)


def ref_symmetry(ref, truth, pca, model):
    """The truth plan's tool symmetry re-expressed in the tool's PCA frame (so both plans try the same turns)."""
    from catmanip.robot.task_plan import ToolSymmetry, task_symmetry

    tool = ref.plan.tool
    s = task_symmetry(truth.task, truth.object(tool).keypoints)
    T = np.linalg.inv(pca[tool]) @ model[tool]
    return ToolSymmetry(T[:3, :3] @ s.axis, T[:3, :3] @ s.point + T[:3, 3], s.grasp_angles, s.place_angles)


def test_scene_world_rejects_a_malformed_truth(iiwa, scenes):
    import json

    from catmanip.exceptions import DataFileError
    from catmanip.io.truth import SceneTruth
    from catmanip.sim.run_plan import scene_models, scene_world

    truth = open_recording(scenes["pour"]).truth()
    models, poses = scene_models(truth)
    assert len(models) == len(poses) == len(truth.objects) - 1
    assert all(m.category != "gripper" for m in models)
    raw = json.loads((scenes["pour"] / "truth.json").read_text())
    bad = {**raw, "camera": {"T_world_camera": raw["camera"]["T_world_camera"], "fx": 600.0}}
    with pytest.raises(DataFileError, match="camera"):
        scene_world(SceneTruth.from_dict(bad), iiwa, np.eye(4))
    with pytest.raises(DataFileError, match="frame"):
        scene_models(SceneTruth.from_dict({**raw, "frames": []}))
    with pytest.raises(InputError, match="frame"):
        scene_models(truth, frame=2)  # a test scene has two frames


def test_grasps_fitted_to_the_closing_fingers(iiwa):
    """Known answers of the fit a physical gripper needs: an object 2 cm off the fingers' middle is centred, a
    grasp whose pads reach 4 mm past its top is moved deeper to 20 mm, a box wider than the opening is not
    centred, and both moves stop at 3 cm."""
    from catmanip.robot.collision import Obstacle
    from catmanip.robot.task_plan import GRASP_DEEPEN_MAX, MIN_FINGER_OVERLAP, _fit_fingers

    tip = 0.011875  # the iiwa14 gripper's fingertips past the tcp (robots/iiwa14)
    T_grasp = np.eye(4)
    T_grasp[:3, :3] = np.diag([1.0, -1.0, -1.0])  # top-down: tcp z = world -z
    T_grasp[:3, 3] = [0.0, 0.0, 0.30]

    def box_hull(cx: float, half_x: float, top: float) -> Obstacle:
        lo, hi = np.array([cx - half_x, -0.03, 0.0]), np.array([cx + half_x, 0.03, top])
        corners = np.array(
            [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
        )
        return Obstacle.hull(corners, name="tool")

    # the top 4 mm short of the fingertips' reach, the box 2 cm to one side: centred, then 16 mm deeper
    top = 0.30 - tip + 0.004
    T = _fit_fingers(iiwa, box_hull(0.02, 0.03, top), T_grasp)
    assert T[:3, :3] == pytest.approx(T_grasp[:3, :3])
    assert T[0, 3] == pytest.approx(0.02, abs=1e-6)
    assert 0.30 - T[2, 3] == pytest.approx(MIN_FINGER_OVERLAP - 0.004, abs=1e-6)
    # deep enough and centred already: unchanged
    assert _fit_fingers(iiwa, box_hull(0.0, 0.03, 0.30 - tip + 0.03), T_grasp) is T_grasp
    # wider than the 81 mm opening: not centred (the fingers would land on it either way)
    T = _fit_fingers(iiwa, box_hull(0.01, 0.05, 0.30 - tip + 0.03), T_grasp)
    assert T[0, 3] == pytest.approx(0.0, abs=1e-9)
    # far short: deepened by the cap only
    T = _fit_fingers(iiwa, box_hull(0.0, 0.03, 0.20), T_grasp)
    assert 0.30 - T[2, 3] == pytest.approx(GRASP_DEEPEN_MAX, abs=1e-9)
    # from the side: centred along the closing axis (world z here) and fitted in depth along the approach (+x)
    side = np.eye(4)
    side[:3, :3] = np.column_stack([[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]])  # approach +x
    side[:3, 3] = [-0.1, 0.0, 0.03]
    hull = Obstacle.hull(
        np.array([[x, y, z] for x in (-0.105, -0.045) for y in (-0.03, 0.03) for z in (0.01, 0.07)]),
        name="tool",
    )  # its near side 17 mm inside the fingertips' reach, 1 cm off the fingers' middle along the closing axis
    T = _fit_fingers(iiwa, hull, side)
    assert T[2, 3] == pytest.approx(0.04, abs=1e-6)
    assert T[0, 3] == pytest.approx(-0.1 + MIN_FINGER_OVERLAP - (0.105 - 0.1 + tip), abs=1e-6)
