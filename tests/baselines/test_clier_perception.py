"""CLIER on the vision track: the committed perception checkpoints on freshly generated keyframes, training
is deterministic for a seed, the ``--gt`` switches replace exactly the module they name, and the vision
agent runs episodes through the real evaluator."""

from __future__ import annotations

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("safetensors")

from shopvrb2.baselines.clier import data as clier_data  # noqa: E402
from shopvrb2.baselines.clier.agent import GRANT_OF, ClierAgent, parse_gt  # noqa: E402
from shopvrb2.baselines.clier.checkpoint import SHIPPED, load_module  # noqa: E402
from shopvrb2.baselines.clier.perception import samples  # noqa: E402
from shopvrb2.baselines.clier.perception.attributes import ATTRIBUTES  # noqa: E402
from shopvrb2.baselines.clier.perception.metrics import recall_at  # noqa: E402
from shopvrb2.baselines.clier.perception.perceive import Perception  # noqa: E402
from shopvrb2.baselines.clier.train import TrainSettings, train_module  # noqa: E402
from shopvrb2.baselines.clier.vision import VisionScene  # noqa: E402
from shopvrb2.evaluator.runner import Budgets, InProcessAgent, episode_info, observe, run_episode  # noqa: E402
from shopvrb2.generators.demonstrations import KeyframeCamera  # noqa: E402
from shopvrb2.io.dataset import load_episodes  # noqa: E402
from shopvrb2.sim.simulation import Simulation  # noqa: E402
from shopvrb2.world.assembly import build_world  # noqa: E402


@pytest.fixture(scope="module")
def perception() -> Perception:
    segmentation, _ = load_module(SHIPPED / "segmentation", "segmentation")
    attributes, card = load_module(SHIPPED / "attributes", "attributes")
    return Perception(segmentation, attributes, card["labels"])


def test_shipped_perception_meets_its_goals_on_fresh_keyframes(small_dataset, perception):
    """Keyframes of a dataset the checkpoints never saw (another seed): recall at IoU 0.5, attribute
    accuracy of the matched instances and the median position error, with a margin for ~20 frames."""
    truth, found, right, seen, errors = [], [], 0, 0, []
    for frame in samples.frames(small_dataset, "train", every=5):
        detections = perception.frame(frame.camera, frame.keyframe.image.bytes, frame.keyframe.depth.bytes)
        gts = [(i, m) for i, m in enumerate(frame.masks) if m.any()]
        truth.append([m for _, m in gts])
        found.append([d.mask for d in detections])
        for i, g in gts:
            ious = [(g & d.mask).sum() / (g | d.mask).sum() for d in detections]
            if ious and max(ious) >= 0.5:
                d = detections[int(np.argmax(ious))]
                seen += len(ATTRIBUTES)
                right += sum(d.attributes[a] == getattr(frame.objects[i], a) for a in ATTRIBUTES)
                if not frame.keyframe.objects[i].in_gripper:
                    errors.append(np.linalg.norm(np.subtract(d.pose.position, frame.keyframe.objects[i].position)))
    assert len(truth) >= 15
    assert recall_at(truth, found) >= RECALL_FLOOR
    assert right / seen >= ATTRIBUTE_FLOOR
    assert np.median(errors) <= POSITION_CEILING_M


# Floors that catch a broken module, not the goals (recall 0.95, attributes 0.95: not met, see
# docs/baselines.md). The sample is 28 keyframes of 10 scenes, so the scene draw moves it: recall read 0.83
# and 0.78 on two draws of the same settings (before and after the scale's tolerance changed the balancing).
RECALL_FLOOR, ATTRIBUTE_FLOOR, POSITION_CEILING_M = 0.72, 0.85, 0.02


@pytest.mark.parametrize("module", ["segmentation", "attributes"])
def test_perception_training_is_deterministic_for_a_seed(small_dataset, tmp_path, module):
    settings = TrainSettings(module=module, data=str(small_dataset), fingerprint=clier_data.fingerprint(small_dataset),
                             seed=3, epochs=1, batch_size=16, save_every=100)
    train_module(settings, tmp_path / "a")
    train_module(settings, tmp_path / "b")
    weights = (tmp_path / "a" / module / "model.safetensors").read_bytes()
    assert weights == (tmp_path / "b" / module / "model.safetensors").read_bytes()
    model, card = load_module(tmp_path / "a" / module, module)
    assert card["dataset_fingerprint"] == settings.fingerprint and card["training_seconds"] > 0
    other = TrainSettings(**{**settings.__dict__, "seed": 4})
    train_module(other, tmp_path / "c")
    assert (tmp_path / "c" / module / "model.safetensors").read_bytes() != weights


@pytest.mark.parametrize("module", ["segmentation", "attributes"])
def test_perception_training_selects_among_epochs(small_dataset, tmp_path, module):
    """From the second epoch on, the val metrics are compared with the best so far (the selection metric
    was once a bare string, read letter by letter: KeyError 'v' at the second validation)."""
    settings = TrainSettings(module=module, data=str(small_dataset), fingerprint=clier_data.fingerprint(small_dataset),
                             seed=3, epochs=2, batch_size=16, save_every=100)
    card = train_module(settings, tmp_path)
    assert [h["epoch"] for h in card["history"]] == [0, 1] and card["selected_epoch"] in (0, 1)
    key = "val_recall50" if module == "segmentation" else "val_min_accuracy"
    assert card["val_metrics"][key] == max(h[key] for h in card["history"])


def test_gt_parts_map_to_named_grants():
    assert parse_gt("attributes,pose") == ("pose", "attributes")
    assert parse_gt("planner,pose") == ("program", "planner", "pose")
    assert {GRANT_OF[p] for p in parse_gt("pose,attributes")} == {"poses", "attributes"}


@pytest.fixture(scope="module")
def sim():
    return Simulation(build_world("shop-vrb2"))


def _sent(scene):
    """The scene with the camera of the frames sent, as the evaluator hands it over."""
    return scene.model_copy(update={"camera": scene.camera.resized(320, 240)})


def _first_view(sim, scene, gt: tuple[str, ...], perception):
    """What the vision agent feeds its reasoning at step 0 under the ``gt`` parts: (objects, states)."""
    scene = _sent(scene)
    grants = tuple(GRANT_OF[p] for p in gt)
    sim.reset(scene, 0)
    camera = KeyframeCamera(sim, 320, 240)
    try:
        observation = observe(sim, "vision", 0, None, None, camera, grants, np.random.default_rng(0))
    finally:
        camera.close()
    episode = episode_info(scene, "vision", 0, Budgets(), grants=grants)
    view = VisionScene(episode, perception, gt)
    states = view.states(observation)
    return view.objects, states


def _attributes(objects):
    return sorted((o.name, o.shape, o.size, o.material, o.colour) for o in objects)


def _positions(states):
    return sorted(tuple(round(p, 6) for p in s.position) for s in states)


def test_gt_switches_replace_exactly_the_module_they_name(small_dataset, sim, perception):
    """``pose`` swaps the perceived states for the granted ones and leaves the attributes perceived;
    ``attributes`` swaps the attributes and leaves the poses perceived."""
    scene = load_episodes(small_dataset, "train")[0]
    learned = _first_view(sim, scene, (), perception)
    pose = _first_view(sim, scene, ("pose",), perception)
    attributes = _first_view(sim, scene, ("attributes",), perception)
    both = _first_view(sim, scene, ("pose", "attributes"), None)
    true_attributes = _attributes(scene.objects)
    true_positions = sorted(tuple(round(p, 6) for p in s.position) for s in sim.object_states())
    assert _positions(pose[1]) == true_positions == _positions(both[1])
    granted_start = {tuple(round(p, 6) for p in o.position) for o in scene.objects}  # in the attributes grant
    assert _positions(learned[1]) != true_positions != _positions(attributes[1])
    assert set(_positions(attributes[1])) <= set(_positions(learned[1])) | granted_start
    assert _attributes(attributes[0]) == true_attributes == _attributes(both[0])
    unseen = ("",) * 5  # a granted state no detection is near
    assert set(_attributes(pose[0])) - {unseen} <= set(_attributes(learned[0]))


def test_the_vision_agent_runs_episodes_through_the_real_evaluator(small_dataset, sim):
    agent = ClierAgent(SHIPPED)
    scenes = [_sent(s) for s in load_episodes(small_dataset, "train")[:3]]
    camera = KeyframeCamera(sim, 320, 240)
    try:
        results = [run_episode(sim, s, InProcessAgent(agent), track="vision", seed=s.index, frames=camera)[0]
                   for s in scenes]
    finally:
        camera.close()
    assert all(r.code != "agent_crash" for r in results), [r.detail for r in results]
    assert sum(r.success for r in results) >= 1, [(r.code, r.detail) for r in results]


# --- YCB-VRB: its own heads, chosen by the episode's dataset ---------------------------------------------

YCB_RECALL_FLOOR, YCB_NAME_FLOOR = 0.75, 0.8  # floors that catch a broken module (figures: docs/baselines.md)


@pytest.fixture(scope="module")
def ycb_keyframes(tmp_path_factory):
    """Two YCB-VRB scenes of a seed the training never used, with demonstration keyframes as the evaluator
    sends them (320x240 PNG)."""
    from shopvrb2.generators.config import GenerateConfig, SceneSettings
    from shopvrb2.generators.pipeline import generate

    out = tmp_path_factory.mktemp("ycb") / "ycb"
    generate(GenerateConfig(dataset="ycb-vrb", scenes=2, seed=11, split_ratios=(1.0, 0.0, 0.0), shard_size=2,
                            keyframe_format="png", scene=SceneSettings(width=320, height=240)), out, workers=0)
    return out


def test_shipped_ycb_heads_detect_and_name_ycb_objects(ycb_keyframes):
    from shopvrb2.catalog import get_object_set

    agent = ClierAgent(SHIPPED)
    perception = agent.perception("ycb-vrb")
    assert perception is not agent.perception("shop-vrb2")
    assert perception.labels["name"] == sorted({o.name for o in get_object_set("ycb-vrb").objects})
    assert "cracker box" not in agent.perception("shop-vrb2").labels["name"]
    truth, found, right, seen = [], [], 0, 0
    for frame in samples.frames(ycb_keyframes, "train", every=3):
        detections = perception.frame(frame.camera, frame.keyframe.image.bytes, frame.keyframe.depth.bytes)
        gts = [(i, m) for i, m in enumerate(frame.masks) if m.any()]
        truth.append([m for _, m in gts])
        found.append([d.mask for d in detections])
        for i, g in gts:
            ious = [(g & d.mask).sum() / (g | d.mask).sum() for d in detections]
            if ious and max(ious) >= 0.5:
                seen += 1
                right += detections[int(np.argmax(ious))].attributes["name"] == frame.objects[i].name
    assert len(truth) >= 4 and sum(map(len, truth)) >= 16
    assert recall_at(truth, found) >= YCB_RECALL_FLOOR
    assert right / seen >= YCB_NAME_FLOOR


def test_heads_of_another_dataset_are_refused(tmp_path, monkeypatch):
    """A checkpoint with SHOP-VRB2 heads only: a YCB-VRB episode's agent and the evaluation's check refuse
    it in one line instead of naming YCB objects with SHOP-VRB2 names."""
    import shutil

    from shopvrb2.baselines.clier.agent import CHECKPOINT_ENV
    from shopvrb2.baselines.clier.checkpoint import CheckpointError, perception_folder
    from shopvrb2.baselines.clier.command import configure_evaluation

    monkeypatch.setenv(CHECKPOINT_ENV, str(SHIPPED))  # restored after the test (configure_evaluation sets it)
    for module in ("program", "planner", "segmentation", "attributes"):
        shutil.copytree(SHIPPED / module, tmp_path / module)
    assert perception_folder(tmp_path, "ycb-vrb", "attributes") == tmp_path / "attributes"
    assert perception_folder(SHIPPED, "ycb-vrb", "attributes") == SHIPPED / "ycb-vrb" / "attributes"
    with pytest.raises(CheckpointError, match="cannot name 'ycb-vrb' objects"):
        ClierAgent(tmp_path).perception("ycb-vrb")
    with pytest.raises(CheckpointError, match="cannot name 'ycb-vrb' objects"):
        configure_evaluation(tmp_path, "", "ycb-vrb")
    assert configure_evaluation(tmp_path, "attributes", "ycb-vrb")[1] == ("attributes",)  # granted: not needed
    shop, _ = configure_evaluation(SHIPPED, "", "shop-vrb2")
    assert shop != configure_evaluation(SHIPPED, "", "ycb-vrb")[0]  # the digest names the heads used
