# SPDX-License-Identifier: BSD-3-Clause
"""Loads the compiled perception core, failing loudly with the fix if it is missing."""

from __future__ import annotations

try:
    from catmanip import _perception as native
except ImportError as err:  # pragma: no cover - only without a build
    raise ImportError(
        "catmanip's compiled perception core (catmanip._perception) is missing or does not load "
        f"({err}). Build and install the package with its C++ part: apt-get install libpcl-dev "
        "libeigen3-dev mpi-default-dev, then `pip install --no-build-isolation .` in the checkout "
        "(or run scripts/setup.sh)."
    ) from err

__all__ = ["native"]
