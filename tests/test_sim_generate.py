# SPDX-License-Identifier: BSD-3-Clause
"""catmanip.sim.generate and ``catmanip generate`` writing a dataset folder: checks before the folder is
touched, the lock, Ctrl-C (one line, only complete items, an index that says what is there) and resuming to
the same bytes as an uninterrupted run."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from catmanip.exceptions import DataFileError, OutputError
from catmanip.io.outputs import LOCK_NAME, folder_digest
from catmanip.sim.generate import dataset_progress, generate_dataset
from catmanip.sim.gl import select_gl_backend

select_gl_backend()

TASK, SPLIT, COUNT, SEED = "pour", "test", 4, 3


def _argv(out: Path, *extra: str, count: int = COUNT) -> list[str]:
    return [
        sys.executable,
        "-m",
        "catmanip",
        "generate",
        "--task",
        TASK,
        "--split",
        SPLIT,
        "--count",
        str(count),
        "--seed",
        str(SEED),
        "--out",
        str(out),
        "--quiet",
        *extra,
    ]


def _done(out: Path) -> int:
    progress = dataset_progress(out) if (out / "index.json").is_file() else None
    return 0 if progress is None else progress[0]


def _wait_for(predicate, proc: subprocess.Popen, timeout: float = 120.0) -> None:
    end = time.monotonic() + timeout
    while not predicate():
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < end, "timed out"
        time.sleep(0.02)


def _entries(out: Path) -> list[str]:
    return sorted(p.name for p in out.iterdir())


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> str:
    """The digest of an uninterrupted run's folder (index.json included)."""
    out = tmp_path_factory.mktemp("reference") / "ds"
    res = generate_dataset(TASK, SPLIT, COUNT, SEED, out)
    assert all(r.ok for r in res)
    assert _entries(out) == ["index.json", "scene_0000", "scene_0001", "scene_0002", "scene_0003"]
    return folder_digest(out)


def _check_interrupted(out: Path, stderr: str) -> None:
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("catmanip generate: interrupted; "), stderr
    assert str(out) in lines[0] and "run the same command again" in lines[0] and "Traceback" not in stderr
    index = json.loads((out / "index.json").read_text())
    assert index["complete"] is False and 1 <= index["missing"] < COUNT
    done = [i["name"] for i in index["items"] if i["ok"]]
    missing = [i["name"] for i in index["items"] if i.get("missing")]
    assert len(done) + len(missing) == COUNT and len(missing) == index["missing"]
    assert all(isinstance(i["sha256"], str) for i in index["items"] if i["ok"])
    assert _entries(out) == sorted(["index.json", *done])  # only complete items: no .partial, no lock
    assert f"{len(done)} of {COUNT} items are done" in lines[0]


def test_ctrl_c_leaves_complete_items_and_a_rerun_resumes_to_the_same_bytes(tmp_path, reference):
    out = tmp_path / "ds"
    proc = subprocess.Popen(_argv(out), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        _wait_for(lambda: _done(out) >= 1, proc)  # the first item is written
        proc.send_signal(signal.SIGINT)
        _, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 130, stderr
    _check_interrupted(out, stderr)
    again = subprocess.run(_argv(out), capture_output=True, text=True, check=False, timeout=300)
    assert again.returncode == 0, again.stderr
    assert "resumed an unfinished run" in again.stdout and f"{COUNT}/{COUNT} written" in again.stdout
    assert folder_digest(out) == reference  # byte for byte an uninterrupted run


def test_ctrl_c_with_workers_stops_the_pool(tmp_path, reference):
    out = tmp_path / "ds"
    # Ctrl-C in a terminal reaches the whole process group: the workers too.
    proc = subprocess.Popen(
        _argv(out, "--workers", "2"),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        _wait_for(lambda: _done(out) >= 1, proc)
        os.killpg(proc.pid, signal.SIGINT)
        _, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
    assert proc.returncode == 130, stderr
    if _done(out) < COUNT:  # the pool may have finished everything between the signal and its arrival
        _check_interrupted(out, stderr)
    deadline = time.monotonic() + 10
    while True:  # no worker is left behind
        try:
            os.killpg(proc.pid, 0)
        except ProcessLookupError:
            break
        assert time.monotonic() < deadline, "worker processes outlived the interrupted run"
        time.sleep(0.1)
    again = subprocess.run(
        _argv(out, "--workers", "2"), capture_output=True, text=True, check=False, timeout=300
    )
    assert again.returncode == 0, again.stderr
    assert folder_digest(out) == reference


def test_a_second_run_into_the_same_folder_is_refused(tmp_path):
    out = tmp_path / "ds"
    first = subprocess.Popen(_argv(out, count=20), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        _wait_for(lambda: (out / LOCK_NAME).is_file() and _done(out) >= 1, first)
        second = subprocess.run(
            _argv(out, count=20), capture_output=True, text=True, check=False, timeout=120
        )
        assert first.poll() is None, "the first run ended too early to test the lock"
        first.send_signal(signal.SIGINT)
        first_out = first.communicate(timeout=60)
    finally:
        if first.poll() is None:
            first.kill()
            first.communicate()
    lines = second.stderr.strip().splitlines()
    assert second.returncode == 2 and len(lines) == 1, second.stderr
    assert str(out) in lines[0] and f"pid {first.pid}" in lines[0] and "being written by another" in lines[0]
    assert first.returncode == 130, first_out[1][-3000:]  # the first run was not disturbed by the second


def test_in_process_interruption_resumes_and_regenerates_what_changed(tmp_path, reference):
    out = tmp_path / "ds"

    def stop_after_two(done: int, total: int) -> None:
        if done == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        generate_dataset(TASK, SPLIT, COUNT, SEED, out, progress=stop_after_two)
    assert dataset_progress(out) == (2, COUNT)
    assert _entries(out) == ["index.json", "scene_0000", "scene_0001"]
    # An item whose files changed since (and a stray leftover) is generated again, not kept.
    (out / "scene_0001" / "truth.json").write_text("{}")
    (out / "scene_0002.partial").mkdir()
    res = generate_dataset(TASK, SPLIT, COUNT, SEED, out)
    assert [r.kept for r in res] == [True, False, False, False]
    assert folder_digest(out) == reference


def test_interrupting_the_pool_in_process(tmp_path, reference):
    out = tmp_path / "ds"

    def stop(done: int, total: int) -> None:
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        generate_dataset(TASK, SPLIT, COUNT, SEED, out, workers=2, progress=stop)
    index = json.loads((out / "index.json").read_text())
    done = [i["name"] for i in index["items"] if i["ok"]]
    assert index["complete"] is False and len(done) == 1 and _entries(out) == ["index.json", *done]
    generate_dataset(TASK, SPLIT, COUNT, SEED, out, workers=2)
    assert folder_digest(out) == reference


def test_overwrite_checks_every_input_before_touching_the_dataset(tmp_path, reference):
    out = tmp_path / "ds"
    generate_dataset(TASK, SPLIT, COUNT, SEED, out)
    bad = tmp_path / "objects.json"
    bad.write_text('[{"path": "cube.obj", "category": ')
    for argv in (
        _argv(out, "--overwrite", "--objects", str(bad)),
        _argv(out, "--overwrite", "--seed", "-5"),
        _argv(out, "--overwrite", "--distractors", "20"),
    ):
        r = subprocess.run(argv, capture_output=True, text=True, check=False, timeout=120)
        assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
        assert folder_digest(out) == reference  # the old dataset is still there, whole
    with pytest.raises(DataFileError):
        generate_dataset(TASK, SPLIT, COUNT, SEED, out, overwrite=True, objects_json=bad)
    assert folder_digest(out) == reference


def test_overwrite_replaces_only_what_catmanip_wrote(tmp_path, monkeypatch):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("precious")
    (mine / "scene_0000").mkdir()  # named like an item, but no index.json says it is one
    for overwrite in (False, True):
        with pytest.raises(OutputError, match=r"did not write.*never replaces it, even with --overwrite"):
            generate_dataset(TASK, SPLIT, 1, SEED, mine, overwrite=overwrite)
    assert _entries(mine) == ["notes.txt", "scene_0000"]
    # The current folder is never replaced, even when it is a dataset.
    ds = tmp_path / "ds"
    generate_dataset(TASK, SPLIT, 1, SEED, ds)
    monkeypatch.chdir(ds)
    with pytest.raises(OutputError, match="refusing to replace"):
        generate_dataset(TASK, SPLIT, 1, SEED, ".", overwrite=True)
    monkeypatch.chdir(tmp_path)
    # A dataset folder is replaced with overwrite; what else the user put there stays.
    (ds / "README.txt").write_text("my notes")
    res = generate_dataset(TASK, SPLIT, 2, SEED + 1, ds, overwrite=True)
    assert all(r.ok for r in res)
    assert _entries(ds) == ["README.txt", "index.json", "scene_0000", "scene_0001"]


def test_unfinished_run_of_another_request_is_not_resumed(tmp_path):
    out = tmp_path / "ds"

    def stop(done: int, total: int) -> None:
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        generate_dataset(TASK, SPLIT, 3, SEED, out, progress=stop)
    with pytest.raises(OutputError, match=r"unfinished dataset of another request.*seed 3"):
        generate_dataset(TASK, SPLIT, 3, SEED + 1, out)
    with pytest.raises(OutputError, match="unfinished dataset of another request"):
        generate_dataset(TASK, SPLIT, 3, SEED, out, noise=False)
    # The number of same-category objects decides the files too: the index records it (default: None).
    assert json.loads((out / "index.json").read_text())["request"]["same_category"] is None
    with pytest.raises(OutputError, match="unfinished dataset of another request"):
        generate_dataset(TASK, SPLIT, 3, SEED, out, same_category=2)
    res = generate_dataset(TASK, SPLIT, 3, SEED + 1, out, overwrite=True)
    assert all(r.ok and not r.kept for r in res)


def test_a_file_or_an_unwritable_out_is_refused_before_any_work(tmp_path):
    (tmp_path / "f").write_text("x")
    for out in (tmp_path / "f", tmp_path / "f" / "ds"):
        r = subprocess.run(_argv(out), capture_output=True, text=True, check=False, timeout=120)
        assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "--out" in r.stderr, r.stderr
    assert _entries(tmp_path) == ["f"]
