"""The push disturbance shoves an object physically (a force through MuJoCo), it does not teleport it."""

import numpy as np

from shopvrb2.evaluator.disturb import Disturbance
from shopvrb2.sim.checks import tilt_deg
from shopvrb2.sim.layouts import hand_built_scene
from shopvrb2.sim.simulation import Simulation
from shopvrb2.world.assembly import build_world


def test_push_slides_a_tall_object_upright_over_simulated_time():
    sim = Simulation(build_world("shop-vrb2"))
    sim.reset(hand_built_scene([dict(model="thermos1", material="metal", weight_g=300.0, xy=(0.5, 0.0)),
                                dict(model="plate1", material="ceramic", weight_g=300.0, xy=(0.5, -0.22)),
                                dict(model="mug2", material="ceramic", weight_g=120.0, xy=(0.5, -0.22), z=0.012)]), 0)
    sim.robot.hold(60)
    start, steps, speeds = sim.pose(0)[0], sim.robot.physics_steps, []
    hold = sim.robot.hold

    def watched(n):  # the object travels through space with a velocity; it does not jump
        speeds.append(sim.speed(0))
        hold(n)

    sim.robot.hold = watched
    disturbance = Disturbance("push", np.random.default_rng(3), at_step=0)
    disturbance.after_primitive(sim, 1)
    del sim.robot.hold
    assert disturbance.note.startswith("object 0 pushed"), "the thermos is the only free-standing object"
    moved = np.linalg.norm(sim.pose(0)[0][:2] - start[:2])
    assert 0.03 < moved < 0.08, moved  # the drawn 4–7 cm, give or take the braking
    assert tilt_deg(sim.pose(0)[1]) < 5.0, "it slid, it did not tip over"
    assert sim.robot.physics_steps - steps > 20 and max(speeds) > 0.05
    assert np.all(sim.data.xfrc_applied == 0.0) and sim.speed(0) < 0.02
