# SPDX-License-Identifier: BSD-3-Clause
"""Train the proposed method on one task and evaluate it on test scenes of novel objects.

Generates a few stacking demonstrations, labels them automatically, trains the DGCNN pair scorer and keypose
regressor (a few epochs here: the real runs are ``catmanip demo`` and ``catmanip study``), saves the
checkpoint and judges it statically on test scenes (pair accuracy, keypose error, task success).

Usage: python examples/train_and_evaluate.py [OUT_DIR] [DEMOS] [EPOCHS]
"""

from __future__ import annotations

import sys
import tempfile
from dataclasses import replace
from pathlib import Path

from catmanip.sim.gl import select_gl_backend

select_gl_backend()

from catmanip.labelling import read_dataset  # noqa: E402
from catmanip.labelling.batch import label_folder  # noqa: E402
from catmanip.labelling.dataset import SCHEMA_VERSION  # noqa: E402
from catmanip.labelling.types import LabellingParams  # noqa: E402
from catmanip.learn.evaluate import evaluate_policy, load_test_scenes, scene_dirs, summarize  # noqa: E402
from catmanip.learn.networks import NetworkConfig  # noqa: E402
from catmanip.learn.policy import Policy  # noqa: E402
from catmanip.learn.train import TrainConfig, save_checkpoint, train  # noqa: E402
from catmanip.sim.generate import generate_dataset  # noqa: E402

TASK = "stack_large_on_small"


def main(out: Path, demos: int, epochs: int) -> int:
    generate_dataset(TASK, "train", demos, 0, out / "demos")
    generate_dataset(TASK, "test", 2, 1000, out / "test")
    label_folder(out / "demos", out / "labels", task=TASK)
    steps = read_dataset(out / "labels")
    net = replace(NetworkConfig(), points=64)
    cfg = replace(TrainConfig(), epochs=epochs)
    result = train(steps, net, cfg, method="proposed")
    model = save_checkpoint(
        out / "proposed.pt", result, method="proposed", task=TASK, network=net, config=cfg,
        schema_version=SCHEMA_VERSION, labelling=LabellingParams().fingerprint(),
    )  # fmt: skip
    scenes, _ = load_test_scenes(scene_dirs(out / "test"))
    summary = summarize(evaluate_policy(Policy.load(model), scenes), method="proposed", task=TASK)
    pa = summary["pair_accuracy"]
    print(f"trained on {len({s.demo for s in steps})} demos ({len(steps)} labelled steps): {model.name}")
    print(
        f"{len(scenes)} test scenes: pair accuracy step 1 {pa['step1']:.2f}, step 2 {pa['step2']:.2f}; "
        f"task success {summary['task_success']:.2f}"
    )
    return 0


if __name__ == "__main__":
    args = sys.argv[1:]
    demos = int(args[1]) if len(args) > 1 else 6
    epochs = int(args[2]) if len(args) > 2 else 20
    if args:
        sys.exit(main(Path(args[0]), demos, epochs))
    with tempfile.TemporaryDirectory() as tmp:
        sys.exit(main(Path(tmp), demos, epochs))
