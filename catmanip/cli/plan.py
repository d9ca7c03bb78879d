# SPDX-License-Identifier: BSD-3-Clause
"""``catmanip plan``: a scene's task planned with the robot (keyposes from truth, or decided by a learned
policy), the trajectory written as JSON/CSV, optionally executed in the simulated world (and recorded) and
previewed in meshcat."""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

from catmanip.exceptions import DataFileError, InputError

if TYPE_CHECKING:
    from catmanip.robot import RobotPlacement


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Registers the subcommand and its options."""
    p = sub.add_parser(
        "plan", help="plan a scene's task with the robot (truth or a learned policy); write the trajectory"
    )
    p.add_argument("--scene", required=True, help="recording folder (a test scene from catmanip generate)")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--truth", action="store_true", help="keyposes from the scene's truth.json")
    src.add_argument("--model", help="keyposes from a learned policy checkpoint (MODEL.pt)")
    p.add_argument("--robot", choices=("iiwa14", "panda"), default=None, help="robot (iiwa14)")
    p.add_argument(
        "--placement",
        help="JSON with robot, T_world_base and T_world_camera (its robot, if --robot is given too)",
    )
    p.add_argument("--frame", type=int, default=0, help="frame to plan on (0)")
    p.add_argument("--json", help="write the trajectory as JSON here")
    p.add_argument("--csv", help="write the trajectory as CSV here")
    p.add_argument("--html", help="write a self-contained meshcat preview here")
    p.add_argument("--live", action="store_true", help="serve the preview live (local meshcat) until Enter")
    p.add_argument("--execute", action="store_true", help="run the trajectory in the simulated world")
    p.add_argument("--record", help="run it and write the rendered frames here (demo format)")
    p.add_argument(
        "--grasp",
        choices=("friction", "weld"),
        default="friction",
        help="how executed grasps hold: the physical gripper's friction (default) or a weld to the tcp",
    )
    p.add_argument("--planner", default="RRTConnect", help="OMPL planner (RRTConnect)")
    p.add_argument("--timeout", type=float, default=2.0, help="planning budget per motion, seconds (2)")
    p.add_argument("--seed", type=int, default=0, help="planner seed (0)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Plans a scene's task with the robot (keyposes from truth, or from ``--model``: step 1 decided on frame 0,
    step 2 on the scene's grasped frame, see :mod:`catmanip.learn.act`), writes the trajectory and the preview.

    Every output (``--json``, ``--csv``, ``--html``, the ``--record`` folder) is checked before the work and
    staged; they appear together once the plan, the execution and the preview have succeeded, or none does
    (see :mod:`catmanip.io.outputs`). The ``--record`` folder must not exist; while it is written its
    ``.partial`` folder is locked, and the recording is marked (``.catmanip``) with the command's arguments.

    The options, the scene and the placement file are checked before that.

    Returns:
        0 (errors raise a ``CatmanipError``, which ``main`` reports: exit status 2 for a bad option or file,
        1 when no plan is found).
    """
    from catmanip.io.outputs import OutputSet, check_folder_target
    from catmanip.io.recording import open_recording
    from catmanip.pipeline import plan_recording
    from catmanip.robot import load_iiwa14, load_panda
    from catmanip.robot.planning import PLANNERS

    policy = None
    if args.model is not None:
        from catmanip.exceptions import CheckpointError
        from catmanip.learn.policy import Policy

        try:
            policy = Policy.load(args.model)
        except CheckpointError as err:
            raise CheckpointError(f"--model: {err}") from None
        if args.frame != 0:
            raise InputError(
                "--frame: with --model the plan starts from frame 0 (step 2 is decided on the scene's grasped "
                f"frame); got {args.frame}"
            )
    if args.planner not in PLANNERS:
        raise InputError(f"--planner: expected one of {', '.join(PLANNERS)}, got {args.planner!r}")
    if not (math.isfinite(args.timeout) and args.timeout > 0):
        raise InputError(f"--timeout: expected a planning budget in seconds > 0, got {args.timeout}")
    if not 0 <= args.seed < 2**32 - 1:
        raise InputError(f"--seed: expected an integer in 0..{2**32 - 2}, got {args.seed}")
    try:
        frames = open_recording(args.scene).num_frames
    except DataFileError as err:
        raise DataFileError(f"--scene: {err}") from None
    if not 0 <= args.frame < frames:
        raise InputError(
            f"--frame: expected a frame index 0..{frames - 1} (the scene '{args.scene}' has {frames} "
            f"frame{'' if frames == 1 else 's'}), got {args.frame}"
        )
    placement = _placement(args)
    with OutputSet() as outputs:
        staged = {
            option: outputs.file(getattr(args, option), f"--{option}")
            for option in ("json", "csv", "html")
            if getattr(args, option)
        }
        if args.record:
            record = Path(args.record)
            if os.path.lexists(record):
                raise InputError(f"--record: '{record}' already exists; remove it or choose another folder")
            check_folder_target(record, "--record")
        writer = None
        if args.record:
            from catmanip.io.recording import RecordingWriter
            from catmanip.sim.gl import select_gl_backend

            select_gl_backend()  # the frames are rendered: fail early, with the fix, if no offscreen GL works
            arguments = {k: v for k, v in vars(args).items() if k != "func"}
            writer = RecordingWriter(
                args.record,
                open_recording(args.scene).intrinsics,
                marker={"kind": "recording", "command": "catmanip plan", "arguments": arguments},
                option="--record",
            )
            outputs.add(writer.close, writer.discard)
        robot = load_iiwa14() if placement.robot == "iiwa14" else load_panda()
        learned: dict = {}
        if policy is not None:
            from catmanip.learn.act import decide_scene

            sd = decide_scene(policy, args.scene)
            learned = {
                "decisions": (sd.grasp, sd.place),
                "frames": sd.frames,
                "object_pixels": sd.pixels,
                "exclude_pixels": sd.gripper_pixels,
                "symmetry": sd.symmetry,
            }
            print(
                f"{policy.method} policy: step 1 p = {sd.scores[0]:.3f}, step 2 p = {sd.scores[1]:.3f} "
                "(step 2 decided on the scene's grasped frame)"
            )
        planned = plan_recording(
            args.scene, robot, placement=placement, frame=args.frame, seed=args.seed, planner=args.planner,
            timeout=args.timeout, **learned,
        )  # fmt: skip
        plan = planned.plan
        traj = plan.trajectory
        for s in plan.segments:
            print(f"{s.name:>10}: {s.trajectory.duration:6.2f} s  ({s.compute_ms:6.1f} ms to plan)")
        print(
            f"{robot.name}: {plan.tool} -> {plan.target}, {traj.duration:.2f} s, {len(traj.t)} samples, "
            f"planned in {plan.compute_ms:.0f} ms (keyposes from {planned.source})"
        )
        report: list[str] = []  # printed once every output is written
        if args.json:
            traj.to_json(staged["json"])
            report.append(f"wrote {Path(args.json)}")
        if args.csv:
            traj.to_csv(staged["csv"])
            report.append(f"wrote {Path(args.csv)}")
        if args.execute or args.record:
            from catmanip.sim.run_plan import execute_plan

            judged, right_pair = plan, True
            if policy is not None:  # the decided objects named after the simulator's, to judge the result
                judged, right_pair = _truth_named(args.scene, planned, plan)
            ex = execute_plan(args.scene, judged, robot, frame=args.frame, writer=writer, grasp=args.grasp)
            if writer is not None:
                from catmanip.io.camera import write_camera_json

                write_camera_json(writer.partial / "camera.json", writer.intrinsics, planned.T_world_camera)
                report.append(f"wrote {Path(args.record)} ({ex.result.num_frames} frames)")
            metrics = ", ".join(f"{k} {v:.4g}" for k, v in ex.outcome.metrics.items())
            verdict = "SUCCESS" if ex.success and right_pair else "FAILURE"
            wrong = "" if right_pair else "; the wrong pair"
            grip = ""
            if ex.result.events and ex.result.grasp_mode == "friction":
                e = ex.result.events[0]
                grip = f" ({e.outcome}, moved {1000 * e.slip_m:.1f} mm / {e.slip_deg:.1f} deg in the fingers)"
            report.append(f"simulation: grasped {ex.result.grasped}{grip}; {verdict} ({metrics}{wrong})")
        if not (args.html or args.live):
            outputs.commit()
            _print(report)
            return 0
        from catmanip.viz.plan_preview import show_plan

        with show_plan(plan, planned.observation, planned.T_world_camera, robot) as pv:
            if args.html:
                pv.save_html(staged["html"])
                report.append(f"wrote {Path(args.html)}")
            outputs.commit()
            _print(report)
            if args.live:
                print(f"live preview at {pv.url()} (local meshcat server); press Enter to stop")
                try:
                    input()
                except (EOFError, KeyboardInterrupt):
                    pass
    return 0


def _truth_named(scene: str, planned: Any, plan: Any) -> tuple[Any, bool]:
    """The plan with its tool and target named after the simulator's objects they are (evaluation only)."""
    from dataclasses import replace

    from catmanip.io.recording import open_recording
    from catmanip.pipeline import match_truth_objects

    truth = open_recording(scene).truth()
    names = match_truth_objects(planned.observation, planned.T_world_camera, truth, 0)
    by_decided = {v: k for k, v in planned.names.items()}
    tool = names.get(by_decided.get(plan.tool, -1))
    target = names.get(by_decided.get(plan.target, -1))
    if tool is None or target is None:
        raise InputError("the decided objects are not objects of the simulated scene; nothing to judge")
    step = truth.steps[1]
    right = (tool, target) == (step.tool, step.target)
    print(
        f"decided pair: {tool} -> {target} ({'right' if right else 'wrong'}: the scene's task is "
        f"{step.tool} -> {step.target})"
    )
    return replace(plan, tool=tool, target=target), right


def _placement(args: argparse.Namespace) -> RobotPlacement:
    """The robot placement: the ``--placement`` file's (its robot must be ``--robot``'s, if given), else the
    default placement of ``--robot``."""
    from catmanip.robot import RobotPlacement

    if not args.placement:
        return RobotPlacement(robot=args.robot or "iiwa14")
    try:
        placement = RobotPlacement.from_json(args.placement)
    except DataFileError as err:
        raise DataFileError(f"--placement: {err}") from None
    if args.robot is not None and args.robot != placement.robot:
        raise InputError(
            f"--robot {args.robot} and --placement '{args.placement}' (robot {placement.robot!r}) disagree; "
            f'drop --robot, or set "robot": "{args.robot}" in the placement file'
        )
    return placement


def _print(lines: list[str]) -> None:
    if lines:
        print("\n".join(lines))
