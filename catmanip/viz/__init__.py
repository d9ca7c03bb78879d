# SPDX-License-Identifier: BSD-3-Clause
"""Pictures of what catmanip sees and plans. :func:`segmentation_overlay` draws a segmented frame as an
image; the meshcat previews of later stages live here too and import meshcat lazily."""

from catmanip.viz.meshcat_preview import Preview, screenshot
from catmanip.viz.overlay import PALETTE, segmentation_overlay

__all__ = ["PALETTE", "Preview", "screenshot", "segmentation_overlay"]
