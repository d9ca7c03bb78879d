#!/usr/bin/env bash
# SPDX-License-Identifier: BSD-3-Clause
# Installs everything catmanip needs on a fresh Debian 12 machine with Python 3.11 (idempotent):
# Debian packages (PCL, Eigen, MPI headers for PCL's VTK config, GoogleTest, Mesa for offscreen
# rendering, Chromium for headless screenshots of meshcat previews), a virtual environment at .venv
# and the package with its C++ build.
set -euo pipefail
cd "$(dirname "$0")/.."

debs=(build-essential pkg-config libpcl-dev libeigen3-dev mpi-default-dev libgtest-dev
      libegl1 libgl1-mesa-dri libosmesa6 chromium)
missing=()
for p in "${debs[@]}"; do
  dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p")
done
if ((${#missing[@]})); then
  sudo=""
  if [ "$(id -u)" -ne 0 ]; then sudo=sudo; fi
  echo "setup: installing Debian packages: ${missing[*]}"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

python=${PYTHON:-python3.11}
command -v "$python" >/dev/null 2>&1 || python=python3
if [ ! -x .venv/bin/python ]; then
  echo "setup: creating .venv with $("$python" --version)"
  "$python" -m venv .venv
fi
.venv/bin/python -m pip install -q --upgrade pip
# Build tools first: the package builds without isolation against these.
.venv/bin/pip install -q -r requirements/build.txt
echo "setup: installing catmanip and its pinned dependencies (C++ build included)"
.venv/bin/pip install -q --no-build-isolation -e ".[dev,bench]"
.venv/bin/pip check
.venv/bin/python -c "import catmanip.perception, pinocchio, placo, coal, ompl, toppra, meshcat, mujoco, torch" 
echo "setup: done (.venv ready; catmanip $(.venv/bin/python -c 'import catmanip; print(catmanip.__version__)'))"
