#!/usr/bin/env python3
# SPDX-License-Identifier: BSD-3-Clause
"""Simulation benchmark: MuJoCo rendering on one CPU core vs Open3D ray casting, and dataset generation.

Part 1, render (one core, see ``_one_core.py``). A 640x480 frame of a table with 8 objects from
:mod:`catmanip.sim.families` (one of each task and distractor category, train split, seeded) and the hand,
in a :class:`~catmanip.sim.world.World` with a camera from :func:`~catmanip.sim.layout.sample_camera`.

- MuJoCo: ``World.render(segmentation=False)`` (RGB + depth) and ``render(segmentation=True)`` (RGB + depth
  + instance ids);
- Open3D (the peer): per frame, a new ``o3d.t.geometry.RaycastingScene`` holding the same triangle meshes
  moved to their poses from ``world.object_poses()`` and the table as a box (the scene is rebuilt because
  objects move in a demo), rays from ``create_rays_pinhole`` with the same intrinsics and extrinsic,
  ``cast_rays(nthreads=1)``, then depth (inf -> 0) and instance ids from the geometry ids.

The script checks that Open3D's ray directions have camera-frame z = 1, so that its ``t_hit`` is the z-depth
MuJoCo returns (otherwise it converts: z = t_hit * (d . optical axis)), then that the two agree: median
|depth difference| over the pixels both hit < 1 mm and instance ids equal on > 99 % of the pixels that
either method sees. It exits 1 when they do not. Each method has one untimed warm-up call, then
``--repeats`` interleaved rounds; medians are printed. Target: MuJoCo RGB + depth <= 50 ms median.

Part 2, generation (NOT pinned: it runs in a subprocess whose CPU affinity is reset to every CPU of the
machine, with the thread variables of ``_one_core.py`` removed, as a user's ``catmanip generate`` would run).
``generate_dataset(task, "train", N, seed, tmp, workers=2)`` with N = ``--count`` (80; 4 with ``--quick``),
then items 0..M-1 again with ``workers=1`` (M = ``--serial-count``, 8; 2 with ``--quick``) for the
parallel speed-up. Target: 80 demonstrations with 2 workers in <= 240 s (measured when N = 80, otherwise
extrapolated linearly from N). How many demonstrations met the task criterion is reported too. Wall times
are printed, never asserted.
"""

from __future__ import annotations

from _one_core import PINNED as _PINNED  # first: restricts the process to one core

# isort: split
import argparse
import importlib.util
import json
import os
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from _timing import timed_interleaved

from catmanip.sim.gl import select_gl_backend
from catmanip.sim.layout import look_at, sample_camera, sample_layout
from catmanip.sim.sampling import sample_object
from catmanip.sim.world import World

HAVE_OPEN3D = importlib.util.find_spec("open3d") is not None
REPO = Path(__file__).resolve().parents[1]
#: One object of each task and distractor category: 8 objects.
CATEGORIES = ("box", "bottle", "cup", "brush", "can", "ball", "bowl", "cone")
LAYOUT_AREA = (0.8, 0.5)  # as catmanip.sim.demos: the central part of the 1.2 x 0.8 m table
RENDER_TARGET_MS = 50.0
GENERATION_TARGET_S = 240.0
GENERATION_TARGET_COUNT = 80
DEPTH_TOLERANCE_M = 1e-3
INSTANCE_AGREEMENT = 0.99
_THREAD_VARS = (
    "OMP_NUM_THREADS",
    "OPENBLAS_NUM_THREADS",
    "MKL_NUM_THREADS",
    "NUMEXPR_NUM_THREADS",
    "VECLIB_MAXIMUM_THREADS",
)


# --------------------------------------------------------------------------------------------------
# Part 1: render
# --------------------------------------------------------------------------------------------------


def build_world(seed: int) -> World:
    """The hand and 8 objects (train split) on the table, settled, with a sampled camera that sees all."""
    rng = np.random.default_rng(seed)
    objs = [sample_object(c, "train", rng, name=f"{c}_{i}") for i, c in enumerate(CATEGORIES)]
    poses = sample_layout(objs, rng, table_size=LAYOUT_AREA, min_gap=0.03)
    hand = sample_object("hand", "train", rng, name="hand")
    centre = np.mean([T[:3, 3] for T in poses], axis=0)
    T_hand = look_at(centre + [0.0, 0.0, 0.22], centre)  # above the objects, fingers (+z) down
    world = World(
        [hand, *objs], [T_hand, *poses], T_world_camera=sample_camera(rng, target=(*centre[:2], 0.05))
    )
    world.settle(max_time=1.0)
    n = 1 + len(world.models)  # the table and every model
    for _ in range(30):
        inst = world.render(segmentation=True).instance
        if len(np.unique(inst[inst >= 0])) == n:
            break
        world.set_camera(sample_camera(rng, target=(*centre[:2], 0.05)))
    return world


class Open3DFrame:
    """The Open3D peer: rebuilds a RaycastingScene from the world's meshes and poses and casts one frame."""

    def __init__(self, world: World) -> None:
        import open3d as o3d

        self.o3d = o3d
        self.RS = o3d.t.geometry.RaycastingScene
        k = world.intrinsics
        self.width, self.height = k.width, k.height
        T_world_camera = world.T_world_camera
        self.E = o3d.core.Tensor(np.linalg.inv(T_world_camera))  # world -> camera (OpenCV)
        self.axis = T_world_camera[:3, 2].astype(np.float32)  # optical axis in the world
        self.near, self.far = world.depth_range
        L, W = world.table_size
        t = world.table_thickness
        box_v = np.array(
            [[x, y, z] for x in (-L / 2, L / 2) for y in (-W / 2, W / 2) for z in (-t, 0.0)], dtype=np.float32
        )
        box_f = np.array(
            [[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1]]
            + [[2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]],
            dtype=np.uint32,
        )
        self.table = (o3d.core.Tensor(box_v), o3d.core.Tensor(box_f))
        self.meshes = [
            (
                np.asarray(m.visual.vertices, dtype=np.float64),
                np.ascontiguousarray(m.visual.faces, dtype=np.uint32),
            )
            for m in world.models
        ]
        self.names = world.names
        # World's pixel (u, v) sees the ray ((u - cx) / fx, (v - cy) / fy, 1) (pixel centres at integers).
        # Measure where create_rays_pinhole puts its pixel centres, then shift the principal point so that
        # its rays are exactly World's.
        R_camera_world = T_world_camera[:3, :3].T
        u, v = np.meshgrid(np.arange(self.width), np.arange(self.height))

        def rays_for(cx: float, cy: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            K = np.array([[k.fx, 0.0, cx], [0.0, k.fy, cy], [0.0, 0.0, 1.0]])
            d = self.RS.create_rays_pinhole(o3d.core.Tensor(K), self.E, self.width, self.height).numpy()
            d = d[..., 3:].astype(np.float64) @ R_camera_world.T  # camera frame
            # (pixel coordinate of the ray in World's convention) - (pixel index), and the camera-frame z
            return k.fx * d[..., 0] / d[..., 2] + k.cx - u, k.fy * d[..., 1] / d[..., 2] + k.cy - v, d[..., 2]

        du, dv, _ = rays_for(k.cx, k.cy)
        #: Where Open3D's pixel centres lie relative to World's, in pixels (0.5: at u + 0.5, v + 0.5).
        self.offset = (float(np.median(du)), float(np.median(dv)))
        self.cx, self.cy = k.cx + self.offset[0], k.cy + self.offset[1]
        du, dv, dz = rays_for(self.cx, self.cy)
        #: Largest distance of a compensated ray from World's ray for its pixel, in pixels.
        self.ray_error_px = float(max(np.max(np.abs(du)), np.max(np.abs(dv))))
        self.K = o3d.core.Tensor(np.array([[k.fx, 0.0, self.cx], [0.0, k.fy, self.cy], [0.0, 0.0, 1.0]]))
        self.K_uncompensated = o3d.core.Tensor(
            np.array([[k.fx, 0.0, k.cx], [0.0, k.fy, k.cy], [0.0, 0.0, 1.0]])
        )
        #: Largest deviation of the camera-frame z of a ray direction from 1 (0: t_hit is the z-depth).
        self.z_deviation = float(np.max(np.abs(dz - 1.0)))
        self.t_is_z = self.z_deviation < 1e-5

    def __call__(self, poses: dict[str, np.ndarray], K: Any = None) -> tuple[np.ndarray, np.ndarray]:
        """(depth (H, W) float32 metres, 0 = no hit; instance (H, W) int32 as RenderOutput.instance).
        ``K``: another intrinsic matrix (a check), default the compensated one."""
        o3c = self.o3d.core
        scene = self.RS()
        inst_of_gid = {scene.add_triangles(*self.table): 0}
        for i, (name, (v, f)) in enumerate(zip(self.names, self.meshes, strict=True)):
            T = poses[name]
            vw = (v @ T[:3, :3].T + T[:3, 3]).astype(np.float32)
            inst_of_gid[scene.add_triangles(o3c.Tensor(vw), o3c.Tensor(f))] = 1 + i
        rays = self.RS.create_rays_pinhole(self.K if K is None else K, self.E, self.width, self.height)
        ans = scene.cast_rays(rays, nthreads=1)
        t = ans["t_hit"].numpy()
        gid = ans["geometry_ids"].numpy()
        z = t if self.t_is_z else t * (rays.numpy()[..., 3:] @ self.axis)
        hit = np.isfinite(z) & (z >= self.near) & (z <= self.far)
        depth = np.where(hit, z, 0.0).astype(np.float32)
        lut = np.full(max(inst_of_gid) + 1, -1, dtype=np.int32)
        lut[list(inst_of_gid)] = list(inst_of_gid.values())
        instance = np.where(hit, lut[np.minimum(gid, len(lut) - 1)], -1).astype(np.int32)
        return depth, instance


def gl_renderer_name() -> str:
    """GL_RENDERER of the current context (after a render), or 'unknown'."""
    try:
        from OpenGL import GL

        name = GL.glGetString(GL.GL_RENDERER)
        return name.decode() if isinstance(name, bytes) else str(name)
    except Exception:  # PyOpenGL missing or no current context: informational only
        return "unknown"


def agreement(
    mj_depth: np.ndarray, mj_inst: np.ndarray, o3_depth: np.ndarray, o3_inst: np.ndarray
) -> dict[str, Any]:
    """Depth differences over the pixels both hit; instance agreement over the pixels either sees."""
    both = (mj_depth > 0) & (o3_depth > 0)
    diff = np.abs(mj_depth[both].astype(np.float64) - o3_depth[both])
    seen = (mj_inst >= 0) | (o3_inst >= 0)
    return {
        "both": int(both.sum()),
        "either": int(((mj_depth > 0) | (o3_depth > 0)).sum()),
        "hit_agree": float(np.mean((mj_depth > 0) == (o3_depth > 0))),
        "median_mm": float(np.median(diff)) * 1e3 if diff.size else float("inf"),
        "p99_mm": float(np.percentile(diff, 99)) * 1e3 if diff.size else float("inf"),
        "seen": int(seen.sum()),
        "inst_agree": float(np.mean(mj_inst[seen] == o3_inst[seen])) if seen.any() else 0.0,
    }


def run_render(seed: int, repeats: int) -> dict[str, Any]:
    backend = select_gl_backend()  # before anything imports mujoco
    world = build_world(seed)
    try:
        world.render(segmentation=False)
        renderer = gl_renderer_name()
        peer = Open3DFrame(world) if HAVE_OPEN3D else None
        fns: dict[str, Callable[[], Any]] = {
            "rgbd": lambda: world.render(segmentation=False),
            "seg": lambda: world.render(segmentation=True),
        }
        if peer is not None:
            fns["o3d"] = lambda: peer(world.object_poses())
        med, res = timed_interleaved(fns, repeats)
        mj_depth, mj_inst = res["rgbd"].depth, res["seg"].instance
        out: dict[str, Any] = {
            "backend": backend,
            "renderer": renderer,
            "n_models": len(world.models),
            "n_faces": sum(len(m.visual.faces) for m in world.models) + 12,
            "visible": len(np.unique(mj_inst[mj_inst >= 0])),
            "ms": med,
            "seg_depth_equal": bool(np.array_equal(res["seg"].depth, mj_depth)),
            "peer": peer is not None,
        }
        if peer is not None:
            raw = agreement(mj_depth, mj_inst, *peer(world.object_poses(), peer.K_uncompensated))
            out.update(
                offset=peer.offset,
                ray_error_px=peer.ray_error_px,
                z_deviation=peer.z_deviation,
                t_is_z=peer.t_is_z,
                uncompensated=raw,
                **agreement(mj_depth, mj_inst, *res["o3d"]),
            )
        return out
    finally:
        world.close()


# --------------------------------------------------------------------------------------------------
# Part 2: generation (subprocess, not pinned)
# --------------------------------------------------------------------------------------------------

# Runs as `python -c`: it never imports _one_core (the spawned workers re-run no main module either), and
# it resets the affinity that it inherited from this pinned process to every CPU the kernel allows.
_GENERATION_CHILD = r"""
import json, os, sys, tempfile, time
task, seed, parallel, serial = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
if hasattr(os, "sched_setaffinity"):
    os.sched_setaffinity(0, set(range(os.cpu_count() or 1)))  # the kernel keeps the allowed ones
    cpus = sorted(os.sched_getaffinity(0))
else:
    cpus = list(range(os.cpu_count() or 1))
from catmanip.sim.gl import select_gl_backend
select_gl_backend()
from catmanip.sim.generate import generate_dataset
out = {"cpus": cpus}
with tempfile.TemporaryDirectory(prefix="bench_sim_") as tmp:
    for key, workers, count in (("parallel", 2, parallel), ("serial", 1, serial)):
        if count < 1:
            continue
        t0 = time.perf_counter()
        res = generate_dataset(task, "train", count, seed, os.path.join(tmp, key), workers=workers)
        seconds = time.perf_counter() - t0
        out[key] = {
            "workers": workers,
            "count": count,
            "seconds": seconds,
            "ok": sum(1 for r in res if r.ok),
            "success": [r.success for r in res],
            "errors": [r.message for r in res if not r.ok][:3],
        }
print("GENERATION_JSON " + json.dumps(out))
"""


def run_generation(task: str, seed: int, parallel: int, serial: int) -> tuple[dict[str, Any] | None, str]:
    env = dict(os.environ)
    for var in _THREAD_VARS:
        env.pop(var, None)
    proc = subprocess.run(
        [sys.executable, "-c", _GENERATION_CHILD, task, str(seed), str(parallel), str(serial)],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=3600,
        check=False,
    )
    for line in proc.stdout.splitlines():
        if line.startswith("GENERATION_JSON "):
            return json.loads(line.split(" ", 1)[1]), ""
    tail = "\n".join((proc.stdout + proc.stderr).strip().splitlines()[-15:])
    return None, f"generation subprocess exited {proc.returncode} without a result:\n{tail}"


# --------------------------------------------------------------------------------------------------


def pass_fail(ok: bool) -> str:
    return "PASS" if ok else "FAIL"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="5 render repeats, 4 + 2 demonstrations")
    ap.add_argument("--repeats", type=int, default=None, help="timed render rounds (default 20, 5 quick)")
    ap.add_argument("--task", default="stack_small_on_large", help="task of the generated demonstrations")
    ap.add_argument("--count", type=int, default=None, help="demonstrations with 2 workers (80, 4 quick)")
    ap.add_argument(
        "--serial-count", type=int, default=None, help="demonstrations with 1 worker (8, 2 quick; 0: skip)"
    )
    ap.add_argument("--seed", type=int, default=0, help="seed of the render scene and of the generation")
    args = ap.parse_args(argv)
    repeats = args.repeats if args.repeats is not None else (5 if args.quick else 20)
    count = args.count if args.count is not None else (4 if args.quick else GENERATION_TARGET_COUNT)
    serial = args.serial_count if args.serial_count is not None else (2 if args.quick else 8)
    if repeats < 1 or count < 1 or serial < 0:
        ap.error("--repeats >= 1, --count >= 1 and --serial-count >= 0 expected")
    problems: list[str] = []

    # ---- part 1
    r = run_render(args.seed, repeats)
    ms = r["ms"]
    results = []
    print(
        f"bench_sim render: 640x480, {r['n_models'] - 1} objects + hand + table ({r['n_faces']} triangles, "
        f"{r['visible']} instances visible), one core ({_PINNED}), MUJOCO_GL={r['backend']} "
        f"(GL_RENDERER {r['renderer']}), repeats={repeats} (+1 untimed warm-up), interleaved, medians"
    )
    o3d_ms = (
        f"Open3D raycast (scene build + rays + cast, depth+ids) {ms['o3d']:.2f}"
        if r["peer"]
        else "Open3D not installed (the bench extra): peer skipped"
    )
    print(f"  median ms: MuJoCo RGB+depth {ms['rgbd']:.2f}, MuJoCo RGB+depth+seg {ms['seg']:.2f}, {o3d_ms}")
    print(f"  seg pass depth identical to the RGB+depth pass: {r['seg_depth_equal']}")
    results.append(
        f"RESULT render 640x480 ({r['n_models'] - 1} objects + hand + table, one core, {_PINNED}, "
        f"MUJOCO_GL={r['backend']}, GL_RENDERER {r['renderer']}): MuJoCo RGB+depth {ms['rgbd']:.2f} ms, "
        f"MuJoCo RGB+depth+seg {ms['seg']:.2f} ms, "
        + (
            f"Open3D raycast (depth+ids, scene build per frame) {ms['o3d']:.2f} ms"
            if r["peer"]
            else "Open3D not installed"
        )
        + f"; target MuJoCo RGB+depth <= {RENDER_TARGET_MS:.0f} ms: {pass_fail(ms['rgbd'] <= RENDER_TARGET_MS)}"
    )
    if not r["peer"]:
        results.append(
            "RESULT render ratio n/a (open3d not installed); depth and instance agreement not checked"
        )
    else:
        print(
            f"  Open3D rays: create_rays_pinhole puts pixel centres at (u {r['offset'][0]:+.3f}, v "
            f"{r['offset'][1]:+.3f}) in World's convention (centres at integers), so its principal point is "
            f"shifted by that much; the rays then match World's to {r['ray_error_px']:.1e} px; max "
            f"|camera-frame z of a direction - 1| = {r['z_deviation']:.1e} -> "
            + ("t_hit is the z-depth (used as is)" if r["t_is_z"] else "t_hit converted to z-depth")
        )
        print(
            f"  agreement: {r['both']} pixels hit by both ({r['either']} by either, hit masks equal on "
            f"{100 * r['hit_agree']:.3f} % of all pixels); |depth difference| median {r['median_mm']:.4f} mm, "
            f"p99 {r['p99_mm']:.4f} mm; instance ids equal on {100 * r['inst_agree']:.3f} % of the "
            f"{r['seen']} pixels either sees"
        )
        u = r["uncompensated"]
        print(
            f"  (without the principal-point shift, for information: depth median {u['median_mm']:.4f} mm, "
            f"p99 {u['p99_mm']:.4f} mm, instance ids {100 * u['inst_agree']:.3f} %)"
        )
        depth_ok = r["median_mm"] < DEPTH_TOLERANCE_M * 1e3
        inst_ok = r["inst_agree"] > INSTANCE_AGREEMENT
        if not depth_ok:
            problems.append(f"render: median |depth difference| {r['median_mm']:.4f} mm >= 1 mm")
        if not inst_ok:
            problems.append(f"render: instance ids agree on only {100 * r['inst_agree']:.3f} % <= 99 %")
        results.append(
            f"RESULT render ratio Open3D raycast (depth+ids) / MuJoCo (RGB+depth) = "
            f"{ms['o3d'] / ms['rgbd']:.2f}x, / MuJoCo (RGB+depth+seg) = {ms['o3d'] / ms['seg']:.2f}x"
        )
        results.append(
            f"RESULT render agreement MuJoCo vs Open3D: depth checked on {r['both']} pixels, median |diff| "
            f"{r['median_mm']:.4f} mm (< 1 mm: {pass_fail(depth_ok)}); instance ids "
            f"{100 * r['inst_agree']:.3f} % of {r['seen']} pixels (> 99 %: {pass_fail(inst_ok)}); Open3D "
            f"t_hit {'is z-depth' if r['t_is_z'] else 'converted to z-depth'}, principal point shifted by "
            f"({r['offset'][0]:+.2f}, {r['offset'][1]:+.2f}) px to World's pixel-centre convention"
        )

    # ---- part 2
    print(
        f"\nbench_sim generation: task {args.task}, train split, seed {args.seed}: {count} demonstrations with "
        f"workers=2, then "
        + (f"items 0..{serial - 1} with workers=1" if serial else "no workers=1 run")
        + "; NOT pinned (a subprocess with its CPU "
        "affinity reset to every CPU and the thread variables unset) ..."
    )
    sys.stdout.flush()
    gen, why = run_generation(args.task, args.seed, count, serial)
    if gen is None:
        problems.append(why)
        print(f"  {why}")
    else:
        par, ser = gen["parallel"], gen.get("serial")
        per_par = par["seconds"] / par["count"]
        if par["ok"] == 0:
            problems.append(
                f"generation: none of the {par['count']} demonstrations was written ({par['errors']})"
            )
        print(
            f"  {len(gen['cpus'])} CPUs allowed ({gen['cpus'][:16]}{'...' if len(gen['cpus']) > 16 else ''})"
        )
        print(
            f"  workers=2: {par['count']} demos in {par['seconds']:.1f} s ({per_par:.2f} s per demo), "
            f"{par['ok']} written, {sum(1 for s in par['success'] if s)} met the criterion"
            + (f"; errors: {par['errors']}" if par["errors"] else "")
        )
        if ser:
            per_ser = ser["seconds"] / ser["count"]
            m = min(ser["count"], par["count"])
            same = ser["success"][:m] == par["success"][:m]
            print(
                f"  workers=1: {ser['count']} demos in {ser['seconds']:.1f} s ({per_ser:.2f} s per demo), "
                f"{sum(1 for s in ser['success'] if s)} met the criterion; success flags equal to the "
                f"workers=2 run's on the same items: {same}"
                + (f"; errors: {ser['errors']}" if ser["errors"] else "")
            )

    # ---- results
    print()
    for line in results:
        print(line)
    if gen is not None:
        par, ser = gen["parallel"], gen.get("serial")
        per_par = par["seconds"] / par["count"]
        measured = par["count"] == GENERATION_TARGET_COUNT
        t80 = par["seconds"] if measured else per_par * GENERATION_TARGET_COUNT
        how = "measured" if measured else f"extrapolated linearly from {par['count']}"
        met = sum(1 for s in par["success"] if s)
        speed = ""
        if ser:
            per_ser = ser["seconds"] / ser["count"]
            speed = (
                f"; workers=1 {per_ser:.2f} s per demo over {ser['count']}; parallel speed-up "
                f"(s per demo, workers=1 / workers=2) {per_ser / per_par:.2f}x"
            )
        print(
            f"RESULT generation {args.task} (not pinned, {len(gen['cpus'])} CPUs): workers=2 {par['count']} demos "
            f"in {par['seconds']:.1f} s, {per_par:.2f} s per demo{speed}"
        )
        print(
            f"RESULT generation {GENERATION_TARGET_COUNT} demos with 2 workers: {t80:.1f} s ({how}); target <= "
            f"{GENERATION_TARGET_S:.0f} s: {pass_fail(t80 <= GENERATION_TARGET_S)}; task criterion met by "
            f"{met}/{par['count']} demos ({par['ok']} written)"
        )
    for p in problems:
        print(f"RESULT DISAGREEMENT {p.splitlines()[0]}")
    print(
        "RESULT status "
        + ("FAIL (" + "; ".join(p.splitlines()[0] for p in problems) + ")" if problems else "OK")
    )
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
