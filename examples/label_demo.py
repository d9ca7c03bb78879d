# SPDX-License-Identifier: BSD-3-Clause
"""Label a demonstration automatically: which object was the tool and which the target at each step, and
where the tool went relative to the target (the keypose), from the RGB-D frames alone.

A pouring demonstration is rendered in the simulated world (its truth.json is written beside the frames for
evaluation); catmanip.labelling reads only the frames and the camera, then the labels are compared with the
truth.

Usage: python examples/label_demo.py [OUT_DIR]
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

from catmanip.sim.gl import select_gl_backend

select_gl_backend()  # before MuJoCo loads: EGL, else OSMesa

from catmanip.io.recording import open_recording  # noqa: E402
from catmanip.labelling.labeller import label_demo  # noqa: E402
from catmanip.sim.demos import write_item  # noqa: E402


def main(out: Path) -> int:
    demo = out / "demo"
    write_item("pour", "train", 3, 0, demo)  # task, split, seed, index, folder
    labels = label_demo(demo, task="pour")
    truth = open_recording(demo).truth()
    print(f"{labels.demo}: {labels.num_frames} frames, grasp at frame {labels.grasp_frame}")
    for step, want in zip(labels.steps, truth.steps, strict=True):
        tool = "hand" if step.tool == step.hand else f"object {step.tool}"
        offset = np.round(step.T_target_tool[:3, 3], 3)
        print(
            f"step {step.step}: {tool} -> object {step.target} (of {len(step.objects)} in view), "
            f"keypose offset {offset} m; truth: {want.tool} -> {want.target}"
        )
    return 0


if __name__ == "__main__":
    if len(sys.argv) > 1:
        sys.exit(main(Path(sys.argv[1])))
    with tempfile.TemporaryDirectory() as tmp:
        sys.exit(main(Path(tmp)))
