# SPDX-License-Identifier: BSD-3-Clause
"""Shared fixtures: the real sensor frames in ../shared/data (skipped with a reason where absent) and the
robots (one instance per test module, as each module had before)."""

from __future__ import annotations

from pathlib import Path

import pytest

from catmanip.exceptions import RendererError
from catmanip.sim.gl import select_gl_backend
from catmanip.testing import MILK_PCD, MUG_PCD

# MuJoCo reads MUJOCO_GL on its first import and catmanip never sets it behind the caller's back: the suite
# makes rendering's set-up call once, here, before any test imports mujoco. Where no headless back-end works,
# the rendering tests skip (test_sim_world, test_sim_demos, test_bench_sim call it again and say why).
try:
    select_gl_backend()
except RendererError:
    pass


def _real(path: Path) -> Path:
    if not path.is_file():
        pytest.skip(f"real sensor data not available: {path} (../shared/data is absent)")
    return path


@pytest.fixture
def milk_pcd() -> Path:
    return _real(MILK_PCD)


@pytest.fixture
def mug_pcd() -> Path:
    return _real(MUG_PCD)


@pytest.fixture(scope="module")
def iiwa():
    """The iiwa14 with its gripper (``catmanip.robot.load_iiwa14``)."""
    from catmanip.robot import load_iiwa14

    return load_iiwa14()


@pytest.fixture(scope="module")
def panda():
    """example-robot-data's Panda (``catmanip.robot.load_panda``)."""
    from catmanip.robot import load_panda

    return load_panda()
