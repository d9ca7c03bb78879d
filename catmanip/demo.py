# SPDX-License-Identifier: BSD-3-Clause
"""The main job, end to end: for each task, generate demonstrations and test scenes, label the demonstrations,
train the methods, evaluate them statically, run them closed loop with the robot, and write a report.

Stages of one task (folder ``OUT/<task>/``):

==========  =====================================================================================
generate    ``demos/`` training demonstrations, ``test/`` test scenes (novel objects)
label       ``labels/``: the automatic labels (:func:`catmanip.labelling.label_folder`)
train       ``models/<method>_s<seed>.pt`` per method and seed (and ``curve/`` for the learning curve)
static      ``static/<method>_s<seed>.json``: pair accuracy, keypose error, task success on the test scenes
executed    ``executed/<method>_s<seed>.jsonl``: one closed-loop trial per test scene
            (:class:`catmanip.closed_loop.ClosedLoop`), written as each ends; a recording and a meshcat
            preview of the first trial of the proposed method
==========  =====================================================================================

Every stage is cached on disk: its ``.stage.json`` holds the key of its inputs (the settings it reads, the
seeds, the catmanip version, the keys of the stages before it) and is written, atomically, only once the
stage has finished. A second run skips the stages whose key matches, an interrupted one resumes (the generate
and label folders pick up where they stopped; a trial file keeps its whole lines), and a stage whose key
changed is recomputed from scratch (``fresh`` recomputes everything). A task whose stage fails is reported
and the other tasks go on.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

from catmanip.exceptions import CatmanipError, InputError
from catmanip.tasks import TASKS

__all__ = ["DemoSettings", "run_demo", "task_pipeline"]

#: The methods of :data:`catmanip.learn.train.METHODS`, the proposed first.
ALL_METHODS = ("proposed", "image_only", "attention", "maxpool", "avgpool")


@dataclass(frozen=True)
class DemoSettings:
    """What the demo runs (every field is in the report's ``settings``).

    Attributes:
        tasks: The tasks.
        methods: The methods trained, evaluated and executed (the proposed first).
        train_demos: Demonstrations generated per task (training objects).
        test_scenes: Test scenes per task (novel objects), half of them with same-category distractors.
        seeds: Training seeds per method.
        epochs: Most training epochs (early stopping ends most runs sooner).
        points: Points per object the DGCNN reads (None: the network's default).
        curve_task: The task whose learning curve is run (proposed method, one seed), or None.
        curve_sizes: Demonstrations of the curve's extra runs (the full size is the main run).
        seed: The base seed of the data (training demos seed, test scenes seed + 1000).
        robot: ``"iiwa14"`` or ``"panda"``.
        record: Record the first closed-loop trial of the proposed method per task (frames and preview).
        grasp: How executed grasps hold: ``"friction"`` (the physical gripper) or ``"weld"``
            (:mod:`catmanip.sim.gripper`). The training demonstrations' hand always holds by weld.
    """

    tasks: tuple[str, ...] = TASKS
    methods: tuple[str, ...] = ("proposed", "image_only")
    train_demos: int = 80
    test_scenes: int = 10
    seeds: int = 1
    epochs: int = 100
    points: int | None = None
    curve_task: str | None = "pour"
    curve_sizes: tuple[int, ...] = (20, 40)
    seed: int = 0
    robot: str = "iiwa14"
    record: bool = True
    grasp: str = "friction"

    @staticmethod
    def quick() -> DemoSettings:
        """The smoke run (minutes): every task, tiny data, few epochs. Its numbers are honest and small."""
        return DemoSettings(
            methods=("proposed", "image_only"), train_demos=4, test_scenes=2, epochs=4, points=64,
            curve_task=None, curve_sizes=(),
        )  # fmt: skip

    @staticmethod
    def paper() -> DemoSettings:
        """The paper's protocol: 80 demonstrations, 20 test scenes, 5 seeds, every method, the curve."""
        return DemoSettings(
            methods=ALL_METHODS, train_demos=80, test_scenes=20, seeds=5, curve_sizes=(5, 10, 20, 40)
        )

    def check(self) -> None:
        """Raises InputError for settings the demo cannot run."""
        from catmanip.learn.train import METHODS

        if not self.tasks or any(t not in TASKS for t in self.tasks):
            raise InputError(f"tasks: expected some of {', '.join(TASKS)}, got {list(self.tasks)}")
        if not self.methods or any(m not in METHODS for m in self.methods):
            raise InputError(f"methods: expected some of {', '.join(METHODS)}, got {list(self.methods)}")
        for name, lo in (("train_demos", 2), ("test_scenes", 1), ("seeds", 1), ("epochs", 1)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < lo:
                raise InputError(f"{name}: expected an integer >= {lo}, got {v!r}")
        if self.robot not in ("iiwa14", "panda"):
            raise InputError(f"robot: expected iiwa14 or panda, got {self.robot!r}")
        if self.grasp not in ("friction", "weld"):
            raise InputError(f"grasp: expected friction or weld, got {self.grasp!r}")
        if any(not 2 <= n < self.train_demos for n in self.curve_sizes):
            raise InputError(
                f"curve_sizes: expected sizes in 2..{self.train_demos - 1}, got {list(self.curve_sizes)}"
            )

    def to_dict(self) -> dict[str, Any]:
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}


# ---------------------------------------------------------------------------------------------- caching


def _version() -> str:
    from catmanip import __version__

    return str(__version__)


def stage_key(name: str, inputs: dict[str, Any]) -> str:
    """The key of a stage: a digest of its name, its inputs and the catmanip version."""
    text = json.dumps({"stage": name, "inputs": inputs, "version": _version()}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _read_meta(path: Path) -> dict[str, Any] | None:
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) and data.get("done") is True else None


def cached(
    meta: Path, key: str, fn: Callable[[], Any], *, clear: Sequence[Path] = (), fresh: bool = False
) -> tuple[Any, float, bool]:
    """``fn()``'s result, from ``meta`` when it holds ``key`` (finished), else computed and recorded.

    A stale or unfinished ``meta`` (another key) clears the paths ``clear`` first, so that nothing of other
    inputs is resumed; an unfinished stage of the same key is resumed by ``fn`` itself.

    Returns:
        (result, seconds it took when computed or when it was first computed, whether it came from the cache)
    """
    from catmanip.io.outputs import write_text_atomic

    old = None if fresh else _read_meta(meta)
    if old is not None and old.get("key") == key:
        return old.get("result"), float(old.get("seconds", 0.0)), True
    try:
        previous = json.loads(meta.read_text()) if meta.exists() else None
    except (OSError, ValueError):
        previous = None
    started = isinstance(previous, dict) and previous.get("key") == key and not fresh
    if not started:
        for p in clear:
            if p.is_dir():
                shutil.rmtree(p)
            elif p.exists():
                p.unlink()
    meta.parent.mkdir(parents=True, exist_ok=True)
    write_text_atomic(meta, json.dumps({"key": key, "done": False}))
    t0 = time.perf_counter()
    result = fn()
    seconds = time.perf_counter() - t0
    write_text_atomic(
        meta, json.dumps({"key": key, "done": True, "seconds": seconds, "result": result}, indent=1)
    )
    return result, seconds, False


# --------------------------------------------------------------------------------------------- one task


@dataclass
class TaskOutcome:
    """What one task's pipeline produced (JSON-ready parts)."""

    task: str
    methods: dict[str, Any] = field(default_factory=dict)
    labelling: dict[str, Any] | None = None
    curve: list[dict[str, Any]] = field(default_factory=list)
    timings_s: dict[str, float] = field(default_factory=dict)
    cached: dict[str, bool] = field(default_factory=dict)
    error: str | None = None
    error_stage: str | None = None
    files: dict[str, str] = field(default_factory=dict)


def _log(task: str, text: str) -> None:
    print(f"[{task}] {text}", flush=True)


class _Bar:
    """A tqdm bar fed by (done, total) callbacks; silent when bars are off (several workers print logs)."""

    def __init__(self, enabled: bool, desc: str, unit: str) -> None:
        self.enabled, self.desc, self.unit = enabled, desc, unit
        self.bar: Any = None

    def __call__(self, done: int, total: int) -> None:
        if not self.enabled:
            return
        if self.bar is None:
            from tqdm import tqdm

            self.bar = tqdm(total=total, desc=self.desc, unit=self.unit, leave=False)
        self.bar.update(done - self.bar.n)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _train_one(
    steps: list[Any], labelling: dict[str, Any], out: Path, *, task: str, method: str, seed: int, demos: int | None,
    settings: DemoSettings,
) -> dict[str, Any]:  # fmt: skip
    from catmanip.labelling.dataset import SCHEMA_VERSION
    from catmanip.learn.networks import NetworkConfig
    from catmanip.learn.train import TrainConfig, save_checkpoint, select_demos, train

    net = NetworkConfig() if settings.points is None else replace(NetworkConfig(), points=settings.points)
    cfg = replace(TrainConfig(), seed=seed, epochs=settings.epochs)
    chosen = select_demos(steps, demos, seed) if demos else list(steps)
    result = train(chosen, net, cfg, method=method)
    save_checkpoint(
        out, result, method=method, task=task, network=net, config=cfg, schema_version=SCHEMA_VERSION,
        labelling=labelling, demos=sorted({s.demo for s in chosen}),
    )  # fmt: skip
    return {"model": out.name, "demos": len({s.demo for s in chosen})}


def _static(model: Path, scenes: list[Any], task: str, method: str) -> dict[str, Any]:
    from catmanip.learn.evaluate import evaluate_policy, summarize
    from catmanip.learn.policy import Policy

    policy = Policy.load(model)
    return summarize(evaluate_policy(policy, scenes), method=method, task=task)


def _read_trials(path: Path) -> list[dict[str, Any]]:
    """The whole lines of a trial file (a line cut by an interruption is dropped)."""
    out: list[dict[str, Any]] = []
    if not path.is_file():
        return out
    for line in path.read_text().splitlines():
        try:
            out.append(json.loads(line))
        except ValueError:
            break
    return out


def _executed(
    model: Path, scene_dirs: list[Path], path: Path, settings: DemoSettings, record_dir: Path | None,
    preview: Path | None, bar: Callable[[int, int], None] | None = None,
) -> dict[str, Any]:  # fmt: skip
    from catmanip.closed_loop import FAILURES, ClosedLoop
    from catmanip.learn.policy import Policy
    from catmanip.robot import load_iiwa14, load_panda

    policy = Policy.load(model)
    robot = load_iiwa14() if settings.robot == "iiwa14" else load_panda()
    loop = ClosedLoop(policy, robot, seed=settings.seed, grasp=settings.grasp)
    done = _read_trials(path)
    with path.open("w") as f:  # rewritten with the whole lines kept
        for t in done:
            f.write(json.dumps(t) + "\n")
    have = {t["scene"] for t in done}
    for k, scene in enumerate(scene_dirs):
        if scene.name in have:
            continue
        writer = None
        if k == 0 and record_dir is not None:
            from catmanip.io.recording import RecordingWriter, open_recording

            if record_dir.exists():
                shutil.rmtree(record_dir)
            writer = RecordingWriter(record_dir, open_recording(scene).intrinsics, option="record")
        trial = loop.run(scene, writer=writer)
        if writer is not None:
            if trial.num_frames:
                from catmanip.io.camera import write_camera_json

                write_camera_json(writer.partial / "camera.json", writer.intrinsics, trial.T_world_camera)
                writer.close()
            else:
                writer.discard()
        if k == 0 and preview is not None and trial.plan is not None and trial.observation is not None:
            _write_preview(trial, robot, preview)
        with path.open("a") as f:
            f.write(json.dumps(trial.to_dict()) + "\n")
        done.append(trial.to_dict())
        if bar is not None:
            bar(len(done), len(scene_dirs))
    if isinstance(bar, _Bar):
        bar.close()
    counts: dict[str, int] = {}
    for t in done:
        if t["failure"]:
            counts[t["failure"]] = counts.get(t["failure"], 0) + 1
    order = {r: i for i, r in enumerate(FAILURES)}
    totals = sorted(float(t["total_s"]) for t in done if t["failure"] is None or t.get("timings_s"))
    return {
        "successes": sum(1 for t in done if t["success"]),
        "trials": len(done),
        "retried": sum(1 for t in done if t.get("retried")),
        "failures": dict(sorted(counts.items(), key=lambda kv: order.get(kv[0], 99))),
        "median_trial_s": totals[len(totals) // 2] if totals else None,
    }


def _write_preview(trial: Any, robot: Any, path: Path) -> None:
    from catmanip.io.outputs import write_text_atomic
    from catmanip.viz.plan_preview import show_plan

    with show_plan(trial.plan, trial.observation, trial.T_world_camera, robot) as pv:
        write_text_atomic(path, pv.static_html())


def task_pipeline(
    out: str | Path,
    task: str,
    settings: DemoSettings,
    fresh: bool = False,
    threads: int = 1,
    bars: bool = False,
) -> dict[str, Any]:
    """Runs every stage of one task into ``OUT/<task>`` (see the module docstring); never raises for a
    failing stage: the outcome says which stage failed and why."""
    import torch

    from catmanip.sim.gl import select_gl_backend

    if threads > 0:
        torch.set_num_threads(threads)
    root = Path(out) / task
    res = TaskOutcome(task)
    stage = "generate"
    try:
        select_gl_backend()  # frames are rendered: choose the offscreen GL before MuJoCo loads one
        res = _task_stages(root, task, settings, fresh, res, bars)
    except (CatmanipError, OSError) as err:
        res.error = f"{type(err).__name__}: {err}"
        res.error_stage = res.error_stage or stage
        _log(task, f"FAILED at {res.error_stage}: {res.error}")
    except Exception as err:  # a bug: reported with its place, the other tasks go on
        import traceback

        where = traceback.extract_tb(err.__traceback__)[-1]
        res.error = f"internal error {type(err).__name__}: {err} ({Path(where.filename).name}:{where.lineno}; please report it)"
        res.error_stage = res.error_stage or stage
        _log(task, f"FAILED at {res.error_stage}: {res.error}")
    return asdict(res)


def _task_stages(
    root: Path, task: str, s: DemoSettings, fresh: bool, res: TaskOutcome, bars: bool = False
) -> TaskOutcome:
    from catmanip.labelling.batch import label_folder
    from catmanip.labelling.types import LabellingParams
    from catmanip.learn.evaluate import load_test_scenes, scene_dirs
    from catmanip.sim.generate import generate_dataset

    def timed(name: str, seconds: float, was_cached: bool) -> None:
        res.timings_s[name] = res.timings_s.get(name, 0.0) + seconds
        res.cached[name] = res.cached.get(name, True) and was_cached

    # generate
    res.error_stage = "generate"
    gen_inputs = {"task": task, "demos": s.train_demos, "tests": s.test_scenes, "seed": s.seed}
    gen_key = stage_key("generate", gen_inputs)

    def generate() -> dict[str, Any]:
        _log(task, f"generate {s.train_demos} demonstrations and {s.test_scenes} test scenes")
        bar = _Bar(bars, f"{task}: generate demos", "demo")
        tr = generate_dataset(task, "train", s.train_demos, s.seed, root / "demos", progress=bar)
        bar.close()
        bar = _Bar(bars, f"{task}: generate test scenes", "scene")
        te = generate_dataset(task, "test", s.test_scenes, s.seed + 1000, root / "test", progress=bar)
        bar.close()
        return {"train_ok": sum(1 for r in tr if r.ok), "test_ok": sum(1 for r in te if r.ok)}

    _gen, sec, hit = cached(
        root / ".generate.json", gen_key, generate, clear=[root / "demos", root / "test"], fresh=fresh
    )
    timed("generate", sec, hit)

    # label
    res.error_stage = "label"
    label_key = stage_key("label", {"after": gen_key})

    def label() -> dict[str, Any]:
        _log(task, "label the demonstrations")
        bar = _Bar(bars, f"{task}: label", "demo")
        b = label_folder(root / "demos", root / "labels", task=task, progress=bar)
        bar.close()
        labelled = sum(1 for d in b.demos if getattr(d, "status", "") in ("labelled", "kept"))
        return {"demos": len(b.demos), "labelled": labelled, "quality": _jsonable(b.quality)}

    lab, sec, hit = cached(root / ".label.json", label_key, label, clear=[root / "labels"], fresh=fresh)
    timed("label", sec, hit)
    res.labelling = lab
    from catmanip.cli.train import dataset_steps

    steps, labelling = dataset_steps(str(root / "labels"))
    scenes_dirs = scene_dirs(root / "test")
    scenes, _ = load_test_scenes(scenes_dirs, LabellingParams.from_fingerprint(labelling))

    for method in s.methods:
        entry: dict[str, Any] = {"seeds": []}
        for seed in range(s.seeds):
            tag = f"{method}_s{seed}"
            res.error_stage = f"train {tag}"
            model = root / "models" / f"{tag}.pt"
            tkey = stage_key(
                "train",
                {"after": label_key, "method": method, "seed": seed, "epochs": s.epochs, "points": s.points},
            )

            def do_train(method: str = method, seed: int = seed, model: Path = model) -> dict[str, Any]:
                _log(task, f"train {method} (seed {seed})")
                model.parent.mkdir(parents=True, exist_ok=True)
                return _train_one(
                    steps, labelling, model, task=task, method=method, seed=seed, demos=None, settings=s
                )

            _, sec, hit = cached(root / "models" / f".{tag}.json", tkey, do_train, clear=[model], fresh=fresh)
            timed("train", sec, hit)
            res.error_stage = f"static {tag}"
            skey = stage_key("static", {"after": tkey})

            def do_static(model: Path = model, method: str = method) -> dict[str, Any]:
                _log(task, f"evaluate {method} statically on {len(scenes)} test scenes")
                return _static(model, scenes, task, method)

            static, sec, hit = cached(root / "static" / f".{tag}.json", skey, do_static, fresh=fresh)
            timed("static", sec, hit)
            res.error_stage = f"executed {tag}"
            ekey = stage_key(
                "executed", {"after": tkey, "robot": s.robot, "record": s.record, "grasp": s.grasp}
            )
            record = (
                root / "executed" / "record" if (s.record and method == s.methods[0] and seed == 0) else None
            )
            preview = root / "executed" / "preview.html" if record is not None else None

            def do_exec(
                model: Path = model,
                tag: str = tag,
                record: Path | None = record,
                preview: Path | None = preview,
            ) -> dict[str, Any]:
                _log(task, f"run {tag} closed loop on {len(scenes_dirs)} test scenes")
                (root / "executed").mkdir(parents=True, exist_ok=True)
                return _executed(
                    model, scenes_dirs, root / "executed" / f"{tag}.jsonl", s, record, preview,
                    _Bar(bars, f"{task}: closed loop {tag}", "trial"),
                )  # fmt: skip

            executed, sec, hit = cached(
                root / "executed" / f".{tag}.json",
                ekey,
                do_exec,
                clear=[root / "executed" / f"{tag}.jsonl"],
                fresh=fresh,
            )
            timed("executed", sec, hit)
            static_small = {
                "pair_accuracy": _both_pairs(static),
                "pair_accuracy_steps": static["pair_accuracy"],
                "task_success": static["task_success"],
                "keypose_error_mm": static["keypose_error_mm"],
                "errors_mm": [
                    [r[f"step{k}"]["keypose_error_mm"] for k in (1, 2)] for r in static["per_scene"]
                ],
            }
            entry["seeds"].append({"seed": seed, "static": static_small, "executed": executed})
        res.methods[method] = _merge_seeds(entry["seeds"])
        _log(
            task,
            f"{method}: static success {res.methods[method]['static']['task_success']:.2f}, executed {res.methods[method]['executed']['successes']}/{res.methods[method]['executed']['trials']}",
        )

    if s.curve_task == task and "proposed" in s.methods and s.curve_sizes:
        for n in s.curve_sizes:
            tag = f"proposed_n{n}"
            res.error_stage = f"curve {tag}"
            model = root / "curve" / f"{tag}.pt"
            ckey = stage_key("curve", {"after": label_key, "n": n, "epochs": s.epochs, "points": s.points})

            def do_curve(n: int = n, model: Path = model) -> dict[str, Any]:
                _log(task, f"learning curve: proposed on {n} demonstrations")
                model.parent.mkdir(parents=True, exist_ok=True)
                _train_one(steps, labelling, model, task=task, method="proposed", seed=0, demos=n, settings=s)
                st = _static(model, scenes, task, "proposed")
                return {"demos": n, "task_success": st["task_success"], "pair_accuracy": _both_pairs(st)}

            point, sec, hit = cached(
                root / "curve" / f".{tag}.json", ckey, do_curve, clear=[model], fresh=fresh
            )
            timed("curve", sec, hit)
            res.curve.append(point)
        full = res.methods["proposed"]["static"]
        res.curve.append(
            {
                "demos": s.train_demos,
                "task_success": full["task_success"],
                "pair_accuracy": full["pair_accuracy"],
            }
        )
    res.error_stage = None
    if (root / "executed" / "preview.html").is_file():
        res.files["preview"] = f"{task}/executed/preview.html"
    if (root / "executed" / "record").is_dir():
        res.files["record"] = f"{task}/executed/record"
    res.files["demo"] = f"{task}/demos"
    return res


def _jsonable(value: Any) -> Any:
    return json.loads(json.dumps(value, default=str)) if value is not None else None


def _both_pairs(summary: dict[str, Any]) -> float | None:
    rows = summary.get("per_scene", [])
    if not rows:
        return None
    return float(
        sum(1 for r in rows if r["step1"]["pair_correct"] and r["step2"]["pair_correct"]) / len(rows)
    )


def _merge_seeds(seeds: list[dict[str, Any]]) -> dict[str, Any]:
    """One method's figures over its seeds: static means, executed sums."""
    import numpy as np

    def mean(values: list[float | None]) -> float | None:
        v = [x for x in values if x is not None]
        return float(np.mean(v)) if v else None

    failures: dict[str, int] = {}
    for s in seeds:
        for k, v in s["executed"]["failures"].items():
            failures[k] = failures.get(k, 0) + v
    medians = [s["executed"]["median_trial_s"] for s in seeds if s["executed"]["median_trial_s"] is not None]
    return {
        "static": {
            "pair_accuracy": mean([s["static"]["pair_accuracy"] for s in seeds]),
            "task_success": mean([s["static"]["task_success"] for s in seeds]),
            "task_success_std": float(np.std([s["static"]["task_success"] or 0.0 for s in seeds])),
            "keypose_error_mm": seeds[0]["static"]["keypose_error_mm"],
            "errors_mm": [e for s in seeds for e in s["static"]["errors_mm"]],
        },
        "executed": {
            "successes": sum(s["executed"]["successes"] for s in seeds),
            "trials": sum(s["executed"]["trials"] for s in seeds),
            "retried": sum(s["executed"].get("retried", 0) for s in seeds),
            "failures": failures,
            "median_trial_s": float(np.median(medians)) if medians else None,
        },
        "seeds": len(seeds),
    }


# ------------------------------------------------------------------------------------------------- all


def run_demo(
    out: str | Path, settings: DemoSettings, *, workers: int = 1, fresh: bool = False
) -> dict[str, Any]:
    """Runs every task's pipeline (``workers`` tasks at a time, one torch thread each when more than one)
    and writes the report (:mod:`catmanip.report`). Returns the report's JSON."""
    from catmanip._pool import results_as_finished
    from catmanip.report import write_report

    settings.check()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    threads = 1 if workers > 1 else max(1, min(2, os.cpu_count() or 1))
    bars = workers == 1 and sys.stderr.isatty()  # one process: a bar per stage; several: their log lines
    jobs = [(str(out), t, settings, fresh, threads, bars) for t in settings.tasks]
    outcomes: dict[str, dict[str, Any]] = {}
    with results_as_finished(task_pipeline, jobs, workers) as results:
        for r in results:
            outcomes[r["task"]] = r
    wall = time.perf_counter() - t0
    ordered = [outcomes[t] for t in settings.tasks]
    return write_report(out, ordered, settings.to_dict(), wall_s=wall)
