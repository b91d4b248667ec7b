"""The instruction generator: bind a template to a scene graph, build its program, check it, word it.

Every binding of the template's parameters that satisfies its constraints is enumerated; the program of
each is run by the one executor on the ground-truth scene graph, and a binding is kept only if the task it
asks for is well posed (an answer or a goal, nothing stacked on itself, a move that moves something, a stack
that can be built, an extreme that a scale can decide). One binding is drawn uniformly, then a wording.
"""

from __future__ import annotations

import itertools
import re
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from shopvrb2.generators.language import (
    noun_phrase,
    realise,
    shared_descriptors,
    unique_descriptors,
    word_count,
)
from shopvrb2.generators.templates import PARAM_VALUES, Template
from shopvrb2.programs.executor import ExecutionResult, GraphObject, Status, execute
from shopvrb2.programs.program import ProgramNode, link_inputs

MIN_WORDS, MAX_WORDS = 5, 16
STIFFNESS_GAP = 0.36  # the softest/hardest must differ from the rest by this much: two squeezes within
#: STIFFNESS_TOLERANCE (15 %) of their truths cannot swap an order whose ratio exceeds 1.15/0.85
_OPPOSITE = {"left": "right", "right": "left"}
_SLOT = re.compile(r"<([A-Z][A-Z0-9]*)>")


@dataclass(frozen=True)
class Instruction:
    """A generated instruction with its ground-truth program (node outputs filled) and answer or goal."""

    text: str
    family: str
    template_id: str  # "<family>#<text variant>"
    program: list[ProgramNode]
    answer: list[float]
    goal: str
    target: list[int]


def _object_candidates(template: Template, param: str, graph: list[GraphObject]) -> list[tuple[tuple[int, ...], tuple]]:
    flags = template.flags(param)
    if template.arity(param) == "UNIQUE":
        pairs = [((o.index,), d) for o in graph for d in unique_descriptors(o, graph)]
    else:
        pairs = shared_descriptors(graph)
    return [(members, d) for members, d in pairs if all(getattr(graph[i], f) for i in members for f in flags)]


def build_program(template: Template, binding: dict) -> list[ProgramNode]:
    """The program of a binding (outputs empty): ``filter:OBJ`` expands to one filter per descriptor attribute."""
    nodes: list[tuple[str, str]] = []
    for token in template.program:
        if token.startswith("filter:"):
            _, descriptor = binding[token.removeprefix("filter:")]
            nodes += [(f"filter_{attr}", value) for attr, value in descriptor]
            continue
        name, _, value = token.partition("[")
        value = value.rstrip("]")
        opposite = value.startswith("opposite:")
        value = _SLOT.sub(lambda m: binding[m.group(1)], value.removeprefix("opposite:"))
        nodes.append((name, _OPPOSITE[value] if opposite else value))
    links = link_inputs([t for t, _ in nodes])
    return [ProgramNode(type=t, value=v, inputs=links[i]) for i, (t, v) in enumerate(nodes)]


def _well_posed(template: Template, binding: dict, result: ExecutionResult, graph: list[GraphObject]) -> bool:
    wants = Status.ANSWER if template.task.startswith("measure") else Status.GOAL
    if result.status != wants:
        return False
    for c in template.constraints:
        if c.type == "NOT_TP" and any(graph[i].table_part == binding[c.part] for i in binding[c.target][0]):
            return False
    if result.goal.startswith("move_to") and template.has("GOAL_NOT_DONE"):
        side = result.goal[len("move_to["):-1]
        if any(graph[i].table_part == side for i in result.target):
            return False
    if result.goal == "stack" and template.has("VALID_STACK"):
        top, *middle, bottom = result.target
        movable = [top, *middle]
        if not (graph[top].stackable and graph[bottom].stack_base and all(graph[i].pickupable for i in movable)
                and all(graph[i].stackable and graph[i].stack_base for i in middle)):
            return False
    for node in result.nodes:  # a scale must be able to tell the extreme apart
        if node.type == "filter_stiffness":
            chosen = graph[node.output[0]].stiffness
            others = [graph[i].stiffness for i in result.nodes[node.inputs[0]].output if i != node.output[0]]
            if any(abs(chosen - s) / min(chosen, s) < STIFFNESS_GAP for s in others):
                return False
    return True


def valid_bindings(template: Template, graph: list[GraphObject], priors: list | None = None,
                   keep: Callable[[ExecutionResult], bool] | None = None) -> list[tuple[dict, ExecutionResult]]:
    """Every binding of ``template`` on ``graph`` whose program runs to a well-posed task, in a fixed order;
    with ``priors`` (:mod:`shopvrb2.generators.balance`), only those whose answer appearance does not decide;
    with ``keep``, only the tasks it keeps (a level's requirement, generators/levels.py)."""
    from shopvrb2.generators.balance import appearance_decides

    options: list[list] = []
    for param, kind in template.params.items():
        options.append(_object_candidates(template, param, graph) if kind == "object" else list(PARAM_VALUES[kind]))
    found = []
    for values in itertools.product(*options):
        binding = dict(zip(template.params, values, strict=True))
        singles = [binding[p][0][0] for p, k in template.params.items() if k == "object" and template.arity(p) == "UNIQUE"]
        if len(set(singles)) != len(singles):
            continue
        result = execute(build_program(template, binding), graph)
        if (_well_posed(template, binding, result, graph) and not (priors and appearance_decides(result, priors))
                and (keep is None or keep(result))):
            found.append((binding, result))
    return found


def fill_slots(template: Template, binding: dict, rng: np.random.Generator) -> dict[str, str]:
    slots = {}
    for param, kind in template.params.items():
        if kind == "object":
            _, descriptor = binding[param]
            slots[param] = noun_phrase(descriptor, template.arity(param) == "NON_UNIQUE", rng)
        else:
            slots[param] = binding[param]
    return slots


def generate_instruction(template: Template, graph: list[GraphObject], rng: np.random.Generator,
                         priors: list | None = None, keep: Callable[[ExecutionResult], bool] | None = None,
                         ) -> Instruction | None:
    """One instruction of ``template`` for the ground-truth ``graph``, or None if the family cannot be
    instantiated on it (the scene generator then samples another object set)."""
    candidates = valid_bindings(template, graph, priors, keep)
    if not candidates:
        return None
    binding, result = candidates[int(rng.integers(len(candidates)))]
    for _ in range(20):
        variant = int(rng.integers(len(template.texts)))
        text = realise(template.texts[variant], fill_slots(template, binding, rng), rng)
        if MIN_WORDS <= word_count(text) <= MAX_WORDS:
            return Instruction(text, template.family, f"{template.family}#{variant}", result.nodes,
                               result.answer, result.goal, result.target)
    return None
