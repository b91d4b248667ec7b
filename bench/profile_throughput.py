"""What the hidden-property model and the answer balancing cost scene generation: the default weight profile
against ``muble`` (the original rule, no balancing), same families, same indices, alternated in one process.

Run: ``.venv/bin/python bench/profile_throughput.py --scenes 3 --repeats 3``. Each repeat makes ``--scenes``
scenes of every family (640x480, as ``shopvrb2 generate``) in each profile; the figure is the median seconds
per scene of each profile and their ratio. Writes ``bench/results/profile_throughput.json``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

import shopvrb2  # noqa: F401
from shopvrb2.generators.config import SceneSettings
from shopvrb2.generators.scenes import SceneGenerator
from shopvrb2.generators.templates import builtin_templates


def seconds_per_scene(generator: SceneGenerator, scenes: int, offset: int) -> float:
    start, made = time.perf_counter(), 0
    for template in builtin_templates():
        for i in range(scenes):
            generator.make(offset + i, 7, "train", template)
            made += 1
    return (time.perf_counter() - start) / made


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=3, help="scenes per family and repeat")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--json", type=Path, default=Path(__file__).parent / "results" / "profile_throughput.json")
    args = parser.parse_args()
    generators = {p: SceneGenerator("shop-vrb2", SceneSettings(weight_profile=p)) for p in ("default", "muble")}
    times: dict[str, list[float]] = {p: [] for p in generators}
    for repeat in range(args.repeats):
        for profile, generator in generators.items():
            times[profile].append(seconds_per_scene(generator, args.scenes, 1000 * repeat))
    report = {p: round(statistics.median(t), 4) for p, t in times.items()}
    report["default_vs_muble"] = round(report["default"] / report["muble"], 3)
    report["samples"] = {p: [round(x, 4) for x in t] for p, t in times.items()}
    args.json.write_text(json.dumps(report, indent=2) + "\n")
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
