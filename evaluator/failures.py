"""Why episodes failed, in words an agent author can act on: the most common reasons with a count and an
example scene each, built only from what the agent itself could see (never the answer, goal or target of
a scene, which a private split keeps secret), and the first traceback when the agent never acted at all.
"""

from __future__ import annotations

import re
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import pyarrow.parquet as pq
from rich.console import Console
from rich.table import Table

from shopvrb2.evaluator.codes import COMPOSED_FAILURE, GIVE_UP_CODES, ExitCode
from shopvrb2.records import EpisodeResult

#: codes that end an episode in the agent itself, before the simulator judged anything
AGENT_FAULTS = frozenset({ExitCode.AGENT_CRASH.value, ExitCode.AGENT_TIMEOUT.value, ExitCode.MALFORMED_ACTION.value})
_GAVE_UP = frozenset(c.value for c in GIVE_UP_CODES.values())


@dataclass(frozen=True)
class FailureReason:
    """One kind of failure: its exit code, the reason in words, how many episodes, and one of them."""

    code: str
    reason: str
    count: int
    example: str  # scene id


def visible_reason(result: EpisodeResult) -> str:
    """Why ``result`` ended, from what the agent saw: its own answer or error, never the scene's truth."""
    if result.code == ExitCode.INCORRECT_ANSWER.value:
        if not result.answer:
            return "said done on a query without answering"
        return f"answer outside the tolerance: answered {', '.join(f'{v:g}' for v in result.answer)}"
    if result.code == ExitCode.TASK_FAILURE.value:
        if result.answer:
            return COMPOSED_FAILURE if result.detail.startswith(COMPOSED_FAILURE) else "answered an action task"
        return "said done but the goal does not hold"
    if result.code in _GAVE_UP:
        return "the agent gave up"
    return result.detail.splitlines()[0] if result.detail else result.code


def _kind(code: str, reason: str) -> tuple[str, str]:
    """Reasons that differ only in numbers (indices, values, seconds) are one kind."""
    return code, re.sub(r"\d+(\.\d+)?", "#", reason)


def failure_reasons(results: list[EpisodeResult], top: int = 5) -> list[FailureReason]:
    """The ``top`` most common reasons among the failed episodes, most common first (ties in scene order)."""
    failed = [r for r in results if not r.success]
    counts = Counter(_kind(r.code, visible_reason(r)) for r in failed)
    examples: dict[tuple[str, str], EpisodeResult] = {}
    for r in failed:
        examples.setdefault(_kind(r.code, visible_reason(r)), r)
    order = sorted(counts, key=lambda k: (-counts[k], examples[k].index))
    return [FailureReason(k[0], visible_reason(examples[k]), counts[k], examples[k].scene_id) for k in order[:top]]


def never_acted(results: list[EpisodeResult], logged_actions: int) -> bool:
    """No episode got a valid action from the agent: each ended in a crash, a timeout or a malformed reply,
    and the action log is empty."""
    return bool(results) and logged_actions == 0 and all(r.code in AGENT_FAULTS for r in results)


def first_traceback(results: list[EpisodeResult]) -> str:
    """The full detail (for a crash: the exception and its traceback) of the first failed episode."""
    failed = [r for r in results if r.code in AGENT_FAULTS]
    return failed[0].detail if failed else ""


def print_failures(results: list[EpisodeResult], actions_path: Path, console: Console) -> bool:
    """Print the most common failure reasons (after the tables of ``shopvrb2 evaluate``); when the agent
    never acted, print the first traceback too and return True (the command then exits 1)."""
    reasons = failure_reasons(results)
    if reasons:
        table = Table(title="most common failure reasons", title_justify="left")
        for column in ("episodes", "code", "reason", "example scene"):
            table.add_column(column, justify="right" if column == "episodes" else "left")
        for f in reasons:
            table.add_row(str(f.count), f.code, f.reason, f.example)
        console.print(table)
    if not never_acted(results, pq.ParquetFile(actions_path).metadata.num_rows):
        return False
    console.print("[bold red]the agent never returned a valid action[/bold red]; the first episode's error:",
                  highlight=False)
    console.print(first_traceback(results), highlight=False, markup=False)
    return True
