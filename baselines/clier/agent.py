"""The CLIER agent (state track): instruction → program (seq2seq), its own scene graph and the project's
executor for the next sub-goal, and the transformer planner for the next primitive, one per keyframe.

It receives only ``EpisodeInfo`` and ``Observation``. Sub-goal completion comes from its own graph: a
measurement is done when the observation carries the measured value, and the final goal when the planner
says ``done`` (a composed task, a measurement then an action, then ends with the query's answer, as the
protocol asks). Every action is the network's choice (there are no hand-written overrides); the counts of
each decision are kept in ``stats``.

Ablations (the paper's Table III) go through the evaluator's named grants (``shopvrb2 evaluate clier --gt
program`` opens the ``program`` grant): with the ``program`` grant the ground-truth program in
``EpisodeInfo.granted`` replaces the seq2seq, with ``planner`` too the oracle's planner replaces the
transformer. The run's metadata records the grants, and such runs are never ranked.

On the vision track the scene graph comes from perception (:mod:`shopvrb2.baselines.clier.vision`:
segmentation, attributes, pose, tracking) and targets leave as ``TargetEstimate``s; ``--gt pose`` (the
``poses`` grant) replaces the perceived poses and ``--gt attributes`` (the ``attributes`` grant) the
attribute head, each alone or with the others. Where the program fails on the perceived attributes (a filter
selects none of the perceived objects), the vision scene's relabels are tried (``stats["relabel"]``); the
estimates it sends shifted after a missed grasp, a drop or a ``bad_target`` are ``stats["retry_offset"]``.
Neither changes the planner's choice of primitive or target.
"""

from __future__ import annotations

import os
from collections import Counter
from functools import cached_property
from pathlib import Path

import torch

from shopvrb2.baselines.clier.checkpoint import (
    SHIPPED,
    check_perception_dataset,
    load_module,
    perception_folder,
    vocabularies,
)
from shopvrb2.baselines.clier.features import ACTIONS, TARGETED, encode
from shopvrb2.baselines.clier.graph import SceneGraph, sub_goal
from shopvrb2.baselines.clier.tokens import END, START, words
from shopvrb2.errors import InvalidInputError
from shopvrb2.evaluator.protocol import answer, done, give_up, primitive
from shopvrb2.generators import oracle
from shopvrb2.programs import ProgramNode, Status, nodes_from_strings
from shopvrb2.records import AgentAction, EpisodeInfo, Observation

CHECKPOINT_ENV = "SHOPVRB2_CLIER_CHECKPOINT"
GT_PARTS = ("program", "planner", "pose", "attributes")
#: the evaluator grant each ``--gt`` part opens
GRANT_OF = {"program": "program", "planner": "planner", "pose": "poses", "attributes": "attributes"}


def granted_program(episode: EpisodeInfo) -> list[ProgramNode] | None:
    """The ground-truth program when the evaluator opened the ``program`` grant, else None."""
    granted = episode.granted
    return list(granted.program) if granted is not None and "program" in granted.grants else None


def planner_granted(episode: EpisodeInfo) -> bool:
    """Whether the evaluator opened the ``planner`` grant (the oracle's planner replaces the transformer)."""
    return episode.granted is not None and "planner" in episode.granted.grants


def parse_gt(text: str) -> tuple[str, ...]:
    """``"program,planner"`` → ("program", "planner") in canonical order; the planner ablation implies the
    program's."""
    parts = {p.strip() for p in text.split(",") if p.strip()}
    unknown = sorted(parts - set(GT_PARTS))
    if unknown:
        raise InvalidInputError(f"--gt {text!r}: unknown part {unknown[0]!r}; use a comma list of {', '.join(GT_PARTS)}")
    if "planner" in parts:
        parts.add("program")
    return tuple(p for p in GT_PARTS if p in parts)


def vision_gt(episode: EpisodeInfo) -> tuple[str, ...]:
    """The perception parts replaced by opened grants: 'pose' (poses grant), 'attributes'."""
    grants = episode.granted.grants if episode.granted is not None else []
    return tuple(part for part in ("pose", "attributes") if GRANT_OF[part] in grants)


class ProgramReader:
    """The trained seq2seq: instruction → program nodes (None when the output is not a valid program)."""

    def __init__(self, folder: Path) -> None:
        self.model, self.card = load_module(folder, "program")
        self.words, self.tokens = vocabularies(self.card)

    def tokens_for(self, instruction: str) -> list[str]:
        ids = torch.tensor([self.words.encode(words(instruction, self.card["plurals"]))], dtype=torch.long)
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
    """CLIER: its reasoning on the state track, with its perception on the vision track (see the module docstring)."""

    grants: tuple[str, ...] = ()  # the learned configuration needs no ground truth; --gt opens grants for ablations
    tracks: tuple[str, ...] = ("state", "vision")  # the tracks it runs

    def __init__(self, checkpoint: str | Path | None = None) -> None:
        self.folder = Path(checkpoint or os.environ.get(CHECKPOINT_ENV) or SHIPPED)
        self.stats: Counter = Counter()
        self._perception: dict = {}

    @cached_property
    def reader(self) -> ProgramReader:
        return ProgramReader(self.folder / "program")

    @cached_property
    def planner(self) -> Planner:
        return Planner(self.folder / "planner")

    def perception(self, dataset: str, named: bool = True):
        """The segmentation and attribute heads for ``dataset`` (``EpisodeInfo.dataset``): the checkpoint's
        DATASET/ folder where it has one (see :func:`perception_folder`), loaded once per dataset. ``named``:
        the attribute heads must have been trained on that dataset (not so when the attributes are granted)."""
        from shopvrb2.baselines.clier.perception.perceive import Perception

        if dataset not in self._perception:
            segmentation, _ = load_module(perception_folder(self.folder, dataset, "segmentation"), "segmentation")
            folder = perception_folder(self.folder, dataset, "attributes")
            attributes, card = load_module(folder, "attributes")
            self._perception[dataset] = (Perception(segmentation, attributes, card["labels"]), folder, card)
        perception, folder, card = self._perception[dataset]
        if named:
            check_perception_dataset(folder, card, dataset)
        return perception

    def reset(self, episode: EpisodeInfo) -> None:
        torch.set_num_threads(1)
        self.scene = None
        if episode.track == "vision":
            from shopvrb2.baselines.clier.vision import VisionScene

            gt = vision_gt(episode)
            perception = None if set(gt) == {"pose", "attributes"} else self.perception(episode.dataset, "attributes" not in gt)
            self.scene = VisionScene(episode, perception, gt)
        self.graph = SceneGraph(episode.objects)
        granted = granted_program(episode)
        self.program = granted if granted is not None else self.reader(episode.instruction)
        self.oracle_planner = planner_granted(episode)

    def act(self, observation: Observation) -> AgentAction:
        if self.program is None:
            return give_up("program_error")
        if self.scene is not None:  # vision: the graph from perception, as the state track would report it
            retries = self.scene.retries
            observation = observation.model_copy(update={"objects": self.scene.states(observation)})
            self.stats["retry_offset"] += self.scene.retries - retries  # searches after a bad_target
            if not observation.objects:
                return give_up("recognition_error")
            if not self.graph.objects:
                self.graph = SceneGraph(self.scene.objects)
        self.graph.update(observation)
        result = self.graph.run(self.program)
        if result.status == Status.FAILURE and self.scene is not None:  # a filter the perceived attributes miss
            result = self._relabel(result)
        if result.status == Status.FAILURE:
            return give_up("program_error")
        if result.status == Status.ANSWER:
            return answer(*result.answer)
        if self.oracle_planner:
            self.stats["oracle_planner"] += 1
            action = oracle.next_action(oracle_view(observation), result)
            chosen = done() if action is None else primitive(action.primitive, action.target, action.side)
        else:
            self.stats["network"] += 1
            chosen = self.planner(observation, sub_goal(result, observation))
        if chosen.kind == "done" and result.answer:  # a composed task ends with its query's answer
            return answer(*result.answer)
        return chosen if self.scene is None else self._with_estimate(chosen)

    def _relabel(self, result):
        """Where the program fails on the perceived attributes, the relabels under which it runs (see
        :meth:`~shopvrb2.baselines.clier.vision.VisionScene.relabelled`), kept for the episode."""
        changes = self.scene.relabelled(self.program, self.graph.executor_graph())
        if not changes:
            return result
        objects = {o.index: o for o in self.graph.objects}
        for index, attribute, value in changes:
            objects[index] = objects[index].model_copy(update={attribute: value})
        self.graph.objects = sorted(objects.values(), key=lambda o: o.index)
        self.stats["relabel"] += len(changes)
        return self.graph.run(self.program)

    def _with_estimate(self, action: AgentAction) -> AgentAction:
        """A vision-track action: the target index becomes the tracked object's estimate."""
        if action.kind != "primitive" or action.target < 0:
            return action
        if action.primitive not in ("move", "approach"):  # the other primitives act on what is held or approached
            return primitive(action.primitive)
        retries = self.scene.retries
        estimate = self.scene.estimate(action.target)
        self.stats["retry_offset"] += self.scene.retries - retries
        return give_up("recognition_error") if estimate is None else primitive(action.primitive, estimate=estimate)


def oracle_view(observation: Observation):
    from shopvrb2.baselines.oracle import ObservedScene

    return ObservedScene(observation)
