# SPDX-License-Identifier: BSD-3-Clause
"""Generate one pouring demonstration in the simulated world, read it back as a recording and segment its
first frame: the hand, the bottle, the cup, a second bottle (a same-category object: the demonstrator pours
from the one the task's rule picks) and the distractors are all objects.

Usage: python examples/simulated_demonstration.py [OUT_DIR]
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

from catmanip.sim.gl import select_gl_backend

select_gl_backend()  # before MuJoCo loads: EGL, else OSMesa

from catmanip.io import open_recording  # noqa: E402
from catmanip.perception import observe_scene  # noqa: E402
from catmanip.sim.demos import write_item  # noqa: E402

TASK = "pour"
SEED = 8


def main(out: Path) -> int:
    met = write_item(TASK, "train", SEED, 0, out / "demo_0000")
    rec = open_recording(out / "demo_0000")
    truth = rec.truth()  # evaluation only: nothing on the learning path reads it
    obs = observe_scene(rec.frame(0))
    print(f"{TASK} demonstration: {rec.num_frames} frames, task criterion met: {met}")
    print(f"frame 0: {len(obs.objects)} objects segmented, {len(truth.objects)} in the scene")
    for step in truth.steps:
        print(f"  step {step.step}: tool {step.tool} -> target {step.target} at frame {step.key_frame}")
    return 0 if met and len(obs.objects) == len(truth.objects) else 1


if __name__ == "__main__":
    if len(sys.argv) > 1:
        raise SystemExit(main(Path(sys.argv[1])))
    with tempfile.TemporaryDirectory() as tmp:
        raise SystemExit(main(Path(tmp)))
