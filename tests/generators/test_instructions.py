"""The instruction generator on many random scene graphs: every family, well posed, reproducible."""

import collections

import numpy as np
import pytest

from shopvrb2.errors import InvalidInputError, TemplateError
from shopvrb2.generators.config import SceneSettings
from shopvrb2.generators.instructions import MAX_WORDS, MIN_WORDS, generate_instruction
from shopvrb2.generators.language import matches, word_count
from shopvrb2.generators.templates import builtin_templates, load_template, resolve_families
from shopvrb2.programs import GraphObject, execute, nodes_from_strings, nodes_to_strings

TEMPLATES = builtin_templates()
SETTINGS = SceneSettings()


def random_graphs(n: int, seed: int = 0) -> list[list[GraphObject]]:
    """Scene graphs drawn with the scene generator's attribute rules (positions uniform, no physics)."""
    from shopvrb2.generators.sampling import sample_hidden_properties, sample_objects
    from shopvrb2.world.assembly import build_world

    world = build_world("shop-vrb2")
    rng = np.random.default_rng(seed)
    graphs = []
    while len(graphs) < n:
        draws = sample_hidden_properties(sample_objects(world.object_set, world, int(rng.integers(4, 6)), rng), SETTINGS, rng)
        if draws is None:
            continue
        graphs.append([GraphObject(i, d.spec.name, d.colour, d.material, float(rng.uniform(-0.3, 0.3)),
                                   d.spec.flag("stackable"), d.spec.flag("stack_base"), d.spec.flag("pickupable"),
                                   d.weight_g, d.stiffness) for i, d in enumerate(draws)])
    return graphs


@pytest.fixture(scope="module")
def generated():
    rng = np.random.default_rng(1)
    out = collections.defaultdict(list)
    for graph in random_graphs(400):
        for template in TEMPLATES:
            instruction = generate_instruction(template, graph, rng)
            if instruction is not None:
                out[template.family].append((graph, instruction))
    return out


def test_there_are_ten_families_in_table_order():
    assert [t.family for t in TEMPLATES] == [
        "measure_weight_single", "measure_weight_multi", "pick_up_weight", "move_single", "remove", "move_weight",
        "stack", "stack_weight", "stack_three", "stack_order"]


def test_every_family_is_generated_on_random_scenes(generated):
    for template in TEMPLATES:
        assert len(generated[template.family]) >= 40, template.family


def test_the_executor_reproduces_every_node_output(generated):
    total = 0
    for items in generated.values():
        for graph, instruction in items:
            replay = execute(nodes_from_strings(nodes_to_strings(instruction.program)), graph)
            assert replay.nodes == instruction.program
            assert (replay.answer, replay.goal, replay.target) == (instruction.answer, instruction.goal, instruction.target)
            total += 1
    assert total >= 2000


def test_instructions_are_well_posed(generated):
    for family, items in generated.items():
        for graph, ins in items:
            assert MIN_WORDS <= word_count(ins.text) <= MAX_WORDS, ins.text
            if ins.goal == "stack":
                assert len(set(ins.target)) == len(ins.target), "nothing is stacked on itself"
                assert graph[ins.target[-1]].stack_base and graph[ins.target[0]].stackable
                assert all(graph[i].stack_base and graph[i].stackable for i in ins.target[1:-1])
            if ins.goal.startswith("move_to"):
                side = ins.goal[8:-1]
                assert all(graph[i].table_part != side for i in ins.target), (family, ins.text)
            if family == "stack_order":
                weights = [graph[i].weight_g for i in ins.target]
                assert weights == sorted(weights), "heaviest at the bottom (last)"


def test_single_object_references_are_unambiguous(generated):
    for graph, ins in generated["stack"] + generated["measure_weight_single"] + generated["move_single"]:
        for k, node in enumerate(ins.program):
            if node.type == "scene":
                filters = []
                for later in ins.program[k + 1:]:
                    if not later.type.startswith("filter_") or later.type == "filter_table_part":
                        break
                    filters.append((later.type.removeprefix("filter_"), later.value))
                if filters and ins.family != "remove":
                    assert sum(matches(o, tuple(filters)) for o in graph) == 1, ins.text


def test_query_answers_are_the_weights_in_grams(generated):
    for graph, ins in generated["measure_weight_multi"]:
        assert len(ins.answer) >= 2 and all(w in {o.weight_g for o in graph} for w in ins.answer)


def test_synonyms_and_plurals_are_used(generated):
    texts = " ".join(ins.text for items in generated.values() for _, ins in items)
    assert any(word in texts for word in ("cup", "tumbler", "dish", "flask", "cutting board", "item", "clear"))
    assert "glasses" in texts and "objects" in texts


def test_the_same_rng_gives_the_same_instruction():
    graph = random_graphs(1, seed=5)[0]
    for template in TEMPLATES[:3]:
        a = generate_instruction(template, graph, np.random.default_rng(3))
        b = generate_instruction(template, graph, np.random.default_rng(3))
        assert a == b


def test_stiffness_extension_is_one_template_folder():
    templates = resolve_families("+stiffness", "muble")
    assert [t.family for t in templates][-2:] == ["pick_up_stiffness", "measure_stiffness_single"]
    # the default profile's balancing cannot pose the stiffness query: the extension adds only the choice
    assert [t.family for t in resolve_families("+stiffness")][-2:] == ["stack_order", "pick_up_stiffness"]
    with pytest.raises(InvalidInputError, match="cannot be posed in the 'default' weight profile"):
        resolve_families("+stiffness,measure_stiffness_single")
    rng = np.random.default_rng(0)
    made = [generate_instruction(templates[-2], g, rng) for g in random_graphs(200, seed=2)]
    made = [m for m in made if m is not None]
    assert made and all(any(n.type == "filter_stiffness" for n in m.program) for m in made)


@pytest.mark.parametrize("body, message", [
    ("family: x\\ntask: fly\\nparams: {}\\nprogram: [scene]\\ntexts: [hi]", "field 'task'"),
    ("family: x\\ntask: pick_up\\nparams: {OBJ1: object}\\nprogram: [scene, 'filter:OBJ1', pick_up]\\n"
     "texts: ['Pick up the <OBJ1>.']", "needs a UNIQUE or NON_UNIQUE constraint"),
    ("family: x\\ntask: pick_up\\nparams: {OBJ1: object}\\nconstraints: [{type: UNIQUE, target: OBJ1}]\\n"
     "program: [scene, 'filter:OBJ1', teleport]\\ntexts: ['Pick up the <OBJ1>.']", "unknown function 'teleport'"),
    ("family: x\\ntask: pick_up\\nparams: {OBJ1: object}\\nconstraints: [{type: UNIQUE, target: OBJ1}]\\n"
     "program: [scene, 'filter:OBJ1', pick_up]\\ntexts: ['Pick up the <OBJ2>.']", "unknown parameter <OBJ2>"),
    ("family: x\\ntask: pick_up\\nparams: {OBJ1: object}\\nconstraints: [{type: IS, target: OBJ1}]\\n"
     "program: [scene, pick_up]\\ntexts: ['Pick up the <OBJ1>.']", "IS needs 'flag'"),
])
def test_malformed_templates_name_file_template_and_field(tmp_path, body, message):
    path = tmp_path / "99_bad.yaml"
    path.write_text(body.replace("\\n", "\n"))
    with pytest.raises(TemplateError) as info:
        load_template(path)
    assert "99_bad.yaml" in str(info.value) and "template 'x'" in str(info.value) and message in str(info.value)


def test_a_stiffness_choice_is_balanced_on_the_gap_it_demands():
    """A skewed prior against a narrow one with the same median: unconditioned the hardest is a coin toss,
    but once the generator demands a 36 % gap the skewed one is nearly always the hardest (its long tail is
    far, its short one near), so the balance, conditioned on that gap, must refuse the choice."""
    from shopvrb2.generators.balance import _choice_too_easy
    from shopvrb2.generators.instructions import STIFFNESS_GAP

    rng = np.random.default_rng(0)
    log_skewed = rng.permutation(np.concatenate([np.linspace(-0.35, 0.0, 256), np.linspace(0.0, 2.0, 256)]))
    samples = np.stack([np.exp(log_skewed), np.exp(rng.permutation(np.linspace(-0.01, 0.01, 512)))])
    assert not _choice_too_easy(samples, largest=True)
    assert _choice_too_easy(samples, largest=True, min_gap=STIFFNESS_GAP)
