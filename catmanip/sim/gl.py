# SPDX-License-Identifier: BSD-3-Clause
"""MuJoCo's OpenGL back-end and the one place that imports ``mujoco``.

MuJoCo picks its OpenGL platform from the environment variable ``MUJOCO_GL`` when it is first imported
(``egl`` or ``osmesa`` render offscreen without a display, ``glfw`` needs one). :func:`select_gl_backend`
chooses a headless one that works on this machine and sets the variable; the rest of :mod:`catmanip.sim`
imports ``mujoco`` only through :func:`import_mujoco`, lazily, so that the choice can be made first.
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
    """Chooses MuJoCo's OpenGL platform and puts it into ``os.environ["MUJOCO_GL"]``.

    A value already in ``MUJOCO_GL`` is kept as it is (and not checked). Otherwise ``"egl"`` and then
    ``"osmesa"`` are probed, each in a subprocess that creates an offscreen context, and the first that
    works is set. Call this before anything imports ``mujoco``: MuJoCo reads the variable only on its first
    import. Once set, the variable is the answer: a second call returns it without probing again.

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
    """The ``mujoco`` module, imported after the GL backend has been chosen (:func:`select_gl_backend`).

    Returns:
        The ``mujoco`` package.

    Raises:
        RendererError: see :func:`select_gl_backend` (only on the first import).
    """
    if "mujoco" not in sys.modules:
        select_gl_backend()
    import mujoco

    return mujoco
