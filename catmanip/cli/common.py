# SPDX-License-Identifier: BSD-3-Clause
"""What the subcommands share: the segmentation options, the object table and the output files."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from catmanip.exceptions import InputError

if TYPE_CHECKING:
    from catmanip.perception import SceneObservation, SceneParams


def object_table(observation: SceneObservation) -> str:
    """The objects of a ``SceneObservation`` and its support plane as the table the commands print."""
    lines = [f"{'id':>3} {'points':>7} {'centroid x':>11} {'y':>8} {'z':>8}   {'extents [m]':>23}"]
    for o in observation.objects:
        c, e = o.centroid, o.extents
        lines.append(
            f"{o.id:>3} {o.num_points:>7} {c[0]:>11.4f} {c[1]:>8.4f} {c[2]:>8.4f}   {e[0]:>7.3f} {e[1]:>7.3f} {e[2]:>7.3f}"
        )
    a, b, c, d = observation.plane.coefficients
    lines.append(
        f"plane {a:+.4f} {b:+.4f} {c:+.4f} {d:+.4f} ({observation.plane.num_inliers} inliers); "
        f"{len(observation.objects)} objects in {observation.timings_ms.get('total', math.nan):.2f} ms"
    )
    return "\n".join(lines)


def add_segmentation_options(p: argparse.ArgumentParser) -> None:
    """Adds ``--threshold``, ``--tolerance``, ``--min-points``, ``--max-depth`` and ``--seed`` to ``p``."""
    p.add_argument("--threshold", type=float, default=0.01, help="plane inlier distance, metres (0.01)")
    p.add_argument(
        "--tolerance", type=float, default=0.025, help="object clustering distance, metres (0.025)"
    )
    p.add_argument("--min-points", type=int, default=200, help="smallest object, points (200)")
    p.add_argument("--max-depth", type=float, default=None, help="ignore points farther than this, metres")
    p.add_argument("--seed", type=int, default=0, help="RANSAC seed (0)")


def scene_params(args: argparse.Namespace) -> SceneParams:
    """The ``SceneParams`` of the options :func:`add_segmentation_options` added (call it before any work).

    Raises:
        InputError: An option out of range (NaN, infinite, zero or negative), naming it.
    """
    from catmanip.perception import SceneParams

    for option, value in (("--threshold", args.threshold), ("--tolerance", args.tolerance)):
        if not (math.isfinite(value) and value > 0):
            raise InputError(f"{option}: expected a distance in metres > 0, got {value}")
    if args.max_depth is not None and not (math.isfinite(args.max_depth) and args.max_depth > 0):
        raise InputError(
            f"--max-depth: expected a distance in metres > 0 (or no --max-depth), got {args.max_depth}"
        )
    if not 1 <= args.min_points < 2**31:
        raise InputError(
            f"--min-points: expected a number of points in 1..{2**31 - 1}, got {args.min_points}"
        )
    if not 0 <= args.seed < 2**32:
        raise InputError(f"--seed: expected an integer in 0..{2**32 - 1}, got {args.seed}")
    return SceneParams(
        distance_threshold=args.threshold,
        cluster_tolerance=args.tolerance,
        min_points=args.min_points,
        max_depth=args.max_depth if args.max_depth is not None else math.inf,
        seed=args.seed,
    )


def write_json(path: Path, data: dict) -> None:
    """Writes ``data`` as indented JSON to ``path`` (a file staged by :mod:`catmanip.io.outputs`, which makes
    it appear whole)."""
    try:
        path.write_text(json.dumps(data, indent=2) + "\n")
    except OSError as err:
        raise InputError(f"cannot write '{path}': {err.strerror}") from None


def write_overlay(path: Path, observation: SceneObservation, image: np.ndarray | None) -> None:
    """Writes a PNG of the objects drawn over ``image`` ((H, W, 3) uint8 RGB; None: over the plane mask)."""
    from catmanip.io import write_color_png
    from catmanip.viz import segmentation_overlay

    if observation.image_size is None:
        raise InputError("an overlay needs an organized frame (a depth image or an organized PCD)")
    if image is not None and image.ndim == 3 and image.shape[2] == 3:
        image = np.ascontiguousarray(image)
    write_color_png(path, segmentation_overlay(observation, image))
