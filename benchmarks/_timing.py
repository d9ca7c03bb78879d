# SPDX-License-Identifier: BSD-3-Clause
"""Interleaved timing shared by the benchmarks."""

from __future__ import annotations

import gc
import statistics
import time
from collections.abc import Callable
from typing import Any


def timed_interleaved(
    fns: dict[str, Callable[[], Any]], repeats: int
) -> tuple[dict[str, float], dict[str, Any]]:
    """One untimed warm-up call each, then ``repeats`` rounds in which every method runs once in turn
    (interleaved, so that a burst of load from other processes hits all methods alike), with the GC off.
    Returns (median ms per method, last result per method)."""
    results = {name: fn() for name, fn in fns.items()}
    times: dict[str, list[float]] = {name: [] for name in fns}
    gc.collect()
    gc.disable()
    try:
        for _ in range(repeats):
            for name, fn in fns.items():
                t0 = time.perf_counter()
                results[name] = fn()
                times[name].append((time.perf_counter() - t0) * 1e3)
    finally:
        gc.enable()
    return {name: statistics.median(t) for name, t in times.items()}, results
