# SPDX-License-Identifier: BSD-3-Clause
"""Labelling quality and speed on noisy simulated demonstrations of every task (issue 10's targets).

Generates ``--count`` demonstrations per task (``catmanip.sim.demos.write_item``, seed ``--seed``), labels
each with :func:`catmanip.labelling.labeller.label_demo` and scores it against its truth
(:func:`catmanip.labelling.quality.evaluate_demo`). The peer run side by side is perception alone: every
frame of the same demos through :func:`catmanip.perception.observe_scene` (frames read beforehand), so the
labelling's time, reading the frames included, is printed as a ratio to it. ``--workers 2`` labels the same demos in two processes and prints the speed-up.

    python benchmarks/bench_labelling.py --count 80          # the issue's size (about 20 minutes)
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


def _generate(job: tuple[str, int, int, str]) -> bool:
    task, seed, index, folder = job
    select_gl_backend()
    try:
        write_item(task, "train", seed, index, folder)
    except CatmanipError:
        return False
    return True


def _label_only(path: str) -> float:
    t0 = time.perf_counter()
    try:
        label_demo(path)
    except CatmanipError:
        pass
    return time.perf_counter() - t0


def _perception(path: str) -> tuple[float, int]:
    src = open_demo(path)
    frames = [src.read(i) for i in range(src.num_frames)]
    t0 = time.perf_counter()
    for frame in frames:
        observe_scene(frame)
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
        jobs = [
            (task, args.seed, i, str(Path(tmp) / task / f"demo_{i:04d}"))
            for task in args.tasks
            for i in range(count)
        ]
        t0 = time.perf_counter()
        with multiprocessing.get_context("spawn").Pool(2) as pool:
            made = pool.map(_generate, jobs)
        paths: dict[str, list[str]] = {task: [] for task in args.tasks}
        for (task, _, _, folder), ok in zip(jobs, made, strict=True):
            if ok:
                paths[task].append(folder)
        print(f"generated {sum(len(p) for p in paths.values())} demos in {time.perf_counter() - t0:.0f} s")
        all_paths = [p for ps in paths.values() for p in ps]
        stage: Counter = Counter()
        label_s = 0.0
        frames_total = 0
        for task, ps in paths.items():
            steps = correct = switches = 0
            mm: list[float] = []
            deg: list[float] = []
            failed: Counter = Counter()
            for p in ps:
                t1 = time.perf_counter()
                _, q, timings = _label(p)
                label_s += time.perf_counter() - t1
                frames_total += open_demo(p).num_frames
                if isinstance(q, str):
                    failed[q] += 1
                    continue
                stage.update(dict(timings))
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
        # Speed, on a subset: label_demo (without the pixels kept for scoring) against perception alone on
        # the same frames, in this process; then the same subset on one worker process and on two.
        subset = all_paths[:: max(1, len(all_paths) // 16)]
        frames_s, frames, label_only = 0.0, 0, 0.0
        for p in subset:
            s, n = _perception(p)
            frames_s += s
            frames += n
            label_only += _label_only(p)
        n_sub = max(1, len(subset))
        print(
            f"RESULT speed: label_demo {1e3 * label_only / n_sub:.0f} ms a demo ({frames / n_sub:.0f} frames, "
            f"{1e3 * label_only / max(frames, 1):.1f} ms a frame), observe_scene {1e3 * frames_s / max(frames, 1):.1f} "
            f"ms a frame; label_demo / observe_scene on every frame = {label_only / max(frames_s, 1e-9):.2f}x"
        )
        total = sum(stage[k] for k in ("read", "perception", "tracking", "labels", "records"))
        shares = ", ".join(
            f"{k} {stage[k] / max(total, 1e-9):.0%}"
            for k in ("read", "perception", "tracking", "labels", "records")
        )
        print(f"RESULT stages: {shares} (over all {len(all_paths)} demos, {frames_total} frames)")
        with multiprocessing.get_context("spawn").Pool(1) as pool:
            t2 = time.perf_counter()
            pool.map(_label_only, subset)
            one = time.perf_counter() - t2
        with multiprocessing.get_context("spawn").Pool(2) as pool:
            t3 = time.perf_counter()
            pool.map(_label_only, subset)
            two = time.perf_counter() - t3
        print(
            f"RESULT workers: {len(subset)} demos, 1 worker {one:.1f} s, 2 workers {two:.1f} s, "
            f"speed-up {one / max(two, 1e-9):.2f}x"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
