"""Ground-truth success checks: the one notion of "done" that the evaluator, the demonstrations and the
oracle agent share.

:func:`goal_holds` reads a :class:`GoalView` of the state at one instant: the :class:`Simulation` itself (the
evaluator and the demonstrations), or what an agent observes at a keyframe
(:class:`shopvrb2.baselines.oracle.ObservedScene`). :func:`goal_achieved` is the evaluator's verdict: the
goal holds now and still after ``STABLE_SECONDS`` more of simulated time with the arm holding still.

- pick-up: the target is held *and* lifted off its support;
- move to a table part: every target released, its whole footprint on the named half;
- stack (targets top first): each object touches nothing but its neighbours directly above and below (the
  bottom one: the table), so it is not held, is tilted under ``MAX_TILT_DEG``, and its centre of mass lies
  over the support outline (the convex hull of its geometry in xy) of the one below;
- placements must also be at rest: still true after the extra second, each target having moved less than
  ``REST_DRIFT`` over its last ``REST_WINDOW_SECONDS``;
- answers count when every value is within the sensor's tolerance of the truth: a weight within
  :func:`~shopvrb2.sim.sensors.weight_tolerance_g` (3 σ of the default wrist scale plus its simulated bias,
  5.9 g at 100 g and 1.5 % at 500 g), a stiffness within ``STIFFNESS_TOLERANCE`` (relative).
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from shopvrb2.records import ProgramNode
from shopvrb2.sim.robot import CONTROL_HZ
from shopvrb2.sim.sensors import weight_tolerance_g

TABLE = -1  # owner id of the table (shopvrb2.sim.simulation.TABLE)
REST_DRIFT = 0.002  # m: what moves less than this over the last REST_WINDOW_SECONDS is at rest
REST_WINDOW_SECONDS = 0.2  # (a drift, not a speed: contacts chatter at about 1 cm/s)
STABLE_SECONDS = 1.0
MAX_TILT_DEG = 15.0
STIFFNESS_TOLERANCE = 0.15  # relative: the calibrated squeeze's accuracy


class GoalView(Protocol):
    """What the goal check reads of a state."""

    def pose(self, i: int) -> tuple[np.ndarray, np.ndarray]: ...

    def aabb(self, i: int) -> tuple[np.ndarray, np.ndarray]: ...

    def contacts_of(self, i: int) -> set[int]: ...

    def held_object(self) -> int | None: ...

    def is_raised(self, i: int) -> bool: ...

    def com(self, i: int) -> np.ndarray: ...

    def outline(self, i: int) -> np.ndarray: ...


def on_side(view: GoalView, i: int, side: str) -> bool:
    """Whether object ``i``'s origin is on the named half (where the oracle has carried it far enough)."""
    y = view.pose(i)[0][1]
    return y < 0 if side == "left" else y > 0


def wholly_on_side(view: GoalView, i: int, side: str) -> bool:
    """Whether object ``i``'s whole footprint is on the named half."""
    lo, hi = view.aabb(i)
    return bool(hi[1] < 0) if side == "left" else bool(lo[1] > 0)


def tilt_deg(quat: np.ndarray) -> float:
    """Angle (degrees) between an object's up axis and the world's, from its wxyz quaternion."""
    w, x, y, z = np.asarray(quat, dtype=float) / np.linalg.norm(quat)
    return math.degrees(math.acos(max(-1.0, min(1.0, 1.0 - 2.0 * (x * x + y * y)))))


def over_outline(point: np.ndarray, outline: np.ndarray) -> bool:
    """Whether the xy ``point`` lies inside the convex hull of the xy ``outline`` points."""
    try:
        hull = ConvexHull(outline)
    except (QhullError, ValueError):
        return False
    return bool(np.all(hull.equations[:, :2] @ point + hull.equations[:, 2] <= 1e-9))


def placed_on(view: GoalView, top: int, below: int, above: int | None = None) -> bool:
    """Whether ``top`` stands on ``below`` (an object, or ``TABLE``) as a stack wants it: touching it and
    nothing else but ``above`` (so not held), upright within ``MAX_TILT_DEG``, and its centre of mass over
    the support outline of ``below``."""
    touch = view.contacts_of(top)
    if below not in touch or touch - {below, above}:
        return False
    if tilt_deg(view.pose(top)[1]) >= MAX_TILT_DEG:
        return False
    return below == TABLE or over_outline(view.com(top)[:2], view.outline(below))


def stack_holds(view: GoalView, target: list[int]) -> bool:
    """The stack rule of the module docstring on ``target`` (top first)."""
    return all(placed_on(view, i, target[k + 1] if k + 1 < len(target) else TABLE, target[k - 1] if k > 0 else None)
               for k, i in enumerate(target))


def goal_holds(view: GoalView, goal: str, target: list[int]) -> bool:
    """Whether the goal's configuration holds at this instant (what the oracle judges at a keyframe; the
    evaluator's :func:`goal_achieved` adds that it stays so, at rest, for one more second)."""
    held = view.held_object()
    if goal == "pick_up":
        return held == target[0] and view.is_raised(target[0])
    if goal.startswith("move_to["):
        side = goal[len("move_to["):-1]
        return all(held != t and wholly_on_side(view, t, side) for t in target)
    if goal == "stack":
        return held is None and stack_holds(view, target)
    raise ValueError(f"unknown goal {goal!r}")


def goal_achieved(sim, goal: str, target: list[int]) -> bool:
    """The evaluator's verdict: a pick-up now; a placement now and again after ``STABLE_SECONDS`` more of
    simulated time with the arm holding still, every target then at rest (see the module docstring)."""
    if goal == "pick_up":
        return goal_holds(sim, goal, target)
    if not goal_holds(sim, goal, target):
        return False
    settle = int(round((STABLE_SECONDS - REST_WINDOW_SECONDS) * CONTROL_HZ))
    sim.robot.hold(settle)
    before = [sim.pose(t)[0] for t in target]
    sim.robot.hold(int(STABLE_SECONDS * CONTROL_HZ) - settle)
    at_rest = all(np.linalg.norm(sim.pose(t)[0] - p) < REST_DRIFT for t, p in zip(target, before, strict=True))
    return at_rest and goal_holds(sim, goal, target)


def answer_quantity(program: list[ProgramNode]) -> str:
    """'stiffness' for a stiffness query, else 'weight' (a composed program: its last query's)."""
    queries = [node.type for node in program if node.type.startswith("query_")]
    return "stiffness" if queries and queries[-1] == "query_stiffness" else "weight"


def answer_tolerance(truth: float, quantity: str = "weight") -> float:
    """How far an answer may be from ``truth`` (grams, or N/m for a stiffness)."""
    return STIFFNESS_TOLERANCE * abs(truth) if quantity == "stiffness" else weight_tolerance_g(abs(truth))


def answer_correct(measured: list[float], truth: list[float], quantity: str = "weight") -> bool:
    """Every value within the tolerance of the ground truth, in order."""
    if len(measured) != len(truth):
        return False
    return all(abs(m - t) <= answer_tolerance(t, quantity) for m, t in zip(measured, truth, strict=True))
