"""The wrist scale and the squeeze: weighing error against the true mass, and the stiffness estimate's
repeatability (coefficient of variation over seeded repeats) against the true contact stiffness.

Run: ``.venv/bin/python bench/sensors.py --repeats 10 [--json FILE]``. Each repeat is a fresh episode (new
sensor noise) on a one-object hand-built scene: approach, squeeze on the table, close, lift, weigh. Every
weighing is also compared with the answer tolerance (:func:`shopvrb2.sim.sensors.weight_tolerance_g`).
"""

from __future__ import annotations

import argparse
import json
import statistics
from pathlib import Path

from shopvrb2.records import Action
from shopvrb2.sim.layouts import hand_built_scene
from shopvrb2.sim.primitives import execute
from shopvrb2.sim.sensors import ScaleNoise, weight_tolerance_g
from shopvrb2.sim.simulation import Simulation
from shopvrb2.world.assembly import build_world

OBJECTS = [  # (model, material, weight in g): light and heavy variants of every pickupable SHOP-VRB2 kind
    ("soda_can", "metal", 20.0), ("soda_can", "metal", 240.0), ("soda_can", "rubber", 120.0),
    ("soda_can", "plastic", 120.0), ("thermos1", "metal", 30.0), ("thermos1", "plastic", 450.0),
    ("thermos2", "metal", 400.0), ("glass1", "glass", 60.0), ("glass2", "glass", 150.0), ("glass3", "plastic", 90.0),
    ("glass4", "glass", 140.0), ("glass5", "glass", 120.0), ("mug1", "ceramic", 70.0), ("mug2", "ceramic", 140.0),
    ("mug3", "ceramic", 240.0), ("bowl1", "glass", 240.0), ("bowl2", "ceramic", 120.0), ("bowl3", "plastic", 280.0),
    ("wine_glass1", "glass", 60.0), ("wine_glass2", "glass", 150.0), ("wine_glass3", "glass", 160.0),
]


def trial(sim: Simulation, model: str, material: str, grams: float, seed: int) -> tuple[float | None, float | None]:
    """(stiffness estimate, weight reading) of one episode; None where a primitive failed."""
    sim.reset(hand_built_scene([dict(model=model, material=material, weight_g=grams, xy=(0.5, 0.1))]), seed)
    for primitive in ("move", "approach"):
        if not execute(sim, Action(primitive=primitive, target=0)).success:
            return None, None
    squeezed = execute(sim, Action(primitive="squeeze", target=0))
    for primitive in ("close_gripper", "lift"):
        if not execute(sim, Action(primitive=primitive, target=0)).success:
            return (squeezed.value if squeezed.success else None), None
    weighed = execute(sim, Action(primitive="weigh", target=0))
    return (squeezed.value if squeezed.success else None), (weighed.value if weighed.success else None)


def measure(scale: ScaleNoise, repeats: int) -> list[dict]:
    sim = Simulation(build_world("shop-vrb2"), scale_noise=scale)
    rows = []
    for model, material, grams in OBJECTS:
        runs = [trial(sim, model, material, grams, seed) for seed in range(repeats)]
        stiffness = [k for k, _ in runs if k is not None]
        weights = [w for _, w in runs if w is not None]
        errors = [w - grams for w in weights]
        true_k = sim.scene.objects[0].stiffness
        rows.append({
            "object": f"{model} {material} {grams:.0f} g", "true_stiffness": true_k,
            "stiffness_median": round(statistics.median(stiffness), 1) if stiffness else None,
            "stiffness_cv": round(statistics.pstdev(stiffness) / statistics.fmean(stiffness), 4) if len(stiffness) > 1 else None,
            "squeezes": f"{len(stiffness)}/{repeats}",
            "weight_error_median_g": round(statistics.median(errors), 2) if errors else None,
            "weight_error_max_g": round(max(abs(e) for e in errors), 2) if errors else None,
            "weight_error_max_fraction": round(max(abs(e) for e in errors) / grams, 4) if errors else None,
            "answer_tolerance_g": round(weight_tolerance_g(grams), 2),
            "within_tolerance": f"{sum(abs(e) <= weight_tolerance_g(grams) for e in errors)}/{len(errors)}",
            "weighings": f"{len(weights)}/{repeats}"})
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=10)
    parser.add_argument("--json", type=Path, default=Path(__file__).parent / "results" / "sensors.json")
    args = parser.parse_args()
    report = {"default_noise": measure(ScaleNoise(), args.repeats),
              "ideal_scale": measure(ScaleNoise(0.0, 0.0, 0.0), max(2, args.repeats // 5))}
    args.json.parent.mkdir(exist_ok=True)
    args.json.write_text(json.dumps(report, indent=2) + "\n")
    for name, rows in report.items():
        print(name)
        for row in rows:
            print("  " + "  ".join(f"{k}={v}" for k, v in row.items()))


if __name__ == "__main__":
    main()
