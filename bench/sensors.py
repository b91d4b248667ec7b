"""The wrist scale and the squeeze: weighing error against the true mass, and the stiffness estimate's
error and repeatability (coefficient of variation over seeded repeats) against the contact spring the
simulator applies (:func:`shopvrb2.world.staging.applied_stiffness`, the cap of light objects included).

Run: ``.venv/bin/python bench/sensors.py --repeats 10 [--json FILE]``. Each repeat is a fresh episode (new
sensor noise) on a one-object hand-built scene: approach, squeeze on the table, close, lift, weigh. Every
weighing is compared with the answer tolerance (:func:`shopvrb2.sim.sensors.weight_tolerance_g`), every
squeeze with ``STIFFNESS_TOLERANCE``. Objects: light and heavy, soft and stiff variants of every pickupable
kind of both object sets.
"""

from __future__ import annotations

import argparse
import json
import statistics
from pathlib import Path

from shopvrb2.catalog import MATERIALS
from shopvrb2.records import Action
from shopvrb2.sim.checks import STIFFNESS_TOLERANCE
from shopvrb2.sim.layouts import hand_built_scene
from shopvrb2.sim.primitives import execute
from shopvrb2.sim.sensors import ScaleNoise, weight_tolerance_g
from shopvrb2.sim.simulation import Simulation
from shopvrb2.world.assembly import build_world
from shopvrb2.world.staging import applied_stiffness

OBJECTS = [  # (model, material, weight in g[, size]): light and heavy variants of every pickupable SHOP-VRB2 kind
    ("soda_can", "metal", 20.0), ("soda_can", "metal", 240.0), ("soda_can", "rubber", 120.0),
    ("soda_can", "plastic", 120.0), ("thermos1", "metal", 30.0), ("thermos1", "plastic", 450.0),
    ("thermos2", "metal", 400.0), ("glass1", "glass", 60.0), ("glass2", "glass", 150.0), ("glass3", "plastic", 90.0),
    ("glass4", "glass", 140.0), ("glass5", "glass", 120.0), ("mug1", "ceramic", 70.0), ("mug2", "ceramic", 140.0),
    ("mug3", "ceramic", 240.0), ("bowl1", "glass", 240.0), ("bowl2", "ceramic", 120.0), ("bowl3", "plastic", 280.0),
    ("wine_glass1", "glass", 60.0), ("wine_glass2", "glass", 150.0), ("wine_glass3", "glass", 160.0),
    ("bowl2", "ceramic", 90.0, "small"), ("glass3", "plastic", 60.0, "small"), ("mug1", "ceramic", 50.0, "small"),
]
YCB_OBJECTS = [
    ("003_cracker_box", "cardboard", 200.0), ("004_sugar_box", "cardboard", 700.0), ("005_tomato_soup_can", "metal", 40.0),
    ("005_tomato_soup_can", "metal", 600.0), ("006_mustard_bottle", "plastic", 400.0), ("024_bowl", "plastic", 150.0),
    ("025_mug", "plastic", 100.0),
]
STIFFNESS_VARIANTS = (0.4, 2.5)  # the hidden model's softest and firmest factors (catalog/hidden.py)


def trial(sim: Simulation, dataset: str, model: str, material: str, grams: float, stiffness: float,
          seed: int, size: str | None = None) -> tuple[float | None, float | None]:
    """(stiffness estimate, weight reading) of one episode (``size``: None for the bigger one); None where a
    primitive failed."""
    sim.reset(hand_built_scene([dict(model=model, material=material, weight_g=grams, xy=(0.5, 0.1),
                                     stiffness=stiffness, size=size)], dataset), seed)
    for primitive in ("move", "approach"):
        if not execute(sim, Action(primitive=primitive, target=0)).success:
            return None, None
    squeezed = execute(sim, Action(primitive="squeeze", target=0))
    for primitive in ("close_gripper", "lift"):
        if not execute(sim, Action(primitive=primitive, target=0)).success:
            return (squeezed.value if squeezed.success else None), None
    weighed = execute(sim, Action(primitive="weigh", target=0))
    return (squeezed.value if squeezed.success else None), (weighed.value if weighed.success else None)


def measure(scale: ScaleNoise, repeats: int, variants: tuple[float, ...]) -> list[dict]:
    rows = []
    for dataset, objects in (("shop-vrb2", OBJECTS), ("ycb-vrb", YCB_OBJECTS)):
        sim = Simulation(build_world(dataset), scale_noise=scale)
        for (model, material, grams, *sizes), factor in ((o, f) for o in objects for f in variants):
            asked = MATERIALS[material].stiffness * factor
            size = sizes[0] if sizes else None
            runs = [trial(sim, dataset, model, material, grams, asked, seed, size) for seed in range(repeats)]
            label = f"{model} {size}" if size else model
            rows.append(_row(sim, label, material, grams, applied_stiffness(asked, grams / 1000.0), runs, repeats))
    return rows


def _row(sim: Simulation, model: str, material: str, grams: float, true_k: float, runs: list, repeats: int) -> dict:
    stiffness = [k for k, _ in runs if k is not None]
    weights = [w for _, w in runs if w is not None]
    errors = [w - grams for w in weights]
    k_errors = [k / true_k - 1.0 for k in stiffness]
    return {
        "object": f"{model} {material} {grams:.0f} g", "grasp": sim.grasps[0].kind if 0 in sim.grasps else None,
        "true_stiffness": round(true_k, 1),
        "stiffness_median": round(statistics.median(stiffness), 1) if stiffness else None,
        "stiffness_error_max": round(max(k_errors, key=abs), 4) if k_errors else None,
        "stiffness_within": f"{sum(abs(e) <= STIFFNESS_TOLERANCE for e in k_errors)}/{len(k_errors)}",
        "stiffness_cv": round(statistics.pstdev(stiffness) / statistics.fmean(stiffness), 4) if len(stiffness) > 1 else None,
        "squeezes": f"{len(stiffness)}/{repeats}",
        "weight_error_median_g": round(statistics.median(errors), 2) if errors else None,
        "weight_error_max_g": round(max(abs(e) for e in errors), 2) if errors else None,
        "weight_error_max_fraction": round(max(abs(e) for e in errors) / grams, 4) if errors else None,
        "answer_tolerance_g": round(weight_tolerance_g(grams), 2),
        "within_tolerance": f"{sum(abs(e) <= weight_tolerance_g(grams) for e in errors)}/{len(errors)}",
        "weighings": f"{len(weights)}/{repeats}"}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=10)
    parser.add_argument("--json", type=Path, default=Path(__file__).parent / "results" / "sensors.json")
    args = parser.parse_args()
    report = {"command": f"bench/sensors.py --repeats {args.repeats}",
              "default_noise": measure(ScaleNoise(), args.repeats, STIFFNESS_VARIANTS),
              "ideal_scale": measure(ScaleNoise(0.0, 0.0, 0.0), 2, (1.0,))}
    args.json.parent.mkdir(exist_ok=True)
    args.json.write_text(json.dumps(report, indent=2) + "\n")
    for name, rows in list(report.items())[1:]:
        print(name)
        for row in rows:
            print("  " + "  ".join(f"{k}={v}" for k, v in row.items()))


if __name__ == "__main__":
    main()
