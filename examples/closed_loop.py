# SPDX-License-Identifier: BSD-3-Clause
"""Run a learned policy closed loop with the iiwa14 on one test scene: observe, decide the grasp, grasp,
observe again, decide the place, place, judge; write the meshcat preview of the whole run.

The policy is a checkpoint (``catmanip train`` or ``catmanip demo``: ``OUT/<task>/models/proposed_s0.pt``);
the scene is a test scene of its task (``catmanip generate --split test``). Without arguments the example
makes both at a tiny size (so its decisions are poor: the point is the loop).

Usage: python examples/closed_loop.py [MODEL.pt SCENE_DIR] [OUT_DIR]
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

from catmanip.sim.gl import select_gl_backend

select_gl_backend()

from catmanip.closed_loop import ClosedLoop  # noqa: E402
from catmanip.learn.policy import Policy  # noqa: E402
from catmanip.robot import load_iiwa14  # noqa: E402
from catmanip.viz.plan_preview import show_plan  # noqa: E402


def _tiny_model(out: Path) -> tuple[Path, Path]:
    from dataclasses import replace

    from catmanip.demo import DemoSettings, task_pipeline

    settings = replace(
        DemoSettings.quick(), tasks=("pour",), methods=("proposed",), train_demos=3, test_scenes=1, epochs=2,
        record=False,
    )  # fmt: skip
    task_pipeline(out, "pour", settings)
    return out / "pour" / "models" / "proposed_s0.pt", out / "pour" / "test" / "scene_0000"


def main(model: Path, scene: Path, out: Path) -> int:
    robot = load_iiwa14()
    loop = ClosedLoop(Policy.load(model), robot)
    trial = loop.run(scene)
    print(f"{trial.scene}: {'SUCCESS' if trial.success else f'FAILURE ({trial.failure})'}: {trial.message}")
    print("stages: " + ", ".join(f"{k} {1e3 * v:.0f} ms" for k, v in trial.timings_s.items()))
    if trial.plan is not None and trial.observation is not None and trial.T_world_camera is not None:
        with show_plan(trial.plan, trial.observation, trial.T_world_camera, robot) as pv:
            print(f"wrote {pv.save_html(out / 'closed_loop.html')}")
    return 0


if __name__ == "__main__":
    args = [Path(a) for a in sys.argv[1:]]
    with tempfile.TemporaryDirectory() as tmp:
        if len(args) >= 2:
            sys.exit(main(args[0], args[1], args[2] if len(args) > 2 else Path(".")))
        out = args[0] if args else Path(tmp)
        model, scene = _tiny_model(out)
        sys.exit(main(model, scene, out))
