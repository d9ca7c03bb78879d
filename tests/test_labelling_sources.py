# SPDX-License-Identifier: BSD-3-Clause
"""catmanip.labelling.sources: the three kinds of demonstration folder (recording, PNG pairs, organized
PCDs) give the same frames, and every bad folder or frame is a LabellingError naming the demo, the frame and
the reason."""

from __future__ import annotations

import json
import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from catmanip.exceptions import LabellingError
from catmanip.io import (
    CameraIntrinsics,
    PointCloud,
    RecordingWriter,
    RGBDFrame,
    write_camera_json,
    write_color_png,
    write_depth_png,
    write_pcd,
)
from catmanip.io.recording import depth_to_png_units
from catmanip.labelling import DemoSource, open_demo
from catmanip.labelling.sources import demo_kind
from catmanip.perception import depth_to_cloud, observe_scene
from catmanip.testing import synthetic

#: A small camera (a quarter of the default's resolution) keeps the frames quick to render and read.
CAMERA = CameraIntrinsics(width=160, height=120, fx=153.75, fy=153.75, cx=79.5, cy=59.5)
FRAMES = 3


@pytest.fixture(scope="module")
def frames() -> list[tuple[np.ndarray, np.ndarray]]:
    """Three frames of one synthetic scene, an object moving between them: (colour, depth in mm)."""
    scene = synthetic.default_scene(seed=3, num_objects=3)
    out = []
    for k in range(FRAMES):
        first = scene.objects[0]
        shifted = replace(first, center_xy=(first.center_xy[0] + 0.01 * k, first.center_xy[1]))
        moved = replace(scene, objects=(shifted, *scene.objects[1:]))
        f = synthetic.render(moved, CAMERA.width, CAMERA.height, CAMERA.fx, CAMERA.fy, CAMERA.cx, CAMERA.cy)
        out.append((f.color, depth_to_png_units(f.depth, CAMERA.depth_scale)))
    return out


def _recording(folder: Path, frames) -> Path:
    with RecordingWriter(folder, CAMERA) as w:
        for color, depth in frames:
            w.add_frame(color, depth.astype(np.float64) / CAMERA.depth_scale)
    return folder


def _pairs(folder: Path, frames, names=None) -> Path:
    folder.mkdir()
    write_camera_json(folder / "camera.json", CAMERA)
    for k, (color, depth) in enumerate(frames):
        stem = names[k] if names else f"frame-{k:06d}"
        write_color_png(folder / f"{stem}.color.png", color)
        write_depth_png(folder / f"{stem}.depth.png", depth)
    return folder


def _pcds(folder: Path, frames, names=None, fmt="binary_compressed") -> Path:
    folder.mkdir()
    for k, (color, depth) in enumerate(frames):
        name = names[k] if names else f"scan_{k:04d}.pcd"
        write_pcd(folder / name, depth_to_cloud(depth, CAMERA), color, format=fmt)
    return folder


# --------------------------------------------------------------------------------------- the three kinds


def test_three_kinds_give_the_same_frames(tmp_path, frames):
    rec = open_demo(_recording(tmp_path / "rec", frames))
    pairs = open_demo(_pairs(tmp_path / "pairs", frames))
    pcd = open_demo(_pcds(tmp_path / "pcd", frames))
    assert [s.kind for s in (rec, pairs, pcd)] == ["recording", "png_pairs", "pcd"]
    assert [s.num_frames for s in (rec, pairs, pcd)] == [FRAMES] * 3
    assert rec.image_size == pairs.image_size == pcd.image_size == (CAMERA.height, CAMERA.width)
    assert rec.intrinsics == pairs.intrinsics == CAMERA and pcd.intrinsics is None
    assert rec.recording is not None and pairs.recording is None and pcd.recording is None
    for k, (color, depth) in enumerate(frames):
        a, b, c = rec.read(k), pairs.read(k), pcd.read(k)
        assert isinstance(a, RGBDFrame) and isinstance(b, RGBDFrame) and isinstance(c, PointCloud)
        assert np.array_equal(a.depth, depth) and np.array_equal(b.depth, depth)
        assert a.color is not None and b.color is not None and c.colors is not None
        assert np.array_equal(a.color, color) and np.array_equal(b.color, color)
        assert np.array_equal(c.colors, color)
        cloud = depth_to_cloud(depth, CAMERA)
        assert np.array_equal(np.isnan(c.points), np.isnan(cloud))
        assert np.array_equal(np.nan_to_num(c.points), np.nan_to_num(cloud))
        # What observe_scene makes of them: the same objects from the depth image and from the cloud.
        from_depth, from_cloud = observe_scene(a), observe_scene(c)
        assert len(from_depth.objects) == len(from_cloud.objects) >= 2
        assert [o.num_points for o in from_depth.objects] == [o.num_points for o in from_cloud.objects]


def test_frames_are_ordered_by_name_with_numbers_compared_as_numbers(tmp_path, frames):
    names = ["take_9", "take_10", "take_100"]  # text order would put 10 and 100 first
    pairs = open_demo(_pairs(tmp_path / "pairs", frames, names=names))
    assert [f[0].name for f in pairs.frame_files] == [f"{n}.color.png" for n in names]
    assert [f[1].name for f in pairs.frame_files] == [f"{n}.depth.png" for n in names]
    pcd = open_demo(_pcds(tmp_path / "pcd", frames, names=[f"{n}.pcd" for n in names]))
    assert [f[0].name for f in pcd.frame_files] == [f"{n}.pcd" for n in names]
    for k, (_, depth) in enumerate(frames):
        b = pairs.read(k)
        assert isinstance(b, RGBDFrame) and np.array_equal(b.depth, depth)
        c = pcd.read(k)
        assert np.array_equal(np.isnan(c.points[..., 2]), depth == 0)


def test_pcd_formats_and_stray_files_are_fine(tmp_path, frames):
    folder = _pcds(tmp_path / "pcd", frames[:2], fmt="ascii")
    (folder / "README.txt").write_text("scans of the kitchen table\n")
    (folder / "poses").mkdir()
    src = open_demo(folder)
    assert src.kind == "pcd" and src.num_frames == 2
    assert src.describe_frame(1) == "frame 1 ('scan_0001.pcd')"
    cloud = src.read(1)
    assert cloud.height == CAMERA.height and cloud.width == CAMERA.width


def test_demo_kind_looks_only_at_names(tmp_path, frames):
    assert demo_kind(_recording(tmp_path / "rec", frames[:1])) == "recording"
    assert demo_kind(_pairs(tmp_path / "pairs", frames[:1])) == "png_pairs"
    assert demo_kind(_pcds(tmp_path / "pcd", frames[:1])) == "pcd"
    (tmp_path / "empty").mkdir()
    (tmp_path / "notes").mkdir()
    (tmp_path / "notes" / "a.txt").write_text("x")
    assert demo_kind(tmp_path / "empty") is None and demo_kind(tmp_path / "notes") is None
    assert demo_kind(tmp_path / "missing") is None and demo_kind(tmp_path / "notes" / "a.txt") is None


# ------------------------------------------------------------------------------------------- bad folders


def _raises(path: Path, *expected: str) -> str:
    with pytest.raises(LabellingError) as err:
        open_demo(path)
    message = str(err.value)
    for e in expected:
        assert e in message, f"{e!r} not in: {message}"
    return message


def test_a_folder_of_no_kind_says_what_is_accepted(tmp_path):
    (tmp_path / "notes").mkdir()
    (tmp_path / "notes" / "thesis.tex").write_text("x")
    accepted = ["recording folder", "NAME.color.png + NAME.depth.png", "organized .pcd"]
    _raises(tmp_path / "notes", str(tmp_path / "notes"), "not a demonstration", *accepted, "thesis.tex")
    (tmp_path / "empty").mkdir()
    _raises(tmp_path / "empty", "is empty", *accepted)
    _raises(tmp_path / "missing", "does not exist", *accepted)
    _raises(tmp_path / "notes" / "thesis.tex", "is a file, not a folder")


def test_a_folder_of_demos_is_not_a_demo_but_the_message_says_what_to_do(tmp_path, frames):
    _recording(tmp_path / "demos" / "demo_0000", frames[:1])
    _recording(tmp_path / "demos" / "demo_0001", frames[:1])
    _raises(tmp_path / "demos", "folders of demonstrations", "demo_0000, demo_0001", "label_folder")


def test_png_pairs_follow_one_naming_rule(tmp_path, frames):
    folder = _pairs(tmp_path / "misnamed", frames[:1])
    write_color_png(folder / "color_000001.png", frames[1][0])
    write_depth_png(folder / "depth_000001.png", frames[1][1])
    _raises(
        folder, "NAME.color.png and NAME.depth.png", "2 PNG files", "color_000001.png", "depth_000001.png"
    )
    folder = _pairs(tmp_path / "unpaired", frames[:2])
    (folder / "frame-000001.depth.png").unlink()
    write_depth_png(folder / "extra.depth.png", frames[0][1])
    _raises(
        folder,
        "unpaired",
        "extra.depth.png (no extra.color.png)",
        "frame-000001.color.png (no frame-000001.depth.png)",
    )
    folder = _pairs(tmp_path / "nocamera", frames[:1])
    (folder / "camera.json").unlink()
    _raises(folder, "needs its camera.json", "none found")
    folder = _pairs(tmp_path / "badcamera", frames[:1])
    (folder / "camera.json").write_text(json.dumps({"width": 160}))
    _raises(folder, str(folder / "camera.json"), "missing")
    # Only the old convention's names, with a camera.json: the rule and what was found.
    folder = tmp_path / "flat"
    folder.mkdir()
    write_camera_json(folder / "camera.json", CAMERA)
    write_depth_png(folder / "000000.png", frames[0][1])
    _raises(folder, "NAME.color.png and NAME.depth.png", "000000.png")


def test_pcd_and_pairs_in_one_folder_are_refused(tmp_path, frames):
    folder = _pcds(tmp_path / "both", frames[:1])
    write_color_png(folder / "a.color.png", frames[0][0])
    _raises(folder, "both PCD files and PNG pairs", "a.color.png")


def test_a_recording_with_a_gap_or_unfinished(tmp_path, frames):
    rec = _recording(tmp_path / "rec", frames)
    (rec / "depth" / "000001.png").unlink()
    _raises(rec, "not a readable recording", "without gaps")
    partial = tmp_path / "rec2.partial"
    shutil.copytree(_recording(tmp_path / "rec2", frames[:1]), partial)
    _raises(partial, "unfinished recording")


# -------------------------------------------------------------------------------------------- bad frames


def _read_raises(src: DemoSource, index: int, *expected: str) -> str:
    with pytest.raises(LabellingError) as err:
        src.read(index)
    message = str(err.value)
    assert message.startswith(f"demo '{src.name}'"), message
    for e in expected:
        assert e in message, f"{e!r} not in: {message}"
    return message


@pytest.mark.parametrize("kind", ["recording", "png_pairs"])
def test_missing_corrupt_and_mismatched_image_frames(tmp_path, frames, kind):
    make = _recording if kind == "recording" else _pairs
    src = open_demo(make(tmp_path / "demo", frames))
    assert src.kind == kind
    color1, depth1 = src.frame_files[1]
    depth1.unlink()
    _read_raises(src, 1, "frame 1", "missing file", depth1.name)
    data = color1.read_bytes()
    color1.write_bytes(data[: len(data) // 2])
    src = open_demo(make(tmp_path / "demo2", frames))
    color0, depth0 = src.frame_files[0]
    color0.write_bytes(data[: len(data) // 2])
    _read_raises(src, 0, "frame 0", "unreadable frame", "not a readable PNG", color0.name)
    write_depth_png(depth0, np.zeros((60, 80), np.uint16))
    write_color_png(color0, frames[0][0])
    _read_raises(src, 0, "frame 0", "80x60", "160x120", "camera.json")
    write_depth_png(depth0, frames[0][1])
    write_color_png(color0, np.zeros((60, 80, 3), np.uint8))
    _read_raises(src, 0, "frame 0", "colour image", "80x60", "expected the same size")
    color0.unlink()
    _read_raises(src, 0, "frame 0", "missing file", color0.name)
    assert isinstance(src.read(2), RGBDFrame)  # the others still read
    _read_raises(src, 3, "frame index", "0..2", "3")
    _read_raises(src, -1, "frame index", "-1")
    _read_raises(src, True, "frame index")
    _read_raises(src, "1", "frame index", "integer")


def test_missing_corrupt_and_mismatched_pcd_frames(tmp_path, frames):
    folder = _pcds(tmp_path / "pcd", frames)
    src = open_demo(folder)
    (folder / "scan_0001.pcd").unlink()
    _read_raises(src, 1, "frame 1 ('scan_0001.pcd')", "missing file")
    data = (folder / "scan_0002.pcd").read_bytes()
    (folder / "scan_0002.pcd").write_bytes(data[: len(data) // 2])
    _read_raises(src, 2, "frame 2 ('scan_0002.pcd')", "unreadable frame")
    color, depth = frames[0]
    write_pcd(
        folder / "scan_0002.pcd", depth_to_cloud(depth, CAMERA)[:60, :80].copy(), color[:60, :80].copy()
    )
    _read_raises(src, 2, "frame 2", "80x60", "frame 0 is 160x120", "same size")
    write_pcd(folder / "scan_0002.pcd", depth_to_cloud(depth, CAMERA).reshape(-1, 3), color.reshape(-1, 3))
    _read_raises(src, 2, "frame 2", "unorganized", "HEIGHT > 1")
    write_pcd(folder / "scan_0002.pcd", depth_to_cloud(depth, CAMERA))
    _read_raises(src, 2, "frame 2", "no rgb or rgba field")
    assert isinstance(src.read(0), PointCloud)
    # The first frame is read when the folder is opened: its problems are the folder's.
    (folder / "scan_0000.pcd").write_bytes(b"garbage\n")
    _raises(folder, "frame 0 ('scan_0000.pcd')", "unreadable frame")
