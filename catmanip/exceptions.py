# SPDX-License-Identifier: BSD-3-Clause
"""The one exception hierarchy of catmanip.

Every error raised on purpose by catmanip is a :class:`CatmanipError`. Argument problems (wrong shape,
dtype, value) are :class:`InputError`, which is also a :class:`ValueError`. Messages say what was expected,
what came, and what to do.
"""

from __future__ import annotations


class CatmanipError(Exception):
    """Base class of all catmanip errors."""


class InputError(CatmanipError, ValueError):
    """An argument has the wrong type, shape, dtype or value."""


class DataFileError(InputError):
    """A file is missing, unreadable, truncated or not of the expected format."""


class OutputError(InputError):
    """An output cannot be written where asked: the place takes no files, holds files catmanip did not write,
    holds data that may not be replaced, or another catmanip run is writing it (see :mod:`catmanip.io.outputs`)."""


class PerceptionError(CatmanipError):
    """The perception core could not produce a result (for example: no support plane in view)."""


class LabellingError(CatmanipError):
    """Demonstrations could not be labelled automatically."""


class CheckpointError(CatmanipError):
    """A model checkpoint is missing, corrupt or incompatible."""


class PolicyError(CatmanipError):
    """A learned policy's decision cannot be used: no candidate pair in the scene, or a decision that the
    scene cannot follow."""


class IKError(CatmanipError):
    """Inverse kinematics found no solution."""


class PlanningError(CatmanipError):
    """No collision-free path was found in time."""


class RendererError(CatmanipError):
    """No OpenGL backend for MuJoCo's offscreen renderer could be set up, or rendering failed."""


__all__ = [
    "CatmanipError",
    "CheckpointError",
    "DataFileError",
    "IKError",
    "InputError",
    "LabellingError",
    "OutputError",
    "PerceptionError",
    "PlanningError",
    "PolicyError",
    "RendererError",
]
