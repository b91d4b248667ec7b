"""CLIER (state track, learned reasoning): the figures of docs/baselines.md, measured in one run.

Run: ``.venv/bin/python bench/clier.py --data DIR [--checkpoint DIR] [--episodes N] [--workers 2]``
(DIR: a dataset from ``shopvrb2 generate``; the checkpoints default to the shipped ones). Writes
``bench/results/clier.json`` and prints a summary.

- ``program``: exact match of the greedy program on every test-split instruction, and on the same scenes
  re-worded with the held-out phrasings (:mod:`shopvrb2.generators.phrasings`); malformed outputs counted
  (stored as ``program_DATANAME``).
- ``planner``: next-action accuracy (action and target) on the val split's demonstration keyframes.
- ``latency``: reasoning per keyframe on one core (``torch.set_num_threads(1)``): scene graph, executor,
  features and the planner, replayed over val keyframes; and the program generator once per instruction.
  Medians over the calls.
- ``closed_loop``: ``clier`` and ``oracle`` on the first N test episodes, one after the other in the same
  run (same workers): success per family, outcome shares, wall time (stored as ``closed_loop_DATANAME_N``;
  ``--agents`` runs some of them, merged with the others' earlier figures on the same dataset).
- ``training``: the training time and validation metrics written in the checkpoints' cards.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from collections import Counter
from pathlib import Path

import torch
from results_file import update_results  # bench/results_file.py, beside this script

import shopvrb2  # noqa: F401
from shopvrb2.baselines.clier import data as clier_data
from shopvrb2.baselines.clier.agent import Planner, ProgramReader
from shopvrb2.baselines.clier.checkpoint import SHIPPED, read_card
from shopvrb2.baselines.clier.graph import SceneGraph, sub_goal
from shopvrb2.baselines.clier.train import planner_accuracy
from shopvrb2.evaluator.evaluate import EvaluationConfig, evaluate, write_reports
from shopvrb2.generators.phrasings import rephrase
from shopvrb2.io.dataset import load_episodes
from shopvrb2.programs import Status, nodes_to_strings

RESULTS = Path(__file__).parent / "results"


def program_figures(root: Path, folder: Path) -> dict:
    reader = ProgramReader(folder / "program")
    scenes = load_episodes(root, "test", images=False)  # the bench scores, so it may read the withheld truth
    out = {}
    for name, text_of in (("test", lambda s: s.instruction),
                          ("test_heldout_frames", lambda s: rephrase(s.family, s.program, 1, s.index, synonyms=False)),
                          ("test_heldout_frames_and_synonyms", lambda s: rephrase(s.family, s.program, 1, s.index))):
        right, malformed, per_family = 0, 0, Counter()
        for scene in scenes:
            tokens = reader.tokens_for(text_of(scene))
            ok = tokens == nodes_to_strings(scene.program)
            right += ok
            per_family[scene.family] += ok
            malformed += reader(text_of(scene)) is None
        out[name] = {"n": len(scenes), "exact_match": right / len(scenes), "malformed": malformed,
                     "per_family": {f: per_family[f] / sum(s.family == f for s in scenes)
                                    for f in sorted({s.family for s in scenes})}}
    examples = [(s.instruction, rephrase(s.family, s.program, 1, s.index)) for s in scenes[:5]]
    out["heldout_examples"] = examples
    return out


def planner_figures(root: Path, folder: Path) -> dict:
    planner = Planner(folder / "planner")
    samples = clier_data.planner_samples(root, "val")
    return {"val_keyframes": len(samples), **planner_accuracy(planner.model, samples)}


def latency_figures(root: Path, folder: Path, limit: int = 300) -> dict:
    torch.set_num_threads(1)
    reader, planner = ProgramReader(folder / "program"), Planner(folder / "planner")
    tasks = {t.scene_id: t for t in clier_data.load_tasks(root, "val")}
    demos = clier_data.load_demonstrations(root, "val")
    per_keyframe, per_instruction = [], []
    for scene_id, keyframes in sorted(demos.items()):
        task = tasks[scene_id]
        start = time.perf_counter()
        reader(task.instruction)
        per_instruction.append(time.perf_counter() - start)
        graph = SceneGraph(task.objects)
        for keyframe in keyframes:
            observation = clier_data.as_observation(keyframe)
            start = time.perf_counter()
            graph.update(observation)
            result = graph.run(task.program)
            if result.status in (Status.SUBGOAL, Status.GOAL):
                planner(observation, sub_goal(result, observation))
                per_keyframe.append(time.perf_counter() - start)
        if len(per_keyframe) >= limit:
            break
    return {"threads": 1, "keyframes": len(per_keyframe), "median_ms_per_keyframe": 1e3 * statistics.median(per_keyframe),
            "instructions": len(per_instruction), "median_ms_per_instruction": 1e3 * statistics.median(per_instruction)}


def closed_loop(root: Path, folder: Path, episodes: int, workers: int, out: Path, agents: list[str],
                command: str) -> dict:
    """Figures per agent (each with the command that made it); the time ratio when both agents are there."""
    os.environ["SHOPVRB2_CLIER_CHECKPOINT"] = str(folder.resolve())
    figures = {}
    for agent in agents:
        config = EvaluationConfig(agent=agent, root=str(root), split="test", episodes=episodes)
        figures[agent] = {"command": command, **closed_loop_figures(config, out / f"{agent}-{episodes}", workers)}
    return figures


def closed_loop_figures(config: EvaluationConfig, target: Path, workers: int) -> dict:
    """Evaluate ``config`` into a fresh ``target`` and return its figures: episodes, seconds, success with its
    95 % interval, per family (rate and n) and the exit codes."""
    import shutil

    if target.exists():
        shutil.rmtree(target)
    run = evaluate(config, target, workers=workers)
    summary = write_reports(run, workers, "local")
    return {"episodes": len(run.results), "seconds": round(run.seconds, 1), "success": summary.overall.rate,
            "ci95": [summary.overall.ci_low, summary.overall.ci_high],
            "families": {f.family: {"rate": f.rate, "n": f.n} for f in summary.families},
            "codes": dict(Counter(r.code for r in run.results))}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, required=True)
    parser.add_argument("--checkpoint", type=Path, default=SHIPPED)
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--parts", default="program,planner,latency,closed_loop")
    parser.add_argument("--agents", default="clier,oracle", help="closed_loop: the agents, one after the other")
    parser.add_argument("--out", type=Path, default=Path("/tmp/clier-bench"))
    args = parser.parse_args()
    parts = args.parts.split(",")
    checkpoint = "" if args.checkpoint == SHIPPED else f" --checkpoint {args.checkpoint}"
    command = (f"python bench/clier.py --data {args.data}{checkpoint} --episodes {args.episodes} "
               f"--workers {args.workers} --parts {args.parts}")
    new: dict = {}
    if {"planner", "latency"} & set(parts):
        new["command"] = command  # of the planner and latency figures
    new["training"] = {m: {k: read_card(args.checkpoint / m)[k] for k in ("training_seconds", "val_metrics",
                                                                          "parameters", "command")}
                       for m in ("program", "planner")}
    if "program" in parts:
        new[f"program_{args.data.name}"] = {"command": command, **program_figures(args.data, args.checkpoint)}
    if "planner" in parts:
        new["planner"] = planner_figures(args.data, args.checkpoint)
    if "latency" in parts:
        new["latency"] = latency_figures(args.data, args.checkpoint)
    key = f"closed_loop_{args.data.name}_{args.episodes}"  # agents run separately merge on the same data
    if "closed_loop" in parts:
        figures = closed_loop(args.data, args.checkpoint, args.episodes, args.workers, args.out,
                              args.agents.split(","), f"{command} --agents {args.agents}")

    def merge(results: dict) -> None:
        results.update(new)
        if "closed_loop" in parts:
            fingerprint = clier_data.fingerprint(args.data)
            kept = results.get(key, {})
            entry = {k: v for k, v in kept.items()
                     if k in ("clier", "oracle") and kept.get("dataset_fingerprint") == fingerprint}
            entry.update({"dataset_fingerprint": fingerprint, **figures})
            if {"clier", "oracle"} <= set(entry):
                entry["time_ratio_clier_to_oracle"] = entry["clier"]["seconds"] / entry["oracle"]["seconds"]
            results[key] = entry

    results = update_results(RESULTS / "clier.json", merge)  # re-read now: another run may have written
    print(json.dumps({k: v for k, v in results.items() if k in new or k == key}, indent=2)[:6000])

if __name__ == "__main__":
    main()
