# SPDX-License-Identifier: BSD-3-Clause
"""Training the step models on small synthetic labelled scenes: it learns which object is the target (the
red one) and the keypose, the same seed gives the same weights, and checkpoints round-trip or fail clearly."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest
import torch

from catmanip.exceptions import CheckpointError, InputError
from catmanip.learn.data import keypose_matrix, keypose_vector, make_batch, step_tensors
from catmanip.learn.networks import NetworkConfig
from catmanip.learn.train import TrainConfig, load_checkpoint, save_checkpoint, train

TINY = NetworkConfig(
    points=32,
    k=6,
    widths=(16, 16),
    shape_dim=16,
    rgb_dim=16,
    crop_size=8,
    encoder=(32, 16),
    hidden=16,
    keypose_hidden=8,
)


@dataclass(frozen=True)
class _Obj:
    points: np.ndarray
    crop: np.ndarray
    T_camera_object: np.ndarray


@dataclass(frozen=True)
class _Step:
    demo: str
    task: str
    step: int
    objects: tuple
    hand: int
    tool: int
    target: int
    T_target_tool: np.ndarray


def _scene(rng: np.random.Generator, demo: str, step: int) -> _Step:
    """A hand, a red target and grey distractors at random places; the keypose: 5 cm above the target."""
    m = int(rng.integers(4, 6))
    objs = []
    for _ in range(m):
        T = np.eye(4)
        T[:3, 3] = rng.uniform(-0.3, 0.3, 3)
        pts = T[:3, 3] + rng.normal(size=(40, 3)) * [0.04, 0.03, 0.02]
        crop = np.full((8, 8, 3), 128, np.uint8)
        objs.append(_Obj(pts, crop, T))
    target = int(rng.integers(1, m))
    objs[target] = _Obj(
        objs[target].points, np.full((8, 8, 3), (220, 30, 30), np.uint8), objs[target].T_camera_object
    )
    key = np.eye(4)
    key[:3, 3] = [0.0, 0.0, 0.05]
    tool = 0 if step == 1 else (1 if target != 1 else 2)  # step 2: the grasped object, not the hand
    return _Step(demo, "stack_small_on_large", step, tuple(objs), 0, tool, target, key)


def _dataset(n: int, seed: int) -> list[_Step]:
    rng = np.random.default_rng(seed)
    return [_scene(rng, f"demo_{d:04d}", s) for d in range(n) for s in (1, 2)]


def test_keypose_vector_round_trip() -> None:
    rng = np.random.default_rng(0)
    for _ in range(20):
        q = rng.normal(size=4)
        T = keypose_matrix(np.concatenate([rng.normal(size=3), q]))
        v = keypose_vector(T)
        assert v[3] >= 0 and abs(np.linalg.norm(v[3:]) - 1) < 1e-6
        np.testing.assert_allclose(keypose_matrix(v), T, atol=1e-6)


def test_lifted_moves_only_the_given_frames() -> None:
    from catmanip.learn.data import POINT_SCALE, lifted, scene_tensors

    rng = np.random.default_rng(3)
    frames = [np.eye(4) for _ in range(3)]
    for T in frames:
        T[:3, 3] = rng.normal(size=3)
    up = np.array([0.0, -0.6, -0.8])
    scene = scene_tensors(
        [rng.normal(size=(8, 3)) + T[:3, 3] for T in frames], [np.zeros((4, 4, 3), np.uint8)] * 3, frames, 0,
        num_points=8, tool=1, target=2, T_target_tool=np.eye(4), up=up,
    )  # fmt: skip
    up_scene = lifted(scene, (1, 0), 0.1)
    moved = (up_scene.frames - scene.frames)[:, :3, 3] * POINT_SCALE
    np.testing.assert_allclose(moved[0].numpy(), 0.1 * up, atol=1e-6)
    np.testing.assert_allclose(moved[1].numpy(), 0.1 * up, atol=1e-6)
    assert float(moved[2].abs().max()) == 0.0
    assert torch.equal(up_scene.frames[:, :3, :3], scene.frames[:, :3, :3])
    assert torch.equal(up_scene.points, scene.points) and torch.equal(up_scene.keypose, scene.keypose)
    assert lifted(scene, (1,), 0.0) is scene


@pytest.mark.slow  # trains twice / once for 30 epochs
def test_training_learns_the_target_and_is_reproducible(tmp_path) -> None:
    torch.set_num_threads(1)
    data = _dataset(24, seed=1)
    cfg = TrainConfig(epochs=30, lr=3e-3, batch_scenes=8, seed=3, patience=30)
    res = train(data, TINY, cfg)
    again = train(data, TINY, cfg)
    for step in (1, 2):
        for (k, a), (_, b) in zip(
            res.models[step].state_dict().items(), again.models[step].state_dict().items(), strict=True
        ):
            assert torch.equal(a, b), k
    test = [s for s in _dataset(10, seed=2) if s.step == 1]
    batch = make_batch([step_tensors(s, TINY.points) for s in test], 1)
    with torch.no_grad():
        logp, key = res.models[1](batch)
    right = 0
    for si in range(batch.num_scenes):
        sel = (batch.pair_scene == si).nonzero().squeeze(-1)
        right += int(sel[logp[sel].argmax()] == batch.label_pair[si])
    assert right >= 9  # of 10 novel scenes
    z = key[batch.label_pair][:, 2].numpy() * 0.1  # metres
    assert np.all(np.abs(z - 0.05) < 0.02)
    hist = res.history[1]
    best = hist["best_epoch"] - 1  # early stopping keeps the best validation score, not the lowest loss
    assert hist["val_score"][best] == min(hist["val_score"]) == hist["best_score"]
    assert hist["best_val"] == hist["val"][best] and hist["train"][-1] < hist["train"][0]
    from catmanip.learn.train import _validation

    scenes = [step_tensors(s, TINY.points) for s in test]
    loss, score = _validation(res.models[1], scenes, 1, 4)
    with torch.no_grad():
        full, parts = res.models[1].loss(batch)
    assert loss == pytest.approx(float(full), rel=1e-5)
    assert score == pytest.approx((10 - right) / 10 + parts["keypose"], rel=1e-5)  # wrong pairs + keypose
    # Checkpoint round trip, then damaged files.
    path = save_checkpoint(
        tmp_path / "m.pt",
        res,
        method="proposed",
        task="stack_small_on_large",
        network=TINY,
        config=cfg,
        schema_version=1,
    )
    loaded = load_checkpoint(path)
    with torch.no_grad():
        logp2, _ = loaded["models"][1](batch)
    assert torch.equal(logp, logp2) and loaded["task"] == "stack_small_on_large"
    with pytest.raises(CheckpointError, match="method 'proposed', not 'avgpool'"):
        load_checkpoint(path, method="avgpool")
    (tmp_path / "cut.pt").write_bytes(path.read_bytes()[:500])
    with pytest.raises(CheckpointError, match="truncated"):
        load_checkpoint(tmp_path / "cut.pt")
    torch.save({"weights": torch.zeros(3)}, tmp_path / "foreign.pt")
    with pytest.raises(CheckpointError, match="not a catmanip policy checkpoint"):
        load_checkpoint(tmp_path / "foreign.pt")
    with pytest.raises(CheckpointError, match="does not exist"):
        load_checkpoint(tmp_path / "none.pt")


def test_training_refuses_bad_input() -> None:
    with pytest.raises(InputError, match="no labelled steps"):
        train([], TINY)
    one = _dataset(2, seed=0)
    lonely = _Step("d", "pour", 1, one[0].objects[:1], 0, 0, 0, np.eye(4))
    with pytest.raises(InputError, match="at least two objects"):
        step_tensors(lonely, TINY.points)
    bad = one[0]
    nan_obj = _Obj(np.full((40, 3), np.nan), bad.objects[1].crop, bad.objects[1].T_camera_object)
    with pytest.raises(InputError, match="NaN"):
        step_tensors(_Step("d", "pour", 1, (bad.objects[0], nan_obj), 0, 0, 1, np.eye(4)), TINY.points)
    mixed = one + [_Step("x", "pour", 1, one[0].objects, 0, 0, 1, np.eye(4))]
    with pytest.raises(InputError, match="several tasks"):
        train(mixed, TINY)


@pytest.mark.parametrize("method", ["avgpool", "maxpool", "attention", "image_only"])
def test_baselines_train_and_refuse_scenes_beyond_their_heads(method, tmp_path) -> None:
    torch.set_num_threads(1)
    data = _dataset(12, seed=4)
    cfg = TrainConfig(epochs=3, lr=3e-3, batch_scenes=6, seed=0, patience=5)
    res = train(data, TINY, cfg, method=method)
    test = [s for s in _dataset(4, seed=5) if s.step == 2]
    batch = make_batch([step_tensors(s, TINY.points) for s in test], 2)
    with torch.no_grad():
        logp, key = res.models[2](batch)
    sums = torch.zeros(batch.num_scenes).index_add(0, batch.pair_scene, logp.exp())
    torch.testing.assert_close(sums, torch.ones(batch.num_scenes))  # a distribution over each scene's pairs
    assert key.shape == (len(logp), 7)
    path = save_checkpoint(
        tmp_path / "b.pt", res, method=method, task="pour", network=TINY, config=cfg, schema_version=1
    )
    assert type(load_checkpoint(path, method=method)["models"][2]) is type(res.models[2])
    # Eleven objects: beyond the baselines' ten-way heads; the proposed method takes any number.
    rng = np.random.default_rng(0)
    big = _scene(rng, "big", 1)
    extra = tuple(big.objects[1] for _ in range(11 - len(big.objects)))
    big = _Step("big", big.task, 1, big.objects + extra, 0, 0, 1, np.eye(4))
    many = make_batch([step_tensors(big, TINY.points)], 1)
    if method == "image_only":
        assert res.models[1](many)[0].shape == (10,)
    else:
        with pytest.raises(InputError, match="at most 10 objects"):
            res.models[1](many)
    with pytest.raises(InputError, match="method: expected one of"):
        train(data, TINY, cfg, method="gail")


@pytest.mark.slow  # trains twice / once for 30 epochs
def test_policy_decides_like_its_networks(tmp_path) -> None:
    from catmanip.decision import HAND
    from catmanip.learn.policy import Policy, object_name

    torch.set_num_threads(1)
    data = _dataset(24, seed=1)
    cfg = TrainConfig(epochs=30, lr=3e-3, batch_scenes=8, seed=3, patience=30)
    path = save_checkpoint(
        tmp_path / "m.pt",
        train(data, TINY, cfg),
        method="proposed",
        task="pour",
        network=TINY,
        config=cfg,
        schema_version=1,
    )
    policy = Policy.load(path)
    tests = [s for s in _dataset(10, seed=2) if s.step == 1]
    choices = policy.choose(tests, 1)
    right = 0
    for s, c in zip(tests, choices, strict=True):
        d = policy.decide(s, 1)
        assert d.tool == HAND and d.step == 1 and d.task == "pour"
        assert d.target == c.decision.target  # batched as alone (float rounding aside)
        np.testing.assert_allclose(d.T_target_tool, c.decision.T_target_tool, atol=1e-5)
        assert np.array_equal(policy.decide(s, 1).T_target_tool, d.T_target_tool)  # deterministic
        assert abs(c.probabilities.sum() - 1.0) < 1e-5 and d.score == pytest.approx(
            c.probabilities.max(), rel=1e-6
        )
        right += d.target == object_name(s.target)
        assert abs(d.T_target_tool[2, 3] - 0.05) < 0.02
    assert right >= 9
    s2 = next(s for s in _dataset(3, seed=7) if s.step == 2)
    fixed = policy.decide(s2, 2, tool=s2.tool)
    assert fixed.tool == object_name(s2.tool) and fixed.target != fixed.tool
    with pytest.raises(InputError, match="not a step-2 candidate"):
        policy.decide(s2, 2, tool=s2.hand)
    with pytest.raises(InputError, match="step 1 or 2"):
        policy.decide(s2, 3)


def _box_points(rng, size, T, n=400):
    """Points on the visible surface of a box (all six faces, enough for its spreads), in the camera."""
    local = (rng.uniform(-0.5, 0.5, (n, 3)) * size).astype(np.float64)
    face = rng.integers(0, 3, n)
    local[np.arange(n), face] = np.sign(local[np.arange(n), face]) * size[face] / 2
    return local @ T[:3, :3].T + T[:3, 3]


def _cylinder_points(rng, radius, height, T, n=600):
    """The side facing the camera (at the origin) and the top of an upright cylinder: a half arc and a disc."""
    a = rng.uniform(0, 2 * np.pi, 3 * n)
    normal = np.column_stack([np.cos(a), np.sin(a), np.zeros_like(a)]) @ T[:3, :3].T
    a = a[normal @ -T[:3, 3] > 0][:n]
    side = np.column_stack([radius * np.cos(a), radius * np.sin(a), rng.uniform(0, height, len(a))])
    r = radius * np.sqrt(rng.uniform(0, 1, n // 2))
    b = rng.uniform(0, 2 * np.pi, n // 2)
    top = np.column_stack([r * np.cos(b), r * np.sin(b), np.full(n // 2, height)])
    local = np.vstack([side, top]) - [0.0, 0.0, height / 2]
    return local @ T[:3, :3].T + T[:3, 3]


def test_learning_frames_are_upright_and_keyposes_round_trip() -> None:
    from catmanip.learn.data import (
        ANY_TURN,
        NO_SYMMETRY,
        QUARTER_TURNS,
        learning_frame,
        record_keypose,
        scene_tensors,
    )  # fmt: skip
    from catmanip.perception import pca_frame

    rng = np.random.default_rng(5)
    up = np.array([0.0, -0.6, -0.8])  # the plane normal toward the camera
    z = up
    x = np.cross([1.0, 0.0, 0.0], z)
    x /= np.linalg.norm(x)
    W = np.eye(4)  # a frame on the table, 0.8 m in front of the camera
    W[:3, :3] = np.column_stack([np.cross(z, x), x, z])
    W[:3, 3] = [0.0, 0.1, 0.8]
    shapes = [("box", [0.06, 0.10, 0.20]), ("box", [0.20, 0.05, 0.08]), ("box", [0.07, 0.071, 0.15]),
              ("cylinder", [0.04, 0.04, 0.15])]  # fmt: skip
    for kind, size in shapes:
        size = np.asarray(size)
        yaw = rng.uniform(-np.pi, np.pi)
        B = W.copy()
        B[:3, :3] = W[:3, :3] @ np.array(
            [[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]]
        )
        pts = _box_points(rng, size, B) if kind == "box" else _cylinder_points(rng, size[0], size[2], B)
        T = np.asarray(pca_frame(pts.astype(np.float32), up=up).T_camera_object, dtype=np.float64)
        offset, symmetry = learning_frame(pts, T, up)
        L = T[:3, :3] @ offset[:3, :3]
        origin = T[:3, 3] + T[:3, :3] @ offset[:3, 3]
        np.testing.assert_allclose(L.T @ L, np.eye(3), atol=1e-9)
        assert np.linalg.det(L) == pytest.approx(1.0)
        np.testing.assert_allclose(L[:, 2], up / np.linalg.norm(up), atol=1e-9)  # upright, whatever PCA's x
        toward = -T[:3, 3] - float(-T[:3, 3] @ up) * up
        toward /= np.linalg.norm(toward)
        axis_offset = (origin - B[:3, 3]) - float((origin - B[:3, 3]) @ up) * up / float(up @ up)
        assert np.linalg.norm(axis_offset) < 0.004  # the origin on the vertical through the centre ...
        bottom = B[:3, 3] - size[2] / 2 * up / np.linalg.norm(up)
        assert abs(float((origin - bottom) @ up) / np.linalg.norm(up)) < 0.004  # ... at the lowest point
        if kind == "cylinder":
            assert symmetry == ANY_TURN and float(L[:, 0] @ toward) > 0.999  # round: toward the camera
        elif max(size[:2]) / min(size[:2]) > 1.5:
            assert symmetry == NO_SYMMETRY
            assert abs(float(L[:, 0] @ B[:3, int(np.argmax(size[:2]))])) > 0.99  # the long side
        else:
            assert symmetry == QUARTER_TURNS
            assert max(abs(float(L[:, 0] @ B[:3, k])) for k in (0, 1)) > 0.99  # along a side
            assert float(L[:, 0] @ toward) >= np.cos(np.pi / 4) - 1e-6  # the side facing the camera most
    # a labelled keypose goes in between learning frames and comes back between record frames
    frames = [np.eye(4) for _ in range(3)]
    pts = []
    for k, size in enumerate(([0.1, 0.1, 0.1], [0.2, 0.05, 0.08], [0.06, 0.1, 0.2])):
        B = W.copy()
        B[:3, 3] += [0.2 * k, 0.0, 0.0]
        p = _box_points(rng, np.asarray(size), B)
        pts.append(p)
        frames[k] = np.asarray(pca_frame(p.astype(np.float32), up=up).T_camera_object, dtype=np.float64)
    K = np.linalg.inv(frames[2]) @ frames[1]
    scene = scene_tensors(pts, [np.zeros((4, 4, 3), np.uint8)] * 3, frames, 0, num_points=64, tool=1,
                          target=2, T_target_tool=K, up=up)  # fmt: skip
    np.testing.assert_allclose(scene.offsets[0], np.eye(4))  # the hand keeps its grasp frame
    back = record_keypose(scene, 1, 2, keypose_matrix(scene.keypose.numpy()))
    np.testing.assert_allclose(back, K, atol=1e-5)


def _random_keys(seed: int, n: int) -> torch.Tensor:
    rng = np.random.default_rng(seed)
    return torch.tensor(np.array([keypose_vector(keypose_matrix(np.r_[rng.normal(size=3), rng.normal(size=4)]))
                                  for _ in range(n)]))  # fmt: skip


def test_keypose_loss_is_blind_to_the_targets_symmetry() -> None:
    from catmanip.learn.networks import canonical_keypose, keypose_loss, turned_about_z

    rng = np.random.default_rng(8)
    label = _random_keys(8, 6)
    quarter = turned_about_z(label, torch.full((6,), np.pi / 2))
    anyturn = turned_about_z(label, torch.tensor(rng.uniform(-np.pi, np.pi, 6)))
    none, four, free = (torch.full((6,), v) for v in (0, 4, -1))
    assert float(keypose_loss(quarter, label, none)) > 0.1
    # a square target: every quarter turn of a label is learnt as the same value, its canonical copy
    canon = canonical_keypose(label, four)
    for k in range(4):
        turned = turned_about_z(label, torch.full((6,), k * np.pi / 2))
        same = canonical_keypose(turned, four)
        for a, b in zip(same, canon, strict=True):  # the same pose (q or -q)
            np.testing.assert_allclose(keypose_matrix(a.numpy()), keypose_matrix(b.numpy()), atol=1e-6)
        assert float(keypose_loss(canon, turned, four)) < 1e-10
    assert float(keypose_loss(anyturn, label, four)) > 1e-3
    assert float(keypose_loss(anyturn, label, free)) < 1e-10
    # turning is a rotation of the pose: the keypose matrix turned equals Rz @ K
    K = keypose_matrix(label[0].numpy())
    Rz = np.eye(4)
    Rz[:2, :2] = [[0.0, -1.0], [1.0, 0.0]]
    np.testing.assert_allclose(keypose_matrix(quarter[0].numpy()), Rz @ K, atol=1e-6)


def test_the_canonical_copy_of_a_top_down_grasp_heads_within_an_eighth_turn() -> None:
    from catmanip.learn.networks import canonical_keypose

    # top-down grasps (tool z down) turned by known headings: the canonical copy's tool x heads the
    # heading reduced to [-45, 45] degrees for a square target, to [-90, 90] for a grasp of a plain one
    headings = np.radians([0.0, 30.0, 80.0, 100.0, 170.0, -130.0])
    keys = []
    for h in headings:
        K = np.eye(4)
        K[:3, :3] = np.array([[np.cos(h), np.sin(h), 0.0], [np.sin(h), -np.cos(h), 0.0], [0.0, 0.0, -1.0]])
        K[:3, 3] = [0.001, 0.0, 0.05]
        keys.append(keypose_vector(K))
    keys_t = torch.tensor(np.array(keys))
    flip = torch.ones(6, dtype=torch.bool)
    for sym, period, centre in ((4, 90.0, 0.0), (0, 180.0, 0.0), (0, 180.0, 90.0), (4, 90.0, 20.0)):
        out = canonical_keypose(keys_t, torch.full((6,), sym), flip, float(np.radians(centre)))
        got = [np.degrees(np.arctan2(*keypose_matrix(o.numpy())[1::-1, 0])) for o in out]
        want = [(np.degrees(h) - centre + period / 2) % period - period / 2 + centre for h in headings]
        np.testing.assert_allclose(got, want, atol=1e-4)
        for o in out:  # still a top-down grasp, its position on the target's axis kept
            M = keypose_matrix(o.numpy())
            np.testing.assert_allclose(M[:3, 2], [0.0, 0.0, -1.0], atol=1e-6)
            assert abs(np.linalg.norm(M[:2, 3]) - 0.001) < 1e-6 and abs(M[2, 3] - 0.05) < 1e-6


def test_a_grasp_is_learnt_up_to_a_half_turn_of_the_hand() -> None:
    from catmanip.learn.networks import canonical_keypose, half_turned_tool, keypose_loss

    label = _random_keys(9, 4)
    flipped = half_turned_tool(label)
    K, F = keypose_matrix(label[0].numpy()), keypose_matrix(flipped[0].numpy())
    np.testing.assert_allclose(F, K @ np.diag([-1.0, -1.0, 1.0, 1.0]), atol=1e-6)  # K @ Rz(pi)
    none, free = torch.zeros(4, dtype=torch.long), torch.full((4,), -1)
    yes, no = torch.ones(4, dtype=torch.bool), torch.zeros(4, dtype=torch.bool)
    assert float(keypose_loss(flipped, label, none)) > 0.1
    assert float(keypose_loss(flipped, label, none, no)) > 0.1
    # a grasp: the label and its half turn are learnt as one value
    canon = canonical_keypose(label, none, yes)
    assert float(keypose_loss(canon, label, none, yes)) < 1e-10
    assert float(keypose_loss(canon, flipped, none, yes)) < 1e-10
    # a grasp of a round target counts the nearer sense
    assert float(keypose_loss(flipped, label, free, yes)) < 1e-10


def test_batches_mark_the_hand_as_a_grasps_tool() -> None:
    steps = _dataset(4, 2)
    for step, flag in ((1, True), (2, False)):
        batch = make_batch([step_tensors(s, TINY.points) for s in steps if s.step == step], step)
        assert batch.key_tool_flip is not None and batch.key_tool_flip.shape == (4,)
        assert bool((batch.key_tool_flip == flag).all())
        assert batch.key_symmetry is not None and batch.key_symmetry.shape == (4,)


def test_object_descriptors_hold_the_bounding_box_and_the_paper_s_size() -> None:
    from dataclasses import replace

    from catmanip.learn.networks import ObjectEncoder

    paper = NetworkConfig(extents=False)
    assert paper.descriptor_dim == 1024 + 512 + 12 == 1548  # the paper's Phi_{j->i}
    assert NetworkConfig().descriptor_dim == 1554  # with the bounding box
    assert NetworkConfig(context=True).descriptor_dim == 1554 + 7  # and the scene context
    assert NetworkConfig(context=True, extents=False).descriptor_dim == 1548  # the context needs the box
    assert NetworkConfig(use_shape=False).descriptor_dim == 1024 + 12  # image only: no shape, no box
    torch.manual_seed(0)
    config = NetworkConfig(points=16, k=4, widths=(8, 8), rgb_dim=16, shape_dim=8)
    encoder = ObjectEncoder(config)
    points = torch.randn(3, 16, 3)
    out = encoder(points, torch.rand(3, 3, 64, 64))
    assert out.shape == (3, config.encoded_dim) == (3, 16 + 8 + 6)
    assert config.box_slice == slice(24, 30) and config.object_dim == 30
    assert replace(config, context=True).object_dim == 30 + 7
    torch.testing.assert_close(out[:, -6:-3], points.amin(dim=1))  # lowest coordinates, then highest
    torch.testing.assert_close(out[:, -3:], points.amax(dim=1))


def test_step_two_is_learnt_on_the_scene_a_robot_decides_on() -> None:
    from dataclasses import replace

    from catmanip.learn.data import carried_step

    @dataclass(frozen=True)
    class Rec:
        track_id: int
        points: np.ndarray

    whole = {tid: Rec(tid, np.full((4, 3), float(tid))) for tid in (0, 1, 2, 3)}  # 0: the hand
    hidden = Rec(1, np.zeros((2, 3)))  # the tool, half hidden by the hand at the grasp frame
    s1 = _Step("d", "paint", 1, (whole[0], whole[1], whole[2], whole[3]), 0, 0, 1, np.eye(4))
    K = np.eye(4)
    K[:3, 3] = [0.0, 0.0, 0.1]
    hand2 = Rec(0, np.ones((3, 3)))
    new = Rec(7, np.ones((5, 3)))  # seen only at the grasp frame
    s2 = _Step("d", "paint", 2, (hidden, hand2, whole[2], new), 1, 0, 2, K)  # track 3 hidden at step 2
    c = carried_step(s2, s1)
    assert [o.track_id for o in c.objects] == [1, 0, 2, 7, 3]  # indices kept, the unseen one added
    assert c.objects[0] is whole[1] and c.objects[1] is hand2 and c.objects[3] is new
    assert (c.hand, c.tool, c.target) == (1, 0, 2) and c.T_target_tool is K
    with pytest.raises(InputError, match="its step 1"):
        carried_step(s2, replace(s1, demo="other"))


def test_the_extent_path_extrapolates_a_position_linear_in_a_size() -> None:
    from catmanip.learn.networks import EXTENT_DIM, KeyposeHead

    config = NetworkConfig(rgb_dim=8, shape_dim=8)
    torch.manual_seed(0)
    head = KeyposeHead(config, hand_tool=True)
    assert head.extent_path is not None and head.extent_path.in_features == EXTENT_DIM
    assert not head.extent_path.weight.detach().any()  # starts as the paper's head
    two = KeyposeHead(config, hand_tool=False)
    assert two.extent_path is not None and two.extent_path.in_features == 2 * EXTENT_DIM
    assert KeyposeHead(NetworkConfig(extent_path=False)).extent_path is None
    d = config.descriptor_dim
    tool = torch.randn(3, d)
    target = torch.randn(3, d)
    top = config.box_slice.stop - 1  # the target's highest z, the last number of its box
    target[:, top] = torch.tensor([0.5, 1.0, 3.0])  # a top far above any seen in training
    with torch.no_grad():
        before = head(tool, target)
    with torch.no_grad():
        head.extent_path.weight[2, 5] = 1.0  # z follows the target's top
        after = head(tool, target)
    torch.testing.assert_close(after[:, 2] - before[:, 2], target[:, top])  # exactly, however high
    torch.testing.assert_close(after[:, :2], before[:, :2])
    torch.testing.assert_close(after[:, 3:], before[:, 3:])


def test_the_extent_path_starts_at_the_size_trend_of_the_labels() -> None:
    """Known answer: keyposes 3 cm above the target's top, for targets of many heights (and one mislabelled
    scene): the path starts with weight 1 on the top's height and none elsewhere."""
    from catmanip.learn.data import SceneTensors
    from catmanip.learn.train import _fit_extent_path, make_model

    rng = np.random.default_rng(4)
    scenes = []
    for k in range(60):
        pts = rng.uniform(-1.0, 1.0, (3, 32, 3)).astype(np.float32)
        pts[:, :, 2] = np.abs(pts[:, :, 2]) * rng.uniform(0.3, 0.7, (3, 1))  # from the lowest point up
        pts[:, 0, 2] = 0.0
        top = float(pts[2, :, 2].max())
        key = np.array([0.1, -0.2, top + 0.3 + (2.0 if k == 7 else 0.0), 1.0, 0.0, 0.0, 0.0], np.float32)
        scenes.append(
            SceneTensors(
                points=torch.from_numpy(pts),
                crops=torch.zeros(3, 3, 8, 8),
                frames=torch.eye(4).repeat(3, 1, 1),
                hand=0,
                tool=0,
                target=2,
                keypose=torch.from_numpy(key),
                symmetry=np.zeros(3, np.int64),
            )
        )
    model = make_model("proposed", NetworkConfig(points=32, k=4, widths=(8, 8)), 1)
    _fit_extent_path(model, scenes)
    W = model.keypose.extent_path.weight.detach().numpy()
    assert W.shape == (3, 6)
    assert W[2, 5] == pytest.approx(1.0, abs=0.02)  # the height follows the top, the outlier left out
    assert np.abs(np.delete(W[2], 5)).max() < 0.02 and np.abs(W[:2]).max() < 0.02
    assert W[2, 2] == 0.0  # the lowest point does not vary: left out


def test_the_scene_context_compares_an_object_with_its_likes_in_its_own_scene() -> None:
    from catmanip.learn.networks import CONTEXT_DIM, SceneContext

    config = NetworkConfig(rgb_dim=4, shape_dim=4)
    ctx = SceneContext(config)
    box = config.box_slice
    # scene 0: hand, A, B, C; scene 1: hand, D (alone with the hand)
    feats = torch.zeros(6, config.encoded_dim)
    sizes = torch.tensor([[9.0] * 6, [1.0] * 6, [2.0] * 6, [4.0] * 6, [7.0] * 6, [5.0] * 6])
    feats[:, box] = sizes
    offsets, hands = torch.tensor([0, 4, 6]), torch.tensor([0, 4])
    with torch.no_grad():
        ctx.embed.weight.zero_()
        ctx.embed.bias.zero_()
        out = ctx(feats, offsets, hands)  # every object alike: an even mean over the scene's others
    assert out.shape == (6, CONTEXT_DIM)
    assert not out[[0, 4, 5]].any()  # the hands, and an object with no other
    torch.testing.assert_close(out[1, :6], torch.full((6,), 1.0 - 3.0))  # A against the mean of B, C
    torch.testing.assert_close(out[3, :6], torch.full((6,), 4.0 - 1.5))
    torch.testing.assert_close(out[1:4, 6], torch.ones(3))  # likeness of the nearest: identical
    # an embedding that tells C from A and B: A is compared with B alone
    with torch.no_grad():
        ctx.embed.weight.zero_()
        ctx.embed.bias.zero_()
        ctx.embed.weight[0, box.start] = 10.0  # the lowest x of the box, 1, 2, 4: A and B near, C far
        out = ctx(feats, offsets, hands)
    torch.testing.assert_close(out[1, :6], torch.full((6,), -1.0), atol=1e-3, rtol=0)
    torch.testing.assert_close(out[2, :6], torch.full((6,), 1.0), atol=1e-3, rtol=0)
    assert float(out[3, 6]) < 1e-6  # C's nearest is 20 units of embedding away
    # gradients reach the embedding and the descriptors
    feats.requires_grad_(True)
    ctx(feats, offsets, hands).sum().backward()
    assert ctx.embed.weight.grad is not None and torch.isfinite(ctx.embed.weight.grad).all()
    assert feats.grad is not None and torch.isfinite(feats.grad).all()


def test_distinct_triples_are_distinct_and_uniform() -> None:
    from catmanip.learn.data import distinct_triples

    t = distinct_triples(5, 20000, np.random.default_rng(1))
    assert t.shape == (20000, 3) and t.min() == 0 and t.max() == 4
    assert bool((t[:, 0] != t[:, 1]).all() & (t[:, 0] != t[:, 2]).all() & (t[:, 1] != t[:, 2]).all())
    counts = np.bincount(t.ravel(), minlength=5) / t.size
    np.testing.assert_allclose(counts, 0.2, atol=0.01)  # every index as often, in every position
    for col in range(3):
        np.testing.assert_allclose(np.bincount(t[:, col], minlength=5) / len(t), 0.2, atol=0.015)
    sets = {tuple(sorted(r)) for r in t.tolist()}
    assert len(sets) == 10  # all C(5, 3) triples occur
    np.testing.assert_array_equal(t, distinct_triples(5, 20000, np.random.default_rng(1)))  # seeded
    assert set(map(tuple, np.sort(distinct_triples(3, 50, np.random.default_rng(2)), axis=1))) == {(0, 1, 2)}
    for n, count in ((2, 4), (5, -1)):
        with pytest.raises(InputError, match="n >= 3"):
            distinct_triples(n, count, np.random.default_rng(0))


def test_pairs_scored_from_the_objects_equal_the_paper_s_pair_descriptors() -> None:
    """The encoders' first layers applied once per object give what they give on every pair's
    ``[Phi, T]`` (outputs and gradients)."""
    from catmanip.learn.networks import KeyposeHead, PairScorer, _quat_matrix, pair_descriptors

    torch.manual_seed(3)
    config = NetworkConfig(rgb_dim=8, shape_dim=8)
    feats = torch.randn(7, config.object_dim, requires_grad=True)
    frames = torch.eye(4).repeat(7, 1, 1)
    frames[:, :3, 3] = torch.randn(7, 3)
    frames[:, :3, :3] = _quat_matrix(torch.randn(7, 4))
    tool = torch.tensor([0, 0, 1, 2, 3, 6, 5])
    target = torch.tensor([1, 2, 0, 4, 6, 3, 5])
    for head in (PairScorer(config), KeyposeHead(config), KeyposeHead(config, hand_tool=True)):
        if isinstance(head, KeyposeHead) and head.extent_path is not None:
            with torch.no_grad():
                head.extent_path.weight.normal_()
        a = head(*pair_descriptors(feats, frames, tool, target))
        b = head.from_objects(feats, frames, tool, target)
        torch.testing.assert_close(a, b, atol=1e-5, rtol=1e-5)
        ga = torch.autograd.grad(a.square().sum(), [feats, *head.parameters()])
        gb = torch.autograd.grad(b.square().sum(), [feats, *head.parameters()])
        for x, y in zip(ga, gb, strict=True):
            torch.testing.assert_close(x, y, atol=1e-4, rtol=1e-4)


def test_the_largest_part_matches_a_connected_components_reference() -> None:
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    from catmanip.learn import data as D

    rng = np.random.default_rng(12)
    for trial in range(20):
        body = rng.normal(0.0, 0.02, (200, 3))  # an object
        streak = np.column_stack([np.linspace(0.08, 0.2, 40), np.zeros(40), np.zeros(40)])  # a stray strip
        streak += rng.normal(0.0, 0.001, streak.shape)
        far = rng.normal(0.0, 0.005, (16, 3)) + [0.0, 0.3, 0.0]  # something else
        p = np.concatenate([body, streak, far])[rng.permutation(256)]
        got = D._main_part(p)
        # reference: every pair within the link distance, scipy's components
        tree = cKDTree(p)
        d, _ = tree.query(p, k=4)
        pairs = tree.query_pairs(D.LINK_FACTOR * float(np.median(d[:, 3])), output_type="ndarray")
        graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(256, 256))
        _, labels = connected_components(graph, directed=False)
        want = p[labels == np.argmax(np.bincount(labels))]
        assert got.shape == want.shape, trial
        np.testing.assert_array_equal(np.sort(got, axis=0), np.sort(want, axis=0))
        assert len(got) >= 190  # the body kept (but for a stray point of its own)
        assert not np.any(np.linalg.norm(got - [0.0, 0.3, 0.0], axis=1) < 0.03)  # the far part dropped


def test_the_canonical_copies_are_centred_on_the_labels() -> None:
    """Grasps across long boxes head about a quarter turn from the box's x, either way: centred on zero,
    the cut between a grasp and its half turn would fall among them; centred on the labels it does not."""
    from catmanip.learn.networks import _turn_angle, canonical_keypose, label_heading

    rng = np.random.default_rng(5)
    keys = []
    for h in np.radians(rng.choice([-1.0, 1.0], 40) * 90.0 + rng.normal(0.0, 4.0, 40)):
        K = np.eye(4)
        K[:3, :3] = np.array([[np.cos(h), np.sin(h), 0.0], [np.sin(h), -np.cos(h), 0.0], [0.0, 0.0, -1.0]])
        keys.append(keypose_vector(K))
    key = torch.tensor(np.array(keys))
    none, flip = torch.zeros(40, dtype=torch.long), torch.ones(40, dtype=torch.bool)
    c = label_heading(key, none, flip)
    assert abs(abs(np.degrees(c)) - 90.0) < 3.0
    heads = np.degrees(_turn_angle(canonical_keypose(key, none, flip, c)).numpy())
    assert np.ptp(heads) < 30.0  # one value for all (the labels' own spread)
    zero = np.degrees(_turn_angle(canonical_keypose(key, none, flip)).numpy())
    assert np.ptp(zero) > 150.0  # centred on zero: split between +90 and -90
    # square targets: quarter-turn headings around 30 degrees
    sq = torch.tensor(
        np.array(
            [
                keypose_vector(keypose_matrix(np.r_[0.0, 0.0, 0.0, np.cos(a / 2), 0.0, 0.0, np.sin(a / 2)]))
                for a in np.radians(30.0 + 90.0 * rng.integers(0, 4, 20))
            ]
        )
    )
    c = label_heading(sq, torch.full((20,), 4), torch.zeros(20, dtype=torch.bool))
    assert abs(np.degrees(c) - 30.0) < 1e-4
    # both: the oblong boxes' grasps set the centre, and a square box's copy is the one nearest it
    both = torch.cat([key, sq])
    sym = torch.cat([none, torch.full((20,), 4)])
    fl = torch.cat([flip, torch.zeros(20, dtype=torch.bool)])
    c = label_heading(both, sym, fl)
    assert abs(abs(np.degrees(c)) - 90.0) < 3.0
    out = np.degrees(_turn_angle(canonical_keypose(sq, torch.full((20,), 4), None, c)).numpy())
    assert np.all(np.abs(out - np.degrees(c)) <= 45.0 + 1e-4)
    assert label_heading(sq[:0], torch.zeros(0, dtype=torch.long)) == 0.0  # no labels: zero


def test_a_scaled_scene_is_the_same_scene_larger() -> None:
    from catmanip.learn.data import scaled
    from catmanip.learn.networks import pair_transform

    steps = _dataset(2, 3)
    scene = step_tensors(next(s for s in steps if s.step == 2), TINY.points)
    big = scaled(scene, 1.25)
    assert scaled(scene, 1.0) is scene
    torch.testing.assert_close(big.points, scene.points * 1.25)
    i, j = torch.tensor([scene.tool]), torch.tensor([scene.target])
    a, b = pair_transform(scene.frames, j, i), pair_transform(big.frames, j, i)
    torch.testing.assert_close(b[:, :9], a[:, :9])  # the same relative rotation
    torch.testing.assert_close(b[:, 9:], a[:, 9:] * 1.25)  # a longer way between them
    assert scene.keypose is not None and big.keypose is not None
    torch.testing.assert_close(big.keypose[:3], scene.keypose[:3] * 1.25)
    torch.testing.assert_close(big.keypose[3:], scene.keypose[3:])
    with pytest.raises(InputError, match="scale"):
        TrainConfig(scale=-0.1)
    for bad in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(InputError, match="positive finite factor"):
            scaled(scene, bad)


def test_a_model_with_the_scene_context_scores_every_scene_s_pairs() -> None:
    from dataclasses import replace

    from catmanip.learn.model import StepModel

    steps = _dataset(3, 4)
    config = replace(TINY, context=True)
    torch.manual_seed(0)
    for step in (1, 2):
        scenes = [step_tensors(s, config.points) for s in steps if s.step == step]
        batch = make_batch(scenes, step)
        model = StepModel(config, step)
        assert model.context is not None
        logp, keys = model(batch)
        total = torch.zeros(batch.num_scenes).index_add(0, batch.pair_scene, logp.exp())
        torch.testing.assert_close(total, torch.ones(batch.num_scenes))  # a distribution per scene
        assert keys.shape == (len(logp), 7) and torch.isfinite(keys).all()
        loss, parts = model.loss(batch)
        assert parts["pair_nll"] > 0 and parts["keypose"] > 0
        loss.backward()
        assert model.context.embed.weight.grad is not None and model.context.embed.weight.grad.abs().sum() > 0
