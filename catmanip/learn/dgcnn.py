# SPDX-License-Identifier: BSD-3-Clause
"""The dynamic graph CNN of the paper (section "Dynamic Graph CNNs"): an object's points to a shape descriptor.

Each EdgeConv layer connects every point to its ``k`` nearest neighbours (in the input space for the
first layer, in the previous layer's feature space after it: the graph is rebuilt at every layer) and
computes, per output channel,

    x_i' = max_{j in kNN(i)} ReLU(theta . (x_i - x_j) - phi . x_i)      (the paper's sign)

**The fast form.** ReLU is monotonic and ``phi . x_i`` does not depend on j, so the maximum over the
neighbours is ``ReLU((theta - phi) . x_i - min_j theta . x_j)``: two per-point projections and, per channel,
the minimum of ``theta . x_j`` over the gathered neighbours. The edge tensor (objects x points x k x
channels) is then only read, under ``no_grad``, to find which neighbour is the minimum; the gradient flows
through one ``gather`` of that neighbour's projection per channel, a (objects x points x channels) tensor,
instead of through a reduction over the edge tensor. :class:`EdgeConv` with ``direct=True`` computes the
same layer the textbook way (materialised edge features, a 1x1 convolution, max over k) for tests and the
benchmark (``benchmarks/bench_dgcnn.py``); the two agree in outputs and gradients
(``tests/test_learn_dgcnn.py``).
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import torch
from torch import Tensor, nn

#: Widths of the default EdgeConv layers; their outputs are concatenated before the descriptor head.
DEFAULT_WIDTHS = (64, 64, 128, 256)


def knn_indices(x: Tensor, k: int) -> Tensor:
    """(B, N, k) int64 indices of each point's ``k`` nearest points (itself included) in ``x`` (B, N, C)."""
    if x.dim() != 3:
        raise ValueError(f"knn_indices: expected a (B, N, C) tensor, got shape {tuple(x.shape)}")
    if not 1 <= k <= x.shape[1]:
        raise ValueError(f"knn_indices: expected 1 <= k <= N = {x.shape[1]}, got k={k}")
    with torch.no_grad():
        sq = (x * x).sum(dim=-1)
        d = sq.unsqueeze(2) - 2.0 * x @ x.transpose(1, 2) + sq.unsqueeze(1)
        return d.topk(k, dim=-1, largest=False).indices


def _gather_points(x: Tensor, idx: Tensor) -> Tensor:
    """(B, N, k, C): ``x`` (B, N, C) at the neighbour indices ``idx`` (B, N, k)."""
    B, N, k = idx.shape
    C = x.shape[-1]
    flat = (idx + (torch.arange(B, device=idx.device) * x.shape[1]).view(B, 1, 1)).reshape(-1)
    return x.reshape(B * x.shape[1], C).index_select(0, flat).view(B, N, k, C)


class EdgeConv(nn.Module):
    """One EdgeConv layer, ``h(x_i, x_j) = ReLU(theta (x_i - x_j) - phi x_i + c)``, max over the neighbours.

    Args:
        c_in: Input channels.
        c_out: Output channels.
        direct: Compute it the direct way (edge tensor, 1x1 convolution); same result, slower.
    """

    def __init__(self, c_in: int, c_out: int, *, direct: bool = False) -> None:
        super().__init__()
        self.theta = nn.Linear(c_in, c_out, bias=False)
        self.phi = nn.Linear(c_in, c_out, bias=True)  # its bias is the layer's bias (sign included)
        self.direct = direct

    def forward(self, x: Tensor, idx: Tensor) -> Tensor:
        """``x`` (B, N, c_in), ``idx`` (B, N, k) neighbour indices -> (B, N, c_out)."""
        if self.direct:
            return self._direct(x, idx)
        proj = self.theta(x)  # theta . x, per point
        centre = proj - self.phi(x)  # (theta - phi) . x_i - c
        if not (torch.is_grad_enabled() and proj.requires_grad):
            # no gradient to route: the minimum's value will do, and a reduction that returns no
            # indices is some 25x faster on the CPU than one that does
            return torch.relu(centre - _gather_points(proj, idx).amin(dim=2))
        with torch.no_grad():
            which = _gather_points(proj, idx).min(dim=2).indices  # (B, N, c_out): the arg-min neighbour
            chosen = idx.gather(2, which)  # its point index, per channel
        return torch.relu(centre - proj.gather(1, chosen))

    def _direct(self, x: Tensor, idx: Tensor) -> Tensor:
        nb = _gather_points(x, idx)  # (B, N, k, C)
        xi = x.unsqueeze(2).expand_as(nb)
        edges = torch.cat([xi - nb, xi], dim=-1).permute(0, 3, 1, 2)  # (B, 2C, N, k)
        weight = torch.cat([self.theta.weight, -self.phi.weight], dim=1)[:, :, None, None]
        h = nn.functional.conv2d(edges, weight, -self.phi.bias)  # (B, c_out, N, k)
        return torch.relu(h).amax(dim=-1).transpose(1, 2)


class DGCNN(nn.Module):
    """Points of objects to their shape descriptors.

    EdgeConv layers of ``widths`` (the graph rebuilt from each layer's output), their outputs
    concatenated, a shared per-point layer to ``embed`` channels, a max over the points, and a fully
    connected layer to ``out_dim``.

    Args:
        k: Neighbours per point.
        widths: Output channels of the EdgeConv layers.
        embed: Channels of the per-point layer before the max pool.
        out_dim: Size of the descriptor (the paper: 512).
        direct: Use the direct EdgeConv (tests, benchmarks).
    """

    def __init__(
        self,
        k: int = 16,
        widths: Sequence[int] = DEFAULT_WIDTHS,
        embed: int = 512,
        out_dim: int = 512,
        *,
        direct: bool = False,
    ) -> None:
        super().__init__()
        if k < 1:
            raise ValueError(f"DGCNN: expected k >= 1, got {k}")
        self.k = int(k)
        dims = [3, *widths]
        self.layers = nn.ModuleList(EdgeConv(a, b, direct=direct) for a, b in itertools.pairwise(dims))
        self.embed = nn.Linear(sum(widths), embed)
        self.head = nn.Linear(embed, out_dim)
        self.out_dim = out_dim

    def forward(self, points: Tensor) -> Tensor:
        """``points`` (B, N, 3), N >= k -> (B, out_dim) descriptors."""
        if points.dim() != 3 or points.shape[-1] != 3:
            raise ValueError(f"DGCNN: expected (B, N, 3) points, got shape {tuple(points.shape)}")
        if points.shape[1] < self.k:
            raise ValueError(f"DGCNN: {points.shape[1]} points per object, fewer than k = {self.k}")
        x, outs = points, []
        for layer in self.layers:
            x = layer(x, knn_indices(x, self.k))
            outs.append(x)
        h = torch.relu(self.embed(torch.cat(outs, dim=-1)))
        return self.head(h.amax(dim=1))
