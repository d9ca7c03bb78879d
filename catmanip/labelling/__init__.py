# SPDX-License-Identifier: BSD-3-Clause
"""Automatic labels from raw RGB-D demonstrations: segment every frame, track the objects (the hand among
them), detect the grasp, and label each step's tool, target and keypose, as the paper's "Learning from
Demonstrations" does. Reads only colour, depth and intrinsics (never truth.json or masks, which only the
quality report reads). Not to be confused with :mod:`catmanip.sim.demos`, the simulated demonstrator.
"""

from catmanip.labelling.dataset import read_dataset, read_demo, write_demo
from catmanip.labelling.labeller import label_demo
from catmanip.labelling.sources import DemoSource, open_demo
from catmanip.labelling.types import (
    SCHEMA_VERSION,
    DemoLabels,
    LabelledObject,
    LabelledStep,
    LabellingParams,
    TrackSummary,
)

__all__ = [
    "SCHEMA_VERSION",
    "DemoLabels",
    "DemoSource",
    "LabelledObject",
    "LabelledStep",
    "LabellingParams",
    "TrackSummary",
    "label_demo",
    "open_demo",
    "read_dataset",
    "read_demo",
    "write_demo",
]
