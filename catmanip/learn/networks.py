# SPDX-License-Identifier: BSD-3-Clause
"""The networks of the paper's policies (section "Architecture"), sized by :class:`NetworkConfig`.

- :class:`RGBEncoder`: a small CNN trained from scratch on an object's colour crop (the paper used
  Fast-RCNN features, which need pretrained weights that cannot be downloaded here), ``rgb_dim`` features
  (1024 by default, as the paper's).
- :class:`ObjectEncoder`: an object's descriptor ``[Phi_I(I), Phi_P(P)]``, the RGB features and the
  :class:`~catmanip.learn.dgcnn.DGCNN` shape features (512), computed once per object of a scene; with
  ``extents`` (the default), ``Phi_P`` also holds the six numbers of the points' bounding box in the
  object's learning frame (a deviation from the paper: see :class:`NetworkConfig`).
- :func:`pair_transform`: ``T_{j->i}``, object j's frame in object i's, as 12 numbers (the rotation's nine,
  row by row, then the translation).
- :class:`PairTrunk`: the shared trunk of both policies: separate fully connected encoders (256, 128) of the
  tool candidate's descriptor ``Phi_{j->i}`` and the target candidate's ``Phi_{i->j}``, concatenated, and a
  hidden layer of 128 (ReLU after every layer). :class:`PairScorer` (the high-level policy) puts a scalar on
  it, :class:`KeyposeHead` (the intermediate policy) a 64-unit layer and the keypose (position and a unit
  quaternion, w first) of the tool in the target's frame.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import asdict, dataclass
from typing import Any

import torch
from torch import Tensor, nn

from catmanip.learn.dgcnn import DGCNN

#: Numbers of an object's bounding box in its learning frame (see ``NetworkConfig.extents``).
EXTENT_DIM = 6
#: Numbers of an object's scene context (:class:`SceneContext`): a box difference and a likeness.
CONTEXT_DIM = EXTENT_DIM + 1
#: Size of the embedding in which :class:`SceneContext` finds an object's likes.
CONTEXT_EMBED = 16


@dataclass(frozen=True)
class NetworkConfig:
    """Sizes of the networks (the paper's unless said).

    Attributes:
        points: Points per object fed to the DGCNN (the dataset's points are subsampled to it); 128, where
            DGCNN's own default is 1024, so that a task trains in minutes on two cores.
        k: Neighbours of the DGCNN's graphs (12; DGCNN's own 20).
        widths: EdgeConv widths (half of the usual (64, 64, 128, 256), for the same reason).
        shape_dim: DGCNN descriptor size (paper: 512).
        rgb_dim: RGB feature size (paper: 1024, from Fast-RCNN; here a CNN trained from scratch).
        crop_size: Side of the colour crops (pixels).
        encoder: Widths of the descriptor encoders (paper: 256, 128).
        hidden: Hidden layer after the concatenation (paper: 128).
        keypose_hidden: The keypose head's layer (paper: 64).
        use_shape, use_rgb: Which features an object has (the image-only baseline: no shape).
        extents: The shape features end with the object's bounding box in its learning frame (lowest and
            highest coordinate along x, y, z; 6 numbers). Not in the paper: a keypose's position is mostly
            sizes (a bottle grasped at half its body's height, a box placed on a top as high as the box), and
            a max-pooled descriptor learns a size only slowly from some 70 demos (measured: paint's step-2
            keypose fitted its own training demos to 4 cm without them).
        extent_path: With ``extents``, the keypose's position also gets a linear term of the target's
            bounding box (and in step 2 the tool's; in step 1 the tool is the hand, whose box is a human
            hand's in the demos and a gripper's on the robot). The test split's objects are larger than any
            in training (novel sizes by design); a position that is linear in a size (a box's grasp 1.5 cm
            below its top) is then extrapolated by that term exactly, where the ReLU layers flatten out.
        context: With ``extents``, each object's descriptor ends with its size against the scene's other
            objects (:class:`SceneContext`, 7 numbers). Not in the paper, whose scorer judges a pair by
            the pair alone: a rule such as "the largest box" is then learnt as an absolute size, and on
            the test split's larger objects a distractor box of a training target's size wins (paint's
            wrong step-2 pairs chose a smaller box of a size seen in training). Off by default: measured
            (one seed, 80 demos, 40 test scenes), task success with / without it 82.5 / 92.5 % on pour
            (bowls taken for cups), 85 / 87.5 % on paint; the absolute size still explains every training
            demo, and the context only adds ways to overfit them.
    """

    points: int = 128
    k: int = 12
    widths: tuple[int, ...] = (32, 32, 64, 128)
    shape_dim: int = 512
    rgb_dim: int = 1024
    crop_size: int = 64
    encoder: tuple[int, int] = (256, 128)
    hidden: int = 128
    keypose_hidden: int = 64
    use_shape: bool = True
    use_rgb: bool = True
    extents: bool = True
    extent_path: bool = True
    context: bool = False

    @property
    def has_context(self) -> bool:
        """Whether descriptors end with the :class:`SceneContext` (it needs the bounding boxes)."""
        return self.context and self.use_shape and self.extents

    @property
    def encoded_dim(self) -> int:
        """Size of an object's own descriptor ``[Phi_I, Phi_P]`` (before any scene context)."""
        shape = self.shape_dim + (EXTENT_DIM if self.extents else 0) if self.use_shape else 0
        return (self.rgb_dim if self.use_rgb else 0) + shape

    @property
    def object_dim(self) -> int:
        """Size of an object's descriptor: its own, then its scene context where there is one."""
        return self.encoded_dim + (CONTEXT_DIM if self.has_context else 0)

    @property
    def box_slice(self) -> slice:
        """Where an object's bounding box sits in its descriptor (with ``extents``)."""
        return slice(self.encoded_dim - EXTENT_DIM, self.encoded_dim)

    @property
    def descriptor_dim(self) -> int:
        """Size of a pair descriptor ``Phi_{j->i}`` (1548 with the paper's sizes, 1554 with the extents)."""
        return self.object_dim + 12

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["widths"] = list(self.widths)
        d["encoder"] = list(self.encoder)
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> NetworkConfig:
        d = dict(d)
        d.setdefault("extents", False)  # written before the extents were
        d.setdefault("extent_path", False)
        d.setdefault("context", False)
        d["widths"] = tuple(d["widths"])
        d["encoder"] = tuple(d["encoder"])
        return cls(**d)


class RGBEncoder(nn.Module):
    """(M, 3, S, S) float crops in [0, 1] -> (M, out_dim) features: four strided 3x3 convolutions (32, 64,
    128, 256 channels, ReLU), a global average, a linear layer."""

    def __init__(self, out_dim: int = 1024) -> None:
        super().__init__()
        chans = (3, 32, 64, 128, 256)
        layers: list[nn.Module] = []
        for a, b in itertools.pairwise(chans):
            layers += [nn.Conv2d(a, b, 3, stride=2, padding=1), nn.ReLU()]
        self.features = nn.Sequential(*layers)
        self.out = nn.Linear(chans[-1], out_dim)

    def forward(self, crops: Tensor) -> Tensor:
        return self.out(self.features(crops).mean(dim=(2, 3)))


class ObjectEncoder(nn.Module):
    """Objects (points in their own frames, colour crops) -> (M, rgb_dim + shape_dim) descriptors."""

    def __init__(self, config: NetworkConfig) -> None:
        super().__init__()
        self.config = config
        self.rgb = RGBEncoder(config.rgb_dim) if config.use_rgb else None
        self.shape = (
            DGCNN(k=config.k, widths=config.widths, out_dim=config.shape_dim) if config.use_shape else None
        )

    def forward(self, points: Tensor, crops: Tensor) -> Tensor:
        parts = []
        if self.rgb is not None:
            parts.append(self.rgb(crops))
        if self.shape is not None:
            parts.append(self.shape(points))
            if self.config.extents:
                parts += [points.amin(dim=1), points.amax(dim=1)]
        return torch.cat(parts, dim=-1)


class SceneContext(nn.Module):
    """(M, encoded_dim) descriptors of a batch's objects -> (M, :data:`CONTEXT_DIM`): each object's size
    against the objects of its scene that look like it. A learnt embedding (``CONTEXT_EMBED``) of the
    descriptors weighs the scene's other objects (the hand excluded) by ``softmax(-|e_i - e_k|^2)``;
    the context is the weighted difference of the bounding boxes ``box_i - box_k`` and the likeness of the
    nearest, ``max_k exp(-|e_i - e_k|^2)``. Zero for the hand and for an object alone with it."""

    def __init__(self, config: NetworkConfig) -> None:
        super().__init__()
        self.embed = nn.Linear(config.encoded_dim, CONTEXT_EMBED)
        self._box = config.box_slice

    def forward(self, features: Tensor, offsets: Tensor, hands: Tensor) -> Tensor:
        m = features.shape[0]
        counts = offsets[1:] - offsets[:-1]
        scene = torch.repeat_interleave(torch.arange(len(counts)), counts)
        is_hand = torch.zeros(m, dtype=torch.bool)
        is_hand[hands] = True
        e = self.embed(features)
        d2 = (e[:, None, :] - e[None, :, :]).square().sum(dim=-1)  # (M, M)
        other = (scene[:, None] == scene[None, :]) & ~torch.eye(m, dtype=torch.bool) & ~is_hand[None, :]
        d2 = d2.masked_fill(~other, torch.inf)
        has = other.any(dim=1) & ~is_hand
        w = torch.softmax(torch.where(has[:, None], -d2, torch.zeros_like(d2)), dim=1) * other
        box = features[:, self._box]
        diff = box - w @ box  # sum_k w_ik (box_i - box_k), the weights summing to one
        like = torch.exp(-d2.amin(dim=1).clamp_max(1e4))
        out = torch.cat([diff, like[:, None]], dim=-1)
        return torch.where(has[:, None], out, torch.zeros_like(out))


def pair_transform(frames: Tensor, i: Tensor, j: Tensor) -> Tensor:
    """(P, 12): ``T_{j->i} = inv(T_i) @ T_j`` of the pairs (``frames`` (M, 4, 4) camera-frame poses; ``i``,
    ``j`` (P,) object indices), its rotation row by row then its translation."""
    Ri, ti = frames[i, :3, :3], frames[i, :3, 3]
    Rj, tj = frames[j, :3, :3], frames[j, :3, 3]
    R = Ri.transpose(1, 2) @ Rj
    t = (Ri.transpose(1, 2) @ (tj - ti).unsqueeze(-1)).squeeze(-1)
    return torch.cat([R.reshape(-1, 9), t], dim=-1)


def _mlp(sizes: list[int]) -> nn.Sequential:
    layers: list[nn.Module] = []
    for a, b in itertools.pairwise(sizes):
        layers += [nn.Linear(a, b), nn.ReLU()]
    return nn.Sequential(*layers)


class PairTrunk(nn.Module):
    """Tool-candidate and target-candidate descriptors -> (P, hidden) pair features."""

    def __init__(self, config: NetworkConfig) -> None:
        super().__init__()
        d = config.descriptor_dim
        self.tool = _mlp([d, *config.encoder])
        self.target = _mlp([d, *config.encoder])
        self.hidden = _mlp([2 * config.encoder[-1], config.hidden])

    def forward(self, tool_desc: Tensor, target_desc: Tensor) -> Tensor:
        return self.hidden(torch.cat([self.tool(tool_desc), self.target(target_desc)], dim=-1))

    def from_objects(self, features: Tensor, frames: Tensor, tool: Tensor, target: Tensor) -> Tensor:
        """The same as ``forward`` on :func:`pair_descriptors`, without building them: the encoders' first
        layers are linear in ``[features, T]``, so their features' part is applied once per object (M rows)
        and only the transform's 12 numbers per pair (P rows; a scene of m objects has m (m - 1) pairs)."""
        a = _first_split(self.tool, features, tool, pair_transform(frames, target, tool))
        b = _first_split(self.target, features, target, pair_transform(frames, tool, target))
        return self.hidden(torch.cat([a, b], dim=-1))


def _first_split(mlp: nn.Sequential, features: Tensor, index: Tensor, transform: Tensor) -> Tensor:
    """``mlp(cat([features[index], transform]))`` with its first linear layer split between the two parts."""
    first = mlp[0]
    assert isinstance(first, nn.Linear)
    f = features.shape[1]
    h = nn.functional.linear(features, first.weight[:, :f])[index]
    h = h + nn.functional.linear(transform, first.weight[:, f:], first.bias)
    return mlp[2:](torch.relu(h))


def pair_descriptors(features: Tensor, frames: Tensor, tool: Tensor, target: Tensor) -> tuple[Tensor, Tensor]:
    """``Phi_{tool->target}`` and ``Phi_{target->tool}`` of pairs: each object's features (computed once,
    ``features`` (M, F)) with the pair's transform."""
    tool_desc = torch.cat([features[tool], pair_transform(frames, target, tool)], dim=-1)
    target_desc = torch.cat([features[target], pair_transform(frames, tool, target)], dim=-1)
    return tool_desc, target_desc


class PairScorer(nn.Module):
    """The high-level policy's score of (tool, target) pairs: the trunk and one linear unit."""

    def __init__(self, config: NetworkConfig) -> None:
        super().__init__()
        self.trunk = PairTrunk(config)
        self.out = nn.Linear(config.hidden, 1)

    def forward(self, tool_desc: Tensor, target_desc: Tensor) -> Tensor:
        return self.out(self.trunk(tool_desc, target_desc)).squeeze(-1)

    def from_objects(self, features: Tensor, frames: Tensor, tool: Tensor, target: Tensor) -> Tensor:
        """(P,) the scores of pairs from the objects' features (see :meth:`PairTrunk.from_objects`)."""
        return self.out(self.trunk.from_objects(features, frames, tool, target)).squeeze(-1)


class KeyposeHead(nn.Module):
    """The intermediate policy: the trunk, a 64-unit layer, then (P, 7): the tool's position in the target's
    frame (metres) and a unit quaternion (w, x, y, z) of its rotation; with ``config.extent_path``, plus a
    linear term of the bounding boxes (the target's, and the tool's unless ``hand_tool``) on the position,
    zero at the start."""

    def __init__(self, config: NetworkConfig, *, hand_tool: bool = False) -> None:
        super().__init__()
        self.trunk = PairTrunk(config)
        self.hidden = _mlp([config.hidden, config.keypose_hidden])
        self.out = nn.Linear(config.keypose_hidden, 7)
        self.extent_path: nn.Linear | None = None
        self.hand_tool = hand_tool
        if config.use_shape and config.extents and config.extent_path:
            self._box = config.box_slice
            self.extent_path = nn.Linear(EXTENT_DIM * (1 if hand_tool else 2), 3, bias=False)
            nn.init.zeros_(self.extent_path.weight)

    def forward(self, tool_desc: Tensor, target_desc: Tensor) -> Tensor:
        return self._keypose(self.trunk(tool_desc, target_desc), target_desc, tool_desc)

    def from_objects(self, features: Tensor, frames: Tensor, tool: Tensor, target: Tensor) -> Tensor:
        """(P, 7) the keyposes of pairs from the objects' features (see :meth:`PairTrunk.from_objects`)."""
        h = self.trunk.from_objects(features, frames, tool, target)
        return self._keypose(h, features[target], features[tool])

    def _keypose(self, h: Tensor, target: Tensor, tool: Tensor) -> Tensor:
        y = self.out(self.hidden(h))
        if self.extent_path is not None:
            boxes = target[:, self._box]
            if not self.hand_tool:
                boxes = torch.cat([boxes, tool[:, self._box]], dim=-1)
            y = torch.cat([y[:, :3] + self.extent_path(boxes), y[:, 3:]], dim=-1)
        return unit_keypose(y)


def unit_keypose(y: Tensor) -> Tensor:
    """(P, 7) raw outputs -> position and unit quaternion (the last four normalised)."""
    q = y[:, 3:]
    return torch.cat([y[:, :3], q / q.norm(dim=-1, keepdim=True).clamp_min(1e-8)], dim=-1)


def _quat_matrix(q: Tensor) -> Tensor:
    """(B, 3, 3) rotation matrices of (B, 4) quaternions (w, x, y, z), normalised first."""
    q = q / q.norm(dim=-1, keepdim=True).clamp_min(1e-12)
    w, x, y, z = q.unbind(-1)
    return torch.stack(
        [
            1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
            2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
            2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y),
        ],
        dim=-1,
    ).view(-1, 3, 3)  # fmt: skip


def turned_about_z(key: Tensor, angle: Tensor) -> Tensor:
    """(B, 7) keyposes turned by ``angle`` (B,) about the target frame's z axis (position and rotation)."""
    c, s = torch.cos(angle), torch.sin(angle)
    p = torch.stack([c * key[:, 0] - s * key[:, 1], s * key[:, 0] + c * key[:, 1], key[:, 2]], dim=-1)
    hw, hz = torch.cos(angle / 2), torch.sin(angle / 2)  # q_z(angle) * q
    w, x, y, z = key[:, 3:].unbind(-1)
    q = torch.stack([hw * w - hz * z, hw * x - hz * y, hw * y + hz * x, hw * z + hz * w], dim=-1)
    return torch.cat([p, q], dim=-1)


def _per_sample(pred: Tensor, target: Tensor) -> Tensor:
    pos = (pred[:, :3] - target[:, :3]).square().sum(dim=-1)
    qa = (pred[:, 3:] - target[:, 3:]).square().sum(dim=-1)
    qb = (pred[:, 3:] + target[:, 3:]).square().sum(dim=-1)
    return pos + torch.minimum(qa, qb)


def half_turned_tool(key: Tensor) -> Tensor:
    """(B, 7) keyposes with the tool's frame turned half a turn about its z axis (a parallel-jaw grasp, the
    same grasp): ``q * q_z(pi)``, the position unchanged."""
    w, x, y, z = key[:, 3:].unbind(-1)
    return torch.cat([key[:, :3], torch.stack([-z, y, -x, w], dim=-1)], dim=-1)


def _turn_angle(key: Tensor) -> Tensor:
    """(B,) the heading of each keypose's tool about the target's z axis: the angle in the target's xy plane
    of the tool's x axis, or of its y axis where x is within 30 degrees of the vertical (a tool's x pointing
    straight down has no heading). A turn of the pose about the target's z adds to it; a half turn of the
    tool about its own z adds pi. (Which axis is used does not change under either.)"""
    R = _quat_matrix(key[:, 3:])
    x, y = R[:, :, 0], R[:, :, 1]
    use_x = x[:, :2].norm(dim=-1) >= 0.5
    axis = torch.where(use_x[:, None], x, y)
    return torch.atan2(axis[:, 1], axis[:, 0])


def canonical_keypose(
    key: Tensor, symmetry: Tensor | None, tool_flip: Tensor | None = None, heading: float = 0.0
) -> Tensor:
    """(B, 7) one representative of each keypose's symmetric copies: those of a square target (quarter turns
    about its z) and, where ``tool_flip``, of a hand's grasp (a half turn about the tool's z), the copy
    whose heading (:func:`_turn_angle`) is within an eighth turn of ``heading`` (square targets), a
    quarter turn of it (grasps of others). All copies of a label give the same representative, so every
    label of a symmetric target is learnt as one value. (A loss that takes the copy nearest the prediction
    lets similar scenes settle on different copies, and a smooth network then predicts between them:
    measured on stack-small's square boxes, grasp headings 7 degrees off the labels at the median and 28 at
    the 90th percentile on its own training demos.) The centre is that of the labels
    (:func:`label_heading`), so that the cut between copies falls where there are no labels: a grasp across
    a long box heads a quarter turn from its x, and a range centred on zero would cut there. Round targets
    (any turn) are returned as they are: the loss turns their labels to the prediction."""
    out = key
    if symmetry is not None:
        quarter = symmetry == 4
        if bool(quarter.any()):
            turns = torch.round((heading - _turn_angle(key)) / (math.pi / 2))
            out = torch.where(quarter[:, None], turned_about_z(key, turns * (math.pi / 2)), out)
    if tool_flip is not None:
        half = tool_flip if symmetry is None else tool_flip & (symmetry == 0)
        if bool(half.any()):
            off = torch.remainder(_turn_angle(out) - heading + math.pi, 2 * math.pi) - math.pi
            out = torch.where((half & (off.abs() > math.pi / 2))[:, None], half_turned_tool(out), out)
    return out


def label_heading(key: Tensor, symmetry: Tensor | None, tool_flip: Tensor | None = None) -> float:
    """The centre for :func:`canonical_keypose` of labels (B, 7): the circular mean of the headings of the
    grasps of targets without symmetry (over a half turn), or where there are none, of those of square
    targets (over a quarter turn); zero where there are neither. One centre for both: whether a box is
    square or oblong is a threshold on its footprint, and the network cannot tell which side of it a box
    near it fell; with a centre per class, a grasp across an oblong box was learnt a quarter turn from that
    of a square one (measured on stack-small: headings 22 degrees off on the oblong boxes of its own demos
    at the median, where the quarter turn was free)."""
    n = len(key)
    none = torch.zeros(n, dtype=torch.bool)
    plain = symmetry == 0 if symmetry is not None else ~none
    half = (tool_flip if tool_flip is not None else none) & plain
    quarter = symmetry == 4 if symmetry is not None else none
    for period, sel in ((2, half), (4, quarter)):
        if bool(sel.any()):
            a = _turn_angle(key[sel]).double() * period
            return float(torch.atan2(a.sin().mean(), a.cos().mean())) / period
    return 0.0


def _symmetric_loss(pred: Tensor, target: Tensor, symmetry: Tensor | None) -> Tensor:
    loss = _per_sample(pred, target)
    if symmetry is None or not bool((symmetry == -1).any()):
        return loss
    with torch.no_grad():
        Rp, Rt = _quat_matrix(pred[:, 3:]), _quat_matrix(target[:, 3:])
        a = torch.cat([target[:, None, :3], Rt.transpose(1, 2)], dim=1)  # (B, 4, 3): position, axes
        b = torch.cat([pred[:, None, :3], Rp.transpose(1, 2)], dim=1)
        sin = (a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]).sum(dim=1)
        cos = (a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1]).sum(dim=1)
        best = torch.atan2(sin, cos)
    return torch.where(symmetry == -1, _per_sample(pred, turned_about_z(target, best)), loss)


def keypose_loss(
    pred: Tensor,
    target: Tensor,
    symmetry: Tensor | None = None,
    tool_flip: Tensor | None = None,
    heading: float = 0.0,
) -> Tensor:
    """Mean over the batch of the squared position error plus the squared quaternion error, the nearer of
    q and -q (the same rotation) counted.

    ``symmetry`` (B,) gives each target's footprint symmetry (:data:`catmanip.learn.data.QUARTER_TURNS`,
    :data:`~catmanip.learn.data.ANY_TURN`) and ``tool_flip`` (B,) marks keyposes whose tool is the hand (a
    grasp turned half a turn about its approach is the same grasp; a demonstrator's hand is estimated with
    either sense of its closing direction). A square target's label and a grasp are first replaced by
    their :func:`canonical_keypose` (about ``heading``), the one copy all their symmetric copies share;
    a round target's label
    is turned about the target's vertical axis by the angle that best aligns the position and the
    rotation's axes with the prediction (closed form), and a grasp of it counts the nearer of its two
    senses: a keypose is learnt up to what the target's shape and the hand cannot tell.
    """
    target = canonical_keypose(target, symmetry, tool_flip, heading)
    loss = _symmetric_loss(pred, target, symmetry)
    if tool_flip is not None and symmetry is not None and bool((tool_flip & (symmetry == -1)).any()):
        flipped = _symmetric_loss(pred, half_turned_tool(target), symmetry)
        loss = torch.where(tool_flip & (symmetry == -1), torch.minimum(loss, flipped), loss)
    return loss.mean()
