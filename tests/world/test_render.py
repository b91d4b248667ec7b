"""Several renderers in one process (scenes, keyframes, an env, cached generators): freeing one never
breaks another. GL object names are per context, so a renderer freed while another's context was current
deleted that one's framebuffer, and its images froze (scene placement then failed on pixel counts)."""

from __future__ import annotations

import mujoco
import numpy as np

from shopvrb2.render import SceneRenderer
from shopvrb2.world.assembly import build_world
from shopvrb2.world.staging import StagedObject, stage


def _can_pixels(renderer, world, data, slot, x):
    stage(world, data, [StagedObject(slot, "metal", "red", 0.1, (x, 0.0, 0.0005), 0.0)])
    mujoco.mj_forward(world.model, data)
    return renderer.instances_of(renderer.geom_ids(data)) == slot


def test_freeing_one_renderer_leaves_the_others_drawing():
    world = build_world("shop-vrb2", width=160, height=120)
    data, slot = world.new_data(), world.slots_by_variant[("soda_can", "medium-sized")][0]
    other = SceneRenderer(world, 160, 120)
    keep = SceneRenderer(world, 160, 120)
    near, far = _can_pixels(keep, world, data, slot, 0.4), _can_pixels(keep, world, data, slot, 0.6)
    assert min(near.sum(), far.sum()) > 20 and (near != far).any(), "the can is in view, in two places"
    other.close()  # while keep's context is the current one
    np.testing.assert_array_equal(_can_pixels(keep, world, data, slot, 0.4), near)
    np.testing.assert_array_equal(_can_pixels(keep, world, data, slot, 0.6), far)
    keep.close()
