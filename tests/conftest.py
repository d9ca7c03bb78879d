# SPDX-License-Identifier: BSD-3-Clause
"""Shared fixtures: the real sensor frames in ../shared/data (skipped with a reason where absent)."""

from __future__ import annotations

from pathlib import Path

import pytest

from catmanip.testing import MILK_PCD, MUG_PCD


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
