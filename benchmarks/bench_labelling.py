# SPDX-License-Identifier: BSD-3-Clause
"""Labelling quality and speed on noisy simulated demonstrations of every task (issue 10's targets).

Generates ``--count`` demonstrations per task (``catmanip.sim.demos.write_item``, seed ``--seed``), labels
each with :func:`catmanip.labelling.labeller.label_demo` and scores it against its truth
(:func:`catmanip.labelling.quality.evaluate_demo`). The peer run side by side is perception alone: every
frame of the same demos through :func:`catmanip.perception.observe_scene`, so the labelling's time is
printed as a ratio to it. ``--workers 2`` labels the same demos in two processes and prints the speed-up.

    python benchmarks/bench_labelling.py --count 80          # the issue's size (about 10 minutes)
    python benchmarks/bench_labelling.py --quick             # one demo per task
"""

from __future__ import annotations

import argparse
import multiprocessing
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

import numpy as np

from catmanip.exceptions import CatmanipError
from catmanip.labelling import open_demo
from catmanip.labelling.labeller import label_demo
from catmanip.labelling.quality import evaluate_demo
from catmanip.perception import observe_scene
from catmanip.sim.demos import write_item
from catmanip.sim.gl import select_gl_backend
from catmanip.tasks import TASKS


def _label(path: str) -> tuple[str, dict | str, dict]:
    src = open_demo(path)
    try:
        labels = label_demo(src, keep_pixels=True)
    except CatmanipError as err:
        return path, str(err).split(": ", 1)[-1][:70], {}
    return path, evaluate_demo(labels, src), labels.timings_ms


def _label_only(path: str) -> float:
    t0 = time.perf_counter()
    try:
        label_demo(path)
    except CatmanipError:
        pass
    return time.perf_counter() - t0


def _perception(path: str) -> tuple[float, int]:
    src = open_demo(path)
    t0 = time.perf_counter()
    for i in range(src.num_frames):
        observe_scene(src.read(i))
    return time.perf_counter() - t0, src.num_frames


def _stats(values: list[float]) -> str:
    if not values:
        return "median - p95 -"
    return f"median {np.median(values):.1f} p95 {np.percentile(values, 95):.1f}"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--count", type=int, default=80, help="demonstrations per task")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--tasks", nargs="*", default=list(TASKS))
    ap.add_argument("--quick", action="store_true", help="one demonstration per task")
    args = ap.parse_args(argv)
    count = 1 if args.quick else args.count
    select_gl_backend()
    with tempfile.TemporaryDirectory() as tmp:
        paths: dict[str, list[str]] = {}
        t0 = time.perf_counter()
        for task in args.tasks:
            paths[task] = []
            for i in range(count):
                folder = Path(tmp) / task / f"demo_{i:04d}"
                try:
                    write_item(task, "train", args.seed, i, folder)
                except CatmanipError:
                    continue
                paths[task].append(str(folder))
        print(f"generated {sum(len(p) for p in paths.values())} demos in {time.perf_counter() - t0:.0f} s")
        all_paths = [p for ps in paths.values() for p in ps]
        label_s, frames_s, frames = 0.0, 0.0, 0
        stage = Counter()
        for task, ps in paths.items():
            steps = correct = switches = 0
            mm: list[float] = []
            deg: list[float] = []
            failed: Counter = Counter()
            for p in ps:
                _, q, timings = _label(p)
                if isinstance(q, str):
                    failed[q] += 1
                    continue
                stage.update({k: v for k, v in timings.items()})
                steps += len(q["pair_correct"])
                correct += sum(q["pair_correct"])
                switches += q["id_switches"]
                mm += [e for e in q["keypose_error_mm"] if e is not None]
                deg += [e for e in q["keypose_error_deg"] if e is not None]
            acc = correct / steps if steps else 0.0
            print(
                f"RESULT labels {task}: {len(ps) - sum(failed.values())}/{len(ps)} demos labelled, "
                f"pair accuracy {acc:.3f} over {steps} steps, keypose mm {_stats(mm)}, deg {_stats(deg)}, "
                f"id switches {switches}"
            )
            for reason, n in failed.most_common():
                print(f"  skipped {n}: {reason}")
        for p in all_paths:
            s, n = _perception(p)
            frames_s += s
            frames += n
            label_s += _label_only(p)
        n_demos = max(1, len(all_paths))
        per_frame = 1e3 * frames_s / max(1, frames)
        print(
            f"RESULT speed: label_demo {1e3 * label_s / n_demos:.0f} ms a demo "
            f"({frames / n_demos:.0f} frames), observe_scene {per_frame:.1f} ms a frame; "
            f"label_demo / observe_scene on every frame = {label_s / max(frames_s, 1e-9):.2f}x"
        )
        total = sum(stage[k] for k in ("read", "perception", "tracking", "labels", "records"))
        shares = ", ".join(
            f"{k} {stage[k] / max(total, 1e-9):.0%}"
            for k in ("read", "perception", "tracking", "labels", "records")
        )
        print(f"RESULT stages: {shares}")
        t1 = time.perf_counter()
        for p in all_paths:
            _label_only(p)
        one = time.perf_counter() - t1
        t2 = time.perf_counter()
        with multiprocessing.get_context("spawn").Pool(2) as pool:
            pool.map(_label_only, all_paths)
        two = time.perf_counter() - t2
        print(
            f"RESULT workers: 1 worker {one:.1f} s, 2 workers {two:.1f} s, speed-up {one / max(two, 1e-9):.2f}x"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
