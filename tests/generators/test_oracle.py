"""The oracle's put-down decision: a carried object that touches nothing is lowered, not dropped, even where
its bottom is within a centimetre of the top of the box under it (a tray's walls, not its floor)."""

import numpy as np

from shopvrb2.generators import oracle
from shopvrb2.records import Action
from shopvrb2.sim.layouts import hand_built_scene
from shopvrb2.sim.primitives import execute
from shopvrb2.sim.simulation import Simulation
from shopvrb2.world.assembly import build_world


def test_a_bowl_held_over_a_trays_walls_is_lowered_not_dropped():
    sim = Simulation(build_world("shop-vrb2"))
    sim.reset(hand_built_scene([dict(model="baking_tray2", material="metal", weight_g=420.0, xy=(0.5, -0.12)),
                                dict(model="bowl1", material="glass", weight_g=200.0, xy=(0.5, -0.12), z=0.006)]), 0)
    for primitive in ("move", "approach", "close_gripper", "lift"):
        assert execute(sim, Action(primitive=primitive, target=1)).success
    wall_top = sim.aabb(0)[1][2]
    eef = sim.robot.eef_pose()[0]
    sim.robot.move_to(eef - np.array([0.0, 0.0, sim.aabb(1)[0][2] - wall_top - 0.006]), None, budget=150,
                      speed=sim.robot.limits.slow_speed)
    lo = sim.aabb(1)[0]
    assert sim.held_object() == 1 and 0.0 < lo[2] - wall_top < 0.01, "held just over the walls' top"
    assert not sim.contacts_of(1) - {oracle.FINGER_1, oracle.FINGER_2, oracle.ROBOT}, "touching nothing"
    assert oracle._move_to(sim, "left", [1], 1).primitive == "lower"


def test_a_rim_held_bowl_hangs_level_and_is_put_down_wholly_on_its_half():
    """A 130 g bowl held by its rim hung 35 degrees tilted before the pads resisted rolling; put down 1 cm
    inside the left half by the box it hung in, it righted itself 2 cm over the middle line, and the oracle
    put it there again until its budget ran out (``remove`` 400005 of seed 431856031, +stiffness). The spot
    is planned with the footprint it stands on once let go of, and the bowl now hangs level, so that
    footprint is the box it hangs in."""
    from shopvrb2.generators.config import SceneSettings
    from shopvrb2.generators.demonstrations import demonstrate
    from shopvrb2.generators.scenes import SceneGenerator
    from shopvrb2.generators.templates import builtin_templates
    from shopvrb2.sim.checks import tilt_deg, wholly_on_side
    from shopvrb2.sim.primitives import free_spot, upright_footprint

    generator = SceneGenerator("shop-vrb2", SceneSettings())
    templates = builtin_templates(("stiffness",))
    family = next(i for i, t in enumerate(templates) if t.family == "remove")
    scene = generator.make(family * 100_000 + 5, 431856031, "train", templates[family])
    sim = Simulation(generator.world)
    demo = demonstrate(sim, scene, 431856031 * 1_000_003 + family * 100_000 + 5)
    assert demo.success, f"{demo.outcome} {demo.reason}"
    assert demo.primitives <= 8, "put down once"
    bowl = next(i for i, o in enumerate(scene.objects) if o.model == "bowl2" and o.position[1] > 0)
    assert wholly_on_side(sim, bowl, "left")
    sim.reset(scene, 0)  # the same carry, stopped before the put-down
    for primitive in ("move", "approach", "close_gripper", "lift"):
        assert execute(sim, Action(primitive=primitive, target=bowl)).success
    assert tilt_deg(sim.pose(bowl)[1]) < 2, "the pads' rolling friction keeps it level in the grasp"
    offset = sim.pose(bowl)[0][:2] - sim.robot.eef_pose()[0][:2]
    spot = free_spot(sim, "left", bowl, offset)
    below, above = upright_footprint(sim, bowl)
    assert spot[1] + above[1] < 0, "standing, its footprint is wholly on the left half"
    lo, hi = sim.aabb(bowl)
    origin = sim.pose(bowl)[0][:2]
    assert np.allclose([*below, *above], [*(lo[:2] - origin), *(hi[:2] - origin)], atol=0.005), \
        "hanging level, it stands where it hangs"
