"""Primitives on hand-built scenes: physical grasps, lowering onto a support, weighing, squeezing, heuristics."""

import numpy as np
import pytest

from shopvrb2.records import Action
from shopvrb2.sim.layouts import hand_built_scene
from shopvrb2.sim.primitives import execute
from shopvrb2.sim.sensors import ScaleNoise
from shopvrb2.sim.simulation import Simulation
from shopvrb2.world.assembly import build_world
from shopvrb2.world.staging import StagedObject, stage


@pytest.fixture(scope="module")
def sim():
    return Simulation(build_world("shop-vrb2"), scale_noise=ScaleNoise())


def act(sim, primitive, target=-1, side=""):
    return execute(sim, Action(primitive=primitive, target=target, side=side))


def test_grasp_holds_through_a_move_and_weigh_reads_the_mass(sim):
    scene = hand_built_scene([dict(model="soda_can", material="metal", weight_g=120.0, xy=(0.5, 0.15)),
                              dict(model="mug3", material="ceramic", weight_g=240.0, xy=(0.45, -0.15))])
    sim.reset(scene, seed=3)
    for i, truth in ((0, 120.0), (1, 240.0)):
        for primitive in ("move", "approach", "close_gripper", "lift"):
            result = act(sim, primitive, i)
            assert result.success, (primitive, result.reason)
        assert sim.held_object() == i and sim.is_raised(i)
        weighed = act(sim, "weigh")
        assert weighed.success and abs(weighed.value - truth) < 0.1 * truth
        assert act(sim, "move", side="left" if i == 0 else "right").success
        assert sim.held_object() == i, "the friction grasp held through the move"
        assert act(sim, "lower").success and act(sim, "open_gripper").success
        assert sim.held_object() is None
    assert sim.pose(0)[0][1] < 0 < sim.pose(1)[0][1]


def test_lower_onto_another_object_ends_resting_on_it(sim):
    scene = hand_built_scene([dict(model="mug2", material="ceramic", weight_g=96.0, xy=(0.45, 0.12)),
                              dict(model="plate1", material="ceramic", weight_g=288.0, xy=(0.55, -0.12))])
    sim.reset(scene, seed=1)
    for primitive, target in (("move", 0), ("approach", 0), ("close_gripper", 0), ("lift", 0), ("move", 1),
                              ("lower", 0), ("open_gripper", -1)):
        result = act(sim, primitive, target)
        assert result.success, (primitive, result.reason)
    sim.robot.hold(20)
    assert sim.rests_on(0, 1)


def test_heuristic_flags_on_known_configurations(sim):
    scene = hand_built_scene([dict(model="soda_can", material="metal", weight_g=120.0, xy=(0.5, 0.0))])
    sim.reset(scene, seed=0)
    state = sim.object_states()[0]
    assert not (state.in_gripper or state.approached or state.raised or state.gripper_over)
    act(sim, "move", 0)
    assert sim.object_states()[0].gripper_over
    act(sim, "approach", 0)
    state = sim.object_states()[0]
    assert state.approached and not state.in_gripper
    act(sim, "close_gripper", 0)
    state = sim.object_states()[0]
    assert state.in_gripper and not state.raised and not state.approached
    act(sim, "lift", 0)
    assert sim.object_states()[0].raised


def test_squeeze_orders_a_soft_and_a_hard_object(sim):
    scene = hand_built_scene([dict(model="soda_can", material="metal", weight_g=120.0, xy=(0.5, 0.15), stiffness=4.0e4),
                              dict(model="soda_can", material="rubber", weight_g=120.0, xy=(0.5, -0.15), stiffness=1.5e3)])
    sim.reset(scene, seed=2)
    values = []
    for i in (0, 1):
        for primitive in ("move", "approach"):
            assert act(sim, primitive, i).success
        squeezed = act(sim, "squeeze", i)
        assert squeezed.success and squeezed.measured == "stiffness"
        values.append(squeezed.value)
        assert act(sim, "open_gripper").success
    assert values[0] > 3 * values[1]


def test_failures_are_reported_not_raised(sim):
    scene = hand_built_scene([dict(model="plate1", material="ceramic", weight_g=288.0, xy=(0.5, 0.0))])
    sim.reset(scene, seed=0)
    assert act(sim, "approach", 0).reason == "ungraspable"
    assert act(sim, "lift").reason == "nothing_held"
    assert act(sim, "move", 7).reason == "bad_target"
    assert act(sim, "close_gripper").reason == "grasp_missed"


def test_reset_restores_the_exact_state(sim):
    scene = hand_built_scene([dict(model="soda_can", material="metal", weight_g=120.0, xy=(0.5, 0.1))])
    sim.reset(scene, seed=5)
    start = sim.state_digest()
    act(sim, "move", 0)
    act(sim, "approach", 0)
    first = sim.state_digest()
    sim.reset(scene, seed=5)
    assert sim.state_digest() == start
    act(sim, "move", 0)
    act(sim, "approach", 0)
    assert sim.state_digest() == first


def test_staging_realises_stiffness_in_the_contacts():
    world = build_world("shop-vrb2")
    data = world.new_data()
    can = world.slots_by_variant[("soda_can", "medium-sized")][0]
    stage(world, data, [StagedObject(can, "rubber", "red", 0.12, (0.5, 0.0, 0.0005), 0.0, stiffness=1500.0)])
    soft = world.model.geom_solref[world.slots[can].collision_geoms[0]].copy()
    stage(world, data, [StagedObject(can, "metal", "red", 0.12, (0.5, 0.0, 0.0005), 0.0, stiffness=40000.0)])
    hard = world.model.geom_solref[world.slots[can].collision_geoms[0]]
    assert soft[0] < 0 and hard[0] < soft[0] < 0 and np.isfinite(hard).all()


def test_success_checks_on_hand_built_final_states(sim):
    from shopvrb2.sim.checks import answer_correct, goal_achieved, goal_holds

    scene = hand_built_scene([dict(model="mug2", material="ceramic", weight_g=96.0, xy=(0.45, 0.12)),
                              dict(model="plate1", material="ceramic", weight_g=288.0, xy=(0.55, -0.12))])
    sim.reset(scene, seed=1)
    assert goal_holds(sim, "move_to[right]", [0]) and not goal_holds(sim, "move_to[left]", [0])
    assert not goal_holds(sim, "stack", [0, 1]) and not goal_holds(sim, "pick_up", [0])
    for primitive in ("move", "approach", "close_gripper"):
        assert act(sim, primitive, 0).success
    assert not goal_holds(sim, "pick_up", [0]), "held but still on the table is not picked up"
    assert act(sim, "lift", 0).success
    assert goal_holds(sim, "pick_up", [0]) and not goal_holds(sim, "move_to[right]", [0]), "held is not moved"
    for primitive, target in (("move", 1), ("lower", 0)):
        assert act(sim, primitive, target).success
    assert not goal_holds(sim, "stack", [0, 1]), "still in the hand: not stacked"
    assert act(sim, "open_gripper").success
    assert goal_achieved(sim, "stack", [0, 1]) and not goal_holds(sim, "stack", [1, 0])
    assert not answer_correct([96.0], [96.0, 50.0])


def test_answers_pass_within_the_sensor_tolerance_and_not_beyond():
    from shopvrb2.sim.checks import answer_correct
    from shopvrb2.sim.sensors import weight_tolerance_g

    for truth in (40.0, 96.0, 250.0, 500.0):
        tol = weight_tolerance_g(truth)
        assert tol < max(8.0, 0.04 * truth), "a few grams or percent, not the paper's 10 %"
        assert answer_correct([truth + tol - 0.01], [truth]) and answer_correct([truth - tol + 0.01], [truth])
        assert not answer_correct([truth + tol + 0.05], [truth]) and not answer_correct([truth - tol - 0.05], [truth])
    assert not answer_correct([106.0], [96.0]), "the old 10 g floor no longer passes"
    assert answer_correct([1.1e4], [1e4], "stiffness") and not answer_correct([1.2e4], [1e4], "stiffness")


def test_weighing_stays_within_its_own_tolerance(sim):
    from shopvrb2.sim.sensors import weight_tolerance_g

    errors = []
    for seed, (model, grams) in enumerate([("soda_can", 30.0), ("soda_can", 220.0), ("mug3", 90.0), ("thermos1", 420.0)] * 2):
        sim.reset(hand_built_scene([dict(model=model, material="metal", weight_g=grams, xy=(0.5, 0.1))]), seed)
        for primitive in ("move", "approach", "close_gripper", "lift"):
            assert act(sim, primitive, 0).success, (model, primitive)
        reading = act(sim, "weigh", 0).value
        errors.append(abs(reading - grams) / weight_tolerance_g(grams))
    assert max(errors) < 1.0, errors


def test_a_carry_over_an_object_near_the_base_turns_the_hand_into_reach(sim):
    # a bowl rim-held on its side facing the base, carried over a bowl 0.285 m from the base: with the hand's
    # heading kept, the hand would have to be nearer the base than it works (REACH); it turns instead
    from shopvrb2.sim.primitives import REACH, _carry

    scene = hand_built_scene([dict(model="bowl2", material="ceramic", weight_g=160.0, xy=(0.45, -0.2)),
                              dict(model="bowl2", material="ceramic", weight_g=190.0, xy=(0.285, 0.0))])
    sim.reset(scene, seed=1)
    for primitive in ("move", "approach", "close_gripper", "lift"):
        assert act(sim, primitive, 0).success, primitive
    offset, _ = _carry(sim, 0)
    assert np.hypot(*(sim.pose(1)[0][:2] - offset)) < REACH[0], "the unturned carry is out of reach"
    assert act(sim, "move", 1).success
    assert np.linalg.norm(sim.pose(0)[0][:2] - sim.pose(1)[0][:2]) < 0.02, "carried over the other bowl's centre"
    assert act(sim, "lower", 0).success and act(sim, "open_gripper").success
    sim.robot.hold(20)
    assert sim.rests_on(0, 1)
