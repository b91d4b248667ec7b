"""Training data for CLIER from a generated dataset's public Parquet splits, read as any user would.

Only the public files are read: ``data/`` (instructions and programs of the train and val splits) and
``sequences/`` (the oracle's demonstration keyframes), through Hugging Face ``datasets``
(``load_dataset("parquet", data_files=...)`` on the shards the manifest lists, streamed, so nothing is
cached). Nothing under ``private/`` is ever opened, and a split whose ground truth is withheld is refused.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from shopvrb2.baselines.clier.features import ACTIONS, TRAIN_SLOTS, encode
from shopvrb2.baselines.clier.graph import SceneGraph, sub_goal
from shopvrb2.baselines.oracle import ObservedScene
from shopvrb2.errors import DatasetFileError, InvalidInputError
from shopvrb2.generators import oracle
from shopvrb2.io.layout import PRIVATE_DIR
from shopvrb2.io.manifest import read_manifest
from shopvrb2.io.shards import sha256_file
from shopvrb2.programs import ProgramNode, nodes_to_strings
from shopvrb2.records import AgentAction, Keyframe, Observation, VisibleObject

SCENE_COLUMNS = ["scene_id", "family", "instruction", "program", "ground_truth_withheld", "objects"]
KEYFRAME_COLUMNS = ["scene_id", "step", "action", "result", "robot", "objects", "sim_time"]


@dataclass(frozen=True)
class Task:
    """One scene's task as training needs it: the instruction, its program and the visible attributes."""

    scene_id: str
    family: str
    instruction: str
    program: list[ProgramNode]
    objects: list[VisibleObject]


def fingerprint(root: Path | str) -> str:
    """sha256 of the dataset's manifest (which shards, with their hashes)."""
    read_manifest(Path(root))  # a missing or malformed manifest is one clear line
    return sha256_file(Path(root) / "manifest.json")


def _public(paths: list[str]) -> list[str]:
    return [p for p in paths if not p.startswith(f"{PRIVATE_DIR}/")]


def public_rows(root: Path, paths: list[str], columns: list[str]) -> Iterator[dict]:
    """The rows (``columns`` only) of the public shards among ``paths``, read by ``datasets`` as a user would."""
    import datasets

    files = [str(root / p) for p in _public(paths)]
    if not files:
        return iter(())
    datasets.disable_progress_bars()
    return iter(datasets.load_dataset("parquet", data_files={"rows": files}, split="rows", streaming=True,
                                      columns=columns))


def load_tasks(root: Path | str, split: str) -> list[Task]:
    """The instructions, programs and visible attributes of a public split."""
    root = Path(root)
    manifest = read_manifest(root)
    if split not in manifest.counts:
        raise InvalidInputError(f"{root} has no {split!r} split (it has: {', '.join(manifest.counts)})")
    tasks = []
    for row in public_rows(root, [s.path for s in manifest.shards if s.split == split], SCENE_COLUMNS):
        if row["ground_truth_withheld"]:
            raise InvalidInputError(f"{root}: the {split} split's ground truth is withheld; train on train/val")
        objects = [VisibleObject(**{k: o[k] for k in VisibleObject.model_fields}) for o in row["objects"]]
        tasks.append(Task(row["scene_id"], row["family"], row["instruction"],
                          [ProgramNode.model_validate(n) for n in row["program"]], objects))
    return tasks


def program_pairs(root: Path | str, split: str) -> list[tuple[str, list[str]]]:
    """(instruction, program tokens) of every scene of a public split."""
    return [(t.instruction, nodes_to_strings(t.program)) for t in load_tasks(root, split)]


def resampled_pairs(root: Path | str, split: str, seed: int) -> list[tuple[str, list[str]]]:
    """More (instruction, program tokens) pairs for the scenes of a public split: one instruction of every
    family the scene can pose, drawn by the project's own instruction generator from the public template
    files (as the dataset's instructions were), seeded by (seed, scene index, family)."""
    from shopvrb2.generators.instructions import generate_instruction
    from shopvrb2.generators.templates import builtin_templates
    from shopvrb2.programs import graph_from_scene
    from shopvrb2.records import Scene

    root = Path(root)
    columns = [f for f in Scene.model_fields if f not in ("image", "depth")]
    empty = {"bytes": b"", "path": ""}
    pairs = []
    for row in public_rows(root, [s.path for s in read_manifest(root).shards if s.split == split], columns):
        scene = Scene.model_validate({**row, "image": empty, "depth": empty})
        graph = graph_from_scene(scene)
        for k, template in enumerate(builtin_templates()):
            rng = np.random.default_rng(np.random.SeedSequence([seed, scene.index, k]))
            instruction = generate_instruction(template, graph, rng)
            if instruction is not None:
                pairs.append((instruction.text, nodes_to_strings(instruction.program)))
    return pairs


PARAPHRASES = Path(__file__).with_name("paraphrases.yaml")


def paraphrased_pairs(root: Path | str, split: str, seed: int, path: Path = PARAPHRASES) -> list[tuple[str, list[str]]]:
    """One more (instruction, program tokens) pair per scene of a public split: its task re-worded with one
    of CLIER's own paraphrase frames (``paraphrases.yaml``; a family without frames there is skipped),
    seeded by (seed, scene position)."""
    from shopvrb2.generators.phrasings import heldout_phrasings, rephrase

    families = heldout_phrasings(str(path))["texts"]
    return [(rephrase(t.family, t.program, seed, k, path=str(path), synonyms=False), nodes_to_strings(t.program))
            for k, t in enumerate(load_tasks(root, split)) if t.family in families]


def composed_pairs(pairs: list[tuple[str, list[str]]], count: int, seed: int,
                   path: Path = PARAPHRASES) -> list[tuple[str, list[str]]]:
    """``count`` composed (instruction, program tokens) pairs drawn from ``pairs``: a measuring instruction
    worded as an order, then an action's, joined by one of CLIER's own ``compositions`` frames
    (``paraphrases.yaml``), with the two programs in sequence as the generator composes them; draw k is
    seeded by (seed, k). Empty where ``pairs`` lacks either kind."""
    from shopvrb2.generators.compositions import as_clause, compose_programs
    from shopvrb2.generators.phrasings import heldout_phrasings
    from shopvrb2.programs import nodes_from_strings

    frames = heldout_phrasings(str(path))["compositions"]
    measuring = [p for p in pairs if p[1][-1].startswith("query_") and not p[0].rstrip().endswith("?")]
    actions = [p for p in pairs if not p[1][-1].startswith("query_")]
    if not measuring or not actions:
        return []
    composed = []
    for k in range(count):
        rng = np.random.default_rng(np.random.SeedSequence([seed, k]))
        (first, a), (then, b) = measuring[int(rng.integers(len(measuring)))], actions[int(rng.integers(len(actions)))]
        text = frames[int(rng.integers(len(frames)))].format(first=as_clause(first), then=as_clause(then))
        program = compose_programs(nodes_from_strings(a), nodes_from_strings(b))
        composed.append((text[0].upper() + text[1:], nodes_to_strings(program)))
    return composed


def load_demonstrations(root: Path | str, split: str) -> dict[str, list[Keyframe]]:
    """The public demonstration keyframes of ``split`` (without images) by scene id, in step order."""
    root = Path(root)
    paths = _public([s.path for s in read_manifest(root).sequence_shards if s.split == split])
    if not paths:
        raise DatasetFileError(f"{root}: no public demonstrations for split {split!r} (generated with --no-sequences?)")
    empty = {"bytes": b"", "path": ""}
    episodes: dict[str, list[Keyframe]] = {}
    for row in public_rows(root, paths, KEYFRAME_COLUMNS):
        keyframe = Keyframe.model_validate({**row, "image": empty, "depth": empty, "masks": []})
        episodes.setdefault(keyframe.scene_id, []).append(keyframe)
    return {k: sorted(v, key=lambda f: f.step) for k, v in episodes.items()}


def as_observation(keyframe: Keyframe) -> Observation:
    """A demonstration keyframe as the state-track observation an agent would have received."""
    action = keyframe.action
    last = None if action.primitive == "START" else AgentAction(kind="primitive", primitive=action.primitive,
                                                                target=action.target, side=action.side)
    robot_record = Observation.model_fields["robot"].annotation
    fields = robot_record.model_fields
    robot = robot_record.model_validate({k: v for k, v in keyframe.robot.model_dump().items() if k in fields})
    if "wrist_force" in fields:
        robot = robot.model_copy(update={"wrist_force": (0.0, 0.0, 0.0)})  # the features never read a raw force
    return Observation(step=keyframe.step, track="state", sim_time=keyframe.sim_time, robot=robot, last_action=last,
                       result=None if last is None else keyframe.result, objects=keyframe.objects)


@dataclass
class PlannerSamples:
    """Stacked planner samples: inputs, the next recorded action and its target (-1: untargeted)."""

    goal: np.ndarray  # (S, G)
    objects: np.ndarray  # (S, TRAIN_SLOTS, F)
    mask: np.ndarray  # (S, TRAIN_SLOTS) bool
    action: np.ndarray  # (S,) int64
    target: np.ndarray  # (S,) int64
    retry: np.ndarray  # (S,) bool: a keyframe of a retry (see ``episode_samples``)

    def __len__(self) -> int:
        return len(self.action)


FIELDS = ("goal", "objects", "mask", "action", "target", "retry")


def concatenate(parts: list[PlannerSamples]) -> PlannerSamples:
    """The samples of several splits (or datasets), one after the other."""
    return PlannerSamples(*(np.concatenate([getattr(p, f) for p in parts]) for f in FIELDS))


def label_of(next_keyframe: Keyframe | None) -> tuple[str, int]:
    if next_keyframe is None:
        return "done", -1
    action = next_keyframe.action
    if action.primitive == "move" and action.side:
        return "move_side", -1
    return action.primitive, action.target


def episode_samples(task: Task, keyframes: list[Keyframe]) -> list[tuple]:
    """(goal, objects, mask, action, target, retry) for each keyframe of one demonstration where the executor
    asks for an action. The last keyframe is labelled ``done`` when the oracle, on that observation, has
    nothing left to do (the demonstration ended on its own); otherwise it has no label and is left out.

    ``retry`` marks the keyframes where the demonstration does again what it did before: those after a
    failed primitive, and those whose label (primitive, target) for the same sub-goal object was already a
    label earlier in the episode (a stack's top re-grasped after it slid off, a removed object placed
    again). They are rare in the demonstrations and decide whether the planner stops too early; training
    weights them (``TrainSettings.retry_weight``)."""
    graph = SceneGraph(task.objects)
    samples = []
    seen: set[tuple] = set()
    for k, keyframe in enumerate(keyframes):
        observation = as_observation(keyframe)
        graph.update(observation)
        result = graph.run(task.program)
        goal = sub_goal(result, observation)
        if goal is None or len(observation.objects) > TRAIN_SLOTS:  # stacked into fixed-size arrays
            continue
        following = keyframes[k + 1] if k + 1 < len(keyframes) else None
        if following is None and oracle.next_action(ObservedScene(observation), result) is not None:
            continue
        name, target = label_of(following)
        key = (name, target, goal.kind, goal.primary)
        retry = key in seen or (observation.result is not None and not observation.result.success)
        seen.add(key)
        samples.append((*encode(observation, goal), ACTIONS.index(name), target, retry))
    return samples


def planner_samples(root: Path | str, split: str) -> PlannerSamples:
    """Every labelled keyframe of a public split's demonstrations."""
    tasks = {t.scene_id: t for t in load_tasks(root, split)}
    rows = []
    for scene_id, keyframes in sorted(load_demonstrations(root, split).items()):
        if scene_id in tasks and tasks[scene_id].program:
            rows.extend(episode_samples(tasks[scene_id], keyframes))
    if not rows:
        raise DatasetFileError(f"{root}: no planner samples in split {split!r}")
    goal, objects, mask, action, target, retry = zip(*rows, strict=True)
    return PlannerSamples(np.stack(goal), np.stack(objects), np.stack(mask), np.asarray(action, np.int64),
                          np.asarray(target, np.int64), np.asarray(retry, bool))
