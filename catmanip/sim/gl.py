# SPDX-License-Identifier: BSD-3-Clause
"""MuJoCo's OpenGL back-end, chosen by one explicit set-up call, and the one place that imports ``mujoco``.

MuJoCo picks its OpenGL platform from the environment variable ``MUJOCO_GL`` when it is first imported
(``egl`` or ``osmesa`` render offscreen without a display, ``glfw`` needs one). catmanip never sets it on
its own: importing :mod:`catmanip.sim` or building a :class:`~catmanip.sim.world.World` leaves the
environment as it is. A program that renders calls :func:`select_gl_backend` once, before anything imports
``mujoco`` (the ``catmanip`` command, the tests' ``conftest.py``, the examples and the benchmarks do)::

    from catmanip.sim.gl import select_gl_backend

    select_gl_backend()  # sets MUJOCO_GL to a headless back-end that works here, e.g. "egl"

The physics alone needs no GL. The rest of :mod:`catmanip.sim` imports ``mujoco`` only through
:func:`import_mujoco`, lazily, so that the set-up call can come first; a render without a working back-end
raises :class:`~catmanip.exceptions.RendererError` naming this call.
"""

from __future__ import annotations

import logging
import os
import subprocess
import sys
from types import ModuleType

from catmanip.exceptions import RendererError

__all__ = ["import_mujoco", "select_gl_backend"]

_LOG = logging.getLogger(__name__)

#: The headless backends tried in order, with the Debian packages each needs.
_BACKENDS: tuple[tuple[str, str], ...] = (("egl", "libegl1 libgl1-mesa-dri"), ("osmesa", "libosmesa6"))

_PROBE_CODE = """
import mujoco
xml = '<mujoco><visual><global offwidth="8" offheight="8"/></visual><worldbody><geom size="1"/></worldbody></mujoco>'
model = mujoco.MjModel.from_xml_string(xml)
ctx = mujoco.GLContext(8, 8)
ctx.make_current()
con = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_100)
con.free()
ctx.free()
"""


def _probe_backend(name: str, timeout: float = 60.0) -> tuple[bool, str]:
    """Creates a GL context and a MuJoCo render context with ``MUJOCO_GL=name`` in a subprocess."""
    env = dict(os.environ, MUJOCO_GL=name)
    env.pop("PYOPENGL_PLATFORM", None)
    try:
        proc = subprocess.run(
            [sys.executable, "-c", _PROBE_CODE],
            env=env,
            capture_output=True,
            text=True,
            timeout=timeout,
            check=False,
        )
    except (OSError, subprocess.TimeoutExpired) as err:
        return False, str(err)
    if proc.returncode == 0:
        return True, ""
    lines = [line for line in proc.stderr.strip().splitlines() if line.strip()]
    return False, lines[-1] if lines else f"exit status {proc.returncode}"


def select_gl_backend() -> str:
    """Rendering's set-up call: chooses MuJoCo's OpenGL platform, puts it into ``os.environ["MUJOCO_GL"]``.

    A value already in ``MUJOCO_GL`` is kept as it is (and not checked). Otherwise ``"egl"`` and then
    ``"osmesa"`` are probed, each in a subprocess that creates an offscreen context, and the first that
    works is set: this is the only place where catmanip writes to the environment, and only when called.
    Call it once, before anything imports ``mujoco``: MuJoCo reads the variable only on its first import.
    Once set, the variable is the answer: a second call returns it without probing again.

    Returns:
        The backend name, e.g. ``"egl"``.

    Raises:
        RendererError: no backend works (the message names the values tried, why each failed and the
            Debian packages to install), or ``mujoco`` was already imported without ``MUJOCO_GL`` on a
            machine without a display.
    """
    current = os.environ.get("MUJOCO_GL", "").strip()
    if current:
        return current
    if "mujoco" in sys.modules:
        if os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"):
            return "glfw"
        raise RendererError(
            "mujoco was imported before MUJOCO_GL was set, so it cannot use a headless GL backend any more; "
            "call catmanip.sim.gl.select_gl_backend() (or set MUJOCO_GL=egl / osmesa) before importing mujoco"
        )
    failures = []
    for name, packages in _BACKENDS:
        ok, why = _probe_backend(name)
        if ok:
            os.environ["MUJOCO_GL"] = name
            _LOG.info("MuJoCo GL backend: %s", name)
            return name
        failures.append(f"MUJOCO_GL={name} failed ({why}); it needs the Debian packages: {packages}")
    raise RendererError(
        "no headless OpenGL backend works for MuJoCo's renderer; tried "
        + "; ".join(failures)
        + ". Install one of them (apt-get install libegl1 libgl1-mesa-dri, or libosmesa6) or set MUJOCO_GL."
    )


def import_mujoco() -> ModuleType:
    """The ``mujoco`` module, imported on first use; the environment is left as it is.

    Without a prior :func:`select_gl_backend` (or ``MUJOCO_GL`` set by the caller) MuJoCo falls back to
    ``glfw``: the physics works, offscreen rendering needs a display.

    Returns:
        The ``mujoco`` package.
    """
    import mujoco

    return mujoco
