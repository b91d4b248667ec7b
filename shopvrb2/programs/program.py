"""Program nodes ``{type, inputs, value, output}`` and the string form ``filter_colour[red]`` (lossless).

A program is a list of nodes in execution order. ``scene`` starts a branch; every other node reads the node
before it, except ``stack``, which reads the last node of every branch of its part (its output is top first).
A composed program (generalisation level 6) chains parts: after a query or an action, a ``scene`` starts the
next part, whose ``stack`` reads only its own branches.
"""

from __future__ import annotations

import re

from shopvrb2.errors import InvalidInputError
from shopvrb2.records import ProgramNode

#: function name → the values it accepts (None: takes no value)
FUNCTIONS: dict[str, tuple[str, ...] | None] = {
    "scene": None,
    "filter_colour": ("*",),
    "filter_material": ("*",),
    "filter_name": ("*",),
    "filter_table_part": ("left", "right"),
    "filter_weight": ("lightest", "heaviest"),
    "filter_stiffness": ("softest", "hardest"),
    "order_weight": ("ascending", "descending"),
    "query_weight": None,
    "query_stiffness": None,
    "pick_up": None,
    "move_to": ("left", "right"),
    "stack": None,
}
#: the functions that end a part: a query (an answer) or an action (a goal)
TERMINALS = frozenset({"query_weight", "query_stiffness", "pick_up", "move_to", "stack"})
_STRING = re.compile(r"^(?P<type>[a-z_]+)(\[(?P<value>[^\[\]]+)\])?$")


def check_node(node_type: str, value: str, where: str = "program") -> None:
    """Raise :class:`InvalidInputError` for an unknown function or a value it does not accept."""
    if node_type not in FUNCTIONS:
        raise InvalidInputError(f"{where}: unknown function {node_type!r}; known: {', '.join(FUNCTIONS)}")
    allowed = FUNCTIONS[node_type]
    if allowed is None and value:
        raise InvalidInputError(f"{where}: {node_type} takes no value, got [{value}]")
    if allowed is not None and not value:
        raise InvalidInputError(f"{where}: {node_type} needs a value")
    if allowed is not None and allowed != ("*",) and value not in allowed:
        raise InvalidInputError(f"{where}: {node_type}[{value}]: value must be one of {', '.join(allowed)}")


def link_inputs(types: list[str]) -> list[list[int]]:
    """The ``inputs`` of each node of a linear program with branches (see module docstring)."""
    inputs, branch_ends = [], []
    for i, node_type in enumerate(types):
        if node_type == "scene":
            if i > 0 and types[i - 1] in TERMINALS:
                branch_ends = []  # a new part: its stack reads only its own branches
            elif i > 0:
                branch_ends.append(i - 1)
            inputs.append([])
        elif node_type == "stack":
            inputs.append(branch_ends + [i - 1])
        else:
            inputs.append([i - 1])
    return inputs


def nodes_from_strings(strings: list[str]) -> list[ProgramNode]:
    """Parse ``["scene", "filter_colour[red]", ...]`` into nodes (outputs empty)."""
    parsed = []
    for k, text in enumerate(strings):
        match = _STRING.match(text.strip())
        if not match:
            raise InvalidInputError(f"program node {k}: cannot parse {text!r}; expected name or name[value]")
        check_node(match["type"], match["value"] or "", f"program node {k}")
        parsed.append((match["type"], match["value"] or ""))
    links = link_inputs([t for t, _ in parsed])
    return [ProgramNode(type=t, value=v, inputs=links[i]) for i, (t, v) in enumerate(parsed)]


def nodes_to_strings(nodes: list[ProgramNode]) -> list[str]:
    """The string form of a program (``nodes_from_strings`` inverts it, outputs aside)."""
    return [str(node) for node in nodes]
