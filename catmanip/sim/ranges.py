# SPDX-License-Identifier: BSD-3-Clause
"""The sampling tables of the procedural object families: size parameters and colours per category and split.

For every category of :mod:`catmanip.sim.families` and both splits (``"train"``, ``"test"``) the ranges
below are disjoint, so that test objects are new in size, proportions and colour. Sizes are in metres;
:mod:`catmanip.sim.sampling` draws uniformly from them.
"""

from __future__ import annotations

__all__ = ["BOX_SIZE_CLASSES", "BOX_SIZE_CLASS_RANGES", "COLOR_RANGES", "PARAM_RANGES", "Range"]

#: A (lo, hi) sampling interval.
Range = tuple[float, float]

#: Sampling ranges: category -> split -> parameter -> (lo, hi), metres. Train and test are disjoint for
#: every parameter. For ``"box"`` these are the ranges of a box of no size class (e.g. painting's box);
#: stacking's boxes use :data:`BOX_SIZE_CLASS_RANGES`.
PARAM_RANGES: dict[str, dict[str, dict[str, Range]]] = {
    "box": {
        "train": {"sx": (0.060, 0.080), "sy": (0.050, 0.060), "sz": (0.040, 0.055)},
        "test": {"sx": (0.082, 0.100), "sy": (0.062, 0.070), "sz": (0.058, 0.070)},
    },
    "bottle": {
        "train": {
            "body_radius": (0.026, 0.031),
            "body_height": (0.090, 0.115),
            "shoulder_height": (0.020, 0.028),
            "neck_radius": (0.010, 0.012),
            "neck_height": (0.020, 0.028),
        },
        "test": {
            "body_radius": (0.0325, 0.037),
            "body_height": (0.120, 0.145),
            "shoulder_height": (0.030, 0.038),
            "neck_radius": (0.013, 0.015),
            "neck_height": (0.030, 0.038),
        },
    },
    "cup": {
        "train": {
            "outer_radius": (0.035, 0.040),
            "height": (0.070, 0.085),
            "wall_thickness": (0.0030, 0.0040),
            "bottom_thickness": (0.0040, 0.0055),
            "handle_radius": (0.018, 0.022),
            "handle_thickness": (0.0040, 0.0048),
        },
        "test": {
            "outer_radius": (0.042, 0.047),
            "height": (0.088, 0.100),
            "wall_thickness": (0.0042, 0.0052),
            "bottom_thickness": (0.0060, 0.0075),
            "handle_radius": (0.024, 0.028),
            "handle_thickness": (0.0050, 0.0060),
        },
    },
    "brush": {
        "train": {
            "handle_length": (0.100, 0.125),
            "handle_width": (0.020, 0.024),
            "handle_thickness": (0.016, 0.019),
            "ferrule_length": (0.018, 0.024),
            "ferrule_thickness": (0.020, 0.023),
            "bristle_length": (0.025, 0.034),
            "bristle_width": (0.028, 0.036),
        },
        "test": {
            "handle_length": (0.130, 0.160),
            "handle_width": (0.025, 0.029),
            "handle_thickness": (0.020, 0.024),
            "ferrule_length": (0.026, 0.032),
            "ferrule_thickness": (0.025, 0.028),
            "bristle_length": (0.037, 0.046),
            "bristle_width": (0.040, 0.050),
        },
    },
    "can": {
        "train": {"radius": (0.026, 0.031), "height": (0.070, 0.090)},
        "test": {"radius": (0.033, 0.038), "height": (0.095, 0.120)},
    },
    "ball": {
        "train": {"radius": (0.022, 0.028)},
        "test": {"radius": (0.030, 0.036)},
    },
    "bowl": {
        "train": {"radius": (0.050, 0.060), "wall_thickness": (0.0030, 0.0040), "foot_ratio": (0.35, 0.42)},
        "test": {"radius": (0.063, 0.075), "wall_thickness": (0.0043, 0.0055), "foot_ratio": (0.45, 0.52)},
    },
    "cone": {
        "train": {"radius": (0.028, 0.034), "height": (0.060, 0.075)},
        "test": {"radius": (0.036, 0.044), "height": (0.080, 0.100)},
    },
    "hand": {
        "train": {
            "palm_length": (0.105, 0.115),
            "palm_width": (0.075, 0.084),
            "palm_thickness": (0.022, 0.027),
            "finger_length": (0.060, 0.072),
            "finger_width": (0.016, 0.019),
        },
        "test": {
            "palm_length": (0.118, 0.130),
            "palm_width": (0.087, 0.096),
            "palm_thickness": (0.029, 0.034),
            "finger_length": (0.075, 0.088),
            "finger_width": (0.020, 0.023),
        },
    },
    "gripper": {
        "train": {
            "opening": (0.078, 0.084),
            "finger_length": (0.045, 0.050),
            "finger_width": (0.018, 0.021),
            "finger_thickness": (0.008, 0.010),
            "palm_height": (0.045, 0.055),
            "palm_depth": (0.045, 0.052),
        },
        "test": {
            "opening": (0.086, 0.092),
            "finger_length": (0.052, 0.058),
            "finger_width": (0.022, 0.025),
            "finger_thickness": (0.011, 0.013),
            "palm_height": (0.058, 0.066),
            "palm_depth": (0.055, 0.062),
        },
    },
}

#: Stacking's box size classes.
BOX_SIZE_CLASSES = ("small", "large")
#: size class -> split -> parameter -> (lo, hi), metres. Disjoint across classes and splits; every small box
#: (either split) is smaller than every large box in sx, sy and sz, so its footprint fits on the large
#: box's top. Large boxes stay graspable across y (sy <= 0.072 m).
BOX_SIZE_CLASS_RANGES: dict[str, dict[str, dict[str, Range]]] = {
    "small": {
        "train": {"sx": (0.040, 0.048), "sy": (0.036, 0.042), "sz": (0.030, 0.038)},
        "test": {"sx": (0.050, 0.058), "sy": (0.044, 0.050), "sz": (0.040, 0.046)},
    },
    "large": {
        "train": {"sx": (0.090, 0.110), "sy": (0.056, 0.063), "sz": (0.050, 0.064)},
        "test": {"sx": (0.115, 0.130), "sy": (0.065, 0.072), "sz": (0.066, 0.080)},
    },
}


def _obj_colors(train_band: int, test_band: int) -> dict[str, dict[str, Range]]:
    # 16 hue bands of 18 degrees, 22.5 degrees apart; saturated, mid-to-bright colours.
    def band(k: int) -> dict[str, Range]:
        return {"hue": (22.5 * k, 22.5 * k + 18.0), "saturation": (0.55, 0.95), "value": (0.45, 0.95)}

    return {"train": band(train_band), "test": band(test_band)}


#: Colour ranges: category -> split -> {"hue" (degrees, [0, 360)), "saturation", "value" ([0, 1])} ->
#: (lo, hi), sampled uniformly in HSV. Train and test hue bands are disjoint for every category, and the
#: (hue, saturation, value) boxes of all (category, split) pairs are pairwise disjoint: the objects use 16
#: disjoint hue bands, the hand skin tones (lower saturation), the gripper greys (saturation <= 0.12).
COLOR_RANGES: dict[str, dict[str, dict[str, Range]]] = {
    "box": _obj_colors(1, 9),
    "bottle": _obj_colors(5, 13),
    "cup": _obj_colors(0, 8),
    "brush": _obj_colors(2, 10),
    "can": _obj_colors(4, 12),
    "ball": _obj_colors(6, 14),
    "bowl": _obj_colors(3, 11),
    "cone": _obj_colors(7, 15),
    "hand": {
        "train": {"hue": (14.0, 24.0), "saturation": (0.25, 0.50), "value": (0.55, 0.95)},
        "test": {"hue": (26.0, 36.0), "saturation": (0.25, 0.50), "value": (0.35, 0.90)},
    },
    "gripper": {
        "train": {"hue": (200.0, 240.0), "saturation": (0.0, 0.12), "value": (0.15, 0.40)},
        "test": {"hue": (20.0, 60.0), "saturation": (0.0, 0.12), "value": (0.55, 0.85)},
    },
}
