"""A held object is reported at its grasp offset from the reported hand, whatever it does in the grasp."""

from __future__ import annotations

import numpy as np
import pytest

from shopvrb2.evaluator.held import HeldObjects
from shopvrb2.records import ObjectState, RobotState

DOWN = (0.0, 1.0, 0.0, 0.0)  # a gripper pointing down: 180° about x


def _robot(z: float, x: float = 0.4) -> RobotState:
    return RobotState(eef_position=(x, 0.0, z), eef_orientation=DOWN, gripper_opening=0.04, arm_qpos=[0.0] * 7)


def _object(z: float, held: bool, x: float = 0.4) -> ObjectState:
    return ObjectState(index=0, position=(x, 0.0, z), orientation=(1.0, 0.0, 0.0, 0.0), aabb_min=(x - 0.03, -0.03, z),
                       aabb_max=(x + 0.03, 0.03, z + 0.1), in_gripper=held, approached=False, raised=False,
                       gripper_over=True)


def test_slip_in_the_grasp_is_not_reported_and_the_offset_follows_the_reported_hand():
    held = HeldObjects()
    grasp = held.attach(_robot(0.10), _robot(0.10), [_object(0.05, True)])[0]
    assert grasp.position == pytest.approx((0.4, 0.0, 0.05))
    # lifted by 20 cm: the object slipped 4 mm down in the grasp, the hand is reported 1 mm off its truth
    lifted = held.attach(_robot(0.30), _robot(0.301, x=0.402), [_object(0.246, True)])[0]
    assert lifted.position == pytest.approx((0.402, 0.0, 0.251))
    assert np.subtract(lifted.aabb_max, lifted.aabb_min) == pytest.approx((0.06, 0.06, 0.1))
    assert lifted.orientation == pytest.approx((1.0, 0.0, 0.0, 0.0))


def test_a_released_object_is_reported_as_it_is_and_a_new_grasp_takes_a_new_offset():
    held = HeldObjects()
    held.attach(_robot(0.10), _robot(0.10), [_object(0.05, True)])
    resting = held.attach(_robot(0.30), _robot(0.30), [_object(0.07, False)])[0]
    assert resting.position == pytest.approx((0.4, 0.0, 0.07))
    regrasped = held.attach(_robot(0.10), _robot(0.10), [_object(0.07, True)])[0]
    assert regrasped.position == pytest.approx((0.4, 0.0, 0.07))
