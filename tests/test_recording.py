# SPDX-License-Identifier: BSD-3-Clause
"""catmanip.io.recording: the on-disk layout of demonstrations and test scenes."""

from __future__ import annotations

import json

import numpy as np
import pytest

from catmanip import DataFileError, InputError
from catmanip.io import CameraIntrinsics, RecordingWriter, open_recording
from catmanip.perception import observe_scene

K = CameraIntrinsics(width=64, height=48, fx=60.0, fy=60.0, cx=31.5, cy=23.5)


def frames(n):
    rng = np.random.default_rng(0)
    for i in range(n):
        yield rng.integers(0, 255, (48, 64, 3), dtype=np.uint8), np.full((48, 64), 0.5 + 0.01 * i, np.float32)


def test_write_then_read(tmp_path):
    T = np.eye(4)
    T[2, 3] = 1.0
    with RecordingWriter(tmp_path / "demo_0000", K, T) as w:
        for color, depth in frames(3):
            w.add_frame(color, depth)
        pose = np.eye(4)
        pose[:3, 3] = (0.1, 0.2, 0.3)
        w.write_truth(
            {
                "task": "pour",
                "objects": [
                    {"name": "cup", "category": "cup", "params": {}, "color": [1, 2, 3], "height": 0.1}
                ],
                "frames": [{"cup": pose}],  # arrays become lists
                "steps": [],
            }
        )
        assert (tmp_path / "demo_0000.partial").is_dir() and not (tmp_path / "demo_0000").exists()
    rec = open_recording(tmp_path / "demo_0000")
    assert rec.num_frames == 3 and rec.intrinsics == K and rec.has_truth
    np.testing.assert_array_equal(rec.T_world_camera, T)
    f = rec.frame(2)
    assert f.depth.dtype == np.uint16 and int(f.depth[0, 0]) == 520  # 0.52 m in millimetres
    first_color = next(frames(1))[0]
    np.testing.assert_array_equal(rec.frame(0).color, first_color)
    np.testing.assert_array_equal(rec.truth().poses(0)["cup"], pose)
    assert len(list(rec.frames())) == 3
    assert not (tmp_path / "demo_0000.partial").exists()


def test_refuses_existing_folder_and_overwrites_on_request(tmp_path):
    (tmp_path / "d").mkdir()
    with pytest.raises(InputError, match="already exists"):
        RecordingWriter(tmp_path / "d", K)
    with RecordingWriter(tmp_path / "d", K, overwrite=True) as w:
        for color, depth in frames(1):
            w.add_frame(color, depth)
    assert open_recording(tmp_path / "d").num_frames == 1


def test_failed_writer_leaves_a_marked_partial_folder(tmp_path):
    with pytest.raises(RuntimeError), RecordingWriter(tmp_path / "x", K) as w:
        for color, depth in frames(2):
            w.add_frame(color, depth)
        raise RuntimeError("renderer died")
    assert not (tmp_path / "x").exists() and (tmp_path / "x.partial" / "depth" / "000001.png").is_file()
    with pytest.raises(DataFileError, match="unfinished"):
        open_recording(tmp_path / "x.partial")


def test_bad_recordings(tmp_path):
    with pytest.raises(DataFileError, match="does not exist"):
        open_recording(tmp_path / "none")
    with RecordingWriter(tmp_path / "r", K) as w:
        for color, depth in frames(3):
            w.add_frame(color, depth)
    (tmp_path / "r" / "depth" / "000001.png").unlink()
    with pytest.raises(DataFileError, match="without gaps"):
        open_recording(tmp_path / "r")
    (tmp_path / "r" / "camera.json").write_text(json.dumps({"width": 64}))
    with pytest.raises(DataFileError, match="missing"):
        open_recording(tmp_path / "r")
    with RecordingWriter(tmp_path / "s", K) as w:
        for color, depth in frames(1):
            w.add_frame(color, depth)
    rec = open_recording(tmp_path / "s")
    with pytest.raises(InputError, match="frame index"):
        rec.frame(1)
    with pytest.raises(DataFileError, match=r"no truth\.json"):
        rec.truth()
    with pytest.raises(InputError, match="needs at least one frame"):
        RecordingWriter(tmp_path / "empty", K).close()


def test_real_layout_without_truth_feeds_perception(tmp_path):
    from catmanip.io import DEFAULT_INTRINSICS
    from catmanip.testing import synthetic

    scene = synthetic.default_scene(seed=1, num_objects=3)
    frame = synthetic.render(scene, noise_std=0.002, seed=1)
    with RecordingWriter(tmp_path / "real", DEFAULT_INTRINSICS) as w:
        w.add_frame(frame.color, frame.depth)
    rec = open_recording(tmp_path / "real")
    assert not rec.has_truth
    assert len(observe_scene(rec.frame(0)).objects) == 3


def test_a_second_writer_of_the_same_recording_is_refused(tmp_path):
    from catmanip.exceptions import OutputError

    first = RecordingWriter(tmp_path / "run", K)
    for color, depth in frames(2):
        first.add_frame(color, depth)
    with pytest.raises(OutputError, match=r"run\.partial' is being written by another catmanip run"):
        RecordingWriter(tmp_path / "run", K)
    assert (tmp_path / "run.partial" / "depth" / "000001.png").is_file()  # the first one's frames stay
    first.close()
    assert open_recording(tmp_path / "run").num_frames == 2
    assert sorted(p.name for p in (tmp_path / "run").iterdir()) == ["camera.json", "color", "depth"]


def test_leftovers_of_a_writer_that_stopped_are_cleared(tmp_path):
    (tmp_path / "run.partial" / "depth").mkdir(parents=True)
    (tmp_path / "run.partial" / "depth" / "000007.png").write_bytes(b"old")
    with RecordingWriter(tmp_path / "run", K) as w:
        for color, depth in frames(1):
            w.add_frame(color, depth)
    assert open_recording(tmp_path / "run").num_frames == 1


def test_discard_marker_and_what_overwrite_replaces(tmp_path):
    from catmanip.exceptions import OutputError
    from catmanip.io.outputs import read_marker

    w = RecordingWriter(tmp_path / "gone", K)
    w.discard()
    assert list(tmp_path.iterdir()) == []
    with RecordingWriter(tmp_path / "m", K, marker={"kind": "recording", "command": "catmanip plan"}) as w:
        for color, depth in frames(1):
            w.add_frame(color, depth)
    assert read_marker(tmp_path / "m") == {
        "written_by": "catmanip",
        "kind": "recording",
        "command": "catmanip plan",
        "arguments": {},
    }
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("precious")
    with pytest.raises(OutputError, match="not a recording"):
        RecordingWriter(tmp_path / "mine", K, overwrite=True)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m", "mine"]
    with RecordingWriter(tmp_path / "m", K, overwrite=True) as w:  # a recording is replaced
        for color, depth in frames(2):
            w.add_frame(color, depth)
    assert open_recording(tmp_path / "m").num_frames == 2 and read_marker(tmp_path / "m") is None
