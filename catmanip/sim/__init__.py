# SPDX-License-Identifier: BSD-3-Clause
"""The simulated world: procedural object families (:mod:`catmanip.sim.families`, built from
:mod:`catmanip.sim.primitives`, sampled by :mod:`catmanip.sim.sampling` from :mod:`catmanip.sim.ranges`), user
meshes (:mod:`catmanip.sim.meshio`), the MuJoCo world (:mod:`catmanip.sim.world`) with its MJCF writer
(:mod:`catmanip.sim.mjcf`), RGB-D renderer (:mod:`catmanip.sim.render`) and GL back-end
(:mod:`catmanip.sim.gl`), the scene layout (:mod:`catmanip.sim.layout`), the depth noise model
(:mod:`catmanip.sim.noise`), batch generation of demonstrations and test scenes (:mod:`catmanip.sim.generate`)
and the execution of robot trajectories (:mod:`catmanip.sim.execute`, :mod:`catmanip.sim.run_plan`).
Submodules are imported on demand: MuJoCo loads only with the world. Importing them or building a world never
changes the process environment; a program that renders calls :func:`catmanip.sim.gl.select_gl_backend` once,
before anything imports mujoco."""
