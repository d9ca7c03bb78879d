# SPDX-License-Identifier: BSD-3-Clause
"""Throws thousands of random arrays (shapes, dtypes, layouts, NaN/inf patterns) at every binding of
the compiled core: each call must return or raise a catmanip error, never crash or raise anything else."""

from __future__ import annotations

import numpy as np
import pytest

from catmanip import CatmanipError
from catmanip import _native as native_module

native = native_module.native
DTYPES = [
    np.float32,
    np.float32,
    np.float32,
    np.float64,
    np.int32,
    np.uint8,
    np.uint16,
    np.bool_,
    np.complex64,
]


def random_array(rng: np.random.Generator, trailing3: bool) -> object:
    """A random array, biased toward almost-valid point clouds."""
    kind = rng.integers(0, 10)
    if kind == 0:
        return [1.0, 2.0, 3.0] if rng.integers(2) else None
    if kind == 1 and trailing3:  # a valid cloud: finite float32, (N, 3) or organized (H, W, 3)
        shape = [int(rng.integers(0, 40)) for _ in range(int(rng.integers(1, 3)))] + [3]
        return np.ascontiguousarray(rng.normal(0, 1, shape), dtype=np.float32)
    ndim = int(rng.integers(0, 5))
    shape = [int(rng.integers(0, 40)) for _ in range(ndim)]
    if trailing3 and ndim >= 2 and rng.random() < 0.8:
        shape[-1] = 3
    dtype = DTYPES[int(rng.integers(len(DTYPES)))]
    scale = rng.choice([1e-6, 1, 1e3, 1e30]) if np.dtype(dtype).kind in "fc" else 100
    with np.errstate(invalid="ignore", over="ignore"):
        a = np.asarray((rng.normal(0, 1, shape) * scale).astype(dtype))
    if a.dtype.kind == "f" and a.size:
        pattern = rng.integers(0, 4)
        if pattern == 1:
            a.flat[rng.integers(0, a.size, max(1, a.size // 5))] = np.nan
        elif pattern == 2:
            a.flat[rng.integers(0, a.size, 1)] = np.inf
        elif pattern == 3:
            a[...] = np.nan
    if ndim >= 2 and rng.random() < 0.2:
        a = a[::2]  # non-contiguous
    if ndim >= 2 and rng.random() < 0.1:
        a = np.asfortranarray(a)
    return a


def call(outcomes: dict[str, dict[str, int]], fn, *args) -> None:
    """Calls ``fn``; counts under its name whether it returned ("ok") or raised a catmanip error."""
    counts = outcomes.setdefault(fn.__name__, {"ok": 0, "error": 0})
    try:
        fn(*args)
    except CatmanipError:
        counts["error"] += 1
    else:
        counts["ok"] += 1


def fuzz_cases(seed: int, n: int):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield rng, random_array(rng, trailing3=True)


@pytest.mark.parametrize("seed", range(4))
def test_fuzz_every_binding(seed, tmp_path):
    plane_params = native.PlaneFitParams()
    plane_params.max_iterations = 20
    seg_params = native.SegmentationParams()
    seg_params.min_points = 1
    scene_params = native.SceneParams()
    scene_params.plane.max_iterations = 20
    pca_params = native.PcaParams()
    plane = np.array([0.0, 0.0, -1.0, 1.0])
    outcomes: dict[str, dict[str, int]] = {}
    for rng, a in fuzz_cases(seed, 400):
        b = random_array(rng, trailing3=True)
        k = int(rng.integers(-2, 30))
        shaped = isinstance(a, np.ndarray) and a.ndim == 2  # width, height of a depth image
        call(
            outcomes,
            native.depth_to_cloud,
            a,
            *(a.shape[::-1] if shaped and rng.random() < 0.5 else rng.integers(-1, 40, 2).tolist()),
            100.0,
            100.0,
            10.0,
            10.0,
            float(rng.choice([1000.0, 1.0, 0.0, -1.0])),
        )
        call(
            outcomes,
            native.voxel_grid,
            a,
            b if rng.random() < 0.3 else None,
            float(rng.choice([0.01, 0.0, -1, 1e-9, 0.5])),
        )
        call(outcomes, native.fit_plane, a, plane_params)
        call(outcomes, native.segment_organized, a, plane if rng.random() < 0.8 else b, seg_params)
        call(outcomes, native.euclidean_clusters, a, plane if rng.random() < 0.5 else None, seg_params)
        call(outcomes, native.knn, a, b if rng.random() < 0.5 else a, k)
        call(outcomes, native.knn_self, a, k, bool(rng.integers(2)))
        call(outcomes, native.pca_frame, a, pca_params)
        call(outcomes, native.farthest_point_sampling, a, k)
        call(outcomes, native.random_sampling, int(rng.integers(-3, 50)), k, int(rng.integers(0, 2**63)))
        call(outcomes, native.segment_scene, a, scene_params)
        leaf = float(rng.choice([0.005, 0.0, -1.0]))
        min_points = int(rng.choice([1, 3]))  # PCL's PCA refuses clusters of fewer than 3 points
        call(outcomes, native.stock_pcl_pipeline, a, leaf, 0.01, 0.01, 0.02, min_points)
        path = str(tmp_path / "f.pcd")
        call(outcomes, native.write_pcd, path, a, b if rng.random() < 0.3 else None, "binary_compressed")
    # Every binding was reached with inputs it accepts and with inputs it rejects, so the cases exercise
    # both the computation and the checks (a binding that rejected everything would test nothing else).
    one_sided = {name: counts for name, counts in outcomes.items() if not (counts["ok"] and counts["error"])}
    assert not one_sided, f"bindings only returning or only raising: {one_sided}"


def test_fuzz_pcd_reader(tmp_path):
    """Random bytes, and valid files cut or corrupted at random places, never crash the reader."""
    rng = np.random.default_rng(0)
    pts = rng.normal(size=(20, 30, 3)).astype(np.float32)
    good = tmp_path / "good.pcd"
    outcomes = {"ok": 0, "error": 0}
    for fmt in ("ascii", "binary", "binary_compressed"):
        native.write_pcd(str(good), pts, rng.integers(0, 255, (20, 30, 3), dtype=np.uint8), fmt)
        data = bytearray(good.read_bytes())
        for _ in range(150):
            mutated = bytearray(data)
            op = rng.integers(3)
            if op == 0:
                mutated = mutated[: int(rng.integers(0, len(mutated)))]
            elif op == 1:
                for pos in rng.integers(0, len(mutated), 8):
                    mutated[pos] = int(rng.integers(0, 256))
            else:
                mutated = bytearray(rng.bytes(int(rng.integers(0, 3000))))
            bad = tmp_path / "bad.pcd"
            bad.write_bytes(bytes(mutated))
            try:
                points, _ = native.read_pcd(str(bad))
                assert points.ndim == 3 and points.shape[2] == 3
                outcomes["ok"] += 1
            except CatmanipError:
                outcomes["error"] += 1
    assert outcomes["error"] > 200  # most mutations are caught as errors
