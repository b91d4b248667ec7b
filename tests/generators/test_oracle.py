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
