#!/usr/bin/env bash
# SPDX-License-Identifier: BSD-3-Clause
# Regenerates catmanip/_perception.pyi from the built module (never edit the stub by hand);
# tests/test_stubs.py fails when the committed stub and the module drift apart.
set -euo pipefail
cd "$(dirname "$0")/.."
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
.venv/bin/python -m pybind11_stubgen catmanip._perception -o "$tmp" > /dev/null
.venv/bin/ruff format -q "$tmp/catmanip/_perception.pyi"
cp "$tmp/catmanip/_perception.pyi" catmanip/_perception.pyi
echo "wrote catmanip/_perception.pyi"
