"""The evaluation job end to end on a real small dataset: process isolation, resume, executors giving the
same bytes, ZMQ agents, replay verification, the vision and robustness tracks, and bad input."""

from __future__ import annotations

import json
import multiprocessing
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from shopvrb2.evaluator.disturb import disturbance_for
from shopvrb2.evaluator.evaluate import EvaluationConfig, evaluate, write_reports
from shopvrb2.evaluator.grants import GRANTS
from shopvrb2.evaluator.loading import load_agent_factory
from shopvrb2.evaluator.protocol import done, primitive
from shopvrb2.evaluator.remote import serve
from shopvrb2.evaluator.runner import InProcessAgent, run_episode
from shopvrb2.evaluator.verify import verify
from shopvrb2.io.dataset import load_episodes
from shopvrb2.records import TargetEstimate
from shopvrb2.sim.simulation import Simulation
from shopvrb2.world.assembly import build_world

CLI = [sys.executable, "-m", "shopvrb2.cli"]


def _config(root, **kw) -> EvaluationConfig:
    base = dict(agent="random", root=str(root), split="train", max_primitives=4, episodes=4, chunk_size=2)
    return EvaluationConfig(**{**base, **kw})


@pytest.fixture(scope="module")
def random_run(small_dataset, tmp_path_factory):
    out = tmp_path_factory.mktemp("eval") / "random"
    return evaluate(_config(small_dataset), out, workers=2)


def test_oracle_through_the_protocol_in_its_own_process(small_dataset, tmp_path):
    # evaluation seed 3: the scale's zero offsets of these episodes stay within 1.1 σ. Seed 0 drew 2.8 σ for
    # scene 1, and at the sensor's 3 σ tolerance that misses even the oracle's reading (the sensor's own
    # miss rate is bench/sensors.py's figure; this test is about the path, not the draw)
    run = evaluate(EvaluationConfig(agent="oracle", root=str(small_dataset), split="train", episodes=2, chunk_size=1,
                                    seed=3), tmp_path / "oracle", workers=2)
    assert [r.code for r in run.results] == ["correct_answer", "correct_answer"]
    assert all(r.primitives == r.oracle_primitives > 0 for r in run.results), "the same plan as the demonstration"
    summary = write_reports(run, 2, "local")
    assert summary.overall.rate == 1.0
    payload = json.loads((tmp_path / "oracle" / "summary.json").read_text())
    assert payload["summary"]["overall"]["n"] == 2 and payload["metadata"]["agent"] == "oracle"
    assert "measure_weight_single" in (tmp_path / "oracle" / "report.html").read_text()


def test_an_interrupted_evaluation_resumes_to_the_same_bytes(small_dataset, random_run, tmp_path):
    out = tmp_path / "resumed"
    evaluate(_config(small_dataset), out, workers=0)
    (out / "parts" / "results-000002.parquet").unlink()  # as if killed while the second chunk ran
    again = evaluate(_config(small_dataset, chunk_size=1), out, workers=0)  # other chunks: the same results
    assert (again.made, again.skipped) == (2, 2)
    assert (out / "results.parquet").read_bytes() == (random_run.out / "results.parquet").read_bytes()
    assert (out / "actions.parquet").read_bytes() == (random_run.out / "actions.parquet").read_bytes()


def test_other_settings_in_the_same_folder_are_refused(small_dataset, random_run):
    from shopvrb2.errors import OutputDirError

    with pytest.raises(OutputDirError, match="other settings.*seed"):
        evaluate(_config(small_dataset, seed=5), random_run.out, workers=0)


def test_ray_gives_the_same_results_as_the_process_pool(small_dataset, random_run, tmp_path):
    evaluate(_config(small_dataset), tmp_path / "ray", workers=1, executor="ray")
    assert (tmp_path / "ray" / "results.parquet").read_bytes() == (random_run.out / "results.parquet").read_bytes()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_for_server(endpoint: str, seconds: float = 120) -> None:
    """A spawned server imports shopvrb2 first; on a loaded machine that can take longer than the probe."""
    from shopvrb2.evaluator.loading import AgentLoadError
    from shopvrb2.evaluator.remote import check_server

    for _ in range(int(seconds / 2)):
        try:
            return check_server(endpoint, timeout=2.0)
        except AgentLoadError:
            continue
    check_server(endpoint)


def test_an_agent_served_over_zmq_gives_the_same_results(small_dataset, random_run, tmp_path):
    port = _free_port()
    server = multiprocessing.get_context("spawn").Process(target=serve, args=("random", f"tcp://127.0.0.1:{port}"),
                                                           daemon=True)
    server.start()
    try:
        _wait_for_server(f"tcp://127.0.0.1:{port}")
        run = evaluate(_config(small_dataset, agent=f"tcp://127.0.0.1:{port}"), tmp_path / "zmq", workers=0)
    finally:
        server.kill()
    assert [r.digest for r in run.results] == [r.digest for r in random_run.results]


def _tamper(path: Path, column: str, row: int, value) -> None:
    table = pq.read_table(path)
    rows = table.to_pylist()
    rows[row][column] = value(rows[row][column]) if callable(value) else value
    pq.write_table(pa.Table.from_pylist(rows, schema=table.schema), path)


def test_verify_replays_and_rejects_a_tampered_submission(small_dataset, random_run, tmp_path):
    import shutil

    assert verify(random_run.out, small_dataset, workers=0).ok
    claimed = tmp_path / "claimed"
    shutil.copytree(random_run.out, claimed)
    _tamper(claimed / "results.parquet", "code", 1, "task_success")
    _tamper(claimed / "results.parquet", "success", 1, True)
    report = verify(claimed, small_dataset, workers=0)
    assert [r.scene_id for r in report.rejected] == [random_run.results[1].scene_id]
    assert "code 'task_success' ≠ replay" in report.rejected[0].reason
    assert json.loads((claimed / "verification.json").read_text())["ok"] is False
    edited = tmp_path / "edited"
    shutil.copytree(random_run.out, edited)
    actions = pq.read_table(edited / "actions.parquet")
    pq.write_table(actions.slice(1), edited / "actions.parquet")  # the log no longer supports the claim
    report = verify(edited, small_dataset, workers=0)
    assert [r.scene_id for r in report.rejected] == [random_run.results[0].scene_id]


def test_cli_verify_exit_codes(small_dataset, random_run, tmp_path):
    ok = subprocess.run([*CLI, "verify", str(random_run.out), "--data", str(small_dataset), "-w", "0"],
                        capture_output=True, text=True)
    assert ok.returncode == 0 and "verified" in ok.stdout
    (tmp_path / "metadata.json").write_text("{}")
    bad = subprocess.run([*CLI, "verify", str(tmp_path), "--data", str(small_dataset)], capture_output=True, text=True)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "metadata.json" in bad.stderr


@pytest.mark.parametrize("args, words", [
    (["no_such_agent"], "no registered agent"),
    (["random", "--split", "nope"], "unknown split 'nope'"),
    (["random", "--data", "/nonexistent"], "no manifest.json"),
    (["random", "--track", "smell"], "unknown track"),
])
def test_cli_bad_input_is_one_line_and_exit_2(small_dataset, tmp_path, args, words):
    argv = [*CLI, "evaluate", *args, "--out", str(tmp_path / "out")]
    if "--data" not in args:
        argv += ["--data", str(small_dataset)]
    proc = subprocess.run(argv, capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert words in proc.stderr and proc.stderr.count("\n") == 1


class _Pick:
    """Vision-track agent that picks up the target named by the estimate it was given."""

    def __init__(self, estimate: TargetEstimate) -> None:
        self.estimate, self.plan = estimate, ["move", "approach", "close_gripper", "lift"]
        self.observations = []

    def reset(self, episode):
        self.steps = iter(self.plan)

    def act(self, observation):
        self.observations.append(observation)
        name = next(self.steps, None)
        if name is None:
            return done()
        return primitive(name, estimate=self.estimate if name in ("move", "approach") else None)


def test_vision_track_plans_from_the_agents_estimate(small_dataset):
    sim = Simulation(build_world("shop-vrb2"))
    scene = {s.family: s for s in load_episodes(small_dataset, "train")}["pick_up_weight"]
    target = scene.objects[scene.target[0]]
    w, x, y, z = target.orientation
    truth = TargetEstimate(position=target.position, orientation=target.orientation, size=target.bbox,
                           category=target.name)
    outcomes = {}
    for name, estimate in (("true", truth), ("off", truth.model_copy(update={
            "position": (target.position[0] + 0.07, target.position[1], target.position[2])}))):
        agent = _Pick(estimate)
        result, _ = run_episode(sim, scene, InProcessAgent(agent), track="vision", seed=3,
                                frames=_frames(sim))
        outcomes[name] = result
        first = agent.observations[0]
        assert not first.objects and first.rgb[:4] == b"\x89PNG" and first.depth[:4] == b"\x89PNG"
    assert outcomes["true"].failed_primitives == 0 and outcomes["true"].code == "task_success"
    assert outcomes["off"].failed_primitives > 0, "a 7 cm perception error shows up as an execution failure"


def _frames(sim):
    from shopvrb2.generators.demonstrations import KeyframeCamera

    return KeyframeCamera(sim, 160, 120)


def test_the_oracle_recovers_from_a_dropped_object(small_dataset):
    sim = Simulation(build_world("shop-vrb2"))
    scene = {s.family: s for s in load_episodes(small_dataset, "train")}["move_single"]
    disturbance = disturbance_for(1, seed=4)
    assert disturbance.kind == "drop"
    result, log = run_episode(sim, scene, InProcessAgent(load_agent_factory("oracle")()), track="state", seed=4,
                              disturbance=disturbance, grants=GRANTS)
    assert result.disturbance == "drop" and "fingers opened" in result.detail
    assert result.failed_primitives >= 1 and result.code == "task_success", result.detail


def test_disturbances_are_seeded():
    a, b = disturbance_for(0, 9), disturbance_for(0, 9)
    assert a.kind == "push" and a.at_step == b.at_step
    assert np.array_equal(a.rng.random(3), b.rng.random(3))


def test_record_writes_a_gif_per_episode(small_dataset, tmp_path):
    run = evaluate(_config(small_dataset, episodes=1, record=True, max_primitives=2), tmp_path / "rec", workers=0)
    gif = tmp_path / "rec" / "videos" / f"{run.results[0].scene_id}.gif"
    assert gif.read_bytes()[:6] == b"GIF89a"
