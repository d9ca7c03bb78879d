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
    """The ``SceneParams`` of the options :func:`add_segmentation_options` added."""
    from catmanip.perception import SceneParams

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
        raise InputError("--overlay needs an organized frame (a depth image or an organized PCD)")
    if image is not None and image.ndim == 3 and image.shape[2] == 3:
        image = np.ascontiguousarray(image)
    write_color_png(path, segmentation_overlay(observation, image))
