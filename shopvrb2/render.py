"""MuJoCo offscreen rendering of keyframes: RGB and metric depth in one pass, instance ids in a second.

One :class:`SceneRenderer` owns a GL context and a ``MjrContext`` (uploading the Panda meshes costs about
0.5 s), so it is built once per process and reused for every scene of the pooled world. Headless machines
use EGL (set up at ``import shopvrb2``); OSMesa works too with ``MUJOCO_GL=osmesa``.
"""

from __future__ import annotations

import atexit
import os
import weakref

import mujoco
import numpy as np

from shopvrb2.errors import RenderError
from shopvrb2.world.assembly import BACKDROP_GROUP, VISUAL_GROUP, World

NEAR_M, FAR_M = 0.05, 10.0


def _gl_context_class():
    """The GL context class of the backend in ``MUJOCO_GL``, even if mujoco was imported before shopvrb2
    (mujoco binds ``mujoco.GLContext`` at its own import, when the variable may not have been set yet)."""
    backend = os.environ.get("MUJOCO_GL", "")
    if backend == "egl":
        from mujoco.egl import GLContext
    elif backend == "osmesa":
        from mujoco.osmesa import GLContext
    else:
        GLContext = mujoco.GLContext
    return GLContext


def _free(context: mujoco.MjrContext, gl: mujoco.GLContext) -> None:
    # GL object names are per context: freeing in whichever context is current would delete another
    # renderer's framebuffer and textures (its next segmentation pass then reads nothing)
    gl.make_current()
    context.free()
    gl.free()


class SceneRenderer:
    """Renders a world's scene camera. Use as a context manager, or call :meth:`close`.

    >>> with SceneRenderer(world, 640, 480) as renderer:          # doctest: +SKIP
    ...     rgb, depth = renderer.rgb_depth(data)
    """

    def __init__(self, world: World, width: int = 640, height: int = 480, shadows: bool = True) -> None:
        model = world.model
        if width > model.vis.global_.offwidth or height > model.vis.global_.offheight:
            raise RenderError(
                f"image {width}x{height} is larger than the offscreen buffer "
                f"{model.vis.global_.offwidth}x{model.vis.global_.offheight}; build the world with "
                f"width={width}, height={height}"
            )
        self.world, self.width, self.height = world, width, height
        try:
            self._gl = _gl_context_class()(width, height)
            self._gl.make_current()
        except Exception as exc:  # mujoco raises plain errors for a missing GL platform
            backend = os.environ.get("MUJOCO_GL", "<unset>")
            raise RenderError(
                f"cannot create an offscreen GL context with MUJOCO_GL={backend} ({exc}); on Debian/Ubuntu run "
                "'apt-get install -y libegl1 libegl-mesa0 libgl1-mesa-dri' (EGL) or 'libosmesa6' and set MUJOCO_GL=osmesa"
            ) from None
        extent = model.stat.extent
        model.vis.map.znear, model.vis.map.zfar = NEAR_M / extent, FAR_M / extent
        self._context = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_50)
        # free GL resources before interpreter teardown (else EGL raises in __del__ at exit)
        # (registered after mujoco's EGL module, so it runs before mujoco terminates the display)
        self._finalizer = weakref.finalize(self, _free, self._context, self._gl)
        self._finalizer.atexit = False
        atexit.register(self._finalizer)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._context)
        self._scene = mujoco.MjvScene(model, maxgeom=4000)
        self._scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = shadows
        self._scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
        self._option, self._segment_option = mujoco.MjvOption(), mujoco.MjvOption()
        for option, groups in ((self._option, (VISUAL_GROUP, BACKDROP_GROUP)), (self._segment_option, (VISUAL_GROUP,))):
            option.geomgroup[:] = 0
            option.geomgroup[list(groups)] = 1
            option.sitegroup[:] = 0
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._camera.fixedcamid = world.camera
        self._viewport = mujoco.MjrRect(0, 0, width, height)
        self._rgb = np.empty((height, width, 3), dtype=np.uint8)
        self._depth = np.empty((height, width), dtype=np.float32)

    def __enter__(self) -> SceneRenderer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Free the GL resources now (otherwise they are freed at garbage collection or exit)."""
        self._finalizer()

    def _draw(self, data: mujoco.MjData, segment: bool) -> None:
        # several renderers may live in one process (scenes, keyframes, an env): draw into our own context
        self._gl.make_current()
        self._scene.flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = segment
        self._scene.flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = segment
        mujoco.mjv_updateScene(self.world.model, data, self._segment_option if segment else self._option, None,
                               self._camera, mujoco.mjtCatBit.mjCAT_ALL, self._scene)
        mujoco.mjr_render(self._viewport, self._scene, self._context)

    def rgb_depth(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """RGB (H, W, 3) uint8 and depth along the optical axis in metres (H, W) float32, 0 where nothing is hit."""
        self._draw(data, segment=False)
        mujoco.mjr_readPixels(self._rgb, self._depth, self._viewport, self._context)
        near, far = NEAR_M, FAR_M
        depth = near / (1.0 - self._depth * (1.0 - near / far))
        depth[self._depth >= 1.0] = 0.0
        return self._rgb[::-1].copy(), depth[::-1].copy()

    def geom_ids(self, data: mujoco.MjData) -> np.ndarray:
        """Per-pixel id (H, W) int32 of the visible object, robot or table geom; -1 for the background (the
        floor and walls are not drawn in this pass: they never hide an object) and non-geom elements."""
        self._draw(data, segment=True)
        mujoco.mjr_readPixels(self._rgb, None, self._viewport, self._context)
        rgb = self._rgb[::-1].astype(np.int32)
        segid = rgb[..., 0] + (rgb[..., 1] << 8) + (rgb[..., 2] << 16)  # segid + 1; 0 = background
        lookup = np.full(self._scene.ngeom + 1, -1, dtype=np.int32)
        for i in range(self._scene.ngeom):
            geom = self._scene.geoms[i]
            if geom.segid >= 0 and geom.objtype == mujoco.mjtObj.mjOBJ_GEOM:
                lookup[geom.segid + 1] = geom.objid
        segid[segid > self._scene.ngeom] = 0
        return lookup[segid]

    def instances_of(self, geoms: np.ndarray) -> np.ndarray:
        """Map a :meth:`geom_ids` image to pooled slot indices (H, W) int32; -1 where no catalog object is."""
        return np.where(geoms >= 0, self.world.geom_instance[np.maximum(geoms, 0)], -1)
