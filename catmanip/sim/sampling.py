# SPDX-License-Identifier: BSD-3-Clause
"""Sampling procedural objects for a split: parameters and colours from :mod:`catmanip.sim.ranges`.

:func:`sample_object` draws an object of a family of :mod:`catmanip.sim.families` from a seeded generator
(parameters first, then the colour, in a fixed order), so the same generator state gives the same object.
"""

from __future__ import annotations

import colorsys
import numbers

import numpy as np

from catmanip.exceptions import InputError
from catmanip.sim.families import CATEGORIES, object_from_params
from catmanip.sim.ranges import BOX_SIZE_CLASS_RANGES, BOX_SIZE_CLASSES, COLOR_RANGES, PARAM_RANGES
from catmanip.sim.types import SPLITS, ObjectModel

__all__ = ["sample_color", "sample_object", "sample_params"]

_SAMPLE_OPTIONS: dict[str, tuple[str, ...]] = {
    "box": ("size_class",),
    "cup": ("handle",),
    "hand": ("n_fingers",),
}


def _check_category_split(category: object, split: object, rng: object) -> None:
    if category not in CATEGORIES:
        raise InputError(f"category: expected one of {list(CATEGORIES)}, got {category!r}")
    if split not in SPLITS:
        raise InputError(f"split: expected one of {list(SPLITS)}, got {split!r}")
    if not isinstance(rng, np.random.Generator):
        raise InputError(f"rng: expected a numpy.random.Generator (np.random.default_rng(seed)), got {rng!r}")


def sample_params(category: str, split: str, rng: np.random.Generator, **options: object) -> dict[str, float]:
    """Samples a family's parameters uniformly from its split's ranges.

    Args:
        category: One of :data:`~catmanip.sim.families.CATEGORIES`.
        split: ``"train"`` or ``"test"``.
        rng: The random generator (consumed in a fixed order: one uniform draw per range, in the ranges'
            order, then the options' draws).
        **options: ``size_class`` for boxes (``"small"``, ``"large"`` or None:
            :data:`~catmanip.sim.ranges.BOX_SIZE_CLASS_RANGES` or :data:`~catmanip.sim.ranges.PARAM_RANGES`);
            ``handle`` for cups (True, False or None: a fair coin); ``n_fingers`` for hands (2..5, default 5).

    Returns:
        The parameters, as accepted by ``make_<category>``.

    Raises:
        InputError: An unknown category, split, option or option value, or a bad rng.
    """
    _check_category_split(category, split, rng)
    allowed = _SAMPLE_OPTIONS.get(category, ())
    unknown = sorted(set(options) - set(allowed))
    if unknown:
        raise InputError(f"{category}: expected options among {list(allowed)}, got {unknown}")
    ranges = PARAM_RANGES[category][split]
    if category == "box":
        size_class = options.get("size_class")
        if size_class is not None:
            if size_class not in BOX_SIZE_CLASSES:
                raise InputError(
                    f"size_class: expected one of {list(BOX_SIZE_CLASSES)} or None, got {size_class!r}"
                )
            ranges = BOX_SIZE_CLASS_RANGES[str(size_class)][split]
    params = {k: float(rng.uniform(lo, hi)) for k, (lo, hi) in ranges.items()}
    if category == "cup":
        handle = options.get("handle")
        if handle is not None and not isinstance(handle, bool | np.bool_):
            raise InputError(f"handle: expected True, False or None, got {handle!r}")
        coin = bool(rng.random() < 0.5)
        params["handle"] = float(coin if handle is None else bool(handle))
    elif category == "hand":
        nf = options.get("n_fingers", 5)
        if isinstance(nf, bool) or not isinstance(nf, numbers.Integral) or not 2 <= int(nf) <= 5:
            raise InputError(f"n_fingers: expected an integer in 2..5, got {nf!r}")
        params["n_fingers"] = float(nf)
    return params


def sample_color(category: str, split: str, rng: np.random.Generator) -> tuple[int, int, int]:
    """Samples a colour uniformly in the family's HSV box of :data:`~catmanip.sim.ranges.COLOR_RANGES`.

    Args:
        category: One of :data:`~catmanip.sim.families.CATEGORIES`.
        split: ``"train"`` or ``"test"``.
        rng: The random generator (three uniform draws: hue, saturation, value).

    Returns:
        RGB, 0-255.

    Raises:
        InputError: An unknown category or split, or a bad rng.
    """
    _check_category_split(category, split, rng)
    c = COLOR_RANGES[category][split]
    hue = float(rng.uniform(*c["hue"])) / 360.0
    sat = float(rng.uniform(*c["saturation"]))
    val = float(rng.uniform(*c["value"]))
    r, g, b = colorsys.hsv_to_rgb(hue % 1.0, sat, val)
    return (round(255 * r), round(255 * g), round(255 * b))


def sample_object(
    category: str, split: str, rng: np.random.Generator, name: str | None = None, **options: object
) -> ObjectModel:
    """Samples one object of a family for a split: parameters, then colour, from ``rng``.

    The same generator state gives the same object.

    Args:
        category: One of :data:`~catmanip.sim.families.CATEGORIES`.
        split: ``"train"`` or ``"test"``.
        rng: The random generator.
        name: Object name; default the category.
        **options: See :func:`sample_params` (``size_class``, ``handle``, ``n_fingers``).

    Returns:
        The object model (``params`` hold everything :func:`~catmanip.sim.families.object_from_params` needs).

    Raises:
        InputError: An unknown category, split or option, or a bad rng or name.
    """
    params = sample_params(category, split, rng, **options)
    color = sample_color(category, split, rng)
    return object_from_params(category, params, color, category if name is None else name)
