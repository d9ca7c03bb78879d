# SPDX-License-Identifier: BSD-3-Clause
"""``catmanip frame-demo``: render a synthetic table-top frame, write it in the on-disk format, segment it back and
check the objects against the rendered truth.

The frame comes from the analytic ray-caster of the test helpers (:mod:`catmanip.testing.synthetic`); the
command line is glue and may use them.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from catmanip.cli.common import (
    add_segmentation_options,
    object_table,
    scene_params,
    write_json,
    write_overlay,
)
from catmanip.exceptions import InputError

#: The files a demo folder holds (an older version wrote them without the marker).
DEMO_FILES = ("camera.json", "color/000000.png", "depth/000000.png", "objects.json", "objects.png")


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Registers the subcommand and its options."""
    p = sub.add_parser("frame-demo", help="render a synthetic frame, segment it and check the objects")
    p.add_argument("--out", default="catmanip-demo", help="folder for the frame and objects.json")
    p.add_argument("--objects", type=int, default=5, help="objects on the table (5)")
    p.add_argument("--no-noise", action="store_true", help="render exact depth")
    p.add_argument(
        "--overwrite", action="store_true", help="replace the files of a demo folder catmanip wrote"
    )
    add_segmentation_options(p)
    p.set_defaults(func=run)


def _older_demo(folder: Path) -> bool:
    """A folder that holds the demo's files and nothing else (written before demo folders were marked)."""
    from catmanip.io.outputs import LOCK_NAME

    found = {p.relative_to(folder).as_posix() for p in folder.rglob("*") if not p.is_dir()} - {LOCK_NAME}
    return "camera.json" in found and found <= set(DEMO_FILES)


def run(args: argparse.Namespace) -> int:
    """Renders a synthetic frame, writes it in the on-disk format, segments it back and compares.

    ``--out`` must be new or empty, or, with ``--overwrite``, a demo folder catmanip wrote (its ``.catmanip``
    marker): a folder of other files is never written into. The files are staged and appear together once
    the frame was segmented and compared (see :mod:`catmanip.io.outputs`).

    Returns:
        0 if every object was found (centroid within 5 cm) and nothing else, else 1.
    """
    from catmanip.io import DEFAULT_INTRINSICS, read_rgbd, write_camera_json, write_color_png, write_depth_png
    from catmanip.io.outputs import OutputFolder
    from catmanip.perception import depth_to_cloud, observe_scene
    from catmanip.testing import synthetic

    params = scene_params(args)
    if args.objects < 0:
        raise InputError(f"--objects: expected a number of objects >= 0, got {args.objects}")
    out = Path(args.out)
    arguments = {k: v for k, v in vars(args).items() if k != "func"}
    lines: list[str] = []  # printed once the files are written
    try:
        scene = synthetic.default_scene(seed=args.seed, num_objects=args.objects)
    except InputError as err:
        raise InputError(f"--objects {args.objects}: {err}; ask for fewer") from None
    with OutputFolder(
        out, "--out", kind="demo", arguments=arguments, command="catmanip frame-demo", recognise=_older_demo
    ) as folder:
        folder.check_writable(args.overwrite)
        staged = {name: folder.file(name) for name in DEMO_FILES}
        frame = synthetic.render(scene, noise_std=0.0 if args.no_noise else 0.002, seed=args.seed)
        intrinsics = DEFAULT_INTRINSICS
        depth_mm = np.clip(np.round(frame.depth * 1000.0), 0, 65535).astype(np.uint16)
        write_depth_png(staged["depth/000000.png"], depth_mm)
        write_color_png(staged["color/000000.png"], frame.color)
        write_camera_json(staged["camera.json"], intrinsics, np.linalg.inv(scene.T_camera_table))
        rgbd = read_rgbd(staged["depth/000000.png"], staged["camera.json"], staged["color/000000.png"])
        observation = observe_scene(rgbd, params=params)
        lines.append(f"synthetic frame (seed {args.seed}, {len(scene.objects)} objects) written to {out}/")
        lines.append(object_table(observation))
        # Compare with the known objects: the centroid of each object's rendered surface above min_height
        # (what counts as the object), from the exact render.
        exact = synthetic.render(scene) if not args.no_noise else frame
        cloud = depth_to_cloud(exact.depth, intrinsics).astype(np.float64)
        height = cloud @ scene.plane()[:3] + scene.plane()[3]
        truth = [
            cloud[(exact.labels == i + 1) & (height > params.min_height)].mean(axis=0)
            for i in range(len(scene.objects))
        ]
        matched = 0
        for i, t in enumerate(truth):
            d = [float(np.linalg.norm(o.centroid - t)) for o in observation.objects]
            j = int(np.argmin(d)) if d else -1
            ok = j >= 0 and d[j] < 0.05
            matched += ok
            lines.append(
                f"true object {i} ({type(scene.objects[i]).__name__.lower()}): "
                + (f"segmented object {j}, centroid offset {1000 * d[j]:.1f} mm" if ok else "not found")
            )
        data = observation.to_json_dict()
        data["input"] = str(out / "depth" / "000000.png")
        write_json(staged["objects.json"], data)
        write_overlay(staged["objects.png"], observation, rgbd.color)
        lines.append(f"wrote {out / 'objects.png'}")
        lines.append(f"wrote {out / 'objects.json'}; {matched}/{len(truth)} objects found")
        folder.commit()
    print("\n".join(lines))
    return 0 if matched == len(truth) and len(observation.objects) == len(truth) else 1
