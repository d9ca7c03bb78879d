# SPDX-License-Identifier: BSD-3-Clause
"""Restricts a benchmark to one CPU core. Import it before numpy, scipy, torch or open3d: their thread
pools read these variables at start-up, and threads inherit the affinity of the thread that creates them."""

from __future__ import annotations

import os

for _var in (
    "OMP_NUM_THREADS",
    "OPENBLAS_NUM_THREADS",
    "MKL_NUM_THREADS",
    "NUMEXPR_NUM_THREADS",
    "VECLIB_MAXIMUM_THREADS",
):
    os.environ[_var] = "1"

#: How the process was restricted, for the benchmark's header line.
PINNED = "not pinned (no sched_setaffinity)"
if hasattr(os, "sched_setaffinity"):
    _cpu = min(os.sched_getaffinity(0))
    os.sched_setaffinity(0, {_cpu})
    PINNED = f"pinned to cpu {_cpu}"
