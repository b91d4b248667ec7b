"""Instruction generation: instructions per second per family, and how often a family cannot be posed on a
random object set (the scene generator then draws another set, before any physics).

Run: ``.venv/bin/python bench/instruction_throughput.py [--graphs 1000]``. Medians over repeats; compare the
per-instruction time with the ~0.1 s a scene costs (docs/performance.md).
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np

import shopvrb2  # noqa: F401
from shopvrb2.generators.config import SceneSettings
from shopvrb2.generators.instructions import generate_instruction, valid_bindings
from shopvrb2.generators.sampling import sample_hidden_properties, sample_objects
from shopvrb2.generators.scenes import _graph_of
from shopvrb2.generators.templates import resolve_families
from shopvrb2.world.assembly import build_world


def object_sets(n: int, seed: int) -> list:
    world = build_world("shop-vrb2")
    rng = np.random.default_rng(seed)
    graphs = []
    while len(graphs) < n:
        draws = sample_hidden_properties(sample_objects(world.object_set, world, int(rng.integers(4, 6)), rng), SceneSettings(), rng)
        if draws is not None:
            graph = _graph_of(draws)
            ys = rng.uniform(-0.3, 0.3, len(graph))
            graphs.append([type(o)(**{**o.__dict__, "y": float(y)}) for o, y in zip(graph, ys, strict=True)])
    return graphs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--graphs", type=int, default=1000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--families", default="+stiffness")
    args = parser.parse_args()
    graphs = object_sets(args.graphs, seed=0)
    results = {}
    for template in resolve_families(args.families):
        feasible = sum(bool(valid_bindings(template, g)) for g in graphs) / len(graphs)
        rates = []
        for r in range(args.repeats):
            rng = np.random.default_rng(r)
            t0 = time.perf_counter()
            made = sum(generate_instruction(template, g, rng) is not None for g in graphs)
            rates.append(made / (time.perf_counter() - t0))
        results[template.family] = {"instructions_per_s": round(statistics.median(rates), 1),
                                    "posable_on_random_set": round(feasible, 3),
                                    "expected_object_sets_per_scene": round(1 / feasible, 2) if feasible else None}
    print(json.dumps(results, indent=2))


if __name__ == "__main__":
    main()
