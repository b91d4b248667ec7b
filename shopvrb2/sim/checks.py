"""Ground-truth success checks on the simulator state (used by the oracle runner and the evaluator).

Stricter than MuBlE where it was weak: pick-up = the target is held *and* lifted off its support; move =
every target released, at rest and on the named half (sign of y); stack = each object touches the one
below it from above and is not held, still true after a further second of simulated time; answers count
when every value is within ``ANSWER_TOLERANCE`` of the truth.
"""

from __future__ import annotations

from shopvrb2.sim.robot import CONTROL_HZ
from shopvrb2.sim.simulation import Simulation

REST_SPEED = 0.01  # m/s
STABLE_SECONDS = 1.0
ANSWER_TOLERANCE = (10.0, 0.10)  # grams or relative, whichever is larger (the paper's real scale: ±10 %)


def on_side(sim: Simulation, i: int, side: str) -> bool:
    y = sim.pose(i)[0][1]
    return y < 0 if side == "left" else y > 0


def goal_holds(sim: Simulation, goal: str, target: list[int]) -> bool:
    """Whether the final goal holds at this instant."""
    pairs = sim.touching()
    held = sim.held_object(pairs)
    if goal == "pick_up":
        return held == target[0] and sim.is_raised(target[0], pairs)
    if goal.startswith("move_to["):
        side = goal[len("move_to["):-1]
        return all(held != t and sim.speed(t) < REST_SPEED and on_side(sim, t, side) for t in target)
    if goal == "stack":
        return all(sim.rests_on(a, b, pairs) for a, b in zip(target, target[1:], strict=False))
    raise ValueError(f"unknown goal {goal!r}")


def goal_achieved(sim: Simulation, goal: str, target: list[int]) -> bool:
    """Whether the final goal holds: a pick-up now; a placement after ``STABLE_SECONDS`` more of simulated
    time with the arm holding still (what was put down must stay put)."""
    if goal != "pick_up":
        sim.robot.hold(int(STABLE_SECONDS * CONTROL_HZ))
    return goal_holds(sim, goal, target)


def answer_correct(measured: list[float], truth: list[float]) -> bool:
    """Every value within the tolerance of the ground truth, in order."""
    if len(measured) != len(truth):
        return False
    absolute, relative = ANSWER_TOLERANCE
    return all(abs(m - t) <= max(absolute, relative * abs(t)) for m, t in zip(measured, truth, strict=True))
