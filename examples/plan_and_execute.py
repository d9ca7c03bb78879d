# SPDX-License-Identifier: BSD-3-Clause
"""Plan a stacking task with the iiwa14 on a simulated test scene and execute it in MuJoCo: the smallest of
the scene's four boxes onto the largest.

The collision world comes from the segmented first frame (the table and a hull per observed object); the
keyposes come from the scene's truth (until learned policies provide them). The plan is written as JSON and
as a self-contained meshcat page.

Usage: python examples/plan_and_execute.py [OUT_DIR]
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

from catmanip.sim.gl import select_gl_backend

select_gl_backend()  # before MuJoCo loads: EGL, else OSMesa

from catmanip.pipeline import plan_recording  # noqa: E402
from catmanip.robot import load_iiwa14  # noqa: E402
from catmanip.sim.demos import write_item  # noqa: E402
from catmanip.sim.run_plan import execute_plan  # noqa: E402
from catmanip.viz.plan_preview import show_plan  # noqa: E402


def main(out: Path) -> int:
    write_item("stack_small_on_large", "test", 7, 0, out / "scene")
    robot = load_iiwa14()
    planned = plan_recording(out / "scene", robot, seed=0)
    plan = planned.plan
    print(f"{len(planned.observation.objects)} objects observed; moving {plan.tool} onto {plan.target}")
    for s in plan.segments:
        print(f"  {s.name:>10}: {s.trajectory.duration:5.2f} s, planned in {s.compute_ms:6.1f} ms")
    plan.trajectory.to_json(out / "trajectory.json")
    with show_plan(plan, planned.observation, planned.T_world_camera, robot) as preview:
        preview.save_html(out / "plan.html")
    done = execute_plan(out / "scene", plan, robot)
    print(f"executed: grasped object {done.result.grasped}, success {done.success} {done.outcome.metrics}")
    print(f"wrote {out / 'trajectory.json'} and {out / 'plan.html'}")
    return 0 if done.success else 1


if __name__ == "__main__":
    if len(sys.argv) > 1:
        sys.exit(main(Path(sys.argv[1])))
    with tempfile.TemporaryDirectory() as tmp:
        sys.exit(main(Path(tmp)))
