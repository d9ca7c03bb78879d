# SPDX-License-Identifier: BSD-3-Clause
"""``catmanip run``: a learned policy run closed loop with the robot on test scenes (observe, decide, grasp,
observe again, decide, place, judge; :mod:`catmanip.closed_loop`)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from catmanip.exceptions import DataFileError, InputError


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Registers the subcommand and its options."""
    p = sub.add_parser("run", help="run a learned policy closed loop with the robot on test scenes")
    p.add_argument(
        "--scene", required=True, help="a test scene folder, or a folder of them (catmanip generate)"
    )
    p.add_argument("--model", required=True, help="policy checkpoint (MODEL.pt, catmanip train)")
    p.add_argument("--robot", choices=("iiwa14", "panda"), default="iiwa14", help="robot (iiwa14)")
    p.add_argument("--html", help="meshcat preview of the (first) trial's whole run")
    p.add_argument("--record", help="record the (first) trial's frames here (demo format; a new folder)")
    p.add_argument("--json", help="the trajectory of the (first) trial as JSON")
    p.add_argument("--csv", help="the trajectory of the (first) trial as CSV")
    p.add_argument("--results", help="every trial's result as JSON")
    p.add_argument("--seed", type=int, default=0, help="planner and noise seed (0)")
    p.add_argument("--timeout", type=float, default=2.0, help="planning budget per motion, seconds (2)")
    p.add_argument(
        "--grasp",
        choices=("friction", "weld"),
        default="friction",
        help="how grasps hold: the physical gripper's friction (default) or a weld to the tcp (comparison)",
    )
    p.add_argument(
        "--no-retry", action="store_true", help="do not grasp again when the fingers close on nothing"
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Runs the trials and prints one line each and the count.

    Returns:
        0 when every trial succeeded, 1 otherwise (each failure's reason printed); errors of the options or
        files raise a ``CatmanipError``.
    """
    import os

    from tqdm import tqdm

    from catmanip.closed_loop import ClosedLoop, Trial, failure_counts
    from catmanip.exceptions import CatmanipError, CheckpointError
    from catmanip.io.outputs import OutputSet, check_folder_target
    from catmanip.learn.evaluate import scene_dirs
    from catmanip.learn.policy import Policy
    from catmanip.robot import load_iiwa14, load_panda

    try:
        policy = Policy.load(args.model)
    except CheckpointError as err:
        raise CheckpointError(f"--model: {err}") from None
    if not (args.timeout > 0):
        raise InputError(f"--timeout: expected seconds > 0, got {args.timeout}")
    if not 0 <= args.seed < 2**32 - 1:
        raise InputError(f"--seed: expected an integer in 0..{2**32 - 2}, got {args.seed}")
    try:
        dirs = scene_dirs(args.scene)
    except DataFileError as err:
        raise DataFileError(f"--scene: {err}") from None
    if not dirs:
        raise DataFileError(
            f"--scene: '{args.scene}' holds no test scene; make some with catmanip generate --split test"
        )
    robot = load_iiwa14() if args.robot == "iiwa14" else load_panda()
    with OutputSet() as outputs:
        staged = {
            o: outputs.file(getattr(args, o), f"--{o}")
            for o in ("html", "json", "csv", "results")
            if getattr(args, o)
        }
        writer = None
        if args.record:
            from catmanip.io.recording import RecordingWriter, open_recording

            record = Path(args.record)
            if os.path.lexists(record):
                raise InputError(f"--record: '{record}' already exists; remove it or choose another folder")
            check_folder_target(record, "--record")
            arguments = {k: v for k, v in vars(args).items() if k != "func"}
            writer = RecordingWriter(
                record, open_recording(dirs[0]).intrinsics,
                marker={"kind": "recording", "command": "catmanip run", "arguments": arguments}, option="--record",
            )  # fmt: skip
            outputs.add(writer.close, writer.discard)
        loop = ClosedLoop(
            policy, robot, seed=args.seed, timeout=args.timeout, grasp=args.grasp, retry=not args.no_retry
        )
        trials: list[Trial] = []
        for k, d in enumerate(
            tqdm(dirs, unit="trial", desc=f"run {policy.task}", disable=args.quiet or len(dirs) == 1)
        ):
            try:
                t = loop.run(d, writer=writer if k == 0 else None)
            except CatmanipError as err:
                t = Trial(scene=d.name, task=policy.task, failure="error", message=str(err))
            trials.append(t)
            verdict = "SUCCESS" if t.success else f"FAILURE ({t.failure})"
            if t.retried:
                verdict += " after a retry"
            tqdm.write(f"{t.scene}: {verdict}: {t.message}  [{t.total_s:.2f} s]")
        first = trials[0]
        if writer is not None:
            if first.num_frames == 0:
                raise InputError(f"--record: the first trial ({first.failure}) executed nothing to record")
            from catmanip.io.camera import write_camera_json

            write_camera_json(writer.partial / "camera.json", writer.intrinsics, first.T_world_camera)
        for option in ("json", "csv", "html"):
            if option in staged and first.plan is None:
                raise InputError(
                    f"--{option}: the first trial failed before its plan was made ({first.failure})"
                )
        if first.plan is not None:
            if "json" in staged:
                first.plan.trajectory.to_json(staged["json"])
            if "csv" in staged:
                first.plan.trajectory.to_csv(staged["csv"])
            if "html" in staged:
                from catmanip.viz.plan_preview import show_plan

                assert first.observation is not None and first.T_world_camera is not None
                with show_plan(first.plan, first.observation, first.T_world_camera, robot) as pv:
                    pv.save_html(staged["html"])
        if "results" in staged:
            Path(staged["results"]).write_text(
                json.dumps({"task": policy.task, "method": policy.method, "trials": [t.to_dict() for t in trials],
                            "failures": failure_counts(trials)}, indent=1) + "\n"
            )  # fmt: skip
        outputs.commit()
    ok = sum(t.success for t in trials)
    fails = ", ".join(f"{k} {v}" for k, v in failure_counts(trials).items())
    print(
        f"{policy.method} on {policy.task}: {ok}/{len(trials)} succeeded"
        + (f"; failures: {fails}" if fails else "")
    )
    return 0 if ok == len(trials) else 1
