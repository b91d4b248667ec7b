"""The failure-reason summary of ``shopvrb2 evaluate``: counts, examples, no truth of a scene, and exit 1
with the first traceback when the agent never acted."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from shopvrb2.evaluator.codes import ExitCode
from shopvrb2.evaluator.failures import failure_reasons, never_acted, visible_reason

AGENTS = Path(__file__).with_name("experience_agents.py")


def test_reasons_are_counted_with_an_example_and_never_show_the_truth(result):
    results = [
        result(0, "measure_weight_single", ExitCode.INCORRECT_ANSWER, answer=[90.0], detail="answer [90.0], truth [433.5]"),
        result(1, "move_single", ExitCode.TASK_FAILURE, detail="goal move_to[left] [2]"),
        result(2, "move_single", ExitCode.LOOP_DETECTED, detail="move(2) from the same state 3 times"),
        result(3, "move_single", ExitCode.LOOP_DETECTED, detail="move(3) from the same state 3 times"),
        result(4, "stack", ExitCode.TASK_FAILURE, detail="goal stack [1, 0]"),
        result(5, "stack", ExitCode.TASK_FAILURE, detail="goal stack [3, 0]"),
        result(6, "stack", ExitCode.TASK_SUCCESS, detail="goal stack [3, 0]"),
    ]
    reasons = failure_reasons(results)
    assert [(f.code, f.count, f.example) for f in reasons] == [
        ("task_failure", 3, "SHOP_VRB2_test_000001"), ("loop_detected", 2, "SHOP_VRB2_test_000002"),
        ("incorrect_answer", 1, "SHOP_VRB2_test_000000")]
    shown = " ".join(f.reason for f in reasons)
    assert "433.5" not in shown and "move_to" not in shown and "[1, 0]" not in shown  # the truth stays hidden
    assert "answered 90" in shown and "move(2) from the same state" in shown
    assert visible_reason(result(7, "stack", ExitCode.RECOGNITION_ERROR, detail="the agent gave up")) == "the agent gave up"


def test_never_acted_needs_every_episode_ended_in_the_agent_and_no_logged_action(result):
    crashed = [result(i, "stack", ExitCode.AGENT_CRASH, detail="ValueError: x") for i in range(3)]
    assert never_acted(crashed, 0) and not never_acted(crashed, 2)
    assert not never_acted([*crashed, result(3, "stack", ExitCode.TASK_FAILURE)], 0)


def _evaluate(small_dataset, tmp_path, agent: str):
    return subprocess.run([sys.executable, "-m", "shopvrb2.cli", "evaluate", f"{AGENTS}:{agent}", "--data",
                           str(small_dataset), "--split", "train", "-n", "2", "--workers", "1",
                           "--out", str(tmp_path / agent)], capture_output=True, text=True, timeout=600,
                          env={**__import__("os").environ, "COLUMNS": "200"})


def test_an_agent_that_never_acts_gets_its_traceback_and_exit_1(small_dataset, tmp_path):
    done = _evaluate(small_dataset, tmp_path, "CrashesInAHelper")
    assert done.returncode == 1, done.stderr
    assert "most common failure reasons" in done.stdout and "ValueError: no plan at step 0" in done.stdout
    assert "in plan" in done.stdout and "experience_agents.py" in done.stdout  # the agent's own frames


def test_an_agent_that_acted_before_crashing_exits_0_with_the_reasons(small_dataset, tmp_path):
    done = _evaluate(small_dataset, tmp_path, "MovesThenCrashes")
    assert done.returncode == 0, done.stderr
    assert "RuntimeError: lost" in done.stdout and "never returned a valid action" not in done.stdout
