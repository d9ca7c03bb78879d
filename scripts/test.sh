#!/usr/bin/env bash
# SPDX-License-Identifier: BSD-3-Clause
# Runs every check: the linters and the type checker (ruff check, ruff format --check, mypy on catmanip/),
# the C++ core built standalone with its GoogleTest suite (ctest), the exported CMake package consumed by
# tests/cmake_consumer, and the Python suite (pytest). Needs scripts/setup.sh first.
#   scripts/test.sh [--fast] [PYTEST ARGS...]
# --fast, for development: skips the install and consumer build and the tests marked slow (pytest -m "not
# slow"); CI runs everything.
set -euo pipefail
fast=0
if [[ ${1:-} == --fast ]]; then
  fast=1
  shift
fi
cd "$(dirname "$0")/.."
root=$PWD
export PATH="$root/.venv/bin:$PATH"
jobs=${CATMANIP_JOBS:-2}

echo "== Lint and types: ruff check, ruff format --check, mypy"
ruff check .
ruff format --check .
mypy

echo "== C++: standalone build and GoogleTest (ctest)"
cmake -S cpp -B build/cpp -G Ninja -DCMAKE_BUILD_TYPE=Release -Wno-dev > build-cpp-configure.log 2>&1 \
  || { cat build-cpp-configure.log; exit 1; }
rm -f build-cpp-configure.log
cmake --build build/cpp -j "$jobs"
ctest --test-dir build/cpp --output-on-failure -j "$jobs"

if ((fast)); then
  echo "== Python: pytest, without the tests marked slow (--fast)"
  exec python -m pytest -m "not slow" "$@"
fi

echo "== C++: install and build tests/cmake_consumer against the installed package"
rm -rf build/cpp-install build/consumer
cmake --install build/cpp --prefix build/cpp-install > /dev/null
# The stock-PCL reference pipeline belongs to the benchmark: no installed header, library or file names it.
if grep -rlq stock_pcl_pipeline build/cpp-install; then
  echo "the installed package contains the stock-PCL reference pipeline:"; grep -rl stock_pcl_pipeline build/cpp-install
  exit 1
fi
cmake -S tests/cmake_consumer -B build/consumer -G Ninja -DCMAKE_PREFIX_PATH="$root/build/cpp-install" -Wno-dev > /dev/null
cmake --build build/consumer
build/consumer/catmanip_consumer
echo "== C++: examples/cpp built against the installed package, run on a synthetic PCD"
cmake -S examples/cpp -B build/example-cpp -G Ninja -DCMAKE_PREFIX_PATH="$root/build/cpp-install" -Wno-dev > /dev/null
cmake --build build/example-cpp
python - build/example.pcd <<'PY'
import sys
from catmanip.io import DEFAULT_INTRINSICS
from catmanip.io.pcd import write_pcd
from catmanip.perception import depth_to_cloud
from catmanip.testing import synthetic
frame = synthetic.render(synthetic.default_scene(seed=3, num_objects=4), noise_std=0.002, seed=3)
write_pcd(sys.argv[1], depth_to_cloud(frame.depth, DEFAULT_INTRINSICS), frame.color)
PY
build/example-cpp/segment_pcd build/example.pcd | tee build/example.txt
grep -q ", 4 objects$" <(head -1 build/example.txt) || { echo "examples/cpp: expected 4 objects"; exit 1; }

echo "== Python: pytest"
python -m pytest "$@"
