# SPDX-License-Identifier: BSD-3-Clause
"""The committed type stub of the compiled module is what pybind11-stubgen generates from it."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_stub_matches_module(tmp_path):
    pytest.importorskip("pybind11_stubgen")
    ruff = shutil.which("ruff", path=str(Path(sys.executable).parent))
    if ruff is None:
        pytest.skip("ruff is not installed beside this interpreter")
    subprocess.run(
        [sys.executable, "-m", "pybind11_stubgen", "catmanip._perception", "-o", str(tmp_path)],
        check=True,
        capture_output=True,
    )
    stub = tmp_path / "catmanip" / "_perception.pyi"
    subprocess.run([ruff, "format", "-q", str(stub)], check=True)
    committed = (ROOT / "catmanip" / "_perception.pyi").read_text()
    assert stub.read_text() == committed, "catmanip/_perception.pyi is stale: run scripts/gen_stubs.sh"
    assert "def segment_scene(" in committed and "class SceneParams" in committed
