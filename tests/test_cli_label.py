# SPDX-License-Identifier: BSD-3-Clause
"""catmanip.labelling.batch and ``catmanip label``: which demos a folder holds, the checks before any work,
the dataset folder a run writes (skips recorded with their reasons, the index after every demo, the quality
report), running again (kept, relabelled when the settings changed, resumed after Ctrl-C, --overwrite), the
worker pool, and the exit statuses (0 when a demo was labelled, 1 when none could be, 2 for bad input)."""

from __future__ import annotations

import importlib.util
import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from catmanip.exceptions import DataFileError, InputError, OutputError
from catmanip.io import (
    DEFAULT_INTRINSICS,
    RecordingWriter,
    write_camera_json,
    write_color_png,
    write_depth_png,
)
from catmanip.labelling import LabellingParams, open_demo, read_dataset
from catmanip.labelling import dataset as ds
from catmanip.labelling.batch import (
    BatchResult,
    DemoResult,
    dataset_progress,
    find_demos,
    label_folder,
    quality_report,
    quality_table,
    reason_kind,
    summary_table,
)
from catmanip.testing.labels import random_demo_labels

needs_labeller = pytest.mark.skipif(
    importlib.util.find_spec("catmanip.labelling.labeller") is None
    or importlib.util.find_spec("catmanip.labelling.quality") is None,
    reason="catmanip.labelling.label_demo has not landed yet",
)


def catmanip(*args: object, cwd: Path | None = None) -> subprocess.CompletedProcess:
    """``python -m catmanip ARGS`` in a subprocess."""
    return subprocess.run(
        [sys.executable, "-m", "catmanip", *map(str, args)],
        capture_output=True,
        text=True,
        check=False,
        cwd=cwd,
        timeout=600,
    )


def one_line_error(proc: subprocess.CompletedProcess, code: int, *names: object) -> str:
    """Checks the exit status and one line on stderr without a traceback naming each of ``names``."""
    assert "Traceback" not in proc.stderr, proc.stderr
    lines = proc.stderr.splitlines()
    assert len(lines) == 1, f"expected one line on stderr, got {len(lines)}:\n{proc.stderr}"
    assert proc.returncode == code, f"exit {proc.returncode}, expected {code}: {proc.stderr}"
    for name in names:
        assert str(name) in lines[0], f"{name!r} not named in: {lines[0]}"
    return lines[0]


def _tiny_recording(path: Path, frames: int = 2) -> Path:
    """A recording of blank 640x480 frames: a demo folder by its layout (what finding demos looks at)."""
    with RecordingWriter(path, DEFAULT_INTRINSICS) as w:
        for _ in range(frames):
            w.add_frame(np.zeros((480, 640, 3), np.uint8), np.full((480, 640), 1.0))
    return path


def _generate_index(folder: Path, task: str, names: list[str], split: str = "train", ok=None) -> None:
    items = [
        {"name": n, "ok": True if ok is None else ok[i], "message": "", "success": True}
        for i, n in enumerate(names)
    ]
    index = {"task": task, "split": split, "count": len(names), "seed": 0, "noise": True, "items": items}
    (folder / "index.json").write_text(json.dumps(index))


# -------------------------------------------------------------------------------------------- finding demos


def test_find_demos_in_a_generate_dataset(tmp_path):
    root = tmp_path / "pour"
    for n in ("demo_0000", "demo_0001", "demo_0002"):
        _tiny_recording(root / n)
    _generate_index(
        root, "pour", ["demo_0000", "demo_0001", "demo_0002", "demo_0003"], ok=[True, False, True, True]
    )
    demos, ignored = find_demos(root)
    assert [(d.name, d.path, d.task) for d in demos] == [
        ("demo_0000", root / "demo_0000", "pour"),
        ("demo_0002", root / "demo_0002", "pour"),
    ]
    assert ignored == [
        "demo_0001 (not written by catmanip generate)",
        "demo_0003 (not written by catmanip generate)",
    ]
    assert [d.task for d in find_demos(root, "pour")[0]] == ["pour", "pour"]
    with pytest.raises(InputError, match="holds demonstrations of 'pour'"):
        find_demos(root, "paint")
    with pytest.raises(InputError, match="task: expected one of"):
        find_demos(root, "juggle")
    _generate_index(root, "pour", ["demo_0000"], split="test")
    with pytest.raises(DataFileError, match="holds test scenes"):
        find_demos(root)


def test_find_demos_single_folder_and_folder_of_demos(tmp_path):
    one = _tiny_recording(tmp_path / "take_1")
    assert [(d.name, d.task) for d in find_demos(one, "paint")[0]] == [("take_1", "paint")]
    root = tmp_path / "mine"
    _tiny_recording(root / "take_10")
    _tiny_recording(root / "take_9")
    (root / "pairs").mkdir()
    write_camera_json(root / "pairs" / "camera.json", DEFAULT_INTRINSICS)
    write_color_png(root / "pairs" / "a.color.png", np.zeros((480, 640, 3), np.uint8))
    write_depth_png(root / "pairs" / "a.depth.png", np.zeros((480, 640), np.uint16))
    (root / "plots").mkdir()
    (root / ".cache").mkdir()
    (root / "notes.txt").write_text("x")
    demos, ignored = find_demos(root)
    assert [(d.name, d.task) for d in demos] == [("pairs", None), ("take_9", None), ("take_10", None)]
    assert ignored == ["plots (not a demonstration)"]


def test_find_demos_in_a_folder_of_generate_datasets(tmp_path):
    root = tmp_path / "all"
    for task in ("pour", "paint"):
        _tiny_recording(root / task / "demo_0000")
        _generate_index(root / task, task, ["demo_0000"])
    demos, _ = find_demos(root)
    assert [(d.name, d.task) for d in demos] == [("paint/demo_0000", "paint"), ("pour/demo_0000", "pour")]


def test_find_demos_refuses_what_holds_none(tmp_path):
    with pytest.raises(DataFileError, match=r"DEMOS_DIR: .* does not exist"):
        find_demos(tmp_path / "missing")
    (tmp_path / "file").write_text("x")
    with pytest.raises(DataFileError, match="is a file"):
        find_demos(tmp_path / "file")
    (tmp_path / "empty").mkdir()
    with pytest.raises(DataFileError, match=r"no demonstrations to label.*is empty"):
        find_demos(tmp_path / "empty")
    (tmp_path / "stuff" / "plots").mkdir(parents=True)
    (tmp_path / "stuff" / "a.txt").write_text("x")
    with pytest.raises(
        DataFileError, match=r"no demonstrations to label.*recording folder.*found a.txt, plots/"
    ):
        find_demos(tmp_path / "stuff")


# ------------------------------------------------------------------------------------------------ reports


def test_reason_kind_counts_reasons_not_demos():
    assert reason_kind(
        "demo 'demo_0003', frame 12: no support plane in view (PerceptionError: 40 inliers)"
    ) == ("no support plane in view")
    assert reason_kind(
        "demo 'd', frame 3 ('000003.png'): unreadable frame (depth image '/x/y.png' is ...)"
    ) == ("unreadable frame")
    assert (
        reason_kind("demo 'demo_0001': expected at least 3 frames, got 2")
        == "expected at least N frames, got N"
    )
    assert reason_kind("demo '/a/b' is not a demonstration: expected a recording") == "is not a demonstration"
    assert reason_kind(
        "demo 'x', frame 2: the tracker lost the tool (track 5) after the grasp; no held pose"
    ) == ("the tracker lost the tool")


def _entry(name, task, quality, status="labelled", **kw):
    return ds.demo_entry(
        name, task=task, status=status, steps=2 if status == "labelled" else 0, quality=quality, **kw
    )


def test_quality_report_aggregates_per_task():
    q = lambda pairs, mm, deg, sw: {  # noqa: E731
        "pair_correct": pairs,
        "keypose_error_mm": mm,
        "keypose_error_deg": deg,
        "id_switches": sw,
    }
    entries = [
        _entry("d0", "pour", q([True, True], [1.0, 2.0], [0.5, 1.0], 0)),
        _entry("d1", "pour", q([True, False], [3.0, None], [1.5, None], 2)),
        _entry("d2", "pour", q([True, True], [4.0, 10.0], [2.0, 9.0], 1)),
        _entry("d3", None, q([False, False], [None, None], [None, None], 0)),
        _entry("d4", "paint", None),  # no truth: not in the report
        _entry("d5", "paint", None, quality_error="demo 'd5': camera.json has no T_world_camera"),
        _entry("d6", "pour", None, status="skipped", reason="demo 'd6', frame 4: no moving object"),
    ]
    report = quality_report(entries)
    assert report is not None
    pour = report["tasks"]["pour"]
    assert (pour["demos"], pour["steps"], pour["pair_accuracy"], pour["id_switches"]) == (
        3,
        6,
        round(5 / 6, 4),
        3,
    )
    mm = [1.0, 2.0, 3.0, 4.0, 10.0]
    assert pour["keypose_error_mm"] == {"median": 3.0, "p95": round(float(np.percentile(mm, 95)), 3)}
    assert pour["keypose_error_mm"]["p95"] == 8.8
    assert pour["keypose_error_deg"] == {
        "median": 1.5,
        "p95": round(float(np.percentile([0.5, 1, 1.5, 2, 9], 95)), 3),
    }
    unknown = report["tasks"]["unknown"]
    assert unknown["pair_accuracy"] == 0.0 and unknown["keypose_error_mm"] == {"median": None, "p95": None}
    assert sorted(report["tasks"]) == ["pour", "unknown"]
    assert report["skipped"] == [{"demo": "d6", "reason": "demo 'd6', frame 4: no moving object"}]
    assert report["unevaluated"] == [{"demo": "d5", "reason": "demo 'd5': camera.json has no T_world_camera"}]
    json.dumps(report, allow_nan=False)
    table = quality_table(report)
    assert "pour" in table and "0.833" in table and "3.0 / 8.8" in table and "unknown" in table
    assert quality_report([_entry("d4", "paint", None)]) is None


def test_summary_table_counts_skips_by_reason():
    result = BatchResult(
        out=Path("labels"),
        demos=(
            DemoResult("a", "labelled", "pour", 2, 40),
            DemoResult("b", "kept", "pour", 2, 40),
            DemoResult("c", "labelled", None, 2, 40),
            DemoResult("d", "skipped", "pour", reason="demo 'd', frame 3: no moving object (nothing moved)"),
            DemoResult("e", "skipped", "pour", reason="demo 'e', frame 9: no moving object (nothing moved)"),
            DemoResult(
                "f", "skipped", "pour", reason="demo 'f', frame 0 ('000000.png'): unreadable frame (x)"
            ),
        ),
        ignored=("plots (not a demonstration)",),
        removed=("old",),
    )
    text = summary_table(result)
    assert text.splitlines()[0] == "labels: 3 of 6 demos labelled (1 kept from an earlier run), 3 skipped"
    assert "      2  no moving object" in text and "      1  unreadable frame" in text
    assert text.index("no moving object") < text.index("unreadable frame")
    assert any(line.split() == ["pour", "2", "4"] for line in text.splitlines())
    assert any(line.split() == ["unknown", "1", "2"] for line in text.splitlines())
    assert "ignored 1: plots" in text and "removed 1 demos labelled with other settings" in text
    assert result.labelled == 3 and len(result.skipped) == 3


# --------------------------------------------------------------------------------- checks before any work


def test_label_folder_checks_before_touching_out(tmp_path):
    demo = _tiny_recording(tmp_path / "demo")
    out = tmp_path / "out"
    for kwargs, error, what in [
        ({"workers": 0}, InputError, "workers"),
        ({"workers": True}, InputError, "workers"),
        ({"params": {"points": 5}}, InputError, "params"),
        ({"task": "juggle"}, InputError, "task"),
        ({"overwrite": "yes"}, InputError, "overwrite"),
    ]:
        with pytest.raises(error, match=what):
            label_folder(demo, out, **kwargs)
    with pytest.raises(DataFileError, match="DEMOS_DIR"):
        label_folder(tmp_path / "missing", out)
    assert not out.exists()
    user = tmp_path / "user"
    user.mkdir()
    (user / "thesis.tex").write_text("x")
    with pytest.raises(OutputError, match="catmanip did not write"):
        label_folder(demo, user, overwrite=True)
    with pytest.raises(OutputError, match="catmanip did not write"):
        label_folder(demo, demo)  # a recording is not a dataset
    gen = tmp_path / "gen"
    _tiny_recording(gen / "demo_0000")
    _generate_index(gen, "pour", ["demo_0000"])
    with pytest.raises(OutputError, match="dataset of demonstrations or scenes"):
        label_folder(gen, gen)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["demo", "gen", "user"]
    assert sorted(p.name for p in user.iterdir()) == ["thesis.tex"]


# ------------------------------------------------------------------------------ runs with the real labeller


@pytest.fixture(scope="module")
def demos(tmp_path_factory) -> Path:
    """Two generated pour demonstrations; the second has a truncated depth frame (5), so it is skipped."""
    root = tmp_path_factory.mktemp("label") / "demos"
    proc = catmanip(
        "generate",
        "--task",
        "pour",
        "--split",
        "train",
        "--count",
        "2",
        "--seed",
        "5",
        "--out",
        root,
        "--quiet",
    )
    assert proc.returncode == 0, proc.stderr
    depth = root / "demo_0001" / "depth" / "000005.png"
    data = depth.read_bytes()
    depth.write_bytes(data[: len(data) // 2])
    return root


@pytest.fixture(scope="module")
def labelled(demos, tmp_path_factory) -> tuple[Path, BatchResult]:
    """``label_folder(demos, labels)``: the dataset and the result (demo_0000 labelled, demo_0001 skipped)."""
    out = tmp_path_factory.mktemp("labelled") / "labels"
    return out, label_folder(demos, out)


def _copy(labelled, tmp_path: Path) -> Path:
    out = tmp_path / "labels"
    shutil.copytree(labelled[0], out)
    return out


@needs_labeller
def test_label_folder_labels_a_generate_dataset_and_skips_the_broken_demo(demos, labelled):
    out, result = labelled
    assert sorted(p.name for p in out.iterdir()) == ["demo_0000.npz", "index.json", "label_quality.json"]
    index = ds.read_index(out)
    assert index["complete"] is True and index["params"] == LabellingParams().fingerprint()
    e0, e1 = index["demos"]
    assert (e0["demo"], e0["status"], e0["task"], e0["steps"], e0["frames"]) == (
        "demo_0000",
        "labelled",
        "pour",
        2,
        50,
    )
    assert e0["source"] == str((demos / "demo_0000").absolute()) and isinstance(e0["quality"], dict)
    assert (e1["demo"], e1["status"], e1["file"]) == ("demo_0001", "skipped", "demo_0001.npz")
    assert "demo 'demo_0001'" in e1["reason"] and "frame 5" in e1["reason"] and "000005.png" in e1["reason"]
    assert [(d.name, d.status, d.steps) for d in result.demos] == [
        ("demo_0000", "labelled", 2),
        ("demo_0001", "skipped", 0),
    ]
    assert result.labelled == 1 and result.skipped[0].reason == e1["reason"]
    steps = read_dataset(out)
    assert [(s.demo, s.task, s.step) for s in steps] == [("demo_0000", "pour", 1), ("demo_0000", "pour", 2)]
    assert all(o.points.shape == (1024, 3) and o.crop.shape == (64, 64, 3) for s in steps for o in s.objects)
    assert steps[0].frame == 0 and steps[1].frame == e0["grasp_frame"]  # step 2 starts at the grasp
    # The report: per task, from the demo's comparison with its truth; the skip listed with its reason.
    report = json.loads((out / "label_quality.json").read_text())
    assert report == result.quality
    pour = report["tasks"]["pour"]
    assert (pour["demos"], pour["steps"]) == (1, 2)
    assert set(pour) >= {"pair_accuracy", "keypose_error_mm", "keypose_error_deg", "id_switches"}
    assert 0.0 <= pour["pair_accuracy"] <= 1.0 and pour["id_switches"] >= 0
    for key in ("keypose_error_mm", "keypose_error_deg"):
        m, p = pour[key]["median"], pour[key]["p95"]
        assert (m is None and p is None) or 0.0 <= m <= p
    assert report["skipped"] == [{"demo": "demo_0001", "reason": e1["reason"]}]
    text = summary_table(result)
    assert text.startswith(f"{out}: 1 of 2 demos labelled, 1 skipped") and "      1  unreadable frame" in text
    assert any(line.split() == ["pour", "1", "2"] for line in text.splitlines())
    assert dataset_progress(out) == (2, 2)


@needs_labeller
def test_a_second_run_keeps_what_was_labelled_with_the_same_settings(demos, labelled, tmp_path):
    out = _copy(labelled, tmp_path)
    before = (out / "demo_0000.npz").read_bytes()
    mtime = (out / "demo_0000.npz").stat().st_mtime_ns
    result = label_folder(demos, out)
    assert [d.status for d in result.demos] == ["kept", "skipped"]
    assert "1 of 2 demos labelled (1 kept from an earlier run), 1 skipped" in summary_table(result)
    assert (out / "demo_0000.npz").read_bytes() == before and (
        out / "demo_0000.npz"
    ).stat().st_mtime_ns == mtime
    assert ds.read_index(out)["demos"] == ds.read_index(labelled[0])["demos"]
    assert (out / "label_quality.json").read_text() == (labelled[0] / "label_quality.json").read_text()


@needs_labeller
def test_overwrite_replaces_only_what_label_wrote(demos, labelled, tmp_path):
    out = _copy(labelled, tmp_path)
    (out / "my_notes.txt").write_text("the user's")
    index = ds.read_index(out)
    index["demos"].append(ds.demo_entry("demo_9999", status="skipped", reason="an old run"))
    ds.write_index(out, index)
    result = label_folder(demos, out, overwrite=True)
    assert [d.status for d in result.demos] == ["labelled", "skipped"]  # nothing kept: labelled again
    assert [e["demo"] for e in ds.read_index(out)["demos"]] == ["demo_0000", "demo_0001"]
    assert (out / "my_notes.txt").read_text() == "the user's"
    assert (out / "demo_0000.npz").read_bytes() == (labelled[0] / "demo_0000.npz").read_bytes()


@needs_labeller
def test_a_changed_npz_is_labelled_again_to_the_same_bytes(demos, labelled, tmp_path):
    out = _copy(labelled, tmp_path)
    before = (out / "demo_0000.npz").read_bytes()
    (out / "demo_0000.npz").write_bytes(before[:100])
    result = label_folder(demos, out, progress=None)
    assert [d.status for d in result.demos] == ["labelled", "skipped"]
    assert (out / "demo_0000.npz").read_bytes() == before


@needs_labeller
def test_other_settings_label_everything_again(demos, labelled, tmp_path):
    out = _copy(labelled, tmp_path)
    ds.write_demo(
        out, random_demo_labels("other"), LabellingParams(), name="other"
    )  # a demo of another folder
    one = tmp_path / "one"
    one.mkdir()
    shutil.copytree(demos / "demo_0000", one / "demo_0000")
    result = label_folder(one, out, params=LabellingParams(points=256), task="pour")
    assert [(d.name, d.status) for d in result.demos] == [("demo_0000", "labelled")]
    # The labelled demo of the old settings that this run does not name is removed; a skipped entry stays.
    assert result.removed == ("other",) and not (out / "other.npz").exists()
    index = ds.read_index(out)
    assert [(e["demo"], e["status"]) for e in index["demos"]] == [
        ("demo_0000", "labelled"),
        ("demo_0001", "skipped"),
    ]
    assert index["params"]["points"] == 256 and index["demos"][0]["settings"] == index["settings"]
    steps = read_dataset(out)
    assert len(steps) == 2 and all(o.points.shape == (256, 3) for s in steps for o in s.objects)
    assert "removed 1 demos labelled with other settings" in summary_table(result)


@needs_labeller
def test_interrupted_run_keeps_the_index_and_resumes(demos, labelled, tmp_path):
    out = tmp_path / "labels"

    def stop(done: int, total: int) -> None:
        if done == 1:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        label_folder(demos, out, progress=stop)
    index = ds.read_index(out)
    assert index["complete"] is False
    assert [(e["demo"], e["status"]) for e in index["demos"]] == [
        ("demo_0000", "labelled"),
        ("demo_0001", "pending"),
    ]
    assert dataset_progress(out) == (1, 2)
    with pytest.raises(DataFileError, match="stopped before the end"):
        read_dataset(out)
    assert len(read_dataset(out, allow_unfinished=True)) == 2
    assert not any(p.name.endswith(".tmp") for p in out.iterdir())
    result = label_folder(demos, out)
    assert [d.status for d in result.demos] == ["kept", "skipped"]
    assert ds.read_index(out)["demos"] == ds.read_index(labelled[0])["demos"]
    assert (out / "demo_0000.npz").read_bytes() == (labelled[0] / "demo_0000.npz").read_bytes()


@needs_labeller
@pytest.mark.slow  # two worker processes start
def test_workers_give_the_same_dataset(demos, labelled, tmp_path):
    out = tmp_path / "labels"
    result = label_folder(demos, out, workers=2)
    assert [d.status for d in result.demos] == ["labelled", "skipped"]
    assert ds.read_index(out)["demos"] == ds.read_index(labelled[0])["demos"]
    assert (out / "demo_0000.npz").read_bytes() == (labelled[0] / "demo_0000.npz").read_bytes()
    assert (out / "label_quality.json").read_text() == (labelled[0] / "label_quality.json").read_text()


@needs_labeller
def test_truth_only_adds_the_report_the_records_are_the_same(demos, labelled, tmp_path):
    # Labels come from colour, depth and intrinsics: without truth.json and masks/, the same records.
    plain = tmp_path / "plain" / "demo_0000"
    shutil.copytree(demos / "demo_0000", plain, ignore=shutil.ignore_patterns("truth.json", "masks"))
    out = tmp_path / "labels"
    result = label_folder(plain.parent, out, task="pour")
    assert [d.status for d in result.demos] == ["labelled"] and result.quality is None
    assert result.demos[0].quality is None and not (out / "label_quality.json").exists()
    assert (out / "demo_0000.npz").read_bytes() == (labelled[0] / "demo_0000.npz").read_bytes()


@needs_labeller
@pytest.mark.slow  # two more demos labelled
def test_png_pairs_and_pcds_label_as_their_recording(demos, labelled, tmp_path):
    from catmanip.io import read_color_png, read_depth_png, write_pcd
    from catmanip.perception import depth_to_cloud

    src = open_demo(demos / "demo_0000")
    root = tmp_path / "real"
    pairs, pcds = root / "pairs", root / "pcds"
    pairs.mkdir(parents=True)
    pcds.mkdir()
    write_camera_json(pairs / "camera.json", src.intrinsics)
    for i, (color_path, depth_path) in enumerate(src.frame_files):
        color, depth = read_color_png(color_path), read_depth_png(depth_path)
        write_color_png(pairs / f"frame-{i}.color.png", color)
        write_depth_png(pairs / f"frame-{i}.depth.png", depth)
        write_pcd(pcds / f"cloud_{i}.pcd", depth_to_cloud(depth, src.intrinsics), color)
    out = tmp_path / "labels"
    result = label_folder(root, out, task="pour")
    assert [(d.name, d.status) for d in result.demos] == [("pairs", "labelled"), ("pcds", "labelled")]
    reference = ds.read_demo(labelled[0] / "demo_0000.npz")
    for name in ("pairs", "pcds"):
        steps = ds.read_demo(out / f"{name}.npz")
        for a, b in zip(steps, reference, strict=True):
            assert (a.frame, a.key_frame, a.tool, a.target, a.hand) == (
                b.frame,
                b.key_frame,
                b.tool,
                b.target,
                b.hand,
            )
            assert np.array_equal(a.T_target_tool, b.T_target_tool)
            for p, q in zip(a.objects, b.objects, strict=True):
                assert np.array_equal(p.points, q.points) and np.array_equal(p.crop, q.crop)


# ------------------------------------------------------------------------------------------ the command line


def _main(args: list[object], capsys) -> subprocess.CompletedProcess:
    """``catmanip ARGS`` in this process (``catmanip.cli.main``), as a finished process."""
    from catmanip.cli import main

    try:
        code = main([str(a) for a in args])
    except SystemExit as exit_:  # argparse's usage errors
        code = int(exit_.code or 0)
    out, err = capsys.readouterr()
    return subprocess.CompletedProcess(args, code, out, err)


def test_cli_refuses_bad_input_in_one_line_and_writes_nothing(tmp_path, capsys):
    demo = _tiny_recording(tmp_path / "demo")
    (tmp_path / "a_file").write_text("x")
    gen = tmp_path / "gen"
    _tiny_recording(gen / "scene_0000")
    _generate_index(gen, "pour", ["scene_0000"], split="test")
    out = tmp_path / "out"
    for args, code, names in [
        (["label", demo, "--out", out, "--workers", "0"], 2, ["--workers", "0"]),
        (["label", demo, "--out", out, "--workers", "65"], 2, ["--workers", "65"]),
        (["label", demo, "--out", out, "--points", "0"], 2, ["--points", "0"]),
        (["label", demo, "--out", out, "--points", "100000"], 2, ["--points"]),
        (["label", demo, "--out", out, "--task", "juggle"], 2, ["--task", "juggle"]),
        (["label", demo], 2, ["--out"]),
        (["label", "--out", out], 2, ["DEMOS_DIR"]),
        (["label", tmp_path / "missing", "--out", out], 2, ["DEMOS_DIR", "missing"]),
        (["label", tmp_path / "a_file", "--out", out], 2, ["DEMOS_DIR", "a_file"]),
        (["label", gen, "--out", out], 2, ["DEMOS_DIR", "gen", "test scenes"]),
        (["label", demo, "--out", tmp_path / "a_file"], 2, ["--out", "a_file"]),
        (["label", demo, "--out", tmp_path / "a_file" / "sub"], 2, ["--out", "a_file"]),
        (["label", demo, "--out", demo], 2, ["--out", "demo", "did not write"]),
        (["label", demo, "--out", "/proc/catmanip-label"], 2, ["--out", "/proc"]),
    ]:
        one_line_error(_main(args, capsys), code, *names)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file", "demo", "gen"]
    one_line_error(catmanip("label", demo, "--out", out, "--workers", "0", cwd=tmp_path), 2, "--workers")


@needs_labeller
def test_cli_writes_what_label_folder_writes_and_prints_the_tables(demos, labelled, tmp_path):
    out = tmp_path / "labels"
    proc = catmanip("label", demos, "--out", out, "--quiet")
    assert proc.returncode == 0, proc.stderr
    for name in ("demo_0000.npz", "label_quality.json"):
        assert (out / name).read_bytes() == (labelled[0] / name).read_bytes()
    assert ds.read_index(out)["demos"] == ds.read_index(labelled[0])["demos"]
    reason = ds.read_index(out)["demos"][1]["reason"]
    assert proc.stderr.strip() == f"skipped demo_0001: {reason}"
    assert (
        f"{out}: 1 of 2 demos labelled, 1 skipped" in proc.stdout
        and "      1  unreadable frame" in proc.stdout
    )
    assert any(line.split() == ["pour", "1", "2"] for line in proc.stdout.splitlines())
    assert (
        "label quality against truth.json" in proc.stdout
        and f"wrote {out / 'label_quality.json'}" in proc.stdout
    )
    again = catmanip("label", demos, "--out", out, "--quiet")
    assert again.returncode == 0, again.stderr
    assert "1 of 2 demos labelled (1 kept from an earlier run), 1 skipped" in again.stdout


@needs_labeller
def test_nothing_labelled_is_exit_1_and_overwrite_replaces_only_the_dataset(demos, labelled, tmp_path):
    broken = tmp_path / "broken"
    broken.mkdir()
    shutil.copytree(demos / "demo_0001", broken / "demo_0001")
    (broken / "notes").mkdir()
    out = tmp_path / "labels"
    proc = catmanip("label", broken, "--out", out, "--quiet", "--task", "pour")
    assert proc.returncode == 1, proc.stderr
    assert proc.stderr.startswith("skipped demo_0001: demo 'demo_0001', frame 5")
    assert "0 of 1 demos labelled, 1 skipped" in proc.stdout and "ignored 1: notes" in proc.stdout
    assert [e["status"] for e in ds.read_index(out)["demos"]] == ["skipped"]
    assert read_dataset(out) == [] and not (out / "label_quality.json").exists()
    # --overwrite over a labelled dataset: what it held goes (demo_0000's records too), the user's file stays.
    out = _copy(labelled, tmp_path / "copy")
    (out / "my_notes.txt").write_text("the user's")
    proc = catmanip("label", broken, "--out", out, "--quiet", "--task", "pour", "--overwrite")
    assert proc.returncode == 1, proc.stderr
    assert sorted(p.name for p in out.iterdir()) == ["index.json", "my_notes.txt"]
    assert [e["demo"] for e in ds.read_index(out)["demos"]] == ["demo_0001"]
    assert (out / "my_notes.txt").read_text() == "the user's"


@needs_labeller
@pytest.mark.slow  # a pool of workers in a child process, interrupted and resumed
def test_ctrl_c_stops_the_pool_and_the_same_command_resumes(demos, tmp_path):
    import os
    import signal
    import time

    many = tmp_path / "many"
    many.mkdir()
    for k in range(4):
        shutil.copytree(demos / "demo_0000", many / f"take_{k}")
    out = tmp_path / "labels"
    argv = [
        sys.executable,
        "-m",
        "catmanip",
        "label",
        str(many),
        "--out",
        str(out),
        "--workers",
        "2",
        "--quiet",
    ]
    proc = subprocess.Popen(
        argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True
    )
    try:
        deadline = time.monotonic() + 300
        while (dataset_progress(out) or (0, 0))[0] < 1:  # the first demo is done
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "timed out"
            time.sleep(0.02)
        os.killpg(proc.pid, signal.SIGINT)  # as Ctrl-C in a terminal: the workers too
        _, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
    done, total = dataset_progress(out) or (0, 0)
    assert total == 4
    if done < 4:  # the pool may have finished everything between the signal and its arrival
        assert proc.returncode == 130, stderr
        lines = stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("catmanip label: interrupted; "), stderr
        assert (
            f"{done} of 4 demos are done in '{out}'" in lines[0] and "run the same command again" in lines[0]
        )
        index = ds.read_index(out)
        assert (
            index["complete"] is False and sum(e["status"] == "pending" for e in index["demos"]) == 4 - done
        )
        assert not any(p.name.startswith(".") and p.name.endswith(".tmp") for p in out.iterdir())
    deadline = time.monotonic() + 10
    while True:  # no worker is left behind
        try:
            os.killpg(proc.pid, 0)
        except ProcessLookupError:
            break
        assert time.monotonic() < deadline, "worker processes outlived the interrupted run"
        time.sleep(0.1)
    again = subprocess.run(argv, capture_output=True, text=True, check=False, timeout=600)
    assert again.returncode == 0, again.stderr
    assert f"4 of 4 demos labelled ({done} kept from an earlier run), 0 skipped" in again.stdout
    first = ds.read_demo(out / "take_0.npz")
    for k in (1, 2, 3):  # the same demo four times: the same records, whichever worker made them
        for a, b in zip(ds.read_demo(out / f"take_{k}.npz"), first, strict=True):
            assert np.array_equal(a.T_target_tool, b.T_target_tool)
            assert all(np.array_equal(p.points, q.points) for p, q in zip(a.objects, b.objects, strict=True))
