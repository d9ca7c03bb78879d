# SPDX-License-Identifier: BSD-3-Clause
"""Data types shared by the simulated world: meshes, object models and kinematic bodies.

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


#: Primitive kinds of :class:`KinematicGeom` and the number of ``size`` values each takes.
KINEMATIC_SIZES = {"box": 3, "cylinder": 2, "sphere": 1, "mesh": 0}


@dataclass(frozen=True, eq=False)
class KinematicGeom:
    """One geometry of a :class:`KinematicBody`, in MuJoCo's conventions.

    Attributes:
        kind: ``"box"``, ``"cylinder"``, ``"sphere"`` or ``"mesh"``.
        size: MuJoCo's sizes, metres: box half-extents (3), cylinder (radius, half-length) with the axis
            along the geom's z, centred on its origin (2), sphere (radius,) (1); empty for a mesh.
        T_body_geom: (4, 4) pose of the geometry in its body's frame.
        vertices: (V >= 4, 3) mesh vertices in the geometry frame (metres), only for ``"mesh"``; MuJoCo
            renders and collides their convex hull.
    """

    kind: str
    size: tuple[float, ...] = ()
    T_body_geom: np.ndarray = field(default_factory=lambda: np.eye(4))
    vertices: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class KinematicBody:
    """A body whose pose is set, never simulated: a MuJoCo mocap body with contact geometry.

    It is infinitely stiff: it pushes objects it moves into (contacts with objects and agents' targets,
    like the agents' collision geometry: not with the table or other kinematic bodies) and is rendered in
    ``color``. Gravity and contacts do not move it; :meth:`World.set_kinematic_poses` does.

    Attributes:
        name: Unique among the world's objects and kinematic bodies (e.g. ``"robot/iiwa_link_3_0"``).
        geoms: Its geometries (none for a bare frame, e.g. a grasp frame objects are welded to).
        T_world_body: (4, 4) initial pose.
        color: RGB 0-255 of its geometries.
        weldable: Compile a weld equality to every free object, so that :meth:`World.weld` can attach
            objects to it.
    """

    name: str
    geoms: tuple[KinematicGeom, ...] = ()
    T_world_body: np.ndarray = field(default_factory=lambda: np.eye(4))
    color: tuple[int, int, int] = (235, 125, 40)
    weldable: bool = False


@dataclass(frozen=True, eq=False)
class ActuatedGripper:
    """A parallel-jaw gripper simulated with physics: a hand body whose pose is set, two fingers on slide
    joints driven by force-limited position actuators, and friction pads (see :mod:`catmanip.sim.gripper`).

    Frames: the hand body's frame is the tcp (origin between the finger pads, +z the approach, +x the closing
    axis). The geometries are given in it with the fingers open.

    Attributes:
        name: Body name of the hand (e.g. ``"robot/hand"``); its fingers are ``"<name>/finger_pos"`` and
            ``"<name>/finger_neg"``.
        palm: Geometries fixed in the hand (tcp frame).
        finger_pos: Geometries of the +x finger (tcp frame, open); it closes along -x.
        finger_neg: Geometries of the -x finger (tcp frame, open); it closes along +x.
        opening: Distance between the open pads, metres; each finger travels at most half of it.
        T_world_tcp: (4, 4) initial pose of the hand.
        color: RGB 0-255 of its geometries.
        force: Most force of each finger's actuator, N.
        link: Geometries of the arm's last link, fixed in the hand too (tcp frame): what the hand holds
            may lean on them, and they move with the hand's velocity.
        link_color: RGB 0-255 of those.
    """

    name: str
    palm: tuple[KinematicGeom, ...]
    finger_pos: tuple[KinematicGeom, ...]
    finger_neg: tuple[KinematicGeom, ...]
    opening: float
    T_world_tcp: np.ndarray = field(default_factory=lambda: np.eye(4))
    color: tuple[int, int, int] = (60, 60, 64)
    force: float = 40.0
    link: tuple[KinematicGeom, ...] = ()
    link_color: tuple[int, int, int] = (235, 125, 40)
