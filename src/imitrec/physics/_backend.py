"""Importing MuJoCo with an offscreen OpenGL backend chosen for a headless CPU machine.

MuJoCo reads ``MUJOCO_GL`` once, when it is first imported.  Unless the user set
it, :func:`import_mujoco` picks ``osmesa`` (Mesa's software renderer, package
``libosmesa6`` on Debian) when its library is installed, else ``egl``, else
MuJoCo's default (GLFW, which needs a display).  Simulation never needs OpenGL;
only :mod:`._render` does.
"""

from __future__ import annotations

import ctypes.util
import os


def choose_gl() -> str | None:
    """The ``MUJOCO_GL`` value to use: the user's, else ``osmesa``/``egl`` if installed."""
    if os.environ.get("MUJOCO_GL"):
        return os.environ["MUJOCO_GL"]
    if ctypes.util.find_library("OSMesa"):
        return "osmesa"
    if ctypes.util.find_library("EGL"):
        return "egl"
    return None


def configure_gl() -> None:
    """Set ``MUJOCO_GL`` (and ``PYOPENGL_PLATFORM``) to :func:`choose_gl` if unset.

    Effective only before MuJoCo's first import; call it first if you import
    ``mujoco`` yourself and want the offscreen backend.
    """
    import sys

    if "mujoco" in sys.modules or os.environ.get("MUJOCO_GL"):
        return
    gl = choose_gl()
    if gl:
        os.environ["MUJOCO_GL"] = gl
        os.environ.setdefault("PYOPENGL_PLATFORM", gl)


def import_mujoco():
    """``import mujoco`` after :func:`configure_gl`.

    Raises
    ------
    ModuleNotFoundError
        With the install hint, if MuJoCo is not installed.
    """
    configure_gl()
    try:
        import mujoco
    except ModuleNotFoundError as error:
        if error.name != "mujoco":
            raise
        raise ModuleNotFoundError(
            "imitrec's physics needs MuJoCo: pip install 'imitrec[sim]'", name="mujoco"
        ) from None
    return mujoco
