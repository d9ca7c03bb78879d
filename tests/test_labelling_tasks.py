# SPDX-License-Identifier: BSD-3-Clause
"""Labels of noisy simulated demonstrations of every task against their truth (issue 10's thresholds on a
few demos; bench_labelling.py measures them on 80 a task), frames that never flip, the thin brush whole,
the stacked box apart from its target, and demos with user meshes."""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import numpy as np
import pytest

from catmanip.io.recording import open_recording
from catmanip.labelling import open_demo
from catmanip.labelling.labeller import label_demo
from catmanip.labelling.quality import evaluate_demo
from catmanip.perception import SceneParams, observe_scene
from catmanip.sim.demos import write_item
from catmanip.tasks import TASKS

pytestmark = pytest.mark.slow

SEED = 11
DEMOS = 3


def _angle_deg(R: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0))))


@pytest.fixture(scope="module")
def labelled(tmp_path_factory) -> dict[str, list[tuple[Path, object, dict]]]:
    """DEMOS demonstrations of every task (seed SEED), labelled and scored."""
    root = tmp_path_factory.mktemp("tasks")
    out: dict[str, list[tuple[Path, object, dict]]] = {}
    for task in TASKS:
        out[task] = []
        for i in range(DEMOS):
            folder = root / task / f"demo_{i:04d}"
            write_item(task, "train", SEED, i, folder)
            labels = label_demo(folder, task=task, keep_pixels=True)
            out[task].append((folder, labels, evaluate_demo(labels, open_demo(folder))))
    return out


@pytest.mark.parametrize("task", TASKS)
def test_pairs_and_keyposes(labelled, task):
    results = labelled[task]
    pairs = [ok for _, _, q in results for ok in q["pair_correct"]]
    assert all(pairs), [q["pair_correct"] for _, _, q in results]
    mm = [e for _, _, q in results for e in q["keypose_error_mm"]]
    deg = [e for _, _, q in results for e in q["keypose_error_deg"]]
    # the medians (1 cm, 5 degrees); its 95th percentiles are bench_labelling.py's to measure
    assert float(np.median(mm)) <= 10.0, mm
    assert float(np.median(deg)) <= 5.0, deg
    for folder, labels, _ in results:
        truth = open_recording(folder).truth()
        assert abs(labels.grasp_frame - truth.steps[0].key_frame) <= 1
        assert abs(labels.steps[1].key_frame - truth.steps[1].key_frame) <= 1


@pytest.mark.parametrize("task", TASKS)
def test_no_frame_flips_within_a_track(labelled, task):
    for _, labels, _ in labelled[task]:
        s2 = labels.steps[1]
        tool = s2.objects[s2.tool].track_id
        for t in labels.tracks:
            frames = t.T_camera_track[t.first_frame :]
            R = frames[:, :3, :3]
            assert np.allclose(np.einsum("fji,fjk->fik", R, R), np.eye(3), atol=1e-6)
            assert np.all(np.linalg.det(R) > 0.999)
            if t.is_hand or t.track_id == tool:
                # moving: from frame to frame the frame turns by the motion, never by a flip of its axes
                steps = [_angle_deg(a[:3, :3].T @ b[:3, :3]) for a, b in itertools.pairwise(frames)]
                assert max(steps) < 60.0, (t.track_id, max(steps))
            else:
                assert np.array_equal(frames, np.broadcast_to(frames[0], frames.shape))  # resting: one frame


def test_the_thin_brush_comes_out_whole(labelled):
    """A lying brush is 16-28 mm thick: perception's 1 cm min_height cuts its lower part off, the labelling's
    5 mm (on the plane fitted once) keeps it in one piece: measured, 83-95 % of its pixels against 68-89 %."""
    for folder, labels, q in labelled["paint"]:
        rec = open_recording(folder)
        truth = rec.truth()
        brush = [o.name for o in truth.objects].index(truth.steps[1].tool)
        mask = rec.mask(0).reshape(-1) == brush + 2
        track = labels.steps[1].objects[labels.steps[1].tool].track_id
        ours = np.isin(np.flatnonzero(mask), labels.track(track).pixels[0]).mean()
        default = observe_scene(rec.frame(0), params=SceneParams())
        theirs = max(mask[o.pixel_indices].sum() for o in default.objects) / mask.sum()
        assert ours > 0.8, ours
        assert ours > theirs + 0.03, (ours, theirs)
        assert q["track_objects"][track] == truth.steps[1].tool


@pytest.mark.parametrize("task", ["stack_small_on_large", "stack_large_on_small"])
def test_the_stacked_box_stays_apart_from_its_target(labelled, task):
    """After the release the box stands on its target, one segment for perception: the labelling keeps the
    two apart (the box where the carry left it, the target by its resting pixels)."""
    for folder, labels, _ in labelled[task]:
        rec = open_recording(folder)
        truth = rec.truth()
        names = [o.name for o in truth.objects]
        s2 = labels.steps[1]
        last = labels.num_frames - 1
        assert labels.release_frame is not None and labels.release_frame <= last
        mask = rec.mask(last).reshape(-1)
        tool = labels.track(s2.objects[s2.tool].track_id).pixels[last]
        assert len(tool) > 50
        assert (mask[tool] == names.index(truth.steps[1].tool) + 2).mean() > 0.9
        # a large box on a small one may hide it: what shows of the target is the target's
        target = labels.track(s2.objects[s2.target].track_id).pixels[last]
        if len(target) > 50:
            assert (mask[target] == names.index(truth.steps[1].target) + 2).mean() > 0.9
        elif task == "stack_small_on_large":
            pytest.fail("the large box under the small one should show")


def _box_obj(path: Path, size: tuple[float, float, float]) -> None:
    sx, sy, sz = size
    v = [(x * sx, y * sy, z * sz) for x in (0, 1) for y in (0, 1) for z in (0, 1)]
    faces = [(1, 3, 4, 2), (5, 6, 8, 7), (1, 2, 6, 5), (3, 7, 8, 4), (1, 5, 7, 3), (2, 4, 8, 6)]
    path.write_text(
        "".join(f"v {a} {b} {c}\n" for a, b, c in v) + "".join(f"f {' '.join(map(str, f))}\n" for f in faces)
    )


def test_demos_with_user_meshes(tmp_path):
    _box_obj(tmp_path / "big.obj", (0.13, 0.11, 0.09))
    _box_obj(tmp_path / "little.obj", (0.05, 0.045, 0.035))
    spec = tmp_path / "objects.json"
    spec.write_text(
        json.dumps([{"path": "big.obj", "category": "box"}, {"path": "little.obj", "category": "box"}])
    )
    correct = steps = 0
    for i in range(3):
        folder = tmp_path / f"demo_{i:04d}"
        write_item("stack_small_on_large", "train", 5, i, folder, objects_json=spec)
        labels = label_demo(folder, keep_pixels=True)
        q = evaluate_demo(labels, open_demo(folder))
        correct += sum(q["pair_correct"])
        steps += len(q["pair_correct"])
    assert steps == 6 and correct == 6
