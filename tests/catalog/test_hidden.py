"""The hidden-property model: appearance does not decide weight or stiffness, and MuJoCo simulates the
drawn mass, centre of mass and inertia (a container's fill sits at its bottom)."""

import numpy as np
import pytest

from shopvrb2.catalog import get_object_set
from shopvrb2.catalog.hidden import FILL_HEIGHT, WEIGHT_FACTORS, draw_hidden, mass_properties
from shopvrb2.sim.layouts import hand_built_scene
from shopvrb2.sim.simulation import Simulation
from shopvrb2.world.assembly import build_world


def test_every_catalog_object_has_a_physical_cause():
    causes = {spec.key: spec.hidden_cause for name in ("shop-vrb2", "ycb-vrb") for spec in get_object_set(name).objects}
    assert causes["soda_can"] == causes["thermos1"] == causes["food_box1"] == causes["005_tomato_soup_can"] == "contents"
    assert causes["mug1"] == causes["glass5"] == causes["baking_tray1"] == causes["024_bowl"] == "wall"
    assert causes["chopping_board1"] == causes["chopping_board3"] == "density"


def test_two_identical_looking_objects_differ_widely():
    rng = np.random.default_rng(0)
    weights = [draw_hidden("contents", 200.0, 4e4, rng).weight_g for _ in range(400)]
    lo, hi = WEIGHT_FACTORS["contents"]
    assert min(weights) < 200 * (lo + 0.1) and max(weights) > 200 * (hi - 0.1)
    stiffness = [draw_hidden("wall", 100.0, 6e3, rng).stiffness for _ in range(400)]
    assert max(stiffness) / min(stiffness) > 5  # soft and firm variants of one plastic


def test_a_fill_lowers_the_centre_of_mass_and_keeps_the_inertia_physical():
    base_inertia, base_com = np.array([2e-4, 2e-4, 1e-4]), np.array([0.0, 0.0, 0.06])
    com, inertia, quat = mass_properties(0.3, 0.25, 0.02, 0.1, base_com, base_inertia, np.array([1.0, 0, 0, 0]),
                                         (0.066, 0.066, 0.12), round_body=True)
    fill_com = 0.25 * FILL_HEIGHT * 0.12 / 2
    assert com[2] == pytest.approx((0.02 * 0.06 + 0.28 * fill_com) / 0.3)
    assert np.all(inertia > 0) and inertia[0] + inertia[1] >= inertia[2] - 1e-12  # triangle inequality
    empty = mass_properties(0.3, 0.0, 0.02, 0.1, base_com, base_inertia, np.array([1.0, 0, 0, 0]), (0.066, 0.066, 0.12), True)
    assert np.allclose(empty[0], base_com) and np.allclose(empty[1], base_inertia * 3)


def test_mujoco_simulates_the_fill_and_the_pooled_body_is_restored():
    world = build_world("shop-vrb2")
    sim = Simulation(world)
    scene = hand_built_scene([dict(model="soda_can", material="metal", weight_g=200.0, xy=(0.5, 0.1), fill=0.5)])
    sim.reset(scene, 0)
    body = sim.world.slots[sim.slots[0]].body
    slot = sim.world.slots[sim.slots[0]]
    assert sim.model.body_mass[body] == pytest.approx(0.2)
    assert sim.model.body_ipos[body][2] < slot.base_com[2] - 0.01  # the contents sit low
    sim.reset(hand_built_scene([dict(model="soda_can", material="metal", weight_g=200.0, xy=(0.5, 0.1))]), 0)
    assert np.allclose(sim.model.body_ipos[body], slot.base_com)


@pytest.mark.parametrize("dataset", ["shop-vrb2", "ycb-vrb"])
def test_the_heaviest_variant_of_every_pickupable_object_is_lifted_and_weighed(dataset):
    from shopvrb2.records import Action
    from shopvrb2.sim.primitives import execute
    from shopvrb2.sim.sensors import weight_tolerance_g

    catalog, sim = get_object_set(dataset), Simulation(build_world(dataset))
    for spec in (s for s in catalog.objects if s.flag("pickupable")):
        grams = spec.weight_g * catalog.scale_factor(spec, spec.sizes[0]) * WEIGHT_FACTORS[spec.hidden_cause][1]
        fill = 1.0 if spec.hidden_cause == "contents" else 0.0  # full: the heaviest and the lowest centre of mass
        sim.reset(hand_built_scene([dict(model=spec.key, material=spec.material, weight_g=grams, xy=(0.5, 0.1),
                                         fill=fill)], dataset), 0)
        for primitive in ("move", "approach", "close_gripper", "lift"):
            assert execute(sim, Action(primitive=primitive, target=0)).success, (spec.key, primitive)
        assert abs(execute(sim, Action(primitive="weigh", target=0)).value - grams) <= weight_tolerance_g(grams), spec.key
