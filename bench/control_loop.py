"""Control-loop throughput: physics steps per second while the OSC controller drives the arm, as a share of
raw ``mujoco.mj_step`` on the same staged model, measured in the same run (medians of repeats).

Run: ``.venv/bin/python bench/control_loop.py [--repeats 5]``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import mujoco
import numpy as np

import shopvrb2  # noqa: F401  (headless GL, quiet robosuite)
from shopvrb2.sim import OperationalSpaceController
from shopvrb2.sim.robot import SUBSTEPS
from shopvrb2.world.assembly import build_world
from shopvrb2.world.staging import StagedObject, stage


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    world = build_world("shop-vrb2")
    data = world.new_data()
    objects = [StagedObject(world.slots_by_variant[(k, "medium-sized")][0], m, c, 0.15, (x, y, 0.0005), 0.3)
               for k, m, c, x, y in (("soda_can", "metal", "red", 0.5, 0.15), ("bowl1", "glass", "transparent", 0.45, -0.15),
                                     ("mug2", "ceramic", "black", 0.62, 0.0), ("plate1", "ceramic", "white", 0.35, -0.25))]
    controller = OperationalSpaceController(world)
    steps = 40 * SUBSTEPS  # 2 s of simulated time
    results = {}
    for recompute in (1, 3, 5):  # torques at PHYSICS_HZ, 100 Hz (the default), 60 Hz
        raw, loop = [], []
        for _ in range(args.repeats):
            stage(world, data, objects)
            start, rotation = controller.site_pose(data)
            t0 = time.perf_counter()
            controller.step(data, start + np.array([0.1, -0.1, -0.15]), rotation, control_steps=40, recompute_every=recompute)
            loop.append(steps / (time.perf_counter() - t0))
            stage(world, data, objects)
            t0 = time.perf_counter()
            mujoco.mj_step(world.model, data, nstep=steps)
            raw.append(steps / (time.perf_counter() - t0))
        results[f"recompute_every_{recompute}"] = {
            "loop_steps_per_s": round(statistics.median(loop)), "raw_mj_step_per_s": round(statistics.median(raw)),
            "ratio": round(statistics.median(loop) / statistics.median(raw), 3)}
    print(json.dumps(results, indent=2))


if __name__ == "__main__":
    main()
