# SPDX-License-Identifier: BSD-3-Clause
"""Worker processes for the batch commands (``catmanip generate``, ``catmanip label``): one way to run a
function over many jobs, in this process or in a pool, that Ctrl-C stops cleanly."""

from __future__ import annotations

import contextlib
import multiprocessing
import signal
import threading
from collections.abc import Callable, Iterator
from typing import Any, TypeVar

R = TypeVar("R")


def _ignore_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)


@contextlib.contextmanager
def _sigint_ignored() -> Iterator[None]:
    """SIGINT ignored while worker processes start (they inherit it through exec); only the main thread may
    set it."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _call(job: tuple[Callable[..., Any], tuple]) -> Any:
    function, args = job
    return function(*args)


@contextlib.contextmanager
def results_as_finished(function: Callable[..., R], jobs: list[tuple], workers: int) -> Iterator[Iterator[R]]:
    """``function(*args)`` for every ``args`` of ``jobs``, yielded as they finish: in this process when
    ``workers`` is 1 (in order), else in a pool of that many fresh interpreters (``spawn``: no state
    inherited, so that each picks its own GL context).

    ``function`` must be a module-level function (the workers import it by name). The workers ignore
    SIGINT: Ctrl-C reaches this process only, which then terminates the pool before the KeyboardInterrupt
    goes on; what the unfinished jobs left behind is the caller's to clear.
    """
    if workers == 1 or len(jobs) <= 1:
        yield (function(*a) for a in jobs)
        return
    ctx = multiprocessing.get_context("spawn")
    with _sigint_ignored():
        pool = ctx.Pool(processes=min(workers, len(jobs)), initializer=_ignore_sigint)
    try:
        yield pool.imap_unordered(_call, [(function, a) for a in jobs])
        pool.close()
    except BaseException:
        pool.terminate()
        raise
    finally:
        pool.join()
