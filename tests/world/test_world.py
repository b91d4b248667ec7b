"""The pooled world: staging, masses from weights, hollow objects behaving hollow, parked bodies inert."""

import mujoco
import numpy as np
import pytest

from shopvrb2.world.assembly import build_scene_world, build_world
from shopvrb2.world.staging import StagedObject, object_pose, settle, stage, world_aabb


@pytest.fixture(scope="module")
def world():
    return build_world("shop-vrb2")


def _slot(world, key, size="medium-sized", copy=0):
    return world.slots_by_variant[(key, size)][copy]


def test_world_frame_puts_the_table_top_at_zero_and_the_robot_at_the_origin(world):
    data = world.new_data()
    mujoco.mj_forward(world.model, data)
    table = world.model.geom("table_collision")
    assert data.geom_xpos[table.id][2] + table.size[2] == pytest.approx(0.0, abs=1e-9)
    assert np.allclose(data.body("robot0_link0").xpos, 0.0)


def test_mass_comes_from_the_weight_and_inertia_scales_with_it(world):
    data = world.new_data()
    slot = _slot(world, "soda_can")
    stage(world, data, [StagedObject(slot, "metal", "red", 0.123, (0.5, 0.0, 0.0005), 0.0)])
    body = world.slots[slot].body
    assert world.model.body_mass[body] == pytest.approx(0.123)
    ratio = world.model.body_inertia[body] / world.slots[slot].base_inertia
    assert np.allclose(ratio, 0.123 / world.slots[slot].base_mass)


def test_a_glass_dropped_into_a_bowl_settles_below_the_rim(world):
    data = world.new_data()
    bowl, glass = _slot(world, "bowl2"), _slot(world, "glass3", "small")
    stage(world, data, [StagedObject(bowl, "ceramic", "white", 0.18, (0.5, 0.0, 0.0005), 0.0),
                        StagedObject(glass, "glass", "transparent", 0.05, (0.5, 0.0, 0.07), 0.0)])  # released 1 cm above the rim
    settle(world, data, 1.5)
    rim = world_aabb(world, data, bowl)[1][2]
    glass_bottom = object_pose(world, data, glass)[0][2]
    assert glass_bottom < rim - 0.03, (glass_bottom, rim)
    assert glass_bottom > 0.0  # resting on the bowl's floor, not the table


def test_a_mug_on_a_plate_rests_on_the_plate_floor_not_its_hull(world):
    data = world.new_data()
    plate, mug = _slot(world, "plate1"), _slot(world, "mug2")
    stage(world, data, [StagedObject(plate, "ceramic", "white", 0.28, (0.5, 0.1, 0.0005), 0.0),
                        StagedObject(mug, "ceramic", "black", 0.1, (0.5, 0.1, 0.04), 0.0)])
    settle(world, data, 1.5)
    mug_bottom = object_pose(world, data, mug)[0][2]
    plate_top = world_aabb(world, data, plate)[1][2]
    assert 0.003 < mug_bottom < plate_top - 0.01, (mug_bottom, plate_top)


def test_parked_bodies_stay_put_and_have_no_contacts(world):
    data = world.new_data()
    stage(world, data, [StagedObject(_slot(world, "soda_can"), "metal", "red", 0.12, (0.5, 0.0, 0.0005), 0.0)])
    parked = _slot(world, "bowl1")
    before = object_pose(world, data, parked)[0]
    settle(world, data, 0.5)
    assert np.allclose(object_pose(world, data, parked)[0], before, atol=1e-6)
    contact_bodies = {world.model.geom_bodyid[g] for c in data.contact[: data.ncon] for g in (c.geom1, c.geom2)}
    assert world.slots[parked].body not in contact_bodies


def test_staging_is_exactly_repeatable(world):
    data = world.new_data()
    objs = [StagedObject(_slot(world, "mug1"), "ceramic", "blue", 0.08, (0.45, -0.1, 0.0005), 0.7),
            StagedObject(_slot(world, "bowl3"), "plastic", "cyan", 0.19, (0.6, 0.15, 0.0005), 0.2)]
    states = []
    for _ in range(2):
        stage(world, data, objs)
        settle(world, data, 0.3)
        states.append(data.qpos.copy())
    assert np.array_equal(states[0], states[1])


@pytest.mark.parametrize("key", ["bowl2", "plate1", "wine_glass1"])
def test_a_vessel_stands_on_its_foot_alone(world, key):
    data = world.new_data()
    slot = _slot(world, key)
    stage(world, data, [StagedObject(slot, "ceramic", "white", 0.3, (0.5, 0.1, 0.001), 0.4)])
    assert settle(world, data, 1.0)
    geoms = set(world.slots[slot].collision_geoms.tolist())
    table = world.model.geom("table_collision").id
    touching = [c for c in data.contact[: data.ncon] if {c.geom1, c.geom2} & geoms and table in (c.geom1, c.geom2)]
    feet = {c.geom1 if c.geom1 in geoms else c.geom2 for c in touching}
    assert 3 <= len(touching) <= 4 and len(feet) == 1  # one box–box patch, not one contact per wall segment
    assert world.model.geom_type[feet.pop()] == mujoco.mjtGeom.mjGEOM_BOX


def test_a_scene_world_holds_only_its_objects_and_matches_the_pool(world):
    variants = (("bowl2", "medium-sized"), ("soda_can", "medium-sized"), ("bowl2", "medium-sized"))
    scene_world = build_scene_world("shop-vrb2", variants)
    assert scene_world.model.nv == 9 + 6 * len(variants) and scene_world.slots_by_variant[variants[0]] == [0, 2]
    for slot, (key, size) in zip(scene_world.slots, variants, strict=True):
        pooled = world.slots[_slot(world, key, size)]
        assert slot.base_mass == pytest.approx(pooled.base_mass) and np.allclose(slot.base_inertia, pooled.base_inertia)
        assert len(slot.collision_geoms) == len(pooled.collision_geoms) and len(slot.visual_geoms) == 0
