# SPDX-License-Identifier: BSD-3-Clause
"""The physical gripper (friction grasps): its stated settings in the model, truth grasps that hold over a lift
and a carry, off-keypose grasps that fail where the weld would pass, a released stack, determinism, the finger
opening as the robot's reading, and the closed loop's retry."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from catmanip.exceptions import InputError
from catmanip.sim import gripper as G
from catmanip.sim.execute import Execution, build_world, execute_trajectory
from catmanip.sim.families import make_bottle, make_box
from catmanip.testing import planar_pose
from catmanip.testing.arm import base_pose as _base
from catmanip.testing.arm import top_down as _top_down
from catmanip.testing.arm import waypoint_trajectory as _trajectory

#: tcp height of the top-down box grasps: 1.5 cm below the top of a 6 cm box.
GRASP_Z = 0.045
TASK_OF = {"box": "stack_small_on_large", "bottle": "pour", "brush": "paint"}


@pytest.fixture(scope="module")
def scenes(tmp_path_factory):
    """One test scene per task of the three tools (with depth noise, as catmanip generate writes them)."""
    from catmanip.sim.generate import generate_dataset

    root = tmp_path_factory.mktemp("gripper_scenes")
    out = {}
    for k, task in enumerate(TASK_OF.values()):
        results = generate_dataset(task, "test", 1, 70 + k, root / task)
        assert [r.ok for r in results] == [True]
        out[task] = root / task / results[0].name
    return out


def _truth_plan(scene, robot, **kw):
    from catmanip.pipeline import plan_recording

    return plan_recording(scene, robot, seed=0, **kw).plan


def _world_of(scene, robot, plan, grasp="friction"):
    from catmanip.sim.run_plan import scene_world

    return scene_world(scene, robot, plan.T_world_base, plan.trajectory.q[0], grasp=grasp)


# ----------------------------------------------------------------------------------------- the model


def test_the_stated_settings_are_the_model_s(iiwa):
    from catmanip.sim.gl import import_mujoco

    mj = import_mujoco()
    with build_world([make_box("box", {"sx": 0.05, "sy": 0.07, "sz": 0.06}, (200, 40, 40))],
                     [planar_pose(0.0, 0.1)], iiwa, _base()) as world:  # fmt: skip
        m = world.model
        assert world.gripper is not None and world.gripper.opening == pytest.approx(0.081)
        acts = [mj.mj_id2name(m, mj.mjtObj.mjOBJ_ACTUATOR, i) for i in range(m.nu)]
        assert acts == ["robot/hand/finger_pos", "robot/hand/finger_neg"]
        assert np.allclose(m.actuator_forcerange, [[-G.FINGER_FORCE, G.FINGER_FORCE]] * 2)
        assert np.allclose(m.actuator_gainprm[:, 0], G.FINGER_KP)
        for side in ("finger_pos", "finger_neg"):
            j = mj.mj_name2id(m, mj.mjtObj.mjOBJ_JOINT, f"robot/hand/{side}")
            assert m.jnt_type[j] == mj.mjtJoint.mjJNT_SLIDE
            assert np.allclose(m.jnt_range[j], [0.0, 0.0405])
            assert m.dof_damping[m.jnt_dofadr[j]] == pytest.approx(G.FINGER_DAMPING)
            g = mj.mj_name2id(m, mj.mjtObj.mjOBJ_GEOM, f"robot/hand/{side}/geom_0")
            assert m.geom_condim[g] == G.PAD_CONDIM and m.geom_priority[g] == 1
            assert np.allclose(m.geom_friction[g], G.PAD_FRICTION)
            assert np.allclose(m.geom_solref[g], G.PAD_SOLREF)
            assert np.allclose(m.geom_solimp[g][:3], G.PAD_SOLIMP)
        hand = mj.mj_name2id(m, mj.mjtObj.mjOBJ_BODY, "robot/hand")
        assert m.body_mass[hand] == pytest.approx(G.HAND_MASS)
        assert m.body_gravcomp[hand] == 1.0
        # the arm's links stay kinematic; the gripper's geometries are the hand's, not mocap bodies
        assert not any("gripper" in n for n in world.kinematic_names)
        assert world.gripper_opening() == pytest.approx(0.081)
    with pytest.raises(InputError, match="grasp: expected one of"):
        build_world([], [], iiwa, _base(), grasp="glue")


def test_object_masses_are_volume_times_density():
    from catmanip.sim.families import DENSITIES
    from catmanip.sim.meshio import signed_volume

    box = make_box("box", {"sx": 0.05, "sy": 0.07, "sz": 0.06}, (200, 40, 40))
    assert box.mass == pytest.approx(DENSITIES["box"] * 0.05 * 0.07 * 0.06)
    p = {"body_radius": 0.03, "body_height": 0.12, "shoulder_height": 0.03, "neck_radius": 0.012,
         "neck_height": 0.03}  # fmt: skip
    bottle = make_bottle("bottle", p, (40, 160, 40))
    assert bottle.mass == pytest.approx(DENSITIES["bottle"] * signed_volume(bottle.visual), rel=1e-9)
    assert 0.1 < bottle.mass < 0.3


# ----------------------------------------------------------------------------------------- truth grasps


def _carry(robot, q_lift: np.ndarray, seconds: float = 2.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A 2 s swing of the base joint out by 0.25 rad and back (smooth), the gripper closed."""
    t = np.arange(0.0, seconds + 1e-9, 0.01)
    q = np.repeat(q_lift[None], len(t), axis=0)
    q[:, 0] += 0.25 * np.sin(np.pi * t / seconds) ** 2
    return t, q, np.ones(len(t))


@pytest.mark.parametrize("tool", ["box", "bottle", "brush"])
def test_truth_grasp_holds_over_a_20_cm_lift_and_a_2_s_carry(iiwa, scenes, tool):
    from catmanip.robot.trajectory import JointTrajectory

    plan = _truth_plan(scenes[TASK_OF[tool]], iiwa, lift=0.20)
    names = [s.name for s in plan.segments]
    grasp = JointTrajectory.concatenate([s.trajectory for s in plan.segments[: names.index("lift") + 1]])
    t, q, g = _carry(iiwa, grasp.q[-1])
    with _world_of(scenes[TASK_OF[tool]], iiwa, plan) as world:
        ex = Execution(world, iiwa, plan.T_world_base)
        ex.run(grasp)
        z_lifted = world.object_pose(plan.tool)[2, 3]
        ex.run(JointTrajectory(t, q, np.zeros_like(q), np.zeros_like(q), gripper=g))
        res = ex.result()
        assert ex.gripper_holds and G.CLOSED_OPENING < world.gripper_opening() < world.gripper.opening
    e = res.events[0]
    assert (e.obj, e.outcome) == (plan.tool, "held")
    assert e.slip_m < G.HOLD_TOLERANCE_M and e.slip_deg < G.HOLD_TOLERANCE_DEG
    assert res.held_at_end == plan.tool
    z0 = res.trace_positions[plan.tool][0, 2]
    assert z_lifted - z0 > 0.19  # it left the table with the tcp's 20 cm
    swing = res.trace_positions[plan.tool][-25:]  # it went round with the arm and came back
    assert np.ptp(np.asarray(res.trace_positions[plan.tool])[:, :2], axis=0).max() > 0.1
    assert len(swing) > 0


def test_pour_tilt_holds_the_bottle(iiwa, scenes):
    from catmanip.sim.run_plan import execute_plan

    plan = _truth_plan(scenes["pour"], iiwa)
    done = execute_plan(scenes["pour"], plan, iiwa)
    e = done.result.events[0]
    assert done.success, done.outcome.metrics
    assert done.result.held_at_end == "bottle" and e.outcome == "held"
    assert e.slip_m < G.HOLD_TOLERANCE_M and e.slip_deg < G.HOLD_TOLERANCE_DEG


def test_released_stack_lies_on_its_target(iiwa, scenes):
    from catmanip import tasks
    from catmanip.sim.run_plan import execute_plan

    plan = _truth_plan(scenes["stack_small_on_large"], iiwa)
    done = execute_plan(scenes["stack_small_on_large"], plan, iiwa)
    assert done.success, done.outcome.metrics
    assert done.result.events[0].outcome in ("held", "slipped") and done.result.held_at_end is None
    assert done.result.settled
    assert done.outcome.metrics["distance"] < tasks.STACK_TOLERANCE
    T_tool = done.result.final_poses[plan.tool]
    assert T_tool[2, 2] > math.cos(math.radians(5.0))  # upright on it


def test_same_scene_and_plan_same_outcome(iiwa, scenes):
    from catmanip.sim.run_plan import execute_plan

    plan = _truth_plan(scenes["paint"], iiwa)
    a, b = (execute_plan(scenes["paint"], plan, iiwa) for _ in range(2))
    assert a.result.events == b.result.events
    for name, T in a.result.final_poses.items():
        assert np.array_equal(T, b.result.final_poses[name]), name
    assert a.outcome.metrics == b.outcome.metrics


# ----------------------------------------------------------------------------------------- bad grasps


def _both(robot, models, poses, waypoints, durations, grips):
    t, q, g = _trajectory(robot, waypoints, durations, grips)
    out = {}
    for mode in ("weld", "friction"):
        with build_world(models, poses, robot, _base(), q[0], grasp=mode) as world:
            out[mode] = execute_trajectory(world, robot, _base(), t, q, g, settle_time=0.2)
    return out


def test_grasp_3_cm_off_along_the_approach_fails_physically_where_the_weld_passes(iiwa):
    """A side grasp of a bottle 3 cm short of its axis: the fingertips squeeze the near side and push it out."""
    p = {"body_radius": 0.03, "body_height": 0.12, "shoulder_height": 0.03, "neck_radius": 0.012,
         "neck_height": 0.03}  # fmt: skip
    bottle = make_bottle("bottle", p, (40, 160, 40))
    T_bottle = planar_pose(-0.12, -0.1)
    grasp = np.eye(4)
    grasp[:3, :3] = np.column_stack([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])  # approach -y
    grasp[:3, 3] = T_bottle[:3, 3] + [0.0, 0.03, 0.06]  # 3 cm back along the approach
    pre, lift = grasp.copy(), grasp.copy()
    pre[1, 3] += 0.10
    lift[2, 3] += 0.15
    res = _both(iiwa, [bottle], [T_bottle], [pre, grasp, grasp, lift], [1.0, 0.6, 1.0], [0, 0, 1, 1])
    assert res["weld"].grasped == "bottle"
    f = res["friction"]
    assert f.grasped is None and f.events[0].outcome in ("missed", "slipped")
    assert f.final_poses["bottle"][2, 3] < 0.03  # not lifted with the tcp's 15 cm


def test_grasp_turned_90_deg_across_a_box_wider_than_the_opening_fails_physically(iiwa):
    """The 9.5 cm side of the box between fingers 8.1 cm apart: the fingers come down on its top (their tips
    2 mm in, as far as the arm goes), pressed there they cannot close, and nothing is lifted. (Driven the truth
    grasp's 2.7 cm deeper, the infinitely stiff arm would press the box into the table until the contacts
    give: no real arm does.)"""
    box = make_box("box", {"sx": 0.095, "sy": 0.05, "sz": 0.06}, (200, 40, 40))
    xy = np.array([0.0, 0.1])
    z = 0.06 + 0.010  # the tcp 1 cm above the top: the fingertips (1.19 cm past the tcp) 2 mm into it
    up = z + 0.1
    waypoints = [_top_down(xy, up), _top_down(xy, z), _top_down(xy, z), _top_down(xy, up)]
    res = _both(iiwa, [box], [planar_pose(*xy)], waypoints, [1.0, 0.6, 1.0], [0, 0, 1, 1])
    assert res["weld"].grasped == "box"
    f = res["friction"]
    assert f.grasped is None and f.events[0].outcome in ("missed", "slipped")
    assert f.events[0].opening is not None and f.events[0].opening > 0.081 - G.CLOSED_OPENING  # stalled open
    assert f.final_poses["box"][2, 3] < 0.03


def test_closing_on_nothing_reads_closed(iiwa):
    box = make_box("box", {"sx": 0.05, "sy": 0.07, "sz": 0.06}, (200, 40, 40))
    here, there = np.array([-0.2, 0.1]), np.array([0.0, 0.1])
    up = GRASP_Z + 0.1
    t, q, g = _trajectory(
        iiwa, [_top_down(there, up), _top_down(there, GRASP_Z), _top_down(there, GRASP_Z), _top_down(there, up)],
        [1.0, 0.6, 1.0], [0, 0, 1, 1],
    )  # fmt: skip
    with build_world([box], [planar_pose(*here)], iiwa, _base(), q[0]) as world:
        ex = Execution(world, iiwa, _base())
        ex.run(type("T", (), {"t": t, "q": q, "gripper": g})())
        assert not ex.gripper_holds and ex.gripper_opening is not None
        assert ex.gripper_opening < G.CLOSED_OPENING
        last = ex.last_grasp
        assert last is not None and last.outcome == "missed" and last.obj is None
        assert np.linalg.norm(world.object_pose("box")[:2, 3] - here) < 2e-3


def test_the_fingers_press_with_the_stated_force(iiwa):
    box = make_box("box", {"sx": 0.05, "sy": 0.07, "sz": 0.06}, (200, 40, 40))
    xy = np.array([0.0, 0.1])
    t, q, g = _trajectory(
        iiwa, [_top_down(xy, GRASP_Z + 0.05), _top_down(xy, GRASP_Z), _top_down(xy, GRASP_Z)], [0.5, 0.8],
        [0, 0, 1],
    )  # fmt: skip
    with build_world([box], [planar_pose(*xy)], iiwa, _base(), q[0]) as world:
        execute_trajectory(world, iiwa, _base(), t, q, g, settle_time=0.0)
        assert np.allclose(world.data.actuator_force, G.FINGER_FORCE)  # force balance at the limit
        assert world.finger_speed() < 2e-3
        assert world.gripper_opening() == pytest.approx(0.05, abs=2e-3)
        assert world.pinched() == ["box"]


# ----------------------------------------------------------------------------------------- closed loop


class _ShortFirst:
    """The truth policy, with its first grasp 8 cm short along the approach (the fingers close above the box,
    out of the reach of the planner's deepening)."""

    def __init__(self, policy):
        self.policy = policy
        self.task, self.labelling_params = policy.task, policy.labelling_params
        self.first = True

    def choose(self, scenes, step, tools=None):
        out = self.policy.choose(scenes, step, tools)
        if step == 1 and self.first:
            self.first = False
            c = out[0]
            back = np.eye(4)
            back[2, 3] = -0.08
            d = dataclasses.replace(c.decision, T_target_tool=np.asarray(c.decision.T_target_tool) @ back)
            out[0] = dataclasses.replace(c, decision=d)
        return out


@pytest.mark.parametrize("retry", [True, False])
def test_closed_loop_retries_a_missed_grasp_once(iiwa, scenes, retry):
    from catmanip.closed_loop import ClosedLoop
    from catmanip.io.recording import open_recording
    from catmanip.testing.oracle import TruthPolicy

    truth = open_recording(scenes["stack_small_on_large"]).truth()
    policy = _ShortFirst(TruthPolicy(truth, truth.T_world_camera))
    trial = ClosedLoop(policy, iiwa, retry=retry).run(scenes["stack_small_on_large"])
    assert trial.retried is retry
    if retry:
        assert "closed on nothing" in trial.retry_reason
        assert trial.success, (trial.failure, trial.message)
        assert trial.to_dict()["retried"] is True
    else:
        assert (trial.success, trial.failure) == (False, "missed grasp")


def test_gripper_entry_points_refuse_bad_input(iiwa):
    from catmanip.sim.execute import robot_gripper, set_robot_pose
    from catmanip.sim.world import World

    box = make_box("box", {"sx": 0.05, "sy": 0.07, "sz": 0.06}, (200, 40, 40))
    with pytest.raises(InputError, match=r"gripper: expected a catmanip\.sim\.types\.ActuatedGripper"):
        World([box], [planar_pose()], gripper="hand")  # type: ignore[arg-type]
    g = robot_gripper(iiwa, _base())
    with pytest.raises(InputError, match=r"gripper\.force: expected newtons"):
        World([box], [planar_pose()], gripper=dataclasses.replace(g, force=float("nan")))
    with pytest.raises(InputError, match="expected a non-empty name unique"):
        World([box], [planar_pose()], gripper=dataclasses.replace(g, name="box"))
    with pytest.raises(InputError, match="T_world_base"):
        robot_gripper(iiwa, np.eye(3))
    with build_world([box], [planar_pose(0.0, 0.1)], iiwa, _base(), grasp="weld") as world:
        with pytest.raises(InputError, match="no physical gripper"):
            world.gripper_opening()
    with build_world([box], [planar_pose(0.0, 0.1)], iiwa, _base()) as world:
        with pytest.raises(InputError):
            set_robot_pose(world, iiwa, _base(), np.zeros(6))
        with pytest.raises(InputError):
            set_robot_pose(world, iiwa, _base(), np.full(7, np.nan))
        set_robot_pose(world, iiwa, _base(), iiwa.q_home)
        assert np.allclose(world.gripper_pose(), _base() @ iiwa.fk(iiwa.q_home), atol=1e-9)
