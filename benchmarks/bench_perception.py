#!/usr/bin/env python3
# SPDX-License-Identifier: BSD-3-Clause
"""Whole-frame perception benchmark: catmanip vs the stock PCL pipeline vs Open3D, on one CPU core.

Frames (640x480): the two real PCDs in ``../shared/data/real`` beside the checkout (skipped with a note if absent) and
``--frames`` synthetic frames ``render(default_scene(seed), noise_std=0.002, seed=seed)``.

Methods, each timed from the organized float32 cloud (NaN = invalid) to object centroids + PCA:

(a) catmanip ``observe_scene(points)`` (plane -> objects -> PCA frames); wall time of the Python call and
    the C++-internal ``timings_ms['total']``;
(b) catmanip ``resample(obj.points, 1024)`` (farthest point sampling) of every object, reported apart;
(c) the stock PCL pipeline ``catmanip._perception.stock_pcl_pipeline`` (VoxelGrid 5 mm + SACSegmentation
    + EuclideanClusterExtraction + PCA, all in C++);
(d) Open3D: finite points -> ``segment_plane`` -> points > 1 cm above the plane -> ``cluster_dbscan`` ->
    numpy PCA per cluster.

Each method gets one untimed warm-up call per frame (with ``--quick`` only catmanip), then ``--repeats`` rounds in which each method runs once
in turn (interleaved, so a burst of load from other processes hits all methods alike); medians are printed,
and the best of the repeats next to them.
Wall times are never asserted; the script exits 1 only when the methods disagree grossly (catmanip finds
no object on a frame, or on a synthetic frame it misses most ground-truth objects or peer objects).
"""

from __future__ import annotations

from _one_core import PINNED as _PINNED  # first: restricts the process to one core

# isort: split
import argparse
import gc
import math
import statistics
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

# catmanip.perception first: some builds of the package hit a circular import when catmanip.io comes first.
import catmanip.perception as cp
from catmanip import _perception
from catmanip.io import DEFAULT_INTRINSICS, read_pcd
from catmanip.testing import SHARED_DATA
from catmanip.testing.synthetic import default_scene, render

try:
    import open3d as o3d

    o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)
except ImportError:  # pragma: no cover - open3d is the optional "bench" extra
    o3d = None

REAL_DIR = SHARED_DATA / "real"
REAL_FILES = ("milk_cartoon_all_small_clorox.pcd", "table_scene_mug_stereo_textured.pcd")
MILK_MAX_DEPTH = 1.4  # workspace limit (metres from the sensor) for the milk frame, all methods
NOISE_STD = 0.002
FPS_POINTS = 1024
MATCH_RADIUS = 0.03  # centroids closer than this are the same object
MIN_OBJECT_POINTS = cp.SceneParams().min_points  # full-resolution points (catmanip, Open3D, ground truth)
STOCK_LEAF = 0.005
STOCK_MIN_VOXELS = 20  # the stock pipeline's own minimum cluster size (5 mm voxels ~ 200 pixels at 1 m)
DISTANCE_THRESHOLD = 0.01
MIN_HEIGHT = 0.01


@dataclass
class Found:
    """What one method found on one frame."""

    centroids: np.ndarray  # (K, 3) float64, clusters that pass the method's size filter
    sizes: list[int]
    median_ms: float = math.nan
    min_ms: float = math.nan
    extra: dict[str, Any] = field(default_factory=dict)
    error: str | None = None

    @property
    def count(self) -> int:
        return int(self.centroids.shape[0])


@dataclass
class Frame:
    name: str
    kind: str  # "synthetic" or "real"
    points: np.ndarray  # (H, W, 3) float32, NaN invalid; what catmanip gets
    peer_points: np.ndarray  # (N, 3) float32, NaN invalid; what the peers get (workspace-limited)
    params: cp.SceneParams
    note: str = ""
    gt: np.ndarray | None = None  # (K, 3) ground-truth centroids of visible objects (synthetic)


def greedy_match(a: np.ndarray, b: np.ndarray, radius: float = MATCH_RADIUS) -> int:
    """Number of pairs matched greedily (closest first), one-to-one, within ``radius``."""
    if a.shape[0] == 0 or b.shape[0] == 0:
        return 0
    d = np.linalg.norm(a[:, None, :] - b[None, :, :], axis=2)
    used_a: set[int] = set()
    used_b: set[int] = set()
    matched = 0
    for flat in np.argsort(d, axis=None):
        i, j = divmod(int(flat), b.shape[0])
        if d[i, j] > radius:
            break
        if i in used_a or j in used_b:
            continue
        used_a.add(i)
        used_b.add(j)
        matched += 1
    return matched


# ------------------------------------------------------------------------------------------------
# Frames
# ------------------------------------------------------------------------------------------------


def load_frames(num_synthetic: int, with_real: bool) -> tuple[list[Frame], list[str]]:
    frames: list[Frame] = []
    notes: list[str] = []
    if with_real:
        if not REAL_DIR.is_dir():
            notes.append(f"NOTE real frames skipped: {REAL_DIR} is absent")
        else:
            for fname in REAL_FILES:
                path = REAL_DIR / fname
                if not path.is_file():
                    notes.append(f"NOTE real frame skipped: {path} is absent")
                    continue
                pts = np.ascontiguousarray(read_pcd(path).points, dtype=np.float32)
                flat = pts.reshape(-1, 3).copy()
                params = cp.SceneParams()
                note = ""
                if fname.startswith("milk"):
                    params = cp.SceneParams(max_depth=MILK_MAX_DEPTH)
                    far = ~(np.linalg.norm(flat, axis=1) <= MILK_MAX_DEPTH)  # NaN counts as far
                    flat[far] = np.nan
                    note = (
                        f"workspace limit {MILK_MAX_DEPTH} m for all methods: catmanip "
                        f"SceneParams(max_depth={MILK_MAX_DEPTH}); peers get points with norm > "
                        f"{MILK_MAX_DEPTH} m dropped (NaN) before the timed call"
                    )
                frames.append(Frame(path.stem, "real", pts, flat, params, note))
    for seed in range(num_synthetic):
        scene = default_scene(seed)
        rf = render(scene, noise_std=NOISE_STD, seed=seed)
        pts = cp.depth_to_cloud(rf.depth, DEFAULT_INTRINSICS)
        flat = pts.reshape(-1, 3)
        labels = rf.labels.reshape(-1)
        finite = np.isfinite(flat).all(axis=1)
        gt = []
        for i in range(len(scene.objects)):
            sel = (labels == 1 + i) & finite
            if int(sel.sum()) >= MIN_OBJECT_POINTS:
                gt.append(flat[sel].astype(np.float64).mean(axis=0))
        frames.append(
            Frame(
                f"synthetic-seed{seed}",
                "synthetic",
                pts,
                flat.copy(),
                cp.SceneParams(),
                gt=np.array(gt, dtype=np.float64).reshape(-1, 3),
            )
        )
    return frames, notes


# ------------------------------------------------------------------------------------------------
# Methods
# ------------------------------------------------------------------------------------------------


def stock_pipeline(frame: Frame, tolerance: float) -> Found:
    plane, centroids, sizes = _perception.stock_pcl_pipeline(
        frame.peer_points, STOCK_LEAF, DISTANCE_THRESHOLD, MIN_HEIGHT, tolerance, STOCK_MIN_VOXELS
    )
    keep = [i for i, s in enumerate(sizes) if s >= STOCK_MIN_VOXELS]
    return Found(
        np.asarray(centroids, dtype=np.float64).reshape(-1, 3)[keep],
        [sizes[i] for i in keep],
        extra={"plane": np.asarray(plane)},
    )


def open3d_pipeline(flat: np.ndarray, eps: float) -> Found:
    """Open3D plane + DBSCAN + numpy PCA; returns centroids and sizes of clusters >= MIN_OBJECT_POINTS."""
    pts = flat[np.isfinite(flat).all(axis=1)].astype(np.float64)
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
    o3d.utility.random.seed(0)
    plane, inliers = pcd.segment_plane(distance_threshold=DISTANCE_THRESHOLD, ransac_n=3, num_iterations=200)
    plane = np.asarray(plane, dtype=np.float64)
    plane /= np.linalg.norm(plane[:3])
    if plane[3] < 0:  # normal toward the sensor
        plane = -plane
    keep = np.ones(pts.shape[0], dtype=bool)
    keep[np.asarray(inliers, dtype=np.int64)] = False
    keep &= pts @ plane[:3] + plane[3] > MIN_HEIGHT
    sel = np.flatnonzero(keep)
    objects = pcd.select_by_index(sel.tolist())
    labels = np.asarray(objects.cluster_dbscan(eps=eps, min_points=10))
    obj_pts = pts[sel]
    centroids, sizes = [], []
    for lab in range(int(labels.max()) + 1 if labels.size else 0):
        q = obj_pts[labels == lab]
        if q.shape[0] < MIN_OBJECT_POINTS:
            continue
        c = q.mean(axis=0)
        _, _ = np.linalg.eigh(np.cov((q - c).T))  # PCA frame (axes by eigenvalue)
        centroids.append(c)
        sizes.append(int(q.shape[0]))
    return Found(np.array(centroids, dtype=np.float64).reshape(-1, 3), sizes, extra={"plane": plane})


def measure_frame(
    frame: Frame, repeats: int, tolerance: float, use_o3d: bool, warm_peers: bool = True
) -> tuple[Found, ...]:
    """Times (a)-(d) on one frame: one untimed warm-up call each (only catmanip's with ``warm_peers``
    False, as in ``--quick``, where the peers' first call is timed), then ``repeats`` rounds in which every
    method runs once in turn (interleaved, so that a burst of load from other processes hits all methods
    alike), with the GC off. Returns (catmanip, fps, stock, open3d or None)."""
    totals: list[float] = []

    def cat_call() -> Found:
        obs = cp.observe_scene(frame.points, params=frame.params)
        totals.append(obs.timings_ms["total"])
        objects = [o.points for o in obs.objects]
        return Found(
            np.array([o.centroid for o in obs.objects], dtype=np.float64).reshape(-1, 3),
            [o.num_points for o in obs.objects],
            extra={"stages_ms": dict(obs.timings_ms), "objects": objects},
        )

    def fps_call() -> None:
        for p in objects:
            cp.resample(p, FPS_POINTS, method="fps")

    calls: dict[str, Callable[[], Any]] = {"cat": cat_call}
    results: dict[str, Any] = {}
    try:
        results["cat"] = cat_call()
    except Exception as err:
        results["cat"] = err
        calls.pop("cat")
    objects = results["cat"].extra["objects"] if "cat" in calls else []
    if objects:
        calls["fps"] = fps_call
    calls["stock"] = lambda: stock_pipeline(frame, tolerance)
    if use_o3d:
        calls["o3d"] = lambda: open3d_pipeline(frame.peer_points, tolerance)
    for name in ("fps", "stock", "o3d"):  # warm-up (catmanip's was the call above)
        if name in calls and (warm_peers or name == "fps"):
            try:
                results[name] = calls[name]()
            except Exception as err:
                results[name] = err
                calls.pop(name)
    totals.clear()
    times: dict[str, list[float]] = {name: [] for name in calls}
    gc.collect()
    gc.disable()
    try:
        for _ in range(repeats):
            for name, fn in list(calls.items()):
                t0 = time.perf_counter()
                try:
                    results[name] = fn()
                except Exception as err:  # only without a warm-up call
                    results[name] = err
                    calls.pop(name)
                    times.pop(name)
                    continue
                times[name].append((time.perf_counter() - t0) * 1e3)
    finally:
        gc.enable()

    def found(name: str) -> Found | None:
        if name == "o3d" and not use_o3d:
            return None
        r = results.get(name)
        if isinstance(r, Exception):
            return Found(np.zeros((0, 3)), [], error=f"{type(r).__name__}: {r}")
        if r is None and name != "fps":
            return Found(np.zeros((0, 3)), [], error="not run")
        f = r if name != "fps" else Found(np.zeros((0, 3)), [])
        if times.get(name):
            f.median_ms = statistics.median(times[name])
            f.min_ms = min(times[name])
        return f

    cat, fps, stock, o3dr = found("cat"), found("fps"), found("stock"), found("o3d")
    if totals:
        cat.extra["cpp_total_ms"] = statistics.median(totals)
    fps.extra["per_object_ms"] = fps.median_ms / max(len(objects), 1)
    return cat, fps, stock, o3dr


# ------------------------------------------------------------------------------------------------
# Main
# ------------------------------------------------------------------------------------------------


def fmt_ms(v: float) -> str:
    return "n/a" if not math.isfinite(v) else (f"{v:.1f}" if v >= 10 else f"{v:.2f}")


def fmt_x(v: float) -> str:
    return "n/a" if not math.isfinite(v) else f"{v:.1f}x"


def verdict(ok: bool | None) -> str:
    return "n/a" if ok is None else ("PASS" if ok else "FAIL")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="1 synthetic frame, 2 repeats (smoke test)")
    ap.add_argument("--repeats", type=int, default=None, help="timed calls per method and frame (default 7)")
    ap.add_argument("--frames", type=int, default=None, help="synthetic frames, seeds 0..N-1 (default 8)")
    ap.add_argument("--no-real", action="store_true", help="skip the real PCD frames")
    ap.add_argument("--no-open3d", action="store_true", help="skip Open3D")
    ap.add_argument(
        "--peer-tolerance",
        type=float,
        default=None,
        help="stock PCL cluster tolerance and Open3D DBSCAN eps, metres (default: catmanip's own, so that "
        "all methods look for the same objects)",
    )
    args = ap.parse_args(argv)
    if args.peer_tolerance is None:
        args.peer_tolerance = cp.SceneParams().cluster_tolerance
    repeats = args.repeats if args.repeats is not None else (2 if args.quick else 7)
    num_synthetic = args.frames if args.frames is not None else (1 if args.quick else 8)
    if repeats < 1 or num_synthetic < 0:
        ap.error("--repeats must be >= 1 and --frames >= 0")
    use_o3d = o3d is not None and not args.no_open3d

    pinned = _PINNED
    print(
        f"bench_perception: one core ({pinned}; OMP/BLAS threads = 1), repeats={repeats} "
        f"(+1 untimed warm-up {'for catmanip only' if args.quick else 'each'}), interleaved, medians"
    )
    print(
        f"  catmanip: observe_scene(points (H,W,3), SceneParams defaults: cluster_tolerance "
        f"{cp.SceneParams().cluster_tolerance} m, min_points {MIN_OBJECT_POINTS}); no colours"
    )
    print(
        f"  stock PCL: VoxelGrid {STOCK_LEAF * 1e3:.0f} mm + SACSegmentation (200 it, {DISTANCE_THRESHOLD} m) + "
        f"EuclideanClusterExtraction (tol {args.peer_tolerance} m, >= {STOCK_MIN_VOXELS} voxels) + PCA"
    )
    if use_o3d:
        print(
            f"  Open3D {o3d.__version__}: segment_plane({DISTANCE_THRESHOLD}, 3, 200) + cluster_dbscan(eps "
            f"{args.peer_tolerance}, min_points 10), clusters >= {MIN_OBJECT_POINTS} points, numpy PCA "
            f"(Open3D may use OpenMP threads; OMP_NUM_THREADS=1 and the CPU pin hold it to one core)"
        )
    else:
        print("  NOTE Open3D skipped" + (" (not installed)" if o3d is None else " (--no-open3d)"))
    print(f"  objects are matched greedily by centroid within {MATCH_RADIUS * 100:.0f} cm")

    frames, notes = load_frames(num_synthetic, not args.no_real)
    for n in notes:
        print(n)
    if not frames:
        print("RESULT perception no frames to run")
        return 1

    rows = []
    problems: list[str] = []
    for fr in frames:
        cat, fps, stock, o3dr = measure_frame(
            fr, repeats, args.peer_tolerance, use_o3d, warm_peers=not args.quick
        )
        m_stock = greedy_match(cat.centroids, stock.centroids)
        m_o3d = greedy_match(cat.centroids, o3dr.centroids) if o3dr else None
        m_gt = greedy_match(cat.centroids, fr.gt) if fr.gt is not None else None
        r_stock = stock.median_ms / cat.median_ms
        r_o3d = o3dr.median_ms / cat.median_ms if o3dr else math.nan
        rows.append((fr, cat, fps, stock, o3dr, m_stock, m_o3d, m_gt, r_stock, r_o3d))

        n_valid = int(np.isfinite(fr.points).all(axis=2).sum())
        print(
            f"\nframe {fr.name} ({fr.kind}, {n_valid} finite points)" + (f"\n  {fr.note}" if fr.note else "")
        )
        for label, f in (("catmanip", cat), ("stock PCL", stock), ("Open3D", o3dr)):
            if f is None:
                continue
            if f.error:
                print(f"  {label:9s} ERROR {f.error}")
            else:
                print(f"  {label:9s} {f.count} objects, sizes {f.sizes}")
        if fr.gt is not None:
            print(f"  truth     {fr.gt.shape[0]} visible objects (>= {MIN_OBJECT_POINTS} pixels)")
        match = f"  matched with catmanip: stock {m_stock}/{cat.count} (stock found {stock.count})"
        if o3dr:
            match += f", Open3D {m_o3d}/{cat.count} (Open3D found {o3dr.count})"
        if m_gt is not None:
            match += f", ground truth {m_gt}/{fr.gt.shape[0]}"
        print(match)
        line = (
            f"  median ms: catmanip {fmt_ms(cat.median_ms)} (C++ total "
            f"{fmt_ms(cat.extra.get('cpp_total_ms', math.nan))}), FPS->{FPS_POINTS} all objects "
            f"{fmt_ms(fps.median_ms)}, stock {fmt_ms(stock.median_ms)}"
        )
        if o3dr:
            line += f", Open3D {fmt_ms(o3dr.median_ms)}"
        print(line)
        line = (
            f"  best of {repeats} ms: catmanip {fmt_ms(cat.min_ms)}, FPS {fmt_ms(fps.min_ms)}, stock "
            f"{fmt_ms(stock.min_ms)}"
        )
        if o3dr:
            line += f", Open3D {fmt_ms(o3dr.min_ms)}"
        print(line)
        print(
            f"  ratios of medians: stock/catmanip {fmt_x(r_stock)}"
            + (f", Open3D/catmanip {fmt_x(r_o3d)}" if o3dr else "")
        )

        # Gross disagreement (exit 1); smaller differences are only reported.
        if cat.error or cat.count == 0:
            problems.append(f"{fr.name}: catmanip found no object ({cat.error or '0 objects'})")
        elif fr.kind == "synthetic":
            if m_gt is not None and 2 * m_gt < fr.gt.shape[0]:
                problems.append(
                    f"{fr.name}: catmanip matches only {m_gt}/{fr.gt.shape[0]} ground-truth objects"
                )
            best_peer = max(m_stock, m_o3d or 0)
            if 2 * best_peer < cat.count:
                problems.append(
                    f"{fr.name}: no peer agrees with catmanip (stock {m_stock}, Open3D {m_o3d} of "
                    f"{cat.count})"
                )
        else:
            for label, f, m in (("stock PCL", stock, m_stock), ("Open3D", o3dr, m_o3d)):
                if f is not None and (m < cat.count or m < f.count):
                    print(
                        f"  NOTE {label} and catmanip differ on this real frame ({m} matched of catmanip "
                        f"{cat.count} / {label} {f.count})"
                    )

    # ---------------------------------------------------------------------------------------------
    cat_meds = [r[1].median_ms for r in rows if math.isfinite(r[1].median_ms)]
    cpp_meds = [r[1].extra["cpp_total_ms"] for r in rows if "cpp_total_ms" in r[1].extra]
    fps_meds = [r[2].median_ms for r in rows if math.isfinite(r[2].median_ms)]
    fps_per_obj = [r[2].extra["per_object_ms"] for r in rows if math.isfinite(r[2].median_ms)]
    stock_meds = [r[3].median_ms for r in rows if math.isfinite(r[3].median_ms)]
    o3d_meds = [r[4].median_ms for r in rows if r[4] is not None and math.isfinite(r[4].median_ms)]
    rs = [r[8] for r in rows if math.isfinite(r[8])]
    ro = [r[9] for r in rows if math.isfinite(r[9])]

    def med(v: list[float]) -> float:
        return statistics.median(v) if v else math.nan

    cat_med, cat_worst = med(cat_meds), (max(cat_meds) if cat_meds else math.nan)
    worst_name = rows[int(np.argmax([r[1].median_ms for r in rows]))][0].name if cat_meds else "n/a"
    ok_abs = cat_med <= 10.0 if cat_meds else None
    ok_stock = med(rs) >= 5.0 if rs else None
    ok_o3d = med(ro) >= 10.0 if ro else None
    n_syn = sum(1 for r in rows if r[0].kind == "synthetic")
    n_real = len(rows) - n_syn
    tot = lambda idx: sum(r[idx] or 0 for r in rows)  # noqa: E731
    n_cat = sum(r[1].count for r in rows)
    n_gt = sum(r[0].gt.shape[0] for r in rows if r[0].gt is not None)

    print(
        "\nSummary: per-frame medians, then the median over frames (PASS/FAIL uses that; worst frame shown too)"
    )
    print(
        f"RESULT perception frames={len(rows)} ({n_syn} synthetic seeds 0-{max(n_syn - 1, 0)} noise_std={NOISE_STD}, "
        f"{n_real} real) 640x480, repeats={repeats}, one core ({pinned})"
    )
    print(
        f"RESULT catmanip observe_scene median {fmt_ms(cat_med)} ms (worst frame {fmt_ms(cat_worst)} ms, "
        f"{worst_name}); C++ timings_ms total median {fmt_ms(med(cpp_meds))} ms; target <= 10 ms: "
        f"{verdict(ok_abs)}"
    )
    print(
        f"RESULT catmanip FPS resample to {FPS_POINTS} points: median {fmt_ms(med(fps_meds))} ms per frame "
        f"(all objects), {fmt_ms(med(fps_per_obj))} ms per object (not in observe_scene)"
    )
    print(
        f"RESULT stock PCL median {fmt_ms(med(stock_meds))} ms; stock PCL / catmanip = {fmt_x(med(rs))} "
        f"(per-frame range {fmt_x(min(rs) if rs else math.nan)}-{fmt_x(max(rs) if rs else math.nan)}); "
        f"target >= 5x: {verdict(ok_stock)}"
    )
    if use_o3d:
        print(
            f"RESULT Open3D median {fmt_ms(med(o3d_meds))} ms; Open3D / catmanip = {fmt_x(med(ro))} "
            f"(per-frame range {fmt_x(min(ro) if ro else math.nan)}-{fmt_x(max(ro) if ro else math.nan)}); "
            f"target >= 10x: {verdict(ok_o3d)}"
        )
    else:
        print("RESULT Open3D skipped")
    cat_mins = [r[1].min_ms for r in rows if math.isfinite(r[1].min_ms)]
    rs_min = [r[3].min_ms / r[1].min_ms for r in rows if math.isfinite(r[3].min_ms / r[1].min_ms)]
    ro_min = [
        r[4].min_ms / r[1].min_ms
        for r in rows
        if r[4] is not None and math.isfinite(r[4].min_ms / r[1].min_ms)
    ]
    print(
        f"RESULT best-of-{repeats} per frame (less sensitive to load from other processes), median over frames: "
        f"catmanip {fmt_ms(med(cat_mins))} ms, stock PCL / catmanip {fmt_x(med(rs_min))}, Open3D / catmanip "
        f"{fmt_x(med(ro_min)) if use_o3d else 'n/a'}"
    )
    print(
        f"RESULT objects: catmanip {n_cat}, stock {sum(r[3].count for r in rows)}, "
        f"Open3D {sum(r[4].count for r in rows if r[4]) if use_o3d else 'n/a'}; matched to catmanip "
        f"(<= {MATCH_RADIUS * 100:.0f} cm): stock {tot(5)}, Open3D {tot(6) if use_o3d else 'n/a'}, "
        f"ground truth {tot(7)}/{n_gt} (synthetic)"
    )
    for r in rows:
        fr, cat, _, stock, o3dr, m_s, m_o, m_g = r[:8]
        print(
            f"RESULT frame {fr.name}: objects cat/stock/o3d{'/gt' if fr.gt is not None else ''} = "
            f"{cat.count}/{stock.count}/{o3dr.count if o3dr else '-'}"
            f"{'/' + str(fr.gt.shape[0]) if fr.gt is not None else ''}, matched stock {m_s} o3d "
            f"{m_o if o3dr else '-'}{' gt ' + str(m_g) if m_g is not None else ''}; ms cat "
            f"{fmt_ms(cat.median_ms)} stock {fmt_ms(stock.median_ms)} o3d "
            f"{fmt_ms(o3dr.median_ms) if o3dr else '-'}; stock/cat {fmt_x(r[8])} o3d/cat {fmt_x(r[9])}"
        )
    for p in problems:
        print(f"RESULT DISAGREEMENT {p}")
    print(f"RESULT status {'FAIL (methods disagree grossly)' if problems else 'OK (methods agree)'}")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
