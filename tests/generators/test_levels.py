"""Generalisation levels: held out means held out (no train row has a held-out combination, phrasing,
instance or composed task), each level split regenerates to the same bytes, it is private like test, and
the oracle solves it."""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest

from shopvrb2.catalog import get_object_set
from shopvrb2.errors import InvalidInputError
from shopvrb2.evaluator.evaluate import EvaluationConfig, evaluate
from shopvrb2.generators.config import GenerateConfig, SceneSettings
from shopvrb2.generators.instructions import generate_instruction
from shopvrb2.generators.levels import load_levels, policy_for, resolve_levels
from shopvrb2.generators.phrasings import heldout_phrasings
from shopvrb2.generators.pipeline import generate, make_shard, plan
from shopvrb2.generators.templates import builtin_templates
from shopvrb2.io.dataset import load, load_episodes
from shopvrb2.io.manifest import read_manifest
from shopvrb2.io.shards import sha256_file
from shopvrb2.programs.executor import GraphObject
from shopvrb2.programs.program import TERMINALS

FAMILIES = "measure_weight_single,remove,stack"
LEVELS = GenerateConfig(scenes=8, seed=12, shard_size=4, split_ratios=(6.0, 1.0, 1.0), families=FAMILIES,
                        levels=("all",), level_episodes=1, sequences=False,
                        scene=SceneSettings(width=160, height=120))
COMBOS = frozenset().union(*(level.combos() for level in load_levels()))
INSTANCES = frozenset().union(*(level.instances() for level in load_levels()))


@pytest.fixture(scope="module")
def level_dataset(tmp_path_factory):
    out = tmp_path_factory.mktemp("levels") / "levels"
    generate(LEVELS, out, workers=0)
    return out


def _combos(scene) -> set[tuple[str, str, str]]:
    return {(o.name, o.material, o.colour) for o in scene.objects}


def _frame_pattern(frame: str) -> re.Pattern:
    text = re.sub(r"\\\[[^\]]*\\\]", ".*", re.escape(frame))
    return re.compile(re.sub(r"<[A-Z0-9]+>", ".+", text).replace(r"\ ", r"\s*"), re.IGNORECASE)


def test_a_family_no_set_of_the_drawn_size_can_pose_is_posed_on_more_objects(monkeypatch):
    """A split whose sets of the drawn 4 objects never serve it (here: a policy that accepts only sets of 5 or
    more, as a held-out combination a weight-ordered stack must refer to did on scene 1149 of a 50-per-family
    level run) gets a set of 5 after ``MAX_OBJECT_SETS`` draws, instead of stopping generation."""
    from shopvrb2.generators import scenes
    from shopvrb2.generators.levels import SamplingPolicy

    class FiveOrMore(SamplingPolicy):
        def accepts(self, draws) -> bool:
            return len(draws) >= 5

    monkeypatch.setattr(scenes, "MAX_OBJECT_SETS", 50)
    settings = SceneSettings(width=160, height=120)
    seed = 12
    index = next(i for i in range(100) if scenes.scene_rng(seed, i, 0).integers(settings.min_objects,
                                                                            settings.max_objects + 1) == 4)
    template = next(t for t in builtin_templates() if t.family == "stack")
    generator = scenes.SceneGenerator("shop-vrb2", settings)
    try:
        scene = generator.make(index, seed, "test", template, FiveOrMore())
    finally:
        generator.close()
    assert len(scene.objects) == 5 and scene.family == "stack" and scene.instruction
    assert scene.instruction_resamples >= 50


def test_levels_resolve_by_name_or_number_and_unknown_ones_are_refused():
    assert [lv.name for lv in resolve_levels("2,clutter")] == ["heldout_combinations", "clutter"]
    assert resolve_levels("") == ()
    with pytest.raises(InvalidInputError, match="unknown level 'nine'"):
        resolve_levels("nine")
    with pytest.raises(ValueError, match="no held-out frames"):
        GenerateConfig(levels=("heldout_phrasings",), families="+stiffness")
    with pytest.raises(ValueError, match="held-out instances"):
        GenerateConfig(dataset="shop-vrb2-instances")
    with pytest.raises(ValueError, match="level long_horizon composes two generated families"):
        GenerateConfig(levels=("6",), families="stack,remove")


def test_without_levels_the_recorded_settings_are_unchanged():
    assert "levels" not in GenerateConfig().recorded()
    assert GenerateConfig(levels=("3",)).recorded()["levels"] == ["heldout_phrasings"]


def test_the_policy_never_draws_a_heldout_combination_outside_its_level():
    from shopvrb2.generators.pipeline import _generator
    from shopvrb2.generators.sampling import sample_objects

    world = _generator("shop-vrb2", SceneSettings()).world
    levels = load_levels()
    train, level = policy_for("train", levels), policy_for("heldout_combinations", levels)
    rng = np.random.default_rng(0)
    free = [(d.spec.name, d.material, d.colour) for _ in range(300)
            for d in sample_objects(world.object_set, world, 5, rng)]
    assert COMBOS & set(free), "without the policy the held-out combinations do occur"
    kept = [(d.spec.name, d.material, d.colour) for _ in range(300)
            for d in sample_objects(world.object_set, world, 5, rng, train.allowed)]
    assert not COMBOS & set(kept)
    assert {n for n, _, _ in kept} == {n for n, _, _ in free}, "every category still occurs in train"
    assert level.excluded == frozenset() and level.required == COMBOS


def test_train_instructions_never_use_a_heldout_frame_or_synonym():
    data = heldout_phrasings()
    frames = [_frame_pattern(f) for fs in data["texts"].values() for f in fs]
    synonyms = {w for table in data["synonyms"].values() for words in table.values() for w in words}
    names = ["mug", "bowl", "plate", "glass", "food box", "thermos", "chopping board"]
    colours = ["red", "blue", "green", "white", "black"]
    materials = ["plastic", "ceramic", "wooden", "glass"]
    rng = np.random.default_rng(1)
    texts = []
    for _ in range(60):
        graph = [GraphObject(i, names[int(rng.integers(len(names)))], colours[int(rng.integers(len(colours)))],
                             materials[int(rng.integers(len(materials)))], float(rng.uniform(-0.3, 0.3)), True, True,
                             True, float(rng.uniform(50, 900)), 500.0) for i in range(5)]
        for template in builtin_templates():
            instruction = generate_instruction(template, graph, rng)
            if instruction is not None:
                texts.append(instruction.text)
    assert len(texts) > 300
    for text in texts:
        assert not any(p.fullmatch(text) for p in frames), text
        assert not any(re.search(rf"\b{re.escape(s)}\b", text, re.IGNORECASE) for s in synonyms), text


def test_heldout_means_held_out_in_the_generated_splits(level_dataset):
    manifest = read_manifest(level_dataset)
    assert [lv.name for lv in manifest.levels] == [lv.name for lv in load_levels()]
    assert all(manifest.split_kind(lv.name) == "reproducible" for lv in manifest.levels)
    assert len(INSTANCES) >= 8 and not INSTANCES & set(get_object_set("shop-vrb2").by_key)
    composed = {f"{a}_then_{b}" for a, b in load_levels()[-1].compositions}
    for split in ("train", "val", "test", "novel_placements", "heldout_combinations", "heldout_phrasings",
                  "heldout_instances", "clutter", "long_horizon"):
        for scene in load_episodes(level_dataset, split, images=False):
            assert (split == "heldout_combinations") == bool(_combos(scene) & COMBOS), (split, scene.scene_id)
            assert (split == "heldout_instances") == bool({o.model for o in scene.objects} & INSTANCES), split
            parts = sum(node.type in TERMINALS for node in scene.program)
            assert parts == (2 if split == "long_horizon" else 1), (split, scene.program)
            assert (split == "long_horizon") == (scene.family in composed) == bool(scene.goal and scene.answer)
    families = {s.family for s in load_episodes(level_dataset, "long_horizon", images=False)}
    assert families == {"measure_weight_single_then_stack", "measure_weight_single_then_remove"}
    frames = heldout_phrasings()["texts"]
    for scene in load_episodes(level_dataset, "heldout_phrasings", images=False):
        assert any(_frame_pattern(f).fullmatch(scene.instruction) for f in frames[scene.family]), scene.instruction
    for scene in load_episodes(level_dataset, "clutter", images=False):
        assert 6 <= len(scene.objects) <= 8


def test_level_splits_withhold_their_ground_truth_like_test(level_dataset):
    for level in load_levels():
        for scene in load(level_dataset, level.name):
            assert scene.ground_truth_withheld and not scene.family and not scene.program and not scene.goal
            assert all(o.weight_g is None and o.stiffness is None for o in scene.objects)


def test_each_level_regenerates_to_the_same_bytes(level_dataset, tmp_path):
    manifest = {s.path: s.sha256 for s in read_manifest(level_dataset).shards}
    for task in plan(LEVELS, level_dataset):
        if task.split in ("heldout_combinations", "heldout_phrasings", "heldout_instances", "clutter", "long_horizon"):
            again = dataclasses.replace(task, path=tmp_path / "data" / task.path.name)
            make_shard(again)
            assert sha256_file(again.path) == manifest[task.path.relative_to(level_dataset).as_posix()], task.split


def test_the_oracle_solves_every_level(level_dataset, tmp_path):
    counts = read_manifest(level_dataset).counts
    assert counts["long_horizon"] == 2, "one episode of each composition of the generated families"
    for level in load_levels():
        run = evaluate(EvaluationConfig(agent="oracle", root=str(level_dataset), split=level.name, chunk_size=3),
                       tmp_path / level.name, workers=0)
        assert len(run.results) == counts[level.name]
        assert all(r.success for r in run.results), (level.name, [r.code for r in run.results])


def test_info_lists_the_levels(level_dataset):
    from typer.testing import CliRunner

    from shopvrb2.cli import app

    run = CliRunner().invoke(app, ["info", str(level_dataset)], env={"COLUMNS": "200"})
    assert run.exit_code == 0, run.output
    for level in load_levels():
        assert f"level {level.number} {level.name} ({level.title})" in run.output


def test_a_composed_task_needs_the_answer_and_the_goal(level_dataset):
    from shopvrb2.evaluator.evaluate import worker_simulation
    from shopvrb2.evaluator.protocol import answer, done
    from shopvrb2.evaluator.runner import InProcessAgent, run_episode

    class Ends:
        def __init__(self, action):
            self.action = action

        def reset(self, episode):
            pass

        def act(self, observation):
            return self.action

    scene = load_episodes(level_dataset, "long_horizon", images=False)[0]
    sim = worker_simulation(scene.dataset)
    truth, _ = run_episode(sim, scene, InProcessAgent(Ends(answer(*scene.answer))), track="state", seed=1)
    assert truth.code == "task_failure", "the true answer alone does not do the action"
    said_done, _ = run_episode(sim, scene, InProcessAgent(Ends(done())), track="state", seed=1)
    assert said_done.code == "incorrect_answer"


def test_clier_ends_a_composed_task_with_its_answer_once_the_action_is_done(level_dataset):
    """With the reader's program the ground truth's, CLIER's planner does the action and the agent's final
    action is the query's answer, not ``done`` (which a composed task fails)."""
    pytest.importorskip("torch")
    from shopvrb2.baselines.clier.agent import ClierAgent
    from shopvrb2.baselines.clier.checkpoint import SHIPPED
    from shopvrb2.evaluator.evaluate import worker_simulation
    from shopvrb2.evaluator.runner import InProcessAgent, run_episode
    from shopvrb2.programs import nodes_to_strings

    scene = next(s for s in load_episodes(level_dataset, "long_horizon", images=False) if s.family.endswith("_then_remove"))
    agent = ClierAgent(SHIPPED)
    agent.reader.tokens_for = lambda instruction: nodes_to_strings(scene.program)
    result, actions = run_episode(worker_simulation(scene.dataset), scene, InProcessAgent(agent), track="state", seed=1)
    assert result.success and result.code == "task_success", result
    assert actions[-1].action.kind == "answer" and agent.stats["network"] > 0


def _env_action(primitive: str, target: int, side: str) -> dict:
    from shopvrb2.env import MAX_OBJECTS
    from shopvrb2.records import PRIMITIVES

    where = MAX_OBJECTS + ("left", "right").index(side) if side else target
    return {"primitive": PRIMITIVES.index(primitive), "target": where, "answer": np.zeros(MAX_OBJECTS), "answer_count": 0}


def _env_answer(values: list[float]) -> dict:
    from shopvrb2.env import ANSWER, MAX_OBJECTS

    padded = np.zeros(MAX_OBJECTS)
    padded[:len(values)] = values
    return {"primitive": ANSWER, "target": 0, "answer": padded, "answer_count": len(values)}


def test_the_gym_env_rewards_a_composed_task_for_the_answer_with_the_goal(level_dataset):
    import shopvrb2
    from shopvrb2.generators.demonstrations import demonstrate
    from shopvrb2.sim.simulation import Simulation
    from shopvrb2.world.assembly import build_world

    scene = next(s for s in load_episodes(level_dataset, "long_horizon", images=False) if s.family.endswith("_then_stack"))
    env = shopvrb2.make_env(scene)
    env.reset(seed=1)
    *_, terminated, _, info = env.step(_env_answer(list(scene.answer)))
    assert terminated and not info["success"], "the true answer alone does not do the action"

    demo = demonstrate(Simulation(build_world(scene.dataset)), scene, seed=1)
    obs, _ = env.reset(seed=1)
    for keyframe in demo.keyframes[1:]:
        obs, reward, terminated, _, _ = env.step(_env_action(keyframe.action.primitive, keyframe.action.target,
                                                              keyframe.action.side))
        assert reward == 0.0 and not terminated, "the goal alone does not finish a composed task"
    weighed = [int(i) for i in scene.program[[n.type for n in scene.program].index("query_weight")].output]
    measured = [float(obs["objects"][i, 17]) for i in weighed]  # column 17: the measured weight
    assert all(m > 0 for m in measured), "the demonstration weighed the queried object"
    _, reward, terminated, _, _ = env.step(_env_answer(measured))
    assert terminated and reward == 1.0
    env.close()


def test_the_gym_env_holds_a_cluttered_scene(level_dataset):
    import shopvrb2

    scene = max(load_episodes(level_dataset, "clutter", images=False), key=lambda s: len(s.objects))
    env = shopvrb2.make_env(scene)
    obs, _ = env.reset(seed=0)
    assert len(scene.objects) >= 6 and obs["objects"][:, -1].sum() == len(scene.objects)
    env.close()


def test_a_composed_task_exports_to_muble_with_both_parts_and_imports_back(level_dataset, tmp_path):
    from shopvrb2.generators.demonstrations import demonstrate
    from shopvrb2.io.convert import export_muble
    from shopvrb2.io.muble import read_instructions
    from shopvrb2.io.muble_sequences import sequence_to_muble
    from shopvrb2.sim.simulation import Simulation
    from shopvrb2.world.assembly import build_world

    report = export_muble(level_dataset, "long_horizon", tmp_path, include_private=True)
    assert any(line.startswith("2 composed episodes") for line in report.unexpressed), report.unexpressed
    scenes = {s.instruction: s for s in load_episodes(level_dataset, "long_horizon", images=False)}
    back = read_instructions(tmp_path / "long_horizon_instructions.json")
    assert len(back) == len(scenes)
    for item in back:
        scene = scenes[item.task["instruction"]]
        assert (item.task["answer"], item.task["goal"], item.task["target"]) == (scene.answer, scene.goal, scene.target)

    scene = next(iter(scenes.values()))
    demo = demonstrate(Simulation(build_world(scene.dataset)), scene, seed=1)
    doc, _, _ = sequence_to_muble(scene, demo.keyframes)
    assert doc["info"]["task"]["task"].startswith(scene.goal.split("[")[0]) and \
        doc["info"]["shopvrb2"]["answer"] == scene.answer
