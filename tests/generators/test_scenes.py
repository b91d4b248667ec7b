"""Every generated scene keeps the placement, visibility, weight and mask rules (real MuJoCo + EGL)."""

import math

import numpy as np
import pytest
from pycocotools import mask as mask_utils

from shopvrb2.catalog import get_object_set
from shopvrb2.generators.config import SceneSettings
from shopvrb2.generators.sampling import footprint, rectangles_overlap
from shopvrb2.generators.scenes import SceneGenerator, scene_rng
from shopvrb2.world.staging import StagedObject, stage

SETTINGS = SceneSettings()



@pytest.fixture(scope="module")
def generator():
    gen = SceneGenerator("shop-vrb2", SETTINGS)
    yield gen
    gen.close()


def test_objects_are_on_the_table_in_the_placement_region_and_settled(small_scenes):
    for scene in small_scenes:
        assert SETTINGS.min_objects <= len(scene.objects) <= SETTINGS.max_objects
        for o in scene.objects:
            x, y, z = o.position
            assert 0.29 <= x <= 0.71 and -0.31 <= y <= 0.31, (scene.scene_id, o.position)
            assert abs(z) < 0.003, "objects rest on the table top (z = 0)"
            w, _, _, qz = o.orientation
            assert math.hypot(w, qz) == pytest.approx(1.0, abs=1e-3), "upright: rotation about z only"


def test_footprints_are_apart_by_the_margin(small_scenes, generator):
    world = generator.world
    for scene in small_scenes:
        rects = []
        for o in scene.objects:
            slot = world.slots_by_variant[(o.model, o.size)][0]
            verts = world.slots[slot].vertices
            rects.append(footprint(verts.min(0), verts.max(0), o.position[0], o.position[1], math.radians(o.yaw_deg),
                                   SETTINGS.margin / 2 - 0.005))  # 5 mm of settling slack
        for i in range(len(rects)):
            for j in range(i + 1, len(rects)):
                assert not rectangles_overlap(rects[i], rects[j]), (scene.scene_id, i, j)


def test_both_table_halves_are_populated(small_scenes):
    for scene in small_scenes:
        ys = [o.position[1] for o in scene.objects]
        assert min(ys) < 0 < max(ys), scene.scene_id


def test_weights_follow_the_hidden_model_and_two_tolerances_apart(small_dataset):
    from shopvrb2.catalog.hidden import WEIGHT_FACTORS, weight_from_fill
    from shopvrb2.io.dataset import load_episodes
    from shopvrb2.sim.sensors import weight_tolerance_g

    shop = get_object_set("shop-vrb2")
    for scene in [s for split in ("train", "val", "test") for s in load_episodes(small_dataset, split, images=False)]:
        weights = [o.weight_g for o in scene.objects]
        for o in scene.objects:
            spec = shop.by_key[o.model]
            lo, hi = WEIGHT_FACTORS[spec.hidden_cause]
            nominal = spec.weight_g * o.scale_factor
            assert lo - 1e-3 <= o.weight_g / nominal <= hi + 1e-3, (scene.scene_id, o.model)
            if spec.hidden_cause == "contents":  # the weight is the shell plus the hidden fill
                assert o.weight_g == pytest.approx(weight_from_fill(nominal, o.fill), abs=0.2)
            else:
                assert o.fill == 0.0
        for i, a in enumerate(weights):
            for b in weights[i + 1:]:
                assert abs(a - b) >= weight_tolerance_g(a) + weight_tolerance_g(b) - 1e-9, scene.scene_id


def test_the_muble_profile_keeps_the_original_rule(generator):
    from shopvrb2.generators.sampling import sample_hidden_properties, sample_objects

    muble = SceneSettings(weight_profile="muble")
    rng = np.random.default_rng(5)
    shop = get_object_set("shop-vrb2")
    for _ in range(20):
        draws = sample_hidden_properties(sample_objects(shop, generator.world, 5, rng), muble, rng)
        if draws is None:
            continue
        for d in draws:
            assert abs(d.weight_g / (d.spec.weight_g * d.scale_factor) - 1) <= muble.weight_jitter + 1e-3 and d.fill == 0


def test_every_object_is_visible_and_its_mask_is_its_visible_pixels(small_scenes, generator):
    world, data = generator.world, generator.data
    for scene in small_scenes[:4]:
        staged = []
        for o in scene.objects:
            copies = world.slots_by_variant[(o.model, o.size)]
            slot = copies[sum(1 for p in scene.objects[: o.index] if (p.model, p.size) == (o.model, o.size))]
            staged.append((o, slot))
        stage(world, data, [StagedObject(s, o.material, o.colour, o.weight_g / 1000, o.position, math.radians(o.yaw_deg))
                            for o, s in staged])
        instance = generator.renderer.instances_of(generator.renderer.geom_ids(data))
        for o, slot in staged:
            mask = mask_utils.decode({"size": list(o.mask.size), "counts": o.mask.counts}).astype(bool)
            assert mask.sum() == o.visible_pixels >= SETTINGS.min_pixels
            expected = instance == slot
            assert (mask & expected).sum() / max(mask.sum(), 1) > 0.97, (scene.scene_id, o.index)
            u, v, depth = o.pixel_coords
            assert 0 <= u < scene.camera.width and 0 <= v < scene.camera.height and depth > 0


def test_images_have_the_requested_size_and_depth_is_metric(small_scenes):
    import cv2

    scene = small_scenes[0]
    rgb = cv2.imdecode(np.frombuffer(scene.image.bytes, np.uint8), cv2.IMREAD_COLOR)
    depth = cv2.imdecode(np.frombuffer(scene.depth.bytes, np.uint8), cv2.IMREAD_UNCHANGED)
    assert rgb.shape == (480, 640, 3) and depth.dtype == np.uint16
    o = scene.objects[0]
    u, v, d = (int(o.pixel_coords[0]), int(o.pixel_coords[1]), o.pixel_coords[2])
    assert 0.5 < d < 2.5
    assert abs(depth[v, u] / 1000.0 - d) < 0.15  # the depth image agrees with the projected object centre
    assert scene.table_mask.counts and scene.robot_mask.counts


def test_relationships_agree_with_the_directions(small_scenes):
    scene = small_scenes[0]
    for i, others in enumerate(scene.relationships.left):
        for j in others:
            assert scene.objects[j].position[1] < scene.objects[i].position[1] + 0.02
    assert scene.directions.left[1] < -0.99  # left is -y as seen from the camera


def test_the_same_index_and_seed_give_the_same_scene(generator):
    a = generator.make(3, seed=11, split="train")
    generator.make(4, seed=11, split="train")  # another scene in between must not matter
    b = generator.make(3, seed=11, split="train")
    assert a == b


def test_scene_rng_depends_only_on_seed_index_and_attempt():
    assert scene_rng(1, 2, 0).random() == scene_rng(1, 2, 0).random() != scene_rng(1, 3, 0).random()


def test_ycb_vrb_poses_every_family_at_mubles_resolution():
    from shopvrb2.generators.templates import builtin_templates

    gen = SceneGenerator("ycb-vrb", SceneSettings(width=848, height=480))
    try:
        scenes = [gen.make(i, seed=0, split="test", template=t) for i, t in enumerate(builtin_templates())]
    finally:
        gen.close()
    assert [s.family for s in scenes] == [t.family for t in builtin_templates()]
    assert scenes[0].camera.width == 848 and scenes[0].objects[0].mask.size == (480, 848)
    assert all({o.model for o in s.objects} <= set(get_object_set("ycb-vrb").by_key) for s in scenes)
