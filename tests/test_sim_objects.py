# SPDX-License-Identifier: BSD-3-Clause
"""Procedural object families (catmanip.sim.families, .primitives, .ranges, .sampling) and mesh files / user
objects (catmanip.sim.meshio)."""

from __future__ import annotations

import colorsys
import itertools
import json
import math
import struct
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import quad

from catmanip.exceptions import DataFileError, InputError
from catmanip.sim.families import (
    BOWL_BANDS,
    BOWL_SECTORS,
    CATEGORIES,
    CUP_WALL_SEGMENTS,
    DEFAULT_GRIPPER_PARAMS,
    DEFAULT_HAND_PARAMS,
    DENSITIES,
    make_ball,
    make_bottle,
    make_box,
    make_can,
    make_gripper,
    make_hand,
    object_from_params,
)
from catmanip.sim.meshio import MIN_USER_EXTENT, load_mesh, load_objects_json, mass_properties, user_object
from catmanip.sim.ranges import BOX_SIZE_CLASS_RANGES, BOX_SIZE_CLASSES, COLOR_RANGES, PARAM_RANGES
from catmanip.sim.sampling import sample_object
from catmanip.sim.types import Mesh, ObjectModel

# Every family with the options that change its shape.
VARIANTS: list[tuple[str, dict[str, object]]] = [
    ("box", {}),
    ("box", {"size_class": "small"}),
    ("box", {"size_class": "large"}),
    ("bottle", {}),
    ("cup", {"handle": True}),
    ("cup", {"handle": False}),
    ("brush", {}),
    ("can", {}),
    ("ball", {}),
    ("bowl", {}),
    ("cone", {}),
    ("hand", {}),
    ("hand", {"n_fingers": 2}),
    ("gripper", {}),
]
CASES = [(c, s, kw) for c, kw in VARIANTS for s in ("train", "test")]
IDS = [f"{c}-{s}-{'-'.join(f'{k}={v}' for k, v in kw.items())}" for c, s, kw in CASES]
OBJECT_CATEGORIES = [c for c in CATEGORIES if c not in ("hand", "gripper")]


def _sample(category: str, split: str, seed: int = 0, **kw: object) -> ObjectModel:
    return sample_object(category, split, np.random.default_rng(seed), **kw)


def _volume(mesh: Mesh) -> float:
    v, f = mesh.vertices, mesh.faces
    return float(np.einsum("ij,ij->i", v[f[:, 0]], np.cross(v[f[:, 1]], v[f[:, 2]])).sum() / 6.0)


def _edge_counts(mesh: Mesh) -> np.ndarray:
    f = mesh.faces
    edges = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    return np.unique(edges, axis=0, return_counts=True)[1]


def _inside(hull: Mesh, points: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    """Which points lie inside a convex mesh with outward faces (on every face's inner side)."""
    v, f = hull.vertices, hull.faces
    a = v[f[:, 0]]
    n = np.cross(v[f[:, 1]] - a, v[f[:, 2]] - a)
    keep = np.linalg.norm(n, axis=1) > 1e-15
    a, n = a[keep], n[keep] / np.linalg.norm(n[keep], axis=1, keepdims=True)
    d = np.einsum("pk,fk->pf", points, n) - np.einsum("fk,fk->f", a, n)[None, :]
    return np.all(d <= tol, axis=1)


def _inside_any(model: ObjectModel, points: np.ndarray) -> np.ndarray:
    return np.any([_inside(c, points) for c in model.collision], axis=0)


# --------------------------------------------------------------------------------------------------
# Mesh quality
# --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize(("category", "split", "kw"), CASES, ids=IDS)
def test_meshes_watertight_outward_and_resting(category: str, split: str, kw: dict[str, object]) -> None:
    m = _sample(category, split, 3, **kw)
    assert m.category == category and m.source == "procedural"
    assert m.visual.vertices.dtype == np.float64 and m.visual.vertices.shape[1] == 3
    assert m.visual.faces.dtype == np.int32 and m.visual.faces.shape[1] == 3
    assert np.all(_edge_counts(m.visual) == 2), "every edge of the visual mesh is shared by two faces"
    assert _volume(m.visual) > 0
    assert len(m.visual.faces) <= 2000
    assert m.collision
    for part in m.collision:
        assert np.all(_edge_counts(part) == 2)
        assert _volume(part) > 0
        assert np.all(_inside(part, part.vertices.mean(axis=0, keepdims=True)))  # convex, outward
    assert 0.005 < m.mass < 1.0
    assert all(len(c) == 3 and all(isinstance(x, int) and 0 <= x <= 255 for x in c) for c in [m.color])
    for kp in m.keypoints.values():
        assert kp.shape == (3,) and kp.dtype == np.float64
    if category not in ("hand", "gripper"):
        v = m.visual.vertices
        assert v[:, 2].min() == pytest.approx(0.0, abs=1e-12)
        foot = v[v[:, 2] < 1e-9]
        centre = 0.5 * (foot[:, :2].min(axis=0) + foot[:, :2].max(axis=0))
        np.testing.assert_allclose(centre, 0.0, atol=1e-9)
        # The collision parts cover the visual extent (within the polygonal approximation).
        cv = np.concatenate([c.vertices for c in m.collision])
        np.testing.assert_allclose(cv.min(axis=0), v.min(axis=0), atol=0.02 * np.ptp(v, axis=0).max())
        np.testing.assert_allclose(cv.max(axis=0), v.max(axis=0), atol=0.02 * np.ptp(v, axis=0).max())


def _frustum_volume(r0: float, r1: float, h: float) -> float:
    return math.pi * h * (r0 * r0 + r0 * r1 + r1 * r1) / 3.0


def _analytic_volume(m: ObjectModel) -> float:
    p = m.params
    c = m.category
    if c == "box":
        return p["sx"] * p["sy"] * p["sz"]
    if c == "can":
        return math.pi * p["radius"] ** 2 * p["height"]
    if c == "cone":
        return math.pi * p["radius"] ** 2 * p["height"] / 3.0
    if c == "ball":
        return 4.0 / 3.0 * math.pi * p["radius"] ** 3
    if c == "bottle":
        rb, rn, hn = p["body_radius"], p["neck_radius"], p["neck_height"]
        lip = min(max(0.0015, 0.15 * rn), 0.5 * rn)
        return (
            math.pi * rb * rb * p["body_height"]
            + _frustum_volume(rb, rn, p["shoulder_height"])
            + math.pi * rn * rn * hn
            - math.pi * (rn - lip) ** 2 * 0.4 * hn
        )
    if c == "cup":
        ro, h, t, tb = p["outer_radius"], p["height"], p["wall_thickness"], p["bottom_thickness"]
        v = math.pi * ro * ro * h - math.pi * (ro - t) ** 2 * (h - tb)
        if p["handle"]:
            v += math.pi * p["handle_thickness"] ** 2 * math.pi * p["handle_radius"]  # half torus (Pappus)
        return v
    if c == "bowl":
        rad, t, f = p["radius"], p["wall_thickness"], p["foot_ratio"]
        zc = rad * math.sqrt(1 - f * f)
        lip_w, lip_h = 0.08 * rad, t

        def outer(z: float) -> float:
            return (rad + lip_w) ** 2 if z > zc - lip_h else rad * rad - (z - zc) ** 2

        def inner(z: float) -> float:
            return (rad - t) ** 2 - (z - zc) ** 2

        return math.pi * (quad(outer, 0, zc, points=[zc - lip_h])[0] - quad(inner, t, zc)[0])
    if c == "brush":
        lb, wb, tf = p["bristle_length"], p["bristle_width"], p["ferrule_thickness"]
        w0, w1, t0, t1 = wb, 0.9 * wb, 0.85 * tf, 0.34 * tf
        bristles = lb * (w0 * t0 + w1 * t1) / 3.0 + lb * (w0 * t1 + w1 * t0) / 6.0  # linear w(x), t(x)
        return (
            p["handle_length"] * p["handle_width"] * p["handle_thickness"]
            + p["ferrule_length"] * wb * tf
            + bristles
        )
    raise AssertionError(c)


@pytest.mark.parametrize(("category", "split", "kw"), [c for c in CASES if c[0] not in ("hand", "gripper")])
def test_signed_volume_matches_analytic(category: str, split: str, kw: dict[str, object]) -> None:
    for seed in range(3):
        m = _sample(category, split, seed, **kw)
        assert _volume(m.visual) == pytest.approx(_analytic_volume(m), rel=0.03)


def test_mass_properties() -> None:
    m = make_box("b", {"sx": 0.1, "sy": 0.06, "sz": 0.04}, (1, 2, 3))
    com, inertia = mass_properties(m.visual, 2.0)
    np.testing.assert_allclose(com, [0, 0, 0.02], atol=1e-12)
    expected = np.diag([0.06**2 + 0.04**2, 0.1**2 + 0.04**2, 0.1**2 + 0.06**2]) * 2.0 / 12.0
    np.testing.assert_allclose(inertia, expected, atol=1e-12)
    ball = make_ball("s", {"radius": 0.03}, (1, 2, 3))
    com, inertia = mass_properties(ball.visual, 1.0)
    np.testing.assert_allclose(com, [0, 0, 0.03], atol=1e-9)
    np.testing.assert_allclose(inertia, np.eye(3) * 0.4 * 0.03**2, rtol=0.04, atol=1e-12)
    with pytest.raises(InputError, match="mass"):
        mass_properties(m.visual, 0.0)


def test_masses_plausible() -> None:
    for split, size_class, seed in itertools.product(("train", "test"), (None, "small", "large"), range(5)):
        m = _sample("box", split, seed, size_class=size_class)
        assert 0.1 <= m.mass <= 0.5
        assert m.mass == pytest.approx(min(max(700.0 * _volume(m.visual), 0.1), 0.5))
    bottle = _sample("bottle", "train")
    assert bottle.mass == pytest.approx(DENSITIES["bottle"] * _volume(bottle.visual))


# --------------------------------------------------------------------------------------------------
# Dimensions and keypoints
# --------------------------------------------------------------------------------------------------


def test_box_dimensions_and_keypoints() -> None:
    m = make_box("b", {"sx": 0.1, "sy": 0.06, "sz": 0.05}, (10, 20, 30))
    np.testing.assert_allclose(m.visual.vertices.min(axis=0), [-0.05, -0.03, 0.0])
    np.testing.assert_allclose(m.visual.vertices.max(axis=0), [0.05, 0.03, 0.05])
    np.testing.assert_allclose(m.keypoints["top_center"], [0, 0, 0.05])
    assert m.height == pytest.approx(0.05) and m.name == "b" and m.color == (10, 20, 30)
    assert len(m.collision) == 1


def test_bottle_dimensions_and_opening() -> None:
    for seed, split in itertools.product(range(4), ("train", "test")):
        m = _sample("bottle", split, seed)
        p, v = m.params, m.visual.vertices
        top = p["body_height"] + p["shoulder_height"] + p["neck_height"]
        assert m.height == pytest.approx(top)
        np.testing.assert_allclose(m.keypoints["opening"], [0, 0, top])
        np.testing.assert_allclose(m.keypoints["bottom_center"], [0, 0, 0])
        assert np.hypot(v[:, 0], v[:, 1]).max() == pytest.approx(p["body_radius"])
        # The neck top: every vertex above the shoulder is within the neck radius.
        neck = v[v[:, 2] > p["body_height"] + p["shoulder_height"] + 1e-9]
        assert np.hypot(neck[:, 0], neck[:, 1]).max() == pytest.approx(p["neck_radius"])
        assert len(m.collision) == 3
        body, shoulder, neck_part = m.collision
        assert body.vertices[:, 2].max() == pytest.approx(p["body_height"])
        assert neck_part.vertices[:, 2].max() == pytest.approx(top)
        assert np.hypot(neck_part.vertices[:, 0], neck_part.vertices[:, 1]).max() == pytest.approx(
            p["neck_radius"]
        )
        assert shoulder.vertices[:, 2].min() == pytest.approx(p["body_height"])


def test_brush_dimensions_and_keypoints() -> None:
    for seed, split in itertools.product(range(4), ("train", "test")):
        m = _sample("brush", split, seed)
        p, v = m.params, m.visual.vertices
        length = p["handle_length"] + p["ferrule_length"] + p["bristle_length"]
        assert np.ptp(v[:, 0]) == pytest.approx(length)
        assert v[:, 0].min() == pytest.approx(-(p["handle_length"] + p["ferrule_length"]) / 2)
        assert np.ptp(v[:, 1]) == pytest.approx(p["bristle_width"])
        assert m.height == pytest.approx(p["ferrule_thickness"])
        tip = m.keypoints["tip"]
        assert tip[0] == pytest.approx(v[:, 0].max())  # the far end of the bristles, at +x
        assert tip[1] == pytest.approx(0.0)
        far = v[np.isclose(v[:, 0], tip[0])]
        assert far[:, 2].min() < tip[2] < far[:, 2].max()
        bristles = m.collision[2]
        assert _inside(bristles, (tip - [1e-4, 0, 0])[None])[0]
        handle = m.keypoints["handle"]
        assert _inside(m.collision[0], handle[None])[0] and not _inside(m.collision[1], handle[None])[0]
        assert handle[0] < m.keypoints["ferrule"][0] < tip[0]
        assert _inside(m.collision[1], m.keypoints["ferrule"][None])[0]


def test_cup_dimensions_and_hollow() -> None:
    for seed, split, handle in itertools.product(range(3), ("train", "test"), (True, False)):
        m = _sample("cup", split, seed, handle=handle)
        p, v = m.params, m.visual.vertices
        ro, h, t, tb = p["outer_radius"], p["height"], p["wall_thickness"], p["bottom_thickness"]
        assert m.height == pytest.approx(h)
        np.testing.assert_allclose(m.keypoints["rim_center"], [0, 0, h])
        np.testing.assert_allclose(m.keypoints["bottom_center"], [0, 0, 0])
        assert len(m.collision) == 1 + CUP_WALL_SEGMENTS + (3 if handle else 0)
        assert CUP_WALL_SEGMENTS >= 12
        assert ("handle" in m.keypoints) is handle
        if handle:
            assert v[:, 0].max() == pytest.approx(m.keypoints["handle"][0] + p["handle_thickness"])
            assert _inside_any(m, m.keypoints["handle"][None])[0]
            assert v[:, 0].max() > ro + p["handle_radius"]
        else:
            assert np.hypot(v[:, 0], v[:, 1]).max() == pytest.approx(ro)
        # The axis at half height is inside no collision part; so is any point within the inner radius
        # above the bottom; points in the wall and the bottom are inside some part.
        assert not _inside_any(m, np.array([[0.0, 0.0, h / 2]]))[0]
        ang = np.linspace(0, 2 * np.pi, 37)
        zs = np.linspace(tb + 1e-3, h + 0.02, 7)
        for frac in (0.0, 0.5, 0.9):
            r = frac * (ro - t)
            pts = np.array([(r * math.cos(a), r * math.sin(a), z) for a in ang for z in zs])
            assert not np.any(_inside_any(m, pts))
        wall = np.array([((ro - t / 2) * math.cos(a), (ro - t / 2) * math.sin(a), h / 3) for a in ang + 0.01])
        assert np.all(_inside_any(m, wall))
        assert _inside_any(m, np.array([[0.0, 0.0, tb / 2]]))[0]


def test_bottle_neck_fits_inside_cup() -> None:
    for split in ("train", "test"):
        bottle = _sample("bottle", split, 1)
        cup = _sample("cup", split, 1, handle=False)
        # The cup's collision leaves a free cylinder wider than the bottle's neck.
        r = bottle.params["neck_radius"]
        p = cup.params
        pts = np.array(
            [
                (r * math.cos(a), r * math.sin(a), z)
                for a in np.linspace(0, 2 * np.pi, 24)
                for z in np.linspace(p["bottom_thickness"] + 0.01, p["height"], 5)
            ]
        )
        assert not np.any(_inside_any(cup, pts))


def test_bowl_dimensions_and_hollow() -> None:
    for seed, split in itertools.product(range(3), ("train", "test")):
        m = _sample("bowl", split, seed)
        p, v = m.params, m.visual.vertices
        rad, t, f = p["radius"], p["wall_thickness"], p["foot_ratio"]
        rim = rad * math.sqrt(1 - f * f)
        assert m.height == pytest.approx(rim)
        np.testing.assert_allclose(m.keypoints["rim_center"], [0, 0, rim])
        assert np.hypot(v[:, 0], v[:, 1]).max() == pytest.approx(1.08 * rad)
        foot = v[v[:, 2] < 1e-9]
        assert np.hypot(foot[:, 0], foot[:, 1]).max() == pytest.approx(f * rad)
        assert len(m.collision) == 1 + BOWL_SECTORS * BOWL_BANDS
        inner = [
            (0.0, 0.0, t + 2e-3),
            (0.0, 0.0, rim / 2),
            (0.5 * rad, 0.0, rim * 0.8),
            (0, -0.6 * rad, rim * 0.9),
        ]
        assert not np.any(_inside_any(m, np.array(inner)))
        shell = [
            ((rad - t / 2) * math.cos(a), (rad - t / 2) * math.sin(a), rim - 2 * t)
            for a in np.linspace(0, 6, 9)
        ]
        assert np.all(_inside_any(m, np.array(shell)))


def test_distractor_dimensions() -> None:
    can = _sample("can", "train")
    assert can.height == pytest.approx(can.params["height"])
    np.testing.assert_allclose(can.keypoints["top_center"], [0, 0, can.params["height"]])
    ball = _sample("ball", "test")
    r = ball.params["radius"]
    np.testing.assert_allclose(np.ptp(ball.visual.vertices, axis=0), 2 * r, rtol=1e-6)
    np.testing.assert_allclose(ball.keypoints["center"], [0, 0, r])
    np.testing.assert_allclose(np.linalg.norm(ball.visual.vertices - [0, 0, r], axis=1), r)
    cone = _sample("cone", "train")
    np.testing.assert_allclose(cone.keypoints["apex"], [0, 0, cone.params["height"]])
    assert cone.height == pytest.approx(cone.params["height"])


def test_hand_and_gripper_frames() -> None:
    for split, nf in itertools.product(("train", "test"), (2, 3, 5)):
        hand = _sample("hand", split, n_fingers=nf)
        p = hand.params
        assert len(hand.collision) == 1 + nf
        np.testing.assert_allclose(hand.keypoints["grasp_center"], 0.0)
        palm = hand.keypoints["palm"]
        assert palm[2] < 0 and palm[:2] == pytest.approx([0, 0])
        # The grasp centre is free, between the thumb (-x) and the fingers (+x), below the palm.
        assert not _inside_any(hand, np.zeros((1, 3)))[0]
        assert hand.keypoints["thumb_tip"][0] < 0 < hand.keypoints["finger_tip"][0]
        assert hand.keypoints["thumb_tip"][2] > 0 and hand.keypoints["finger_tip"][2] > 0
        gap = np.array(
            [[x, 0.0, 0.0] for x in np.linspace(-0.45, 0.45, 19) * (p["palm_length"] - 2 * p["finger_width"])]
        )
        assert not np.any(_inside_any(hand, gap))
        assert _inside_any(hand, palm[None] - [0, 0, 1e-3])[0]
    g = make_gripper()
    assert g.params == DEFAULT_GRIPPER_PARAMS and len(g.collision) == 3
    np.testing.assert_allclose(g.keypoints["tcp"], 0.0)
    w = g.params["opening"]
    np.testing.assert_allclose(g.keypoints["finger_pos"], [w / 2, 0, 0])
    np.testing.assert_allclose(g.keypoints["finger_neg"], [-w / 2, 0, 0])
    assert g.collision[1].vertices[:, 0].min() == pytest.approx(w / 2)
    assert g.collision[2].vertices[:, 0].max() == pytest.approx(-w / 2)
    assert not _inside_any(g, np.array([[0.0, 0.0, 0.0], [0.45 * w, 0, 0], [-0.45 * w, 0, 0]])).any()
    assert g.keypoints["palm"][2] < 0 and g.keypoints["flange"][2] < g.keypoints["palm"][2]
    assert make_hand().params == DEFAULT_HAND_PARAMS


# --------------------------------------------------------------------------------------------------
# Ranges, colours, sampling
# --------------------------------------------------------------------------------------------------


def _disjoint(a: tuple[float, float], b: tuple[float, float]) -> bool:
    return a[1] < b[0] or b[1] < a[0]


def test_param_ranges_disjoint_between_splits() -> None:
    assert set(PARAM_RANGES) == set(CATEGORIES)
    for category, splits in PARAM_RANGES.items():
        assert set(splits) == {"train", "test"}
        assert set(splits["train"]) == set(splits["test"]) and splits["train"], category
        for key in splits["train"]:
            tr, te = splits["train"][key], splits["test"][key]
            assert tr[0] < tr[1] and te[0] < te[1]
            assert _disjoint(tr, te), (category, key)
    classes = BOX_SIZE_CLASS_RANGES
    assert set(classes) == set(BOX_SIZE_CLASSES)
    pairs = [(c, s) for c in classes for s in ("train", "test")]
    for (c1, s1), (c2, s2) in itertools.combinations(pairs, 2):
        for key in ("sx", "sy", "sz"):
            assert _disjoint(classes[c1][s1][key], classes[c2][s2][key]), (c1, s1, c2, s2, key)


def test_small_box_fits_on_large_box() -> None:
    classes = BOX_SIZE_CLASS_RANGES
    for s_small, s_large in itertools.product(("train", "test"), repeat=2):
        for key in ("sx", "sy", "sz"):
            assert classes["small"][s_small][key][1] < classes["large"][s_large][key][0]
    for seed, split in itertools.product(range(10), ("train", "test")):
        rng = np.random.default_rng(seed)
        small = sample_object("box", split, rng, "small", size_class="small")
        large = sample_object("box", split, rng, "large", size_class="large")
        assert small.params["sx"] < large.params["sx"] and small.params["sy"] < large.params["sy"]
        ps, pl = small.params, large.params
        assert ps["sx"] * ps["sy"] * ps["sz"] < 0.5 * pl["sx"] * pl["sy"] * pl["sz"]


def test_color_ranges_disjoint() -> None:
    assert set(COLOR_RANGES) == set(CATEGORIES)
    boxes = []
    for category, splits in COLOR_RANGES.items():
        assert _disjoint(splits["train"]["hue"], splits["test"]["hue"]), category
        for split in ("train", "test"):
            c = splits[split]
            assert 0 <= c["hue"][0] < c["hue"][1] < 360
            assert (
                0 <= c["saturation"][0] < c["saturation"][1] <= 1 and 0 <= c["value"][0] < c["value"][1] <= 1
            )
            boxes.append(((category, split), c))
    for (k1, c1), (k2, c2) in itertools.combinations(boxes, 2):
        assert any(_disjoint(c1[d], c2[d]) for d in ("hue", "saturation", "value")), (k1, k2)


@pytest.mark.parametrize("category", CATEGORIES)
def test_samples_fall_in_their_split_ranges(category: str) -> None:
    for split, seed in itertools.product(("train", "test"), range(25)):
        rng = np.random.default_rng(seed)
        size_class = ("small", "large", None)[seed % 3] if category == "box" else None
        kw = {"size_class": size_class} if category == "box" else {}
        m = sample_object(category, split, rng, **kw)
        ranges = BOX_SIZE_CLASS_RANGES[size_class][split] if size_class else PARAM_RANGES[category][split]
        for key, (lo, hi) in ranges.items():
            assert lo <= m.params[key] <= hi, (category, split, key)
        hsv = colorsys.rgb_to_hsv(*(x / 255 for x in m.color))
        c = COLOR_RANGES[category][split]
        sat_lo, sat_hi = c["saturation"]
        assert sat_lo - 0.02 <= hsv[1] <= sat_hi + 0.02
        if hsv[1] > 0.2:  # the hue of a grey is not defined
            lo, hi = c["hue"]
            assert lo - 2.0 <= 360 * hsv[0] <= hi + 2.0, (category, split, m.color)


def test_cup_handle_coin_and_options() -> None:
    handles = {_sample("cup", "train", s).params["handle"] for s in range(20)}
    assert handles == {0.0, 1.0}
    assert _sample("hand", "train").params["n_fingers"] == 5.0


@pytest.mark.parametrize("category", CATEGORIES)
def test_sampling_is_deterministic_and_rebuildable(category: str) -> None:
    a = _sample(category, "test", 42)
    b = _sample(category, "test", 42)
    c = _sample(category, "test", 43)
    assert a.params == b.params and a.color == b.color and a.mass == b.mass
    np.testing.assert_array_equal(a.visual.vertices, b.visual.vertices)
    assert a.params != c.params
    # Rebuilt from truth.json-like data: the same object.
    data = json.loads(json.dumps({"category": a.category, "params": a.params, "color": list(a.color)}))
    r = object_from_params(data["category"], data["params"], data["color"], "again")
    assert r.name == "again" and r.params == a.params and r.color == a.color and r.mass == a.mass
    np.testing.assert_array_equal(r.visual.vertices, a.visual.vertices)
    np.testing.assert_array_equal(r.visual.faces, a.visual.faces)
    assert len(r.collision) == len(a.collision)
    for p, q in zip(r.collision, a.collision, strict=True):
        np.testing.assert_array_equal(p.vertices, q.vertices)
    assert r.keypoints.keys() == a.keypoints.keys()
    for k in a.keypoints:
        np.testing.assert_array_equal(r.keypoints[k], a.keypoints[k])


def test_default_name_and_explicit_name() -> None:
    assert _sample("cone", "train").name == "cone"
    assert sample_object("cone", "train", np.random.default_rng(0), "cone_3").name == "cone_3"


def test_bad_input() -> None:
    rng = np.random.default_rng(0)
    with pytest.raises(InputError, match="expected one of"):
        sample_object("teapot", "train", rng)
    with pytest.raises(InputError, match="split"):
        sample_object("box", "val", rng)
    with pytest.raises(InputError, match="Generator"):
        sample_object("box", "train", 0)  # type: ignore[arg-type]
    with pytest.raises(InputError, match="size_class"):
        sample_object("box", "train", rng, size_class="medium")
    with pytest.raises(InputError, match="options"):
        sample_object("bottle", "train", rng, size_class="small")
    with pytest.raises(InputError, match="n_fingers"):
        sample_object("hand", "train", rng, n_fingers=7)
    with pytest.raises(InputError, match="expected keys"):
        make_box("b", {"sx": 0.1, "sy": 0.1}, (1, 2, 3))
    with pytest.raises(InputError, match="expected keys"):
        make_box("b", {"sx": 0.1, "sy": 0.1, "sz": 0.1, "sw": 1.0}, (1, 2, 3))
    with pytest.raises(InputError, match="> 0"):
        make_box("b", {"sx": 0.1, "sy": -0.1, "sz": 0.1}, (1, 2, 3))
    with pytest.raises(InputError, match="finite"):
        make_can("c", {"radius": float("nan"), "height": 0.1}, (1, 2, 3))
    with pytest.raises(InputError, match=r"0\.\.255"):
        make_box("b", {"sx": 0.1, "sy": 0.1, "sz": 0.1}, (1, 2, 300))
    with pytest.raises(InputError, match="name"):
        make_box("", {"sx": 0.1, "sy": 0.1, "sz": 0.1}, (1, 2, 3))
    good = _sample("bottle", "train").params
    with pytest.raises(InputError, match="neck_radius < body_radius"):
        make_bottle("b", {**good, "neck_radius": 1.0}, (1, 2, 3))
    with pytest.raises(InputError, match="expected one of"):
        object_from_params("teapot", {}, (1, 2, 3), "x")


# --------------------------------------------------------------------------------------------------
# Mesh files and user objects
# --------------------------------------------------------------------------------------------------

_CUBE_V = np.array(
    [[x, y, z] for z in (0.0, 1.0) for y in (0.0, 1.0) for x in (0.0, 1.0)], dtype=np.float64
)  # index x + 2 y + 4 z
_CUBE_QUADS = [(0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2), (1, 3, 7, 5)]  # outward


def _cube_triangles(offset: np.ndarray | None = None) -> np.ndarray:
    v = _CUBE_V + (0 if offset is None else offset)
    return np.array([[v[q[0]], v[q[k]], v[q[k + 1]]] for q in _CUBE_QUADS for k in (1, 2)])


def _write_obj(
    path: Path, vertices: np.ndarray, polygons: list[tuple[int, ...]], style: str = "plain"
) -> None:
    lines = ["# test cube", "o cube", "mtllib none.mtl"]
    lines += [f"v {float(x)!r} {float(y)!r} {float(z)!r}" for x, y, z in vertices]
    lines += ["vt 0 0", "vn 0 0 1", "s off"]
    for poly in polygons:
        if style == "plain":
            refs = [str(i + 1) for i in poly]
        elif style == "full":
            refs = [f"{i + 1}/1/1" for i in poly]
        elif style == "normal":
            refs = [f"{i + 1}//1" for i in poly]
        else:  # negative (relative) indices
            refs = [str(i - len(vertices)) for i in poly]
        lines.append("f " + " ".join(refs))
    path.write_text("\n".join(lines) + "\n")


def _write_stl_ascii(path: Path, triangles: np.ndarray) -> None:
    out = ["solid cube"]
    for tri in triangles:
        n = np.cross(tri[1] - tri[0], tri[2] - tri[0])
        out += [f"  facet normal {n[0]:e} {n[1]:e} {n[2]:e}", "    outer loop"]
        out += [f"      vertex {x:.9e} {y:.9e} {z:.9e}" for x, y, z in tri]
        out += ["    endloop", "  endfacet"]
    path.write_text("\n".join([*out, "endsolid cube"]) + "\n")


def _write_stl_binary(path: Path, triangles: np.ndarray, header: bytes = b"binary cube") -> None:
    data = header.ljust(80, b"\0") + struct.pack("<I", len(triangles))
    for tri in triangles:
        data += struct.pack("<12fH", 0.0, 0.0, 0.0, *tri.ravel().tolist(), 0)
    path.write_bytes(data)


@pytest.mark.parametrize("style", ["plain", "full", "normal", "negative"])
def test_obj_round_trip(tmp_path: Path, style: str) -> None:
    path = tmp_path / "cube.obj"
    _write_obj(path, _CUBE_V, _CUBE_QUADS, style)
    mesh = load_mesh(path)
    np.testing.assert_array_equal(mesh.vertices, _CUBE_V)
    assert mesh.faces.shape == (12, 3) and mesh.faces.dtype == np.int32
    assert np.all(_edge_counts(mesh) == 2)
    assert _volume(mesh) == pytest.approx(1.0)


@pytest.mark.parametrize("kind", ["ascii", "binary", "binary-solid-header"])
def test_stl_round_trip(tmp_path: Path, kind: str) -> None:
    path = tmp_path / "cube.STL"
    tris = _cube_triangles()
    if kind == "ascii":
        _write_stl_ascii(path, tris)
    else:
        _write_stl_binary(path, tris, b"solid looks ascii" if kind == "binary-solid-header" else b"cube")
    mesh = load_mesh(path)
    assert mesh.vertices.shape == (8, 3) and mesh.faces.shape == (12, 3)
    assert np.all(_edge_counts(mesh) == 2)  # corners merged into shared vertices
    assert _volume(mesh) == pytest.approx(1.0)
    np.testing.assert_allclose(np.sort(mesh.vertices, axis=0), np.sort(_CUBE_V, axis=0))


def test_user_object_recentres_and_scales(tmp_path: Path) -> None:
    path = tmp_path / "cube.stl"
    _write_stl_binary(path, _cube_triangles(np.array([5.0, -3.0, 7.0])))
    m = user_object(path, "box", scale=0.05, color=(1, 2, 3))
    v = m.visual.vertices
    np.testing.assert_allclose(v.min(axis=0), [-0.025, -0.025, 0.0], atol=1e-9)
    np.testing.assert_allclose(v.max(axis=0), [0.025, 0.025, 0.05], atol=1e-9)
    assert m.name == "cube" and m.category == "box" and m.color == (1, 2, 3) and m.source == str(path)
    assert len(m.collision) == 1
    assert m.mass == pytest.approx(500.0 * 0.05**3)
    assert m.params["scale"] == 0.05 and m.params["sz"] == pytest.approx(0.05)
    np.testing.assert_allclose(m.keypoints["top_center"], [0, 0, 0.05], atol=1e-9)
    assert _volume(m.visual) > 0


def test_user_object_inward_mesh_is_flipped(tmp_path: Path) -> None:
    path = tmp_path / "inside_out.obj"
    _write_obj(path, _CUBE_V, [q[::-1] for q in _CUBE_QUADS])
    assert _volume(load_mesh(path)) < 0
    assert _volume(user_object(path, "box").visual) == pytest.approx(1.0)


def test_user_object_slabs_cover_mesh(tmp_path: Path) -> None:
    # An off-centre bottle as an OBJ: several slab hulls, resting on z = 0, centred on its footprint.
    bottle = make_bottle(
        "b",
        {
            "body_radius": 0.03,
            "body_height": 0.1,
            "shoulder_height": 0.03,
            "neck_radius": 0.012,
            "neck_height": 0.03,
        },
        (1, 1, 1),
    )
    path = tmp_path / "bottle.obj"
    _write_obj(path, bottle.visual.vertices * 10 + [1.0, 2.0, -4.0], [tuple(f) for f in bottle.visual.faces])
    m = user_object(path, "bottle", scale=0.1)
    assert len(m.collision) == 3
    np.testing.assert_allclose(m.visual.vertices, bottle.visual.vertices, atol=1e-9)
    total = sum(_volume(c) for c in m.collision)
    assert _volume(m.visual) <= total * (1 + 1e-9) and total < 1.15 * _volume(m.visual)
    assert m.mass == pytest.approx(500.0 * total)
    # The hulls cover the mesh: every vertex is inside some hull.
    assert np.all(np.any([_inside(c, m.visual.vertices, 1e-9) for c in m.collision], axis=0))
    one = user_object(path, "bottle", scale=0.1, n_slabs=1)
    assert len(one.collision) == 1


def test_user_object_bad_input(tmp_path: Path) -> None:
    path = tmp_path / "cube.obj"
    _write_obj(path, _CUBE_V, _CUBE_QUADS)
    for scale in (0.0, -1.0, float("nan")):
        with pytest.raises(InputError, match="scale"):
            user_object(path, "box", scale=scale)
    with pytest.raises(InputError, match="category"):
        user_object(path, "")
    with pytest.raises(InputError, match=r"0\.\.255"):
        user_object(path, "box", color=(1, 2))
    flat = tmp_path / "flat.obj"
    flat.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 4 3\n")
    with pytest.raises(DataFileError, match="volume"):
        user_object(flat, "box")


def test_user_object_too_small_to_be_seen(tmp_path: Path) -> None:
    # A 6 cm box modelled in centimetres and read with a scale 100 times too small: 0.6 mm, 0-1 pixels.
    path = tmp_path / "cube.obj"
    _write_obj(path, _CUBE_V, _CUBE_QUADS)
    with pytest.raises(
        InputError, match=r"at least 1 cm along x, y and z .* got extents \[0\.6, 0\.6, 0\.6\] mm"
    ):
        user_object(path, "box", scale=0.0006)  # the unit cube
    _write_obj(path, _CUBE_V * [1, 1, 0.1], _CUBE_QUADS)  # 5 cm wide, 5 mm high: lost in the table
    with pytest.raises(InputError, match=r"got extents \[50\.0, 50\.0, 5\.0\] mm with scale 0\.05"):
        user_object(path, "box", scale=0.05)
    assert user_object(path, "box", scale=0.1).height == pytest.approx(MIN_USER_EXTENT)  # the limit itself
    spec = tmp_path / "OBJECTS.json"
    spec.write_text(json.dumps([{"path": "cube.obj", "category": "box", "scale": 0.05}]))
    with pytest.raises(
        DataFileError, match=r"OBJECTS\.json: entry 0: .*cube\.obj: expected an object at least 1 cm"
    ):
        load_objects_json(spec)


@pytest.mark.parametrize(
    ("name", "content", "match"),
    [
        ("missing.obj", None, "missing"),
        ("empty.obj", b"", "empty"),
        ("empty.stl", b"  \n", "empty"),
        ("garbage.obj", b"hello world\nthis is no mesh\n", "'v' and 'f'"),
        ("binary.obj", bytes(range(256)) * 4, "'v' and 'f'|expected"),
        ("badv.obj", b"v 0 0 x\nf 1 1 1\n", "three numbers"),
        ("badindex.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", "vertex index"),
        ("degenerate.obj", b"v 0 0 0\nv 1 0 0\nf 1 2 2\n", "non-degenerate"),
        ("garbage.stl", b"\x01\x02garbage that is not an stl", "neither"),
        ("truncated.stl", b"\0" * 80 + struct.pack("<I", 5) + b"\0" * 60, "neither"),
        (
            "badascii.stl",
            b"solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0\nendloop\nendfacet\n",
            "vertex x y z",
        ),
        ("short.stl", b"solid x\n vertex 0 0 0\n vertex 1 0 0\nendsolid\n", "3 'vertex'"),
        ("nofacets.stl", b"solid x\nendsolid x\n", "at least one facet"),
        ("cube.ply", b"ply\n", "suffix"),
    ],
)
def test_bad_mesh_files(tmp_path: Path, name: str, content: bytes | None, match: str) -> None:
    path = tmp_path / name
    if content is not None:
        path.write_bytes(content)
    with pytest.raises(DataFileError, match=match):
        load_mesh(path)
    with pytest.raises(DataFileError):
        user_object(path, "thing")


def test_load_objects_json(tmp_path: Path) -> None:
    (tmp_path / "meshes").mkdir()
    _write_obj(tmp_path / "meshes" / "cube.obj", _CUBE_V, _CUBE_QUADS)
    _write_stl_ascii(tmp_path / "meshes" / "cube.stl", _cube_triangles())
    entries = [
        {"path": "meshes/cube.obj", "category": "box", "scale": 0.04, "color": [200, 10, 10]},
        {"path": str(tmp_path / "meshes" / "cube.stl"), "category": "box"},
        {"path": "meshes/cube.obj", "category": "box", "scale": 0.02, "color": None},
        {"path": "meshes/cube.obj", "category": "can", "scale": 0.03, "name": "my_can"},
    ]
    path = tmp_path / "OBJECTS.json"
    path.write_text(json.dumps(entries))
    models = load_objects_json(path)
    assert [m.name for m in models] == ["cube", "cube_2", "cube_3", "my_can"]
    assert models[0].color == (200, 10, 10) and models[0].height == pytest.approx(0.04)
    assert models[1].height == pytest.approx(1.0) and models[2].height == pytest.approx(0.02)
    assert models[3].category == "can"
    assert models[0].source == str(tmp_path / "meshes" / "cube.obj")


@pytest.mark.parametrize(
    ("content", "match"),
    [
        ("{not json", "JSON"),
        ('{"path": "cube.obj"}', "list"),
        ('["cube.obj"]', "object"),
        ('[{"path": "cube.obj"}]', "'category'"),
        ('[{"category": "box"}]', "'path'"),
        ('[{"path": "cube.obj", "category": "box", "size": 2}]', "unknown"),
        ('[{"path": "cube.obj", "category": "box", "scale": -1}]', "'scale'"),
        ('[{"path": "cube.obj", "category": "box", "scale": "big"}]', "'scale'"),
        ('[{"path": "cube.obj", "category": "box", "color": [1, 2]}]', "color"),
        ('[{"path": "cube.obj", "category": "box", "color": "red"}]', "color"),
        ('[{"path": "nope.obj", "category": "box"}]', "missing"),
        (
            '[{"path": "cube.obj", "category": "box", "name": "a"}, {"path": "cube.obj", "category": "box", "name": "a"}]',
            "unique",
        ),
    ],
)
def test_load_objects_json_errors(tmp_path: Path, content: str, match: str) -> None:
    _write_obj(tmp_path / "cube.obj", _CUBE_V, _CUBE_QUADS)
    path = tmp_path / "OBJECTS.json"
    path.write_text(content)
    with pytest.raises(DataFileError, match=match):
        load_objects_json(path)


def test_load_objects_json_missing(tmp_path: Path) -> None:
    with pytest.raises(DataFileError, match="missing"):
        load_objects_json(tmp_path / "OBJECTS.json")


# --------------------------------------------------------------------------------------------------
# In MuJoCo
# --------------------------------------------------------------------------------------------------


def test_objects_rest_in_mujoco_and_cup_holds_a_ball() -> None:
    mujoco = pytest.importorskip("mujoco")
    rng = np.random.default_rng(5)
    models = [sample_object(c, "train", rng, f"{c}_{i}") for i, c in enumerate(OBJECT_CATEGORIES)]
    models.append(sample_object("cup", "test", rng, "cup_handle", handle=True))
    spec = mujoco.MjSpec()
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[2, 2, 0.1])
    starts = {}
    for k, m in enumerate(models):
        starts[m.name] = np.array([0.3 * (k % 4), 0.3 * (k // 4), 0.0])
        body = spec.worldbody.add_body(name=m.name, pos=(starts[m.name] + [0, 0, 1e-4]).tolist())
        body.add_freejoint()
        for j, part in enumerate(m.collision):
            spec.add_mesh(
                name=f"{m.name}_{j}",
                uservert=part.vertices.ravel().tolist(),
                userface=part.faces.ravel().tolist(),
            )
            body.add_geom(
                type=mujoco.mjtGeom.mjGEOM_MESH, meshname=f"{m.name}_{j}", mass=m.mass / len(m.collision)
            )
    cup = models[OBJECT_CATEGORIES.index("cup")]
    probe = spec.worldbody.add_body(name="probe", pos=(starts[cup.name] + [0, 0, 0.15]).tolist())
    probe.add_freejoint()
    probe.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.01], mass=0.01)
    model = spec.compile()
    data = mujoco.MjData(model)
    for _ in range(1500):
        mujoco.mj_step(model, data)
    for m in models:
        if m.category == "ball":
            continue  # a polygonal ball may roll a little
        pos = data.xpos[model.body(m.name).id]
        np.testing.assert_allclose(pos, starts[m.name], atol=2e-3, err_msg=m.name)
        assert abs(data.xquat[model.body(m.name).id][0]) > 0.999, m.name
    ball = data.xpos[model.body("probe").id]
    # The probe fell into the cup and lies on its inner bottom.
    assert ball[2] == pytest.approx(cup.keypoints["inner_bottom"][2] + 0.01, abs=2e-3)
    np.testing.assert_allclose(ball[:2], starts[cup.name][:2], atol=cup.params["outer_radius"])
