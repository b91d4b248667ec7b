"""Planning geometry of grasps and put-down spots, on numbers worked out by hand."""

import math

import numpy as np

from shopvrb2.catalog.shapes import GraspGeometry
from shopvrb2.sim.grasp import (
    HAND_HALF_LENGTH,
    HAND_HALF_WIDTH,
    TIGHT_CLEARANCE,
    box_distances,
    hand_outline,
    plan_grasp,
)


def test_box_distances_are_zero_inside_and_euclidean_outside():
    lo, hi = np.array([0.0, 0.0]), np.array([1.0, 1.0])
    points = np.array([[0.5, 0.5], [2.0, 0.5], [-3.0, -4.0], [1.0, 1.0]])
    np.testing.assert_allclose(box_distances(points, lo, hi), [0.0, 1.0, 5.0, 0.0])
    # broadcasting: points (P, 1, 2) against boxes (B, 2) gives (P, B)
    boxes_lo, boxes_hi = np.array([[0.0, 0.0], [3.0, 0.0]]), np.array([[1.0, 1.0], [4.0, 1.0]])
    np.testing.assert_allclose(box_distances(points[:2, None], boxes_lo, boxes_hi), [[0.0, 2.5], [1.0, 1.0]])


def test_hand_outline_spans_the_hand_along_and_across_its_axis():
    axis, across = np.array([1.0, 0.0]), np.array([0.0, 1.0])
    outline = hand_outline(np.array([[0.5, 0.0], [0.0, 0.5]]), axis, across)
    assert outline.shape == (2, 8, 2)
    np.testing.assert_allclose(outline[0].min(axis=0), [0.5 - HAND_HALF_LENGTH, -HAND_HALF_WIDTH])
    np.testing.assert_allclose(outline[0].max(axis=0), [0.5 + HAND_HALF_LENGTH, HAND_HALF_WIDTH])


def test_plan_grasp_turns_the_fingers_away_from_a_close_neighbour():
    side = GraspGeometry(kind="side", width=0.06, grip_z=0.05, radius=0.0)
    table = (np.array([0.0, -0.6]), np.array([1.0, 0.6]))
    position = np.array([0.5, 0.0, 0.0])
    free = plan_grasp(side, position, 0.0, [], table)
    # a tall box 5 cm beyond the object (away from the base): a hand closing along x would reach into it
    neighbour = [(np.array([0.55, -0.05]), np.array([0.65, 0.05]), 0.3)]
    crowded = plan_grasp(side, position, 0.0, neighbour, table)
    assert abs(math.sin(crowded.yaw)) > abs(math.cos(crowded.yaw))  # closing across, the hand clear of the box
    assert 0.05 - HAND_HALF_WIDTH - 1e-9 <= crowded.clearance < free.clearance


def test_a_segmented_wall_is_closed_across_segment_middles_unless_the_hand_is_tight():
    glass = GraspGeometry(kind="side", width=0.055, grip_z=0.05, wall_segments=12, hold_force=15.0)
    table = (np.array([0.0, -0.6]), np.array([1.0, 0.6]))
    position = np.array([0.5, 0.0, 0.0])
    object_yaw = math.pi / 2 - math.radians(15) + 0.02  # the least wrist turn (heading pi/2 + 0.02) is a seam
    step = 2 * math.pi / 12

    free = plan_grasp(glass, position, object_yaw, [], table)
    assert abs(math.remainder(free.yaw - object_yaw, step)) < 1e-6  # a segment middle
    assert free.hold_force == 15.0
    # a tall neighbour all around: every heading ties on clearance, and the wrist decides
    around = [(np.array([0.3, -0.2]), np.array([0.7, 0.2]), 0.3)]
    tight = plan_grasp(glass, position, object_yaw, around, table)
    assert tight.clearance < TIGHT_CLEARANCE
    assert abs(math.remainder(tight.yaw - (math.pi / 2 + 0.02), math.pi)) < 1e-6  # the seam


def test_a_rim_grasp_that_collided_rules_out_its_point_not_the_far_side_of_the_rim():
    rim = GraspGeometry(kind="rim", width=0.004, grip_z=0.05, radius=0.06)
    table = (np.array([0.0, -0.6]), np.array([1.0, 0.6]))
    position = np.array([0.5, 0.0, 0.0])
    first = plan_grasp(rim, position, 0.0, [], table)
    side = first.position[:2] - position[:2]
    assert math.isclose(math.remainder(first.avoid_key - math.atan2(side[1], side[0]), 2 * math.pi), 0.0, abs_tol=1e-9)
    # the point opposite shares the closing heading (mod 180 degrees) but lies on the other side of the rim:
    # after a collision at the first point, every point but those within AVOID_ANGLE of it stays fresh
    again = plan_grasp(rim, position, 0.0, [], table, avoid=(first.avoid_key,))
    moved = math.remainder(again.avoid_key - first.avoid_key, 2 * math.pi)
    assert abs(moved) > math.radians(40)
    opposite = plan_grasp(rim, position, 0.0, [], table, avoid=tuple(
        first.avoid_key + math.radians(a) for a in range(-120, 121, 30)))
    assert abs(math.remainder(opposite.avoid_key - first.avoid_key, 2 * math.pi)) > math.radians(150)


def test_a_side_grasp_that_collided_rules_out_its_heading_both_ways():
    side = GraspGeometry(kind="side", width=0.06, grip_z=0.05, radius=0.0)
    table = (np.array([0.0, -0.6]), np.array([1.0, 0.6]))
    position = np.array([0.5, 0.0, 0.0])
    first = plan_grasp(side, position, 0.0, [], table)
    assert first.avoid_key == first.yaw
    again = plan_grasp(side, position, 0.0, [], table, avoid=(first.yaw + math.pi,))  # the same heading
    assert abs(math.remainder(again.yaw - first.yaw, math.pi)) > math.radians(40)
