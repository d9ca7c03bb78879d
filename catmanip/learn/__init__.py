# SPDX-License-Identifier: BSD-3-Clause
"""Learning the task from labelled demonstrations (issue 11, in progress): the paper's DGCNN
(:mod:`catmanip.learn.dgcnn`), the networks of the high-level and intermediate policies
(:mod:`catmanip.learn.networks`, :mod:`catmanip.learn.model`), the scenes as tensors
(:mod:`catmanip.learn.data`) and training with checkpoints (:mod:`catmanip.learn.train`)."""
