# SPDX-License-Identifier: BSD-3-Clause
"""The simulated world: procedural object families (:mod:`catmanip.sim.objects`), user meshes
(:mod:`catmanip.sim.meshio`), the MuJoCo world and its RGB-D renderer (:mod:`catmanip.sim.world`), the depth
noise model (:mod:`catmanip.sim.noise`), and batch generation of demonstrations and test scenes
(:mod:`catmanip.sim.generate`). Submodules are imported on demand: MuJoCo loads only with the world."""
