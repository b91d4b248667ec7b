"""The symbolic executor: answers, measurement sub-goals, goals, failures, and the string form."""

import pytest

from shopvrb2.errors import InvalidInputError
from shopvrb2.programs import GraphObject, Status, execute, nodes_from_strings, nodes_to_strings
from shopvrb2.programs.executor import with_measurement

GRAPH = [
    GraphObject(0, "mug", "red", "ceramic", -0.1, stackable=True, pickupable=True, weight_g=84.0),
    GraphObject(1, "mug", "blue", "ceramic", 0.2, stackable=True, pickupable=True, weight_g=96.0),
    GraphObject(2, "bowl", "white", "ceramic", 0.1, stackable=True, stack_base=True, pickupable=True, weight_g=180.0),
    GraphObject(3, "plate", "yellow", "ceramic", -0.2, stack_base=True, weight_g=264.0),
]


def run(strings, graph=GRAPH):
    return execute(nodes_from_strings(strings), graph)


def test_query_returns_the_weights_of_the_set():
    result = run(["scene", "filter_name[mug]", "query_weight"])
    assert result.status == Status.ANSWER and result.answer == [84.0, 96.0]
    assert [n.output for n in result.nodes] == [[0, 1, 2, 3], [0, 1], [0, 1]]


def test_unknown_weights_become_a_measure_subgoal_one_object_at_a_time():
    hidden = [GraphObject(o.index, o.name, o.colour, o.material, o.y, o.stackable, o.stack_base, o.pickupable)
              for o in GRAPH]
    program = ["scene", "filter_name[mug]", "filter_weight[heaviest]", "pick_up"]
    first = run(program, hidden)
    assert first.status == Status.SUBGOAL and first.subgoal == "measure_weight" and first.subgoal_target == 0
    second = run(program, with_measurement(hidden, 0, weight_g=84.0))
    assert second.subgoal_target == 1
    done = run(program, with_measurement(with_measurement(hidden, 0, weight_g=84.0), 1, weight_g=96.0))
    assert done.status == Status.GOAL and done.goal == "pick_up" and done.target == [1]


def test_stack_goals_list_objects_top_first():
    result = run(["scene", "filter_name[mug]", "order_weight[ascending]", "scene", "filter_name[plate]", "stack"])
    assert result.status == Status.GOAL and result.goal == "stack" and result.target == [0, 1, 3]


def test_move_to_and_table_parts():
    result = run(["scene", "filter_table_part[left]", "filter_material[ceramic]", "move_to[right]"])
    assert result.goal == "move_to[right]" and result.target == [0, 3]


@pytest.mark.parametrize("program, reason", [
    (["scene", "filter_colour[green]", "query_weight"], "selects no object"),
    (["scene", "filter_name[mug]", "scene", "filter_name[mug]", "stack"], "stacked on itself"),
    (["scene", "filter_name[mug]", "pick_up"], "exactly one object"),
    (["scene", "filter_name[mug]"], "not a query or an action"),
])
def test_failures_carry_a_reason(program, reason):
    result = run(program)
    assert result.status == Status.FAILURE and reason in result.reason


def test_unknown_functions_and_bad_arguments_fail():
    from shopvrb2.programs import ProgramNode

    assert "unknown function" in execute([ProgramNode(type="scene"), ProgramNode(type="teleport", inputs=[0])], GRAPH).reason
    assert "bad argument" in execute([ProgramNode(type="scene"), ProgramNode(type="move_to", inputs=[0], value="up")], GRAPH).reason
    with pytest.raises(InvalidInputError, match="value must be one of left, right"):
        nodes_from_strings(["scene", "move_to[up]"])


def test_string_form_round_trips():
    strings = ["scene", "filter_colour[red]", "filter_name[soda can]", "filter_weight[lightest]", "scene",
               "filter_name[plate]", "stack"]
    nodes = nodes_from_strings(strings)
    assert nodes_to_strings(nodes) == strings
    assert nodes[-1].inputs == [3, 5] and nodes[4].inputs == [] and nodes[2].inputs == [1]
    assert nodes_from_strings(nodes_to_strings(nodes)) == nodes


def test_a_composed_program_measures_then_returns_the_goal_with_the_answer():
    hidden = [GraphObject(o.index, o.name, o.colour, o.material, o.y, o.stackable, o.stack_base, o.pickupable)
              for o in GRAPH]
    program = ["scene", "filter_colour[red]", "query_weight", "scene", "filter_colour[blue]", "scene",
               "filter_name[bowl]", "stack"]
    nodes = nodes_from_strings(program)
    assert nodes[-1].inputs == [4, 6], "the action part's stack reads only its own branches"
    first = run(program, hidden)
    assert first.status == Status.SUBGOAL and first.subgoal_target == 0
    result = run(program, with_measurement(hidden, 0, weight_g=84.0))
    assert result.status == Status.GOAL and result.goal == "stack" and result.target == [1, 2]
    assert result.answer == [84.0]


def test_a_composed_program_has_one_action_last_and_each_part_starts_with_scene():
    action_first = run(["scene", "filter_colour[red]", "pick_up", "scene", "filter_colour[blue]", "query_weight"])
    assert action_first.status == Status.FAILURE and "last part" in action_first.reason
    no_scene = run(["scene", "filter_colour[red]", "query_weight", "filter_colour[blue]", "pick_up"])
    assert no_scene.status == Status.FAILURE and "starts with scene" in no_scene.reason
