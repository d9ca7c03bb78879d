# SPDX-License-Identifier: BSD-3-Clause
"""Argument checks shared by the modules (private)."""

from __future__ import annotations

import json

import numpy as np

from catmanip.exceptions import InputError

#: Tolerance on |R^T R - I| and |det R - 1| of a rigid transform.
RIGID_TOL = 1e-6


def check_transform(
    value: object, what: str, *, tol: float = RIGID_TOL, readonly: bool = False
) -> np.ndarray:
    """``value`` as a float64 (4, 4) rigid transform (a copy), or :class:`InputError` saying what is wrong.

    Checks: a finite (4, 4) array whose top-left 3x3 is a rotation (orthonormal, determinant +1, within
    ``tol``) and whose last row is (0, 0, 0, 1).
    """
    try:
        T = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(
            f"{what}: expected a 4x4 rigid transform (a pose), got {type(value).__name__}"
        ) from None
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise InputError(
            f"{what}: expected a finite 4x4 rigid transform (a pose), got "
            f"{'shape ' + str(T.shape) if T.shape != (4, 4) else 'NaN or inf entries'}"
        )
    R = T[:3, :3]
    ortho = float(np.abs(R.T @ R - np.eye(3)).max())
    det = float(np.linalg.det(R))
    if ortho > tol or abs(det - 1.0) > tol or float(np.abs(T[3] - [0.0, 0.0, 0.0, 1.0]).max()) > 1e-9:
        raise InputError(
            f"{what}: the rotation part is not a proper rotation (max |R^T R - I| = {ortho:.3g}, det = {det:.6g}; "
            f"expected orthonormal, det +1) or the last row {T[3].tolist()} is not (0, 0, 0, 1); "
            "re-orthonormalise it (e.g. with an SVD)"
        )
    if readonly:
        T.setflags(write=False)
    return T


def json_kind(value: object) -> str:
    """How a parsed JSON value reads in a message: ``true (a boolean)``, ``"615" (a string)``, ``null``, ..."""
    if isinstance(value, bool):
        return f"{str(value).lower()} (a boolean)"
    if isinstance(value, str):
        return f"{json.dumps(value)[:40]} (a string)"
    if value is None:
        return "null"
    if isinstance(value, dict):
        return "an object"
    if isinstance(value, list):
        return f"a list of {len(value)}"
    return f"{value!r:.40}"


def json_number_error(value: object) -> str | None:
    """Why a parsed JSON value is not a number (booleans and strings are not), or None if it is one.

    Looks into nested lists, naming the first entry that is not a number by its index (``[1][2]: ...``).
    """
    if isinstance(value, list):
        for i, item in enumerate(value):
            why = json_number_error(item)
            if why is not None:
                return f"[{i}]{'' if why.startswith('[') else ': '}{why}"
        return None
    if isinstance(value, bool) or not isinstance(value, int | float):
        return f"expected a number, got {json_kind(value)}"
    return None


def check_json_numbers(value: object, what: str) -> None:
    """Raises :class:`InputError` naming ``what`` if a parsed JSON value, a number or nested lists of numbers,
    holds anything else: a boolean (``true`` is not 1), a string (``"615"`` is not 615), null, an object."""
    why = json_number_error(value)
    if why is not None:
        raise InputError(f"{what}{'' if why.startswith('[') else ': '}{why}")


def check_json_transform(
    value: object, what: str, *, tol: float = RIGID_TOL, readonly: bool = False
) -> np.ndarray:
    """:func:`check_transform` for a pose read from JSON: a 4x4 list of numbers, no booleans or strings."""
    if isinstance(value, list):  # anything else is refused by check_transform as not a 4x4 array
        check_json_numbers(value, what)
    return check_transform(value, what, tol=tol, readonly=readonly)
