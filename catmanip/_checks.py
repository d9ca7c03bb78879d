# SPDX-License-Identifier: BSD-3-Clause
"""Argument checks shared by the modules (private)."""

from __future__ import annotations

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
