"""What an agent author relies on: the documented camera, answer forms, and results that explain themselves."""

from __future__ import annotations

import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from shopvrb2.evaluator import evaluate as evaluation
from shopvrb2.evaluator.evaluate import ChunkTask, EvaluationConfig, run_chunk
from shopvrb2.io.dataset import load_episodes

AGENTS = Path(__file__).with_name("experience_agents.py")


def spec(name: str) -> str:
    return f"{AGENTS}:{name}"


@pytest.fixture(scope="module")
def scenes(small_dataset):
    return load_episodes(small_dataset, "train", images=False)


def test_a_mask_centre_back_projects_onto_its_object_with_the_delivered_intrinsics(small_dataset, scenes):
    scene = scenes[0]
    config = EvaluationConfig(agent=spec("Records"), root=str(small_dataset), split="train", track="vision",
                              isolation="inline")
    run_chunk(ChunkTask(config, [scene], {}))
    recorder = sys.modules["shopvrb2_agent_experience_agents"].Records
    info, observation = recorder.seen[-2:]
    camera = info.camera
    rgb = cv2.imdecode(np.frombuffer(observation.rgb, np.uint8), cv2.IMREAD_COLOR)
    depth = cv2.imdecode(np.frombuffer(observation.depth, np.uint8), cv2.IMREAD_UNCHANGED)
    assert (camera.width, camera.height) == (rgb.shape[1], rgb.shape[0]) == (depth.shape[1], depth.shape[0])
    assert depth.dtype == np.uint16

    sim = evaluation.worker_simulation(scene.dataset)  # the state the agent saw: gave up before any primitive
    frames = evaluation._frames(scene.dataset, config.frame_size)
    instance = frames.renderer.instances_of(frames.renderer.geom_ids(sim.render_data()))
    on_object = [_lands_on(camera, depth, instance == slot, sim.aabb(i)) for i, slot in enumerate(sim.render_slots)
                 if scene.objects[i].rgba[3] == 1.0]  # depth sees through glass (alpha 0.35), as a real one does
    assert sum(x is True for x in on_object) >= 2 and False not in on_object
    # the dataset's own camera (the 640x480 scene image) is not the frames': it puts the points elsewhere
    assert False in [_lands_on(scene.camera, depth, instance == slot, sim.aabb(i)) for i, slot in enumerate(sim.render_slots)]


def _lands_on(camera, depth, mask, aabb) -> bool | None:
    """Whether the mask pixel nearest the mask centre back-projects into the object's box (+2 cm); None when
    too little of the object is visible."""
    vs, us = np.nonzero(mask & (depth > 0))
    if len(us) < 50:
        return None
    k = np.argmin((us - us.mean()) ** 2 + (vs - vs.mean()) ** 2)
    u, v, z = us[k], vs[k], depth[vs[k], us[k]] / 1000.0
    point_camera = np.array([(u - camera.cx) * z / camera.fx, (v - camera.cy) * z / camera.fy, z, 1.0])
    point = (np.linalg.inv(np.asarray(camera.world_to_camera).reshape(4, 4)) @ point_camera)[:3]
    lo, hi = aabb
    return bool(np.all(point >= lo - 0.02) and np.all(point <= hi + 0.02))


def test_answer_takes_a_list_or_several_values():
    from shopvrb2.evaluator.protocol import answer, parse_action

    assert answer([120.5, 98.0]) == answer(120.5, 98.0) == parse_action({"answer": [120.5, 98.0]}, "state")
    assert answer(np.array([1.0, 2.0])).values == [1.0, 2.0] and answer(310).values == [310.0]


def test_an_agent_answering_with_a_list_is_judged_not_crashed(small_dataset, scenes):
    from shopvrb2.evaluator.runner import InProcessAgent, run_episode

    scene = next(s for s in scenes if s.family == "measure_weight_multi")
    sim = evaluation.worker_simulation(scene.dataset)
    from shopvrb2.evaluator.loading import load_agent_factory

    result, _ = run_episode(sim, scene, InProcessAgent(load_agent_factory(spec("AnswersAList"))()), track="state", seed=1)
    assert result.code == "incorrect_answer" and result.answer == [1.0, 2.0], result.detail


def test_a_move_to_a_missing_object_is_a_bad_target_naming_the_index(scenes):
    from shopvrb2.evaluator.loading import load_agent_factory
    from shopvrb2.evaluator.runner import InProcessAgent, run_episode

    scene = scenes[0]
    sim = evaluation.worker_simulation(scene.dataset)
    agent = load_agent_factory(spec("MovesToObject17"))()
    result, log = run_episode(sim, scene, InProcessAgent(agent), track="state", seed=1)
    assert result.code == "program_error" and result.primitives == 1  # the agent saw why and stopped
    observed = agent.last_result
    assert observed.reason == "bad_target" and f"no object 17: this scene has objects 0-{len(scene.objects) - 1}" == observed.detail


def test_retrying_a_missing_object_ends_as_a_loop_that_says_why(scenes):
    from shopvrb2.evaluator.loading import load_agent_factory
    from shopvrb2.evaluator.runner import InProcessAgent, run_episode

    scene = scenes[0]
    sim = evaluation.worker_simulation(scene.dataset)
    result, _ = run_episode(sim, scene, InProcessAgent(load_agent_factory(spec("RetriesObject17"))()), track="state", seed=1)
    assert result.code == "loop_detected" and "bad_target: no object 17" in result.detail


def test_an_absent_agent_server_fails_fast_in_one_line(small_dataset, tmp_path):
    import socket
    import subprocess
    import time

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]  # nothing listens here once closed
    t0 = time.monotonic()
    done = subprocess.run([sys.executable, "-m", "shopvrb2.cli", "evaluate", f"tcp://127.0.0.1:{port}", "--data",
                           str(small_dataset), "--split", "train", "--out", str(tmp_path / "out")],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and time.monotonic() - t0 < 40
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and f"no agent server answers at tcp://127.0.0.1:{port}" in lines[0], done.stderr
    assert "shopvrb2 serve AGENT --port" in lines[0]


@pytest.mark.parametrize("args, hint", [
    (["oracel"], "Did you mean 'oracle'?"),
    (["experience_agentz.py"], "Did you mean 'experience_agents.py'?"),
    (["experience_agentz"], "Did you mean 'experience_agents'?"),
    (["random", "--split", "tset"], "Did you mean 'test'?"),
    (["random", "--track", "visoin"], "Did you mean 'vision'?"),
])
def test_a_misspelt_agent_split_or_track_gets_a_did_you_mean(small_dataset, args, hint):
    import subprocess

    done = subprocess.run([sys.executable, "-m", "shopvrb2.cli", "evaluate", *args, "--data", str(small_dataset)],
                          capture_output=True, text=True, timeout=120, cwd=AGENTS.parent)
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(lines) == 1 and hint in lines[0], done.stderr
