# SPDX-License-Identifier: BSD-3-Clause
"""Static evaluation on test scenes, checked with an oracle that decides from truth: its decisions judge
as right with zero error, and keyposes moved by known amounts, a wrong pair, a grasp turned half a turn,
give the known answers. The same oracle carried through ``catmanip.learn.act`` plans and executes a
successful task (the frame bookkeeping of ``catmanip plan --model``)."""

from __future__ import annotations

import numpy as np
import pytest

from catmanip.decision import HAND, Decision
from catmanip.exceptions import DataFileError
from catmanip.learn.evaluate import (
    GRASP_TOLERANCE_M,
    evaluate_policy,
    format_table,
    load_test_scene,
    load_test_scenes,
    scene_dirs,
    summarize,
)
from catmanip.learn.policy import Choice
from catmanip.sim.demos import write_item


@pytest.fixture(scope="module")
def scenes(tmp_path_factory):
    root = tmp_path_factory.mktemp("eval")
    for k in range(2):
        write_item("pour", "test", 5, k, root / f"scene_{k:04d}")
    return root


def _shift(dx: float) -> np.ndarray:
    T = np.eye(4)
    T[0, 3] = dx
    return T


class Oracle:
    """Decides from truth (the masks' owners and the truth poses), then moves its keyposes by
    ``grasp_offset`` / ``place_offset`` (world frame, applied to the decided pose)."""

    method = "oracle"
    task = "pour"

    def __init__(self, scenes, *, grasp_offset=None, place_offset=None, wrong_target=False):
        self.frames = {id(f.observed): (s, f) for s in scenes for f in s.frames}
        self.grasp_offset = np.eye(4) if grasp_offset is None else grasp_offset
        self.place_offset = np.eye(4) if place_offset is None else place_offset
        self.wrong_target = wrong_target

    def choose(self, observed, step, *, tools=None):
        out = []
        for obs in observed:
            scene, tf = self.frames[id(obs)]
            truth = scene.truth
            poses = truth.poses(tf.frame)
            T_cam = [tf.T_world_camera @ np.asarray(o.T_camera_object) for o in obs.objects]
            truth_step = truth.steps[step - 1]
            target = tf.owners.index(truth_step.target)
            if self.wrong_target:
                target = next(k for k in range(len(obs.objects)) if k not in (target, obs.hand, obs.held))
            if step == 1:
                tool = obs.hand
                G = self.grasp_offset @ poses[truth_step.target] @ truth_step.T_target_tool
                K = np.linalg.inv(T_cam[target]) @ G
                d = Decision("pour", 1, HAND, f"object_{target}", K, 1.0)
            else:
                tool = tf.owners.index(truth_step.tool)
                offset = np.linalg.inv(poses[truth_step.tool]) @ T_cam[tool]  # model -> observed
                final = self.place_offset @ poses[truth_step.target] @ truth_step.T_target_tool @ offset
                K = np.linalg.inv(T_cam[target]) @ final
                d = Decision("pour", 2, f"object_{tool}", f"object_{target}", K, 1.0)
            out.append(Choice(d, tool, target, ((tool, target),), np.ones(1)))
        return out


def test_an_oracle_is_judged_right_with_no_error(scenes) -> None:
    loaded, skipped = load_test_scenes(scene_dirs(scenes))
    assert skipped == [] and len(loaded) == 2
    results = evaluate_policy(Oracle(loaded), loaded)
    for r in results:
        assert r.pair_correct == [True, True]
        assert r.error_mm[0] < 1e-6 and r.error_deg[0] < 1e-4
        assert r.error_mm[1] < 1e-6 and r.error_deg[1] < 1e-4
        assert r.keypose_correct == [True, True] and r.success
    summary = summarize(results, method="oracle", task="pour")
    assert summary["scenes"] == 2 and summary["task_success"] == 1.0
    assert summary["pair_accuracy"] == {"step1": 1.0, "step2": 1.0}
    assert summary["keypose_error_mm"]["step1"]["median"] < 1e-6
    with_, without = summary["same_category"]["with"], summary["same_category"]["without"]
    assert with_["scenes"] + without["scenes"] == 2
    assert len(summary["per_scene"]) == 2 and summary["per_scene"][0]["step2"]["pair_correct"]
    lines = format_table(summary)
    assert "100.0%" in lines[2] and len(lines) == 5


def test_known_errors_and_wrong_pairs(scenes) -> None:
    loaded, _ = load_test_scenes(scene_dirs(scenes))
    # 3 cm off in x: 30 mm, the grasp outside its 2 cm tolerance, the bottle no longer over the cup's rim
    off = evaluate_policy(Oracle(loaded, grasp_offset=_shift(0.03), place_offset=_shift(0.08)), loaded)
    for r in off:
        assert r.pair_correct == [True, True]
        assert r.error_mm[0] == pytest.approx(30.0, abs=1e-3) and r.error_deg[0] < 1e-4
        assert r.error_mm[1] == pytest.approx(80.0, abs=1e-3)
        assert r.keypose_correct == [False, False] and not r.success
    near = evaluate_policy(Oracle(loaded, grasp_offset=_shift(0.5 * GRASP_TOLERANCE_M)), loaded)
    assert all(r.keypose_correct[0] and r.success for r in near)
    # half a turn about the grasp's approach axis is the same parallel-jaw grasp
    for s in loaded:
        step = s.truth.steps[0]
        G = s.truth.poses(0)[step.target] @ step.T_target_tool
        turn = G @ np.diag([-1.0, -1.0, 1.0, 1.0]) @ np.linalg.inv(G)
        r = evaluate_policy(Oracle([s], grasp_offset=turn), [s])[0]
        assert r.error_deg[0] < 1e-4 and r.error_mm[0] < 1e-6 and r.keypose_correct[0]
    # a bottle is held the same way from any side: the ideal grasp turned a quarter about its axis
    for s in loaded:
        bottle = s.truth.object(s.truth.steps[0].target)
        T = s.truth.poses(0)[bottle.name]
        base = T[:3, :3] @ bottle.keypoints["bottom_center"] + T[:3, 3]
        c, si = 0.0, 1.0  # 90 degrees about the (upright) axis
        quarter = np.eye(4)
        quarter[:3, :3] = [[c, -si, 0.0], [si, c, 0.0], [0.0, 0.0, 1.0]]
        quarter[:3, 3] = base - quarter[:3, :3] @ base
        r = evaluate_policy(Oracle([s], grasp_offset=quarter), [s])[0]
        assert r.error_mm[0] < 1.0 and r.error_deg[0] < 1.0 and r.keypose_correct[0]
    wrong = evaluate_policy(Oracle(loaded, wrong_target=True), loaded)
    for r in wrong:
        assert r.pair_correct == [False, False] and r.error_mm == [None, None] and not r.success
    summary = summarize(wrong, method="oracle", task="pour")
    assert summary["pair_accuracy"]["step1"] == 0.0 and summary["keypose_error_mm"]["step1"]["n"] == 0


def test_the_held_tool_and_bad_scenes(scenes, tmp_path) -> None:
    s = load_test_scene(scenes / "scene_0000")
    after = s.frames[1]
    assert after.observed.held is not None and after.owners[after.observed.held] == s.truth.steps[1].tool
    assert s.frames[0].owners[s.frames[0].observed.hand] == s.truth.agent
    with pytest.raises(DataFileError, match="no test scene"):
        scene_dirs(tmp_path)
    demo = tmp_path / "demo"
    write_item("pour", "train", 5, 0, demo)
    with pytest.raises(DataFileError, match="not a test scene"):
        load_test_scene(demo)
    loaded, skipped = load_test_scenes([demo, scenes / "scene_0001"])
    assert len(loaded) == 1 and skipped[0][0] == "demo" and "not a test scene" in skipped[0][1]


@pytest.mark.slow  # plans and executes a whole task (about 20 s)
def test_oracle_decisions_plan_and_execute(scenes, iiwa) -> None:
    from catmanip.learn import act
    from catmanip.pipeline import plan_recording
    from catmanip.sim.run_plan import execute_plan

    folder = scenes / "scene_0000"
    s = load_test_scene(folder)

    class _Policy(Oracle):
        labelling_params = None

        def __init__(self):
            super().__init__([s])

        def choose(self, observed, step, *, tools=None):
            # act observes the frames again: map them to the evaluated frames by their pixel sets
            mapped = []
            for obs in observed:
                tf = next(
                    f
                    for f in s.frames
                    if len(f.observed.objects) == len(obs.objects)
                    and all(np.array_equal(a, b) for a, b in zip(f.observed.pixels, obs.pixels, strict=True))
                )
                mapped.append(tf.observed)
            return super().choose(mapped, step, tools=tools)

    sd = act.decide_scene(_Policy(), folder)
    planned = plan_recording(
        folder, iiwa, decisions=(sd.grasp, sd.place), frames=sd.frames, object_pixels=sd.pixels,
        exclude_pixels=sd.gripper_pixels, symmetry=sd.symmetry, seed=0,
    )  # fmt: skip
    names = {v for v in planned.names.values()}
    assert {act.TOOL, act.TARGET} <= names
    assert all(o.name != s.truth.agent for o in planned.obstacles)
    from dataclasses import replace

    plan = replace(planned.plan, tool=s.truth.steps[1].tool, target=s.truth.steps[1].target)
    ex = execute_plan(folder, plan, iiwa)
    assert ex.grasped_tool and ex.outcome.success, ex.outcome.metrics


def test_acceptable_roles_follow_the_task_rule(tmp_path) -> None:
    from catmanip.io.truth import read_truth
    from catmanip.learn.evaluate import acceptable_roles

    write_item("pour", "test", 11, 0, tmp_path / "pour", same_category=2)
    write_item("stack_small_on_large", "test", 11, 0, tmp_path / "stack", same_category=2)
    pour = read_truth(tmp_path / "pour")
    tools, targets = acceptable_roles(pour)
    bottles = {o.name for o in pour.objects if o.category == "bottle"}
    cups = {o.name for o in pour.objects if o.category == "cup"}
    assert tools == bottles and targets == cups and len(bottles) + len(cups) == 4
    stack = read_truth(tmp_path / "stack")
    assert sum(o.category == "box" for o in stack.objects) == 4
    assert acceptable_roles(stack) == ({stack.steps[1].tool}, {stack.steps[1].target})
