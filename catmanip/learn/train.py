# SPDX-License-Identifier: BSD-3-Clause
"""Training the proposed method on a labelled dataset, and its checkpoints.

One :class:`~catmanip.learn.model.StepModel` per step of the task (step 1: the hand and the object to grasp;
step 2: the grasped object and its target), each trained on its step's records with Adam (the paper's
learning rate 1e-4, 10 scenes a batch, up to 100 epochs; all of it in :class:`TrainConfig`). A share of the
training demos is held out (whole demos, by a seeded draw) to stop early: the weights kept are those of the
epoch with the best validation score (the share of wrong pairs plus the keypose loss), and training stops
after ``patience`` epochs without a better one.
The same seed gives the same weights on the CPU.

A checkpoint (``torch.save`` of plain containers, read back with ``torch.load(weights_only=True)``) holds
the weights of both steps, the network and training configs, the method, the task, the labelled
dataset's schema version, the catmanip version, and the training curve.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import torch

from catmanip.exceptions import CheckpointError, InputError
from catmanip.learn.baselines import PoolingBaseline
from catmanip.learn.data import (
    SceneTensors,
    candidate_pairs,
    carried_step,
    lifted,
    make_batch,
    recoloured,
    scaled,
    step_tensors,
)
from catmanip.learn.model import StepModel
from catmanip.learn.networks import EXTENT_DIM, NetworkConfig, label_heading

#: What a catmanip policy checkpoint says it is.
CHECKPOINT_FORMAT = "catmanip-policy"
#: Version of the checkpoint's layout and of what its keyposes mean (2: learning frames on the object's
#: vertical axis at its lowest point, :func:`catmanip.learn.data.learning_frame`).
CHECKPOINT_VERSION = 2
#: The methods: the proposed pair scorer, the same without the DGCNN (image features only), and the
#: paper's aggregation baselines (:mod:`catmanip.learn.baselines`).
METHODS = ("proposed", "image_only", "avgpool", "maxpool", "attention")


def make_model(method: str, network: NetworkConfig, step: int = 2) -> StepModel | PoolingBaseline:
    """A fresh model of ``method`` for ``step`` (for ``image_only`` the network's shape features are off)."""
    if method not in METHODS:
        raise InputError(f"method: expected one of {', '.join(METHODS)}, got {method!r}")
    if method == "image_only":
        return StepModel(replace(network, use_shape=False), step)
    if method == "proposed":
        return StepModel(network, step)
    return PoolingBaseline(network, method)


@dataclass(frozen=True)
class TrainConfig:
    """How to train (the paper's values unless said).

    Attributes:
        epochs: Most epochs (paper: 100).
        batch_scenes: Scenes per batch (paper: 10).
        lr: Adam's learning rate (paper: 1e-4).
        seed: Seed of the initial weights, the held-out draw and the batch order.
        val_fraction: Share of the training demos held out for early stopping (at least one demo when
            there are two or more).
        patience: Epochs without a better validation score (wrong pairs plus keypose loss) before stopping.
        threads: torch threads (0: leave torch's default).
        lift: Step 2's augmentation: in every batch the tool and the hand of each scene are raised by a
            seeded draw in [0, lift] metres along the plane normal (the labelled step-2 scene is the grasp,
            the tool still on the table; a robot decides step 2 after lifting it, 10 cm in the test
            scenes). 0: off.
        recolour: Hue-rotate every object's crop by a seeded random angle in every batch (the test objects'
            colours are not the training objects'; hue must not be what identifies an object).
        carried: Learn step 2 on the carried scene (:func:`catmanip.learn.data.carried_step`: the objects
            as step 1 saw them, the hand as step 2 did), as a robot decides it.
        scale: Scale every scene of every batch by a seeded factor drawn log-uniformly in
            [1 / (1 + scale), 1 + scale] (:func:`catmanip.learn.data.scaled`); 0: off. The test split's
            objects are larger than the training ones, and a scorer that learnt a training target's size
            picks a distractor of that size (see ``NetworkConfig.context``). Off by default: measured with
            0.25 (one seed, 80 demos), task success fell from 85 to 65 % on paint and from 80 to 75 % on
            stack-small (the keyposes' sizes are the objects', and a scene scaled as a whole is not one of
            larger objects: the hand and the grasp's depth stay the size they are).
    """

    epochs: int = 100
    batch_scenes: int = 10
    lr: float = 1e-4
    seed: int = 0
    val_fraction: float = 0.15
    patience: int = 15
    threads: int = 0
    lift: float = 0.12
    recolour: bool = True
    carried: bool = True
    scale: float = 0.0

    def __post_init__(self) -> None:
        if self.epochs < 1 or self.batch_scenes < 1 or not self.lr > 0 or self.patience < 1:
            raise InputError(
                f"TrainConfig: expected positive epochs, batch_scenes, lr and patience, got {self}"
            )
        if not (math.isfinite(self.lift) and 0.0 <= self.lift <= 0.5):
            raise InputError(f"TrainConfig.lift: expected metres in [0, 0.5], got {self.lift}")
        if not (math.isfinite(self.scale) and 0.0 <= self.scale <= 1.0):
            raise InputError(f"TrainConfig.scale: expected a share in [0, 1], got {self.scale}")
        if not 0.0 <= self.val_fraction < 1.0:
            raise InputError(f"TrainConfig.val_fraction: expected 0 <= f < 1, got {self.val_fraction}")


@dataclass
class TrainResult:
    """What training produced: the two step models and the curve (per step: train and validation loss per
    epoch, the best epoch)."""

    models: dict[int, Any]
    method: str = "proposed"
    history: dict[int, dict[str, Any]] = field(default_factory=dict)


def split_demos(demos: Sequence[str], fraction: float, seed: int) -> tuple[set[str], set[str]]:
    """Seeded split of demo names into (train, validation); validation gets round(fraction * n) demos,
    at least one when there are two or more and fraction > 0."""
    names = sorted(set(demos))
    n_val = 0 if fraction == 0 or len(names) < 2 else max(1, round(fraction * len(names)))
    order = np.random.default_rng(seed).permutation(len(names))
    val = {names[i] for i in order[:n_val]}
    return set(names) - val, val


def select_demos(steps: Sequence[Any], count: int | None, seed: int) -> list[Any]:
    """The steps of ``count`` demos drawn by ``seed`` (all of them when ``count`` is None).

    Raises:
        InputError: ``count`` below 1 or above the number of demos.
    """
    names = sorted({s.demo for s in steps})
    if count is None:
        return list(steps)
    if isinstance(count, bool) or not 1 <= int(count) <= len(names):
        raise InputError(f"demos: expected 1..{len(names)} (the dataset's labelled demos), got {count!r}")
    order = np.random.default_rng(10_000 + seed).permutation(len(names))
    keep = {names[i] for i in order[: int(count)]}
    return [s for s in steps if s.demo in keep]


def _validation(model: Any, scenes: list[SceneTensors], step: int, batch: int) -> tuple[float, float]:
    """``(loss, score)`` over held-out scenes: the training loss, and what early stopping watches, the share
    of scenes whose best-scored pair is not the labelled one plus the keypose loss. The likelihood of the
    labelled pair is left out of the score: where the label is a coin toss (which of two bottles a
    demonstrator took), it keeps falling on the training demos and rising on the held-out ones while the
    choices and the keyposes still improve (measured on pour: the validation loss was lowest at epoch 10 of
    100, the grasps 2 cm off)."""
    model.eval()
    loss_sum = key_sum = wrong = 0.0
    n = 0
    with torch.no_grad():
        for k in range(0, len(scenes), batch):
            chunk = scenes[k : k + batch]
            b = make_batch(chunk, step)
            loss, parts = model.loss(b)
            logp, _ = model(b)
            for i in range(len(chunk)):
                sel = (b.pair_scene == i).nonzero().squeeze(-1)
                wrong += float(int(sel[int(torch.argmax(logp[sel]))]) != int(b.label_pair[i]))
            loss_sum += float(loss) * len(chunk)
            key_sum += parts["keypose"] * len(chunk)
            n += len(chunk)
    n = max(n, 1)
    return loss_sum / n, (wrong + key_sum) / n


#: The extent path's start: sizes that spread less than this over the training scenes (in the networks'
#: units, 0.1 m: 2 mm) are left out, and the ridge on the standardised sizes.
MIN_EXTENT_SPREAD, EXTENT_RIDGE = 0.02, 0.01
#: Where the target's top (its box's highest z) is among the boxes of a pair: the target's box comes first,
#: its lowest x, y, z then its highest (:class:`catmanip.learn.networks.ObjectEncoder`).
TARGET_TOP = EXTENT_DIM // 2 + 2


def _fit_extent_path(model: Any, scenes: list[SceneTensors]) -> None:
    """Starts the keypose head's linear path from the bounding boxes (``NetworkConfig.extent_path``) at the
    least-squares fit of the labelled positions on the boxes (ridge, an intercept the network keeps to
    itself), so that the position's trend with size is linear from the first step and the layers learn
    what is left: fitted on sizes seen, a ReLU network levels off beyond them, and the test objects are
    larger. Refitted twice without the scenes more than three robust deviations (at least 5 mm) off.
    In step 2 the height starts at the target's top plus that fit of the rest: what step 2 does is put
    the tool on or above the target, and the demos' targets vary too little in height for a fit to find
    that slope under the labels' noise (on paint it found 0.3; the taller test boxes then had the brush's
    tip 3 cm into them). Heights are fitted on every scene, horizontal positions on scenes whose target has no
    symmetry about the vertical (for the others they are defined only up to a turn)."""
    head: Any = getattr(model, "keypose", None)
    path = getattr(head, "extent_path", None)
    if path is None or not scenes:
        return
    rows, keys, free = [], [], []
    for sc in scenes:
        boxes = [sc.points[sc.target].amin(0), sc.points[sc.target].amax(0)]
        if not head.hand_tool:
            boxes += [sc.points[sc.tool].amin(0), sc.points[sc.tool].amax(0)]
        rows.append(torch.cat(boxes))
        assert sc.keypose is not None
        keys.append(sc.keypose[:3])
        free.append(sc.symmetry is not None and int(sc.symmetry[sc.target]) != 0)
    X = torch.stack(rows).double()
    Y = torch.stack(keys).double()
    if len(X) <= 3 * (X.shape[1] + 1):  # too few scenes to fit anything: the path starts at zero
        return
    # standardised, so that the ridge weighs every size alike; a coordinate that hardly varies (the lowest
    # point, the frame's origin) is left out: its weight would fit noise and blow up beyond the range seen
    mean, scale = X.mean(0), X.std(0)
    varies = scale >= MIN_EXTENT_SPREAD
    Z = ((X - mean) / scale.clamp_min(1e-9)) * varies
    X1 = torch.cat([Z, torch.ones(len(X), 1, dtype=X.dtype)], dim=1)
    ridge = EXTENT_RIDGE * torch.eye(X1.shape[1], dtype=X.dtype)
    ridge[-1, -1] = 0.0
    W = torch.zeros(X.shape[1], 3, dtype=X.dtype)
    if not head.hand_tool:  # step 2 puts the tool on or above its target: heights start at its top
        Y = Y.clone()
        Y[:, 2] -= X[:, TARGET_TOP]
    fixed = ~torch.tensor(free)
    for c in range(3):
        sel = torch.ones(len(X), dtype=torch.bool) if c == 2 else fixed.clone()
        cols = torch.ones(X1.shape[1], dtype=X.dtype)
        if c == 2 and not head.hand_tool:
            cols[TARGET_TOP] = 0.0  # its weight is the 1 above
        for _ in range(3):  # refitted without the outliers (a mislabelled demo is centimetres off)
            if int(sel.sum()) <= 3 * X1.shape[1]:  # too few scenes to fit it: left at zero
                break
            A = X1[sel] * cols
            w = torch.linalg.solve(A.T @ A + ridge * len(A), A.T @ Y[sel, c])
            W[:, c] = w[:-1]
            r = Y[:, c] - (X1 * cols) @ w
            mad = float((r[sel] - r[sel].median()).abs().median())
            sel = sel & ((r - r[sel].median()).abs() <= max(3.0 * 1.4826 * mad, 0.05))
    W = W * varies[:, None] / scale.clamp_min(1e-9)[:, None]
    if not head.hand_tool:
        W[TARGET_TOP, 2] += 1.0
    with torch.no_grad():
        path.weight.copy_(W.T.to(path.weight.dtype))


def train(
    steps: Sequence[Any],
    network: NetworkConfig | None = None,
    config: TrainConfig | None = None,
    *,
    method: str = "proposed",
    progress: Callable[[str, int, int, dict[str, float]], None] | None = None,
) -> TrainResult:
    """Trains the step models on labelled steps (:func:`catmanip.labelling.read_dataset`'s).

    Args:
        steps: Labelled steps of one task, both steps of every demo.
        network: Network sizes (``NetworkConfig()`` by default).
        config: Training settings.
        method: One of :data:`METHODS`.
        progress: Called after every epoch with (``"step N"``, epoch, epochs, {"train": loss, "val": loss}).

    Raises:
        InputError: no steps, steps of several tasks, or a step with no labelled pair among its candidates.
    """
    network = network or NetworkConfig()
    config = config or TrainConfig()
    if not steps:
        raise InputError("train: no labelled steps (an empty dataset?)")
    tasks = {s.task for s in steps}
    if len(tasks) > 1:
        raise InputError(f"train: steps of several tasks {sorted(map(str, tasks))}; train one task at a time")
    if config.threads:
        torch.set_num_threads(config.threads)
    make_model(method, network)  # an unknown method fails before any work
    train_demos, _ = split_demos([s.demo for s in steps], config.val_fraction, config.seed)
    result = TrainResult(models={}, method=method)
    firsts = {s.demo: s for s in steps if s.step == 1}
    for step in (1, 2):
        mine = [s for s in steps if s.step == step]
        if not mine:
            raise InputError(f"train: no labelled step {step}")
        if step == 2 and config.carried:
            mine = [carried_step(s, firsts[s.demo]) if s.demo in firsts else s for s in mine]
        tr: list[SceneTensors] = []
        va: list[SceneTensors] = []
        for s in mine:
            scene = step_tensors(s, network.points)
            if (s.tool, s.target) not in candidate_pairs(scene, step):
                raise InputError(
                    f"train: demo '{s.demo}' step {step}: its labelled pair (tool {s.tool}, target {s.target}, "
                    f"hand {s.hand}) is not a candidate pair of step {step}"
                )
            (tr if s.demo in train_demos else va).append(scene)
        torch.manual_seed(config.seed + step)
        model = make_model(method, network, step)
        _fit_extent_path(model, tr)
        whole = make_batch(tr, step)
        model.key_heading = label_heading(whole.keypose, whole.key_symmetry, whole.key_tool_flip)
        opt = torch.optim.Adam(model.parameters(), lr=config.lr)
        gen = torch.Generator().manual_seed(config.seed * 1000 + step)
        best, best_state, best_epoch, since = math.inf, None, 0, 0
        curve: dict[str, list[float]] = {"train": [], "val": [], "val_score": []}
        for epoch in range(1, config.epochs + 1):
            model.train()
            order = torch.randperm(len(tr), generator=gen).tolist()
            total = 0.0
            for k in range(0, len(order), config.batch_scenes):
                chunk = [tr[i] for i in order[k : k + config.batch_scenes]]
                if config.recolour:
                    chunk = [
                        recoloured(c, torch.rand(c.num_objects, generator=gen).mul(2.0 * math.pi))
                        for c in chunk
                    ]
                if config.scale > 0:
                    top = math.log1p(config.scale)
                    factors = torch.rand(len(chunk), generator=gen).mul(2.0 * top).sub(top).exp().tolist()
                    chunk = [scaled(c, f) for c, f in zip(chunk, factors, strict=True)]
                if step == 2 and config.lift > 0:
                    heights = torch.rand(len(chunk), generator=gen).mul(config.lift).tolist()
                    chunk = [lifted(c, (c.tool, c.hand), h) for c, h in zip(chunk, heights, strict=True)]
                loss, _ = model.loss(make_batch(chunk, step))
                opt.zero_grad()
                loss.backward()
                opt.step()
                total += float(loss.detach()) * len(chunk)
            train_loss = total / len(tr)
            val_loss, score = (
                _validation(model, va, step, config.batch_scenes) if va else (train_loss, train_loss)
            )
            curve["train"].append(train_loss)
            curve["val"].append(val_loss)
            curve["val_score"].append(score)
            if progress is not None:
                progress(f"step {step}", epoch, config.epochs, {"train": train_loss, "val": val_loss})
            if score < best:
                best, best_epoch, since = score, epoch, 0
                best_state = {k: v.detach().clone() for k, v in model.state_dict().items()}
            else:
                since += 1
                if since >= config.patience:
                    break
        assert best_state is not None
        model.load_state_dict(best_state)
        model.eval()
        result.models[step] = model
        result.history[step] = {
            **curve,
            "best_epoch": best_epoch,
            "best_val": curve["val"][best_epoch - 1],
            "best_score": best,
            "key_heading": model.key_heading,
            "train_scenes": len(tr),
            "val_scenes": len(va),
        }
    return result


def save_checkpoint(
    path: str | os.PathLike[str],
    result: TrainResult,
    *,
    method: str,
    task: str | None,
    network: NetworkConfig,
    config: TrainConfig,
    schema_version: int,
    labelling: dict[str, Any] | None = None,
    demos: Sequence[str] = (),
) -> Path:
    """Writes a checkpoint atomically (a temporary file beside it, renamed).

    ``labelling`` is the dataset's labelling settings (:meth:`catmanip.labelling.LabellingParams.fingerprint`):
    test scenes are observed with them. ``demos`` names the demos trained on."""
    import catmanip

    path = Path(path)
    blob = {
        "format": CHECKPOINT_FORMAT,
        "checkpoint_version": CHECKPOINT_VERSION,
        "catmanip_version": catmanip.__version__,
        "method": method,
        "task": task,
        "schema_version": int(schema_version),
        "network": network.to_dict(),
        "train": asdict(config),
        "history": {str(k): v for k, v in result.history.items()},
        "labelling": dict(labelling or {}),
        "demos": list(demos),
        "state": {str(k): m.state_dict() for k, m in result.models.items()},
    }
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        torch.save(blob, tmp)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def load_checkpoint(path: str | os.PathLike[str], *, method: str | None = None) -> dict[str, Any]:
    """Reads and checks a checkpoint; returns its contents with ``"models"``: {1: StepModel, 2: StepModel}.

    Raises:
        CheckpointError: missing, truncated or not a torch file, another format or version, another method
            than ``method``, or weights that do not fit the network they claim.
    """
    import catmanip

    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"checkpoint '{path}' does not exist; train one with catmanip train")
    try:
        blob = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:
        raise CheckpointError(
            f"checkpoint '{path}' is unreadable ({type(err).__name__}: {str(err)[:120]}); it is truncated or "
            "not a catmanip checkpoint: train it again"
        ) from None
    if not isinstance(blob, dict) or blob.get("format") != CHECKPOINT_FORMAT:
        raise CheckpointError(f"checkpoint '{path}' is not a catmanip policy checkpoint")
    if blob.get("checkpoint_version") != CHECKPOINT_VERSION:
        raise CheckpointError(
            f"checkpoint '{path}' has layout version {blob.get('checkpoint_version')!r}, this catmanip reads "
            f"{CHECKPOINT_VERSION}: train it again with catmanip {catmanip.__version__}"
        )
    if blob.get("catmanip_version") != catmanip.__version__:
        raise CheckpointError(
            f"checkpoint '{path}' was written by catmanip {blob.get('catmanip_version')!r}, this is "
            f"{catmanip.__version__}: train it again"
        )
    if method is not None and blob.get("method") != method:
        raise CheckpointError(f"checkpoint '{path}' holds method {blob.get('method')!r}, not {method!r}")
    try:
        network = NetworkConfig.from_dict(blob["network"])
        models = {}
        for step in (1, 2):
            m = make_model(str(blob.get("method")), network, step)
            m.load_state_dict(blob["state"][str(step)])
            m.eval()
            models[step] = m
    except (KeyError, TypeError, RuntimeError, ValueError, InputError) as err:
        raise CheckpointError(
            f"checkpoint '{path}': its weights do not fit its network ({str(err)[:160]})"
        ) from None
    return {**blob, "network": network, "models": models}
