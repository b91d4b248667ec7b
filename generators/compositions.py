"""Composed tasks (generalisation level 6, longer horizons): two families in one instruction, a measurement
then an action ("Weigh the red mug, then stack the bowl on the plate.").

A :class:`ComposedTemplate` pairs a measuring family with an action family (the pairs and the sentence frames
that join their wordings are in ``templates/heldout/levels.yaml``). Its program is the two programs in
sequence: a ``scene`` after the query starts the action's part (shopvrb2/programs/program.py), and the
executor returns the action's goal with the query's answer. An episode succeeds when the agent answers the
query within the tolerance while the action's goal holds (evaluator/runner.py). Each part's binding is drawn
from that family's own well-posed bindings, so each part is a task its family would pose on the scene.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from shopvrb2.generators.instructions import (
    MAX_WORDS,
    MIN_WORDS,
    Instruction,
    build_program,
    fill_slots,
    valid_bindings,
)
from shopvrb2.generators.language import realise, word_count
from shopvrb2.generators.templates import Template
from shopvrb2.programs.executor import ExecutionResult, GraphObject, Status, execute
from shopvrb2.programs.program import ProgramNode, link_inputs

MAX_COMPOSED_WORDS = 2 * MAX_WORDS


@dataclass(frozen=True)
class ComposedTemplate:
    """A measuring family, then an action family, joined by ``frames`` (``{first}`` and ``{then}`` slots)."""

    first: Template
    then: Template
    frames: tuple[str, ...]

    @property
    def family(self) -> str:
        return f"{self.first.family}_then_{self.then.family}"

    @property
    def uses_table_part(self) -> bool:
        return self.first.uses_table_part or self.then.uses_table_part

    @property
    def first_texts(self) -> tuple[int, ...]:
        """The first family's imperative wordings (a question cannot be followed by 'then ...')."""
        return tuple(k for k, text in enumerate(self.first.texts) if not text.rstrip().endswith("?"))


def compose_programs(first: list[ProgramNode], then: list[ProgramNode]) -> list[ProgramNode]:
    """One program of two parts (outputs empty), its inputs linked anew."""
    nodes = [*first, *then]
    links = link_inputs([n.type for n in nodes])
    return [ProgramNode(type=n.type, value=n.value, inputs=links[k]) for k, n in enumerate(nodes)]


def _parts(template: ComposedTemplate, graph: list[GraphObject], priors: list | None,
           keep: Callable[[ExecutionResult], bool] | None) -> tuple[list, list]:
    return (valid_bindings(template.first, graph, priors, keep), valid_bindings(template.then, graph, priors, keep))


def can_pose(template: ComposedTemplate, graph: list[GraphObject], priors: list | None = None,
             keep: Callable[[ExecutionResult], bool] | None = None) -> bool:
    """Whether both parts have a well-posed binding on ``graph``."""
    first, then = _parts(template, graph, priors, keep)
    return bool(first) and bool(then)


def as_clause(text: str) -> str:
    """A realised sentence as a clause: no final stop, lower-case start."""
    text = text.rstrip(".?! ")
    return text[0].lower() + text[1:]


def compose_instruction(template: ComposedTemplate, graph: list[GraphObject], rng: np.random.Generator,
                        priors: list | None = None, keep: Callable[[ExecutionResult], bool] | None = None,
                        ) -> Instruction | None:
    """One composed instruction for the ground-truth ``graph`` (None: a part cannot be posed on it)."""
    first, then = _parts(template, graph, priors, keep)
    if not first or not then:
        return None
    (bind_a, _), (bind_b, _) = first[int(rng.integers(len(first)))], then[int(rng.integers(len(then)))]
    program = compose_programs(build_program(template.first, bind_a), build_program(template.then, bind_b))
    result = execute(program, graph)
    if result.status != Status.GOAL or not result.answer:
        return None
    for _ in range(20):
        va = template.first_texts[int(rng.integers(len(template.first_texts)))]
        vb = int(rng.integers(len(template.then.texts)))
        frame = int(rng.integers(len(template.frames)))
        a = realise(template.first.texts[va], fill_slots(template.first, bind_a, rng), rng)
        b = realise(template.then.texts[vb], fill_slots(template.then, bind_b, rng), rng)
        text = template.frames[frame].format(first=as_clause(a), then=as_clause(b))
        text = text[0].upper() + text[1:]
        if MIN_WORDS <= word_count(text) <= MAX_COMPOSED_WORDS:
            return Instruction(text, template.family, f"{template.family}#{va}.{vb}.{frame}", result.nodes,
                               result.answer, result.goal, result.target)
    return None
