"""The symbolic program executor: runs a program on a scene graph whose hidden properties may be unknown.

It returns the answer, the next sub-goal (measure the weight or stiffness of one object whose value is
missing), the final action goal, or a failure with its reason. With every property known it reproduces the
ground-truth output of every node; the generator, the oracle and the evaluator all use this one function.
A composed program (queries, then at most one action, as its last part) has the action's goal and the
queries' answer together.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from enum import Enum

from shopvrb2.programs.program import FUNCTIONS, TERMINALS, ProgramNode
from shopvrb2.records import Scene


class Status(str, Enum):
    ANSWER = "answer"  # a query's values are known
    SUBGOAL = "subgoal"  # a hidden property must be measured first
    GOAL = "goal"  # the final action (pick_up / move_to[side] / stack)
    FAILURE = "failure"  # the program cannot run on this scene graph


@dataclass(frozen=True)
class GraphObject:
    """What the executor needs of an object; ``weight_g``/``stiffness`` are None until measured."""

    index: int
    name: str
    colour: str
    material: str
    y: float
    stackable: bool = False
    stack_base: bool = False
    pickupable: bool = False
    weight_g: float | None = None
    stiffness: float | None = None

    @property
    def table_part(self) -> str | None:
        return "left" if self.y < 0 else "right" if self.y > 0 else None


@dataclass(frozen=True)
class ExecutionResult:
    """Outcome of :func:`execute`; ``nodes`` carries the outputs of the nodes that ran."""

    status: Status
    nodes: list[ProgramNode]
    answer: list[float] = field(default_factory=list)
    goal: str = ""  # e.g. "pick_up", "move_to[left]", "stack"
    target: list[int] = field(default_factory=list)  # goal objects; for stack, top first
    subgoal: str = ""  # "measure_weight" or "measure_stiffness"
    subgoal_target: int = -1
    reason: str = ""


_MEASURED = {"weight": ("weight_g", "measure_weight"), "stiffness": ("stiffness", "measure_stiffness")}
_EXTREMES = {"lightest": min, "heaviest": max, "softest": min, "hardest": max}


def graph_from_scene(scene: Scene, known: tuple[str, ...] = ("weight", "stiffness")) -> list[GraphObject]:
    """The ground-truth scene graph of a scene; properties not in ``known`` start unknown (None)."""
    return [
        GraphObject(o.index, o.name, o.colour, o.material, o.position[1], o.stackable, o.stack_base, o.pickupable,
                    o.weight_g if "weight" in known else None, o.stiffness if "stiffness" in known else None)
        for o in scene.objects
    ]


class _Stop(Exception):
    def __init__(self, result_kwargs: dict) -> None:
        self.kwargs = result_kwargs


def _needs(graph: list[GraphObject], objects: list[int], prop: str) -> list[float]:
    """The values of ``prop`` for ``objects``, or stop with a sub-goal for the first unknown one."""
    attr, subgoal = _MEASURED[prop]
    values = []
    for i in objects:
        value = getattr(graph[i], attr)
        if value is None:
            raise _Stop({"status": Status.SUBGOAL, "subgoal": subgoal, "subgoal_target": i})
        values.append(value)
    return values


def _fail(reason: str) -> _Stop:
    return _Stop({"status": Status.FAILURE, "reason": reason})


def _run_node(node: ProgramNode, k: int, graph: list[GraphObject], done: list[ProgramNode]) -> ProgramNode:
    t, v = node.type, node.value
    if t not in FUNCTIONS:
        raise _fail(f"node {k}: unknown function {t!r}")
    allowed = FUNCTIONS[t]
    if allowed not in (None, ("*",)) and v not in allowed:
        raise _fail(f"node {k}: bad argument {t}[{v}]")
    if k > 0 and done[k - 1].type in TERMINALS and t != "scene":
        raise _fail(f"node {k}: {t} after {done[k - 1].type}; a new part starts with scene")
    if t == "scene":
        return replace_output(node, list(range(len(graph))))
    if t == "stack":
        target = [i for j in node.inputs for i in done[j].output]
        if len(target) < 2:
            raise _fail(f"node {k}: stack needs at least two objects, got {target}")
        if len(set(target)) != len(target):
            raise _fail(f"node {k}: an object cannot be stacked on itself ({target})")
        return replace_output(node, target)
    if not node.inputs or node.inputs[0] >= len(done):
        raise _fail(f"node {k}: bad input {node.inputs}")
    current = done[node.inputs[0]].output
    if not current:
        raise _fail(f"node {k}: {t} on an empty set")
    if t in ("filter_colour", "filter_material", "filter_name"):
        attr = t.removeprefix("filter_")
        out = [i for i in current if getattr(graph[i], attr) == v]
    elif t == "filter_table_part":
        out = [i for i in current if graph[i].table_part == v]
    elif t in ("filter_weight", "filter_stiffness"):
        values = _needs(graph, current, "weight" if t == "filter_weight" else "stiffness")
        best = _EXTREMES[v](values)
        out = [current[values.index(best)]]
    elif t == "order_weight":
        values = _needs(graph, current, "weight")
        out = [i for _, i in sorted(zip(values, current, strict=True), reverse=v == "descending")]
    elif t in ("query_weight", "query_stiffness"):
        values = _needs(graph, current, "weight" if t == "query_weight" else "stiffness")
        return ProgramNode(type=t, inputs=node.inputs, value=v, output=list(current), values=values)
    elif t == "pick_up":
        if len(current) != 1:
            raise _fail(f"node {k}: pick_up needs exactly one object, got {current}")
        out = list(current)
    else:  # move_to
        out = list(current)
    if not out:
        raise _fail(f"node {k}: {node} selects no object")
    return replace_output(node, out)


def replace_output(node: ProgramNode, output: list[int]) -> ProgramNode:
    return ProgramNode(type=node.type, inputs=node.inputs, value=node.value, output=output)


def execute(program: list[ProgramNode], graph: list[GraphObject]) -> ExecutionResult:
    """Run ``program`` on ``graph`` (see the module docstring for what comes back)."""
    done: list[ProgramNode] = []
    try:
        for k, node in enumerate(program):
            done.append(_run_node(node, k, graph, done))
    except _Stop as stop:
        return ExecutionResult(nodes=done, **stop.kwargs)
    if not done:
        return ExecutionResult(Status.FAILURE, done, reason="empty program")
    last = done[-1]
    if last.type not in TERMINALS:
        return ExecutionResult(Status.FAILURE, done, reason=f"program ends with {last.type}, not a query or an action")
    ends = [k for k, node in enumerate(done) if node.type in TERMINALS]
    answer = [v for k in ends if done[k].type.startswith("query_") for v in done[k].values]
    if any(not done[k].type.startswith("query_") for k in ends[:-1]):
        return ExecutionResult(Status.FAILURE, done, reason="only the last part of a program may be an action")
    if last.type.startswith("query_"):
        return ExecutionResult(Status.ANSWER, done, answer=answer)
    goal = f"{last.type}[{last.value}]" if last.value else last.type
    return ExecutionResult(Status.GOAL, done, goal=goal, target=list(last.output), answer=answer)


def with_measurement(graph: list[GraphObject], index: int, **values) -> list[GraphObject]:
    """A copy of ``graph`` where object ``index`` has the measured ``weight_g``/``stiffness`` given."""
    return [replace(o, **values) if o.index == index else o for o in graph]
