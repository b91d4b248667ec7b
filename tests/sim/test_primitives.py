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


def _approach_from(sim, scene, inward: float) -> None:
    """Reset ``scene`` and approach object 0 from an estimate ``inward`` m off its origin, away from the wall
    its rim grasp takes (so the planned grip point lies that far inside the wall)."""
    from shopvrb2.evaluator.runner import estimate_to_pose
    from shopvrb2.records import TargetEstimate

    sim.reset(scene, seed=4)
    truth, (lo, hi) = sim.pose(0)[0], sim.aabb(0)
    assert act(sim, "approach", 0).success
    towards = (sim.grasps[0].position[:2] - truth[:2]) / np.linalg.norm(sim.grasps[0].position[:2] - truth[:2])
    sim.reset(scene, seed=4)
    shifted = (truth[0] - inward * towards[0], truth[1] - inward * towards[1], truth[2])
    sim.estimates[0] = estimate_to_pose(TargetEstimate(position=shifted, size=tuple(hi - lo), category="glass"))
    assert act(sim, "approach", 0).success
    sim.estimates.clear()


@pytest.mark.parametrize("model", ["glass4", "wine_glass1"])
def test_a_rim_grasp_planned_off_centre_still_takes_the_wall(sim, model, monkeypatch):
    """A rim grasp planned 12 mm inside the wall (an estimate that far off) leaves the wall off the fingers'
    centre: the servo stalls the pad on it short of its set-point and the other pad closes on nothing (the
    miss without the force-controlled push); with it both pads hold the wall and the lift succeeds. A grasp
    planned from the truth never takes the push."""
    from shopvrb2.sim import primitives

    scene = hand_built_scene([dict(model=model, material="glass", weight_g=200.0, xy=(0.5, 0.0))])
    centre, pushes = primitives._centre_on_pads, []
    monkeypatch.setattr(primitives, "_centre_on_pads", lambda s: 0)
    _approach_from(sim, scene, 0.012)
    assert act(sim, "close_gripper").reason == "grasp_missed"
    monkeypatch.setattr(primitives, "_centre_on_pads", lambda s: pushes.append(1) or centre(s))
    _approach_from(sim, scene, 0.012)
    assert act(sim, "close_gripper").success and pushes == [1]
    assert act(sim, "lift").success and sim.is_raised(0)
    sim.reset(scene, seed=4)
    for primitive in ("approach", "close_gripper", "lift"):
        assert act(sim, primitive, 0).success
    assert pushes == [1]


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


def succeed(sim, *steps):
    """Run ``steps`` ("move 1", "move right", "open_gripper", ...) in order; each must succeed."""
    for step in steps:
        primitive, _, arg = step.partition(" ")
        target, side = (int(arg), "") if arg.lstrip("-").isdigit() else (-1, arg)
        assert act(sim, primitive, target, side).success, step


def pick_up(i):
    return (f"move {i}", f"approach {i}", f"close_gripper {i}", f"lift {i}")


def test_a_bowl_set_into_a_bowl_is_let_go_above_the_lower_rim(sim):
    # nested, the walls of bowl1 in bowl2 are a finger's width apart: lowered until it landed, the finger
    # outside the held rim went down between them, was pinched there, and backing off lifted both bowls off
    # the table (stack_order 185 of seed 1216243752). It stops above the lower rim; letting go drops the rest.
    from shopvrb2.sim.checks import goal_achieved
    from shopvrb2.sim.simulation import FINGER_1, FINGER_2

    scene = hand_built_scene([dict(model="bowl1", material="glass", weight_g=105.0, xy=(0.59, 0.295)),
                              dict(model="bowl2", material="ceramic", weight_g=230.0, xy=(0.379, -0.086))])
    sim.reset(scene, seed=0)
    succeed(sim, *pick_up(0), "move 1", "lower 0")
    assert not sim.contacts_of(1) & {FINGER_1, FINGER_2}, "no finger touches the lower bowl"
    assert sim.robot.finger_bottoms()[:, 2].min() > sim.aabb(1)[1][2], "the fingers stopped above its rim"
    assert sim.aabb(0)[0][2] < sim.aabb(1)[1][2], "the held bowl hangs inside the lower one"
    assert act(sim, "open_gripper").success
    assert goal_achieved(sim, "stack", [0, 1]), "nested, at rest, touching only each other"


def test_a_thermos_lifted_at_full_reach_rises_inwards_to_cross_over_another(sim):
    # lifted 0.73 m from the base and risen there to 0.44 m to clear a second thermos, the arm sagged 28 cm
    # onto it, and the carried thermos was knocked off the table (remove 851 of seed 1216243752)
    scene = hand_built_scene([dict(model="thermos1", material="metal", weight_g=242.0, xy=(0.694, -0.245)),
                              dict(model="thermos2", material="metal", weight_g=414.0, xy=(0.673, -0.055))])
    sim.reset(scene, seed=0)
    standing = sim.pose(1)[0]
    succeed(sim, *pick_up(0), "move right")
    assert sim.held_object() == 0 and sim.pose(0)[0][1] > 0, "carried over to the right half"
    assert np.linalg.norm(sim.pose(1)[0] - standing) < 1e-3, "the other thermos was not touched"


def test_a_free_spot_between_round_neighbours_is_found_by_their_outlines(sim):
    # the right half's three bowls and food box leave a bowl's room only between the bowls' rims, where
    # their bounding boxes' corners overlap the spot: searched by boxes, there was none, and the oracle
    # tried move(right) until the loop check stopped it (remove 752 of seed 3031749267)
    from shopvrb2.sim.checks import goal_achieved
    from shopvrb2.sim.primitives import MIN_SPOT_CLEARANCE, _carry, _rect_gaps, free_spot

    scene = hand_built_scene([
        dict(model="food_box1", material="plastic", weight_g=88.0, xy=(0.6, 0.273), orientation=(0.698, 0, 0, 0.717)),
        dict(model="bowl2", material="ceramic", weight_g=150.0, xy=(0.33, 0.031), orientation=(-0.805, 0, 0, 0.594)),
        dict(model="bowl1", material="glass", weight_g=135.0, xy=(0.623, 0.001), orientation=(0.615, 0, 0, 0.788)),
        dict(model="bowl1", material="glass", weight_g=230.0, xy=(0.479, -0.225)),
        dict(model="bowl3", material="plastic", weight_g=215.0, xy=(0.412, 0.258), orientation=(-0.748, 0, 0, 0.664))])
    sim.reset(scene, seed=0)
    succeed(sim, *pick_up(3))
    offset, _ = _carry(sim, 3)
    spot = free_spot(sim, "right", 3, offset)
    assert spot is not None
    lo, hi = (corner[:2] - sim.pose(3)[0][:2] + spot for corner in sim.aabb(3))
    box_gaps = [float(_rect_gaps(lo[None], hi[None], *(c[:2] for c in sim.aabb(j)))[0]) for j in (0, 1, 2, 4)]
    assert min(box_gaps) < MIN_SPOT_CLEARANCE, "by bounding boxes alone the spot has no room"
    before = [sim.pose(j)[0] for j in (0, 1, 2, 4)]
    succeed(sim, "move right", "lower 3", "open_gripper")
    assert goal_achieved(sim, "move_to[right]", [3])
    assert all(np.linalg.norm(sim.pose(j)[0] - p) < 2e-3 for j, p in zip((0, 1, 2, 4), before, strict=True))


def test_a_bowl_is_put_on_a_board_by_its_base_with_its_rim_overhanging(sim):
    # the right half's only room for a bowl was a board 15 cm wide inside its margins: the 16 cm rim did not
    # fit, though the 8 cm base stands on it with the rim above the board's edge (remove 411 of seed 3802676488)
    from shopvrb2.sim.checks import goal_achieved

    scene = hand_built_scene([
        dict(model="mug3", material="ceramic", weight_g=72.0, xy=(0.28, 0.079), orientation=(0.7071, 0, 0, 0.7071)),
        dict(model="bowl3", material="plastic", weight_g=126.0, xy=(0.377, 0.215), orientation=(-0.89, 0, 0, 0.457)),
        dict(model="chopping_board3", material="wooden", weight_g=488.0, xy=(0.635, 0.283), size="large",
             orientation=(-0.758, 0, 0, 0.652)),
        dict(model="bowl2", material="ceramic", weight_g=214.0, xy=(0.488, -0.283), orientation=(-0.693, 0, 0, 0.721)),
        dict(model="thermos2", material="metal", weight_g=407.0, xy=(0.349, -0.074))])
    sim.reset(scene, seed=0)
    succeed(sim, *pick_up(3), "move right", "lower 3", "open_gripper")
    assert goal_achieved(sim, "move_to[right]", [3])
    assert sim.rests_on(3, 2), "it stands on the board"


def test_a_bowl_carried_onto_a_bowl_beside_a_thermos_turns_the_hand_clear_of_it(sim):
    # held by its rim on the side facing the thermos, the bowl carried over the other bowl put the hand
    # against the thermos, and the move ran out of its step budget pressing it (stack_order 801 of seed
    # 1216243752); the hand turns about the bowl until it is clear
    from shopvrb2.sim.checks import goal_achieved

    scene = hand_built_scene([
        dict(model="bowl3", material="plastic", weight_g=134.0, xy=(0.377, -0.057)),
        dict(model="bowl3", material="plastic", weight_g=211.0, xy=(0.617, 0.021)),
        dict(model="thermos1", material="metal", weight_g=404.0, xy=(0.578, 0.196)),
        dict(model="chopping_board1", material="wooden", weight_g=575.0, xy=(0.306, 0.226), size="large")])
    sim.reset(scene, seed=0)
    standing = sim.pose(2)[0]
    succeed(sim, *pick_up(0), "move 1", "lower 0", "open_gripper")
    assert goal_achieved(sim, "stack", [0, 1])
    assert np.linalg.norm(sim.pose(2)[0] - standing) < 1e-3, "the thermos was not touched"


def test_a_glass_set_into_a_wide_bowl_is_lowered_onto_its_floor(sim):
    # the fingers of a side grasp on a glass in the middle of a bowl are far from the bowl's rim: the lower
    # goes on until the glass lands, rather than stopping at the rim and dropping it
    scene = hand_built_scene([dict(model="glass5", material="glass", weight_g=60.0, xy=(0.5, 0.2)),
                              dict(model="bowl2", material="ceramic", weight_g=230.0, xy=(0.45, -0.12))])
    sim.reset(scene, seed=0)
    succeed(sim, *pick_up(0), "move 1", "lower 0")
    assert 1 in sim.contacts_of(0), "landed in the bowl, still held"
    assert sim.aabb(0)[0][2] < sim.aabb(1)[1][2] - 0.03, "on the floor, below the rim"


def test_a_free_spot_keeps_the_forearm_clear_of_a_tall_glass_towards_the_base(sim):
    # the spot chosen for a small bowl had a wine glass between it and the robot base: the hand cleared
    # it, but going down the forearm came to rest on the glass's rim, the bowl never landed, and the oracle
    # lowered it until the loop check stopped it (move_single 531 of seed 760154955)
    from shopvrb2.sim.checks import goal_achieved
    from shopvrb2.sim.simulation import ROBOT

    scene = hand_built_scene([
        dict(model="wine_glass1", material="glass", weight_g=146.0, xy=(0.504, -0.183), orientation=(-0.989, 0, 0, 0.15)),
        dict(model="bowl2", material="ceramic", weight_g=96.0, xy=(0.343, -0.08), size="small",
             orientation=(0.59, 0, 0, 0.807)),
        dict(model="wine_glass3", material="glass", weight_g=114.0, xy=(0.431, 0.232), orientation=(0.634, 0, 0, 0.773)),
        dict(model="mug3", material="ceramic", weight_g=128.0, xy=(0.672, -0.004), orientation=(0.993, 0, 0, 0.121)),
        dict(model="glass4", material="plastic", weight_g=45.0, xy=(0.316, -0.258), orientation=(-0.988, 0, 0, 0.156))])
    sim.reset(scene, seed=0)
    touched = []
    sim.robot.step_hook = lambda: touched.extend(pair for pair in sim.touching() if ROBOT in pair)
    succeed(sim, *pick_up(1), "move right", "lower 1", "open_gripper")
    sim.robot.step_hook = None
    assert not touched, f"the arm touched {sorted(set(touched))}"
    assert goal_achieved(sim, "move_to[right]", [1])


def test_an_empty_hand_that_squeezed_a_bowl_at_full_reach_rises_inwards_to_move_on(sim):
    # the bowl's far rim, 0.80 m from the base, is the clearest grasp; rising there to 0.27 m to cross over
    # the wine glasses, the arm could not hold the height, and move(1) ran out of its step budget
    # (pick_up_stiffness 329 of seed 3828276997, its bowl here 4 cm farther out)
    scene = hand_built_scene([
        dict(model="bowl3", size="medium-sized", material="plastic", weight_g=142.0, xy=(0.72, -0.25),
             orientation=(-0.075, 0, 0, 0.997), stiffness=4277.1),
        dict(model="wine_glass2", size="medium-sized", material="plastic", weight_g=109.5, xy=(0.309, 0.212),
             orientation=(0.919, 0, 0, 0.395)),
        dict(model="plate2", size="small", material="ceramic", weight_g=159.7, xy=(0.554, 0.183),
             orientation=(0.313, 0, 0, 0.95)),
        dict(model="wine_glass2", size="medium-sized", material="glass", weight_g=81.7, xy=(0.379, -0.166),
             orientation=(-0.997, 0, 0, 0.073))])
    sim.reset(scene, seed=0)
    succeed(sim, "move 0", "approach 0", "squeeze 0", "open_gripper")
    assert np.hypot(*sim.robot.eef_pose()[0][:2]) > 0.79, "the squeeze was at full reach"
    succeed(sim, "move 1")


def test_a_bowl_put_down_beside_a_bowl_keeps_its_fingers_off_the_other_rim():
    # the free spot for a YCB bowl held by its rim put the outer finger 1.1 cm outside the rim of the bowl
    # beside it: lower stopped there at once, above the table, and the oracle lowered until the loop check
    # stopped it (move_weight 1 of seed 2982961268); the fingers keep RIM_BAND outside a round neighbour's rim
    from shopvrb2.sim.checks import goal_achieved

    ycb = Simulation(build_world("ycb-vrb"), scale_noise=ScaleNoise())
    scene = hand_built_scene([
        dict(model="024_bowl", size="medium-sized", material="plastic", weight_g=150.8, xy=(0.443716, -0.097722),
             orientation=(-0.470513, 0, 0, 0.882393), stiffness=3986.3),
        dict(model="008_pudding_box", size="small", material="cardboard", weight_g=332.4, xy=(0.698587, -0.183278),
             orientation=(0.987601, 0, 0, 0.156985), stiffness=3334.1),
        dict(model="002_master_chef_can", size="large", material="metal", weight_g=247.5, xy=(0.633442, 0.095326),
             orientation=(-0.960434, 0, 0, 0.278509), stiffness=27397.7),
        dict(model="024_bowl", size="medium-sized", material="plastic", weight_g=124.6, xy=(0.353165, 0.222738),
             orientation=(0.38133, 0, 0, 0.924439), stiffness=5313.5),
        dict(model="003_cracker_box", size="large", material="cardboard", weight_g=729.9, xy=(0.319535, -0.274862),
             orientation=(0.061683, 0, 0, 0.998096), stiffness=7740.3)], dataset="ycb-vrb")
    ycb.reset(scene, seed=0)
    succeed(ycb, *pick_up(3), "move left", "lower 3")
    assert 0 not in ycb.contacts_of(3) and ycb.aabb(3)[0][2] < 0.005, "lowered to the table, not stopped above the other rim"
    succeed(ycb, "open_gripper")
    assert goal_achieved(ycb, "move_to[left]", [3])
