# SPDX-License-Identifier: BSD-3-Clause
"""Smoke test of benchmarks/bench_sim.py: one --quick run, its RESULT lines parsed and checked.

Wall times are never asserted (they depend on the machine); that the numbers are there and consistent, that
MuJoCo and Open3D agree on depth and instance ids, and the demonstration counts are.
"""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

from catmanip.exceptions import RendererError
from catmanip.sim.gl import select_gl_backend
from catmanip.testing import positive, result_line

REPO = Path(__file__).parents[1]
SCRIPT = REPO / "benchmarks" / "bench_sim.py"

pytestmark = pytest.mark.slow

try:
    select_gl_backend()  # probes in subprocesses; sets MUJOCO_GL, which the benchmark inherits
except RendererError as _err:  # pragma: no cover - machines without EGL / OSMesa
    pytest.skip(f"no headless OpenGL backend for MuJoCo: {_err}", allow_module_level=True)
if importlib.util.find_spec("open3d") is None:  # pragma: no cover - the optional bench extra
    pytest.skip("open3d (the bench extra) is not installed", allow_module_level=True)

NUM = r"([\d.]+)"


def test_bench_sim_quick() -> None:
    proc = subprocess.run(
        [sys.executable, str(SCRIPT), "--quick"],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    assert proc.returncode == 0, f"bench_sim.py exited {proc.returncode}\n{proc.stdout}\n{proc.stderr}"
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT")]
    assert lines, f"bench_sim.py printed no RESULT lines:\n{proc.stdout}"
    assert result_line(lines, r"^RESULT status (\S+)").group(1) == "OK"
    assert not [ln for ln in lines if ln.startswith("RESULT DISAGREEMENT")]

    # Render times and the ratios, which must be those of the printed medians (2 decimals).
    m = result_line(
        lines,
        rf"^RESULT render 640x480 \(8 objects \+ hand \+ table, one core, .*\): MuJoCo RGB\+depth {NUM} ms, "
        rf"MuJoCo RGB\+depth\+seg {NUM} ms, Open3D raycast \(depth\+ids, scene build per frame\) {NUM} ms; "
        r"target MuJoCo RGB\+depth <= 50 ms: (PASS|FAIL)$",
    )
    rgbd, seg, o3d = (positive(m.group(i)) for i in (1, 2, 3))
    m = result_line(
        lines,
        rf"^RESULT render ratio Open3D raycast \(depth\+ids\) / MuJoCo \(RGB\+depth\) = {NUM}x, "
        rf"/ MuJoCo \(RGB\+depth\+seg\) = {NUM}x$",
    )
    r_rgbd, r_seg = positive(m.group(1)), positive(m.group(2))
    assert r_rgbd == pytest.approx(o3d / rgbd, rel=0.02, abs=0.01)
    assert r_seg == pytest.approx(o3d / seg, rel=0.02, abs=0.01)

    # The depth and instance agreement were checked, on most of the image.
    m = result_line(
        lines,
        rf"^RESULT render agreement MuJoCo vs Open3D: depth checked on (\d+) pixels, median \|diff\| {NUM} mm "
        rf"\(< 1 mm: (PASS|FAIL)\); instance ids {NUM} % of (\d+) pixels \(> 99 %: (PASS|FAIL)\); Open3D t_hit "
        r"(is z-depth|converted to z-depth)",
    )
    pixels, median_mm, depth_ok = int(m.group(1)), float(m.group(2)), m.group(3)
    inst_pct, seen, inst_ok = float(m.group(4)), int(m.group(5)), m.group(6)
    assert pixels > 0.1 * 640 * 480 and seen >= pixels
    assert median_mm < 1.0 and depth_ok == "PASS"
    assert inst_pct > 99.0 and inst_ok == "PASS"

    # Generation: 4 demonstrations with 2 workers (quick), 2 with 1 worker, not pinned.
    m = result_line(
        lines,
        rf"^RESULT generation stack_small_on_large \(not pinned, (\d+) CPUs\): workers=2 4 demos in {NUM} s, "
        rf"{NUM} s per demo; workers=1 {NUM} s per demo over 2; parallel speed-up \(s per demo, workers=1 / "
        rf"workers=2\) {NUM}x$",
    )
    assert int(m.group(1)) >= 1
    total, per_demo = positive(m.group(2)), positive(m.group(3))
    positive(m.group(4)), positive(m.group(5))
    assert per_demo == pytest.approx(total / 4, rel=0.05, abs=0.01)
    m = result_line(
        lines,
        rf"^RESULT generation 80 demos with 2 workers: {NUM} s \(extrapolated linearly from 4\); target <= 240 s: "
        r"(PASS|FAIL); task criterion met by (\d+)/4 demos \((\d+) written\)$",
    )
    assert positive(m.group(1)) == pytest.approx(per_demo * 80, rel=0.05)
    assert int(m.group(4)) == 4  # every demonstration was written
    assert 0 <= int(m.group(3)) <= 4
