# SPDX-License-Identifier: BSD-3-Clause
"""catmanip.robot.model: iiwa14 URDF kinematics, limits, frames, self-collision; the Panda; bad input."""

from __future__ import annotations

import json
import math
import warnings
from pathlib import Path

import numpy as np
import pytest

from catmanip.exceptions import DataFileError, InputError
from catmanip.robot import ROBOTS_DIR, find_robots_dir, load_iiwa14, new_collision_data
from catmanip.sim.families import DEFAULT_GRIPPER_PARAMS, make_gripper

with warnings.catch_warnings():
    warnings.simplefilter("ignore", DeprecationWarning)
    import pinocchio as pin
import coal

D = np.radians
FLANGE_Z = 0.36 + 0.42 + 0.40 + 0.126  # public facts: base->J2, J2->J4, J4->J6, J6->flange
TCP_OFFSET = DEFAULT_GRIPPER_PARAMS["palm_height"] + 0.75 * DEFAULT_GRIPPER_PARAMS["finger_length"]
AXES = np.array([[0, 0, 1], [0, 1, 0], [0, 0, 1], [0, -1, 0], [0, 0, 1], [0, 1, 0], [0, 0, 1]], float)
# Joint positions at the zero pose (public distances; the roll joints' heights do not matter for FK).
PITCH_Z = {1: 0.36, 3: 0.78, 5: 1.18}  # J2, J4, J6


def _rot(axis: np.ndarray, angle: float) -> np.ndarray:
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * k @ k


def _poe(q: np.ndarray, length: float) -> np.ndarray:
    """Independent FK: product of exponentials with each joint axis through its point on the z axis."""
    # a point on each axis at the zero pose: for the roll joints (axis z) any point on the z axis works
    points = [0.0, 0.36, 0.36, 0.78, 0.78, 1.18, 1.18]
    T = np.eye(4)
    for i in range(7):
        R = _rot(AXES[i], q[i])
        p = np.array([0, 0, points[i]])
        G = np.eye(4)
        G[:3, :3], G[:3, 3] = R, p - R @ p
        T = T @ G
    M = np.eye(4)
    M[2, 3] = length
    return T @ M


# --------------------------------------------------------------------------------------------------
# iiwa14 kinematics
# --------------------------------------------------------------------------------------------------


def test_robots_dir_is_the_repo_folder(monkeypatch, tmp_path):
    assert (ROBOTS_DIR / "iiwa14" / "iiwa14.urdf").is_file()
    monkeypatch.setenv("CATMANIP_ROBOTS_DIR", str(tmp_path))
    assert find_robots_dir() == tmp_path.resolve()
    with pytest.raises(DataFileError, match="iiwa14"):
        load_iiwa14()


def test_iiwa_zero_pose(iiwa):
    q = np.zeros(7)
    T_world_flange = iiwa.frame_pose(q, "flange")
    np.testing.assert_allclose(T_world_flange[:3, 3], [0, 0, FLANGE_Z], atol=1e-12)
    np.testing.assert_allclose(T_world_flange[:3, :3], np.eye(3), atol=1e-12)
    T = iiwa.fk(q)
    assert abs(FLANGE_Z - 1.306) < 1e-12
    np.testing.assert_allclose(T[:3, 3], [0, 0, FLANGE_Z + TCP_OFFSET], atol=1e-12)
    np.testing.assert_allclose(T[:3, :3], np.eye(3), atol=1e-12)


@pytest.mark.parametrize(
    ("q_deg", "flange"),
    [
        # J2 +90 about +y: everything above J2 (z = 0.36) lies along +x
        ((0, 90, 0, 0, 0, 0, 0), (0.946, 0.0, 0.36)),
        # J1 +90 then J2 +90: along +y
        ((90, 90, 0, 0, 0, 0, 0), (0.0, 0.946, 0.36)),
        # J4 +90 about -y: the forearm (0.40 + 0.126 above J4 at z = 0.78) lies along -x
        ((0, 0, 0, 90, 0, 0, 0), (-0.526, 0.0, 0.78)),
        # J6 +90 about +y: the flange 0.126 along +x from J6 at z = 1.18
        ((0, 0, 0, 0, 0, 90, 0), (0.126, 0.0, 1.18)),
        # J2 +90 and J4 +90 (opposite axes): upper arm along +x, forearm back up along +z
        ((0, 90, 0, 90, 0, 0, 0), (0.42, 0.0, 0.36 + 0.526)),
        # J3 +90 turns J4's axis to +x: J4 +90 about +x sends the forearm along -y
        ((0, 0, 90, 90, 0, 0, 0), (0.0, -0.526, 0.78)),
    ],
)
def test_iiwa_fk_known_answers(iiwa, q_deg, flange):
    q = D(q_deg)
    T_world_flange = iiwa.frame_pose(q, "flange")
    np.testing.assert_allclose(T_world_flange[:3, 3], flange, atol=1e-9)
    # the tcp is TCP_OFFSET further along the flange's z axis (the approach direction)
    T = iiwa.fk(q)
    np.testing.assert_allclose(
        T[:3, 3], T_world_flange[:3, 3] + TCP_OFFSET * T_world_flange[:3, 2], atol=1e-9
    )
    np.testing.assert_allclose(T[:3, :3], T_world_flange[:3, :3], atol=1e-12)


def test_iiwa_fk_matches_product_of_exponentials(iiwa):
    rng = np.random.default_rng(0)
    for _ in range(50):
        q = rng.uniform(iiwa.q_min, iiwa.q_max)
        np.testing.assert_allclose(iiwa.frame_pose(q, "flange"), _poe(q, FLANGE_Z), atol=1e-9)
        np.testing.assert_allclose(iiwa.fk(q), _poe(q, FLANGE_Z + TCP_OFFSET), atol=1e-9)


def test_iiwa_joint_axes_at_zero_pose(iiwa):
    """Turning joint i alone rotates the tcp about AXES[i] (world frame), through the stated joint point."""
    eps = 1e-6
    T0 = iiwa.fk(np.zeros(7))
    for i in range(7):
        q = np.zeros(7)
        q[i] = eps
        dR = iiwa.fk(q)[:3, :3] @ T0[:3, :3].T
        w = np.array([dR[2, 1] - dR[1, 2], dR[0, 2] - dR[2, 0], dR[1, 0] - dR[0, 1]]) / (2 * eps)
        np.testing.assert_allclose(w, AXES[i], atol=1e-6, err_msg=f"joint {i + 1}")
    for i, z in PITCH_Z.items():  # the pitch joints' origins sit at the public heights
        joint_frame = iiwa.model.frames[iiwa.model.getFrameId(f"iiwa_joint_{i + 1}")]
        pin.framesForwardKinematics(iiwa.model, iiwa.data, np.zeros(7))
        p = iiwa.data.oMf[iiwa.model.getFrameId(joint_frame.name)].translation
        np.testing.assert_allclose(p, [0, 0, z], atol=1e-12)


def test_iiwa_limits_as_stated(iiwa):
    assert iiwa.joint_names == tuple(f"iiwa_joint_{i}" for i in range(1, 8))
    np.testing.assert_allclose(iiwa.q_max, D([170, 120, 170, 120, 170, 120, 175]), rtol=1e-9)
    np.testing.assert_allclose(iiwa.q_min, -iiwa.q_max)
    np.testing.assert_allclose(iiwa.v_max, D([85, 85, 100, 75, 130, 135, 135]), rtol=1e-9)
    limits = json.loads((ROBOTS_DIR / "iiwa14" / "limits.json").read_text())
    np.testing.assert_array_equal(iiwa.a_max, limits["acceleration_limit_rad_s2"])
    assert np.all(iiwa.a_max > 0)
    assert not iiwa.q_max.flags.writeable
    assert iiwa.in_limits(np.zeros(7))
    assert iiwa.in_limits(iiwa.q_max) and iiwa.in_limits(iiwa.q_min)
    assert not iiwa.in_limits(D([0, 121, 0, 0, 0, 0, 0]))
    assert iiwa.in_limits(D([0, 120.5, 0, 0, 0, 0, 0]), tol=D(1))


def test_iiwa_mass_about_30kg(iiwa):
    total = sum(inertia.mass for inertia in iiwa.model.inertias)
    assert 28.0 < total < 32.0


def test_iiwa_urdf_is_generated_from_script():
    """robots/iiwa14/iiwa14.urdf and limits.json are exactly what generate.py writes."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("iiwa_gen", ROBOTS_DIR / "iiwa14" / "generate.py")
    gen = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(gen)
    assert (ROBOTS_DIR / "iiwa14" / "iiwa14.urdf").read_text() == gen.urdf()
    assert json.loads((ROBOTS_DIR / "iiwa14" / "limits.json").read_text()) == gen.limits()


def test_iiwa_gripper_matches_sim_gripper(iiwa):
    """The URDF gripper boxes, seen from the tcp, are make_gripper's default collision boxes."""
    cm = iiwa.collision_model
    q = np.zeros(7)
    T_tcp = iiwa.fk(q)
    pin.forwardKinematics(iiwa.model, iiwa.data, q)
    pin.updateGeometryPlacements(iiwa.model, iiwa.data, cm, iiwa.collision_data)
    got = []
    for k, obj in enumerate(cm.geometryObjects):
        if obj.name.startswith("gripper_"):
            T = np.linalg.inv(T_tcp) @ iiwa.collision_data.oMg[k].homogeneous
            half = np.asarray(obj.geometry.halfSide)
            got.append(np.concatenate([T[:3, 3] - half, T[:3, 3] + half]))
    want = [np.concatenate([m.vertices.min(0), m.vertices.max(0)]) for m in make_gripper().collision]
    key = lambda b: tuple(np.round(b, 6))  # noqa: E731
    np.testing.assert_allclose(sorted(got, key=key), sorted(want, key=key), atol=1e-9)


def test_frames_orthonormal_right_handed(iiwa, panda):
    rng = np.random.default_rng(1)
    for robot in (iiwa, panda):
        for _ in range(5):
            q = rng.uniform(robot.q_min, robot.q_max)
            for frame in robot.frame_names:
                T = robot.frame_pose(q, frame)
                R = T[:3, :3]
                np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-9, err_msg=frame)
                assert abs(np.linalg.det(R) - 1.0) < 1e-9, frame
                np.testing.assert_array_equal(T[3], [0, 0, 0, 1])


def test_frame_pose_camera_mount(iiwa):
    T = iiwa.frame_pose(np.zeros(7), "camera_mount")
    assert T[2, 3] > FLANGE_Z  # on the gripper, beyond the flange
    np.testing.assert_allclose(T[:3, 2], [0, 0, 1], atol=1e-12)  # looks along the approach


# --------------------------------------------------------------------------------------------------
# Self-collision
# --------------------------------------------------------------------------------------------------

SAFE_IIWA = [
    (0, 0, 0, 0, 0, 0, 0),
    (0, 30, 0, -60, 0, 60, 0),  # a typical working pose, wrist down-ish
    (0, 45, 0, -90, 0, 45, 0),
    (90, -45, 30, 90, -30, 60, 120),
    (0, 0, 0, 120, 0, 120, 0),  # folded elbow and wrist, gripper clear
    (0, 0, 0, 0, 0, 120, 90),  # wrist at its limit: flange clear of link 5
]
# (q in degrees, a pair that must be among the colliding pairs)
FOLDED_IIWA = [
    ((0, 120, 0, -120, 0, 0, 0), ("iiwa_link_0_0", "iiwa_link_5_0")),  # forearm folded into the base
    ((158, 118, -156, 114, 148, 96, 75), ("iiwa_link_0_0", "gripper_palm_0")),  # gripper into the base
    ((151, 109, -7, -118, 15, 106, -18), ("iiwa_link_1_0", "gripper_finger_pos_0")),  # finger into link 1
]


@pytest.mark.parametrize("q_deg", SAFE_IIWA)
def test_iiwa_no_self_collision_at_safe_poses(iiwa, q_deg):
    assert not iiwa.self_collision(D(q_deg)), iiwa.colliding_pairs(D(q_deg))


@pytest.mark.parametrize(("q_deg", "pair"), FOLDED_IIWA)
def test_iiwa_self_collision_when_folded(iiwa, q_deg, pair):
    q = D(q_deg)
    assert iiwa.in_limits(q)
    assert iiwa.self_collision(q)
    assert pair in iiwa.colliding_pairs(q)


def test_iiwa_collision_pairs_skip_adjacent_links(iiwa):
    objs = iiwa.collision_model.geometryObjects
    for p in iiwa.collision_model.collisionPairs:
        assert abs(int(objs[p.first].parentJoint) - int(objs[p.second].parentJoint)) > 1
    assert len(iiwa.collision_pairs) > 30


def test_self_collision_does_not_depend_on_previous_query(iiwa):
    """Interleave free and colliding poses: the answer stays the same (no stale cached GJK guess)."""
    rng = np.random.default_rng(2)
    bad = [D(q) for q, _ in FOLDED_IIWA]
    for _ in range(200):
        q = rng.uniform(iiwa.q_min, iiwa.q_max)
        iiwa.self_collision(q)
        for b in bad:
            assert iiwa.self_collision(b)


def test_collision_requests_have_cached_gjk_guess_off(iiwa, panda):
    for robot in (iiwa, panda):
        reqs = list(robot.collision_data.collisionRequests)
        assert len(reqs) == len(robot.collision_pairs) > 0
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            assert not any(r.enable_cached_gjk_guess for r in reqs)
        assert all(r.gjk_initial_guess == coal.GJKInitialGuess.DefaultGuess for r in reqs)
        assert all(r.enable_contact for r in reqs)


def test_overlapping_cylinders_always_reported_colliding():
    """The pitfall guard: two cylinders whose axes stay 8 cm apart (radii 5 cm: 2 cm deep) collide at every
    angle of a smooth sweep, as pinocchio computes it with new_collision_data."""
    model = pin.Model()
    jid = model.addJoint(0, pin.JointModelRX(), pin.SE3.Identity(), "rx")
    model.addJointFrame(jid)
    geom = pin.GeometryModel()
    a = geom.addGeometryObject(pin.GeometryObject("a", 0, pin.SE3.Identity(), coal.Cylinder(0.05, 0.4)))
    b = geom.addGeometryObject(
        pin.GeometryObject("b", jid, pin.SE3(np.eye(3), np.array([0.08, 0.0, 0.0])), coal.Cylinder(0.05, 0.4))
    )
    geom.addCollisionPair(pin.CollisionPair(a, b))
    data = model.createData()
    gdata = new_collision_data(geom)
    for theta in np.linspace(0.0, 2 * np.pi, 3000):
        assert pin.computeCollisions(model, data, geom, gdata, np.array([theta]), True), theta


def test_random_walk_of_cylinders_no_missed_collision():
    """A smooth 6-DoF random walk of one cylinder through another, checked against coal.distance.

    With coal 3.0.2, pinocchio's default requests miss 3 real overlaps of this walk and requests with only
    the cached GJK guess off miss others (steps 2680 and 12595: 1.2 and 10.5 cm deep); with contacts on as
    well (new_collision_data) none is missed.
    """
    model = pin.Model()
    jid = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "ff")
    geom = pin.GeometryModel()
    a = geom.addGeometryObject(pin.GeometryObject("a", 0, pin.SE3.Identity(), coal.Cylinder(0.06, 0.3)))
    b = geom.addGeometryObject(pin.GeometryObject("b", jid, pin.SE3.Identity(), coal.Cylinder(0.05, 0.3)))
    geom.addCollisionPair(pin.CollisionPair(a, b))
    data, gdata = model.createData(), new_collision_data(geom)
    ga, gb = geom.geometryObjects[a].geometry, geom.geometryObjects[b].geometry
    rng = np.random.default_rng(0)
    x, R = np.array([0.1, 0.0, 0.0]), np.eye(3)
    wrong, n_coll = [], 0
    for k in range(15000):
        x = np.clip(x + rng.normal(0, 0.004, 3), -0.2, 0.2)
        R = R @ pin.exp3(rng.normal(0, 0.05, 3))
        q = np.concatenate([x, pin.Quaternion(R).coeffs()])
        got = pin.computeCollisions(model, data, geom, gdata, q, True)  # every step: the history matters
        d = coal.distance(
            ga, coal.Transform3s(), gb, coal.Transform3s(R, x), coal.DistanceRequest(), coal.DistanceResult()
        )
        if abs(d) >= 1e-3:  # grazing contact: either answer is fine
            n_coll += d < 0
            if got != (d < 0):
                wrong.append((k, d))
    assert n_coll > 3000
    assert not wrong


# --------------------------------------------------------------------------------------------------
# Panda
# --------------------------------------------------------------------------------------------------


def test_panda_loads_with_meshes_and_tcp(panda):
    assert panda.nq == 7 and panda.model.nq == 7
    assert panda.joint_names == tuple(f"panda_joint{i}" for i in range(1, 8))
    assert "tcp" in panda.frame_names
    visual = pin.buildGeomFromUrdf(
        pin.buildModelFromUrdf(str(panda.urdf_path)),
        str(panda.urdf_path),
        pin.VISUAL,
        package_dirs=list(panda.package_dirs),
    )
    for gm in (panda.collision_model, visual):
        meshes = [o.meshPath for o in gm.geometryObjects if o.meshPath.endswith((".stl", ".dae"))]
        assert len(meshes) >= 9 and all(Path(m).is_file() for m in meshes)
    assert all(Path(p).is_dir() for p in panda.package_dirs)
    assert panda.in_limits(panda.q_home)
    assert not panda.self_collision(panda.q_home)
    np.testing.assert_array_equal(panda.a_max.shape, (7,))
    assert np.all(panda.v_max > 0) and np.all(panda.q_max > panda.q_min)


def test_panda_tcp_between_fingers_x_closing(panda):
    rng = np.random.default_rng(3)
    for q in [panda.q_home, rng.uniform(panda.q_min, panda.q_max)]:
        T_tcp = panda.fk(q)
        T_hand = panda.frame_pose(q, "panda_hand")
        inv = np.linalg.inv(T_tcp)
        left = (inv @ panda.frame_pose(q, "panda_leftfinger"))[:3, 3]
        right = (inv @ panda.frame_pose(q, "panda_rightfinger"))[:3, 3]
        np.testing.assert_allclose(left - right, [0.08, 0, 0], atol=1e-9)  # +x is the closing axis
        np.testing.assert_allclose((left + right)[:2], [0, 0], atol=1e-9)  # tcp centred between them
        np.testing.assert_allclose(T_tcp[:3, 2], T_hand[:3, 2], atol=1e-9)  # +z: the approach
        assert (inv @ T_hand)[2, 3] < 0  # the hand is behind the tcp


# --------------------------------------------------------------------------------------------------
# Bad input
# --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "q",
    [np.zeros(6), np.zeros(8), np.zeros((1, 7)), [0, 0, 0, np.nan, 0, 0, 0], [0] * 6 + [np.inf], "abc", None],
)
def test_bad_q_raises_input_error(iiwa, q):
    for call in (iiwa.fk, iiwa.self_collision, iiwa.in_limits, lambda x: iiwa.frame_pose(x, "tcp")):
        with pytest.raises(InputError, match="expected"):
            call(q)


def test_unknown_frame_raises_input_error(iiwa):
    with pytest.raises(InputError, match="tcp"):
        iiwa.frame_pose(np.zeros(7), "no_such_frame")
    with pytest.raises(InputError):
        iiwa.frame_pose(np.zeros(7), 3)
