"""Evaluation throughput: the oracle through the public protocol on a test split, the cost of running the
agent out of process, and Ray against the local process pool, all on the same episodes in the same run.

Run: ``.venv/bin/python bench/evaluation.py --episodes 40 --workers 2 [--small 10]``.
The dataset (``--episodes`` scenes, all in the test split, equal family shares, no demonstrations) is
generated once into ``bench/results/eval-data-N`` and reused. Writes ``bench/results/evaluation.json``.

- ``oracle``: ``--episodes`` episodes, the agent in its own process (the default), ``--workers`` workers;
  seconds per episode and the projection to the 1000-episode SHOP-VRB2 test split.
- ``overhead``: on the first ``--small`` episodes with one worker, in-process vs own process, alternated
  ``--repeats`` times; the median of each and their ratio.
- ``executors``: the same ``--small`` episodes on the process pool and on a local Ray cluster, 1 and 2 workers.
"""

from __future__ import annotations

import argparse
import json
import shutil
import statistics
import tempfile
import time
from collections import Counter
from pathlib import Path

from results_file import update_results  # bench/results_file.py, beside this script

import shopvrb2  # noqa: F401
from shopvrb2.evaluator.evaluate import EvaluationConfig, evaluate
from shopvrb2.generators.config import GenerateConfig
from shopvrb2.generators.pipeline import generate

RESULTS = Path(__file__).parent / "results"
TEST_SPLIT = 1000


def _dataset(episodes: int, workers: int) -> Path:
    root = RESULTS / f"eval-data-{episodes}"
    config = GenerateConfig(scenes=episodes, seed=0, split_ratios=(0, 0, 1), sequences=False)
    generate(config, root, workers=workers)
    return root


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=40)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--small", type=int, default=10, help="episodes for the overhead and executor runs")
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--parts", default="oracle,overhead,executors", help="which measurements to (re)run")
    args = parser.parse_args()
    root = _dataset(args.episodes, args.workers)
    parts = args.parts.split(",")
    report: dict = {"small": args.small}  # this run's keys, merged into bench/results/evaluation.json

    if "oracle" in parts:
        report["oracle"] = measure_oracle(root, args.episodes, args.workers)
    if "overhead" in parts:
        report["overhead"] = measure_overhead(root, args.small, args.repeats)
    if "executors" in parts:
        report["executors"] = measure_executors(root, args.small)
    print(json.dumps(update_results(RESULTS / "evaluation.json", lambda kept: kept.update(report)), indent=2))


def measure_oracle(root: Path, episodes: int, workers: int) -> dict:
    seconds, results = run_oracle(root, episodes, workers)
    families = Counter(r.family for r in results)
    successes = Counter(r.family for r in results if r.success)
    return {"episodes": len(results), "workers": workers, "seconds": round(seconds, 1),
              "seconds_per_episode": round(seconds / len(results), 2),
              "projected_test_split_minutes": round(seconds / len(results) * TEST_SPLIT / 60, 1),
              "success": round(sum(successes.values()) / len(results), 3),
              "success_per_family": {f: f"{successes[f]}/{n}" for f, n in families.items()},
              "failures": [f"{r.scene_id} {r.code}: {r.detail}" for r in results if not r.success],
              "median_sim_seconds": statistics.median(r.sim_seconds for r in results)}


def measure_overhead(root: Path, episodes: int, repeats: int) -> dict:
    """One worker; the agent in-process vs in its own process, alternated; medians and their ratio."""
    times: dict[str, list[float]] = {"inline": [], "process": []}
    for _ in range(repeats):
        for isolation in times:
            times[isolation].append(run_oracle(root, episodes, 1, isolation=isolation)[0])
    overhead = {k: round(statistics.median(v), 1) for k, v in times.items()}
    overhead["ratio_process_vs_inline"] = round(overhead["process"] / overhead["inline"], 3)
    return overhead


def measure_executors(root: Path, episodes: int) -> dict:
    """Wall seconds on the process pool and on a local Ray cluster, with 1 and 2 workers."""
    executors = {}
    for executor in ("local", "ray"):
        for workers in (1, 2):
            executors[f"{executor}-{workers}"] = round(run_oracle(root, episodes, workers, executor=executor)[0], 1)
    for workers in (1, 2):
        executors[f"ray_vs_local_{workers}"] = round(executors[f"ray-{workers}"] / executors[f"local-{workers}"], 3)
    return executors


def run_oracle(root: Path, episodes: int, workers: int, isolation: str = "process",
               executor: str = "local") -> tuple[float, list]:
    """Evaluate the oracle on the first ``episodes`` of the test split into a temporary folder."""
    out = Path(tempfile.mkdtemp(prefix="shopvrb2-bench-"))
    try:
        t0 = time.perf_counter()
        run = evaluate(EvaluationConfig(agent="oracle", root=str(root), episodes=episodes, isolation=isolation),
                       out / "run", workers=workers, executor=executor)
        return time.perf_counter() - t0, run.results
    finally:
        shutil.rmtree(out, ignore_errors=True)


if __name__ == "__main__":
    main()
