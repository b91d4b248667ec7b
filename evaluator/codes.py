"""How an evaluation episode ends: the exit codes, their MuBlE names and the rows of the paper's Table II.

MuBlE's 13 exit codes (reference §15) are kept as a subset under their original names (``muble_name``);
ours add what a harness that runs other people's code needs (agent crash, agent timeout, malformed
action). Every episode ends with exactly one code. ``category`` is the row of the paper's outcome table
(Table II, right) the code is counted in.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum


@dataclass(frozen=True)
class CodeInfo:
    muble_name: str  # '' where MuBlE has no such code
    category: str  # row of the paper's outcome table
    meaning: str


class ExitCode(str, Enum):
    """One episode's outcome. The value is the name stored in results files."""

    CORRECT_ANSWER = "correct_answer"
    TASK_SUCCESS = "task_success"
    INCORRECT_ANSWER = "incorrect_answer"
    TASK_FAILURE = "task_failure"
    EXECUTION_ERROR = "execution_error"
    LOOP_DETECTED = "loop_detected"
    PHYSICS_ERROR = "physics_error"
    TIMEOUT = "timeout"
    MALFORMED_ACTION = "malformed_action"
    AGENT_CRASH = "agent_crash"
    AGENT_TIMEOUT = "agent_timeout"
    PROGRAM_ERROR = "program_error"
    RECOGNITION_ERROR = "recognition_error"
    OUTPUT_ERROR = "output_error"
    SCENE_INCONSISTENT = "scene_inconsistent"

    @property
    def info(self) -> CodeInfo:
        return CODE_INFO[self]

    @property
    def success(self) -> bool:
        return self in (ExitCode.CORRECT_ANSWER, ExitCode.TASK_SUCCESS)


CODE_INFO: dict[ExitCode, CodeInfo] = {
    ExitCode.CORRECT_ANSWER: CodeInfo("CORRECT_ANSWER", "Correct answer", "answered a query within the tolerance"),
    ExitCode.TASK_SUCCESS: CodeInfo("SUCCESSFUL_TASK", "Task success", "said done with the goal holding on the ground-truth state (a composed task: answered too)"),
    ExitCode.INCORRECT_ANSWER: CodeInfo("INCORRECT_ANSWER", "Task failure", "answered outside the tolerance, or said done on a query"),
    ExitCode.TASK_FAILURE: CodeInfo("TASK_FAILURE", "Task failure", "said done (or answered) with the goal not holding"),
    ExitCode.EXECUTION_ERROR: CodeInfo("EXECUTION_ERROR", "Execution error", "a primitive did not finish within its step budget"),
    ExitCode.LOOP_DETECTED: CodeInfo("LOOP_ERROR", "Loop detected", "the same action from the same state a third time"),
    ExitCode.PHYSICS_ERROR: CodeInfo("BROKEN_SCENE", "Physics error", "an object fell off the table or the simulation went unstable"),
    ExitCode.TIMEOUT: CodeInfo("TIMEOUT", "Execution error", "the primitive budget ran out"),
    ExitCode.MALFORMED_ACTION: CodeInfo("", "Output error", "the agent returned something that is not an action"),
    ExitCode.AGENT_CRASH: CodeInfo("", "Agent error", "the agent raised an exception or its process died"),
    ExitCode.AGENT_TIMEOUT: CodeInfo("", "Agent error", "the agent did not answer within the per-call time limit"),
    ExitCode.PROGRAM_ERROR: CodeInfo("INSTRUCTION_INFERENCE_ERROR", "Program error", "agent-reported: its program is wrong or failed"),
    ExitCode.RECOGNITION_ERROR: CodeInfo("SCENE_RECOGNITION_ERROR", "Recognition error", "agent-reported: it could not recognise the scene"),
    ExitCode.OUTPUT_ERROR: CodeInfo("PROGRAM_OUTPUT_ERROR", "Output error", "agent-reported: its program output disagrees with what it sees"),
    ExitCode.SCENE_INCONSISTENT: CodeInfo("SCENE_INCONSISTENCY_ERROR", "Scene inconsistent", "agent-reported: the scene changed inconsistently"),
}

# what an agent may name in give_up(reason)
GIVE_UP_CODES = {c.value: c for c in (ExitCode.PROGRAM_ERROR, ExitCode.RECOGNITION_ERROR, ExitCode.OUTPUT_ERROR,
                                      ExitCode.SCENE_INCONSISTENT)}
CATEGORIES = tuple(dict.fromkeys(info.category for info in CODE_INFO.values()))
#: the detail of a composed task (level 6) answered within the tolerance while its goal does not hold
COMPOSED_FAILURE = "answered, but the goal does not hold"
