"""Oracle demonstrations: success per family with the failure reasons, seconds per episode, sequence
lengths, and the control loop's physics steps per second against raw ``mujoco.mj_step`` on the same model.

Run: ``.venv/bin/python bench/oracle_episodes.py --episodes 100 [--families stack,weight_single] [--images]``.
Scenes are generated on the fly (seeded, family-conditioned, as ``shopvrb2 generate`` does).
"""

from __future__ import annotations

import argparse
import collections
import json
import statistics
import time
from pathlib import Path

import mujoco

import shopvrb2  # noqa: F401
from shopvrb2.generators.config import SceneSettings
from shopvrb2.generators.demonstrations import KeyframeCamera, demonstrate
from shopvrb2.generators.scenes import SceneGenerator
from shopvrb2.generators.templates import builtin_templates
from shopvrb2.sim.simulation import Simulation


def raw_step_rate(sim: Simulation, scene, steps: int = 2000) -> float:
    sim.reset(scene, 0)
    t0 = time.perf_counter()
    mujoco.mj_step(sim.model, sim.data, nstep=steps)
    return steps / (time.perf_counter() - t0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=100, help="per family")
    parser.add_argument("--families", default="", help="comma list (default: the 10 of Table I)")
    parser.add_argument("--extensions", default="", help="e.g. stiffness")
    parser.add_argument("--images", action="store_true", help="render keyframes (320x240) as generate does")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--out", type=Path, default=Path("bench/results/oracle_episodes.json"))
    args = parser.parse_args()
    templates = builtin_templates(tuple(e for e in args.extensions.split(",") if e))
    wanted = set(args.families.split(",")) if args.families else None
    generator = SceneGenerator("shop-vrb2", SceneSettings())
    sim = Simulation(generator.world)
    camera = KeyframeCamera(sim, 320, 240) if args.images else None
    table, reasons, rates, lengths = {}, collections.Counter(), [], collections.defaultdict(list)
    seconds = collections.defaultdict(list)
    index = 0
    for template in templates:
        if wanted and template.family not in wanted:
            continue
        ok = 0
        for _ in range(args.episodes):
            scene = generator.make(index, args.seed, "train", template)
            index += 1
            t0 = time.perf_counter()
            demo = demonstrate(sim, scene, args.seed * 1_000_003 + index, camera)
            wall = time.perf_counter() - t0
            seconds[template.family].append(wall)
            lengths[template.family].append(demo.primitives)
            if demo.physics_steps:
                rates.append(demo.physics_steps / wall)
            ok += demo.success
            if not demo.success:
                reasons[f"{template.family}: {demo.outcome} {demo.reason}"] += 1
        table[template.family] = {
            "episodes": args.episodes, "success": ok / args.episodes,
            "median_s": round(statistics.median(seconds[template.family]), 3),
            "primitives_min_median_max": [min(lengths[template.family]), statistics.median(lengths[template.family]),
                                          max(lengths[template.family])]}
        print(f"{template.family:28s} {ok}/{args.episodes}  median {table[template.family]['median_s']} s  "
              f"primitives {table[template.family]['primitives_min_median_max']}", flush=True)
    raw = statistics.median(raw_step_rate(sim, scene) for _ in range(3))
    all_seconds = [s for v in seconds.values() for s in v]
    result = {
        "families": table, "failures": dict(reasons.most_common()),
        "loop_steps_per_s": round(statistics.median(rates)), "raw_mj_step_per_s": round(raw),
        "loop_vs_raw": round(statistics.median(rates) / raw, 3),
        "median_s_per_episode": round(statistics.median(all_seconds), 3),
        "projected_hours_12000_on_2_workers": round(statistics.mean(all_seconds) * 12000 / 2 / 3600, 2),
        "images": args.images,
    }
    print(json.dumps(result, indent=2))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
