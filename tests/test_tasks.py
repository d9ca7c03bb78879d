# SPDX-License-Identifier: BSD-3-Clause
"""catmanip.tasks: the ideal keyposes satisfy their own success criteria, and displaced ones do not."""

from __future__ import annotations

import math

import numpy as np
import pytest

from catmanip import InputError
from catmanip import tasks as T
from catmanip.testing import planar_pose

SMALL = {"sx": 0.05, "sy": 0.05, "sz": 0.05}
LARGE = {"sx": 0.10, "sy": 0.12, "sz": 0.08}
BOTTLE = ({"radius": 0.035}, {"bottom_center": np.zeros(3), "opening": np.array([0, 0, 0.22])}, 0.22)
CUP = ({"radius": 0.045}, 0.09)
BRUSH = ({}, {"tip": np.array([0.12, 0, 0.01]), "handle": np.array([-0.06, 0, 0.01])}, 0.02)


def test_choose_pair():
    objects = {
        "a": ("box", SMALL),
        "b": ("box", LARGE),
        "c": ("can", {}),
        "d": ("bottle", {}),
        "e": ("cup", {}),
        "f": ("brush", {}),
    }
    assert T.choose_pair("stack_small_on_large", objects) == ("a", "b")
    assert T.choose_pair("stack_large_on_small", objects) == ("b", "a")
    assert T.choose_pair("pour", objects) == ("d", "e")
    assert T.choose_pair("paint", objects) == ("f", "b")
    with pytest.raises(InputError, match="two boxes"):
        T.choose_pair("stack_small_on_large", {"a": ("box", SMALL)})
    with pytest.raises(InputError, match="expected one of"):
        T.choose_pair("juggle", objects)


@pytest.mark.parametrize("yaw", [0.0, 0.7])
def test_stacking_keypose(yaw):
    target = planar_pose(0.1, -0.05, yaw=yaw)
    ideal = T.place_pose("stack_small_on_large", SMALL, {}, planar_pose(-0.2, 0.1), LARGE, 0.08, target)
    ok = T.evaluate("stack_small_on_large", SMALL, {}, 0.05, ideal, LARGE, 0.08, target)
    assert ok.success and ok.metrics["distance"] < 1e-9
    off = ideal.copy()
    off[0, 3] += 0.035
    assert not T.evaluate("stack_small_on_large", SMALL, {}, 0.05, off, LARGE, 0.08, target).success


@pytest.mark.parametrize("start", [(-0.3, 0.0), (0.3, 0.05), (0.0, 0.3)])
def test_pouring_keypose_comes_from_the_starting_side(start):
    params, kp, height = BOTTLE
    cup = planar_pose(0.0, 0.0)
    ideal = T.place_pose("pour", params, kp, planar_pose(*start), CUP[0], CUP[1], cup)
    out = T.evaluate("pour", params, kp, height, ideal, CUP[0], CUP[1], cup)
    assert out.success, out.metrics
    centre = ideal[:3, :3] @ np.array([0, 0, 0.11]) + ideal[:3, 3]
    assert np.dot(centre[:2], start) > 0  # the bottle stays on the side it started on
    axis = ideal[:3, 2]
    assert axis[2] < 0 and math.degrees(math.asin(-axis[2])) == pytest.approx(25.0)
    opening = ideal[:3, :3] @ kp["opening"] + ideal[:3, 3]
    assert opening[2] > CUP[1]  # the opening stays above the rim
    high = ideal.copy()
    high[2, 3] += 0.06
    assert not T.evaluate("pour", params, kp, height, high, CUP[0], CUP[1], cup).success
    flipped = ideal.copy()
    flipped[:3, :3] = ideal[:3, :3] @ np.diag([1.0, -1.0, -1.0])
    assert not T.evaluate("pour", params, kp, height, flipped, CUP[0], CUP[1], cup).success


def test_painting_keypose():
    params, kp, height = BRUSH
    box = planar_pose(0.05, 0.1, yaw=0.3)
    ideal = T.place_pose("paint", params, kp, planar_pose(-0.2, 0.0), LARGE, 0.08, box)
    out = T.evaluate("paint", params, kp, height, ideal, LARGE, 0.08, box)
    assert out.success and out.metrics["tip_height_error"] < 1e-9 and out.metrics["axis_tilt"] < 1e-5
    tip = ideal[:3, :3] @ kp["tip"] + ideal[:3, 3]
    np.testing.assert_allclose(tip, [0.05, 0.1, 0.08], atol=1e-9)
    lifted = ideal.copy()
    lifted[2, 3] += 0.04
    assert not T.evaluate("paint", params, kp, height, lifted, LARGE, 0.08, box).success
    aside = ideal.copy()
    aside[0, 3] += 0.2
    assert not T.evaluate("paint", params, kp, height, aside, LARGE, 0.08, box).success
