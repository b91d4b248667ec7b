"""The oracle closes the loop on every family; demonstrations are deterministic; the gym env passes check_env."""

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import shopvrb2
from shopvrb2.generators.config import SceneSettings
from shopvrb2.generators.demonstrations import demonstrate
from shopvrb2.generators.scenes import SceneGenerator
from shopvrb2.generators.templates import builtin_templates
from shopvrb2.io.dataset import load_sequences
from shopvrb2.sim.simulation import Simulation
from shopvrb2.world.assembly import build_scene_world


@pytest.fixture(scope="module")
def generator():
    return SceneGenerator("shop-vrb2", SceneSettings())


@pytest.fixture(scope="module")
def sim(generator):
    return Simulation(generator.world)


@pytest.mark.parametrize("family", [t.family for t in builtin_templates()])
def test_the_oracle_completes_every_sampled_episode_of_every_family(generator, sim, family):
    template = {t.family: t for t in builtin_templates()}[family]
    for index in range(3):  # every one of three seeded scenes, not the first that works
        scene = generator.make(100 + index, 11, "train", template)
        demo = demonstrate(sim, scene, seed=index)
        assert demo.success, f"{scene.scene_id}: {demo.outcome} {demo.reason}"
        assert 4 <= demo.primitives <= 46
        assert demo.keyframes[0].action.primitive == "START"


def test_a_demonstration_is_judged_on_the_ground_truth_target_not_the_oracles(generator, sim):
    """A demonstration that picks up the object its own readings chose is a success only if that is the
    scene's true target: with the truth pointing at another object, the same run is a task failure."""
    template = {t.family: t for t in builtin_templates()}["pick_up_weight"]
    scene = generator.make(100, 11, "train", template)
    assert demonstrate(sim, scene, seed=0).success
    other = next(o.index for o in scene.objects if o.index not in scene.target)
    misled = demonstrate(sim, scene.model_copy(update={"target": [other]}), seed=0)
    assert misled.outcome == "task_failure", misled.outcome


def test_same_episode_and_seed_give_the_same_trajectory(generator, sim):
    scene = generator.make(7, 3, "train", builtin_templates()[0])
    first, second = demonstrate(sim, scene, seed=9), demonstrate(sim, scene, seed=9)
    assert first.digest == second.digest and first.keyframes == second.keyframes
    other = Simulation(generator.world)  # a fresh MjData gives the same bytes
    assert demonstrate(other, scene, seed=9).digest == first.digest
    build_scene_world.cache_clear()  # and so does a freshly compiled physics world
    assert demonstrate(Simulation(generator.world), scene, seed=9).digest == first.digest


def test_the_pooled_world_renders_the_physics_worlds_state(generator, sim):
    scene = generator.make(5, 3, "train", builtin_templates()[6])
    demonstrate(sim, scene, seed=1)
    assert sim.model.nv < 50 < sim.pool.model.nv  # the episode stepped a world of its own objects only
    data = sim.render_data()
    for i, slot in enumerate(sim.render_slots):
        np.testing.assert_allclose(data.xpos[sim.pool.slots[slot].body], sim.data.xpos[sim.world.slots[sim.slots[i]].body],
                                   atol=1e-6)  # MjData's kinematics are those before the last step's integration
    np.testing.assert_allclose(data.site_xpos[sim.pool.model.site("gripper0_grip_site").id], sim.robot.eef_pose()[0],
                               atol=1e-6)


def test_generated_sequences_are_linked_to_their_scenes(small_dataset):
    scenes = {s.scene_id: s for s in shopvrb2.load(small_dataset, "train")}
    episodes = load_sequences(small_dataset, "train")
    assert set(episodes) == set(scenes)
    for scene_id, keyframes in episodes.items():
        assert [k.step for k in keyframes] == list(range(len(keyframes)))
        assert keyframes[0].image.bytes[:3] == b"\xff\xd8\xff" and keyframes[0].image.path.endswith(".jpg")
        assert keyframes[0].depth.bytes[:4] == b"\x89PNG" and len(keyframes[0].masks) == len(scenes[scene_id].objects)


def test_gym_env_passes_check_env(generator):
    scene = generator.make(3, 5, "train", builtin_templates()[3])
    env = shopvrb2.make_env(scene, obs_mode="state", max_primitives=3)
    check_env(env, skip_render_check=True)
    first = env.reset(seed=4)[0]
    again = env.reset(seed=4)[0]
    assert (first["robot"] == again["robot"]).all()
    env.close()


def test_the_gym_env_scores_a_query_as_the_evaluator_does(generator):
    from shopvrb2.env import ANSWER, MAX_OBJECTS, ROBOT_FEATURES
    from shopvrb2.sim.checks import answer_tolerance

    scene = generator.make(4, 5, "train", next(t for t in builtin_templates() if t.family == "measure_weight_single"))
    env = shopvrb2.make_env(scene)
    obs, _ = env.reset(seed=2)
    assert obs["robot"].shape == (ROBOT_FEATURES,), "position, orientation and opening: no force reading"
    truth = scene.answer[0]
    for value, reward in ((truth, 1.0), (truth + 2 * answer_tolerance(truth), 0.0)):
        env.reset(seed=2)
        action = {"primitive": ANSWER, "target": 0, "answer": np.full(MAX_OBJECTS, value), "answer_count": 1}
        *_, got, terminated, _, info = env.step(action)
        assert (got, terminated, info["success"]) == (reward, True, bool(reward))
    env.close()


def test_demonstrations_export_as_muble_sequence_json(small_dataset, tmp_path):
    import json

    from shopvrb2.io.convert import export_muble

    export_muble(small_dataset, "train", tmp_path)
    scene = shopvrb2.load(small_dataset, "train")[0]
    folder = tmp_path / "sequences" / scene.scene_id
    doc = json.loads((folder / "sequence.json").read_text())
    steps = load_sequences(small_dataset, "train")[scene.scene_id]
    kept = [k for k in steps if k.action.primitive != "weigh"]  # MuBlE reads the scale at pick_up
    assert len(doc["observations"]) == len(doc["observations_gt"]) == len(doc["image_paths"]) == len(kept)
    assert doc["observations"][0]["robot"]["action"] == ["START", None]
    assert len(doc["observations"][0]["objects"][0]["bbox"]) == 8
    assert doc["image_paths"][0] == f"./{scene.scene_id}/frame_0000.png"
    assert (folder / "frame_0000.png").read_bytes()[:4] == b"\x89PNG"  # JPEG keyframes, re-encoded as MuBlE's PNG
    assert doc["info"]["instruction"] == scene.instruction


def test_keyframe_camera_encodes_rgb_as_jpeg_or_lossless_png(generator, sim):
    import cv2

    from shopvrb2.generators.demonstrations import KeyframeCamera

    sim.reset(generator.make(5, 11, "train", builtin_templates()[0]), seed=0)
    frames = {}
    for rgb_format in ("png", "jpeg"):
        camera = KeyframeCamera(sim, 160, 120, rgb_format=rgb_format)
        image, depth, masks, table, robot = camera.observe("s", 3)
        frames[rgb_format] = cv2.imdecode(np.frombuffer(image.bytes, np.uint8), cv2.IMREAD_COLOR)
        assert depth.bytes[:4] == b"\x89PNG" and depth.path == "s_003_depth.png" and len(masks) == sim.count
        assert table.size == robot.size == masks[0].size  # format 2.1: table and robot masks too
        camera.close()
    assert image.path == "s_003.jpg" and frames["png"].shape == frames["jpeg"].shape == (120, 160, 3)
    assert cv2.PSNR(frames["png"], frames["jpeg"]) > 30  # the same render, lossy but close
    with pytest.raises(ValueError, match="png' or 'jpeg"):
        KeyframeCamera(sim, 160, 120, rgb_format="gif")
