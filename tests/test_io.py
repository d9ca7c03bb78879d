# SPDX-License-Identifier: BSD-3-Clause
"""catmanip.io: camera.json, PNG images and PCD files, and their bad-input errors."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from catmanip import DataFileError, InputError
from catmanip.io import (
    DEFAULT_INTRINSICS,
    CameraIntrinsics,
    RGBDFrame,
    read_camera_json,
    read_color_png,
    read_depth_png,
    read_pcd,
    read_rgbd,
    write_camera_json,
    write_color_png,
    write_depth_png,
    write_pcd,
)


def test_camera_json_round_trip(tmp_path):
    K = CameraIntrinsics(width=640, height=480, fx=615.0, fy=614.0, cx=320.5, cy=239.0, depth_scale=1000)
    T = np.eye(4)
    T[:3, 3] = [0.1, 0.2, 0.3]
    write_camera_json(tmp_path / "camera.json", K, T)
    K2, T2 = read_camera_json(tmp_path / "camera.json")
    assert K2 == K
    np.testing.assert_array_equal(T2, T)
    np.testing.assert_array_equal(K.K, [[615, 0, 320.5], [0, 614, 239], [0, 0, 1]])
    data = json.loads((tmp_path / "camera.json").read_text())
    assert set(data) == {"width", "height", "fx", "fy", "cx", "cy", "depth_scale", "T_world_camera"}


def test_camera_json_errors(tmp_path):
    with pytest.raises(DataFileError, match="does not exist"):
        read_camera_json(tmp_path / "nope.json")
    (tmp_path / "bad.json").write_text("{not json")
    with pytest.raises(DataFileError, match="not readable JSON"):
        read_camera_json(tmp_path / "bad.json")
    (tmp_path / "missing.json").write_text(json.dumps({"width": 640, "height": 480, "fx": 600}))
    with pytest.raises(DataFileError, match=r"missing \['fy', 'cx', 'cy'\]"):
        read_camera_json(tmp_path / "missing.json")
    for bad in ({"width": 0}, {"fx": -1.0}, {"cx": float("nan")}, {"width": 64.5}):
        kwargs = {"width": 64, "height": 48, "fx": 60.0, "fy": 60.0, "cx": 32.0, "cy": 24.0} | bad
        with pytest.raises(InputError, match="expected"):
            CameraIntrinsics(**kwargs)


@pytest.mark.parametrize("key", ["width", "height", "fx", "fy", "cx", "cy", "depth_scale"])
@pytest.mark.parametrize(
    ("value", "got"),
    [
        (True, "true (a boolean)"),
        (False, "false (a boolean)"),
        ("615", '"615" (a string)'),
        (None, "null"),
        ([615], "a list of 1"),
    ],
    ids=["true", "false", "string", "null", "list"],
)
def test_camera_json_numbers_are_numbers(tmp_path, key, value, got):
    data = DEFAULT_INTRINSICS.to_dict() | {key: value}
    (tmp_path / "camera.json").write_text(json.dumps(data))
    with pytest.raises(
        DataFileError, match=rf'camera.json\': camera: "{key}": expected (a|an) .*, got '
    ) as err:
        read_camera_json(tmp_path / "camera.json")
    assert str(err.value).endswith(f"got {got}")
    with pytest.raises(InputError, match=rf"CameraIntrinsics\.{key}: expected"):
        CameraIntrinsics(**(DEFAULT_INTRINSICS.to_dict() | {key: value}))


def test_camera_json_pose_entries_are_numbers(tmp_path):
    for pose, match in [
        (
            [[1, 0, 0, "0.1"], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]],
            r'T_world_camera\[0\]\[3\]: expected a number, got "0.1"',
        ),
        (
            [[True, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]],
            r"T_world_camera\[0\]\[0\]: .*true \(a boolean\)",
        ),
        ([[1, 0], [0, 1, 0, 0]], r"4x4 matrix"),
    ]:
        (tmp_path / "camera.json").write_text(
            json.dumps(DEFAULT_INTRINSICS.to_dict() | {"T_world_camera": pose})
        )
        with pytest.raises(DataFileError, match=match):
            read_camera_json(tmp_path / "camera.json")


def test_png_round_trip(tmp_path):
    rng = np.random.default_rng(0)
    depth = rng.integers(0, 65535, (48, 64), dtype=np.uint16)
    color = rng.integers(0, 255, (48, 64, 3), dtype=np.uint8)
    write_depth_png(tmp_path / "d.png", depth)
    write_color_png(tmp_path / "c.png", color)
    np.testing.assert_array_equal(read_depth_png(tmp_path / "d.png"), depth)
    np.testing.assert_array_equal(read_color_png(tmp_path / "c.png"), color)
    K = CameraIntrinsics(width=64, height=48, fx=60.0, fy=60.0, cx=31.5, cy=23.5)
    write_camera_json(tmp_path / "camera.json", K)
    frame = read_rgbd(tmp_path / "d.png", tmp_path / "camera.json", tmp_path / "c.png")
    assert frame.depth.dtype == np.uint16 and frame.color.shape == (48, 64, 3)


def test_png_errors(tmp_path):
    with pytest.raises(DataFileError, match="does not exist"):
        read_depth_png(tmp_path / "none.png")
    write_color_png(tmp_path / "c.png", np.zeros((4, 4, 3), np.uint8))
    with pytest.raises(DataFileError, match="16-bit"):
        read_depth_png(tmp_path / "c.png")
    (tmp_path / "t.png").write_bytes((tmp_path / "c.png").read_bytes()[:20])
    with pytest.raises(DataFileError, match="not a readable PNG"):
        read_color_png(tmp_path / "t.png")
    with pytest.raises(InputError, match="uint16"):
        write_depth_png(tmp_path / "x.png", np.zeros((4, 4), np.float32))
    with pytest.raises(DataFileError, match="cannot write"):
        write_depth_png(tmp_path / "no" / "dir" / "x.png", np.zeros((4, 4), np.uint16))
    K = CameraIntrinsics(width=64, height=48, fx=60.0, fy=60.0, cx=31.5, cy=23.5)
    write_camera_json(tmp_path / "camera.json", K)
    write_depth_png(tmp_path / "small.png", np.zeros((10, 10), np.uint16))
    with pytest.raises(InputError, match="64x48"):
        read_rgbd(tmp_path / "small.png", tmp_path / "camera.json")
    with pytest.raises(InputError, match="uint8 array of shape"):
        RGBDFrame(depth=np.zeros((48, 64), np.uint16), intrinsics=K, color=np.zeros((48, 64, 3), np.float32))


def test_damaged_png_is_reported_once(tmp_path, capfd):
    """A PNG with a damaged chunk, a missing IHDR or incomplete image data is refused with its path before
    OpenCV reads it, so that neither libpng nor OpenCV prints its own lines on stderr."""
    rng = np.random.default_rng(1)
    depth = rng.integers(0, 65535, (48, 64), dtype=np.uint16)
    write_depth_png(tmp_path / "d.png", depth)
    valid = (tmp_path / "d.png").read_bytes()
    flipped = bytearray(valid)
    flipped[len(valid) // 2] ^= 0xFF
    idat = valid.index(b"IDAT") - 4
    damaged = {
        "signature": (valid[:8], "no IEND"),
        "flipped": (bytes(flipped), "IDAT chunk at byte 33 is damaged: its CRC does not match"),
        "truncated": (valid[: len(valid) // 2], "IDAT chunk at byte 33 is incomplete"),
        "no-ihdr": (valid[:8] + valid[idat:], "the first chunk is 'IDAT', not IHDR"),
        "no-idat": (valid[:idat] + valid[-12:], "image data (IDAT) is missing or incomplete"),
    }
    capfd.readouterr()
    for name, (data, why) in damaged.items():
        path = tmp_path / f"{name}.png"
        path.write_bytes(data)
        for read in (read_depth_png, read_color_png):
            with pytest.raises(DataFileError, match=re.escape(f"'{path}' is not a readable PNG")) as err:
                read(path)
            assert why in str(err.value)
    assert capfd.readouterr().err == ""
    np.testing.assert_array_equal(read_depth_png(tmp_path / "d.png"), depth)


@pytest.mark.parametrize("fmt", ["ascii", "binary", "binary_compressed"])
@pytest.mark.parametrize("with_color", [True, False])
def test_pcd_round_trip(tmp_path, fmt, with_color):
    rng = np.random.default_rng(1)
    pts = rng.normal(size=(12, 16, 3)).astype(np.float32)
    pts[3, 4] = np.nan
    cols = rng.integers(0, 255, (12, 16, 3), dtype=np.uint8) if with_color else None
    write_pcd(tmp_path / "c.pcd", pts, cols, format=fmt)
    cloud = read_pcd(tmp_path / "c.pcd")
    assert cloud.is_organized and (cloud.height, cloud.width) == (12, 16)
    if fmt == "ascii":
        np.testing.assert_allclose(cloud.points, pts, rtol=1e-6, equal_nan=True)
    else:
        np.testing.assert_array_equal(cloud.points, pts)
    if with_color:
        np.testing.assert_array_equal(cloud.colors, cols)
    else:
        assert cloud.colors is None
    flat = rng.normal(size=(30, 3)).astype(np.float32)
    write_pcd(tmp_path / "f.pcd", flat, format=fmt)
    back = read_pcd(tmp_path / "f.pcd")
    assert not back.is_organized and back.points.shape == (1, 30, 3)


def test_pcd_bad_files(tmp_path):
    pts = np.random.default_rng(0).normal(size=(40, 30, 3)).astype(np.float32)
    write_pcd(tmp_path / "ok.pcd", pts, np.zeros((40, 30, 3), np.uint8))
    data = (tmp_path / "ok.pcd").read_bytes()
    for cut in (len(data) - 10, len(data) // 2, 200, 30):
        (tmp_path / "cut.pcd").write_bytes(data[:cut])
        with pytest.raises(DataFileError, match="cannot read"):
            read_pcd(tmp_path / "cut.pcd")
    (tmp_path / "garbage.pcd").write_bytes(np.random.default_rng(0).bytes(5000))
    with pytest.raises(DataFileError):
        read_pcd(tmp_path / "garbage.pcd")
    (tmp_path / "nofields.pcd").write_text(
        "VERSION 0.7\nFIELDS a b\nSIZE 4 4\nTYPE F F\nCOUNT 1 1\n"
        "WIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2\n"
    )
    with pytest.raises(DataFileError, match="no x, y, z"):
        read_pcd(tmp_path / "nofields.pcd")
    with pytest.raises(DataFileError, match="does not exist"):
        read_pcd(tmp_path / "missing.pcd")
    with pytest.raises(InputError, match="format"):
        write_pcd(tmp_path / "x.pcd", pts, format="lzma")
    with pytest.raises(DataFileError, match="cannot write"):
        write_pcd(tmp_path / "no" / "x.pcd", pts)


def test_real_pcds_read(milk_pcd, mug_pcd):
    for path, finite in ((milk_pcd, 241407), (mug_pcd, 209280)):
        cloud = read_pcd(path)
        assert cloud.points.shape == (480, 640, 3) and cloud.colors.shape == (480, 640, 3)
        assert int(np.isfinite(cloud.points[..., 2]).sum()) == finite
        assert not cloud.points.flags.writeable
