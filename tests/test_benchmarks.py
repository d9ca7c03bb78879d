# SPDX-License-Identifier: BSD-3-Clause
"""Smoke tests of the benchmark scripts: each runs once with --quick and its printed RESULT lines are checked.

Wall times are never asserted (they depend on the machine); object counts, object agreement and kNN index
agreement are.
"""

from __future__ import annotations

import importlib.util
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from catmanip.testing import SHARED_DATA, positive, result_line

BENCH = Path(__file__).parents[1] / "benchmarks"
REAL_DIR = SHARED_DATA / "real"
HAVE_OPEN3D = importlib.util.find_spec("open3d") is not None

pytestmark = pytest.mark.slow


def _run(script: str, *args: str) -> list[str]:
    proc = subprocess.run(
        [sys.executable, str(BENCH / script), "--quick", *args],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert proc.returncode == 0, f"{script} exited {proc.returncode}\n{proc.stdout}\n{proc.stderr}"
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT")]
    assert lines, f"{script} printed no RESULT lines:\n{proc.stdout}"
    return lines


FRAME = re.compile(
    r"^RESULT frame (?P<name>\S+): objects cat/stock/o3d(?:/gt)? = (?P<cat>\d+)/(?P<stock>\d+)/(?P<o3d>\d+|-)"
    r"(?:/(?P<gt>\d+))?, matched stock (?P<m_stock>\d+) o3d (?P<m_o3d>\d+|-)(?: gt (?P<m_gt>\d+))?;"
)


def test_bench_perception_quick() -> None:
    lines = _run("bench_perception.py")
    assert result_line(lines, r"^RESULT status (\S+)").group(1) == "OK"
    assert not [ln for ln in lines if ln.startswith("RESULT DISAGREEMENT")]
    m = result_line(
        lines,
        r"^RESULT catmanip observe_scene median ([\d.]+) ms .*C\+\+ timings_ms total median ([\d.]+) ms;"
        r" target <= 10 ms: (PASS|FAIL)",
    )
    wall, cpp = positive(m.group(1)), positive(m.group(2))
    assert cpp <= wall * 1.5  # the C++ part is inside the Python call (medians of separate samples)
    positive(
        result_line(
            lines, r"^RESULT catmanip FPS resample to 1024 points: median ([\d.]+) ms per frame"
        ).group(1)
    )
    m = result_line(
        lines, r"^RESULT stock PCL median ([\d.]+) ms; stock PCL / catmanip = ([\d.]+)x .*: (PASS|FAIL)$"
    )
    positive(m.group(1)), positive(m.group(2))
    if HAVE_OPEN3D:
        m = result_line(
            lines, r"^RESULT Open3D median ([\d.]+) ms; Open3D / catmanip = ([\d.]+)x .*: (PASS|FAIL)$"
        )
        positive(m.group(1)), positive(m.group(2))

    frames = {m.group("name"): m for m in (FRAME.match(ln) for ln in lines) if m}
    synthetic = [f for name, f in frames.items() if name.startswith("synthetic-seed")]
    assert len(synthetic) == 1  # --quick: one synthetic frame
    for f in synthetic:
        cat, gt = int(f.group("cat")), int(f.group("gt"))
        assert cat > 0 and gt > 0
        assert int(f.group("m_gt")) == gt  # every visible ground-truth object found
        assert int(f.group("stock")) > 0 and int(f.group("m_stock")) == cat
        if HAVE_OPEN3D:
            assert int(f.group("o3d")) > 0 and int(f.group("m_o3d")) == cat
    if REAL_DIR.is_dir():
        real = {name: f for name, f in frames.items() if not name.startswith("synthetic-seed")}
        assert set(real) == {"milk_cartoon_all_small_clorox", "table_scene_mug_stereo_textured"}
        for f in real.values():
            assert int(f.group("cat")) > 0
            peers = [int(f.group("m_stock"))] + ([int(f.group("m_o3d"))] if HAVE_OPEN3D else [])
            assert max(peers) >= 1  # at least one peer sees one of catmanip's objects
        # With the 1.4 m workspace limit all three methods see the three containers of the milk frame.
        milk = real["milk_cartoon_all_small_clorox"]
        assert int(milk.group("cat")) == 3
        assert int(milk.group("m_stock")) == 3
        if HAVE_OPEN3D:
            assert int(milk.group("m_o3d")) == 3


def test_bench_knn_quick() -> None:
    lines = _run("bench_knn.py")
    assert result_line(lines, r"^RESULT status (\S+)").group(1) == "OK"
    assert not [ln for ln in lines if ln.startswith("RESULT DISAGREEMENT")]
    pattern = (
        r"^RESULT knn (?P<case>.+?) k=20: catmanip (?P<cat>[\d.]+) ms, cKDTree (?P<ckd>[\d.]+) ms, torch "
        r"(?P<torch>[\d.]+) ms.*indices equal to cKDTree (?P<agree>[\d.]+) % \((?P<ties>\d+) exact ties, "
        r"(?P<mis>\d+) mismatches\)$"
    )
    cases = {m.group("case"): m for m in (re.match(pattern, ln) for ln in lines) if m}
    assert set(cases) == {"random-1024", "random-2000", "lattice-16^3 (ties)"}
    for m in cases.values():
        for key in ("cat", "ckd", "torch"):
            positive(m.group(key))
        assert int(m.group("mis")) == 0
        assert float(m.group("agree")) == 100.0
    assert int(cases["random-1024"].group("ties")) == 0  # random float32 points: no exact ties expected
    assert int(cases["lattice-16^3 (ties)"].group("ties")) > 0  # the tie path is exercised
    # k = N: catmanip (brute force) against numpy's argpartition + argsort, distances and tie order exact
    big = result_line(
        lines,
        r"^RESULT knn large-k random-1000 k=1000: catmanip (?P<cat>[\d.]+) ms, numpy brute force "
        r"(?P<np>[\d.]+) ms; numpy/catmanip (?P<ratio>[\d.]+)x .*; (?P<mis>\d+) mismatches",
    )
    for key in ("cat", "np", "ratio"):
        positive(big.group(key))
    assert int(big.group("mis")) == 0


def test_bench_perception_exits_1_when_catmanip_finds_nothing() -> None:
    # The script itself runs unchanged; only observe_scene is made to drop every cluster.
    code = textwrap.dedent(
        f"""
        import dataclasses, runpy, sys
        import catmanip.perception as cp
        real = cp.observe_scene
        def no_objects(points, colors=None, *, params=None):
            return real(points, colors, params=dataclasses.replace(params or cp.SceneParams(), min_points=9_000_000))
        cp.observe_scene = no_objects
        sys.argv = [{str(BENCH / "bench_perception.py")!r}, "--quick", "--no-real", "--no-open3d"]
        sys.path.insert(0, {str(BENCH)!r})  # as `python benchmarks/bench_perception.py` would
        runpy.run_path(sys.argv[0], run_name="__main__")
        """
    )
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=300, check=False
    )
    assert proc.returncode == 1, f"exit {proc.returncode}\n{proc.stdout}\n{proc.stderr}"
    assert "RESULT DISAGREEMENT synthetic-seed0: catmanip found no object" in proc.stdout
    assert "RESULT status FAIL" in proc.stdout


def test_bench_robot_quick() -> None:
    lines = _run("bench_robot.py", "--scenes", "1")
    text = "\n".join(lines)
    m = re.search(r"RESULT motions: (\d+) reachable problems .*?, (\d+) catmanip motions, (\d+) failed", text)
    assert m and int(m.group(1)) == 6 and int(m.group(2)) == 12 and int(m.group(3)) == 0, text
    m = re.search(r"catmanip IK\+plan\+retime\+check per motion: median ([\d.]+) ms", text)
    assert m and float(m.group(1)) > 0
    assert re.search(r"stock / catmanip = [\d.]+x", text)
    assert "catmanip 0 colliding samples, 0 limit violations" in text
    for robot in ("iiwa14", "panda"):
        m = re.search(
            rf"RESULT execution {robot} all: weld (\d+)/(\d+), friction (\d+)/(\d+) reachable scenes succeeded",
            text,
        )
        assert m and int(m.group(2)) == int(m.group(4)) >= 3, text
        assert int(m.group(3)) >= int(m.group(4)) - 1 and int(m.group(1)) >= int(m.group(2)) - 1, text
        ratio = re.search(rf"RESULT execution {robot} all: .*friction / weld = ([\d.]+)x", text)
        assert ratio and float(ratio.group(1)) > 0.5, text


def test_bench_labelling_quick() -> None:
    lines = _run("bench_labelling.py")
    text = "\n".join(lines)
    found = re.findall(
        r"RESULT labels (\S+): (\d+)/(\d+) demos labelled, pair accuracy ([\d.]+) over (\d+) steps", text
    )
    assert len(found) == 4, text
    assert all(int(total) == 1 for _, _, total, _, _ in found), text
    for _, labelled, _, acc, steps in found:
        assert int(steps) == 2 * int(labelled)
        assert 0.0 <= float(acc) <= 1.0
    m = re.search(r"label_demo / observe_scene on every frame = ([\d.]+)x", text)
    assert m and positive(m.group(1)), text
    m = re.search(
        r"RESULT workers: \d+ demos, 1 worker ([\d.]+) s, 2 workers ([\d.]+) s, speed-up ([\d.]+)x", text
    )
    assert m and float(m.group(1)) > 0 and float(m.group(2)) > 0, text


def test_bench_dgcnn_quick() -> None:
    lines = _run("bench_dgcnn.py", "--threads", "1")
    m = result_line(
        lines,
        r"fast (\S+) ms, direct (\S+) ms, speed-up (\S+)x, max output difference (\S+), max gradient difference (\S+)",
    )
    positive(m.group(1)), positive(m.group(2)), positive(m.group(3))
    assert float(m.group(4)) < 1e-4 and float(m.group(5)) < 1e-3  # the two forms agree


def test_bench_learn_quick() -> None:
    lines = _run("bench_learn.py", "--threads", "1")
    m = result_line(
        lines, r"RESULT epoch: (\d+) demos, fast EdgeConv (\S+) s, direct EdgeConv (\S+) s, speed-up (\S+)x"
    )
    assert int(m.group(1)) == 3
    positive(m.group(2)), positive(m.group(3)), positive(m.group(4))
    for method in ("proposed", "avgpool"):
        m = result_line(
            lines,
            rf"RESULT train {method}: (\S+) s for 3 demos \((\d+) \+ (\d+) epochs\); pair (\S+)/(\S+), "
            r"keypose (\S+)/(\S+), task success (\S+)",
        )
        assert int(m.group(2)) == 1 and int(m.group(3)) == 1  # --quick: one epoch a step
        assert all(0.0 <= float(m.group(k)) <= 1.0 for k in range(4, 9))
    for step in (1, 2):
        m = result_line(
            lines, rf"RESULT decision step {step}: (\d+) objects in view .*, (\S+) ms on one core"
        )
        assert int(m.group(1)) >= 3 and float(m.group(2)) > 0


def test_bench_closed_loop_quick() -> None:
    lines = _run("bench_closed_loop.py", "--tasks", "pour", "stack_large_on_small")
    for task in ("pour", "stack_large_on_small"):
        m = result_line(
            lines,
            rf"RESULT trial {task}: closed loop \(truth policy\) median (\S+) s .*closed / open = (\S+)x; "
            r"successes closed (\d+)/(\d+), open (\d+)/(\d+)",
        )
        positive(m.group(1)), positive(m.group(2))
        assert int(m.group(4)) == 1 and int(m.group(3)) <= 1 and int(m.group(5)) <= 1
    m = result_line(lines, r"RESULT step-2 decision: median (\S+) ms from the frame .* over (\d+) trials")
    positive(m.group(1))
    assert 0 < int(m.group(2)) <= 2
