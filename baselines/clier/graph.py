"""CLIER's own scene graph: what the agent knows of each object, kept from the observations it receives.

Visible attributes come from ``EpisodeInfo.objects``, the table part from the first observation's poses
(the executor's ``filter_table_part`` reads where objects stood when the instruction was given, as the
generator's), and the hidden properties as they are measured (``ObjectState.weight_g`` / ``stiffness``
once a weigh or squeeze returned them). The flags (in_gripper, approached, gripper_over, raised) are the
observation's own. Nothing here reads the ground truth.
"""

from __future__ import annotations

from dataclasses import dataclass

from shopvrb2.baselines.oracle import ObservedScene
from shopvrb2.programs import ExecutionResult, GraphObject, ProgramNode, Status, execute
from shopvrb2.records import Observation, VisibleObject
from shopvrb2.sim.checks import wholly_on_side


@dataclass(frozen=True)
class SubGoal:
    """The planner's goal at one keyframe: what to do, and the objects it is about.

    ``kind`` is measure_weight, measure_stiffness, pick_up, move_to or stack; ``primary`` is the object
    acted on now (the one to measure, to pick up, to carry, the top of the stack pair) and ``secondary``
    the stack pair's bottom (-1 otherwise); ``members`` every goal object; ``side`` the move_to side.
    """

    kind: str
    primary: int
    secondary: int = -1
    members: tuple[int, ...] = ()
    side: str = ""


GOAL_KINDS = ("measure_weight", "measure_stiffness", "pick_up", "move_to", "stack")


class SceneGraph:
    """The agent's graph over one episode (see the module docstring)."""

    def __init__(self, objects: list[VisibleObject]) -> None:
        self.objects = sorted(objects, key=lambda o: o.index)
        self.initial_y: dict[int, float] = {}
        self.weight: dict[int, float] = {}
        self.stiffness: dict[int, float] = {}

    def update(self, observation: Observation) -> None:
        """Take in a keyframe: the first fixes the table parts, every one adds what was measured."""
        for state in observation.objects:
            self.initial_y.setdefault(state.index, state.position[1])
            if state.weight_g is not None:
                self.weight[state.index] = state.weight_g
            if state.stiffness is not None:
                self.stiffness[state.index] = state.stiffness

    def executor_graph(self) -> list[GraphObject]:
        return [GraphObject(o.index, o.name, o.colour, o.material, self.initial_y.get(o.index, 0.0),
                            weight_g=self.weight.get(o.index), stiffness=self.stiffness.get(o.index))
                for o in self.objects]

    def run(self, program: list[ProgramNode]) -> ExecutionResult:
        """The project's executor on what is known so far."""
        return execute(program, self.executor_graph())


def _rests_on(observation: Observation, top: int, bottom: int) -> bool:
    state = observation.objects[top]
    hand = {-2, -3}
    return (bottom in state.touching and not hand & set(state.touching)
            and state.position[2] > observation.objects[bottom].position[2])


def sub_goal(result: ExecutionResult, observation: Observation) -> SubGoal | None:
    """Narrow the executor's (sub-)goal to the object acted on now, from the agent's own observation.

    As in the authors' data preparation: a move_to of several objects becomes one object at a time (the
    held one, else the first not yet wholly on the side), a stack the lowest pair not yet resting on each other
    (the top pair once all rest). None for an answer or a failure.
    """
    if result.status == Status.SUBGOAL:
        return SubGoal(result.subgoal, result.subgoal_target, members=(result.subgoal_target,))
    if result.status != Status.GOAL:
        return None
    targets = tuple(result.target)
    held = next((o.index for o in observation.objects if o.in_gripper), None)
    if result.goal == "pick_up":
        return SubGoal("pick_up", targets[0], members=targets)
    if result.goal.startswith("move_to["):
        side = result.goal[len("move_to["):-1]
        view = ObservedScene(observation)  # the whole observed box on the half, as the move check and the oracle want
        remaining = [t for t in targets if not wholly_on_side(view, t, side)]
        primary = held if held in targets else (remaining[0] if remaining else targets[-1])
        return SubGoal("move_to", primary, members=targets, side=side)
    pair = (targets[0], targets[1])
    for k in range(len(targets) - 2, -1, -1):
        top, bottom = targets[k], targets[k + 1]
        if held == top or not _rests_on(observation, top, bottom):
            pair = (top, bottom)
            break
    return SubGoal("stack", pair[0], secondary=pair[1], members=targets)
