"""CLIER's perception and the vision track: the figures of docs/baselines.md (perception), in one run.

Run: ``.venv/bin/python bench/clier_perception.py --data DIR --eval-data DIR2 [--episodes N] [--workers 2]``
(DIR: a dataset with test demonstrations, for the keyframe figures; DIR2: the dataset whose test split
the closed-loop runs use). Writes ``bench/results/clier_perception.json`` (a YCB-VRB ``--data``:
``bench/results/clier_perception_ycb-vrb.json``). The perception heads are those the agent would load for
DIR's dataset (``CHECKPOINT/DATASET/`` where the checkpoint has one).

- ``perception``: on the test split's demonstration keyframes (read from the private sequences, as a
  benchmark may): recall at IoU 0.5 and COCO mask AP of the segmentation; attribute accuracy of the
  predicted instances matched to a ground-truth mask (IoU >= 0.5); median position error (m) and yaw
  error (degrees, non-round objects, modulo the box's symmetry) of objects not in the gripper. Recall and
  accuracies carry a 95 % interval from resampling scenes (``*_ci95_scenes``).
- ``first_keyframes``: on the first keyframe the evaluator sends in each of the first N test episodes of
  DIR2 (the frames the tracks start from): objects missed and extra detections, matching detections to
  objects by x-y position within 6 cm (Hungarian, as the tracker would), and matched objects misnamed.
- ``latency``: the vision agent's ``act`` per keyframe on one core (perception, tracking, executor,
  planner), replayed over test keyframes; median and 90th percentile (ms), wall clock and the process's
  CPU time (one torch thread: the CPU time is the single-core cost even on a loaded machine, whose 1-minute
  load average is recorded).
- ``closed_loop``: ``clier`` on the vision track, learned perception and ``--gt pose,attributes``, on the
  first N test episodes of DIR2, one after the other with the same workers: success per family; with
  ``--seeds 0,1,2`` once per evaluation seed, and the mean over the seeds.
- ``training``: training time and validation metrics from the checkpoints' cards.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from collections import Counter
from pathlib import Path

import numpy as np
import torch
from clier import closed_loop_figures  # bench/clier.py, beside this script
from results_file import update_results

import shopvrb2  # noqa: F401
from shopvrb2.baselines.clier.agent import ClierAgent
from shopvrb2.baselines.clier.checkpoint import SHIPPED, load_module, perception_folder, read_card
from shopvrb2.baselines.clier.perception import samples
from shopvrb2.baselines.clier.perception.attributes import ATTRIBUTES
from shopvrb2.baselines.clier.perception.metrics import mask_ap, mask_iou, recall_at
from shopvrb2.baselines.clier.perception.perceive import Perception
from shopvrb2.baselines.clier.perception.pose import ROUND_SHAPES
from shopvrb2.evaluator.evaluate import EvaluationConfig
from shopvrb2.io.manifest import read_manifest
from shopvrb2.records import EpisodeInfo, Observation, RobotState

RESULTS = Path(__file__).parent / "results"


def _yaw_error(predicted: float, truth: float, bbox) -> float:
    if bbox[0] < bbox[1]:  # the estimate's own x runs along the long side
        truth += np.pi / 2
    d = (predicted - truth) % np.pi
    return float(np.degrees(min(d, np.pi - d)))


def scene_interval(hits: dict[str, Counter], key: str, total: str, draws: int = 2000) -> list[float]:
    """95 % interval of sum(hits[key]) / sum(hits[total]) by resampling scenes (a scene's keyframes are
    correlated, so they are resampled together), seeded."""
    counts = np.array([[c[key], c[total]] for c in hits.values()], float)
    rng = np.random.default_rng(0)
    picks = counts[rng.integers(0, len(counts), size=(draws, len(counts)))].sum(1)
    ratios = picks[:, 0] / np.maximum(picks[:, 1], 1)
    return [float(np.percentile(ratios, 2.5)), float(np.percentile(ratios, 97.5))]


def perception_figures(root: Path, perception: Perception, every: int) -> dict:
    truth, predicted, scored = [], [], []
    right, seen = Counter(), Counter()
    per_scene: dict[str, Counter] = {}  # recall and attribute hits per scene, for the intervals
    position, yaw = [], []
    for frame in samples.frames(root, "test", every, private=True):
        found = perception.frame(frame.camera, frame.keyframe.image.bytes, frame.keyframe.depth.bytes)
        gts = [(i, m) for i, m in enumerate(frame.masks) if m.any()]
        truth.append([m for _, m in gts])
        predicted.append([d.mask for d in found])
        scored.append([(d.mask, d.score) for d in found])
        scene = per_scene.setdefault(frame.scene_id, Counter())
        for i, g in gts:
            ious = [mask_iou(g, d.mask) for d in found]
            scene["objects"] += 1
            if not ious or max(ious) < 0.5:
                continue
            scene["recalled"] += 1
            d, o, state = found[int(np.argmax(ious))], frame.objects[i], frame.keyframe.objects[i]
            for a in ATTRIBUTES:
                seen[a] += 1
                right[a] += d.attributes[a] == getattr(o, a)
                scene[a] += d.attributes[a] == getattr(o, a)
            if not state.in_gripper:
                position.append(float(np.linalg.norm(np.asarray(d.pose.position) - np.asarray(state.position))))
                if o.shape not in ROUND_SHAPES:
                    w, x, y, z = state.orientation
                    yaw.append(_yaw_error(d.pose.yaw, float(np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))), o.bbox))
    large = [[g for g in gts if g.sum() >= 50] for gts in truth]
    return {"keyframes": len(truth), "objects": sum(map(len, truth)), "scenes": len(per_scene),
            "recall50": recall_at(truth, predicted), "recall50_masks_50px_or_more": recall_at(large, predicted),
            "recall50_ci95_scenes": scene_interval(per_scene, "recalled", "objects"),
            "attribute_accuracy_ci95_scenes": {a: scene_interval(per_scene, a, "recalled") for a in ATTRIBUTES},
            **mask_ap(truth, scored),
            "attribute_accuracy": {a: right[a] / max(1, seen[a]) for a in ATTRIBUTES}, "matched_objects": seen["name"],
            "position_error_m": {"median": statistics.median(position), "p90": float(np.percentile(position, 90)),
                                 "n": len(position)},
            "yaw_error_deg": {"median": statistics.median(yaw), "p90": float(np.percentile(yaw, 90)), "n": len(yaw)}}


def first_keyframe_figures(root: Path, perception: Perception, episodes: int) -> dict:
    """Missed objects, extra detections and misnamed objects on the first evaluation keyframe of each episode."""
    from scipy.optimize import linear_sum_assignment

    from shopvrb2.evaluator.evaluate import episode_seed, worker_simulation
    from shopvrb2.generators.demonstrations import KeyframeCamera
    from shopvrb2.io.dataset import load_episodes

    scenes = load_episodes(root, "test", images=False)[:episodes]
    sim = worker_simulation(scenes[0].dataset)
    size = EvaluationConfig(agent="clier", root=str(root)).frame_size  # the frames the evaluator sends
    camera = KeyframeCamera(sim, *size)
    missed, extra, misnamed, objects = Counter(), 0, 0, 0
    try:
        for scene in scenes:
            sim.reset(scene, episode_seed(0, scene.index))
            found = perception.frame(scene.camera.resized(*size), *camera.frames())
            truth = np.array([o.position[:2] for o in scene.objects])
            seen = np.array([d.pose.position[:2] for d in found]).reshape(-1, 2)
            cost = np.linalg.norm(truth[:, None] - seen[None], axis=2)
            rows, columns = linear_sum_assignment(cost) if len(seen) else ((), ())
            matched = {i: j for i, j in zip(rows, columns, strict=True) if cost[i, j] < 0.06}
            objects += len(truth)
            extra += len(found) - len(matched)
            for i, o in enumerate(scene.objects):
                if i not in matched:
                    missed[o.name] += 1
                else:
                    misnamed += found[matched[i]].attributes["name"] != o.name
    finally:
        camera.close()
    return {"episodes": len(scenes), "objects": objects, "missed": sum(missed.values()),
            "missed_by_name": dict(missed), "extra_detections": extra, "misnamed": misnamed}


def latency_figures(root: Path, folder: Path, every: int, dataset: str) -> dict:
    """The agent's act() per keyframe on one core, over test keyframes (each episode replayed in order)."""
    from shopvrb2.io.dataset import load_episodes

    instructions = {s.scene_id: s.instruction for s in load_episodes(root, "test", images=False)}
    agent = ClierAgent(folder)
    times, cpu_times, current = [], [], None
    for frame in samples.frames(root, "test", every, private=True):
        if frame.scene_id != current:
            current = frame.scene_id
            agent.reset(EpisodeInfo(scene_id=current, dataset=dataset, split="test", index=0, seed=0,
                                    instruction=instructions[current], track="vision", max_primitives=60,
                                    camera=frame.camera))
        k = frame.keyframe
        robot = RobotState.model_validate({f: getattr(k.robot, f) for f in RobotState.model_fields})
        observation = Observation(step=k.step, track="vision", sim_time=k.sim_time, robot=robot,
                                  rgb=k.image.bytes, depth=k.depth.bytes)
        start, cpu = time.perf_counter(), time.process_time()
        agent.act(observation)
        times.append((time.perf_counter() - start) * 1000)
        cpu_times.append((time.process_time() - cpu) * 1000)
    return {"keyframes": len(times), "median_ms": statistics.median(times), "p90_ms": float(np.percentile(times, 90)),
            "cpu_median_ms": statistics.median(cpu_times), "cpu_p90_ms": float(np.percentile(cpu_times, 90)),
            "load_average_1min": os.getloadavg()[0]}


def closed_loop(root: Path, folder: Path, episodes: int, workers: int, out: Path, seed: int = 0) -> dict:
    os.environ["SHOPVRB2_CLIER_CHECKPOINT"] = str(folder.resolve())
    figures = {}
    for label, grants in (("learned", ()), ("gt_pose_attributes", ("poses", "attributes"))):
        config = EvaluationConfig(agent="clier", root=str(root), split="test", track="vision", episodes=episodes,
                                  grants=grants, seed=seed)
        figures[label] = closed_loop_figures(config, out / f"{label}-{episodes}-seed{seed}", workers)
    figures["gap_per_family"] = {f: figures["gt_pose_attributes"]["families"][f]["rate"] - v["rate"]
                                 for f, v in figures["learned"]["families"].items()
                                 if f in figures["gt_pose_attributes"]["families"]}
    return figures


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, required=True)
    parser.add_argument("--eval-data", type=Path, required=True)
    parser.add_argument("--checkpoint", type=Path, default=SHIPPED)
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--every", type=int, default=2, help="every N-th test keyframe")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--parts", default="perception,latency,closed_loop")
    parser.add_argument("--seeds", default="0", help="closed_loop: evaluation seeds, a comma list (one run each)")
    parser.add_argument("--out", type=Path, default=Path("/tmp/clier-perception-bench"))
    parser.add_argument("--tag", default="", help="suffix of the result keys written (e.g. the heads compared)")
    args = parser.parse_args()
    tag = f"_{args.tag}" if args.tag else ""
    torch.set_num_threads(1)
    dataset = read_manifest(args.data).dataset
    seeds = [int(s) for s in args.seeds.split(",")]
    path = RESULTS / ("clier_perception.json" if dataset == "shop-vrb2" else f"clier_perception_{dataset}.json")
    results: dict = {}  # this run's keys, merged into the file at the end
    parts = args.parts.split(",")
    command = (f"python bench/clier_perception.py --data {args.data} --eval-data {args.eval_data} "
               f"--episodes {args.episodes} --every {args.every} --workers {args.workers} --parts {args.parts}"
               + (f" --seeds {args.seeds}" if args.seeds != "0" else "")
               + (f" --checkpoint {args.checkpoint}" if args.checkpoint != SHIPPED else "")
               + (f" --tag {args.tag}" if args.tag else ""))
    folders = {m: perception_folder(args.checkpoint, dataset, m) for m in ("segmentation", "attributes")}
    results[f"training{tag}"] = {m: {"folder": str(folders[m].relative_to(args.checkpoint)), **{
        k: read_card(folders[m]).get(k) for k in ("training_seconds", "val_metrics", "parameters", "command",
                                                  "train_examples", "dataset", "dataset_fingerprint")}}
                           for m in ("segmentation", "attributes")}
    if {"perception", "latency", "first_keyframes"} & set(parts):
        seg, _ = load_module(folders["segmentation"], "segmentation")
        att, card = load_module(folders["attributes"], "attributes")
        perception = Perception(seg, att, card["labels"])
    if "perception" in parts:
        results[f"perception{tag}"] = {"command": command, **perception_figures(args.data, perception, args.every)}
        print(json.dumps(results[f"perception{tag}"], indent=1))
    if "first_keyframes" in parts:
        results[f"first_keyframes_{args.episodes}{tag}"] = {
            "command": command, **first_keyframe_figures(args.eval_data, perception, args.episodes)}
        print(results[f"first_keyframes_{args.episodes}{tag}"])
    if "latency" in parts:
        results[f"latency_one_core{tag}"] = {"command": command, **latency_figures(args.data, args.checkpoint,
                                                                                 args.every, dataset)}
        print(results[f"latency_one_core{tag}"])
    if "closed_loop" in parts and seeds == [0]:
        results[f"closed_loop_{args.episodes}{tag}"] = {"command": command, **closed_loop(
            args.eval_data, args.checkpoint, args.episodes, args.workers, args.out)}
        print(json.dumps(results[f"closed_loop_{args.episodes}{tag}"], indent=1))
    elif "closed_loop" in parts:
        runs = {str(s): closed_loop(args.eval_data, args.checkpoint, args.episodes, args.workers, args.out, s)
                for s in seeds}
        mean = {label: statistics.mean(r[label]["success"] for r in runs.values())
                for label in ("learned", "gt_pose_attributes")}
        results[f"closed_loop_{args.episodes}_seeds{tag}"] = {"command": command, "seeds": runs, "mean_success": mean}
        print(json.dumps(results[f"closed_loop_{args.episodes}_seeds{tag}"], indent=1))
    update_results(path, lambda kept: kept.update(results), sort_keys=True)  # keeps other runs' keys


if __name__ == "__main__":
    main()
