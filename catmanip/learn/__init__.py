# SPDX-License-Identifier: BSD-3-Clause
"""Learning the task from labelled demonstrations: the paper's DGCNN (:mod:`catmanip.learn.dgcnn`), the
networks of the high-level and intermediate policies (:mod:`catmanip.learn.networks`,
:mod:`catmanip.learn.model`) and the baselines (:mod:`catmanip.learn.baselines`), scenes as tensors
(:mod:`catmanip.learn.data`), training and checkpoints (:mod:`catmanip.learn.train`), a trained
:class:`Policy` (:mod:`catmanip.learn.policy`), scenes as the policy sees them
(:mod:`catmanip.learn.observe`), static evaluation on test scenes (:mod:`catmanip.learn.evaluate`), the
paper's study with its learning curves (:mod:`catmanip.learn.study`) and decisions for the robot planner
(:mod:`catmanip.learn.act`).

torch is imported by the submodules, not here: ``import catmanip.learn`` stays light.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from catmanip.learn.policy import Policy

__all__ = ["Policy"]


def __getattr__(name: str) -> Any:
    if name == "Policy":
        from catmanip.learn.policy import Policy

        return Policy
    raise AttributeError(f"module 'catmanip.learn' has no attribute {name!r}")
