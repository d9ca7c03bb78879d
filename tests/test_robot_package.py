# SPDX-License-Identifier: BSD-3-Clause
"""catmanip.robot's own face: every exported name resolves (on first use) to its module's object, and the
names the type checker sees are the names exported."""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

import pytest

import catmanip.robot as robot_pkg


def test_every_exported_name_is_its_modules_object():
    assert sorted(robot_pkg.__all__) == sorted(robot_pkg._EXPORTS)
    # a submodule named like an exported name would hide it once imported (`retime` is in `retiming`)
    assert not set(robot_pkg._EXPORTS) & robot_pkg._SUBMODULES
    for name, module in robot_pkg._EXPORTS.items():
        mod = importlib.import_module(f"catmanip.robot.{module}")
        assert name in mod.__all__, (name, module)
        assert getattr(robot_pkg, name) is getattr(mod, name), name
    assert set(robot_pkg.__all__) <= set(dir(robot_pkg))


def test_retime_is_the_function_after_its_module_was_imported():
    importlib.import_module("catmanip.robot.retiming")
    from catmanip.robot import retime

    assert callable(retime) and retime.__module__ == "catmanip.robot.retiming"


def test_submodules_and_unknown_names():
    assert robot_pkg.planning is importlib.import_module("catmanip.robot.planning")
    with pytest.raises(AttributeError, match="no attribute 'plan_everything'"):
        robot_pkg.plan_everything  # noqa: B018


def test_type_checking_imports_match_the_exports():
    tree = ast.parse(Path(robot_pkg.__file__).read_text(encoding="utf-8"))
    block = next(n for n in tree.body if isinstance(n, ast.If) and ast.unparse(n.test) == "TYPE_CHECKING")
    seen = {}
    for node in block.body:
        assert isinstance(node, ast.ImportFrom) and node.module
        for alias in node.names:
            seen[alias.name] = node.module.removeprefix("catmanip.robot.")
    assert seen == robot_pkg._EXPORTS
