"""The oracle planner: the next primitive from ground-truth perception and the program executor's goal.

A pure function of the ground-truth state and the executor's current sub-goal or goal, re-evaluated at
every keyframe (receding horizon). The state is a :class:`SceneView`: the :class:`Simulation` itself when
making demonstrations, or the state-track observation when the oracle runs as an agent through the
evaluation protocol (:mod:`shopvrb2.baselines.oracle`). It follows MuBlE's ground-truth planner with our
primitives: free the hand when it holds the wrong object; reach (move → approach → close_gripper) the
object needed; then lift and weigh it, squeeze it, lift it, carry it to a table part, or lower it onto the
object beneath in the stack; release.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from shopvrb2.programs import ExecutionResult, GraphObject, Status, graph_from_scene
from shopvrb2.programs.executor import with_measurement
from shopvrb2.records import Action, Scene
from shopvrb2.sim.checks import goal_holds, placed_on, wholly_on_side
from shopvrb2.sim.simulation import FINGER_1, FINGER_2, ROBOT

OVER_TOLERANCE = 0.02
PUT_DOWN_GAP = 0.01  # m
LANDED_GAP = 0.04  # m: a carried object's bottom this close to what is under it counts as landed


class SceneView(Protocol):
    """What the oracle reads of the state (implemented by :class:`~shopvrb2.sim.simulation.Simulation`)."""

    def pose(self, i: int) -> tuple[np.ndarray, np.ndarray]: ...

    def aabb(self, i: int) -> tuple[np.ndarray, np.ndarray]: ...

    def support_height(self, lo: np.ndarray, hi: np.ndarray, exclude: int) -> float: ...

    def contacts_of(self, i: int) -> set[int]: ...

    def held_object(self) -> int | None: ...

    def is_raised(self, i: int) -> bool: ...

    def rests_on(self, top: int, bottom: int) -> bool: ...

    def approached(self, i: int) -> bool: ...

    def gripper_over(self, i: int) -> bool: ...

    def gripper_closing(self) -> bool: ...

    def com(self, i: int) -> np.ndarray: ...

    def outline(self, i: int) -> np.ndarray: ...


def known_graph(scene: Scene, measured: dict[str, dict[int, float]]) -> list[GraphObject]:
    """The scene graph as far as it is known: visible attributes, and weight / stiffness only where
    ``measured`` (``{"weight": {index: grams}, "stiffness": {index: N/m}}``) has them."""
    graph = graph_from_scene(scene, known=())
    for prop, attr in (("weight", "weight_g"), ("stiffness", "stiffness")):
        for i, value in measured.get(prop, {}).items():
            graph = with_measurement(graph, i, **{attr: value})
    return graph


def _act(primitive: str, target: int = -1, side: str = "") -> Action:
    return Action(primitive=primitive, target=target, side=side)


def _put_down(sim: SceneView, i: int) -> bool:
    """Whether object ``i`` sits on what is under it (its bottom within 1 cm of that surface)."""
    lo, hi = sim.aabb(i)
    return bool(lo[2] - sim.support_height(lo, hi, exclude=i) < PUT_DOWN_GAP)


def _landed(sim: SceneView, i: int) -> bool:
    """Whether the held object ``i`` touches something other than the hand, low over what is under it
    (where a lower ends when it meets an edge or a neighbour)."""
    lo, hi = sim.aabb(i)
    low = lo[2] - sim.support_height(lo, hi, exclude=i) < LANDED_GAP
    return low and bool(sim.contacts_of(i) - {FINGER_1, FINGER_2, ROBOT})


def _sunk_into(sim: SceneView, top: int, bottom: int) -> bool:
    """Whether the held ``top`` hangs over ``bottom`` with its bottom below ``bottom``'s top: lowered into a
    vessel as far as the fingers go (:func:`~shopvrb2.sim.primitives.lower`), it is let go of there."""
    offset = np.linalg.norm(sim.pose(top)[0][:2] - sim.pose(bottom)[0][:2])
    return bool(offset < OVER_TOLERANCE and sim.aabb(top)[0][2] < sim.aabb(bottom)[1][2])


def _free_hand(sim: SceneView, held: int) -> Action:
    return _act("lower", held) if sim.is_raised(held) else _act("open_gripper")


def _reach(sim: SceneView, t: int) -> Action:
    if sim.approached(t):
        return _act("close_gripper", t)
    if sim.gripper_over(t):
        return _act("approach", t)
    return _act("move", t)


def _measure(sim: SceneView, t: int, prop: str, held: int | None) -> Action:
    if held is not None and held != t:
        return _free_hand(sim, held)
    if prop == "measure_stiffness":
        if held == t or sim.approached(t):
            return _act("squeeze", t)
        return _act("approach", t) if sim.gripper_over(t) else _act("move", t)
    if held == t:
        return _act("weigh", t) if sim.is_raised(t) else _act("lift", t)
    return _reach(sim, t)


def _move_to(sim: SceneView, side: str, targets: list[int], held: int | None) -> Action | None:
    if held is not None and held not in targets:
        return _free_hand(sim, held)
    if held is not None:
        if wholly_on_side(sim, held, side):
            # a box's top says nothing of its floor: a carried object that touches nothing is lowered, never dropped
            touches = bool(sim.contacts_of(held) - {FINGER_1, FINGER_2, ROBOT})
            down = touches and (_put_down(sim, held) or _landed(sim, held))
            return _act("open_gripper") if down else _act("lower", held)
        return _act("move", side=side) if sim.is_raised(held) else _act("lift", held)
    remaining = [t for t in targets if not wholly_on_side(sim, t, side)]
    return _reach(sim, remaining[0]) if remaining else None


def _stack(sim: SceneView, targets: list[int], held: int | None) -> Action | None:
    for k in range(len(targets) - 2, -1, -1):
        top, bottom = targets[k], targets[k + 1]
        if held != top and placed_on(sim, top, bottom, targets[k - 1] if k > 0 else None):
            continue
        if held is not None and held != top:
            return _free_hand(sim, held)
        if held == top:
            if bottom in sim.contacts_of(top) or _sunk_into(sim, top, bottom):
                return _act("open_gripper")
            if not sim.is_raised(top):
                return _act("lift", top)
            offset = np.linalg.norm(sim.pose(top)[0][:2] - sim.pose(bottom)[0][:2])
            return _act("lower", top) if offset < OVER_TOLERANCE else _act("move", bottom)
        return _reach(sim, top)
    return None


def next_action(sim: SceneView, result: ExecutionResult) -> Action | None:
    """The oracle's next primitive for the executor's ``result`` (None: the goal is reached as far as the
    oracle can tell, or the result needs no action)."""
    held = sim.held_object()
    if held is None and sim.gripper_closing():
        return _act("open_gripper")  # closed on air, or one finger still touches what was just put down
    if result.status == Status.SUBGOAL:
        return _measure(sim, result.subgoal_target, result.subgoal, held)
    if result.status != Status.GOAL:
        return None
    if result.goal == "pick_up":
        t = result.target[0]
        if held == t:
            return None if sim.is_raised(t) else _act("lift", t)
        return _free_hand(sim, held) if held is not None else _reach(sim, t)
    if goal_holds(sim, result.goal, result.target):
        return None  # the evaluator's own check, on the state as observed now
    if result.goal.startswith("move_to["):
        return _move_to(sim, result.goal[len("move_to["):-1], result.target, held)
    if result.goal == "stack":
        return _stack(sim, result.target, held)
    return None
