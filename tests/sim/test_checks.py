"""The strict goal checks on stacks built physically in MuJoCo: a correct three-stack passes, a leaning, a
lying-down and an off-centre one do not; a move counts only with the whole footprint on the named half."""

import math

import numpy as np
import pytest

from shopvrb2.sim.checks import TABLE, goal_achieved, goal_holds, over_outline, placed_on, tilt_deg
from shopvrb2.sim.layouts import hand_built_scene
from shopvrb2.sim.simulation import Simulation
from shopvrb2.world.assembly import build_world

PLATE = dict(model="plate1", material="ceramic", weight_g=300.0, xy=(0.5, 0.1))
LYING = (math.cos(math.pi / 4), math.sin(math.pi / 4), 0.0, 0.0)  # 90° about x


@pytest.fixture(scope="module")
def sim():
    return Simulation(build_world("shop-vrb2"))


def settled(sim, objects):
    sim.reset(hand_built_scene(objects), 0)
    sim.robot.hold(300)
    return sim


def test_a_correct_three_stack_is_accepted(sim):
    settled(sim, [PLATE, dict(model="bowl2", material="ceramic", weight_g=180.0, xy=(0.5, 0.1), z=0.012),
                  dict(model="glass1", material="glass", weight_g=80.0, xy=(0.5, 0.1), z=0.025)])
    assert goal_holds(sim, "stack", [2, 1, 0]) and goal_achieved(sim, "stack", [2, 1, 0])
    assert not goal_holds(sim, "stack", [0, 1, 2]), "upside down is no stack"


def test_a_mug_leaning_on_the_plate_rim_is_rejected(sim):
    settled(sim, [PLATE, dict(model="mug2", material="ceramic", weight_g=100.0, xy=(0.5, 0.23), z=0.03)])
    assert sim.contacts_of(1) == {TABLE, 0} and tilt_deg(sim.pose(1)[1]) > 15  # it leans on the rim
    assert not over_outline(sim.com(1)[:2], sim.outline(0))  # with its centre outside the plate
    assert not goal_holds(sim, "stack", [1, 0]) and not goal_achieved(sim, "stack", [1, 0])


def test_a_mug_lying_on_its_side_on_the_plate_is_rejected(sim):
    settled(sim, [PLATE, dict(model="mug2", material="ceramic", weight_g=100.0, xy=(0.5, 0.2), z=0.06, orientation=LYING)])
    assert sim.contacts_of(1) == {0} and tilt_deg(sim.pose(1)[1]) > 80  # on the plate only, on its side
    assert not goal_achieved(sim, "stack", [1, 0])


def test_a_mug_upright_on_the_plate_is_accepted_and_a_third_object_spoils_it(sim):
    settled(sim, [PLATE, dict(model="mug2", material="ceramic", weight_g=100.0, xy=(0.5, 0.1), z=0.012)])
    assert goal_achieved(sim, "stack", [1, 0])
    settled(sim, [PLATE, dict(model="mug2", material="ceramic", weight_g=100.0, xy=(0.5, 0.1), z=0.012),
                  dict(model="soda_can", material="metal", weight_g=120.0, xy=(0.5, 0.1 + 0.075), z=0.012)])
    assert 2 in sim.contacts_of(0), "a can stands in the plate beside the mug"
    assert not goal_holds(sim, "stack", [1, 0]), "the bottom of a stack touches only the table and its neighbour"


class _View:
    """A state given by hand, for the centre-of-mass rule alone (no physics can hold it still off-centre)."""

    def __init__(self, com_xy):
        self.com_xy = np.array([*com_xy, 0.05])

    def contacts_of(self, i):
        return {1} if i == 0 else {0, TABLE}

    def pose(self, i):
        return np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0])

    def com(self, i):
        return self.com_xy

    def outline(self, i):
        return np.array([[0.4, 0.0], [0.6, 0.0], [0.6, 0.2], [0.4, 0.2]])


def test_an_off_centre_object_is_rejected_by_its_centre_of_mass():
    assert placed_on(_View((0.59, 0.19)), 0, 1) and not placed_on(_View((0.61, 0.1)), 0, 1)


def test_a_move_needs_the_whole_footprint_on_the_named_half(sim):
    settled(sim, [dict(model="plate1", material="ceramic", weight_g=300.0, xy=(0.5, 0.05)),
                  dict(model="mug2", material="ceramic", weight_g=100.0, xy=(0.5, -0.2))])
    assert sim.pose(0)[0][1] > 0 and not goal_holds(sim, "move_to[right]", [0]), "straddles the middle line"
    assert goal_holds(sim, "move_to[left]", [1]) and goal_achieved(sim, "move_to[left]", [1])
