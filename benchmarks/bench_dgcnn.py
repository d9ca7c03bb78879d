# SPDX-License-Identifier: BSD-3-Clause
"""DGCNN training step: the fast EdgeConv against the direct formulation, side by side (issue 11's target:
at least 5x, equal outputs).

One training step (forward, backward, Adam) of :class:`catmanip.learn.dgcnn.DGCNN` on a batch of objects,
the fast form (max before the ReLU, the arg-min under ``no_grad``, the gradient through one gather) and
the direct form (materialised edge features, a 1x1 convolution, max over k) with the same weights, timed
interleaved; before timing, their outputs and gradients are compared.

    python benchmarks/bench_dgcnn.py                 # 60 objects at 128, 256 and 512 points (default config)
    python benchmarks/bench_dgcnn.py --k 16 --widths 64 64 128 256 --points 256   # the usual DGCNN widths
    python benchmarks/bench_dgcnn.py --quick         # small
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable

import torch
from _timing import timed_interleaved

from catmanip.learn.dgcnn import DGCNN
from catmanip.learn.networks import NetworkConfig


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--objects", type=int, default=60)
    ap.add_argument("--points", type=int, nargs="+", default=[128, 256, 512])
    ap.add_argument("--k", type=int, default=NetworkConfig().k)
    ap.add_argument(
        "--widths",
        type=int,
        nargs="+",
        default=list(NetworkConfig().widths),
        help="EdgeConv widths (the default config's)",
    )
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="8 objects of 128 points, one repeat")
    args = ap.parse_args(argv)
    if args.quick:
        args.objects, args.points, args.repeats = 8, [128], 1
    torch.set_num_threads(args.threads)
    print(
        f"torch {torch.__version__}, {args.threads} threads, {args.objects} objects, k {args.k}, widths {args.widths}"
    )
    for n in args.points:
        torch.manual_seed(0)
        fast = DGCNN(k=args.k, widths=args.widths)
        direct = DGCNN(k=args.k, widths=args.widths, direct=True)
        direct.load_state_dict(fast.state_dict())
        pts = torch.randn(args.objects, n, 3)
        outs = []
        for m in (fast, direct):
            m.zero_grad()
            y = m(pts)
            y.square().mean().backward()
            outs.append((y.detach(), [p.grad.clone() for p in m.parameters()]))
        out_err = float((outs[0][0] - outs[1][0]).abs().max())
        grad_err = max(float((a - b).abs().max()) for a, b in zip(outs[0][1], outs[1][1], strict=True))

        def stepper(m: DGCNN, pts: torch.Tensor = pts) -> Callable[[], float]:
            opt = torch.optim.Adam(m.parameters(), 1e-4)

            def step() -> float:
                opt.zero_grad()
                loss = m(pts).square().mean()
                loss.backward()
                opt.step()
                return float(loss.detach())

            return step

        ms, _ = timed_interleaved({"fast": stepper(fast), "direct": stepper(direct)}, args.repeats)
        print(
            f"RESULT dgcnn step: {n} points, fast {ms['fast']:.0f} ms, direct {ms['direct']:.0f} ms, "
            f"speed-up {ms['direct'] / ms['fast']:.2f}x, max output difference {out_err:.1e}, "
            f"max gradient difference {grad_err:.1e}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
