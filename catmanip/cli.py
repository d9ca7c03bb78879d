# SPDX-License-Identifier: BSD-3-Clause
"""The ``catmanip`` command line (also ``python -m catmanip``).

Subcommands:
    demo      render a synthetic table-top frame, segment it, print and check the objects
    generate  demonstrations (train) or test scenes (test) of a task in the simulated MuJoCo world
    plan      plan a scene's task with the robot (keyposes from truth), write the trajectory and a preview
    segment   segment an organized PCD or a 16-bit depth PNG into the support plane and its objects

The command is glue: ``demo`` renders its frame with the analytic ray-caster of the test helpers
(:mod:`catmanip.testing.synthetic`), the other subcommands use only the library.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from catmanip.exceptions import CatmanipError, InputError


def _object_table(observation) -> str:
    lines = [f"{'id':>3} {'points':>7} {'centroid x':>11} {'y':>8} {'z':>8}   {'extents [m]':>23}"]
    for o in observation.objects:
        c, e = o.centroid, o.extents
        lines.append(
            f"{o.id:>3} {o.num_points:>7} {c[0]:>11.4f} {c[1]:>8.4f} {c[2]:>8.4f}   {e[0]:>7.3f} {e[1]:>7.3f} {e[2]:>7.3f}"
        )
    a, b, c, d = observation.plane.coefficients
    lines.append(
        f"plane {a:+.4f} {b:+.4f} {c:+.4f} {d:+.4f} ({observation.plane.num_inliers} inliers); "
        f"{len(observation.objects)} objects in {observation.timings_ms.get('total', math.nan):.2f} ms"
    )
    return "\n".join(lines)


def _scene_params(args: argparse.Namespace):
    from catmanip.perception import SceneParams

    return SceneParams(
        distance_threshold=args.threshold,
        cluster_tolerance=args.tolerance,
        min_points=args.min_points,
        max_depth=args.max_depth if args.max_depth is not None else math.inf,
        seed=args.seed,
    )


def _add_segmentation_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--threshold", type=float, default=0.01, help="plane inlier distance, metres (0.01)")
    p.add_argument(
        "--tolerance", type=float, default=0.025, help="object clustering distance, metres (0.025)"
    )
    p.add_argument("--min-points", type=int, default=200, help="smallest object, points (200)")
    p.add_argument("--max-depth", type=float, default=None, help="ignore points farther than this, metres")
    p.add_argument("--seed", type=int, default=0, help="RANSAC seed (0)")


def _write_json(path: Path, data: dict) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + ".part")
        tmp.write_text(json.dumps(data, indent=2) + "\n")
        tmp.replace(path)
    except OSError as err:
        raise InputError(f"cannot write '{path}': {err.strerror}") from None


def _write_overlay(path: Path, observation, image) -> None:
    from catmanip.io import write_color_png
    from catmanip.viz import segmentation_overlay

    if observation.image_size is None:
        raise InputError("--overlay needs an organized frame (a depth image or an organized PCD)")
    if image is not None and image.ndim == 3 and image.shape[2] == 3:
        image = np.ascontiguousarray(image)
    write_color_png(path, segmentation_overlay(observation, image))
    print(f"wrote {path}")


def cmd_segment(args: argparse.Namespace) -> int:
    from catmanip.io import read_camera_json, read_pcd, read_rgbd
    from catmanip.perception import observe_scene

    source_path = Path(args.input)
    suffix = source_path.suffix.lower()
    if suffix == ".pcd":
        if args.color or args.camera:
            raise InputError(
                "--color/--camera apply to depth PNG input; a PCD carries its own points and colours"
            )
        source = read_pcd(source_path)
    elif suffix == ".png":
        camera = Path(args.camera) if args.camera else source_path.parent / "camera.json"
        if not camera.is_file() and source_path.parent.name == "depth":
            camera = source_path.parent.parent / "camera.json"
        if not camera.is_file():
            raise InputError(
                f"a depth PNG needs its intrinsics: pass --camera camera.json (looked for '{camera}')"
            )
        read_camera_json(camera)  # validates the file before the images are read
        source = read_rgbd(source_path, camera, args.color)
    else:
        raise InputError(f"INPUT: expected an organized .pcd or a 16-bit depth .png, got '{source_path}'")
    observation = observe_scene(source, params=_scene_params(args))
    print(_object_table(observation))
    if args.overlay:
        _write_overlay(
            Path(args.overlay),
            observation,
            getattr(source, "color", None) if suffix == ".png" else getattr(source, "colors", None),
        )
    if args.json:
        data = observation.to_json_dict()
        data["input"] = str(source_path)
        _write_json(Path(args.json), data)
        print(f"wrote {args.json}")
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    """Renders a synthetic frame, writes it in the on-disk format, segments it back and compares."""
    from catmanip.io import DEFAULT_INTRINSICS, read_rgbd, write_camera_json, write_color_png, write_depth_png
    from catmanip.perception import depth_to_cloud, observe_scene
    from catmanip.testing import synthetic

    out = Path(args.out)
    scene = synthetic.default_scene(seed=args.seed, num_objects=args.objects)
    frame = synthetic.render(scene, noise_std=0.0 if args.no_noise else 0.002, seed=args.seed)
    intrinsics = DEFAULT_INTRINSICS
    depth_mm = np.clip(np.round(frame.depth * 1000.0), 0, 65535).astype(np.uint16)
    for sub in ("color", "depth"):
        (out / sub).mkdir(parents=True, exist_ok=True)
    write_depth_png(out / "depth" / "000000.png", depth_mm)
    write_color_png(out / "color" / "000000.png", frame.color)
    write_camera_json(out / "camera.json", intrinsics, np.linalg.inv(scene.T_camera_table))
    rgbd = read_rgbd(out / "depth" / "000000.png", out / "camera.json", out / "color" / "000000.png")
    observation = observe_scene(rgbd, params=_scene_params(args))
    print(f"synthetic frame (seed {args.seed}, {len(scene.objects)} objects) written to {out}/")
    print(_object_table(observation))
    # Compare with the known objects: the centroid of each object's rendered surface above min_height (what
    # counts as the object), from the exact render.
    exact = synthetic.render(scene) if not args.no_noise else frame
    cloud = depth_to_cloud(exact.depth, intrinsics).astype(np.float64)
    height = cloud @ scene.plane()[:3] + scene.plane()[3]
    params = _scene_params(args)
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
        print(
            f"true object {i} ({type(scene.objects[i]).__name__.lower()}): "
            + (f"segmented object {j}, centroid offset {1000 * d[j]:.1f} mm" if ok else "not found")
        )
    data = observation.to_json_dict()
    data["input"] = str(out / "depth" / "000000.png")
    _write_json(out / "objects.json", data)
    _write_overlay(out / "objects.png", observation, rgbd.color)
    print(f"wrote {out / 'objects.json'}; {matched}/{len(truth)} objects found")
    return 0 if matched == len(truth) and len(observation.objects) == len(truth) else 1


def cmd_generate(args: argparse.Namespace) -> int:
    """Generates demonstrations (train) or test scenes (test) of a task with the simulated world."""
    from tqdm import tqdm

    from catmanip.sim.generate import check_request, generate_dataset, summarize
    from catmanip.sim.world import select_gl_backend

    check_request(args.task, args.split, args.count, args.workers, args.out, args.overwrite)
    select_gl_backend()  # fail early, with the fix, if no offscreen GL works
    with tqdm(
        total=args.count,
        unit="demo" if args.split == "train" else "scene",
        desc=f"{args.task}/{args.split}",
        disable=args.quiet,
    ) as bar:
        last = [0]

        def progress(done: int, total: int) -> None:
            bar.update(done - last[0])
            last[0] = done

        results = generate_dataset(
            args.task,
            args.split,
            args.count,
            args.seed,
            args.out,
            workers=args.workers,
            noise=not args.no_noise,
            objects_json=args.objects,
            overwrite=args.overwrite,
            progress=progress,
            num_distractors=args.distractors,
        )
    for r in results:
        if not r.ok:
            print(f"skipped {r.name}: {r.message}", file=sys.stderr)
    print(f"{args.out}: {summarize(results)}")
    return 0 if all(r.ok for r in results) else 1


def cmd_plan(args: argparse.Namespace) -> int:
    """Plans a scene's task with the robot (keyposes from truth), writes the trajectory and the preview."""
    from catmanip.pipeline import plan_recording
    from catmanip.robot import RobotPlacement, load_iiwa14, load_panda

    if args.model is not None:
        from catmanip.exceptions import CheckpointError

        raise CheckpointError(
            f"--model {args.model}: this version has no learned policies to load (catmanip.learn is not "
            "part of it yet); plan with --truth on simulated test scenes"
        )
    placement = (
        RobotPlacement.from_json(args.placement) if args.placement else RobotPlacement(robot=args.robot)
    )
    robot = load_iiwa14() if placement.robot == "iiwa14" else load_panda()
    planned = plan_recording(
        args.scene, robot, placement=placement, frame=args.frame, seed=args.seed, planner=args.planner,
        timeout=args.timeout,
    )  # fmt: skip
    plan = planned.plan
    traj = plan.trajectory
    for s in plan.segments:
        print(f"{s.name:>10}: {s.trajectory.duration:6.2f} s  ({s.compute_ms:6.1f} ms to plan)")
    print(
        f"{robot.name}: {plan.tool} -> {plan.target}, {traj.duration:.2f} s, {len(traj.t)} samples, "
        f"planned in {plan.compute_ms:.0f} ms (keyposes from {planned.source})"
    )
    if args.json:
        print(f"wrote {traj.to_json(args.json)}")
    if args.csv:
        print(f"wrote {traj.to_csv(args.csv)}")
    if args.execute or args.record:
        from catmanip.sim.run_plan import execute_plan

        writer = None
        if args.record:
            from catmanip.io.recording import RecordingWriter, open_recording

            writer = RecordingWriter(args.record, open_recording(args.scene).intrinsics)
        ex = execute_plan(args.scene, plan, robot, frame=args.frame, writer=writer)
        if writer is not None:
            from catmanip.io.camera import write_camera_json

            write_camera_json(writer.partial / "camera.json", writer.intrinsics, planned.T_world_camera)
            print(f"wrote {writer.close()} ({ex.result.num_frames} frames)")
        metrics = ", ".join(f"{k} {v:.4g}" for k, v in ex.outcome.metrics.items())
        print(
            f"simulation: grasped {ex.result.grasped}; {'SUCCESS' if ex.success else 'FAILURE'} ({metrics})"
        )
    if args.html or args.live:
        from catmanip.viz.plan_preview import show_plan

        with show_plan(plan, planned.observation, planned.T_world_camera, robot) as pv:
            if args.html:
                print(f"wrote {pv.save_html(args.html)}")
            if args.live:
                print(f"live preview at {pv.url()} (local meshcat server); press Enter to stop")
                try:
                    input()
                except (EOFError, KeyboardInterrupt):
                    pass
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="catmanip", description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("segment", help="segment a PCD or depth PNG into the support plane and objects")
    p.add_argument("input", metavar="INPUT", help="organized .pcd, or 16-bit depth .png in millimetres")
    p.add_argument("--color", help="colour PNG matching a depth PNG")
    p.add_argument("--camera", help="camera.json of a depth PNG (default: beside it)")
    p.add_argument("--json", help="write the objects as JSON here")
    p.add_argument("--overlay", help="write a PNG of the objects drawn over the image here")
    _add_segmentation_options(p)
    p.set_defaults(func=cmd_segment)

    from catmanip.tasks import TASKS

    p = sub.add_parser("generate", help="generate demonstrations or test scenes in the simulated world")
    p.add_argument("--task", required=True, choices=TASKS)
    p.add_argument("--split", required=True, choices=("train", "test"))
    p.add_argument("--count", type=int, required=True, help="number of demonstrations / scenes")
    p.add_argument("--seed", type=int, default=0, help="base seed (same seed, same files)")
    p.add_argument("--out", required=True, help="dataset folder")
    p.add_argument("--workers", type=int, default=1, help="worker processes (1)")
    p.add_argument("--no-noise", action="store_true", help="exact depth, no sensor noise")
    p.add_argument("--objects", help="OBJECTS.json listing user meshes (path, category, scale, color)")
    p.add_argument("--overwrite", action="store_true", help="replace a dataset folder that holds data")
    p.add_argument("--distractors", type=int, default=None, help="distractors per scene, 0..8 (default 1-5)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_generate)

    p = sub.add_parser("plan", help="plan a scene's task with the robot; write the trajectory and a preview")
    p.add_argument("--scene", required=True, help="recording folder (a test scene from catmanip generate)")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--truth", action="store_true", help="keyposes from the scene's truth.json")
    src.add_argument("--model", help="keyposes from a learned policy checkpoint (MODEL.pt)")
    p.add_argument("--robot", choices=("iiwa14", "panda"), default="iiwa14", help="robot (iiwa14)")
    p.add_argument("--placement", help="JSON with robot, T_world_base and T_world_camera (overrides --robot)")
    p.add_argument("--frame", type=int, default=0, help="frame to plan on (0)")
    p.add_argument("--json", help="write the trajectory as JSON here")
    p.add_argument("--csv", help="write the trajectory as CSV here")
    p.add_argument("--html", help="write a self-contained meshcat preview here")
    p.add_argument("--live", action="store_true", help="serve the preview live (local meshcat) until Enter")
    p.add_argument("--execute", action="store_true", help="run the trajectory in the simulated world")
    p.add_argument("--record", help="run it and write the rendered frames here (demo format)")
    p.add_argument("--planner", default="RRTConnect", help="OMPL planner (RRTConnect)")
    p.add_argument("--timeout", type=float, default=2.0, help="planning budget per motion, seconds (2)")
    p.add_argument("--seed", type=int, default=0, help="planner seed (0)")
    p.set_defaults(func=cmd_plan)

    p = sub.add_parser("demo", help="render a synthetic frame, segment it and check the objects")
    p.add_argument("--out", default="catmanip-demo", help="folder for the frame and objects.json")
    p.add_argument("--objects", type=int, default=5, help="objects on the table (5)")
    p.add_argument("--no-noise", action="store_true", help="render exact depth")
    _add_segmentation_options(p)
    p.set_defaults(func=cmd_demo)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except CatmanipError as err:
        print(f"catmanip {args.command}: error: {err}", file=sys.stderr)
        return 2
