"""Where the arm holds the hand: for each reach from the base and height above the table, whether an empty
hand pointing down gets to the pose, how far from it it stays, and the elbow's angle (joint 4; its limit is
-0.07 rad, the arm straight). The primitives keep a rising hand inside this (``HOLD_REACH`` in
``shopvrb2/sim/primitives.py``).

Run: ``.venv/bin/python bench/arm_workspace.py [--json FILE]``. Each pose is a fresh episode: the hand is
sent 10 cm above the pose, then down to it, the wrist at the heading it has at home (as a grasp prefers).
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

from shopvrb2.sim.grasp import reference_yaw
from shopvrb2.sim.robot import Robot, gripper_down
from shopvrb2.world.assembly import build_world
from shopvrb2.world.staging import StagedObject, stage

REACHES = (0.64, 0.68, 0.72, 0.76, 0.80)  # m from the base
HEIGHTS = (0.05, 0.10, 0.15, 0.20, 0.25, 0.30, 0.35)  # m above the table
BEARINGS = (-22.0, 0.0)  # degrees from the base's forward axis


def hold(world, reach: float, height: float, bearing: float) -> dict:
    """Send an empty hand to the pose; how it ended."""
    data = world.new_data()
    can = world.slots_by_variant[("soda_can", "medium-sized")][0]
    stage(world, data, [StagedObject(can, "metal", "red", 0.12, (0.3, 0.3, 0.0005), 0.0)])  # out of the way
    robot = Robot(world, data)
    robot.reset()
    angle = math.radians(bearing)
    pose = np.array([reach * math.cos(angle), reach * math.sin(angle), height])
    rotation = gripper_down(reference_yaw(pose[:2]))
    robot.move_to(pose + (0.0, 0.0, 0.1), rotation)
    outcome = robot.move_to(pose, rotation)
    elbow = world.model.joint("robot0_joint4")
    return dict(reach=reach, height=height, bearing=bearing, reached=outcome.reached,
                error_m=round(float(np.linalg.norm(robot.eef_pose()[0] - pose)), 4),
                elbow_rad=round(float(data.qpos[world.model.jnt_qposadr[elbow.id]]), 3))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path, help="write the poses here")
    args = parser.parse_args()
    world = build_world("shop-vrb2")
    rows = [hold(world, r, z, b) for b in BEARINGS for r in REACHES for z in HEIGHTS]
    for bearing in BEARINGS:
        print(f"bearing {bearing:+.0f} deg: reached / elbow rad / error cm")
        print("  reach " + "".join(f"{z:>17.2f}" for z in HEIGHTS))
        for r in REACHES:
            cells = [row for row in rows if row["bearing"] == bearing and row["reach"] == r]
            print(f"  {r:.2f}  " + "".join(
                f"{'ok' if c['reached'] else 'NO':>5} {c['elbow_rad']:+.2f} {100 * c['error_m']:4.1f}" for c in cells))
    if args.json:
        args.json.write_text(json.dumps({"command": "bench/arm_workspace.py", "poses": rows}, indent=1) + "\n")


if __name__ == "__main__":
    main()
