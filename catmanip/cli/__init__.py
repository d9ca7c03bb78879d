# SPDX-License-Identifier: BSD-3-Clause
"""The ``catmanip`` command line (also ``python -m catmanip``).

Subcommands, one module each:
    demo      the main job: learn the four tasks from demonstrations, run them closed loop, write a report
    run       run a learned policy closed loop with the robot on test scenes (observe, grasp, observe, place)
    frame-demo  render a synthetic table-top frame, segment it, print and check the objects
    generate  demonstrations (train) or test scenes (test) of a task in the simulated MuJoCo world
    label     label demonstrations automatically (tool, target, keypose per step) into a dataset folder
    train     train a task's policies (the proposed method or a baseline) on a labelled dataset
    evaluate  judge a trained policy statically on simulated test scenes
    study     learning curves of every method on one task (the paper's comparison)
    plan      plan a scene's task with the robot (keyposes from truth), write the trajectory and a preview
    segment   segment an organized PCD or a 16-bit depth PNG into the support plane and its objects

What they share (segmentation options, the object table, output files) is :mod:`catmanip.cli.common`. The
command line is glue: ``frame-demo`` renders its frame with the analytic ray-caster of the test helpers
(:mod:`catmanip.testing.synthetic`); the other subcommands use only the library. Each subcommand module
imports its heavy dependencies when it runs, so ``catmanip --help`` stays quick.

Errors: :func:`main` is the one place that turns an error into what the user sees, one line on stderr
(``catmanip COMMAND: error: ...``) and an exit status: 2 for a usage or input error (a bad option, a missing,
unreadable or malformed file, a path that cannot be written), 1 for a failure (no support plane, no IK
solution, no path, no renderer, an unexpected error), 130 after Ctrl-C. ``--debug`` adds the traceback.
"""

from __future__ import annotations

import argparse
import errno
import re
import sys
import traceback
from collections.abc import Sequence
from typing import Any, NoReturn

from catmanip.cli import demo, evaluate, frame_demo, generate, label, plan, run, segment, study, train
from catmanip.exceptions import CatmanipError, CheckpointError, InputError

__all__ = ["build_parser", "main"]

#: Exit status of a usage or input error (argparse's own), of a failure, and after Ctrl-C (128 + SIGINT).
EXIT_USAGE, EXIT_FAILURE, EXIT_INTERRUPTED = 2, 1, 130

# What to do about an OSError, by errno; these are the user's paths (exit 2), any other errno is a failure.
_PATH_ERRORS = {
    errno.ENOENT: "check the path (a file to write needs an existing folder that accepts new files)",
    errno.EACCES: "choose a path you may read or write",
    errno.EPERM: "choose a path you may read or write",
    errno.EROFS: "choose a path on a writable file system",
    errno.ENOTDIR: "a part of the path is a file, not a folder; choose another path",
    errno.EISDIR: "it is a folder; name a file",
    errno.EEXIST: "remove it or choose another path",
    errno.ENOTEMPTY: "remove it or choose another path",
    errno.ENAMETOOLONG: "choose a shorter path",
    errno.ELOOP: "the path has a loop of symbolic links; choose another path",
}


class _Parser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose usage errors are one line (and exit 2, as argparse's)."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_USAGE, f"{self.prog}: error: {_one_line(message)}; see '{self.prog} --help'\n")

    def _get_values(self, action: argparse.Action, arg_strings: list[str]) -> Any:
        # An empty value names nothing (``--json ''``, often an unset shell variable): refused, instead of
        # being read as "not given" or as the current folder. Python 3.11's argparse drops a value ``--``
        # (``--seed=--``) and passes [] on unconverted: refused too.
        if action.nargs not in (argparse.PARSER, argparse.REMAINDER):
            name = "/".join(action.option_strings) or str(action.metavar or action.dest)
            if action.option_strings and action.nargs is None and arg_strings == ["--"]:
                self.error(f"argument {name}: expected one argument")
            if any(not value.strip() for value in arg_strings):
                self.error(f"argument {name}: expected a value, got an empty string")
        return super()._get_values(action, arg_strings)


def build_parser() -> argparse.ArgumentParser:
    """The parser of ``catmanip`` with its subcommands (each sets ``func``, the function that runs it)."""
    parser = _Parser(prog="catmanip", description=__doc__.split("\n")[0])
    debug_help = "on an error, print the traceback too"
    parser.add_argument("--debug", action="store_true", help=debug_help)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for command in (segment, generate, label, train, evaluate, study, plan, run, demo, frame_demo):
        command.add_parser(sub)
    # ``--debug`` is also accepted after the subcommand; SUPPRESS keeps the subparser from resetting it.
    for p in sub.choices.values():
        p.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help=debug_help)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Runs ``catmanip`` with ``argv`` (default: ``sys.argv[1:]``).

    Returns:
        The exit status: the subcommand's (0 success, 1 a check failed); after an error, printed as one line
        ``catmanip COMMAND: error: ...`` on stderr (with the traceback before it under ``--debug``), 2 for a
        :class:`~catmanip.InputError` (a :class:`~catmanip.DataFileError` too), a
        :class:`~catmanip.CheckpointError` or an ``OSError`` on a path (missing, not writable, a folder where
        a file is expected, ...), 1 for any other :class:`~catmanip.CatmanipError` (perception, IK,
        planning, rendering) or unexpected exception (reported as an internal error), 130 after Ctrl-C. A
        usage error exits through argparse (``SystemExit``) with status 2, also with one line.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    prefix = f"catmanip {args.command}"
    try:
        return int(args.func(args))
    except (KeyboardInterrupt, Exception) as err:  # the one place that reports errors
        code, line = _report(prefix, err)
        if args.debug:
            traceback.print_exception(err)
        print(_one_line(line), file=sys.stderr)
        return code


def _report(prefix: str, err: KeyboardInterrupt | Exception) -> tuple[int, str]:
    """The exit status and the line that report ``err``."""
    if isinstance(err, KeyboardInterrupt):
        return EXIT_INTERRUPTED, f"{prefix}: interrupted"
    if isinstance(err, InputError | CheckpointError):
        return EXIT_USAGE, f"{prefix}: error: {err}"
    if isinstance(err, CatmanipError):
        return EXIT_FAILURE, f"{prefix}: error: {err}"
    if isinstance(err, OSError):
        code, message = _os_error(err)
        return code, f"{prefix}: error: {message}"
    return EXIT_FAILURE, (
        f"{prefix}: internal error: {type(err).__name__}: {err} (rerun with --debug for the traceback; "
        "please report it)"
    )


def _os_error(err: OSError) -> tuple[int, str]:
    """The exit status and the message of an ``OSError`` that no command turned into a catmanip error."""
    # A rename names its source and its destination: the destination is the user's path.
    path = err.filename2 if err.filename2 is not None else err.filename
    reason = err.strerror or str(err)
    if path is None:
        return EXIT_FAILURE, reason
    hint = _PATH_ERRORS.get(err.errno) if err.errno is not None else None
    if hint is None:
        return EXIT_FAILURE, f"'{path}': {reason}"
    return EXIT_USAGE, f"'{path}': {reason}; {hint}"


def _one_line(text: str) -> str:
    return re.sub(r"\s*\n\s*", " ", str(text)).strip()
