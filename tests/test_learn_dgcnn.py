# SPDX-License-Identifier: BSD-3-Clause
"""The DGCNN's fast EdgeConv (max before the ReLU, the gradient through one gather) against the direct
formulation (materialised edge features, a 1x1 convolution, max over k): outputs and gradients equal."""

from __future__ import annotations

import pytest
import torch

from catmanip.learn.dgcnn import DGCNN, EdgeConv, knn_indices


def test_knn_indices_against_brute_force() -> None:
    g = torch.Generator().manual_seed(0)
    x = torch.randn(2, 50, 4, generator=g, dtype=torch.float64)
    idx = knn_indices(x, 6)
    d = torch.cdist(x, x)
    ref = d.argsort(dim=-1)[:, :, :6]
    assert idx.shape == (2, 50, 6)
    assert torch.equal(idx.sort(dim=-1).values, ref.sort(dim=-1).values)
    assert torch.equal(idx[:, :, 0], torch.arange(50).expand(2, 50))  # itself first
    with pytest.raises(ValueError, match="k <= N"):
        knn_indices(x, 51)


def test_edgeconv_fast_equals_direct_outputs_and_gradients() -> None:
    torch.manual_seed(0)
    x = torch.randn(3, 64, 5, dtype=torch.float64, requires_grad=True)
    fast = EdgeConv(5, 7).double()
    direct = EdgeConv(5, 7, direct=True).double()
    direct.load_state_dict(fast.state_dict())
    idx = knn_indices(x, 8)
    a, b = fast(x, idx), direct(x, idx)
    assert a.shape == (3, 64, 7)
    torch.testing.assert_close(a, b, rtol=0, atol=1e-12)
    assert (a > 0).float().mean() > 0.2  # the ReLU passes a good share: the comparison means something
    with torch.no_grad():  # a decision's path: the minimum's value, no arg-min
        torch.testing.assert_close(fast(x, idx), b.detach(), rtol=0, atol=1e-12)
    g = torch.randn_like(a)
    ga = torch.autograd.grad(a, [x, *fast.parameters()], g)
    gb = torch.autograd.grad(b, [x, *direct.parameters()], g)
    for u, v in zip(ga, gb, strict=True):
        torch.testing.assert_close(u, v, rtol=0, atol=1e-10)
        assert u.abs().max() > 0


def test_edgeconv_is_the_paper_s_formula() -> None:
    """Known answer: one point's feature by the formula, written out."""
    torch.manual_seed(1)
    x = torch.randn(1, 10, 3, dtype=torch.float64)
    layer = EdgeConv(3, 4).double()
    idx = knn_indices(x, 3)
    out = layer(x, idx)
    th, ph, c = layer.theta.weight, layer.phi.weight, layer.phi.bias
    i = 4
    h = torch.stack([torch.relu(th @ (x[0, i] - x[0, j]) - (ph @ x[0, i] + c)) for j in idx[0, i]])
    torch.testing.assert_close(out[0, i], h.max(dim=0).values)


def test_dgcnn_fast_equals_direct_and_rejects_bad_input() -> None:
    torch.manual_seed(2)
    fast = DGCNN(k=8, widths=(16, 16, 32), embed=64, out_dim=32).double()
    direct = DGCNN(k=8, widths=(16, 16, 32), embed=64, out_dim=32, direct=True).double()
    direct.load_state_dict(fast.state_dict())
    p = torch.randn(4, 40, 3, dtype=torch.float64)
    a, b = fast(p), direct(p)
    assert a.shape == (4, 32)
    torch.testing.assert_close(a, b, rtol=0, atol=1e-10)
    la, lb = a.square().sum(), b.square().sum()
    ga = torch.autograd.grad(la, list(fast.parameters()))
    gb = torch.autograd.grad(lb, list(direct.parameters()))
    for u, v in zip(ga, gb, strict=True):
        torch.testing.assert_close(u, v, rtol=0, atol=1e-8)
    with pytest.raises(ValueError, match="fewer than k"):
        fast(p[:, :5])
    with pytest.raises(ValueError, match=r"\(B, N, 3\)"):
        fast(p[..., :2])
