#!/usr/bin/env python3
# SPDX-License-Identifier: BSD-3-Clause
"""Exact kNN benchmark (k = 20, self query) on one CPU core: catmanip vs scipy cKDTree vs torch; and a
large-k case (k = N) against numpy brute force.

Cases: (a) 1,024 uniform random points, (b) 100,000 uniform random points (2,000 with ``--quick``), both in
the unit cube, float32; (c) a 16^3 integer lattice (4,096 points, many exact distance ties), a correctness
check of the tie handling, timed too.

- catmanip: ``catmanip.perception.knn(points, 20)`` (kd-tree build + query);
- scipy: ``cKDTree(points).query(points, 20, workers=1)`` (build + query);
- torch: ``torch.cdist(chunk, points)`` + ``topk(20, largest=False)`` over query chunks of at most
  ``CHUNK_BYTES`` of distances (< 2 GB in all). For large inputs only ``--torch-chunks`` evenly spaced chunks
  are timed and the time is extrapolated to all queries (said in the output).

Large k: (d) 10,000 uniform random points (1,000 with ``--quick``), every point's N neighbours (k = N), where
catmanip switches from its kd-tree to brute force:

- catmanip: ``catmanip.perception.knn(points, N)``;
- numpy: per chunk of queries, the float32 squared distances (the same formula as catmanip), then
  ``np.argpartition`` for the k nearest and a stable ``np.argsort`` of those.

catmanip's indices must equal cKDTree's; a position may differ only where both neighbours are at exactly the
same (float64) distance from the query (an exact tie; catmanip breaks ties by increasing index, cKDTree in
its own order). Against numpy the distances must be equal and the indices may differ only at equal float32
distances (argpartition orders ties arbitrarily). The script exits 1 when any other difference is found. Wall times are printed, never
asserted. Each method has one untimed warm-up call, then ``--repeats`` rounds in which each runs once in turn
(interleaved); medians are printed.
"""

from __future__ import annotations

from _one_core import PINNED as _PINNED  # first: restricts the process to one core

# isort: split
import argparse
import sys
from typing import Any

import numpy as np
import torch
from _timing import timed_interleaved
from scipy.spatial import cKDTree

import catmanip.perception as cp

torch.set_num_threads(1)
try:
    torch.set_num_interop_threads(1)
except RuntimeError:  # already set (parallel work has started)
    pass

K = 20
NUMPY_CHUNK_BYTES = 256 * 1024**2  # float32 distances per numpy chunk in the large-k case
CHUNK_BYTES = 512 * 1024**2  # float32 distances per torch chunk (cdist's own temporaries stay well < 2 GB)


def torch_knn(pts: torch.Tensor, k: int, chunk: int, starts: list[int]) -> torch.Tensor:
    """cdist + topk for the query chunks beginning at ``starts``; returns their (rows, k) indices."""
    out = []
    for s in starts:
        d = torch.cdist(pts[s : s + chunk], pts)
        out.append(torch.topk(d, k, dim=1, largest=False, sorted=True).indices)
    return torch.cat(out)


def compare(
    points: np.ndarray, idx: np.ndarray, ref: np.ndarray, rows: np.ndarray | None = None
) -> dict[str, int]:
    """Positions where ``idx`` differs from ``ref`` (rows = the query rows of idx), split into exact ties and
    real differences by the float64 distances of the two neighbours."""
    rows = np.arange(idx.shape[0]) if rows is None else rows
    ref = ref[rows]
    diff = idx != ref
    p64 = points.astype(np.float64)
    q = p64[rows][:, None, :]
    d_idx = ((p64[idx] - q) ** 2).sum(axis=2)
    d_ref = ((p64[ref] - q) ** 2).sum(axis=2)
    ties = diff & (d_idx == d_ref)
    return {
        "positions": int(idx.size),
        "differ": int(diff.sum()),
        "ties": int(ties.sum()),
        "mismatch": int((diff & ~ties).sum()),
    }


def run_case(name: str, points: np.ndarray, repeats: int, torch_chunks: int) -> dict[str, Any]:
    n = points.shape[0]
    pts_t = torch.from_numpy(points)
    chunk = max(1, min(n, CHUNK_BYTES // (4 * n)))
    all_starts = list(range(0, n, chunk))
    if len(all_starts) <= torch_chunks:
        starts, fraction = all_starts, 1.0
    else:
        pick = np.unique(np.linspace(0, len(all_starts) - 1, torch_chunks).round().astype(int))
        starts = [all_starts[i] for i in pick]
        fraction = sum(min(chunk, n - s) for s in starts) / n
    med, res = timed_interleaved(
        {
            "cat": lambda: cp.knn(points, K),
            "ckd": lambda: cKDTree(points).query(points, K, workers=1),
            "torch": lambda: torch_knn(pts_t, K, chunk, starts),
        },
        repeats,
    )
    cat, (_, ckd_idx), t_idx = res["cat"], res["ckd"], res["torch"]
    cat_ms, ckd_ms, torch_ms = med["cat"], med["ckd"], med["torch"] / fraction
    cat_vs_ckd = compare(points, cat.indices.astype(np.int64), ckd_idx)
    # catmanip's own invariants: self first, rows sorted by distance.
    sorted_rows = bool(np.all(np.diff(cat.sq_distances, axis=1) >= 0))
    self_first = bool(np.all(cat.sq_distances[:, 0] == 0))
    t_rows = np.concatenate([np.arange(s, min(s + chunk, n)) for s in starts])
    torch_vs_ckd = compare(points, t_idx.numpy().astype(np.int64), ckd_idx, t_rows)
    return {
        "name": name,
        "n": n,
        "cat_ms": cat_ms,
        "ckd_ms": ckd_ms,
        "torch_ms": torch_ms,
        "torch_fraction": fraction,
        "torch_chunk": chunk,
        "torch_chunks": len(starts),
        "torch_total_chunks": len(all_starts),
        "cat_vs_ckd": cat_vs_ckd,
        "torch_vs_ckd": torch_vs_ckd,
        "sorted": sorted_rows,
        "self_first": self_first,
    }


def numpy_knn(points: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Brute-force kNN of every point: float32 squared distances, argpartition, then a stable argsort."""
    n = points.shape[0]
    chunk = max(1, NUMPY_CHUNK_BYTES // (4 * n))
    idx = np.empty((n, k), np.int64)
    d2 = np.empty((n, k), np.float32)
    for s in range(0, n, chunk):
        q = points[s : s + chunk]
        d = (q[:, None, 0] - points[None, :, 0]) ** 2
        d += (q[:, None, 1] - points[None, :, 1]) ** 2
        d += (q[:, None, 2] - points[None, :, 2]) ** 2
        part = np.argpartition(d, k - 1, axis=1)[:, :k]
        dp = np.take_along_axis(d, part, axis=1)
        order = np.argsort(dp, axis=1, kind="stable")
        idx[s : s + chunk] = np.take_along_axis(part, order, axis=1)
        d2[s : s + chunk] = np.take_along_axis(dp, order, axis=1)
    return idx, d2


def run_large_k(points: np.ndarray, repeats: int) -> dict[str, Any]:
    """catmanip vs numpy brute force for k = N; checks catmanip's rows against numpy's and themselves."""
    n = points.shape[0]
    med, res = timed_interleaved(
        {"cat": lambda: cp.knn(points, n), "numpy": lambda: numpy_knn(points, n)}, repeats
    )
    cat, (np_idx, np_d2) = res["cat"], res["numpy"]
    idx, d2 = cat.indices, cat.sq_distances
    mismatch = int((d2 != np_d2).sum())  # numpy's sorted distances, exactly
    ties = 0
    for s in range(0, n, 500):  # in row blocks: the (N, N) temporaries stay small
        rows = slice(s, min(s + 500, n))
        q, nb = points[rows], points[idx[rows]]
        own = (
            (q[:, None, 0] - nb[..., 0]) ** 2
            + (q[:, None, 1] - nb[..., 1]) ** 2
            + (q[:, None, 2] - nb[..., 2]) ** 2
        )
        mismatch += int((own != d2[rows]).sum())  # each index is at the distance reported for it
        mismatch += int((np.sort(idx[rows], axis=1) != np.arange(n)).sum())  # every point once (k = N)
        tied = d2[rows, 1:] == d2[rows, :-1]
        mismatch += int((tied & (idx[rows, 1:] < idx[rows, :-1])).sum())  # ties by increasing index
        # numpy's argpartition orders equal distances freely: those positions may hold other indices
        ties += int((idx[rows] != np_idx[rows]).sum())
    return {"n": n, "k": n, "cat_ms": med["cat"], "np_ms": med["numpy"], "ties": ties, "mismatch": mismatch}


def fmt_ms(v: float) -> str:
    return f"{v:.1f}" if v >= 10 else f"{v:.3f}"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="2,000 points instead of 100,000, 2 repeats")
    ap.add_argument("--repeats", type=int, default=None, help="timed calls per method and case (default 5)")
    ap.add_argument("--large", type=int, default=None, help="size of case (b) (default 100000, 2000 quick)")
    ap.add_argument("--large-k", type=int, default=None, help="N = k of case (d) (default 10000, 1000 quick)")
    ap.add_argument(
        "--torch-chunks",
        type=int,
        default=8,
        help="query chunks timed for torch when there are more (then extrapolated; default 8)",
    )
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    repeats = args.repeats if args.repeats is not None else (2 if args.quick else 5)
    large = args.large if args.large is not None else (2_000 if args.quick else 100_000)
    large_k = args.large_k if args.large_k is not None else (1_000 if args.quick else 10_000)
    if repeats < 1 or large <= K or args.torch_chunks < 1 or large_k < 2:
        ap.error("--repeats >= 1, --large > 20, --large-k >= 2 and --torch-chunks >= 1 expected")

    rng = np.random.default_rng(args.seed)
    g = np.arange(16, dtype=np.float32)
    lattice = np.ascontiguousarray(np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3))
    cases = [
        ("random-1024", rng.random((1024, 3), dtype=np.float32)),
        (f"random-{large}", rng.random((large, 3), dtype=np.float32)),
        ("lattice-16^3 (ties)", lattice),
    ]
    print(
        f"bench_knn: exact kNN k={K}, self query, float32, one core ({_PINNED}; torch threads "
        f"{torch.get_num_threads()}, cKDTree workers=1), repeats={repeats} (+1 untimed warm-up), interleaved, medians; "
        "every method includes its own build (kd-tree) time"
    )
    results = []
    problems = []
    for name, pts in cases:
        r = run_case(name, pts, repeats, args.torch_chunks)
        results.append(r)
        c, t = r["cat_vs_ckd"], r["torch_vs_ckd"]
        agree = 100.0 * (c["positions"] - c["mismatch"]) / c["positions"]
        print(f"\ncase {name}: {r['n']} points")
        print(
            f"  median ms: catmanip {fmt_ms(r['cat_ms'])}, cKDTree {fmt_ms(r['ckd_ms'])}, torch "
            f"{fmt_ms(r['torch_ms'])}"
            + (
                ""
                if r["torch_fraction"] == 1.0
                else f" (extrapolated from {r['torch_chunks']} of {r['torch_total_chunks']} chunks of {r['torch_chunk']} "
                f"queries = {100 * r['torch_fraction']:.1f} % of the queries)"
            )
        )
        print(
            f"  ratios: cKDTree/catmanip {r['ckd_ms'] / r['cat_ms']:.2f}x, torch/catmanip "
            f"{r['torch_ms'] / r['cat_ms']:.1f}x"
        )
        print(
            f"  indices catmanip vs cKDTree: {c['differ']} of {c['positions']} differ, {c['ties']} at exact "
            f"distance ties, {c['mismatch']} real differences -> agreement {agree:.4f} % (ties allowed)"
        )
        print(
            f"  indices torch vs cKDTree (on the timed rows, informational; cdist uses a matmul formula in "
            f"float32): {t['differ']} differ, {t['ties']} ties, {t['mismatch']} real differences"
        )
        if c["mismatch"] or not r["sorted"] or not r["self_first"]:
            problems.append(
                f"{name}: catmanip differs from cKDTree at {c['mismatch']} positions beyond ties "
                f"(rows sorted {r['sorted']}, self first {r['self_first']})"
            )

    big = run_large_k(rng.random((large_k, 3), dtype=np.float32), repeats)
    print(f"\ncase large-k random-{big['n']}: {big['n']} points, k = N (catmanip uses brute force here)")
    print(
        f"  median ms: catmanip {fmt_ms(big['cat_ms'])}, numpy brute force (argpartition + argsort) "
        f"{fmt_ms(big['np_ms'])}; numpy/catmanip {big['np_ms'] / big['cat_ms']:.2f}x"
    )
    print(
        f"  catmanip vs numpy: {big['mismatch']} differences in distances, neighbours or tie order; indices "
        f"differ at {big['ties']} positions, all between neighbours at equal float32 distances"
    )
    if big["mismatch"]:
        problems.append(f"large-k random-{big['n']}: {big['mismatch']} differences from numpy brute force")

    print()
    for r in results:
        c = r["cat_vs_ckd"]
        agree = 100.0 * (c["positions"] - c["mismatch"]) / c["positions"]
        extrap = (
            ""
            if r["torch_fraction"] == 1.0
            else f" (torch extrapolated from {100 * r['torch_fraction']:.1f} % of queries)"
        )
        rc = r["ckd_ms"] / r["cat_ms"]
        rt = r["torch_ms"] / r["cat_ms"]
        print(
            f"RESULT knn {r['name']} k={K}: catmanip {fmt_ms(r['cat_ms'])} ms, cKDTree {fmt_ms(r['ckd_ms'])} ms, "
            f"torch {fmt_ms(r['torch_ms'])} ms{extrap}; cKDTree/catmanip {rc:.2f}x (target >= 1: "
            f"{'PASS' if rc >= 1 else 'FAIL'}), torch/catmanip {rt:.1f}x (target > 1: "
            f"{'PASS' if rt > 1 else 'FAIL'}); indices equal to cKDTree {agree:.4f} % "
            f"({c['ties']} exact ties, {c['mismatch']} mismatches)"
        )
    rn = big["np_ms"] / big["cat_ms"]
    print(
        f"RESULT knn large-k random-{big['n']} k={big['k']}: catmanip {fmt_ms(big['cat_ms'])} ms, numpy brute "
        f"force {fmt_ms(big['np_ms'])} ms; numpy/catmanip {rn:.2f}x (target >= 1: {'PASS' if rn >= 1 else 'FAIL'}); "
        f"{big['mismatch']} mismatches ({big['ties']} positions reordered among equal distances)"
    )
    print(f"RESULT knn repeats={repeats}, one core ({_PINNED}), medians, build + query for every method")
    for p in problems:
        print(f"RESULT DISAGREEMENT {p}")
    print(
        f"RESULT status {'FAIL (catmanip disagrees with cKDTree)' if problems else 'OK (indices agree up to ties)'}"
    )
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
