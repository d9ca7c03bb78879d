# SPDX-License-Identifier: BSD-3-Clause
"""``catmanip demo`` end to end at a tiny size, its cache (a second run, an interrupted one), a failing task,
bad output folders, and ``catmanip run`` on what it trained."""

from __future__ import annotations

import json
from dataclasses import replace

import pytest

from catmanip.cli import main
from catmanip.demo import DemoSettings, run_demo

TINY = replace(
    DemoSettings.quick(), tasks=("stack_large_on_small",), methods=("proposed",), train_demos=3, test_scenes=2,
    epochs=2, points=32, record=True,
)  # fmt: skip


@pytest.fixture(scope="module")
def demo_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo") / "run"
    report = run_demo(out, TINY, workers=1)
    return out, report


@pytest.mark.slow
def test_demo_writes_the_report(demo_run):
    out, report = demo_run
    for name in ("report.html", "report.md", "report.json"):
        assert (out / name).is_file()
    data = json.loads((out / "report.json").read_text())
    assert data == json.loads(json.dumps(report))
    r = data["tasks"]["stack_large_on_small"]["proposed"]
    assert 0.0 <= r["static"]["pair_accuracy"] <= 1.0 and 0.0 <= r["static"]["task_success"] <= 1.0
    e = r["executed"]
    assert e["trials"] == 2 and 0 <= e["successes"] <= 2
    assert sum(e["failures"].values()) == e["trials"] - e["successes"]
    from catmanip.closed_loop import FAILURES

    assert set(e["failures"]) <= set(FAILURES)
    assert set(data["timings_s"]) >= {"generate", "label", "train", "static", "executed", "wall"}
    assert data["settings"]["train_demos"] == 3 and data["errors"] == {}
    # one page, figures embedded, no network: no http(s) source of anything
    page = (out / "report.html").read_text()
    assert page.count("data:image/png;base64,") >= 2 and 'src="http' not in page
    md = (out / "report.md").read_text()
    assert "| stack_large_on_small | proposed |" in md
    # the trial file holds one whole line per test scene
    lines = (out / "stack_large_on_small" / "executed" / "proposed_s0.jsonl").read_text().splitlines()
    assert [json.loads(x)["scene"] for x in lines] == ["scene_0000", "scene_0001"]


@pytest.mark.slow
def test_second_run_reuses_every_stage(demo_run):
    out, first = demo_run
    again = run_demo(out, TINY, workers=1)
    assert all(all(v.values()) for v in again["cached"].values()), again["cached"]
    assert again["tasks"] == first["tasks"]


@pytest.mark.slow
def test_interrupted_executed_stage_resumes(demo_run):
    out, first = demo_run
    ex = out / "stack_large_on_small" / "executed"
    meta = json.loads((ex / ".proposed_s0.json").read_text())
    # as if killed after the first trial, in the middle of writing the second line
    (ex / ".proposed_s0.json").write_text(json.dumps({"key": meta["key"], "done": False}))
    lines = (ex / "proposed_s0.jsonl").read_text().splitlines()
    (ex / "proposed_s0.jsonl").write_text(lines[0] + "\n" + lines[1][: len(lines[1]) // 2])
    again = run_demo(out, TINY, workers=1)
    kept = (ex / "proposed_s0.jsonl").read_text().splitlines()
    assert len(kept) == 2 and kept[0] == lines[0] and json.loads(kept[1])["scene"] == "scene_0001"
    assert again["cached"]["stack_large_on_small"]["train"] is True
    assert again["cached"]["stack_large_on_small"]["executed"] is False
    assert again["tasks"] == first["tasks"]


@pytest.mark.slow
def test_a_failing_task_is_reported_and_the_others_go_on(demo_run, tmp_path):
    out, _ = demo_run
    # a copy of the finished task, and a second task whose folder is a file (nothing can be written there)
    import shutil

    shutil.copytree(out, tmp_path / "run")
    (tmp_path / "run" / "pour").write_text("not a folder")
    settings = replace(TINY, tasks=("stack_large_on_small", "pour"))
    report = run_demo(tmp_path / "run", settings, workers=1)
    assert set(report["errors"]) == {"pour"} and report["errors"]["pour"]["stage"] == "generate"
    assert report["tasks"]["stack_large_on_small"]["proposed"]["executed"]["trials"] == 2
    assert report["tasks"]["pour"] == {}


@pytest.mark.slow
def test_run_cli_on_the_trained_model(demo_run, tmp_path, capsys):
    out, _ = demo_run
    task = out / "stack_large_on_small"
    results = tmp_path / "results.json"
    rc = main(["run", "--scene", str(task / "test"), "--model", str(task / "models" / "proposed_s0.pt"),
               "--results", str(results), "--quiet"])  # fmt: skip
    data = json.loads(results.read_text())
    assert len(data["trials"]) == 2 and data["task"] == "stack_large_on_small"
    assert all(t["grasp_mode"] == "friction" and isinstance(t["retried"], bool) for t in data["trials"])
    ok = sum(t["success"] for t in data["trials"])
    assert rc == (0 if ok == 2 else 1)
    printed = capsys.readouterr().out
    assert f"{ok}/2 succeeded" in printed
    # the weld, for comparison: the same trials with the object glued to the tcp at the close
    welded = tmp_path / "welded.json"
    main(["run", "--scene", str(task / "test"), "--model", str(task / "models" / "proposed_s0.pt"),
          "--results", str(welded), "--quiet", "--grasp", "weld", "--no-retry"])  # fmt: skip
    trials = json.loads(welded.read_text())["trials"]
    assert len(trials) == 2 and all(t["grasp_mode"] == "weld" and t["retried"] is False for t in trials)
    with pytest.raises(SystemExit) as stop:  # argparse's choices: its usage line and exit status 2
        main(["run", "--scene", str(task / "test"), "--model", "m.pt", "--grasp", "glue"])
    assert stop.value.code == 2 and "--grasp: invalid choice: 'glue'" in capsys.readouterr().err


def test_demo_cli_refuses_bad_folders_and_options(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["demo", "--quick", "--out", str(blocker / "sub")]) == 2
    assert "--out" in capsys.readouterr().err
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    assert main(["demo", "--quick", "--out", str(other)]) == 2
    assert "holds other files" in capsys.readouterr().err
    assert (other / "notes.txt").read_text() == "mine"
    assert main(["demo", "--quick", "--out", str(tmp_path / "d"), "--demos", "1"]) == 2
    assert "train_demos" in capsys.readouterr().err
    assert main(["demo", "--quick", "--out", str(tmp_path / "d"), "--workers", "0"]) == 2
    with pytest.raises(SystemExit) as stop:
        main(["demo", "--quick", "--out", str(tmp_path / "d"), "--grasp", "glue"])
    assert stop.value.code == 2 and "--grasp: invalid choice" in capsys.readouterr().err
    assert not (tmp_path / "d").exists()
    from dataclasses import replace

    from catmanip.demo import DemoSettings
    from catmanip.exceptions import InputError

    with pytest.raises(InputError, match="grasp: expected friction or weld"):
        replace(DemoSettings.quick(), grasp="glue").check()


def test_run_cli_refuses_a_missing_model_and_scene(tmp_path, capsys):
    assert main(["run", "--scene", str(tmp_path), "--model", str(tmp_path / "none.pt")]) == 2
    assert "--model" in capsys.readouterr().err


@pytest.mark.slow
def test_a_demo_killed_mid_stage_resumes(tmp_path):
    """SIGKILL while the demonstrations are being written, then the same command again: it finishes, and what
    the first run left is resumed, not read as finished."""
    import os
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "catmanip", "demo", "--quick", "--tasks", "pour", "--methods", "proposed",
           "--demos", "3", "--scenes", "1", "--workers", "1", "--out", str(out)]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    index = out / "pour" / "demos" / "index.json"
    deadline = time.monotonic() + 120
    while not index.exists() and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
    assert proc.poll() is None, "the demo ended before it could be interrupted"
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    meta = out / "pour" / ".generate.json"
    assert not meta.exists() or json.loads(meta.read_text())["done"] is False
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600, check=False)
    assert done.returncode == 0, done.stdout + done.stderr
    report = json.loads((out / "report.json").read_text())
    assert report["errors"] == {} and report["tasks"]["pour"]["proposed"]["executed"]["trials"] == 1
    assert json.loads(meta.read_text())["done"] is True
