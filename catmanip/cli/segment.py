# SPDX-License-Identifier: BSD-3-Clause
"""``catmanip segment``: an organized PCD or a 16-bit depth PNG into the support plane and its objects."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from catmanip.cli.common import (
    add_segmentation_options,
    object_table,
    scene_params,
    write_json,
    write_overlay,
)
from catmanip.exceptions import DataFileError, InputError

if TYPE_CHECKING:
    from catmanip.io import PointCloud, RGBDFrame


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Registers the subcommand and its options."""
    p = sub.add_parser("segment", help="segment a PCD or depth PNG into the support plane and objects")
    p.add_argument("input", metavar="INPUT", help="organized .pcd, or 16-bit depth .png in millimetres")
    p.add_argument("--color", help="colour PNG matching a depth PNG")
    p.add_argument("--camera", help="camera.json of a depth PNG (default: beside it)")
    p.add_argument("--json", help="write the objects as JSON here")
    p.add_argument("--overlay", help="write a PNG of the objects drawn over the image here")
    add_segmentation_options(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Segments the input, prints the object table, writes the overlay and JSON asked for; returns 0.

    The outputs are checked before the input is read and appear together once the segmentation succeeded,
    or neither does (see :mod:`catmanip.io.outputs`).
    """
    import cv2

    from catmanip.io import PointCloud
    from catmanip.io.outputs import OutputSet
    from catmanip.perception import observe_scene

    params = scene_params(args)
    if args.overlay and not cv2.haveImageWriter(str(args.overlay)):
        raise InputError(f"--overlay: expected the name of a PNG file (.png), got '{args.overlay}'")
    source_path = Path(args.input)
    suffix = source_path.suffix.lower()
    with OutputSet() as outputs:
        json_tmp = outputs.file(args.json, "--json", make_folders=True) if args.json else None
        overlay_tmp = outputs.file(args.overlay, "--overlay") if args.overlay else None
        source = _read_source(args, source_path, suffix)
        if args.overlay and isinstance(source, PointCloud) and not source.is_organized:
            raise InputError(
                f"--overlay: '{source_path}' is an unorganized PCD (no image to draw on); drop --overlay or "
                "segment an organized PCD or a depth image"
            )
        observation = observe_scene(source, params=params)
        print(object_table(observation))
        report: list[str] = []  # printed once the files are written
        if overlay_tmp is not None:
            write_overlay(
                overlay_tmp,
                observation,
                getattr(source, "color", None) if suffix == ".png" else getattr(source, "colors", None),
            )
            report.append(f"wrote {Path(args.overlay)}")
        if json_tmp is not None:
            data = observation.to_json_dict()
            data["input"] = str(source_path)
            write_json(json_tmp, data)
            report.append(f"wrote {args.json}")
        outputs.commit()
    for line in report:
        print(line)
    return 0


def _read_source(args: argparse.Namespace, source_path: Path, suffix: str) -> PointCloud | RGBDFrame:
    """The organized PCD or the depth PNG (with its camera.json and optional colour) named by INPUT."""
    from catmanip.io import read_camera_json, read_pcd, read_rgbd

    if suffix == ".pcd":
        if args.color or args.camera:
            raise InputError(
                "--color/--camera apply to depth PNG input; a PCD carries its own points and colours"
            )
        return read_pcd(source_path)
    if suffix != ".png":
        raise InputError(f"INPUT: expected an organized .pcd or a 16-bit depth .png, got '{source_path}'")
    if not source_path.is_file():
        raise DataFileError(f"INPUT: depth image '{source_path}' does not exist")
    if args.camera:  # the file named is the one used, or none
        camera = Path(args.camera)
        if not camera.is_file():
            raise DataFileError(
                f"--camera: '{camera}' {'is a folder' if camera.is_dir() else 'does not exist'}; "
                "expected the camera.json recorded with the depth image"
            )
    else:
        camera = source_path.parent / "camera.json"
        if not camera.is_file() and source_path.parent.name == "depth":
            camera = source_path.parent.parent / "camera.json"
        if not camera.is_file():
            raise InputError(
                f"a depth PNG needs its intrinsics: pass --camera camera.json (looked for '{camera}')"
            )
    read_camera_json(camera)  # validates the file before the images are read
    return read_rgbd(source_path, camera, args.color)
