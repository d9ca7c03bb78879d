# SPDX-License-Identifier: BSD-3-Clause
"""A segmented frame drawn over its colour (or depth) image."""

from __future__ import annotations

import numpy as np

from catmanip.exceptions import InputError
from catmanip.perception.scene import SceneObservation

#: (K, 3) uint8 RGB colours of objects 0, 1, 2, ... (cycled).
PALETTE = np.array(
    [
        [230, 25, 75],
        [60, 180, 75],
        [255, 225, 25],
        [0, 130, 200],
        [245, 130, 48],
        [145, 30, 180],
        [70, 240, 240],
        [240, 50, 230],
        [210, 245, 60],
        [250, 190, 212],
        [0, 128, 128],
        [170, 110, 40],
    ],
    dtype=np.uint8,
)


def segmentation_overlay(
    observation: SceneObservation, image: np.ndarray | None = None, *, alpha: float = 0.5
) -> np.ndarray:
    """Draws the plane and objects of an organized frame as an RGB image.

    Each object's pixels are blended with its palette colour, its bounding box is outlined and labelled with
    its id; plane inliers are darkened slightly.

    Args:
        observation: A :class:`~catmanip.perception.SceneObservation` of organized (image) input.
        image: (H, W, 3) uint8 RGB background, or None for a grey rendering of the plane mask.
        alpha: Weight of the object colour, in [0, 1].

    Returns:
        (H, W, 3) uint8 RGB image.
    """
    import cv2  # on first use: importing cv2 rewrites the process's LD_LIBRARY_PATH

    if observation.image_size is None:
        raise InputError(
            "segmentation_overlay: expected an observation of an organized frame (an image), got an "
            "unorganized cloud; there are no pixels to draw on"
        )
    width, height = observation.image_size
    if image is None:
        out = np.full((height, width, 3), 40, np.uint8)
        out[observation.plane.inliers] = 110
    else:
        if not isinstance(image, np.ndarray) or image.shape != (height, width, 3) or image.dtype != np.uint8:
            raise InputError(
                f"image: expected a uint8 array of shape {(height, width, 3)}, got "
                f"{getattr(image, 'dtype', type(image).__name__)} {getattr(image, 'shape', '')}"
            )
        out = image.copy()
        out[observation.plane.inliers] = (out[observation.plane.inliers] * 0.8).astype(np.uint8)
    if not 0.0 <= alpha <= 1.0:
        raise InputError(f"alpha: expected a value in [0, 1], got {alpha}")
    flat = out.reshape(-1, 3)
    for o in observation.objects:
        color = PALETTE[o.id % len(PALETTE)].astype(np.float32)
        idx = o.pixel_indices
        flat[idx] = np.clip((1 - alpha) * flat[idx] + alpha * color, 0, 255).astype(np.uint8)
    for o in observation.objects:
        if o.bbox is None:  # objects of an organized frame always have one
            continue
        u0, v0, u1, v1 = o.bbox
        color = tuple(int(c) for c in PALETTE[o.id % len(PALETTE)])
        cv2.rectangle(out, (u0, v0), (u1, v1), color, 1)
        cv2.putText(
            out, str(o.id), (u0 + 2, max(v0 - 4, 10)), cv2.FONT_HERSHEY_SIMPLEX, 0.45, color, 1, cv2.LINE_AA
        )
    return out
