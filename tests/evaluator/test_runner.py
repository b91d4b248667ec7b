"""Every exit code, each produced by a purpose-built agent on a real generated episode."""

from __future__ import annotations

import time
from pathlib import Path

import mujoco
import numpy as np
import pytest

from shopvrb2.evaluator.codes import ExitCode
from shopvrb2.evaluator.disturb import Disturbance
from shopvrb2.evaluator.grants import declared_grants
from shopvrb2.evaluator.loading import load_agent_factory
from shopvrb2.evaluator.remote import AgentProcess
from shopvrb2.evaluator.runner import Budgets, InProcessAgent, run_episode
from shopvrb2.io.dataset import load_episodes
from shopvrb2.sim.simulation import Simulation
from shopvrb2.world.assembly import build_world

AGENTS = Path(__file__).with_name("agents.py")


def spec(name: str) -> str:
    return f"{AGENTS}:{name}"


@pytest.fixture(scope="module")
def sim():
    return Simulation(build_world("shop-vrb2"))


@pytest.fixture(scope="module")
def episodes(small_dataset):
    return {s.family: s for s in load_episodes(small_dataset, "train")}


@pytest.fixture(scope="module")
def run(small_dataset):
    def run_one(sim, scene, link, **kw):
        agent = getattr(link, "agent", None)  # the evaluator opens what an agent class declares
        kw.setdefault("grants", declared_grants(type(agent)) if agent is not None else ())
        result, log = run_episode(sim, scene, link, track="state", seed=11, **kw)
        assert result.success == ExitCode(result.code).success
        return result, log

    return run_one


@pytest.mark.parametrize("agent, family, code", [
    ("oracle", "measure_weight_single", ExitCode.CORRECT_ANSWER),
    ("oracle", "move_single", ExitCode.TASK_SUCCESS),
    ("WrongAnswer", "measure_weight_single", ExitCode.INCORRECT_ANSWER),
    ("OffByTwoTolerances", "measure_weight_single", ExitCode.INCORRECT_ANSWER),
    ("DoneAtOnce", "measure_weight_single", ExitCode.INCORRECT_ANSWER),
    ("DoneAtOnce", "move_single", ExitCode.TASK_FAILURE),
    ("ShortDicts", "move_single", ExitCode.TASK_FAILURE),
    ("Repeats", "move_single", ExitCode.LOOP_DETECTED),
    ("Crashes", "move_single", ExitCode.AGENT_CRASH),
    ("Garbage", "move_single", ExitCode.MALFORMED_ACTION),
    ("GivesUp", "move_single", ExitCode.RECOGNITION_ERROR),
])
def test_each_exit_code_from_its_agent(run, sim, episodes, agent, family, code):
    factory = load_agent_factory(agent if agent == "oracle" else spec(agent))
    result, log = run(sim, episodes[family], InProcessAgent(factory()))
    assert result.code == code.value, result.detail
    ended_in_agent = code in (ExitCode.AGENT_CRASH, ExitCode.MALFORMED_ACTION)  # no action to log
    assert len(log) == result.primitives + (not ended_in_agent)


def test_primitive_budget_ends_in_timeout(run, sim, episodes):
    result, _ = run(sim, episodes["move_single"], InProcessAgent(load_agent_factory(spec("Wanders"))()),
                    budgets=Budgets(max_primitives=3))
    assert result.code == ExitCode.TIMEOUT.value and result.primitives == 3


def test_a_primitive_over_its_step_budget_is_an_execution_error(run, sim, episodes, monkeypatch):
    from shopvrb2.sim import primitives

    monkeypatch.setitem(primitives.BUDGET, "move", 2)
    result, _ = run(sim, episodes["move_single"], InProcessAgent(load_agent_factory(spec("MovesAndWaits"))()))
    assert result.code == ExitCode.EXECUTION_ERROR.value, result.detail


class _ThrowOff(Disturbance):
    """Stages an object off the table after the first primitive: the primitives themselves keep every
    object on the table, so the fall is put in place directly."""

    def after_primitive(self, sim, step):
        slot = sim.world.slots[sim.slots[0]]
        sim.data.qpos[slot.qpos : slot.qpos + 3] = (1.5, 0.0, -0.5)
        mujoco.mj_forward(sim.model, sim.data)


def test_an_object_off_the_table_is_a_physics_error(run, sim, episodes):
    result, _ = run(sim, episodes["move_single"], InProcessAgent(load_agent_factory(spec("MovesAndWaits"))()),
                    disturbance=_ThrowOff("push", np.random.default_rng(0)))
    assert result.code == ExitCode.PHYSICS_ERROR.value and "fell off" in result.detail


@pytest.mark.parametrize("agent, code, words", [
    ("Hangs", ExitCode.AGENT_TIMEOUT, "no reply within 1 s"),
    ("Dies", ExitCode.AGENT_CRASH, "process died"),
    ("Crashes", ExitCode.AGENT_CRASH, "RuntimeError: boom"),
])
def test_an_agent_in_its_own_process_that_hangs_or_dies(run, sim, episodes, agent, code, words):
    link = AgentProcess(spec(agent), call_timeout=1.0)
    try:
        t0 = time.perf_counter()
        result, _ = run(sim, episodes["move_single"], link)
        assert result.code == code.value and words in result.detail
        assert time.perf_counter() - t0 < 60
        again, _ = run(sim, episodes["move_single"], link)  # the next episode gets a working agent process
        assert again.code == code.value
    finally:
        link.close()


def test_same_episode_and_seed_replay_to_the_same_digest(run, sim, episodes):
    link = InProcessAgent(load_agent_factory("oracle")())
    first, _ = run(sim, episodes["stack"], link)
    second, _ = run(sim, episodes["stack"], link)
    assert first == second and first.success


def test_the_documented_example_agent_answers_a_weight_query(run, sim, episodes):
    example = Path(__file__).resolve().parents[2] / "examples" / "my_agent.py"
    result, _ = run(sim, episodes["measure_weight_single"], InProcessAgent(load_agent_factory(str(example))()))
    assert result.code == ExitCode.CORRECT_ANSWER.value, (episodes["measure_weight_single"].instruction, result.detail)


def test_several_values_are_compared_in_index_order_on_the_state_track_and_sorted_on_the_vision_track(small_scenes):
    from shopvrb2.evaluator.protocol import answer
    from shopvrb2.evaluator.runner import _finish

    query = next(s for s in small_scenes if not s.goal and s.answer)
    scene = query.model_copy(update={"answer": [120.0, 480.0]})
    swapped = answer(480.0, 120.0)
    assert _finish(scene, swapped, None, "state")[0] is ExitCode.INCORRECT_ANSWER
    assert _finish(scene, swapped, None, "vision")[0] is ExitCode.CORRECT_ANSWER
    assert _finish(scene, answer(480.0, 480.0), None, "vision")[0] is ExitCode.INCORRECT_ANSWER
