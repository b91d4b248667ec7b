"""The CLIER agent (state track): instruction → program (seq2seq), its own scene graph and the project's
executor for the next sub-goal, and the transformer planner for the next primitive, one per keyframe.

It receives only ``EpisodeInfo`` and ``Observation``. Sub-goal completion comes from its own graph: a
measurement is done when the observation carries the measured value, and the final goal when the planner
says ``done``. Every action is the network's choice (there are no hand-written overrides); the counts of
each decision are kept in ``stats``.

Ablations (the paper's Table III): with ``gt=("program",)`` the ground-truth program replaces the
seq2seq, with ``gt=("program", "planner")`` the oracle's planner replaces the transformer too. Both read
ground truth through :func:`granted_program`, the one place that touches it.
"""

from __future__ import annotations

import os
from collections import Counter
from functools import lru_cache
from pathlib import Path

import torch

from shopvrb2.baselines.clier.checkpoint import SHIPPED, load_module, vocabularies
from shopvrb2.baselines.clier.features import ACTIONS, TARGETED, encode
from shopvrb2.baselines.clier.graph import SceneGraph, sub_goal
from shopvrb2.baselines.clier.tokens import END, START, words
from shopvrb2.errors import InvalidInputError
from shopvrb2.evaluator.protocol import answer, done, give_up, primitive
from shopvrb2.generators import oracle
from shopvrb2.programs import ProgramNode, Status, nodes_from_strings
from shopvrb2.records import AgentAction, EpisodeInfo, Observation

CHECKPOINT_ENV, GT_ENV = "SHOPVRB2_CLIER_CHECKPOINT", "SHOPVRB2_CLIER_GT"
GT_PARTS = ("program", "planner")


@lru_cache(maxsize=4)
def _scenes(root: str, split: str) -> dict:
    from shopvrb2.io.dataset import load_episodes

    return {s.scene_id: s for s in load_episodes(root, split, images=False)}


def granted_program(episode: EpisodeInfo) -> list[ProgramNode]:
    """The ground-truth program, for the ``--gt program`` ablation only.

    Until the evaluator's named grants land this reads the dataset as the oracle does
    (``EpisodeInfo.dataset_root``); with them it becomes ``episode.granted.program``.
    """
    return list(_scenes(episode.dataset_root, episode.split)[episode.scene_id].program)


def parse_gt(text: str) -> tuple[str, ...]:
    """``"program,planner"`` → ("program", "planner"); the planner ablation implies the program's."""
    parts = tuple(p.strip() for p in text.split(",") if p.strip())
    unknown = [p for p in parts if p not in GT_PARTS]
    if unknown:
        raise InvalidInputError(f"--gt {text!r}: unknown part {unknown[0]!r}; use program, planner or program,planner")
    return ("program", "planner") if "planner" in parts else parts


class ProgramReader:
    """The trained seq2seq: instruction → program nodes (None when the output is not a valid program)."""

    def __init__(self, folder: Path) -> None:
        self.model, self.card = load_module(folder, "program")
        self.words, self.tokens = vocabularies(self.card)

    def tokens_for(self, instruction: str) -> list[str]:
        ids = torch.tensor([self.words.encode(words(instruction))], dtype=torch.long)
        return self.tokens.decode(self.model.greedy(ids, self.tokens.index[START], self.tokens.index[END])[0])

    def __call__(self, instruction: str) -> list[ProgramNode] | None:
        try:
            return nodes_from_strings(self.tokens_for(instruction))
        except InvalidInputError:
            return None


class Planner:
    """The trained transformer: (observation, sub-goal) → the next action."""

    def __init__(self, folder: Path) -> None:
        self.model, self.card = load_module(folder, "planner")

    def __call__(self, observation: Observation, goal) -> AgentAction:
        g, o, m = encode(observation, goal)
        with torch.no_grad():
            action, target = self.model(torch.from_numpy(g)[None], torch.from_numpy(o)[None], torch.from_numpy(m)[None])
        name = ACTIONS[int(action.argmax())]
        if name == "done":
            return done()
        if name == "move_side":
            return primitive("move", side=goal.side)
        return primitive(name, int(target.argmax()) if name in TARGETED else -1)


class ClierAgent:
    """CLIER's reasoning on the state track (see the module docstring)."""

    grants: tuple[str, ...] = ()  # the learned configuration needs no ground truth; an ablation's instance lists its own

    def __init__(self, checkpoint: str | Path | None = None, gt: tuple[str, ...] | None = None) -> None:
        folder = Path(checkpoint or os.environ.get(CHECKPOINT_ENV) or SHIPPED)
        self.gt = parse_gt(os.environ.get(GT_ENV, "")) if gt is None else parse_gt(",".join(gt))
        self.grants = self.gt  # what the evaluator must open for this configuration
        self.reader = None if "program" in self.gt else ProgramReader(folder / "program")
        self.planner = None if "planner" in self.gt else Planner(folder / "planner")
        self.stats: Counter = Counter()

    def reset(self, episode: EpisodeInfo) -> None:
        if episode.track != "state":
            raise ValueError("this CLIER agent runs on the state track (part 2 adds perception)")
        torch.set_num_threads(1)
        self.graph = SceneGraph(episode.objects)
        self.program = granted_program(episode) if self.reader is None else self.reader(episode.instruction)

    def act(self, observation: Observation) -> AgentAction:
        if self.program is None:
            return give_up("program_error")
        self.graph.update(observation)
        result = self.graph.run(self.program)
        if result.status == Status.FAILURE:
            return give_up("program_error")
        if result.status == Status.ANSWER:
            return answer(*result.answer)
        if self.planner is None:
            self.stats["oracle_planner"] += 1
            action = oracle.next_action(oracle_view(observation), result)
            return done() if action is None else primitive(action.primitive, action.target, action.side)
        self.stats["network"] += 1
        return self.planner(observation, sub_goal(result, observation))


def oracle_view(observation: Observation):
    from shopvrb2.baselines.oracle import ObservedScene

    return ObservedScene(observation)
