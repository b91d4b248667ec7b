"""Success of each example agent of docs/agents.md on a fresh test split, state and vision track, with the
oracle on the same episodes as the ceiling.

Run: ``.venv/bin/python bench/example_agents.py --scenes 200 --workers 2 --work /tmp/example-agents``.
The split (``--scenes`` scenes, all test, seed 15: not the seed the examples were written against, no
demonstrations) and the evaluations go to ``--work``; rerunning resumes them. Writes
``bench/results/example_agents.json`` (success overall and per family, the top failure reasons, seconds).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import shopvrb2  # noqa: F401
from shopvrb2.evaluator.evaluate import EvaluationConfig, evaluate
from shopvrb2.evaluator.failures import failure_reasons
from shopvrb2.evaluator.metrics import summarize
from shopvrb2.generators.config import GenerateConfig
from shopvrb2.generators.pipeline import generate

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "bench" / "results"
RUNS = [("my_agent", "state"), ("state_agent", "state"), ("vision_agent", "vision"), ("oracle", "state")]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=200)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seed", type=int, default=15)
    parser.add_argument("--work", type=Path, default=Path("/tmp/example-agents"))
    args = parser.parse_args()
    data = args.work / f"test-{args.scenes}-seed{args.seed}"
    generate(GenerateConfig(scenes=args.scenes, seed=args.seed, split_ratios=(0, 0, 1), sequences=False), data,
             workers=args.workers)
    report = {"command": f"bench/example_agents.py --scenes {args.scenes} --workers {args.workers} --seed {args.seed}",
              "episodes": args.scenes, "runs": {}}
    for name, track in RUNS:
        agent = name if name == "oracle" else str(ROOT / "examples" / f"{name}.py")
        t0 = time.perf_counter()
        run = evaluate(EvaluationConfig(agent=agent, root=str(data), track=track), args.work / f"{name}-{track}",
                       workers=args.workers)
        summary = summarize(run.results)
        report["runs"][f"{name} ({track})"] = {
            "success": round(summary.overall.rate, 3),
            "successes": f"{sum(r.success for r in run.results)}/{len(run.results)}",
            "per_family": {f.family: f"{f.successes}/{f.n}" for f in summary.families},
            "top_failures": [f"{f.count} {f.code}: {f.reason}" for f in failure_reasons(run.results, top=3)],
            "seconds": round(time.perf_counter() - t0, 1), "resumed": run.skipped,
        }
        print(name, track, report["runs"][f"{name} ({track})"]["successes"], flush=True)
    (RESULTS / "example_agents.json").write_text(json.dumps(report, indent=2) + "\n")


if __name__ == "__main__":
    main()
