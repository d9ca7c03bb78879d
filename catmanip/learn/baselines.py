# SPDX-License-Identifier: BSD-3-Clause
"""The paper's baselines: the same object descriptors aggregated over the scene into one vector, with two
classification heads (tool, target) over the object indices and a keypose head.

Each object's descriptor (the same :class:`~catmanip.learn.networks.ObjectEncoder` as the proposed
method's, its frame's 12 numbers relative to the scene's first object, and a one-hot of its index in the
scene so that an aggregate can say which object is which) goes through the paper's encoder (256, 128);
the encodings are aggregated by an average (``avgpool``), a maximum (``maxpool``) or a learnt attention
(``attention``: a softmax over the objects of a scalar score of each encoding), then a hidden layer of 128,
the two heads of :data:`MAX_OBJECTS` units (the paper's maximum object count) and the keypose head (64 then
7). A scene with more objects than the heads have is refused; the proposed method has no such limit.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from catmanip.exceptions import InputError
from catmanip.learn.data import Batch
from catmanip.learn.model import scene_log_softmax, with_context
from catmanip.learn.networks import (
    NetworkConfig,
    ObjectEncoder,
    SceneContext,
    _mlp,
    keypose_loss,
    pair_transform,
    unit_keypose,
)

#: Units of the baselines' classification heads: the paper's most objects in a scene.
MAX_OBJECTS = 10
AGGREGATIONS = ("avgpool", "maxpool", "attention")


class PoolingBaseline(nn.Module):
    """A baseline of :data:`AGGREGATIONS` for one step (same interface as
    :class:`~catmanip.learn.model.StepModel`: per-pair log-probabilities and keyposes)."""

    def __init__(self, config: NetworkConfig, aggregation: str) -> None:
        super().__init__()
        if aggregation not in AGGREGATIONS:
            raise InputError(f"PoolingBaseline: expected one of {AGGREGATIONS}, got {aggregation!r}")
        self.config = config
        self.aggregation = aggregation
        self.encoder = ObjectEncoder(config)
        self.context = SceneContext(config) if config.has_context else None
        d = config.descriptor_dim + MAX_OBJECTS
        self.object = _mlp([d, *config.encoder])
        self.attend = nn.Linear(config.encoder[-1], 1) if aggregation == "attention" else None
        self.hidden = _mlp([config.encoder[-1], config.hidden])
        self.tool = nn.Linear(config.hidden, MAX_OBJECTS)
        self.target = nn.Linear(config.hidden, MAX_OBJECTS)
        self.key_hidden = _mlp([config.hidden, config.keypose_hidden])
        self.key_out = nn.Linear(config.keypose_hidden, 7)
        self.key_heading = 0.0  # as StepModel's

    def _scene_vectors(self, batch: Batch) -> Tensor:
        counts = (batch.offsets[1:] - batch.offsets[:-1]).tolist()
        if max(counts) > MAX_OBJECTS:
            raise InputError(
                f"the {self.aggregation} baseline takes scenes of at most {MAX_OBJECTS} objects (its heads have "
                f"{MAX_OBJECTS} units), got one of {max(counts)}; the proposed method has no such limit"
            )
        feats = with_context(self.encoder(batch.points, batch.crops), self.context, batch)
        out = []
        for b, n in enumerate(counts):
            lo = int(batch.offsets[b])
            idx = torch.arange(lo, lo + n)
            rel = pair_transform(batch.frames, torch.full((n,), lo), idx)
            onehot = torch.eye(MAX_OBJECTS)[:n]
            enc = self.object(torch.cat([feats[idx], rel, onehot], dim=-1))
            if self.aggregation == "avgpool":
                out.append(enc.mean(dim=0))
            elif self.aggregation == "maxpool":
                out.append(enc.amax(dim=0))
            else:
                assert self.attend is not None
                w = torch.softmax(self.attend(enc).squeeze(-1), dim=0)
                out.append((w.unsqueeze(-1) * enc).sum(dim=0))
        return self.hidden(torch.stack(out))

    def forward(self, batch: Batch) -> tuple[Tensor, Tensor]:
        """Per pair: log-probability (tool head's plus target head's, renormalised over the scene's
        candidate pairs) and (P, 7) keypose (the scene's, the same for all its pairs)."""
        h = self._scene_vectors(batch)
        lt = torch.log_softmax(self.tool(h), dim=-1)
        lg = torch.log_softmax(self.target(h), dim=-1)
        s = batch.pair_scene
        local_tool = batch.pair_tool - batch.offsets[s]
        local_target = batch.pair_target - batch.offsets[s]
        logp = scene_log_softmax(lt[s, local_tool] + lg[s, local_target], s, batch.num_scenes)
        return logp, self._keypose(h)[s]

    def _keypose(self, h: Tensor) -> Tensor:
        return unit_keypose(self.key_out(self.key_hidden(h)))

    def loss(self, batch: Batch) -> tuple[Tensor, dict[str, float]]:
        """Cross-entropy of the two heads on the labelled tool and target, plus the keypose loss."""
        h = self._scene_vectors(batch)
        lab = batch.label_pair
        if bool((lab < 0).any()):
            raise ValueError("PoolingBaseline.loss: a scene of the batch has no labelled pair")
        s = torch.arange(batch.num_scenes)
        tool = batch.pair_tool[lab] - batch.offsets[s]
        target = batch.pair_target[lab] - batch.offsets[s]
        ce = nn.functional.cross_entropy(self.tool(h), tool) + nn.functional.cross_entropy(
            self.target(h), target
        )
        key = keypose_loss(
            self._keypose(h), batch.keypose, batch.key_symmetry, batch.key_tool_flip, self.key_heading
        )
        return ce + key, {"pair_nll": float(ce.detach()), "keypose": float(key.detach())}
