# SPDX-License-Identifier: BSD-3-Clause
"""Writes iiwa14.urdf and limits.json from the numbers below (run: python robots/iiwa14/generate.py).

Every number is either a public datasheet fact (see robots/README.md) or marked as our choice. The URDF
is the generated artefact; edit this script, not the URDF, and regenerate.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

HERE = Path(__file__).resolve().parent

# --- public facts (KUKA LBR iiwa 14 R820 datasheet, the project's shared STACK notes) -------------------------------
BASE_TO_J2, J2_TO_J4, J4_TO_J6, J6_TO_FLANGE = 0.36, 0.42, 0.40, 0.126
AXES = [(0, 0, 1), (0, 1, 0), (0, 0, 1), (0, -1, 0), (0, 0, 1), (0, 1, 0), (0, 0, 1)]
LIMITS_DEG = [170, 120, 170, 120, 170, 120, 175]
SPEEDS_DEG_S = [85, 85, 100, 75, 130, 135, 135]

# --- our choices ------------------------------------------------------------------------------------------
# Where the roll joints (J1, J3, J5, J7) sit along their link axes: kinematically irrelevant, chosen to split
# the housings plausibly. Offsets joint(i-1) -> joint(i) along z at the zero pose; J2, J4, J6 and the
# flange land exactly on the public distances.
OFFSETS = [0.1575, 0.2025, 0.2045, 0.2155, 0.1845, 0.2155, 0.081, 0.045]
assert abs(OFFSETS[0] + OFFSETS[1] - BASE_TO_J2) < 1e-12
assert abs(OFFSETS[2] + OFFSETS[3] - J2_TO_J4) < 1e-12
assert abs(OFFSETS[4] + OFFSETS[5] - J4_TO_J6) < 1e-12
assert abs(OFFSETS[6] + OFFSETS[7] - J6_TO_FLANGE) < 1e-12
# Acceleration limits, rad/s^2: KUKA does not publish them. Chosen values (those of the feasibility study).
ACCEL_RAD_S2 = [3.0, 3.0, 3.5, 3.5, 5.0, 5.0, 5.0]
# Joint torques for the URDF's mandatory effort attribute, N m: placeholders, unused by catmanip.
EFFORT_NM = [320, 320, 176, 176, 110, 40, 40]
# Link masses, kg (iiwa_link_0 .. iiwa_link_7): sum 30.0 kg, the arm's order of magnitude.
MASSES = [7.0, 4.8, 4.8, 3.6, 3.6, 2.8, 2.6, 0.8]
# Collision / visual primitives per link, in the link frame (origin at the link's joint, axes aligned with
# the base at the zero pose). ("cyl", radius, z0, z1) is a cylinder along z; ("sph", radius, z) a sphere.
# Spheres sit on the pitch joints J2, J4, J6 (a capsule-like chain); the link-5 cylinder stops 9 cm short of
# J6 so that |J6| up to 120 deg does not bring the flange into link 5 (feasibility-study lesson).
SHAPES = {
    0: [("cyl", 0.100, 0.0, 0.150)],
    1: [("cyl", 0.075, 0.0, 0.130)],
    2: [("sph", 0.080, 0.0), ("cyl", 0.070, 0.060, 0.2045)],
    3: [("cyl", 0.070, 0.0, 0.160)],
    4: [("sph", 0.080, 0.0), ("cyl", 0.065, 0.060, 0.1845)],
    5: [("cyl", 0.060, 0.0, 0.1255)],
    6: [("sph", 0.070, 0.0)],
    7: [("cyl", 0.045, 0.0, 0.045)],
}
ORANGE, GREY, DARK = "0.96 0.48 0.08 1", "0.62 0.62 0.64 1", "0.24 0.24 0.25 1"

# Gripper: the default of catmanip.sim.families.make_gripper (DEFAULT_GRIPPER_PARAMS, middle of the train
# ranges), so the robot's gripper and the simulated one are the same boxes.
OPENING, FINGER_LENGTH, FINGER_WIDTH, FINGER_THICKNESS = 0.081, 0.0475, 0.0195, 0.009
PALM_HEIGHT, PALM_DEPTH = 0.05, 0.0485
GRIPPER_MASSES = {"palm": 0.4, "finger": 0.05}  # our choice, kg
# Wrist camera mount (a frame only, no geometry): beside the palm on -y, looking along the approach.
CAMERA_MOUNT_XYZ = (0.0, -0.065, 0.03)


def _f(x: float) -> str:
    s = f"{x:.6f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def _v(xs) -> str:
    return " ".join(_f(x) for x in xs)


def _cyl_inertia(m: float, r: float, h: float) -> tuple[float, float, float]:
    ixx = m * (3 * r * r + h * h) / 12
    return ixx, ixx, m * r * r / 2


def _box_inertia(m: float, a: float, b: float, c: float) -> tuple[float, float, float]:
    return m * (b * b + c * c) / 12, m * (a * a + c * c) / 12, m * (a * a + b * b) / 12


def _inertial(m: float, com, diag) -> str:
    ixx, iyy, izz = diag
    return (
        f'    <inertial>\n      <origin xyz="{_v(com)}" rpy="0 0 0"/>\n      <mass value="{_f(m)}"/>\n'
        f'      <inertia ixx="{ixx:.6g}" ixy="0" ixz="0" iyy="{iyy:.6g}" iyz="0" izz="{izz:.6g}"/>\n'
        "    </inertial>\n"
    )


def _geom(kind: str, xyz, geometry: str, color: str | None = None, name: str | None = None) -> str:
    n = f' name="{name}"' if name else ""
    mat = (
        f'\n      <material name="c{color.replace(" ", "_")}"><color rgba="{color}"/></material>'
        if color
        else ""
    )
    return (
        f'    <{kind}{n}>\n      <origin xyz="{_v(xyz)}" rpy="0 0 0"/>\n'
        f"      <geometry>{geometry}</geometry>{mat}\n    </{kind}>\n"
    )


def _shape(s) -> tuple[tuple[float, float, float], str]:
    if s[0] == "cyl":
        _, r, z0, z1 = s
        return (0.0, 0.0, (z0 + z1) / 2), f'<cylinder radius="{_f(r)}" length="{_f(z1 - z0)}"/>'
    _, r, z = s
    return (0.0, 0.0, z), f'<sphere radius="{_f(r)}"/>'


def _arm_link(i: int) -> str:
    out = f'  <link name="iiwa_link_{i}">\n'
    # inertia: the link's main cylinder, mass MASSES[i]
    cyl = next(s for s in SHAPES[i] if s[0] == "cyl") if any(s[0] == "cyl" for s in SHAPES[i]) else None
    if cyl is None:
        r = SHAPES[i][0][1]
        out += _inertial(MASSES[i], (0, 0, 0), (0.4 * MASSES[i] * r * r,) * 3)
    else:
        _, r, z0, z1 = cyl
        com = (0.0, 0.0, 0.5 * (OFFSETS[i] if i else z1))  # centre of the segment to the next joint
        out += _inertial(
            MASSES[i], com, _cyl_inertia(MASSES[i], r, max(z1 - z0, OFFSETS[i + 1] if i < 7 else z1))
        )
    for k, s in enumerate(SHAPES[i]):
        xyz, g = _shape(s)
        color = GREY if (i == 0 or s[0] == "sph" or i == 7) else ORANGE
        out += _geom("visual", xyz, g, color, f"iiwa_link_{i}_visual_{k}")
    for k, s in enumerate(SHAPES[i]):
        xyz, g = _shape(s)
        out += _geom("collision", xyz, g, None, f"iiwa_link_{i}_collision_{k}")
    return out + "  </link>\n"


def _box(lo, hi) -> tuple[tuple[float, ...], str]:
    c = tuple((a + b) / 2 for a, b in zip(lo, hi, strict=True))
    return c, f'<box size="{_v(b - a for a, b in zip(lo, hi, strict=True))}"/>'


def _fixed(name: str, parent: str, child: str, xyz, rpy=(0, 0, 0)) -> str:
    return (
        f'  <joint name="{name}" type="fixed">\n    <parent link="{parent}"/>\n    <child link="{child}"/>\n'
        f'    <origin xyz="{_v(xyz)}" rpy="{_v(rpy)}"/>\n  </joint>\n'
    )


def _gripper() -> str:
    """Gripper links in the flange frame: palm z in [0, PALM_HEIGHT], fingers above it, tcp on the pads."""
    w, fl, fw, ft, ph, pd = OPENING, FINGER_LENGTH, FINGER_WIDTH, FINGER_THICKNESS, PALM_HEIGHT, PALM_DEPTH
    half = w / 2 + ft + 0.005  # palm spans the fingers (as make_gripper)
    parts = {
        "gripper_palm": ((-half, -pd / 2, 0.0), (half, pd / 2, ph), GRIPPER_MASSES["palm"]),
        "gripper_finger_pos": ((w / 2, -fw / 2, ph), (w / 2 + ft, fw / 2, ph + fl), GRIPPER_MASSES["finger"]),
        "gripper_finger_neg": (
            (-w / 2 - ft, -fw / 2, ph),
            (-w / 2, fw / 2, ph + fl),
            GRIPPER_MASSES["finger"],
        ),
    }
    out = ""
    for name, (lo, hi, m) in parts.items():
        c, g = _box(lo, hi)
        dims = [b - a for a, b in zip(lo, hi, strict=True)]
        out += f'  <link name="{name}">\n' + _inertial(m, c, _box_inertia(m, *dims))
        out += _geom("visual", c, g, DARK, f"{name}_visual") + _geom(
            "collision", c, g, None, f"{name}_collision"
        )
        out += "  </link>\n" + _fixed(f"{name}_joint", "flange", name, (0, 0, 0))
    tcp_z = ph + 0.75 * fl  # make_gripper: fingers reach from z = -0.75 fl to +0.25 fl around the tcp
    out += '  <link name="tcp"/>\n' + _fixed("tcp_joint", "flange", "tcp", (0, 0, tcp_z))
    out += '  <link name="camera_mount"/>\n' + _fixed(
        "camera_mount_joint", "flange", "camera_mount", CAMERA_MOUNT_XYZ
    )
    return out


def urdf() -> str:
    out = (
        '<?xml version="1.0"?>\n<!-- GENERATED by robots/iiwa14/generate.py: edit that script, not this file.\n'
        "     Kuka LBR iiwa 14 R820 from public kinematic facts; masses, inertias, collision radii, acceleration\n"
        f"     limits are our choices (robots/README.md). Acceleration limits (rad/s^2, not in URDF): "
        f"{ACCEL_RAD_S2}. -->\n"
        '<robot name="iiwa14">\n'
    )
    out += _arm_link(0)
    for i in range(1, 8):
        lim = math.radians(LIMITS_DEG[i - 1])
        out += (
            f'  <joint name="iiwa_joint_{i}" type="revolute">\n    <parent link="iiwa_link_{i - 1}"/>\n'
            f'    <child link="iiwa_link_{i}"/>\n    <origin xyz="0 0 {_f(OFFSETS[i - 1])}" rpy="0 0 0"/>\n'
            f'    <axis xyz="{_v(AXES[i - 1])}"/>\n'
            f'    <limit lower="{-lim:.10f}" upper="{lim:.10f}" effort="{EFFORT_NM[i - 1]}" '
            f'velocity="{math.radians(SPEEDS_DEG_S[i - 1]):.10f}"/>\n  </joint>\n'
        )
        out += _arm_link(i)
    out += '  <link name="flange"/>\n' + _fixed("flange_joint", "iiwa_link_7", "flange", (0, 0, OFFSETS[7]))
    out += _gripper()
    return out + "</robot>\n"


def limits() -> dict:
    return {
        "robot": "iiwa14",
        "joints": [f"iiwa_joint_{i}" for i in range(1, 8)],
        "position_limit_deg": LIMITS_DEG,
        "velocity_limit_deg_s": SPEEDS_DEG_S,
        "acceleration_limit_rad_s2": ACCEL_RAD_S2,
        "sources": {
            "position_limit_deg": "KUKA LBR iiwa 14 R820 datasheet (public)",
            "velocity_limit_deg_s": "KUKA LBR iiwa 14 R820 datasheet (public)",
            "acceleration_limit_rad_s2": "our choice: KUKA does not publish acceleration limits",
        },
    }


if __name__ == "__main__":
    (HERE / "iiwa14.urdf").write_text(urdf())
    (HERE / "limits.json").write_text(json.dumps(limits(), indent=2) + "\n")
    print("wrote", HERE / "iiwa14.urdf", HERE / "limits.json")
