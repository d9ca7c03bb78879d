# SPDX-License-Identifier: BSD-3-Clause
"""Type and range checks of the numbers handed to the compiled core (private).

The bindings convert with pybind11, which raises its own ``TypeError`` for an integer that does not fit a C
int and silently truncates nothing but accepts ``True`` as 1; these checks run first, so every bad number is
an :class:`~catmanip.InputError` naming the argument, the range and what came.
"""

from __future__ import annotations

import math
import numbers

from catmanip.exceptions import InputError

#: Largest value of a C int (the core's counts and iteration limits).
INT_MAX = 2**31 - 1


def _got(value: object) -> str:
    if isinstance(value, bool | numbers.Number | str):
        return repr(value)
    return f"a {type(value).__name__}"


def integer(value: object, name: str, lo: int, hi: int) -> int:
    """``value`` as an int in [lo, hi]: an integer (Python or numpy), or a float without a fractional part;
    booleans, strings and fractional values are refused."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InputError(f"{name}: expected an integer from {lo} to {hi}, got {_got(value)}")
    if isinstance(value, numbers.Integral):
        n = int(value)
    else:
        v = float(value)
        if not (math.isfinite(v) and v.is_integer()):
            raise InputError(
                f"{name}: expected an integer from {lo} to {hi}, got {value!r} (not a whole number)"
            )
        n = int(v)
    if not lo <= n <= hi:
        raise InputError(f"{name}: expected an integer from {lo} to {hi}, got {n}")
    return n


def real(
    value: object,
    name: str,
    *,
    low: float = -math.inf,
    high: float = math.inf,
    low_open: bool = False,
    high_open: bool = False,
    finite: bool = True,
    unit: str = "",
) -> float:
    """``value`` as a float in the interval from ``low`` to ``high`` (ends open or closed): a real number
    (Python or numpy), not NaN, finite unless ``finite`` is False; booleans and strings are refused."""
    lo = f"{'>' if low_open else '>='} {low:g}" if low > -math.inf else ""
    hi = f"{'<' if high_open else '<='} {high:g}" if high < math.inf else ""
    what = " and ".join(p for p in (lo, hi) if p)
    expected = (
        f"a {'finite ' if finite else ''}number{' ' + what if what else ''}{' ' + unit if unit else ''}"
    )
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InputError(f"{name}: expected {expected}, got {_got(value)}")
    v = float(value)
    if math.isnan(v) or (finite and math.isinf(v)):
        raise InputError(f"{name}: expected {expected}, got {v}")
    if v < low or v > high or (low_open and v == low) or (high_open and v == high):
        raise InputError(f"{name}: expected {expected}, got {v:g}")
    return v
