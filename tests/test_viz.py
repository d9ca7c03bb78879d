# SPDX-License-Identifier: BSD-3-Clause
"""catmanip.viz.segmentation_overlay: object pixels take their palette colour, boxes are outlined."""

from __future__ import annotations

import numpy as np
import pytest

import catmanip.perception as P
from catmanip import InputError
from catmanip.io import DEFAULT_INTRINSICS
from catmanip.testing import synthetic
from catmanip.viz import PALETTE, segmentation_overlay


def test_overlay_colours_objects_and_outlines_boxes():
    scene = synthetic.default_scene(seed=2, num_objects=3)
    frame = synthetic.render(scene)
    obs = P.observe_scene(P.depth_to_cloud(frame.depth, DEFAULT_INTRINSICS), frame.color)
    gray = np.full_like(frame.color, 128)
    out = segmentation_overlay(obs, gray, alpha=1.0)
    assert out.shape == (480, 640, 3) and out.dtype == np.uint8
    for o in obs.objects:
        inside = out[o.mask]
        share = np.mean(np.all(inside == PALETTE[o.id], axis=1))
        assert share > 0.95  # every object pixel painted in its colour (text and box lines aside)
        u0, _, u1, v1 = o.bbox
        edge = out[v1, u0 : u1 + 1]
        assert np.mean(np.all(edge == PALETTE[o.id], axis=1)) > 0.9  # the bottom edge of the box
    background = out[obs.labels == -1]
    assert np.mean(np.all(background <= 128, axis=1)) > 0.99  # plane darkened, nothing else painted
    plain = segmentation_overlay(obs)  # no image: a grey plane mask
    assert plain[obs.plane.inliers].mean() < 130 and plain.shape == (480, 640, 3)


def test_overlay_bad_input():
    scene = synthetic.default_scene(seed=0, num_objects=2)
    frame = synthetic.render(scene)
    cloud = P.depth_to_cloud(frame.depth, DEFAULT_INTRINSICS)
    obs = P.observe_scene(cloud)
    with pytest.raises(InputError, match="uint8 array of shape"):
        segmentation_overlay(obs, np.zeros((10, 10, 3), np.uint8))
    with pytest.raises(InputError, match="alpha"):
        segmentation_overlay(obs, alpha=2.0)
    flat = np.ascontiguousarray(cloud.reshape(-1, 3)[np.isfinite(cloud.reshape(-1, 3)[:, 0])][::4])
    with pytest.raises(InputError, match="organized"):
        segmentation_overlay(P.observe_scene(flat, params=P.SceneParams(min_points=50)))
