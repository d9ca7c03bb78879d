# SPDX-License-Identifier: BSD-3-Clause
"""catmanip.robot.collision: convex hulls, attached objects, allowed pairs, derived worlds."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from catmanip.exceptions import InputError
from catmanip.robot.collision import Attachment, CollisionWorld, Obstacle


def _corners(half: np.ndarray) -> np.ndarray:
    return np.array([np.multiply(s, half) for s in itertools.product((-1, 1), repeat=3)], dtype=np.float64)


def test_hull_of_box_corners_matches_the_box(iiwa):
    half = np.array([0.08, 0.2, 0.15])
    T = Obstacle.at((0.55, 0.1, 0.45))
    box = CollisionWorld(iiwa, [Obstacle.box(half, T)])
    hull = CollisionWorld(iiwa, [Obstacle.hull(_corners(half), T)])
    rng = np.random.default_rng(3)
    qs = rng.uniform(iiwa.q_min, iiwa.q_max, size=(300, 7))
    a = np.array([box.in_collision(q) for q in qs])
    b = np.array([hull.in_collision(q) for q in qs])
    assert 0.05 < a.mean() < 0.95  # the sample sees both outcomes
    assert np.array_equal(a, b)


def test_hull_validation():
    with pytest.raises(InputError, match="N>=4"):
        Obstacle.hull(np.zeros((3, 3)))
    with pytest.raises(InputError, match="one plane"):
        Obstacle.hull(np.c_[np.random.default_rng(0).random((20, 2)), np.zeros(20)])
    with pytest.raises(InputError, match="finite"):
        Obstacle.hull(np.full((5, 3), np.nan))
    with pytest.raises(InputError, match="for kind"):
        Obstacle("box", (0.1, 0.1, 0.1), vertices=np.zeros((4, 3)))


def test_attached_object_collides_and_touches_its_own_hand(iiwa):
    q = np.array([0.0, 0.6, 0.0, -1.4, 0.0, 1.1, 0.0])
    T_tcp = iiwa.frame_pose(q, "tcp")
    # a wall 12 cm beyond the tcp along its approach axis: the bare arm is clear of it
    wall_T = T_tcp.copy()
    wall_T[:3, 3] = T_tcp[:3, 3] + 0.12 * T_tcp[:3, 2]
    wall = Obstacle.box((0.2, 0.2, 0.01), wall_T, name="wall")
    world = CollisionWorld(iiwa, [wall])
    assert not world.in_collision(q)
    # a 30 cm long stick held in the gripper, along the approach axis, reaches through the wall
    stick = Obstacle.box((0.01, 0.01, 0.15), name="stick")
    T_tcp_stick = Obstacle.at((0.0, 0.0, 0.1))
    carrying = world.attach(Attachment(stick, T_tcp_stick))
    assert carrying.in_collision(q)
    assert any("stick" in a and "wall" in b for a, b in carrying.colliding_pairs(q))
    # it overlaps the fingers and the palm, which is allowed: without the wall it is free
    assert not CollisionWorld(iiwa, attached=[Attachment(stick, T_tcp_stick)]).in_collision(q)
    # unless the hand is not allowed to touch it
    strict = CollisionWorld(iiwa, attached=[Attachment(stick, T_tcp_stick, touch=("nothing",))])
    assert strict.in_collision(q)
    # allowed pairs switch the stick-wall pair off; padding keeps the attachment
    assert not carrying.allow(("stick", "wall")).in_collision(q)
    assert carrying.padded(0.01).attached == carrying.attached
    assert not carrying.detach().in_collision(q)


def test_allowed_patterns_and_without(iiwa):
    q = np.zeros(7)
    T_tcp = iiwa.frame_pose(q, "tcp")
    touching = Obstacle("sphere", (0.05,), T_tcp, name="ball_7")
    world = CollisionWorld(
        iiwa, [touching, Obstacle.box((0.1, 0.1, 0.1), Obstacle.at((1, 1, 0)), name="far")]
    )
    assert world.in_collision(q)
    assert not world.allow(("gripper_*", "ball_*")).in_collision(q)
    assert not world.without("ball_7").in_collision(q)
    assert [o.name for o in world.without("ball_7").obstacles] == ["far"]
    with pytest.raises(InputError, match="no obstacles named"):
        world.without("nope")
    with pytest.raises(InputError, match="pattern"):
        CollisionWorld(iiwa, allowed=[("a",)])  # type: ignore[list-item]
    with pytest.raises(InputError, match="no frame"):
        CollisionWorld(iiwa, attached=[Attachment(touching, np.eye(4), frame="no_such_frame")])
    with pytest.raises(InputError, match="T_frame_obstacle"):
        Attachment(touching, np.eye(3))
    with pytest.raises(InputError, match="Obstacle"):
        CollisionWorld(iiwa, [object()])  # type: ignore[list-item]


def test_attachment_moves_with_the_arm(iiwa):
    ball = Attachment(
        Obstacle("sphere", (0.05,), name="ball"), Obstacle.at((0.0, 0.0, 0.3))
    )  # 30 cm past the tcp
    world = CollisionWorld(iiwa, attached=[ball])
    rng = np.random.default_rng(5)
    probe_hits = 0
    for q in rng.uniform(iiwa.q_min, iiwa.q_max, size=(40, 7)):
        p = iiwa.frame_pose(q, "tcp") @ np.array([0.0, 0.0, 0.3, 1.0])
        probe = CollisionWorld(iiwa, [Obstacle("sphere", (0.01,), Obstacle.at(p[:3]), name="probe")])
        carrying = probe.attach(ball)
        probe_hits += carrying.in_collision(q) and not probe.in_collision(q)
    assert probe_hits >= 30  # every configuration where only the ball can touch the probe
    assert len(world.attached) == 1


def test_broad_phase_agrees_with_every_pair(iiwa):
    """The AABB-tree broad phase gives the exhaustive answer, with hulls, margins, attachments, allowed pairs."""
    rng = np.random.default_rng(11)
    hulls = [
        Obstacle.hull(rng.normal(size=(60, 3)) * [0.05, 0.05, 0.08] + c, name=f"h{k}")
        for k, c in enumerate(([0.5, 0.2, 0.1], [0.4, -0.3, 0.3], [0.0, 0.5, 0.6], [-0.4, 0.0, 0.2]))
    ]
    table = Obstacle.box((0.6, 0.6, 0.02), Obstacle.at((0.3, 0.0, -0.03)), name="table")
    stick = Attachment(Obstacle.box((0.01, 0.01, 0.12), name="stick"), Obstacle.at((0.0, 0.0, 0.1)))
    worlds = [
        CollisionWorld(iiwa, [table, *hulls]),
        CollisionWorld(iiwa, [table, *hulls], margin=0.03),
        CollisionWorld(iiwa, [table, *hulls], margin=0.01, attached=[stick], allowed=[("stick", "h1")]),
        CollisionWorld(iiwa, [table, *hulls], allowed=[("iiwa_link_[4-7]*", "h*"), ("gripper_*", "*")]),
    ]
    qs = rng.uniform(iiwa.q_min, iiwa.q_max, size=(1500, 7))
    for w in worlds:
        fast = np.array([w.in_collision(q) for q in qs])
        ref = np.array([w.in_collision_exhaustive(q) for q in qs])
        assert 0.05 < ref.mean() < 0.9
        assert np.array_equal(fast, ref)


def test_colliding_names_use_the_given_names(iiwa):
    q = np.zeros(7)
    T_tcp = iiwa.frame_pose(q, "tcp")
    ball = Obstacle("sphere", (0.05,), T_tcp, name="ball_7")
    stick = Attachment(Obstacle.box((0.01, 0.01, 0.15), name="stick"), Obstacle.at((0.0, 0.0, 0.1)))
    world = CollisionWorld(iiwa, [ball], attached=[stick])
    names = world.colliding_names(q)
    raw = world.colliding_pairs(q)
    assert len(names) == len(raw) > 0
    assert ("stick", "ball_7") in names and ("attached_0_stick", "obstacle_0_ball_7") in raw
    assert all(b == "ball_7" for a, b in names if a.startswith("gripper_"))


def test_world_frame_obstacles_and_the_robot_base(iiwa):
    """Obstacles are in the world frame; the world places the robot by T_world_base: the same answers as the
    obstacles moved into the base frame, for derived worlds too; a released attachment stays where the
    frame let go of it."""
    rng = np.random.default_rng(2)
    T_world_base = np.array(
        [[0.0, 1.0, 0.0, 0.2], [-1.0, 0.0, 0.0, 0.55], [0.0, 0.0, 1.0, -0.1], [0, 0, 0, 1]]
    )
    T_base_world = np.linalg.inv(T_world_base)
    in_base = [
        Obstacle.box((0.3, 0.3, 0.02), Obstacle.at((0.5, 0.0, -0.03)), name="table"),
        Obstacle.hull(rng.normal(size=(40, 3)) * 0.05 + [0.45, 0.15, 0.3], name="hull"),
        Obstacle("sphere", (0.08,), Obstacle.at((0.3, -0.3, 0.5)), name="ball"),
    ]
    in_world = [o.moved(T_world_base @ o.T_world_obstacle) for o in in_base]
    world = CollisionWorld(iiwa, in_world, T_world_base=T_world_base)
    base = CollisionWorld(iiwa, in_base)
    assert world.obstacles == tuple(in_world) and np.array_equal(world.T_world_base, T_world_base)
    stick = Attachment(Obstacle.box((0.01, 0.01, 0.15), name="stick"), Obstacle.at((0.0, 0.0, 0.1)))
    qs = rng.uniform(iiwa.q_min, iiwa.q_max, size=(400, 7))
    pairs = [
        (world, base),
        (world.without("ball"), base.without("ball")),
        (world.attach(stick).allow(("stick", "table")), base.attach(stick).allow(("stick", "table"))),
        (world.padded(0.02), base.padded(0.02)),
        (world.without("ball").with_obstacles(in_world[2]), base.without("ball").with_obstacles(in_base[2])),
    ]
    for a, b in pairs:
        hits = np.array([a.in_collision(q) for q in qs])
        assert 0.05 < hits.mean() < 0.95 and np.array_equal(hits, [b.in_collision(q) for q in qs])
        assert a.T_world_base is not None
    assert CollisionWorld(iiwa, in_base).T_world_base is None
    # the stick let go with the tcp at T_world_tcp lies 10 cm along the tcp's z
    q = qs[0]
    T_world_tcp = T_world_base @ iiwa.frame_pose(q, "tcp")
    left = stick.released(T_world_tcp)
    assert left.name == "stick" and np.allclose(
        left.T_world_obstacle, T_world_tcp @ Obstacle.at((0.0, 0.0, 0.1))
    )
    assert np.allclose(
        T_base_world @ left.T_world_obstacle, iiwa.frame_pose(q, "tcp") @ stick.T_frame_obstacle
    )
    with pytest.raises(InputError, match="T_world_base"):
        CollisionWorld(iiwa, in_world, T_world_base=np.diag([1.0, 1.0, 2.0, 1.0]))
