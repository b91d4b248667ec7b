"""Process-wide runtime set-up done once at import: headless GL and a quiet robosuite."""

from __future__ import annotations

import os
import sys
import types


def configure_runtime() -> None:
    """Pick a headless GL backend when there is no display, and silence robosuite's start-up logging.

    Runs before mujoco or robosuite is imported. A user's own ``MUJOCO_GL`` always wins. robosuite reads an
    optional ``robosuite.macros_private`` module at import; registering an in-memory one keeps its warnings
    quiet without writing into site-packages.
    """
    if sys.platform.startswith("linux") and not os.environ.get("DISPLAY"):
        os.environ.setdefault("MUJOCO_GL", "egl")
    if os.environ.get("MUJOCO_GL") in ("egl", "osmesa"):
        os.environ.setdefault("PYOPENGL_PLATFORM", os.environ["MUJOCO_GL"])
    if "robosuite.macros_private" not in sys.modules:
        macros = types.ModuleType("robosuite.macros_private")
        macros.CONSOLE_LOGGING_LEVEL = "ERROR"
        macros.FILE_LOGGING_LEVEL = None
        sys.modules["robosuite.macros_private"] = macros
