"""The agent protocol: what an agent is, the actions it may return, and how a reply becomes an action.

An agent is any object with two methods::

    class MyAgent:
        def reset(self, episode: EpisodeInfo) -> None: ...        # a new episode: instruction, camera, objects
        def act(self, observation: Observation) -> AgentAction: ... # the next action after each keyframe

``act`` returns an :class:`~shopvrb2.records.AgentAction` (build one with :func:`primitive`,
:func:`answer`, :func:`done` or :func:`give_up`) or the same thing as a plain dict, e.g.
``{"primitive": "move", "target": 2}``, ``{"answer": [310.0]}``, ``{"done": True}``,
``{"give_up": "recognition_error"}``. Anything else ends the episode as ``malformed_action``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Protocol, runtime_checkable

import numpy as np
from pydantic import ValidationError

from shopvrb2.evaluator.codes import GIVE_UP_CODES
from shopvrb2.records import PRIMITIVES, AgentAction, EpisodeInfo, Observation, TargetEstimate


@runtime_checkable
class Agent(Protocol):
    """The two methods every agent implements (see the module docstring)."""

    def reset(self, episode: EpisodeInfo) -> None: ...

    def act(self, observation: Observation) -> AgentAction | dict: ...


class MalformedAction(ValueError):
    """An agent's reply that is not a valid action; the message says what is wrong with it."""


def primitive(name: str, target: int = -1, side: str = "", estimate: TargetEstimate | dict | None = None) -> AgentAction:
    """A primitive action: ``primitive("move", 2)``, ``primitive("move", side="left")``, ``primitive("lift")``."""
    return AgentAction(kind="primitive", primitive=name, target=target, side=side,
                       estimate=TargetEstimate.model_validate(estimate) if isinstance(estimate, dict) else estimate)


def answer(*values: float | Sequence[float]) -> AgentAction:
    """Answer a query (grams for weight queries, in object order for several objects): ``answer(310.0)``,
    ``answer(120.5, 98.0)`` and ``answer([120.5, 98.0])`` are the same kinds of answer."""
    flat = [v for value in values for v in (value if isinstance(value, Sequence | np.ndarray) and not isinstance(value, str) else (value,))]
    return AgentAction(kind="answer", values=[float(v) for v in flat])


def done() -> AgentAction:
    """Declare the task carried out; the goal is checked on the ground-truth state."""
    return AgentAction(kind="done")


def give_up(reason: str) -> AgentAction:
    """Stop and report the agent's own error: program_error, recognition_error, output_error or
    scene_inconsistent."""
    return AgentAction(kind="give_up", reason=reason)


def parse_action(reply: Any, track: str) -> AgentAction:
    """Validate an agent's reply into an :class:`AgentAction`; raise :class:`MalformedAction` if it is not one."""
    if isinstance(reply, dict) and "kind" not in reply:
        reply = _from_short_dict(reply)
    try:
        action = reply if isinstance(reply, AgentAction) else AgentAction.model_validate(reply)
    except ValidationError as exc:
        err = exc.errors()[0]
        raise MalformedAction(f"{'.'.join(map(str, err['loc'])) or 'action'}: {err['msg']}") from None
    if action.kind == "primitive":
        if action.primitive not in PRIMITIVES:
            raise MalformedAction(f"unknown primitive {action.primitive!r}; expected one of {', '.join(PRIMITIVES)}")
        if action.side and action.side not in ("left", "right"):
            raise MalformedAction(f"side must be 'left' or 'right', got {action.side!r}")
        if track == "vision" and action.target >= 0:
            raise MalformedAction("the vision track names targets by estimate, not by object index")
        if track == "state" and action.estimate is not None:
            raise MalformedAction("the state track names targets by object index, not by estimate")
    if action.kind == "give_up" and action.reason not in GIVE_UP_CODES:
        raise MalformedAction(f"give_up reason must be one of {', '.join(GIVE_UP_CODES)}, got {action.reason!r}")
    return action


def _from_short_dict(reply: dict) -> Any:
    if "primitive" in reply:
        return {"kind": "primitive", **reply}
    if set(reply) == {"answer"}:
        values = reply["answer"]
        return {"kind": "answer", "values": values if isinstance(values, list | tuple) else [values]}
    if set(reply) == {"done"} and reply["done"] is True:
        return {"kind": "done"}
    if set(reply) == {"give_up"}:
        return {"kind": "give_up", "reason": reply["give_up"]}
    return reply
