"""A held object is reported where the hand holds it, not where it slips to.

In MuJoCo's soft contacts a grasped object creeps down between the fingers by an amount that grows with
its weight, and the arm sags under the load. The protocol hides the sag in the hand's proprioceptive noise
(:func:`shopvrb2.evaluator.runner.protocol_robot`); the held object's own pose would show both with only
1 mm of noise, and weigh it without ``weigh`` (``tests/evaluator/test_leakage.py``). So from the keyframe
an object is first in the gripper until it leaves it, its reported pose is the *reported* hand pose
composed with the grasp offset of that first keyframe (taken while it still rests on the table, before any
load): it carries the hand's noise, and no more about its weight than the hand does. The evaluator checks
goals on the true state, so this changes nothing but what an agent is told.
"""

from __future__ import annotations

import mujoco
import numpy as np

from shopvrb2.records import ObjectState, RobotState


def _quat_mul(a, b) -> np.ndarray:
    out = np.empty(4)
    mujoco.mju_mulQuat(out, np.asarray(a, float), np.asarray(b, float))
    return out


def _rotate(quat, vector) -> np.ndarray:
    out = np.empty(3)
    mujoco.mju_rotVecQuat(out, np.asarray(vector, float), np.asarray(quat, float))
    return out


def _conjugate(quat) -> np.ndarray:
    out = np.empty(4)
    mujoco.mju_negQuat(out, np.asarray(quat, float))
    return out


class HeldObjects:
    """One episode's grasp offsets: the pose of each object in the gripper, in the grip-site frame."""

    def __init__(self) -> None:
        self._offsets: dict[int, tuple[np.ndarray, np.ndarray]] = {}

    def attach(self, robot: RobotState, reported: RobotState, states: list[ObjectState]) -> list[ObjectState]:
        """``states`` with every object in the gripper moved rigidly with the ``reported`` hand (``robot`` is
        the true hand, used once per grasp to take the offset)."""
        out = []
        for state in states:
            if not state.in_gripper:
                self._offsets.pop(state.index, None)
                out.append(state)
                continue
            if state.index not in self._offsets:
                inverse = _conjugate(robot.eef_orientation)
                self._offsets[state.index] = (
                    _rotate(inverse, np.subtract(state.position, robot.eef_position)),
                    _quat_mul(inverse, state.orientation))
            local, relative = self._offsets[state.index]
            position = np.asarray(reported.eef_position) + _rotate(reported.eef_orientation, local)
            shift = position - np.asarray(state.position)
            out.append(state.model_copy(update={
                "position": tuple(position), "orientation": tuple(_quat_mul(reported.eef_orientation, relative)),
                "aabb_min": tuple(np.asarray(state.aabb_min) + shift), "aabb_max": tuple(np.asarray(state.aabb_max) + shift)}))
        return out
