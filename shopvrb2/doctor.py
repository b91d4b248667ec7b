"""``shopvrb2 doctor``: versions, the GL backend, and a real test frame, each with a fix when it fails."""

from __future__ import annotations

import os
import platform
import time
from dataclasses import dataclass
from importlib import metadata


@dataclass(frozen=True)
class Check:
    name: str
    ok: bool
    detail: str
    fix: str = ""


PINS = {"mujoco": "3.3.7", "robosuite": "1.5.2"}


def _version(package: str) -> str | None:
    try:
        return metadata.version(package)
    except metadata.PackageNotFoundError:
        return None


def version_checks() -> list[Check]:
    checks = [Check("python", True, platform.python_version())]
    for package in ("mujoco", "robosuite", "numpy", "pyarrow", "pandas", "trimesh", "pycocotools", "opencv-python-headless"):
        version = _version(package)
        pin = PINS.get(package)
        if version is None:
            checks.append(Check(package, False, "not installed", f"pip install '{package}{'==' + pin if pin else ''}'"))
        elif pin and version != pin:
            checks.append(Check(package, False, version, f"robosuite 1.5.2 needs {package}=={pin}: pip install '{package}=={pin}'"))
        else:
            checks.append(Check(package, True, version))
    numpy, pyarrow = _version("numpy") or "0", _version("pyarrow") or "0"
    if numpy.startswith("1.") and int(pyarrow.split(".")[0]) >= 26:
        checks.append(Check("pyarrow/numpy", False, f"pyarrow {pyarrow} needs numpy 2", "pip install 'pyarrow<26'"))
    return checks


def render_check(out_png: str | None = None) -> list[Check]:
    """Build the world and render one frame; reports the GL vendor and the time each step took."""
    backend = os.environ.get("MUJOCO_GL", "<unset>")
    checks = [Check("MUJOCO_GL", backend != "<unset>" or bool(os.environ.get("DISPLAY")), backend,
                    "export MUJOCO_GL=egl (headless) or run under a display")]
    try:
        from shopvrb2.render import SceneRenderer
        from shopvrb2.world.assembly import build_world

        t0 = time.perf_counter()
        world = build_world()
        t1 = time.perf_counter()
        data = world.new_data()
        import mujoco

        data.qpos[world.arm_qpos] = world.home_arm
        mujoco.mj_forward(world.model, data)
        with SceneRenderer(world) as renderer:
            from OpenGL import GL

            gl = f"{GL.glGetString(GL.GL_VENDOR).decode()} / {GL.glGetString(GL.GL_RENDERER).decode()}"
            rgb, depth = renderer.rgb_depth(data)
            t2 = time.perf_counter()
            if out_png:
                from shopvrb2.visualize import write_png

                write_png(out_png, rgb)
        lit = float(rgb.mean())
        checks.append(Check("world", True, f"compiled in {t1 - t0:.2f} s ({world.model.nbody} bodies, {world.model.ngeom} geoms)"))
        checks.append(Check("render", lit > 5 and depth.max() > 0, f"{gl}; first 640x480 frame in {t2 - t1:.2f} s"
                            + (f", written to {out_png}" if out_png else ""),
                            "the frame is black: check the GL driver (apt-get install -y libegl1 libegl-mesa0 libgl1-mesa-dri)"))
    except Exception as exc:  # report, never crash: this is the command people run when things are broken
        checks.append(Check("render", False, f"{type(exc).__name__}: {exc}".splitlines()[0],
                            "apt-get install -y libegl1 libegl-mesa0 libgl1-mesa-dri and export MUJOCO_GL=egl "
                            "(or apt-get install -y libosmesa6 and export MUJOCO_GL=osmesa)"))
    return checks
