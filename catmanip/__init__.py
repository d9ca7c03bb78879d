# SPDX-License-Identifier: BSD-3-Clause
"""catmanip: category-level manipulation from unlabelled RGB-D demonstrations.

The perception core is C++ (PCL + Eigen) behind :mod:`catmanip.perception`; file formats are in
:mod:`catmanip.io`. Conventions: poses are 4x4 float64 ``T_a_b`` (frame b in frame a), metres, radians;
point arrays are C-contiguous float32 ``(N, 3)`` or organized ``(H, W, 3)`` with NaN for invalid pixels.
"""

from catmanip.exceptions import (
    CatmanipError,
    CheckpointError,
    DataFileError,
    IKError,
    InputError,
    LabellingError,
    OutputError,
    PerceptionError,
    PlanningError,
    PolicyError,
    RendererError,
)

__version__ = "0.1.0"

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
    "__version__",
]
