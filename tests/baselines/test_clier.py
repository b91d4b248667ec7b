"""CLIER (state track): training is deterministic and resumes to the same bytes, checkpoints round-trip and
a mismatched one is refused in one line, the shipped checkpoints succeed through the public protocol
without any privileged input, and a program the executor cannot read ends as program_error."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("safetensors")

from shopvrb2.baselines.clier import data as clier_data  # noqa: E402
from shopvrb2.baselines.clier.agent import ClierAgent  # noqa: E402
from shopvrb2.baselines.clier.checkpoint import SHIPPED, CheckpointError, load_module  # noqa: E402
from shopvrb2.baselines.clier.train import TrainSettings, learning_rate, train_module  # noqa: E402
from shopvrb2.errors import InvalidInputError  # noqa: E402
from shopvrb2.evaluator.runner import InProcessAgent, run_episode  # noqa: E402
from shopvrb2.io.dataset import load_episodes  # noqa: E402
from shopvrb2.sim.simulation import Simulation  # noqa: E402
from shopvrb2.world.assembly import build_world  # noqa: E402

CLI = [sys.executable, "-m", "shopvrb2.cli"]


def _settings(root, module: str, **kw) -> TrainSettings:
    base = dict(module=module, data=str(root), fingerprint=clier_data.fingerprint(root), seed=3, epochs=2,
                batch_size=4 if module == "program" else 16, save_every=2)
    return TrainSettings(**{**base, **kw})


@pytest.mark.parametrize("module", ["program", "planner"])
def test_training_is_deterministic_and_resumes_to_the_same_bytes(small_dataset, tmp_path, module):
    settings = _settings(small_dataset, module)
    train_module(settings, tmp_path / "a")
    train_module(settings, tmp_path / "b")
    weights = (tmp_path / "a" / module / "model.safetensors").read_bytes()
    assert weights == (tmp_path / "b" / module / "model.safetensors").read_bytes()
    assert train_module(settings, tmp_path / "c", stop_after=4) is None, "interrupted after 4 steps"
    assert not (tmp_path / "c" / module / "model.safetensors").exists()
    card = train_module(settings, tmp_path / "c")
    assert (tmp_path / "c" / module / "model.safetensors").read_bytes() == weights
    assert card["dataset_fingerprint"] == settings.fingerprint and card["data_seed"] == 7
    other = train_module(_settings(small_dataset, module, seed=4), tmp_path / "d")
    assert (tmp_path / "d" / module / "model.safetensors").read_bytes() != weights, other["module"]


def test_the_cosine_schedule_falls_to_zero_and_resumes_to_the_same_bytes(small_dataset, tmp_path):
    settings = _settings(small_dataset, "planner", schedule="cosine")
    assert learning_rate(settings, 0, 10) == settings.lr and learning_rate(settings, 10, 10) == 0.0
    assert learning_rate(settings, 5, 10) == pytest.approx(settings.lr / 2)
    assert learning_rate(_settings(small_dataset, "planner"), 9, 10) == settings.lr, "constant by default"
    card = train_module(settings, tmp_path / "a")
    assert card["settings"]["schedule"] == "cosine"
    assert train_module(settings, tmp_path / "b", stop_after=3) is None
    train_module(settings, tmp_path / "b")
    weights = (tmp_path / "a" / "planner" / "model.safetensors").read_bytes()
    assert (tmp_path / "b" / "planner" / "model.safetensors").read_bytes() == weights
    train_module(_settings(small_dataset, "planner"), tmp_path / "c")
    assert (tmp_path / "c" / "planner" / "model.safetensors").read_bytes() != weights


def test_resume_with_other_settings_is_refused(small_dataset, tmp_path):
    train_module(_settings(small_dataset, "planner"), tmp_path, stop_after=1)
    with pytest.raises(Exception, match="other settings"):
        train_module(_settings(small_dataset, "planner", lr=0.1), tmp_path)


def test_a_checkpoint_round_trips(small_dataset, tmp_path):
    settings = _settings(small_dataset, "planner", epochs=1)
    train_module(settings, tmp_path)
    state = torch.load(tmp_path / "planner" / "train-state.pt", weights_only=False)
    model, card = load_module(tmp_path / "planner", "planner")
    best = state["progress"]["best_weights"]
    assert all(torch.equal(v, best[k]) for k, v in model.state_dict().items())
    assert card["module"] == "planner" and card["config"] == model.config


@pytest.mark.parametrize("edit, words", [
    (lambda c: c.update(actions=c["actions"][::-1]), "action vocabulary"),
    (lambda c: c.update(object_features=c["object_features"][:-1]), "object features"),
    (lambda c: c["config"].update(d_model=16), "do not match the card's shapes"),
    (lambda c: c.update(module="program"), "expected 'planner'"),
])
def test_a_card_that_does_not_match_the_code_is_refused(small_dataset, tmp_path, edit, words):
    train_module(_settings(small_dataset, "planner", epochs=1), tmp_path)
    path = tmp_path / "planner" / "card.json"
    card = json.loads(path.read_text())
    edit(card)
    path.write_text(json.dumps(card))
    with pytest.raises(CheckpointError, match=words):
        load_module(tmp_path / "planner", "planner")


def test_the_normaliser_splits_plurals_learned_from_the_training_texts():
    from shopvrb2.baselines.clier.tokens import PLURAL, plural_map, value_words, words

    plurals = plural_map(["Weigh the mugs.", "Pick up the mug", "Stack the glasses", "the glass thermos"])
    assert plurals == {"mugs": "mug", "glasses": "glass"}  # 'thermos' stays: its singular was never seen
    assert words("Weigh the Mugs, and the thermos!", plurals) == ["weigh", "the", "mug", PLURAL, "and", "the", "thermos"]
    pairs = [(words(t, plurals), p) for t, p in [("lift the red mug", ["filter_colour[red]", "pick_up"]),
                                                 ("lift the blue mug", ["filter_colour[blue]", "pick_up"])] * 5]
    assert value_words(pairs) == {"red", "blue"}  # 'lift', 'the', 'mug' carry no value of these programs


def _frame_words(frame: str) -> set[str]:
    import re

    return set(re.findall(r"[a-z]+", re.sub(r"<[A-Z0-9]+>", " ", frame).lower()))


def test_the_paraphrase_augmentation_leaves_the_heldout_phrasings_unseen(small_dataset):
    """CLIER's own training frames widen its reader without touching the held-out measure: none is a held-out
    frame, none uses a word that only the held-out frames use, and none brings a synonym."""
    from shopvrb2.generators.phrasings import heldout_phrasings
    from shopvrb2.generators.templates import builtin_templates

    own = heldout_phrasings(str(clier_data.PARAPHRASES))
    heldout = heldout_phrasings()["texts"]
    template_words = set().union(*(_frame_words(t) for template in builtin_templates(("stiffness",))
                                   for t in template.texts))
    heldout_only = set().union(*(_frame_words(t) for frames in heldout.values() for t in frames)) - template_words
    assert own["synonyms"] == {} and set(own["texts"]) == set(heldout)
    for family, frames in own["texts"].items():
        assert not set(frames) & set(heldout[family]), family
        for frame in frames:
            assert not _frame_words(frame) & heldout_only, (frame, _frame_words(frame) & heldout_only)
    for frame in own["compositions"]:
        assert not _frame_words(frame.replace("{first}", " ").replace("{then}", " ")) & heldout_only, frame
    tasks = clier_data.load_tasks(small_dataset, "train")
    pairs = clier_data.paraphrased_pairs(small_dataset, "train", seed=0)
    assert [program for _, program in pairs] == [clier_data.nodes_to_strings(t.program) for t in tasks]
    assert all(text != t.instruction for (text, _), t in zip(pairs, tasks, strict=True))


def test_composed_pairs_join_a_measurement_and_an_action_with_both_programs(small_dataset):
    from shopvrb2.programs.program import nodes_from_strings

    pairs = clier_data.program_pairs(small_dataset, "train") + clier_data.resampled_pairs(small_dataset, "train", 0)
    composed = clier_data.composed_pairs(pairs, 12, seed=0)
    assert len(composed) == 12
    assert composed == clier_data.composed_pairs(pairs, 12, seed=0) != clier_data.composed_pairs(pairs, 12, seed=1)
    programs = [program for _, program in pairs]
    for text, program in composed:
        cut = next(k for k, token in enumerate(program) if token.startswith("query_")) + 1
        first, then = program[:cut], program[cut:]
        assert first in programs and then in programs and not then[-1].startswith("query_"), program
        assert text[0].isupper() and "?" not in text, text
        assert len(nodes_from_strings(program)) == len(program)  # one valid program of two parts
    assert clier_data.composed_pairs([p for p in pairs if not p[1][-1].startswith("query_")], 5, seed=0) == []


def test_a_program_card_of_another_normaliser_is_refused(small_dataset, tmp_path):
    train_module(_settings(small_dataset, "program", epochs=1), tmp_path)
    path = tmp_path / "program" / "card.json"
    card = json.loads(path.read_text())
    assert card["tokeniser"] and isinstance(card["plurals"], dict) and card["extra_datasets"] == []
    path.write_text(json.dumps({**card, "tokeniser": "words-v1"}))
    with pytest.raises(CheckpointError, match="instruction normaliser"):
        load_module(tmp_path / "program", "program")


def test_the_program_trains_on_several_datasets(small_dataset, tmp_path):
    one = train_module(_settings(small_dataset, "program", epochs=1), tmp_path / "one")
    fingerprint = clier_data.fingerprint(small_dataset)
    two = train_module(_settings(small_dataset, "program", epochs=1, extra_data=(str(small_dataset),),
                                 extra_fingerprints=(fingerprint,)), tmp_path / "two")
    assert two["train_examples"] == 2 * one["train_examples"] and two["val_examples"] == 2 * one["val_examples"]
    assert two["extra_datasets"] == [{"dataset": "shop-vrb2", "data_seed": 7, "dataset_fingerprint": fingerprint,
                                      "dataset_counts": two["dataset_counts"]}]


def test_cli_refuses_a_bad_checkpoint_in_one_line(small_dataset, tmp_path):
    (tmp_path / "ckpt" / "planner").mkdir(parents=True)
    proc = subprocess.run([*CLI, "evaluate", "clier", "--data", str(small_dataset), "--checkpoint", str(tmp_path / "ckpt"),
                           "--out", str(tmp_path / "out")], capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 2 and "no card.json" in proc.stderr and proc.stderr.count("\n") == 1, proc.stderr


@pytest.mark.parametrize("args, words", [
    (["--data", "/nonexistent"], "no manifest.json"),
    (["--module", "foo"], "use program, planner, segmentation, attributes or all"),
    (["--module", "planner", "--proposals", "/nonexistent"], "only the attributes module"),
    (["--module", "attributes", "--proposals", "/nonexistent"], "no card.json"),
])
def test_cli_train_bad_input_is_one_line_and_exit_2(small_dataset, tmp_path, args, words):
    argv = [*CLI, "train", "clier", "--data", str(small_dataset), "--out", str(tmp_path / "ckpt"), *args]
    proc = subprocess.run(argv, capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 2 and words in proc.stderr and proc.stderr.count("\n") == 1, proc.stderr


def test_the_program_data_never_reads_private_files(small_dataset):
    with pytest.raises(InvalidInputError, match="withheld"):
        clier_data.program_pairs(small_dataset, "test")
    assert clier_data.load_demonstrations(small_dataset, "train")
    with pytest.raises(Exception, match="no public demonstrations"):
        clier_data.load_demonstrations(small_dataset, "test")


def test_training_reads_the_public_splits_through_datasets_and_no_private_file(small_dataset, tmp_path):
    """Both modules train from the shards ``datasets`` opens; an audit hook sees every file opened under the
    dataset folder: the public shards, never anything under private/ (which holds the test split's truth)."""
    opened: list[str] = []
    root = str(small_dataset)
    recording = [True]

    def hook(event, args):
        if recording[0] and event == "open" and isinstance(args[0], str | bytes) and root in str(args[0]):
            opened.append(str(args[0]))

    sys.addaudithook(hook)  # hooks cannot be removed; the flag switches this one off
    try:
        for module in ("program", "planner"):
            train_module(_settings(small_dataset, module, epochs=1), tmp_path)
    finally:
        recording[0] = False
    assert any("/data/train-" in p for p in opened) and any("/sequences/train-" in p for p in opened), opened
    assert not [p for p in opened if "/private/" in p], opened
    assert (small_dataset / "private").is_dir()


@pytest.fixture(scope="module")
def sim():
    return Simulation(build_world("shop-vrb2"))


def test_shipped_checkpoints_succeed_without_privileged_input(small_dataset, sim):
    """The committed checkpoints, loaded as a fresh clone would, on the 10 train episodes of a dataset they
    were not trained on; the agent is told no dataset path, so it cannot read any ground truth."""
    agent = ClierAgent(SHIPPED)
    scenes = load_episodes(small_dataset, "train", images=False)
    codes = [run_episode(sim, s, InProcessAgent(agent), track="state", seed=s.index)[0].code
             for s in scenes]
    assert sum(c in ("correct_answer", "task_success") for c in codes) >= 7, codes
    assert agent.stats["network"] > 0 and agent.stats["oracle_planner"] == 0


def test_an_unparseable_program_ends_as_program_error(small_dataset, sim):
    agent = ClierAgent(SHIPPED)
    agent.reader.tokens_for = lambda instruction: ["scene", "filter_colour", "<UNK>"]
    scene = load_episodes(small_dataset, "train", images=False)[0]
    result, _ = run_episode(sim, scene, InProcessAgent(agent), track="state", seed=1)
    assert result.code == "program_error" and result.primitives == 0


def test_a_program_the_executor_cannot_run_ends_as_program_error(small_dataset, sim):
    agent = ClierAgent(SHIPPED)
    agent.reader.tokens_for = lambda instruction: ["scene", "filter_colour[no-such-colour]", "pick_up"]
    scene = load_episodes(small_dataset, "train", images=False)[0]
    result, _ = run_episode(sim, scene, InProcessAgent(agent), track="state", seed=1)
    assert result.code == "program_error"


def test_planner_features_come_from_the_observation_alone(small_dataset):
    """Training features are built from the Observation an agent would have received: a raw wrist force
    (which issue-13 removes from what agents get) changes nothing, a flag the agent sees does."""
    from shopvrb2.baselines.clier.features import encode
    from shopvrb2.baselines.clier.graph import SubGoal

    keyframe = next(iter(clier_data.load_demonstrations(small_dataset, "train").values()))[2]
    observation = clier_data.as_observation(keyframe)
    goal = SubGoal("measure_weight", 0, members=(0,))
    forced = observation.model_copy(update={"robot": observation.robot.model_copy(update={"wrist_force": (1.0, 2.0, 30.0)})})
    assert all((a == b).all() for a, b in zip(encode(observation, goal), encode(forced, goal), strict=True))
    flipped = observation.objects[0].model_copy(update={"raised": not observation.objects[0].raised})
    changed = observation.model_copy(update={"objects": [flipped, *observation.objects[1:]]})
    assert not (encode(observation, goal)[1] == encode(changed, goal)[1]).all()


def test_every_done_label_has_the_goal_holding_in_the_planner_input(small_dataset):
    """The oracle stops where the goal check holds on what it observes; the planner's ``goal_holds`` input is
    that check on the same observation, so every ``done`` label comes with it set (and some others without)."""
    from shopvrb2.baselines.clier.features import ACTIONS, GOAL_FEATURES

    samples = clier_data.planner_samples(small_dataset, "train")
    holds = samples.goal[:, GOAL_FEATURES.index("goal_holds")] == 1.0
    done = samples.action == ACTIONS.index("done")
    assert done.any() and holds[done].all()
    assert not holds[~done].all()


def test_a_keyframe_after_a_failed_primitive_is_a_retry(small_dataset):
    """Retry keyframes (weighted in training) include those after a failed primitive; a clean one is not."""
    tasks = {t.scene_id: t for t in clier_data.load_tasks(small_dataset, "train")}
    scene_id, keyframes = next((k, v) for k, v in sorted(clier_data.load_demonstrations(small_dataset, "train").items())
                               if tasks[k].program and len(v) > 3)
    clean = clier_data.episode_samples(tasks[scene_id], keyframes)
    failed = keyframes[2].model_copy(update={"result": keyframes[2].result.model_copy(update={"success": False})})
    marked = clier_data.episode_samples(tasks[scene_id], [*keyframes[:2], failed, *keyframes[3:]])
    assert not clean[2][5] and marked[2][5]
    assert [s[5] for s in marked[3:]] == [s[5] for s in clean[3:]]


def test_retry_weight_changes_the_trained_planner(small_dataset, tmp_path):
    """The retry keyframes' loss weight reaches training (same seed, other weight: other bytes) when the
    split's retries (the small split has some); the weighted loss stays deterministic (the test above)."""
    assert clier_data.planner_samples(small_dataset, "train").retry.any()  # else the weight has nothing to act on
    train_module(_settings(small_dataset, "planner", epochs=1), tmp_path / "a")
    train_module(_settings(small_dataset, "planner", epochs=1, retry_weight=1.0), tmp_path / "b")
    assert ((tmp_path / "a" / "planner" / "model.safetensors").read_bytes()
            != (tmp_path / "b" / "planner" / "model.safetensors").read_bytes())


def test_the_planner_sees_and_targets_every_object_of_a_cluttered_scene(small_dataset):
    """Training keyframes have at most 5 objects; a scene of 8 (the clutter level) gets 8 object tokens, and
    the shipped planner points at the 8th when it is the one to weigh."""
    from shopvrb2.baselines.clier.agent import Planner
    from shopvrb2.baselines.clier.features import TRAIN_SLOTS, encode
    from shopvrb2.baselines.clier.graph import SubGoal

    keyframe = next(iter(clier_data.load_demonstrations(small_dataset, "train").values()))[0]
    observation = clier_data.as_observation(keyframe)
    objects = list(observation.objects)
    while len(objects) < 8:  # copies of the first ones, moved along x so that nothing overlaps
        o = objects[len(objects) - len(observation.objects)]
        shift = 0.3 * (1 + len(objects) // len(observation.objects))
        objects.append(o.model_copy(update={"index": len(objects), "position": (o.position[0] + shift, *o.position[1:]),
                                            "aabb_min": (o.aabb_min[0] + shift, *o.aabb_min[1:]),
                                            "aabb_max": (o.aabb_max[0] + shift, *o.aabb_max[1:])}))
    cluttered = observation.model_copy(update={"objects": objects})
    goal = SubGoal("measure_weight", 7, members=(7,))
    _, tokens, mask = encode(cluttered, goal)
    assert len(observation.objects) <= TRAIN_SLOTS and tokens.shape[0] == 8 and mask.all()
    assert tokens[7].any() and tokens[7].tolist() != tokens[7 - len(observation.objects)].tolist()  # primary flag
    action = Planner(SHIPPED / "planner")(cluttered, goal)
    assert action.target == 7, action


def test_gt_ablations_reach_the_agent_only_through_the_grants(small_dataset):
    """Without a grant the agent reads its own program; with the ``program`` grant it runs the granted
    ground-truth program and never loads its seq2seq; ``planner`` switches it to the oracle's planner."""
    from shopvrb2.evaluator.runner import Budgets, episode_info

    scene = load_episodes(small_dataset, "train", images=False)[0]
    plain = ClierAgent(SHIPPED)
    plain.reset(episode_info(scene, "state", 0, Budgets()))
    assert "reader" in plain.__dict__ and not plain.oracle_planner
    ablated = ClierAgent(SHIPPED)
    ablated.reset(episode_info(scene, "state", 0, Budgets(), grants=("program", "planner")))
    assert ablated.program == list(scene.program) and ablated.oracle_planner
    assert "reader" not in ablated.__dict__ and "planner" not in ablated.__dict__


def test_evaluate_gt_opens_the_named_grants(small_dataset, tmp_path):
    out = tmp_path / "gt"
    proc = subprocess.run([sys.executable, "-m", "shopvrb2.cli", "evaluate", "clier", "--data", str(small_dataset),
                           "--split", "train", "--episodes", "1", "--workers", "0", "--gt", "program",
                           "--out", str(out)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    metadata = json.loads((out / "metadata.json").read_text())
    assert metadata["grants"] == ["program"]
