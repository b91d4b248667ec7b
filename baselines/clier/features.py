"""The planner's input: a goal token and one token per object, built only from what an agent receives.

Object features come from the state-track ``ObjectState`` (flags, contacts, box, measured-or-not) and the
agent's :class:`~shopvrb2.baselines.clier.graph.SubGoal`; the goal token from the sub-goal's kind, the
proprioception an agent gets (gripper opening and closing; no wrist force) and the last action and its
result. The same function builds training samples from demonstration keyframes and the agent's input at
run time, so the two cannot drift apart.

The goal token also says whether the goal's configuration holds in this observation (``goal_holds``), and
each object whether its whole footprint is on the goal's side and whether it stands in the stack as a stack
wants it (``placed_in_stack``): the relations the oracle's own ``done`` reads (:mod:`shopvrb2.sim.checks`,
run on the observed poses, boxes and contacts through the same view of an ``Observation`` as the oracle
agent's, the box centre standing in for the hidden centre of mass). Without them the planner had only the
origin's side and a "touches the one below" flag, and said ``done`` on a stack whose top had slid off its
outline or a removed object that straddled the middle.
"""

from __future__ import annotations

import numpy as np

from shopvrb2.baselines.clier.graph import GOAL_KINDS, SubGoal
from shopvrb2.baselines.oracle import ObservedScene
from shopvrb2.records import PRIMITIVES, Observation
from shopvrb2.sim.checks import TABLE as TABLE_ID
from shopvrb2.sim.checks import goal_holds, placed_on, wholly_on_side
from shopvrb2.sim.simulation import support_height

#: object tokens of a training sample (the catalog's scenes have 4-5 objects); at run time a scene with more
#: objects (the clutter level's 6-8) gets one token each: the encoder has no per-slot parameters
TRAIN_SLOTS = 5
#: the planner's output classes: the primitives, ``move_side`` (a move to the goal's table part) and ``done``
ACTIONS = ("move", "move_side", "approach", "close_gripper", "open_gripper", "lift", "lower", "weigh", "squeeze", "done")
TARGETED = frozenset({"move", "approach", "close_gripper", "lift", "lower", "weigh", "squeeze"})
LAST_ACTIONS = ("none", "START", *PRIMITIVES)
OBJECT_FEATURES = ("exists", "in_gripper", "approached", "raised", "gripper_over", "weight_known", "stiffness_known",
                   "is_primary", "is_secondary", "is_member", "on_goal_side", "rests_on_secondary", "touches_table",
                   "touches_finger", "touches_arm", "touches_object", "touches_secondary", "put_down", "landed",
                   "over_secondary", "support_gap", "distance_to_secondary", "wholly_on_goal_side", "placed_in_stack")
GOAL_FEATURES = (*(f"goal_{k}" for k in GOAL_KINDS), "gripper_closing", "gripper_opening", "holding",
                 *(f"last_{a}" for a in LAST_ACTIONS), "last_failed", "goal_holds")
PUT_DOWN_GAP, LANDED_GAP, OVER_TOLERANCE = 0.01, 0.04, 0.02  # m, as the oracle's thresholds
FINGERS, ARM, TABLE = {-2, -3}, -4, -1


def slots_for(observation: Observation) -> int:
    """Object tokens for this keyframe: :data:`TRAIN_SLOTS`, or one per object where it has more."""
    return max(TRAIN_SLOTS, len(observation.objects))


def object_features(observation: Observation, goal: SubGoal) -> np.ndarray:
    """(slots_for(observation), len(OBJECT_FEATURES)) float32; absent objects are all zero."""
    states = observation.objects
    out = np.zeros((slots_for(observation), len(OBJECT_FEATURES)), np.float32)
    boxes = [(np.asarray(s.aabb_min), np.asarray(s.aabb_max)) for s in states]
    second = goal.secondary
    view = ObservedScene(observation)
    stack = goal.members if goal.kind == "stack" else ()
    for i, s in enumerate(states):
        lo, hi = boxes[i]
        touching = set(s.touching)
        gap = float(lo[2] - support_height([b for j, b in enumerate(boxes) if j != i], lo, hi))
        others = {t for t in touching if t >= 0}
        distance = (float(np.linalg.norm(np.asarray(s.position[:2]) - np.asarray(states[second].position[:2])))
                    if 0 <= second < len(states) else 1.0)
        side = goal.side
        on_side = bool(side) and (s.position[1] < 0 if side == "left" else s.position[1] > 0)
        rests = (second >= 0 and second in touching and not FINGERS & touching
                 and s.position[2] > states[second].position[2])
        out[i] = (1.0, s.in_gripper, s.approached, s.raised, s.gripper_over, s.weight_g is not None,
                  s.stiffness is not None, i == goal.primary, i == second, i in goal.members, on_side, rests,
                  TABLE in touching, bool(FINGERS & touching), ARM in touching, bool(others), second in touching,
                  gap < PUT_DOWN_GAP, gap < LANDED_GAP and bool(touching - FINGERS - {ARM}),
                  distance < OVER_TOLERANCE, min(max(gap, 0.0), 0.2) / 0.2, min(distance, 0.3) / 0.3,
                  bool(side) and wholly_on_side(view, i, side), _placed(view, stack, i))
    return out


def _placed(view: ObservedScene, stack: tuple[int, ...], i: int) -> bool:
    """Whether member ``i`` of a stack (``stack`` top first) stands on the one below it (the bottom one: on the
    table) as the stack check wants it."""
    if i not in stack:
        return False
    k = stack.index(i)
    below = stack[k + 1] if k + 1 < len(stack) else TABLE_ID
    return placed_on(view, i, below, stack[k - 1] if k > 0 else None)


def goal_now_holds(observation: Observation, goal: SubGoal) -> bool:
    """Whether the final goal's configuration holds in this observation (the check the oracle reads before
    it stops); False for a measurement sub-goal."""
    view = ObservedScene(observation)
    if goal.kind == "pick_up":
        return goal_holds(view, "pick_up", [goal.primary])
    if goal.kind == "move_to":
        return goal_holds(view, f"move_to[{goal.side}]", list(goal.members))
    if goal.kind == "stack":
        return goal_holds(view, "stack", list(goal.members))
    return False


def goal_features(observation: Observation, goal: SubGoal) -> np.ndarray:
    """(len(GOAL_FEATURES),) float32."""
    out = np.zeros(len(GOAL_FEATURES), np.float32)
    out[GOAL_KINDS.index(goal.kind)] = 1.0
    k = len(GOAL_KINDS)
    robot = observation.robot
    out[k:k + 3] = (robot.gripper_closing, robot.gripper_opening / 0.08, any(s.in_gripper for s in observation.objects))
    last = observation.last_action
    name = "START" if observation.step == 0 else (last.primitive if last is not None and last.primitive else "none")
    out[k + 3 + LAST_ACTIONS.index(name)] = 1.0
    out[-2] = observation.result is not None and not observation.result.success
    out[-1] = goal_now_holds(observation, goal)
    return out


def encode(observation: Observation, goal: SubGoal) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(goal features, object features, object mask) for one keyframe."""
    mask = np.zeros(slots_for(observation), bool)
    mask[:len(observation.objects)] = True
    return goal_features(observation, goal), object_features(observation, goal), mask
