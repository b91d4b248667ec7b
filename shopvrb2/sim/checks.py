"""Ground-truth success checks on the simulator state (used by the oracle runner and the evaluator).

Stricter than MuBlE where it was weak: pick-up = the target is held *and* lifted off its support; move =
every target released, at rest and on the named half (sign of y); stack = each object touches the one
below it from above and is not held, still true after a further second of simulated time; answers count
when every value is within the sensor's tolerance of the truth: a weight within
:func:`~shopvrb2.sim.sensors.weight_tolerance_g` (3 σ of the default wrist scale plus its simulated bias,
about 6 g at 100 g and 3.3 % at 500 g), a stiffness within ``STIFFNESS_TOLERANCE`` (relative).
"""

from __future__ import annotations

from shopvrb2.records import ProgramNode
from shopvrb2.sim.robot import CONTROL_HZ
from shopvrb2.sim.sensors import weight_tolerance_g
from shopvrb2.sim.simulation import Simulation

REST_SPEED = 0.01  # m/s
STABLE_SECONDS = 1.0
STIFFNESS_TOLERANCE = 0.15  # relative: the calibrated squeeze's accuracy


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


def answer_quantity(program: list[ProgramNode]) -> str:
    """'stiffness' for a stiffness query, else 'weight'."""
    return "stiffness" if program and program[-1].type == "query_stiffness" else "weight"


def answer_tolerance(truth: float, quantity: str = "weight") -> float:
    """How far an answer may be from ``truth`` (grams, or N/m for a stiffness)."""
    return STIFFNESS_TOLERANCE * abs(truth) if quantity == "stiffness" else weight_tolerance_g(abs(truth))


def answer_correct(measured: list[float], truth: list[float], quantity: str = "weight") -> bool:
    """Every value within the tolerance of the ground truth, in order."""
    if len(measured) != len(truth):
        return False
    return all(abs(m - t) <= answer_tolerance(t, quantity) for m, t in zip(measured, truth, strict=True))
