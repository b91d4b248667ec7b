"""Does measuring matter? The ``prior`` agent (predicts every hidden property from appearance, never measures)
against the oracle (measures), per family, in both weight profiles, with the chance level of each family.

Run: ``.venv/bin/python bench/prior_vs_oracle.py --train 600 --test 20 --workers 2``. Per profile it generates
``--train`` train scenes and ``--test`` test scenes per family (160x120 images, no demonstrations) under
``/tmp/issue-14/prior-<profile>-<train>-<test>`` (reused), fits the prior on the train split at its first
episode, and evaluates both agents on the test split. Chance: 1/k for a choice among k objects, 1/k! for an
order of k, averaged over the family's test episodes; queries have none (a guess within the tolerance).
Writes ``bench/results/prior_vs_oracle.json``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections import Counter, defaultdict
from pathlib import Path

from results_file import update_results  # bench/results_file.py, beside this script

import shopvrb2  # noqa: F401
from shopvrb2.evaluator.evaluate import EvaluationConfig, evaluate
from shopvrb2.generators.config import GenerateConfig, SceneSettings
from shopvrb2.generators.pipeline import generate
from shopvrb2.generators.templates import resolve_families
from shopvrb2.io.dataset import load_episodes

RESULTS = Path(__file__).parent / "results"


def chance(scene) -> float | None:
    """The success rate of a uniform guess on the episode's hidden-property choice (None: no choice)."""
    for node in scene.program:
        members = len(scene.program[node.inputs[0]].output) if node.inputs else 0
        if node.type in ("filter_weight", "filter_stiffness"):
            return 1.0 / members
        if node.type == "order_weight":
            return 1.0 / math.factorial(members)
    return None


def dataset(profile: str, train: int, test: int, families: str, workers: int) -> Path:
    n_families = len(resolve_families(families, profile))
    root = Path(f"/tmp/issue-14/prior-{profile}-{train}-{test}-{families.strip('+')}")
    scenes = train + test * n_families
    config = GenerateConfig(scenes=scenes, seed=5, split_ratios=(train, 0, test * n_families), sequences=False,
                            families=families, scene=SceneSettings(width=160, height=120, weight_profile=profile))
    generate(config, root, workers=workers)
    return root


def run(agent: str, root: Path, workers: int) -> dict[str, Counter]:
    if agent == "prior":
        from shopvrb2.baselines.prior import prepare_model

        prepare_model(root)  # fitted on the public train split, as 'shopvrb2 evaluate prior' does
    out = root.parent / f"{root.name}-eval-{agent}"
    result = evaluate(EvaluationConfig(agent=agent, root=str(root), isolation="inline"), out, workers=workers)
    tally: dict[str, Counter] = defaultdict(Counter)
    for r in result.results:
        tally[r.family]["n"] += 1
        tally[r.family]["ok"] += r.success
    return tally


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--train", type=int, default=600)
    parser.add_argument("--test", type=int, default=20, help="test episodes per family")
    parser.add_argument("--profiles", default="default,muble")
    parser.add_argument("--families", default="all")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path, default=RESULTS / "prior_vs_oracle.json")
    args = parser.parse_args()
    report: dict = {}  # this run's profiles, merged into --out
    for profile in args.profiles.split(","):
        t0 = time.perf_counter()
        root = dataset(profile, args.train, args.test, args.families, args.workers)
        prior, oracle = run("prior", root, args.workers), run("oracle", root, args.workers)
        levels = defaultdict(list)
        for scene in load_episodes(root, "test", images=False):
            c = chance(scene)
            if c is not None:
                levels[scene.family].append(c)
        rows = {}
        for family in oracle:
            rows[family] = {
                "episodes": oracle[family]["n"],
                "prior": round(prior[family]["ok"] / max(prior[family]["n"], 1), 3),
                "oracle": round(oracle[family]["ok"] / oracle[family]["n"], 3),
                "chance": round(sum(levels[family]) / len(levels[family]), 3) if levels[family] else None,
            }
        report[f"{profile}{'' if args.families == 'all' else ' ' + args.families}"] = {
            "train_scenes": args.train, "families": rows, "seconds": round(time.perf_counter() - t0, 1),
            "command": "bench/prior_vs_oracle.py " + " ".join(sys.argv[1:])}
        print(profile, json.dumps(rows, indent=1), flush=True)
    update_results(args.out, lambda kept: kept.update(report))


if __name__ == "__main__":
    main()
