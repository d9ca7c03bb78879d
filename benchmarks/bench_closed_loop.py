#!/usr/bin/env python3
# SPDX-License-Identifier: BSD-3-Clause
"""Closed-loop trial benchmark: one whole trial (observe, decide, plan, execute, observe again, decide, plan,
execute, settle, judge) per test scene, against the open-loop pipeline it replaces, in the same process.

On one core (``_one_core.py``), per task, ``--scenes`` test scenes (10; 1 with ``--quick``) generated with
``generate_dataset(task, "test", ...)``. Each scene is run, interleaved, warm (a first trial of each kind
is run before the timing):

- closed loop (:class:`catmanip.closed_loop.ClosedLoop`): with the learned policy of ``--models``
  (``DIR/<task>/models/proposed_s0.pt``, a ``catmanip demo`` folder) when given, and always with the truth
  policy (:mod:`catmanip.testing.oracle`), which isolates the loop's own cost and success from the policy's;
- the peer, open loop: ``catmanip plan --truth --execute`` as a library call
  (:func:`catmanip.pipeline.plan_recording` with the truth keyposes, then
  :func:`catmanip.sim.run_plan.execute_plan`), which plans both steps on the first frame and executes them
  blind.

Printed: the median trial and its stages, the closed / open ratio, successes of each, and the step-2
decision's latency from the frame (the arm filtered, segmented, recorded, the pair and keypose decided).
Targets: a whole trial <= 5 s median warm; step-2 decision <= 100 ms from the frame.
"""

from __future__ import annotations

from _one_core import PINNED  # first: restricts the process to one core

# isort: split
import argparse
import statistics
import sys
import tempfile
import time
import warnings
from pathlib import Path

warnings.simplefilter("ignore", DeprecationWarning)

from catmanip.closed_loop import ClosedLoop  # noqa: E402
from catmanip.io.recording import open_recording  # noqa: E402
from catmanip.robot import load_iiwa14  # noqa: E402
from catmanip.sim.generate import generate_dataset  # noqa: E402
from catmanip.tasks import TASKS  # noqa: E402
from catmanip.testing.oracle import TruthPolicy  # noqa: E402


def _open_loop(scene: Path, robot) -> tuple[float, bool]:
    from catmanip.pipeline import plan_recording
    from catmanip.sim.run_plan import execute_plan

    t0 = time.perf_counter()
    try:
        planned = plan_recording(scene, robot, seed=0)
        ok = execute_plan(scene, planned.plan, robot).success
    except Exception:  # an unreachable keypose: a failed trial, timed all the same
        ok = False
    return time.perf_counter() - t0, ok


def _median(values: list[float]) -> float:
    return statistics.median(values) if values else float("nan")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenes", type=int, default=None, help="test scenes per task (10; 1 with --quick)")
    ap.add_argument("--tasks", nargs="+", default=list(TASKS), choices=TASKS)
    ap.add_argument("--models", help="a catmanip demo folder: DIR/<task>/models/proposed_s0.pt")
    ap.add_argument("--quick", action="store_true", help="one scene per task")
    ap.add_argument("--seed", type=int, default=7)
    args = ap.parse_args()
    n = args.scenes or (1 if args.quick else 10)
    from catmanip.sim.gl import select_gl_backend

    select_gl_backend()  # before MuJoCo loads a GL of its own choosing
    robot = load_iiwa14()
    print(f"bench_closed_loop: {n} scenes per task, {PINNED}, iiwa14")
    all_closed, all_open, decisions = [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        for k, task in enumerate(args.tasks):
            folder = Path(tmp) / task
            results = generate_dataset(task, "test", n, args.seed + 100 * k, folder)
            scenes = [folder / r.name for r in results if r.ok]
            learned = None
            if args.models:
                from catmanip.learn.policy import Policy

                learned = ClosedLoop(
                    Policy.load(Path(args.models) / task / "models" / "proposed_s0.pt"), robot
                )
            closed, opened, stages = [], [], {}
            ok_closed = ok_open = ok_learned = 0
            for i, scene in enumerate(scenes):
                truth = open_recording(scene).truth()
                loop = ClosedLoop(TruthPolicy(truth, truth.T_world_camera), robot)
                if i == 0:  # warm: every import, the GL context, the planners' first calls
                    loop.run(scene)
                    _open_loop(scene, robot)
                    if learned is not None:
                        learned.run(scene)
                t0 = time.perf_counter()
                trial = loop.run(scene)
                closed.append(time.perf_counter() - t0)
                ok_closed += trial.success
                for st, v in trial.timings_s.items():
                    stages.setdefault(st, []).append(v)
                seconds, ok = _open_loop(scene, robot)
                opened.append(seconds)
                ok_open += ok
                if learned is not None:
                    lt = learned.run(scene)
                    ok_learned += lt.success
                    if "decide_2" in lt.timings_s:
                        decisions.append((lt.timings_s["observe_2"], lt.timings_s["decide_2"]))
                elif "decide_2" in trial.timings_s:
                    decisions.append((trial.timings_s["observe_2"], trial.timings_s["decide_2"]))
            all_closed += closed
            all_open += opened
            parts = ", ".join(f"{st} {1e3 * _median(v):.0f} ms" for st, v in stages.items())
            print(
                f"RESULT trial {task}: closed loop (truth policy) median {_median(closed):.2f} s "
                f"({parts}); open loop (plan --truth, execute) median {_median(opened):.2f} s; "
                f"closed / open = {_median(closed) / _median(opened):.2f}x; successes closed "
                f"{ok_closed}/{len(scenes)}, open {ok_open}/{len(scenes)}"
                + (f", learned policy closed loop {ok_learned}/{len(scenes)}" if learned is not None else "")
            )
    obs = [1e3 * a for a, _ in decisions]
    dec = [1e3 * b for _, b in decisions]
    tot = [a + b for a, b in zip(obs, dec, strict=True)]
    who = "learned policy" if args.models else "truth policy (pass --models for the learned one)"
    print(
        f"RESULT step-2 decision: median {_median(tot):.0f} ms from the frame ({who}; observe {_median(obs):.0f} ms, "
        f"decide {_median(dec):.1f} ms) over {len(tot)} trials"
    )
    print(
        f"RESULT all: median trial {_median(all_closed):.2f} s closed loop, {_median(all_open):.2f} s open loop, "
        f"over {len(all_closed)} scenes"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
