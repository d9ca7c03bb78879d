# SPDX-License-Identifier: BSD-3-Clause
"""Data types shared by the simulated world: meshes, object models and scene layouts.

Frames: every object model is described in its own frame, origin at the centre of its footprint on the
support surface (the object rests on z = 0), z up. Poses are 4x4 float64 ``T_a_b``; metres, radians.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

# the agents (the demonstrator's hand, the test scenes' gripper) are step 1's tool: a notion of the tasks
from catmanip.tasks import AGENT_CATEGORIES as AGENT_CATEGORIES

#: The categories the procedural families generate; user meshes may bring others.
TASK_CATEGORIES = ("box", "bottle", "cup", "brush")
DISTRACTOR_CATEGORIES = ("can", "ball", "bowl", "cone")
SPLITS = ("train", "test")


@dataclass(frozen=True, eq=False)
class Mesh:
    """A triangle mesh.

    Attributes:
        vertices: (V, 3) float64, metres, in the object frame.
        faces: (F, 3) int32 vertex indices, counter-clockwise seen from outside (outward normals).
    """

    vertices: np.ndarray
    faces: np.ndarray


@dataclass(frozen=True, eq=False)
class ObjectModel:
    """One object the world can hold: its look, its collision shape and what generated it.

    Attributes:
        name: Unique in a scene (e.g. ``"box_0"``).
        category: ``"box"``, ``"bottle"``, ``"cup"``, ``"brush"``, a distractor kind, ``"hand"``,
            ``"gripper"`` or a user mesh's category.
        visual: The visual mesh, object frame (resting on z = 0, z up).
        collision: Convex parts (each the convex hull of its vertices) in the same frame; together they fit
            the visual shape (a cup's parts leave its inside hollow).
        color: RGB, 0-255.
        mass: kg.
        params: The generating parameters (sizes in metres, proportions), written to truth.json.
        keypoints: Named points in the object frame, metres: e.g. a bottle's ``"opening"``, a brush's
            ``"tip"`` and ``"handle"``, a cup's ``"rim_center"``, a box's ``"top_center"``.
        source: ``"procedural"`` or the path of a user mesh.
    """

    name: str
    category: str
    visual: Mesh
    collision: tuple[Mesh, ...]
    color: tuple[int, int, int]
    mass: float
    params: dict[str, float] = field(default_factory=dict)
    keypoints: dict[str, np.ndarray] = field(default_factory=dict)
    source: str = "procedural"

    @property
    def height(self) -> float:
        """Height of the visual mesh above its base, metres."""
        return float(self.visual.vertices[:, 2].max())
