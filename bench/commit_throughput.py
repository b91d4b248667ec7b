"""Generation and demonstration throughput of this commit against an earlier one, alternated in one run.

Run: ``.venv/bin/python bench/commit_throughput.py --base 8b0450f --scenes 30 --repeats 3``. Each commit is
exported (``git archive``) into a package tree under ``/tmp/commit-throughput`` laid out as the installed
package (``generators`` as ``shopvrb2.generators`` and so on), and ``python -m shopvrb2.cli generate
--scenes N --workers 1`` (scenes, instructions and demonstrations with keyframes, as the default does) runs
from it, the two commits alternating. Writes ``bench/results/commit_throughput.json``: seconds per run,
medians and the ratio head / base.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SUBPACKAGES = ("generators", "templates", "evaluator", "baselines")  # pyproject's package-dir


def export(commit: str, into: Path) -> Path:
    """The commit's package tree under ``into`` (``into/shopvrb2`` with its mapped sub-packages inside)."""
    tree = into / commit
    if tree.exists():
        shutil.rmtree(tree)
    tree.mkdir(parents=True)
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", commit], check=True, capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(tree)], input=archive, check=True)
    for name in SUBPACKAGES:
        (tree / name).rename(tree / "shopvrb2" / name)
    return tree


def generate_seconds(tree: Path, scenes: int) -> float:
    out = Path(tempfile.mkdtemp(prefix="commit-throughput-"))
    env = {**os.environ, "PYTHONPATH": str(tree)}
    start = time.perf_counter()
    subprocess.run([sys.executable, "-m", "shopvrb2.cli", "generate", "--scenes", str(scenes), "--workers", "1",
                    "--out", str(out / "data")], check=True, env=env, cwd=tree, capture_output=True)
    seconds = time.perf_counter() - start
    shutil.rmtree(out)
    return seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--base", default="8b0450f", help="the earlier commit")
    parser.add_argument("--head", default="HEAD")
    parser.add_argument("--scenes", type=int, default=30)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--json", type=Path, default=Path(__file__).parent / "results" / "commit_throughput.json")
    args = parser.parse_args()
    work = Path(tempfile.gettempdir()) / "commit-throughput"
    heads = {name: subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", c], check=True, capture_output=True,
                                  text=True).stdout.strip() for name, c in (("base", args.base), ("head", args.head))}
    trees = {name: export(commit, work) for name, commit in heads.items()}
    times: dict[str, list[float]] = {"base": [], "head": []}
    for _ in range(args.repeats):
        for name in ("base", "head"):
            times[name].append(round(generate_seconds(trees[name], args.scenes), 2))
            print(name, times[name][-1], flush=True)
    medians = {name: statistics.median(t) for name, t in times.items()}
    report = {"command": " ".join(["bench/commit_throughput.py", *sys.argv[1:]]), "commits": heads,
              "scenes_per_run": args.scenes, "seconds": times, "median_s": medians,
              "head_vs_base": round(medians["head"] / medians["base"], 3), "load_average": os.getloadavg()}
    args.json.write_text(json.dumps(report, indent=2) + "\n")
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
