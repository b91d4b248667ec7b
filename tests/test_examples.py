"""The example agents of docs/agents.md, run as a user would: each on real episodes, by file path."""

from __future__ import annotations

import collections
import importlib.util
from pathlib import Path

import numpy as np
import pytest

from shopvrb2.evaluator.evaluate import ChunkTask, EvaluationConfig, run_chunk, worker_simulation
from shopvrb2.evaluator.loading import load_agent_factory
from shopvrb2.evaluator.runner import InProcessAgent, run_episode
from shopvrb2.generators.instructions import generate_instruction
from shopvrb2.generators.templates import builtin_templates
from shopvrb2.io.dataset import load_episodes
from shopvrb2.programs import GraphObject, execute
from shopvrb2.records import VisibleObject

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def _module(name: str):
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def train(small_dataset):
    return load_episodes(small_dataset, "train", images=False)


def test_the_state_example_parses_every_family_of_generated_instructions():
    from shopvrb2.generators.config import SceneSettings
    from shopvrb2.generators.sampling import sample_hidden_properties, sample_objects
    from shopvrb2.world.assembly import build_world

    parse = _module("state_agent").parse
    world, rng = build_world("shop-vrb2"), np.random.default_rng(4)
    checked = collections.Counter()
    while len(checked) < 12 or min(checked.values()) < 8:
        draws = sample_hidden_properties(sample_objects(world.object_set, world, int(rng.integers(4, 6)), rng),
                                         SceneSettings(), rng)
        if draws is None:
            continue
        graph = [GraphObject(i, d.spec.name, d.colour, d.material, float(rng.uniform(-0.3, 0.3)), d.spec.flag("stackable"),
                             d.spec.flag("stack_base"), d.spec.flag("pickupable"), d.weight_g, d.stiffness)
                 for i, d in enumerate(draws)]
        objects = [VisibleObject(index=o.index, name=o.name, shape="", size="", material=o.material, colour=o.colour)
                   for o in graph]
        for template in builtin_templates(("stiffness",)):
            instruction = generate_instruction(template, graph, rng)
            if instruction is None:
                continue
            program = parse(instruction.text, objects)
            assert program is not None, instruction.text
            result = execute(program, graph)
            assert (result.answer, result.goal, result.target) == (instruction.answer, instruction.goal,
                                                                   instruction.target), instruction.text
            checked[template.family] += 1


@pytest.mark.parametrize("family", ["measure_weight_multi", "remove", "stack_weight", "stack_order"])
def test_the_state_example_carries_out_tasks(train, family):
    scene = next(s for s in train if s.family == family)
    agent = InProcessAgent(load_agent_factory(str(EXAMPLES / "state_agent.py"))())
    result, _ = run_episode(worker_simulation(scene.dataset), scene, agent, track="state", seed=3)
    assert result.success, (scene.instruction, result.code, result.detail)


def test_the_vision_example_weighs_the_object_of_the_colour_named(small_dataset, train):
    def unique_matte(scene):
        # opaque, one of its colour, matte and upright: the minimal example back-projects the top it sees (no
        # specular metal, no flat plate or tray, no tall thermos, whose approach from this estimate times out)
        colours = collections.Counter(o.colour for o in scene.objects)
        return [o for o in scene.objects if o.rgba[3] == 1.0 and colours[o.colour] == 1 and o.material != "metal"
                and o.name in ("mug", "bowl", "soda can", "glass")]

    scene, target = next((s, unique_matte(s)[0]) for s in train if unique_matte(s))
    task = scene.model_copy(update={"instruction": f"How much does the {target.colour} {target.name} weigh?",
                                    "answer": [target.weight_g]})
    # evaluation seed 3: the scale's zero offsets of these episodes stay within 1.1 σ. Seed 0 drew 2.8 σ for
    # scene 1, and at the sensor's 3 σ tolerance that misses even the oracle's reading (the sensor's own
    # miss rate is bench/sensors.py's figure; this test is about the path, not the draw)
    config = EvaluationConfig(agent=str(EXAMPLES / "vision_agent.py"), root=str(small_dataset), split="train",
                              track="vision", isolation="inline", seed=3)
    result = run_chunk(ChunkTask(config, [task], {})).results[0]
    assert result.code == "correct_answer", (task.instruction, result.detail)


def test_the_vision_example_finds_every_opaque_object_where_it_is(small_dataset, train):
    vision = _module("vision_agent")
    scene = train[0]
    config = EvaluationConfig(agent=f"{Path(__file__).parent / 'evaluator' / 'experience_agents.py'}:Records",
                              root=str(small_dataset), split="train", track="vision", isolation="inline")
    run_chunk(ChunkTask(config, [scene], {}))
    import sys

    info, observation = sys.modules["shopvrb2_agent_experience_agents"].Records.seen[-2:]
    estimates = [e for _, e in vision.blobs(info.camera, observation)]
    for o in scene.objects:
        if o.rgba[3] < 1.0:
            continue  # glass: the depth camera sees through it
        assert any(np.all(np.asarray(e.position[:2]) >= np.asarray(o.aabb_min[:2]) - 0.02)
                   and np.all(np.asarray(e.position[:2]) <= np.asarray(o.aabb_max[:2]) + 0.02) for e in estimates), o.name
