# SPDX-License-Identifier: BSD-3-Clause
"""``catmanip evaluate``: a trained policy judged statically on simulated test scenes (pair accuracy,
keypose error and accuracy, task success; see :mod:`catmanip.learn.evaluate`)."""

from __future__ import annotations

import argparse
import json
import sys


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Registers the subcommand and its options."""
    p = sub.add_parser("evaluate", help="judge a trained policy on simulated test scenes")
    p.add_argument("--model", required=True, metavar="MODEL.pt", help="checkpoint (catmanip train --out)")
    p.add_argument(
        "--scenes", required=True, metavar="DIR", help="test scenes (catmanip generate --split test), or one"
    )
    p.add_argument("--json", metavar="OUT.json", help="write the figures and every scene's result here")
    p.add_argument(
        "--free-tool",
        action="store_true",
        help="step 2 chooses its tool too (by default it is the object the gripper holds)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Observes the scenes, decides both steps and judges them; prints the table, writes ``--json``.

    Returns:
        0 when at least one scene was evaluated, 1 when none could be (each skipped scene is named on
        stderr with its reason).
    """
    from tqdm import tqdm

    from catmanip.exceptions import CheckpointError
    from catmanip.io.outputs import OutputSet
    from catmanip.learn.evaluate import (
        check_task,
        evaluate_policy,
        format_table,
        load_test_scenes,
        scene_dirs,
        summarize,
    )
    from catmanip.learn.policy import Policy

    with OutputSet() as outputs:
        tmp = outputs.file(args.json, "--json") if args.json else None
        try:
            policy = Policy.load(args.model)
        except CheckpointError as err:
            raise CheckpointError(f"--model: {err}") from None
        dirs = scene_dirs(args.scenes)
        bar = tqdm(total=len(dirs), unit="scene", desc="observe", disable=args.quiet)
        try:
            scenes, skipped = load_test_scenes(
                dirs, policy.labelling_params, progress=lambda done, total: bar.update(done - bar.n)
            )
        finally:
            bar.close()
        for name, reason in skipped:
            print(f"skipped {name}: {reason}", file=sys.stderr)
        check_task(scenes, policy.task, "--scenes (the model's task)")
        if not scenes:
            print("no scene could be evaluated", file=sys.stderr)
            return 1
        results = evaluate_policy(policy, scenes, fix_tool=not args.free_tool)
        summary = summarize(results, method=policy.method, task=policy.task)
        summary["skipped"] = [{"scene": n, "reason": r} for n, r in skipped]
        summary["model"] = str(args.model)
        summary["step2_tool"] = "chosen" if args.free_tool else "held"
        if tmp is not None:
            tmp.write_text(json.dumps(summary, indent=1))
        outputs.commit()
    print("\n".join(format_table(summary)))
    if args.json:
        print(f"wrote {args.json}")
    return 0
