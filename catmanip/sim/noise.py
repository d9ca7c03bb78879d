# SPDX-License-Identifier: BSD-3-Clause
"""A simple structured-light / stereo depth-sensor noise model for rendered depth images.

:func:`apply_depth_noise` turns an exact rendered depth image (float32 metres, 0 = nothing) into one that
looks like a RealSense-class sensor's, in four switchable stages applied in this order:

1. **Axial noise** (``sigma_at_1m``): Gaussian, standard deviation ``sigma_at_1m * z**2`` (z in metres), as
   for a triangulating sensor whose disparity noise is constant.
2. **Edge dropout** (``edge_dropout``): pixels at depth discontinuities -- a 4-neighbour whose exact depth
   differs by more than ``edge_threshold`` metres, or an invalid 4-neighbour -- are dropped with
   probability ``edge_dropout_prob`` each, as at silhouettes where the projector and camera disagree.
3. **Holes** (``holes``): a random number of small filled ellipses of invalid pixels (specular spots, dark
   or absorbing patches).
4. **Quantisation** (``quantize_mm``): depth rounded to whole millimetres, as in a 16-bit millimetre PNG.

Invalid pixels (0 in the input, or non-finite or negative) stay 0; a pixel is never made valid. The function
is pure: it returns a new array and draws all randomness from ``rng``, so equal generator states give
equal outputs.
"""

from __future__ import annotations

import numpy as np

from catmanip.exceptions import InputError

__all__ = ["apply_depth_noise"]


def _discontinuities(depth: np.ndarray, valid: np.ndarray, threshold: float) -> np.ndarray:
    """(H, W) bool: valid pixels with a 4-neighbour that is invalid or differs by more than ``threshold``."""
    edge = np.zeros(depth.shape, dtype=bool)
    jump_v = (np.abs(np.diff(depth, axis=0)) > threshold) | (valid[1:] != valid[:-1])
    jump_h = (np.abs(np.diff(depth, axis=1)) > threshold) | (valid[:, 1:] != valid[:, :-1])
    edge[1:] |= jump_v
    edge[:-1] |= jump_v
    edge[:, 1:] |= jump_h
    edge[:, :-1] |= jump_h
    return edge & valid


def apply_depth_noise(
    depth: np.ndarray,
    rng: np.random.Generator,
    *,
    sigma_at_1m: float = 0.0015,
    edge_dropout: bool = True,
    edge_threshold: float = 0.02,
    edge_dropout_prob: float = 0.5,
    holes: bool = True,
    num_holes: tuple[int, int] = (1, 4),
    hole_radius_px: tuple[float, float] = (2.0, 8.0),
    quantize_mm: bool = True,
) -> np.ndarray:
    """Adds sensor-like noise to a depth image (see the module docstring for the model).

    Args:
        depth: (H, W) float32 or float64 depth in metres (camera-frame z); 0, negative or non-finite =
            invalid.
        rng: Random generator; all randomness comes from it.
        sigma_at_1m: Axial standard deviation at 1 m, metres; it grows with z**2. 0 switches it off.
        edge_dropout: Drop pixels at depth discontinuities.
        edge_threshold: Depth jump between 4-neighbours that makes an edge, metres.
        edge_dropout_prob: Probability that an edge pixel is dropped.
        holes: Punch random elliptical holes.
        num_holes: (min, max) number of holes, inclusive.
        hole_radius_px: (min, max) semi-axes of the holes, pixels (uniform, independently per axis).
        quantize_mm: Round to whole millimetres.

    Returns:
        A new (H, W) float32 array, metres, 0 = invalid.

    Raises:
        InputError: ``depth`` is not a 2-D float array, ``rng`` is not a Generator, or a parameter is out of
            range.
    """
    if not isinstance(depth, np.ndarray) or depth.ndim != 2 or depth.dtype.kind != "f":
        raise InputError(
            f"depth: expected an (H, W) float array in metres, got {getattr(depth, 'dtype', type(depth).__name__)} "
            f"{getattr(depth, 'shape', '')}"
        )
    if not isinstance(rng, np.random.Generator):
        raise InputError(f"rng: expected a numpy.random.Generator, got {type(rng).__name__}")
    if not (sigma_at_1m >= 0 and edge_threshold > 0 and 0 <= edge_dropout_prob <= 1):
        raise InputError(
            "expected sigma_at_1m >= 0, edge_threshold > 0 and 0 <= edge_dropout_prob <= 1, got "
            f"{sigma_at_1m}, {edge_threshold}, {edge_dropout_prob}"
        )
    lo_n, hi_n = (int(v) for v in num_holes)
    lo_r, hi_r = (float(v) for v in hole_radius_px)
    if not (0 <= lo_n <= hi_n and 0 < lo_r <= hi_r):
        raise InputError(
            f"expected 0 <= num_holes[0] <= num_holes[1] and 0 < radii, got {num_holes}, {hole_radius_px}"
        )

    exact = np.asarray(depth, dtype=np.float64)
    valid = np.isfinite(exact) & (exact > 0)
    z = np.where(valid, exact, 0.0)
    out = z.copy()
    if sigma_at_1m > 0:
        out += rng.standard_normal(z.shape) * (sigma_at_1m * z * z)
    keep = valid.copy()
    if edge_dropout and edge_dropout_prob > 0:
        edge = _discontinuities(z, valid, edge_threshold)
        keep &= ~(edge & (rng.random(z.shape) < edge_dropout_prob))
    if holes and hi_n > 0:
        height, width = z.shape
        for _ in range(int(rng.integers(lo_n, hi_n + 1))):
            cu, cv = rng.uniform(0, width), rng.uniform(0, height)
            a, b = rng.uniform(lo_r, hi_r, size=2)
            theta = rng.uniform(0, np.pi)
            r = int(np.ceil(max(a, b)))
            u0, u1 = max(int(cu) - r, 0), min(int(cu) + r + 1, width)
            v0, v1 = max(int(cv) - r, 0), min(int(cv) + r + 1, height)
            if u0 >= u1 or v0 >= v1:
                continue
            vv, uu = np.mgrid[v0:v1, u0:u1]
            du, dv = uu - cu, vv - cv
            c, s = np.cos(theta), np.sin(theta)
            x, y = c * du + s * dv, -s * du + c * dv
            keep[v0:v1, u0:u1] &= (x / a) ** 2 + (y / b) ** 2 > 1.0
    if quantize_mm:
        out = np.round(out * 1000.0) / 1000.0
    keep &= out > 0
    return np.where(keep, out, 0.0).astype(np.float32)
