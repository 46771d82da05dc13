"""Test-session setup: headless rendering must be chosen before MuJoCo is imported."""

from __future__ import annotations

import ctypes.util
import os

if "MUJOCO_GL" not in os.environ:
    # EGL (Mesa llvmpipe) renders headless; OSMesa is the fallback where libEGL is missing.
    os.environ["MUJOCO_GL"] = "egl" if ctypes.util.find_library("EGL") else "osmesa"
    if os.environ["MUJOCO_GL"] == "osmesa":
        os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")
