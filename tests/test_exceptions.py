# SPDX-License-Identifier: BSD-3-Clause
"""catmanip.exceptions: one hierarchy, all of it exported from the package."""

from __future__ import annotations

import inspect

import catmanip
from catmanip import exceptions


def _hierarchy() -> set[str]:
    return {
        name
        for name, obj in vars(exceptions).items()
        if inspect.isclass(obj) and issubclass(obj, exceptions.CatmanipError)
    }


def test_every_catmanip_error_is_exported_from_the_package():
    names = _hierarchy()
    assert {"CatmanipError", "InputError", "RendererError"} <= names
    assert names <= set(catmanip.__all__), sorted(names - set(catmanip.__all__))
    assert names == set(exceptions.__all__)
    for name in names:
        assert getattr(catmanip, name) is getattr(exceptions, name)


def test_no_catmanip_error_is_defined_outside_the_exceptions_module():
    import catmanip.sim.world  # noqa: F401  (imports the GL and renderer modules, where errors used to live)

    def subclasses(cls: type) -> set[type]:
        out = set(cls.__subclasses__())
        for sub in list(out):
            out |= subclasses(sub)
        return out

    outside = [
        c
        for c in subclasses(exceptions.CatmanipError)
        if c.__module__.startswith("catmanip.") and c.__module__ != exceptions.__name__
    ]
    assert not outside, [f"{c.__module__}.{c.__qualname__}" for c in outside]
