# SPDX-License-Identifier: BSD-3-Clause
"""The MJCF text of a table-top world: the table, the objects, the agents, kinematic bodies and one camera.

:func:`world_mjcf` writes the model that :class:`catmanip.sim.world.World` compiles (its docstring
describes what the model holds: contacts, welds, groups, the timestep). Frames and units are the world's:
poses 4x4 float64 ``T_world_object``, metres, kilograms; the camera pose is OpenCV's and is written in
MuJoCo's convention (``R_mujoco = R_opencv @ diag(1, -1, -1)``); floats are written as their shortest
round-trip ``repr``, so the text is a pure function of the inputs.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from html import escape
from typing import TYPE_CHECKING

import numpy as np

from catmanip.exceptions import InputError
from catmanip.sim.gl import import_mujoco
from catmanip.sim.types import (
    AGENT_CATEGORIES,
    ActuatedGripper,
    KinematicBody,
    KinematicGeom,
    Mesh,
    ObjectModel,
)

if TYPE_CHECKING:
    from catmanip.io.camera import CameraIntrinsics

__all__ = ["COLLISION_GROUP", "VISUAL_GROUP", "quat_from_matrix", "world_mjcf"]

#: Geom group of the rendered (and segmented) visual meshes and kinematic bodies' geometries.
VISUAL_GROUP = 0
#: Geom group of the objects' hidden collision parts (the ones that carry mass).
COLLISION_GROUP = 3


def quat_from_matrix(R: np.ndarray) -> np.ndarray:
    """MuJoCo's quaternion of a rotation (``mju_mat2Quat``), as MJCF attributes and mocap poses take it.

    Args:
        R: (3, 3) rotation matrix.

    Returns:
        (4,) float64 unit quaternion (w, x, y, z).
    """
    q = np.empty(4)
    import_mujoco().mju_mat2Quat(q, np.ascontiguousarray(R, dtype=np.float64).ravel())
    return q


def _floats(values: np.ndarray | Sequence[float]) -> str:
    """Space-separated shortest round-trip floats for MJCF attributes."""
    return " ".join(repr(float(v)) for v in np.asarray(values, dtype=np.float64).ravel())


def _hull_volume(vertices: np.ndarray) -> float:
    """Volume of the convex hull of (N, 3) points (0 when degenerate)."""
    from scipy.spatial import ConvexHull, QhullError

    try:
        return float(ConvexHull(vertices).volume)
    except (QhullError, ValueError):
        return 0.0


def _check_mesh(mesh: Mesh, what: str) -> tuple[np.ndarray, np.ndarray]:
    """A mesh's (V, 3) float64 vertices and (F, 3) int64 faces, checked (InputError naming ``what``)."""
    if not isinstance(mesh, Mesh):
        raise InputError(f"{what}: expected a catmanip.sim.types.Mesh, got {type(mesh).__name__}")
    v = np.asarray(mesh.vertices, dtype=np.float64)
    f = np.asarray(mesh.faces)
    if v.ndim != 2 or v.shape[1] != 3 or len(v) < 4 or not np.all(np.isfinite(v)):
        raise InputError(f"{what}: expected (V >= 4, 3) finite vertices, got shape {v.shape}")
    if f.ndim != 2 or f.shape[1] != 3 or len(f) < 1 or f.min() < 0 or f.max() >= len(v):
        raise InputError(f"{what}: expected (F, 3) faces indexing the {len(v)} vertices, got shape {f.shape}")
    return v, f.astype(np.int64)


def world_mjcf(
    models: Sequence[ObjectModel],
    poses: Sequence[np.ndarray],
    kinematic_bodies: Sequence[KinematicBody],
    *,
    table_size: tuple[float, float],
    table_thickness: float,
    table_color: tuple[int, int, int],
    intrinsics: CameraIntrinsics,
    T_world_camera: np.ndarray,
    depth_range: tuple[float, float],
    shadows: bool,
    gripper: ActuatedGripper | None = None,
) -> tuple[str, list[tuple[str, str]]]:
    """The MJCF model of a world (see :class:`catmanip.sim.world.World` for what it holds).

    Args:
        models: The objects, in instance order; agents (category in
            :data:`~catmanip.sim.types.AGENT_CATEGORIES`) become mocap bodies, the others free bodies.
        poses: One (4, 4) float64 ``T_world_object`` per model (checked rigid transforms).
        kinematic_bodies: Checked kinematic bodies, written after the objects.
        table_size: (length along x, width along y) of the table top, metres.
        table_thickness: Thickness of the table box, metres.
        table_color: RGB 0-255 of the table.
        intrinsics: Camera intrinsics (fx == fy): the offscreen buffer size and the vertical field of view.
        T_world_camera: (4, 4) float64 pose of the OpenCV camera frame.
        depth_range: (near, far) clip distances, metres.
        shadows: Whether the light casts shadows.
        gripper: A physical gripper, written after the kinematic bodies with its actuators
            (:mod:`catmanip.sim.gripper`), or None.

    Returns:
        The MJCF text, and the (welder, object) pairs of its inactive weld equalities
        ``"weld:<welder>:<object>"`` in the order written: every agent with every free object, then every
        weldable kinematic body with every free object.

    Raises:
        InputError: a model without collision parts, with bad mesh vertices / faces or a non-positive mass.
    """
    is_agent = [m.category in AGENT_CATEGORIES for m in models]
    k = intrinsics
    near, far = depth_range
    L, W = table_size
    t = table_thickness
    vis, col = VISUAL_GROUP, COLLISION_GROUP
    rgba_table = _floats([*(c / 255.0 for c in table_color), 1.0])
    assets: list[str] = []
    bodies: list[str] = []
    welds: list[str] = []
    agents = [escape(m.name, quote=True) for m, a in zip(models, is_agent, strict=True) if a]
    weld_pairs: list[tuple[str, str]] = []
    for i, (m, T) in enumerate(zip(models, poses, strict=True)):
        n = escape(m.name, quote=True)  # the name as an XML attribute value
        v, f = _check_mesh(m.visual, f"models[{i}].visual")
        assets.append(
            f'<mesh name="{n}/visual" vertex="{_floats(v)}" face="{" ".join(map(str, f.ravel().tolist()))}"/>'
        )
        if not m.collision:
            raise InputError(f"models[{i}] ({m.name}): expected at least one collision part")
        parts = [np.asarray(p.vertices, dtype=np.float64) for p in m.collision]
        vols = np.array([_hull_volume(p) for p in parts])
        shares = vols / vols.sum() if vols.sum() > 0 else np.full(len(parts), 1.0 / len(parts))
        if not (m.mass > 0):
            raise InputError(f"models[{i}] ({m.name}): expected a positive mass, got {m.mass}")
        rgba = _floats([*(c / 255.0 for c in m.color), 1.0])
        agent = is_agent[i]
        geoms = [
            f'<geom name="{n}/visual" type="mesh" mesh="{n}/visual" rgba="{rgba}" group="{vis}" '
            'contype="0" conaffinity="0" mass="0"/>'
        ]
        for j, p in enumerate(parts):
            if p.ndim != 2 or p.shape[1] != 3 or len(p) < 4 or not np.all(np.isfinite(p)):
                raise InputError(f"models[{i}].collision[{j}]: expected (V >= 4, 3) finite vertices")
            assets.append(f'<mesh name="{n}/collision_{j}" vertex="{_floats(p)}" inertia="convex"/>')
            # Bits: table 1/1, objects contype 1 conaffinity 1|2, agents contype 2 conaffinity 0.
            contact = (
                'contype="2" conaffinity="0" friction="1.5 0.02 0.0001"'
                if agent
                else 'contype="1" conaffinity="3" friction="1.0 0.01 0.0001"'
            )
            geoms.append(
                f'<geom name="{n}/collision_{j}" type="mesh" mesh="{n}/collision_{j}" '
                f'group="{col}" {contact} condim="4" mass="{float(m.mass * shares[j])!r}" rgba="0.5 0.5 0.5 0.3"/>'
            )
        pos, quat = _floats(T[:3, 3]), _floats(quat_from_matrix(T[:3, :3]))
        head = f'<body name="{n}" pos="{pos}" quat="{quat}"' + (' mocap="true">' if agent else ">")
        joint = "" if agent else f'<freejoint name="{n}/free"/>'
        bodies.append(head + joint + "".join(geoms) + "</body>")
        if not agent:
            weld_pairs += [(o.name, m.name) for o, a in zip(models, is_agent, strict=True) if a]
            for a in agents:
                welds.append(
                    f'<weld name="weld:{a}:{n}" body1="{a}" body2="{n}" active="false" '
                    'solref="0.004 1" solimp="0.95 0.99 0.001"/>'
                )
    kin_assets, kin_bodies, kin_welds = _kinematic_mjcf(models, is_agent, kinematic_bodies, weld_pairs)
    assets += kin_assets
    bodies += kin_bodies
    welds += kin_welds
    actuators: list[str] = []
    if gripper is not None:
        g_assets, g_body, actuators = _gripper_mjcf(gripper)
        assets += g_assets
        bodies.append(g_body)
    Rm = T_world_camera[:3, :3] @ np.diag([1.0, -1.0, -1.0])
    fovy = math.degrees(2.0 * math.atan(k.height / (2.0 * k.fy)))
    light_shadow = "true" if shadows else "false"
    xml = "".join(
        [
            '<mujoco model="catmanip_world">',
            '<compiler angle="radian" autolimits="true" inertiagrouprange="3 3"/>',
            '<option timestep="0.002" integrator="implicitfast" cone="elliptic" impratio="10">'
            '<flag multiccd="enable"/></option>',
            # Fixed extent: the clip planes (map.znear/zfar * extent) no longer depend on the geometry.
            '<statistic extent="1" center="0 0 0"/>',
            f'<visual><global offwidth="{k.width}" offheight="{k.height}"/>'
            f'<map znear="{near!r}" zfar="{far!r}" shadowclip="2"/><quality shadowsize="{2048 if shadows else 0}" '
            'offsamples="0"/><headlight ambient="0.35 0.35 0.35" diffuse="0.35 0.35 0.35" '
            'specular="0.1 0.1 0.1"/></visual>',
            "<asset>",
            *assets,
            "</asset>",
            "<worldbody>",
            f'<light name="top" directional="true" pos="0 0 3" dir="0 0.3 -1" castshadow="{light_shadow}" '
            'diffuse="0.6 0.6 0.6"/>',
            f'<geom name="table" type="box" size="{L / 2!r} {W / 2!r} {t / 2!r}" pos="0 0 {-t / 2!r}" '
            f'rgba="{rgba_table}" group="{vis}" contype="1" conaffinity="1" condim="4" '
            'friction="1.0 0.01 0.0001"/>',
            f'<camera name="camera" pos="{_floats(T_world_camera[:3, 3])}" '
            f'quat="{_floats(quat_from_matrix(Rm))}" fovy="{fovy!r}"/>',
            *bodies,
            "</worldbody>",
            "<equality>",
            *welds,
            "</equality>",
            *(["<actuator>", *actuators, "</actuator>"] if actuators else []),
            "</mujoco>",
        ]
    )
    return xml, weld_pairs


def _kinematic_mjcf(
    models: Sequence[ObjectModel],
    is_agent: Sequence[bool],
    kinematic_bodies: Sequence[KinematicBody],
    weld_pairs: list[tuple[str, str]],
) -> tuple[list[str], list[str], list[str]]:
    """Assets, bodies and weld equalities of the kinematic bodies; appends their weld pairs to ``weld_pairs``."""
    assets: list[str] = []
    bodies: list[str] = []
    welds: list[str] = []
    free = [m.name for m, a in zip(models, is_agent, strict=True) if not a]
    for kb in kinematic_bodies:
        n = escape(kb.name, quote=True)
        rgba = _floats([*(c / 255.0 for c in kb.color), 1.0])
        a, geoms = _geoms_mjcf(
            n,
            kb.geoms,
            f'rgba="{rgba}" group="{VISUAL_GROUP}" contype="2" conaffinity="0" condim="4" '
            'friction="1.5 0.02 0.0001" mass="0"',
        )
        assets += a
        T = np.asarray(kb.T_world_body, dtype=np.float64)
        pos, quat = _floats(T[:3, 3]), _floats(quat_from_matrix(T[:3, :3]))
        bodies.append(
            f'<body name="{n}" pos="{pos}" quat="{quat}" mocap="true">' + "".join(geoms) + "</body>"
        )
        if kb.weldable:
            for o in free:
                weld_pairs.append((kb.name, o))
                welds.append(
                    f'<weld name="weld:{n}:{escape(o, quote=True)}" body1="{n}" body2="{escape(o, quote=True)}" '
                    'active="false" solref="0.004 1" solimp="0.95 0.99 0.001"/>'
                )
    return assets, bodies, welds


def _geoms_mjcf(name: str, geoms: Sequence[KinematicGeom], attrs: str) -> tuple[list[str], list[str]]:
    """Assets and geom elements of geometries named ``"<name>/geom_<j>"`` (posed in their body's frame)."""
    assets: list[str] = []
    out: list[str] = []
    for j, g in enumerate(geoms):
        gp, gq = _floats(g.T_body_geom[:3, 3]), _floats(quat_from_matrix(g.T_body_geom[:3, :3]))
        if g.kind == "mesh":
            assets.append(f'<mesh name="{name}/mesh_{j}" vertex="{_floats(np.asarray(g.vertices))}"/>')
            shape = f'type="mesh" mesh="{name}/mesh_{j}"'
        else:
            shape = f'type="{g.kind}" size="{_floats(np.asarray(g.size))}"'
        out.append(f'<geom name="{name}/geom_{j}" {shape} pos="{gp}" quat="{gq}" {attrs}/>')
    return assets, out


def _gripper_mjcf(g: ActuatedGripper) -> tuple[list[str], str, list[str]]:
    """Assets, the hand body (free joint, two fingers on slide joints) and the fingers' actuators."""
    from catmanip.sim import gripper as G

    n = escape(g.name, quote=True)
    rgba = _floats([*(c / 255.0 for c in g.color), 1.0])
    common = f'rgba="{rgba}" group="{VISUAL_GROUP}" contype="2" conaffinity="0" mass="0"'
    # priority: the pads' own friction and contact softness hold in their contacts (not mixed with the
    # objects' softer defaults)
    pad = (
        f'priority="1" condim="{G.PAD_CONDIM}" friction="{_floats(G.PAD_FRICTION)}" '
        f'solref="{_floats(G.PAD_SOLREF)}" solimp="{_floats(G.PAD_SOLIMP)}"'
    )
    assets, palm = _geoms_mjcf(n, g.palm, f'{common} condim="4" friction="{_floats(G.PAD_FRICTION)}"')
    link_rgba = _floats([*(c / 255.0 for c in g.link_color), 1.0])
    a, link = _geoms_mjcf(
        f"{n}/link", g.link, f'rgba="{link_rgba}" group="{VISUAL_GROUP}" contype="2" conaffinity="0" mass="0"'
    )
    assets += a
    palm += link
    travel = 0.5 * float(g.opening)
    fingers = []
    actuators = []
    for side, geoms, axis in (("finger_pos", g.finger_pos, "-1 0 0"), ("finger_neg", g.finger_neg, "1 0 0")):
        a, fg = _geoms_mjcf(f"{n}/{side}", geoms, f"{common} {pad}")
        assets += a
        centre = np.mean([gg.T_body_geom[:3, 3] for gg in geoms], axis=0) if geoms else np.zeros(3)
        i = G.FINGER_MASS * 1e-4
        fingers.append(
            f'<body name="{n}/{side}" gravcomp="1">'
            f'<inertial pos="{_floats(centre)}" mass="{G.FINGER_MASS!r}" diaginertia="{i!r} {i!r} {i!r}"/>'
            f'<joint name="{n}/{side}" type="slide" axis="{axis}" range="0 {travel!r}" '
            f'damping="{G.FINGER_DAMPING!r}" armature="0.01" limited="true" solreflimit="0.004 1"/>'
            + "".join(fg)
            + "</body>"
        )
        actuators.append(
            f'<position name="{n}/{side}" joint="{n}/{side}" kp="{G.FINGER_KP!r}" '
            f'ctrlrange="0 {travel + G.FINGER_OVERDRIVE!r}" forcerange="{-float(g.force)!r} {float(g.force)!r}"/>'
        )
    T = np.asarray(g.T_world_tcp, dtype=np.float64)
    m, inertia = G.HAND_MASS, G.HAND_MASS * 0.01
    body = (
        f'<body name="{n}" pos="{_floats(T[:3, 3])}" quat="{_floats(quat_from_matrix(T[:3, :3]))}" gravcomp="1">'
        f'<freejoint name="{n}/free"/>'
        f'<inertial pos="0 0 0" mass="{m!r}" diaginertia="{inertia!r} {inertia!r} {inertia!r}"/>'
        + "".join(palm)
        + "".join(fingers)
        + "</body>"
    )
    return assets, body, actuators
