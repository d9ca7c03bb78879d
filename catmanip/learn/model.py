# SPDX-License-Identifier: BSD-3-Clause
"""The proposed method's network for one step of a task: object encoder, pair scorer (high-level policy)
and keypose head (intermediate policy), and its loss.

The scorer's outputs are normalised over all candidate pairs of a scene (a softmax per scene), and trained
by the likelihood of the labelled pair; the keypose head is trained on the labelled pair's descriptors with
:func:`~catmanip.learn.networks.keypose_loss`.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from catmanip.learn.data import Batch
from catmanip.learn.networks import (
    KeyposeHead,
    NetworkConfig,
    ObjectEncoder,
    PairScorer,
    SceneContext,
    keypose_loss,
)


def with_context(features: Tensor, context: SceneContext | None, batch: Batch) -> Tensor:
    """The objects' descriptors followed by their :class:`~catmanip.learn.networks.SceneContext` (as they
    are without one)."""
    if context is None:
        return features
    if batch.hands is None:
        raise ValueError("with_context: the batch does not say which objects are the hands")
    return torch.cat([features, context(features, batch.offsets, batch.hands)], dim=-1)


def scene_log_softmax(logits: Tensor, scene: Tensor, num_scenes: int) -> Tensor:
    """Log-probabilities of pairs, normalised within each scene (``scene`` (P,) gives each pair's)."""
    top = torch.full((num_scenes,), -torch.inf, dtype=logits.dtype).scatter_reduce(
        0, scene, logits.detach(), reduce="amax"
    )
    z = torch.exp(logits - top[scene])
    total = torch.zeros(num_scenes, dtype=logits.dtype).index_add(0, scene, z)
    return logits - top[scene] - torch.log(total[scene])


class StepModel(nn.Module):
    """The proposed method for one step: pair scores and keyposes of a :class:`~catmanip.learn.data.Batch`
    (in step 1 the tool is the hand)."""

    def __init__(self, config: NetworkConfig, step: int = 2) -> None:
        super().__init__()
        self.config = config
        self.encoder = ObjectEncoder(config)
        self.context = SceneContext(config) if config.has_context else None
        self.scorer = PairScorer(config)
        self.keypose = KeyposeHead(config, hand_tool=step == 1)
        #: Centre of the labels' canonical copies (:func:`~catmanip.learn.networks.label_heading`), set by
        #: training from its labels.
        self.key_heading = 0.0

    def features(self, batch: Batch) -> Tensor:
        """(M, F) every object's features, once."""
        return with_context(self.encoder(batch.points, batch.crops), self.context, batch)

    def _scored(self, batch: Batch) -> tuple[Tensor, Tensor]:
        """Every object's features and every pair's log-probability within its scene."""
        feats = self.features(batch)
        logits = self.scorer.from_objects(feats, batch.frames, batch.pair_tool, batch.pair_target)
        return feats, scene_log_softmax(logits, batch.pair_scene, batch.num_scenes)

    def forward(self, batch: Batch) -> tuple[Tensor, Tensor]:
        """Per pair of the batch: (P,) log-probabilities within its scene and (P, 7) keyposes."""
        feats, logp = self._scored(batch)
        return logp, self.keypose.from_objects(feats, batch.frames, batch.pair_tool, batch.pair_target)

    def loss(self, batch: Batch) -> tuple[Tensor, dict[str, float]]:
        """Negative log-likelihood of the labelled pairs plus the keypose loss on them (the keypose head
        runs on the labelled pairs only)."""
        lab = batch.label_pair
        if bool((lab < 0).any()):
            raise ValueError("StepModel.loss: a scene of the batch has no labelled pair among its candidates")
        feats, logp = self._scored(batch)
        nll = -logp[lab].mean()
        keys = self.keypose.from_objects(feats, batch.frames, batch.pair_tool[lab], batch.pair_target[lab])
        key = keypose_loss(keys, batch.keypose, batch.key_symmetry, batch.key_tool_flip, self.key_heading)
        return nll + key, {"pair_nll": float(nll.detach()), "keypose": float(key.detach())}
