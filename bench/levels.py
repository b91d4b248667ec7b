"""Generalisation levels: oracle (and ``prior``) success per level and family next to the i.i.d. test split,
and generation time per level against the i.i.d. splits of the same run.

Run: ``nice -n 10 .venv/bin/python bench/levels.py --episodes 8 --train 40 --seed 20 --workers 2``. Generates one
dataset with ``--levels all`` (``--episodes`` per family for the i.i.d. test split and for every level, per
composition on level 6, ``--train`` train scenes, 160x120 images, no demonstrations) under ``/tmp/issue-19/levels-...`` (reused), then
evaluates each agent on test and on every level split (state track, inline; ``prior`` fitted on the
train split, ``clier`` with its shipped checkpoint, which was trained on data made without levels). Generation time per split is the
sum of its shards' worker seconds divided by its scenes. Writes ``bench/results/levels.json``.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import time
from collections import Counter, defaultdict
from pathlib import Path

import shopvrb2  # noqa: F401
from shopvrb2.baselines.prior import prepare_model
from shopvrb2.evaluator.evaluate import EvaluationConfig, evaluate
from shopvrb2.generators.config import GenerateConfig, SceneSettings
from shopvrb2.generators.levels import load_levels
from shopvrb2.generators.pipeline import generate
from shopvrb2.generators.templates import resolve_families
from shopvrb2.io.dataset import load_episodes

RESULTS = Path(__file__).parent / "results"


def build(args) -> tuple[Path, dict]:
    n_families = len(resolve_families("all"))
    root = Path(f"/tmp/issue-19/levels-{args.train}-{args.episodes}-s{args.seed}")
    config = GenerateConfig(scenes=args.train + args.episodes * n_families, seed=args.seed,
                            split_ratios=(args.train, 0, args.episodes * n_families), sequences=False,
                            levels=("all",), level_episodes=args.episodes, shard_size=args.episodes * 2,
                            scene=SceneSettings(width=160, height=120))
    timing_file = root.parent / f"{root.name}-timing.json"
    if not timing_file.exists():
        shutil.rmtree(root, ignore_errors=True)
        seconds, scenes = defaultdict(float), Counter()

        def on_shard(result) -> None:
            seconds[result.task.split] += result.seconds
            scenes[result.task.split] += result.task.stop - result.task.start
            print(f"  {result.task.split} shard {result.task.index}: {result.seconds:.1f} s", file=sys.stderr)

        t0 = time.perf_counter()
        generate(config, root, workers=args.workers, on_shard=on_shard)
        timing = {"wall_s": round(time.perf_counter() - t0, 1),
                  "per_split": {s: {"scenes": scenes[s], "worker_s_per_scene": round(seconds[s] / scenes[s], 3)}
                                for s in scenes}}
        timing_file.write_text(json.dumps(timing, indent=2))
    return root, json.loads(timing_file.read_text())


def run(agent: str, root: Path, split: str, workers: int) -> dict:
    out = root.parent / f"{root.name}-eval-{agent}-{split}"
    shutil.rmtree(out, ignore_errors=True)  # an evaluation resumes from its --out: a changed agent must run afresh
    result = evaluate(EvaluationConfig(agent=agent, root=str(root), split=split, isolation="inline"), out,
                      workers=workers)
    tally: dict[str, Counter] = defaultdict(Counter)
    failures = Counter()
    for r in result.results:
        tally[r.family]["n"] += 1
        tally[r.family]["ok"] += r.success
        if not r.success:
            failures[f"{r.family}: {r.code} {r.detail}".strip()] += 1
    n, ok = sum(t["n"] for t in tally.values()), sum(t["ok"] for t in tally.values())
    return {"episodes": n, "successes": ok, "success": round(ok / n, 4),
            "families": {f: {"n": t["n"], "ok": t["ok"]} for f, t in sorted(tally.items())},
            "failures": dict(failures)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=8, help="episodes per family, i.i.d. test and each level")
    parser.add_argument("--train", type=int, default=40)
    parser.add_argument("--seed", type=int, default=19)
    parser.add_argument("--agents", default="oracle,prior,clier")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--splits", default="", help="comma list of the splits to evaluate (default: test and every level)")
    parser.add_argument("--out", type=Path, default=RESULTS / "levels.json")
    args = parser.parse_args()
    root, timing = build(args)
    splits = ["test", *(level.name for level in load_levels())]
    if args.splits:
        unknown = set(args.splits.split(",")) - set(splits)
        if unknown:
            parser.error(f"unknown split(s) {', '.join(sorted(unknown))}: choose from {', '.join(splits)}")
        splits = [s for s in splits if s in args.splits.split(",")]
    iid = timing["per_split"]["test"]["worker_s_per_scene"]  # train's shards also pay for building the world
    report = {
        "command": "nice -n 10 .venv/bin/python " + " ".join(sys.argv),
        "machine": "2 shared CPU cores; 160x120 scene images, no demonstrations; state track, inline agents",
        "note": "generation seconds are worker seconds per scene; heldout_instances and clutter pay for one more "
                "world (their object set or settings) per worker; the ratio is against the i.i.d. test split",
        "levels": {level.name: {"number": level.number, "title": level.title} for level in load_levels()},
        "generation": {**timing, "ratio_vs_iid": {s: round(timing["per_split"][s]["worker_s_per_scene"] / iid, 2)
                                                  for s in splits}},
        "objects_per_scene": {s: dict(sorted(Counter(len(e.objects) for e in load_episodes(root, s, images=False)).items()))
                              for s in splits},
        "agents": {},
    }
    for agent in args.agents.split(","):
        if agent == "prior":
            prepare_model(root)  # fitted on the train split, as 'shopvrb2 evaluate prior' does
        report["agents"][agent] = {split: run(agent, root, split, args.workers) for split in splits}
        print(agent, {s: r["success"] for s, r in report["agents"][agent].items()}, file=sys.stderr)
    args.out.write_text(json.dumps(report, indent=2) + "\n")
    print(json.dumps({a: {s: r["success"] for s, r in v.items()} for a, v in report["agents"].items()}, indent=1))


if __name__ == "__main__":
    main()
