# SPDX-License-Identifier: BSD-3-Clause
"""The closed loop: the self-filter, the two planning stages, trials with the truth policy (the mechanics,
known answers) and their failures, and the preview a person looks at."""

from __future__ import annotations

import math

import numpy as np
import pytest

from catmanip.exceptions import DataFileError, InputError

TASKS = ("stack_small_on_large", "stack_large_on_small", "pour", "paint")


@pytest.fixture(scope="module")
def robot():
    from catmanip.robot import load_iiwa14

    return load_iiwa14()


@pytest.fixture(scope="module")
def scenes(tmp_path_factory):
    """One test scene per task (with depth noise, as catmanip generate --split test writes them)."""
    from catmanip.sim.generate import generate_dataset

    root = tmp_path_factory.mktemp("scenes")
    out = {}
    for k, task in enumerate(TASKS):
        results = generate_dataset(task, "test", 1, 50 + k, root / task)
        assert [r.ok for r in results] == [True]
        out[task] = root / task / results[0].name
    return out


def _truth_loop(scene, robot, **kw):
    from catmanip.closed_loop import ClosedLoop
    from catmanip.io.recording import open_recording
    from catmanip.testing.oracle import TruthPolicy

    truth = open_recording(scene).truth()
    return ClosedLoop(TruthPolicy(truth, truth.T_world_camera), robot, **kw)


# ----------------------------------------------------------------------------------------- self-filter


def test_self_filter_known_points(robot):
    from catmanip.learn.evaluate import gripper_boxes
    from catmanip.robot.self_filter import SelfFilter
    from catmanip.robot.task_plan import DEFAULT_T_WORLD_BASE
    from catmanip.sim.families import DEFAULT_GRIPPER_PARAMS

    f = SelfFilter(robot, DEFAULT_T_WORLD_BASE, margin=0.015)
    # the gripper's boxes in the tcp frame are the demonstrations' gripper's (robots/iiwa14 shares them)
    got = sorted((tuple(np.round(lo, 6)), tuple(np.round(hi, 6))) for lo, hi in f.gripper_boxes())
    want = sorted(
        (tuple(np.round(lo, 6)), tuple(np.round(hi, 6))) for lo, hi in gripper_boxes(DEFAULT_GRIPPER_PARAMS)
    )
    assert got == want
    q = robot.q_home
    G, tcp = f.placements(q)
    arm = [p for p in f.parts if not p.gripper]
    centres = np.array([G[p.index][:3, 3] for p in arm])
    mask = f.arm_mask(q, centres)
    assert mask.all()  # every link's own origin lies in its geometry
    # 10 cm above the tcp is the flange / link 7; 30 cm beside the base column is free space
    far = DEFAULT_T_WORLD_BASE[:3, 3] + np.array([[0.4, 0.0, 0.05], [0.0, -0.4, 0.05], [-0.4, 0.0, 0.05]])
    assert not f.arm_mask(q, far).any()
    # a point inside the +x finger is the gripper's, not the arm's; the tcp between the open pads and NaN
    # points are nobody's
    p = DEFAULT_GRIPPER_PARAMS
    finger = tcp[:3, :3] @ np.array([p["opening"] / 2 + p["finger_thickness"] / 2, 0.0, 0.0]) + tcp[:3, 3]
    pts = np.array([finger, tcp[:3, 3], [np.nan, 0.0, 0.0]])
    assert f.gripper_mask(q, pts).tolist() == [True, False, False]
    assert f.arm_mask(q, pts).tolist() == [False, False, False]
    # a cylinder link: a point outside its side by less than the margin is the arm's, beyond it is not
    cyl = next(p for p in arm if p.kind == "cylinder")
    M = G[cyl.index]
    r = cyl.size[0]
    inside_margin = M[:3, :3] @ np.array([r + 0.01, 0.0, 0.0]) + M[:3, 3]
    beyond = M[:3, :3] @ np.array([r + 0.2, 0.0, 0.0]) + M[:3, 3]
    assert f._mask(q, inside_margin[None], False, 0.015)[0]
    assert not f._mask(q, beyond[None], False, 0.015)[0]
    with pytest.raises(InputError, match="margin"):
        SelfFilter(robot, DEFAULT_T_WORLD_BASE, margin=-0.01)
    with pytest.raises(InputError, match=r"\(N, 3\)"):
        f.arm_mask(q, np.zeros((4, 2)))


@pytest.mark.slow
def test_self_filter_leaves_no_arm_point_in_the_objects(robot, scenes):
    """The arm in 20 poses over the table: no pixel of the arm (the robot's rendered pixels outside the
    gripper's boxes) in any record of the observed scene, and the hand always found."""
    from catmanip.closed_loop import scene_objects
    from catmanip.io.recording import open_recording
    from catmanip.learn.observe import GRIPPER_MARGIN, _inside_boxes
    from catmanip.perception import depth_to_cloud
    from catmanip.robot.ik import solve_ik
    from catmanip.sim.execute import build_world, set_robot_pose
    from catmanip.sim.gl import import_mujoco

    scene = scenes["pour"]
    loop = _truth_loop(scene, robot)
    truth = open_recording(scene).truth()
    Tc = truth.T_world_camera
    models, poses = scene_objects(truth)
    world = build_world(
        models, poses, robot, loop.T_world_base, T_world_camera=Tc, intrinsics=truth.intrinsics
    )
    robot_value = world.kinematic_instance_id + 1
    rng = np.random.default_rng(3)
    poses_done, arm_in_records, dropped = 0, 0, []
    try:
        while poses_done < 20:
            T = np.eye(4)
            T[:3, :3] = np.diag([1.0, -1.0, -1.0])
            T[:3, 3] = [rng.uniform(-0.3, 0.3), rng.uniform(-0.25, 0.25), rng.uniform(0.12, 0.35)]
            try:
                q = solve_ik(
                    robot, np.linalg.inv(loop.T_world_base) @ T, robot.q_home, restarts=4, seed=poses_done
                ).q
            except Exception:
                continue
            set_robot_pose(world, robot, loop.T_world_base, q)
            import_mujoco().mj_forward(world.model, world.data)
            frame, instance = loop.render(world, rng)
            seen, shown, arm = loop.observe(frame, q, Tc)
            # what the records were made from: the arm's pixels dropped, the gripper drawn in behind them
            cloud = depth_to_cloud(shown.depth, shown.intrinsics).reshape(-1, 3).astype(np.float64)
            raw = depth_to_cloud(frame.depth, frame.intrinsics).reshape(-1, 3)
            Tt = np.linalg.inv(Tc) @ loop.filter.T_world_tcp(q)
            local = np.nan_to_num((cloud - Tt[:3, 3]) @ Tt[:3, :3], nan=1e9)
            robot_pix = (instance.reshape(-1) == robot_value) & np.all(np.isfinite(raw), axis=1)
            arm_pix = robot_pix & ~_inside_boxes(local, loop.boxes, GRIPPER_MARGIN)
            arm_in_records += sum(int(arm_pix[p].sum()) for p in seen.pixels)
            assert seen.hand == 0 and len(seen.pixels[0]) > 50
            raw_local = np.nan_to_num((raw.astype(np.float64) - Tt[:3, 3]) @ Tt[:3, :3], nan=1e9)
            raw_arm = robot_pix & ~_inside_boxes(raw_local, loop.boxes, GRIPPER_MARGIN)
            dropped.append(arm.reshape(-1)[raw_arm].mean())
            poses_done += 1
    finally:
        world.close()
    assert arm_in_records == 0
    assert min(dropped) > 0.99  # the arm's own points with depth are (nearly) all dropped


# ------------------------------------------------------------------------------------------ the trials


@pytest.mark.slow
def test_truth_policy_succeeds_closed_loop_on_every_task(robot, scenes):
    from catmanip.closed_loop import STAGES

    for task in TASKS:
        trial = _truth_loop(scenes[task], robot).run(scenes[task])
        assert trial.success, (task, trial.failure, trial.message)
        assert trial.failure is None and trial.task == task
        assert set(trial.timings_s) == set(STAGES)
        assert trial.plan is not None and [s.name for s in trial.plan.segments][:4] == [
            "pre-grasp", "approach", "close", "lift",
        ]  # fmt: skip
        assert trial.grasped == trial.decided["grasp"]
        assert all(0.0 <= s <= 1.0 for s in trial.scores)
        d = trial.to_dict()
        assert d["success"] is True and d["metrics"] == {k: float(v) for k, v in trial.metrics.items()}


@pytest.mark.slow
def test_trials_are_deterministic(robot, scenes):
    a = _truth_loop(scenes["stack_small_on_large"], robot).run(scenes["stack_small_on_large"])
    b = _truth_loop(scenes["stack_small_on_large"], robot).run(scenes["stack_small_on_large"])
    assert a.success == b.success and a.metrics == b.metrics
    np.testing.assert_array_equal(a.plan.trajectory.q, b.plan.trajectory.q)


class _NoPair:
    task = "pour"
    method = "none"

    def __init__(self):
        from catmanip.labelling.types import LabellingParams

        self.labelling_params = LabellingParams()

    def choose(self, scenes, step, tools=None):
        raise InputError("scene 0: no candidate pair for step 1 (objects: 1)")


@pytest.mark.slow
def test_failures_end_the_trial_not_the_batch(robot, scenes, tmp_path):
    from catmanip.closed_loop import FAILURES, ClosedLoop, failure_counts, run_trials

    pour = scenes["pour"]
    t = ClosedLoop(_NoPair(), robot).run(pour)
    assert (t.success, t.failure) == (False, "no pair") and "no candidate pair" in t.message
    # a grasp keypose 2 m under the table is out of reach: the trial says so
    loop = _truth_loop(pour, robot)
    far = loop.policy.grasp.T_target_tool.copy()
    far[:3, 3] += [0.0, 0.0, -2.0]
    from dataclasses import replace

    loop.policy.grasp = replace(loop.policy.grasp, T_target_tool=far)
    t = loop.run(pour)
    assert t.failure == "grasp out of reach" and "out of reach" in t.message
    assert t.timings_s["plan_1"] > 0 and "execute_1" not in t.timings_s
    # a folder that is no scene is reported in the batch and the next scene still runs
    empty = tmp_path / "not_a_scene"
    empty.mkdir()
    with pytest.raises(DataFileError):
        ClosedLoop(_NoPair(), robot).run(empty)
    trials = run_trials(ClosedLoop(_NoPair(), robot), [empty, pour])
    assert [x.failure for x in trials] == ["error", "no pair"]
    assert failure_counts(trials) == {"no pair": 1, "error": 1}
    assert all(x.failure in FAILURES for x in trials)
    with pytest.raises(InputError, match="policy is for"):
        ClosedLoop(_NoPair(), robot).run(scenes["paint"])


@pytest.mark.slow
def test_two_stages_join_into_the_whole_plan(robot, scenes):
    trial = _truth_loop(scenes["paint"], robot).run(scenes["paint"])
    g, p = trial.stages
    assert [s.name for s in g.segments] == ["pre-grasp", "approach", "close", "lift"]
    assert [s.name for s in p.segments] == ["carry", "place", "hold"]
    np.testing.assert_allclose(g.q_end, p.trajectory.q[0], atol=1e-9)  # the place starts where the lift ended
    lift = g.keyposes["lift"][:3, 3] - g.keyposes["grasp"][:3, 3]
    np.testing.assert_allclose(lift, [0.0, 0.0, 0.10], atol=1e-9)
    whole = trial.plan
    assert math.isclose(
        whole.trajectory.duration, g.trajectory.duration + p.trajectory.duration, abs_tol=1e-6
    )
    np.testing.assert_allclose(whole.T_tcp_tool, g.T_tcp_tool)
    assert whole.release is False and whole.tool == "tool" and whole.target == "target"


# --------------------------------------------------------------------------------------------- preview


@pytest.mark.slow
def test_preview_opens_on_the_table_from_above(robot, scenes, tmp_path):
    """A headless-Chromium screenshot of the run's preview: the table fills the middle of the picture and
    every observed object is drawn large enough to tell apart, inside the middle."""
    import shutil

    if shutil.which("chromium") is None:
        pytest.skip("chromium is not installed (apt-get install chromium)")
    from catmanip.io.images import read_color_png
    from catmanip.viz import PALETTE, screenshot
    from catmanip.viz.plan_preview import show_plan

    trial = _truth_loop(scenes["stack_small_on_large"], robot).run(scenes["stack_small_on_large"])
    with show_plan(trial.plan, trial.observation, trial.T_world_camera, robot) as pv:
        pv.save_html(tmp_path / "run.html")
    img = read_color_png(
        screenshot(tmp_path / "run.html", tmp_path / "run.png", width=800, height=600)
    ).astype(int)
    h, w = img.shape[:2]
    mid = img[h // 5 : 4 * h // 5, w // 5 : 4 * w // 5]
    table = np.all(np.abs(mid - np.array([196, 164, 120])) < 45, axis=-1)
    assert table.mean() > 0.25, f"the table covers {table.mean():.2f} of the middle"
    covered = 0
    for o in trial.observation.objects:  # the animated arm may hide a part of one
        c = PALETTE[o.id % len(PALETTE)].astype(int)
        hit = np.all(np.abs(img - c) < 40, axis=-1)
        ys, xs = np.nonzero(hit)
        assert len(xs) > 40, f"object {o.id} covers {len(xs)} pixels"
        assert w * 0.15 < np.median(xs) < w * 0.85 and h * 0.15 < np.median(ys) < h * 0.85
        covered += len(xs)
    assert covered > 0.01 * h * w  # together the objects are more than a few pixels wide


def test_organized_masks_equal_the_masks_of_every_point(robot):
    """The culled per-pixel test (each geometry's projected bounding sphere) finds exactly the points the
    test of every point finds, on a cloud sampled around the arm."""
    from catmanip.io.camera import CameraIntrinsics
    from catmanip.robot.self_filter import SelfFilter
    from catmanip.robot.task_plan import DEFAULT_T_WORLD_BASE
    from catmanip.sim.layout import look_at

    f = SelfFilter(robot, DEFAULT_T_WORLD_BASE)
    q = np.array([0.3, 0.6, 0.0, -1.2, 0.0, 1.0, 0.0])
    _, tcp = f.placements(q)
    intr = CameraIntrinsics(width=160, height=120, fx=120.0, fy=120.0, cx=80.0, cy=60.0)
    Tc = look_at((0.9, -0.9, 1.1), tuple(tcp[:3, 3] + [0.0, 0.3, 0.2]))
    # rays through every pixel, at depths spread through the arm's region, some pixels without depth
    rng = np.random.default_rng(0)
    u, v = np.meshgrid(np.arange(160), np.arange(120))
    z = rng.uniform(0.6, 2.2, size=(120, 160))
    cloud = np.stack([(u - 80.0) / 120.0 * z, (v - 60.0) / 120.0 * z, z], axis=-1).astype(np.float32)
    cloud[rng.random((120, 160)) < 0.05] = np.nan
    arm, grip = f.organized_masks(cloud, q, Tc, intr)
    world = cloud.reshape(-1, 3).astype(np.float64) @ Tc[:3, :3].T + Tc[:3, 3]
    np.testing.assert_array_equal(arm.reshape(-1), f.arm_mask(q, world))
    np.testing.assert_array_equal(grip.reshape(-1), f.gripper_mask(q, world))
    assert arm.sum() > 100  # the sample does reach the arm


@pytest.mark.slow
def test_the_robot_sees_its_hand_as_the_static_scene_shows_the_gripper(robot, scenes):
    """With the base placed so that the gripper starts exactly where the test scene's gripper is, the hand the
    closed loop observes (the arm filtered out, the gripper completed where the arm hides it) has the points
    and extents of the scene's own gripper seen without an arm, within noise."""
    from catmanip.closed_loop import ClosedLoop, scene_objects
    from catmanip.io.recording import open_recording
    from catmanip.learn.evaluate import observe_frame
    from catmanip.robot.task_plan import DEFAULT_T_WORLD_BASE
    from catmanip.sim.execute import build_world
    from catmanip.testing.oracle import TruthPolicy

    scene = scenes["stack_large_on_small"]
    rec = open_recording(scene)
    truth = rec.truth()
    static, Tc = observe_frame(rec, truth, 0)
    base = DEFAULT_T_WORLD_BASE.copy()
    base[1, 3] = 0.50
    loop = ClosedLoop(TruthPolicy(truth, Tc), robot, T_world_base=base)
    q0, shift = loop.start_configuration(truth.poses(0)[truth.agent])
    assert shift == 0.0
    models, poses = scene_objects(truth)
    world = build_world(models, poses, robot, base, q0, T_world_camera=Tc, intrinsics=truth.intrinsics)
    try:
        frame, _ = loop.render(world, np.random.default_rng(0))
    finally:
        world.close()
    seen, _, _ = loop.observe(frame, q0, Tc)
    a, b = static.objects[static.hand], seen.objects[seen.hand]
    np.testing.assert_allclose(b.extents, a.extents, atol=0.005)
    assert abs(b.num_points - a.num_points) < 0.05 * a.num_points
    ca = np.asarray(a.points, float).mean(axis=0)
    cb = np.asarray(b.points, float).mean(axis=0)
    assert np.linalg.norm(ca - cb) < 0.005
    # without the completion the arm hides a large part of the palm
    loop.complete_gripper = False
    bare, _, _ = loop.observe(frame, q0, Tc)
    assert bare.objects[bare.hand].num_points < 0.7 * a.num_points


@pytest.mark.slow
def test_scenes_of_user_meshes_execute(robot, tmp_path):
    """A stacking scene whose small box is a user's OBJ mesh runs closed loop, and catmanip plan --execute
    executes it and writes its preview."""
    import json

    from catmanip.cli import main
    from catmanip.io.recording import open_recording
    from catmanip.sim.generate import generate_dataset

    s = 0.03
    corners = [(x, y, z) for x in (-s, s) for y in (-s, s) for z in (0.0, 2 * s)]
    quads = [(1, 2, 4, 3), (5, 7, 8, 6), (1, 5, 6, 2), (3, 4, 8, 7), (1, 3, 7, 5), (2, 6, 8, 4)]
    obj = "".join(f"v {x} {y} {z}\n" for x, y, z in corners)
    obj += "".join(f"f {a} {b} {c}\nf {a} {c} {d}\n" for a, b, c, d in quads)
    (tmp_path / "cube.obj").write_text(obj)
    (tmp_path / "objects.json").write_text(
        json.dumps([{"path": "cube.obj", "category": "box", "scale": 1.0}])
    )
    results = generate_dataset(
        "stack_small_on_large", "test", 1, 2, tmp_path / "scenes", objects_json=tmp_path / "objects.json"
    )
    scene = tmp_path / "scenes" / results[0].name
    truth = open_recording(scene).truth()
    assert truth.object("box_small").source.endswith("cube.obj")
    trial = _truth_loop(scene, robot).run(scene)
    assert trial.success, (trial.failure, trial.message)
    assert (
        main(["plan", "--scene", str(scene), "--truth", "--execute", "--html", str(tmp_path / "p.html")]) == 0
    )
    assert (tmp_path / "p.html").stat().st_size > 10_000


@pytest.mark.slow
def test_a_grasp_a_few_millimetres_into_the_table_is_taken_higher(robot, scenes):
    """A brush grasp decided 8 mm lower than the ideal one puts the fingertips into the table: plan_grasp moves
    it back along the approach until the hand is clear, and the task still succeeds."""
    from dataclasses import replace

    scene = scenes["paint"]
    loop = _truth_loop(scene, robot)
    low = loop.policy.grasp.T_target_tool.copy()
    low[:3, 3] += 0.008 * low[:3, 2]  # further along the approach: down, toward the table
    loop.policy.grasp = replace(loop.policy.grasp, T_target_tool=low)
    trial = loop.run(scene)
    assert trial.success, (trial.failure, trial.message)
    g = trial.stages[0]
    decided = loop.policy.poses[loop.policy.grasp.target] @ low  # the lowered grasp, world frame
    assert decided[2, 2] < -0.9  # approaching from above
    assert g.keyposes["grasp"][2, 3] >= decided[2, 3] + 0.003


@pytest.mark.slow
def test_held_only_observation_keeps_the_hand_and_the_held_object(scenes):
    """After a grasp the robot remembers the rest of the scene: the records of the hand and of the held
    object alone are those of the whole observation, bit for bit."""
    from catmanip.io.recording import open_recording
    from catmanip.learn.evaluate import gripper_state
    from catmanip.learn.observe import observe_scene_records

    for task in ("pour", "stack_large_on_small"):
        rec = open_recording(scenes[task])
        truth = rec.truth()
        k = truth.grasped_frame
        T_world_gripper, boxes = gripper_state(truth, k)
        T = np.linalg.inv(truth.T_world_camera) @ T_world_gripper
        full = observe_scene_records(rec.frame(k), T, boxes)
        light = observe_scene_records(rec.frame(k), T, boxes, held_only=True)
        assert full.held is not None and light.held == 1 and len(light.objects) == 2
        for a, b in (
            (full.objects[full.hand], light.objects[0]),
            (full.objects[full.held], light.objects[1]),
        ):
            np.testing.assert_array_equal(np.asarray(a.points), np.asarray(b.points))
            np.testing.assert_array_equal(np.asarray(a.T_camera_object), np.asarray(b.T_camera_object))
        np.testing.assert_array_equal(full.pixels[full.held], light.pixels[1])
