# SPDX-License-Identifier: BSD-3-Clause
"""``catmanip train``, ``evaluate``, ``study`` and ``plan --model`` on a tiny real dataset (three generated
and labelled pour demos, two test scenes): what they write, that they are reproducible and resumable, and
that bad datasets, checkpoints and scenes give one clear line and exit 2."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from catmanip.cli.train import METHOD_CHOICES
from catmanip.learn.train import METHODS
from catmanip.testing import learning_data

TINY = ["--points", "32", "--k", "6", "--widths", "8,8", "--threads", "1"]


def catmanip(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "catmanip", *args], capture_output=True, text=True, timeout=900, cwd=cwd
    )


def test_method_choices_are_the_methods() -> None:
    assert METHOD_CHOICES == METHODS


@pytest.fixture(scope="module")
def data(tmp_path_factory) -> dict[str, Path]:
    return learning_data(tmp_path_factory.mktemp("learn"), seed=4)


@pytest.mark.slow  # generates, labels, trains and evaluates (about a minute)
def test_train_evaluate_and_plan_with_a_model(data, tmp_path) -> None:
    model = tmp_path / "m.pt"
    proc = catmanip("train", "--data", str(data["labels"]), "--out", str(model), "--epochs", "2", *TINY)
    assert proc.returncode == 0, proc.stderr
    assert "proposed on pour: 3 demos" in proc.stdout and model.is_file()
    blob = torch.load(model, weights_only=True)
    assert blob["method"] == "proposed" and blob["task"] == "pour" and blob["network"]["points"] == 32
    assert blob["labelling"]["points"] == 64 and len(blob["demos"]) == 3
    assert blob["train"]["epochs"] == 2 and len(blob["history"]["1"]["train"]) <= 2
    again = tmp_path / "again.pt"
    two = catmanip(
        "train", "--data", str(data["labels"]), "--out", str(again), "--epochs", "2", "--demos", "2", *TINY
    )
    assert two.returncode == 0, two.stderr
    assert len(torch.load(again, weights_only=True)["demos"]) == 2
    same = tmp_path / "same.pt"
    assert (
        catmanip(
            "train", "--data", str(data["labels"]), "--out", str(same), "--epochs", "2", *TINY
        ).returncode
        == 0
    )
    a, b = torch.load(model, weights_only=True)["state"], torch.load(same, weights_only=True)["state"]
    assert all(torch.equal(a[s][k], b[s][k]) for s in a for k in a[s])  # same seed, same weights

    out = tmp_path / "eval.json"
    ev = catmanip("evaluate", "--model", str(model), "--scenes", str(data["scenes"]), "--json", str(out))
    assert ev.returncode == 0, ev.stderr
    summary = json.loads(out.read_text())
    assert summary["method"] == "proposed" and summary["task"] == "pour" and summary["scenes"] == 2
    for key in ("pair_accuracy", "keypose_accuracy"):
        assert set(summary[key]) == {"step1", "step2"}
        assert all(v is None or 0.0 <= v <= 1.0 for v in summary[key].values())
    assert set(summary["keypose_error_mm"]["step1"]) >= {"median"}
    assert 0.0 <= summary["task_success"] <= 1.0 and len(summary["per_scene"]) == 2
    assert summary["same_category"]["with"]["scenes"] + summary["same_category"]["without"]["scenes"] == 2
    assert "pair 1" in ev.stdout and f"wrote {out}" in ev.stdout

    # plan --model: a plan and its trajectory, or one line saying which stage failed (an untrained model)
    traj = tmp_path / "t.json"
    scene = sorted(p for p in data["scenes"].iterdir() if p.is_dir())[0]
    plan = catmanip("plan", "--scene", str(scene), "--model", str(model), "--json", str(traj))
    assert plan.returncode in (0, 1), plan.stderr
    if plan.returncode == 0:
        assert traj.is_file() and "keyposes from decisions" in plan.stdout
    else:
        assert len(plan.stderr.strip().splitlines()) == 1 and not traj.exists()
    assert "proposed policy: step 1 p =" in plan.stdout or "step 1 chose" in plan.stderr


@pytest.mark.slow  # trains six tiny runs
def test_study_writes_curves_and_resumes(data, tmp_path) -> None:
    out = tmp_path / "study"
    args = (
        "study", "--task", "pour", "--data", str(data["labels"]), "--scenes", str(data["scenes"]),
        "--out", str(out), "--methods", "proposed", "avgpool", "--demos", "1,3", "--seeds", "1",
        "--epochs", "1", *TINY,
    )  # fmt: skip
    proc = catmanip(*args)
    assert proc.returncode == 0, proc.stderr
    png = (out / "curves.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
    rows = (out / "curves.csv").read_text().splitlines()
    assert rows[0] == "task,method,demos,seeds,metric,mean,std" and len(rows) == 1 + 2 * 2 * 5
    study = json.loads((out / "curves.json").read_text())
    assert set(study["methods"]) == {"proposed", "avgpool"}
    assert [r["demos"] for r in study["methods"]["proposed"]] == [1, 3]
    runs = sorted(p.name for p in (out / "runs").glob("*.json"))
    assert runs == [
        "avgpool_n001_s0.json",
        "avgpool_n003_s0.json",
        "proposed_n001_s0.json",
        "proposed_n003_s0.json",
    ]
    stamp = (out / "runs" / "proposed_n003_s0.pt").stat().st_mtime_ns
    again = catmanip(*args)
    assert again.returncode == 0, again.stderr
    assert (out / "runs" / "proposed_n003_s0.pt").stat().st_mtime_ns == stamp  # read back, not trained again
    assert json.loads((out / "curves.json").read_text())["methods"] == study["methods"]


@pytest.mark.slow  # needs the generated dataset
def test_bad_datasets_checkpoints_and_scenes(data, tmp_path) -> None:
    model = tmp_path / "m.pt"
    train = ("train", "--data", str(data["labels"]), "--out", str(model), "--epochs", "1", *TINY)
    assert catmanip(*train).returncode == 0
    cases = [
        (("train", "--data", str(tmp_path), "--out", str(tmp_path / "x.pt")), "not a labelled dataset"),
        (("train", "--data", str(data["demos"]), "--out", str(tmp_path / "x.pt")), "not a labelled dataset"),
        (
            ("train", "--data", str(data["labels"]), "--out", str(tmp_path / "x.pt"), "--demos", "9"),
            "demos: expected 1..3",
        ),
        (
            ("train", "--data", str(data["labels"]), "--out", str(tmp_path / "x.pt"), "--widths", "8,x"),
            "--widths",
        ),
        (
            ("train", "--data", str(data["labels"]), "--out", str(tmp_path / "x.pt"), "--points", "4"),
            "--points",
        ),
        (
            ("evaluate", "--model", str(tmp_path / "none.pt"), "--scenes", str(data["scenes"])),
            "does not exist",
        ),
        (("evaluate", "--model", str(model), "--scenes", str(data["demos"])), "not a test scene"),
        (("evaluate", "--model", str(model), "--scenes", str(tmp_path / "nothing")), "not a folder"),
    ]
    truncated = tmp_path / "cut.pt"
    truncated.write_bytes(model.read_bytes()[:1000])
    cases.append((("evaluate", "--model", str(truncated), "--scenes", str(data["scenes"])), "truncated"))
    blob = torch.load(model, weights_only=True)
    blob["catmanip_version"] = "0.0.1"
    old = tmp_path / "old.pt"
    torch.save(blob, old)
    cases.append(
        (("evaluate", "--model", str(old), "--scenes", str(data["scenes"])), "written by catmanip '0.0.1'")
    )
    blob = torch.load(model, weights_only=True)
    blob["task"] = "paint"
    other = tmp_path / "other.pt"
    torch.save(blob, other)
    cases.append(
        (("evaluate", "--model", str(other), "--scenes", str(data["scenes"])), "are not of task 'paint'")
    )
    for args, message in cases:
        proc = catmanip(*args)
        assert proc.returncode in (1, 2), (args, proc.stderr)
        assert message in proc.stderr, (args, proc.stderr)
        assert "Traceback" not in proc.stderr
    assert not (tmp_path / "x.pt").exists()
