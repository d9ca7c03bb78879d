# SPDX-License-Identifier: BSD-3-Clause
"""Learning's speed and quality targets (issue 11), on a labelled dataset and test scenes.

- **Training**: the default configuration (:class:`catmanip.learn.networks.NetworkConfig`,
  :class:`catmanip.learn.train.TrainConfig`) trains both steps of one task on the dataset (target: 80 demos
  in <= 10 minutes on the 2-core machine); beside it, one epoch of the same training with the direct
  EdgeConv (the peer formulation), timed against one epoch of the fast one.
- **Decision**: one 10-object scene decided (both steps' networks, batch of one) on one core, against the
  time to observe its frame (segmentation and records), the step before it (target: <= 50 ms).
- **Quality**: every method of ``--methods`` trained the same way and judged statically on the test scenes
  (:mod:`catmanip.learn.evaluate`): pair accuracy, keypose accuracy, task success, with and without
  same-category distractors.

    python benchmarks/bench_learn.py --data LABELS --scenes SCENES [SCENES ...] [--methods ...]
    python benchmarks/bench_learn.py --quick        # generates and labels a tiny dataset itself
    python benchmarks/bench_learn.py --model M.pt --decision-scenes SCENES   # the decision's time only
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch

from catmanip.labelling import read_dataset
from catmanip.learn.evaluate import evaluate_policy, load_test_scenes, scene_dirs, summarize
from catmanip.learn.networks import NetworkConfig
from catmanip.learn.policy import Policy
from catmanip.learn.train import METHODS, TrainConfig, load_checkpoint, save_checkpoint, train
from catmanip.testing import learning_data


def _epoch_seconds(steps, network: NetworkConfig, config: TrainConfig, direct: bool) -> float:
    """One training epoch of both steps' models (forward, backward, Adam over every batch), with the fast or
    the direct EdgeConv."""
    from catmanip.learn.data import make_batch, step_tensors
    from catmanip.learn.dgcnn import EdgeConv
    from catmanip.learn.model import StepModel

    total = 0.0
    for step in (1, 2):
        scenes = [step_tensors(s, network.points) for s in steps if s.step == step]
        torch.manual_seed(0)
        model = StepModel(network)
        for m in model.modules():
            if isinstance(m, EdgeConv):
                m.direct = direct
        opt = torch.optim.Adam(model.parameters(), lr=config.lr)
        model.train()
        t0 = time.perf_counter()
        for k in range(0, len(scenes), config.batch_scenes):
            loss, _ = model.loss(make_batch(scenes[k : k + config.batch_scenes], step))
            opt.zero_grad()
            loss.backward()
            opt.step()
        total += time.perf_counter() - t0
    return total


def _decision_ms(policy: Policy, scenes) -> tuple[int, float, float]:
    """(objects, step-1 ms, step-2 ms): the medians of 20 decisions (after one warm-up) of the scene with the
    most objects in view, on one core: step 1 on its first frame, step 2 on its carried scene, the held
    object as the tool."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    biggest = max(scenes, key=lambda s: len(s.frames[0].observed.objects))
    out = []
    for step, obs in ((1, biggest.frames[0].observed), (2, biggest.frames[1].observed)):
        tools = [obs.held] if step == 2 else None
        times = []
        for _ in range(21):
            t = time.perf_counter()
            policy.choose([obs], step, tools=tools)
            times.append(time.perf_counter() - t)
        out.append(1000 * statistics.median(times[1:]))
    torch.set_num_threads(threads)
    return len(biggest.frames[0].observed.objects), out[0], out[1]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", help="labelled dataset of one task (catmanip label --out)")
    ap.add_argument("--scenes", nargs="+", help="test scene folders of the same task")
    ap.add_argument("--methods", nargs="+", default=list(METHODS), choices=METHODS)
    ap.add_argument("--epochs", type=int, default=None, help="most epochs (the default config's)")
    ap.add_argument("--threads", type=int, default=2, help="torch threads for training (2)")
    ap.add_argument("--json", help="write the figures here")
    ap.add_argument(
        "--decision-scenes",
        nargs="+",
        help="test scene folders for the decision's timing "
        "(default: --scenes); the scene with the most objects is timed",
    )
    ap.add_argument("--model", help="time the decision of this checkpoint only (no training, no quality)")
    ap.add_argument("--quick", action="store_true", help="a tiny generated dataset, tiny networks, 1 epoch")
    args = ap.parse_args(argv)
    tmp = None
    network, config = NetworkConfig(), TrainConfig(threads=args.threads)
    if args.quick:
        tmp = tempfile.TemporaryDirectory()
        made = learning_data(tmp.name, seed=2)
        args.data, args.scenes = str(made["labels"]), [str(made["scenes"])]
        network = replace(network, points=32, k=6, widths=(8, 8))
        config = replace(config, epochs=1)
        args.methods = ["proposed", "avgpool"]
    if args.model:
        if not (args.decision_scenes or args.scenes):
            ap.error("--model needs --decision-scenes or --scenes")
        policy = Policy.load(args.model)
        dirs = [d for folder in (args.decision_scenes or args.scenes) for d in scene_dirs(folder)]
        t0 = time.perf_counter()
        scenes, _ = load_test_scenes(dirs, policy.labelling_params)
        observe_ms = 1000 * (time.perf_counter() - t0) / max(1, 2 * len(scenes))
        _print_decision(*_decision_ms(policy, scenes), observe_ms)
        return 0
    if not args.data or not args.scenes:
        ap.error("--data and --scenes are needed (or --quick)")
    if args.epochs is not None:
        config = replace(config, epochs=args.epochs)
    torch.set_num_threads(args.threads)
    steps = read_dataset(args.data)
    task = str(steps[0].task)
    demos = len({s.demo for s in steps})
    index = json.loads((Path(args.data) / "index.json").read_text())
    dirs = [d for folder in args.scenes for d in scene_dirs(folder)]
    from catmanip.labelling.types import LabellingParams

    params = LabellingParams.from_fingerprint(index["params"])
    t0 = time.perf_counter()
    scenes, skipped = load_test_scenes(dirs, params)
    observe_s = (time.perf_counter() - t0) / max(1, len(dirs))
    print(
        f"torch {torch.__version__}, {args.threads} threads; {task}: {demos} demos, {len(scenes)} test scenes "
        f"({len(skipped)} skipped); network {network.to_dict()}; train {config}"
    )
    figures: dict = {"task": task, "demos": demos, "scenes": len(scenes), "methods": {}}
    # training epoch: fast vs direct EdgeConv, same data, same config
    fast = _epoch_seconds(steps, network, config, direct=False)
    direct = _epoch_seconds(steps, network, config, direct=True)
    print(
        f"RESULT epoch: {demos} demos, fast EdgeConv {fast:.1f} s, direct EdgeConv {direct:.1f} s, "
        f"speed-up {direct / fast:.2f}x"
    )
    root = Path(tempfile.mkdtemp(prefix="bench_learn_"))
    for method in args.methods:
        t0 = time.perf_counter()
        result = train(steps, network, config, method=method)
        seconds = time.perf_counter() - t0
        path = save_checkpoint(
            root / f"{method}.pt", result, method=method, task=task, network=network, config=config,
            schema_version=int(index["schema"]), labelling=index["params"],
        )  # fmt: skip
        policy = Policy(load_checkpoint(path))
        summary = summarize(evaluate_policy(policy, scenes), method=method, task=task)
        epochs = [len(result.history[s]["train"]) for s in (1, 2)]
        pa, ka = summary["pair_accuracy"], summary["keypose_accuracy"]
        by = summary["same_category"]
        print(
            f"RESULT train {method}: {seconds:.0f} s for {demos} demos ({epochs[0]} + {epochs[1]} epochs); "
            f"pair {pa['step1']:.3f}/{pa['step2']:.3f}, keypose {ka['step1']:.3f}/{ka['step2']:.3f}, "
            f"task success {summary['task_success']:.3f} (without same-category "
            f"{by['without']['task_success'] if by['without']['scenes'] else float('nan'):.3f} over "
            f"{by['without']['scenes']}, with {by['with']['task_success'] if by['with']['scenes'] else float('nan'):.3f} "
            f"over {by['with']['scenes']})"
        )
        figures["methods"][method] = {
            "train_seconds": seconds,
            "epochs": epochs,
            **{k: v for k, v in summary.items() if k != "per_scene"},
        }
        if method == "proposed":
            timed = scenes
            if args.decision_scenes:
                more = [d for folder in args.decision_scenes for d in scene_dirs(folder)]
                timed, _ = load_test_scenes(more, params)
            objects, one, two = _decision_ms(policy, timed)
            _print_decision(objects, one, two, 1000 * observe_s / 2)
            figures["decision_ms"] = {"objects": objects, "step1": one, "step2": two}
    if args.json:
        Path(args.json).write_text(
            json.dumps(
                figures,
                indent=1,
                default=lambda o: None if isinstance(o, float) and not np.isfinite(o) else o,
            )
        )
    if tmp is not None:
        tmp.cleanup()
    return 0


def _print_decision(objects: int, one: float, two: float, observe_ms: float) -> None:
    for step, ms in ((1, one), (2, two)):
        print(
            f"RESULT decision step {step}: {objects} objects in view (the gripper one of them), {ms:.1f} ms on "
            f"one core (median of 20); observing a frame {observe_ms:.0f} ms; decision / observation "
            f"{ms / observe_ms:.2f}"
        )


if __name__ == "__main__":
    sys.exit(main())
