"""The operational-space controller on the pooled world: reaches and holds poses on raw MuJoCo, and tracks
the set-point of a motion along its speed profile."""

import numpy as np
import pytest

from shopvrb2.sim import OperationalSpaceController
from shopvrb2.sim.robot import Robot, speed_profile
from shopvrb2.world.assembly import build_world
from shopvrb2.world.staging import StagedObject, stage


@pytest.fixture()
def setup():
    world = build_world("shop-vrb2")
    data = world.new_data()
    can = world.slots_by_variant[("soda_can", "medium-sized")][0]
    stage(world, data, [StagedObject(can, "metal", "red", 0.12, (0.5, 0.15, 0.0005), 0.0)])
    return world, data, OperationalSpaceController(world)


def _angle_deg(a, b):
    return np.degrees(np.arccos(np.clip((np.trace(a.T @ b) - 1) / 2, -1, 1)))


@pytest.mark.parametrize("recompute_every", [1, 5])
def test_reaches_a_target_pose(setup, recompute_every):
    world, data, controller = setup
    start, rotation = controller.site_pose(data)
    target = start + np.array([0.10, -0.10, -0.15])
    controller.step(data, target, rotation, control_steps=40, recompute_every=recompute_every)  # 2 s
    position, now = controller.site_pose(data)
    assert np.linalg.norm(position - target) < 0.002
    assert _angle_deg(now, rotation) < 1.0


def test_holds_its_pose(setup):
    world, data, controller = setup
    start, rotation = controller.site_pose(data)
    controller.step(data, start, rotation, control_steps=20)
    assert np.linalg.norm(controller.site_pose(data)[0] - start) < 0.001


def test_turns_the_gripper_about_the_vertical(setup):
    world, data, controller = setup
    start, rotation = controller.site_pose(data)
    c, s = np.cos(np.radians(60)), np.sin(np.radians(60))
    turned = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]) @ rotation
    controller.step(data, start, turned, control_steps=40)
    assert _angle_deg(controller.site_pose(data)[1], turned) < 1.5


@pytest.mark.parametrize("length,start,end", [(0.12, 0.0, 0.0), (0.4, 0.2, 0.2), (0.03, 0.8, 0.08), (0.0005, 0.0, 0.0)])
def test_speed_profile_is_a_trapezoid_within_its_limits(length, start, end):
    profile = speed_profile(length, start, 0.8, 4.0, end)
    arc, speed, acceleration = (np.array(column) for column in zip(*profile, strict=True))
    assert arc[-1] == length and np.all(np.diff(arc) > 0) and np.all(speed <= 0.8 + 1e-9)
    assert speed[-1] <= end + 1e-9
    assert np.all(np.abs(acceleration) <= max(4.0, (start**2 - end**2) / (2 * length)) + 1e-6)


def test_the_hand_tracks_a_moving_set_point(setup):
    world, data, _ = setup
    robot = Robot(world, data)
    start = robot.eef_pose()[0]
    goal = start + np.array([0.15, -0.25, -0.1])
    deviations = []
    robot.step_hook = lambda: deviations.append(np.linalg.norm(robot.eef_pose()[0] - robot.target_position))
    outcome = robot.move_to(goal)
    assert outcome.reached and np.linalg.norm(robot.eef_pose()[0] - goal) < 0.003
    assert max(deviations) < 0.03  # a pure PD target at 0.8 m/s would trail by about 9 cm


def test_a_hand_held_against_a_joint_limit_does_not_stall_the_next_motion(setup):
    # folded near the base, the elbow at its limit, the hand stays 4 cm short and the integral term winds up;
    # at its per-axis limit it shifted the next set-point farther than the zone it works in, so the hand
    # rested where the shifted set-point was and never reached the next pose (remove 829 of seed 3828276997)
    from shopvrb2.sim.robot import gripper_down

    world, data, _ = setup
    robot = Robot(world, data)
    rotation = gripper_down(np.radians(125))
    robot.move_to((0.25, -0.1, 0.03), rotation)
    robot.move_to((0.25, -0.1, 0.07), rotation, budget=100)
    outcome = robot.move_to((0.5, 0.0, 0.1), rotation, budget=300)
    assert outcome.reached and np.linalg.norm(robot.eef_pose()[0] - (0.5, 0.0, 0.1)) < 0.003
