# SPDX-License-Identifier: BSD-3-Clause
"""The ``catmanip`` command line (also ``python -m catmanip``).

Subcommands, one module each:
    demo      render a synthetic table-top frame, segment it, print and check the objects
    generate  demonstrations (train) or test scenes (test) of a task in the simulated MuJoCo world
    plan      plan a scene's task with the robot (keyposes from truth), write the trajectory and a preview
    segment   segment an organized PCD or a 16-bit depth PNG into the support plane and its objects

What they share (segmentation options, the object table, output files) is :mod:`catmanip.cli.common`. The
command line is glue: ``demo`` renders its frame with the analytic ray-caster of the test helpers
(:mod:`catmanip.testing.synthetic`); the other subcommands use only the library. Each subcommand module
imports its heavy dependencies when it runs, so ``catmanip --help`` stays quick.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from catmanip.cli import demo, generate, plan, segment
from catmanip.exceptions import CatmanipError

__all__ = ["build_parser", "main"]


def build_parser() -> argparse.ArgumentParser:
    """The parser of ``catmanip`` with its subcommands (each sets ``func``, the function that runs it)."""
    parser = argparse.ArgumentParser(prog="catmanip", description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for command in (segment, generate, plan, demo):
        command.add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Runs ``catmanip`` with ``argv`` (default: ``sys.argv[1:]``).

    Returns:
        The exit status: the subcommand's (0 success, 1 a check failed), or 2 after a
        :class:`~catmanip.CatmanipError` (printed as ``catmanip COMMAND: error: ...``). A usage error exits
        through argparse with status 2.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except CatmanipError as err:
        print(f"catmanip {args.command}: error: {err}", file=sys.stderr)
        return 2
