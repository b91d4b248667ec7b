"""MuBlE ``sequence.json`` export of the oracle demonstrations (reference: muble-data-generation.md §3.3).

One folder per episode, ``<scene id>/sequence.json`` beside ``frame_0000.jpg, …`` (``.png`` for PNG keyframes). MuBlE conventions: robot
and object orientations are **xyzw**; ``gripper_action`` runs from −1 (open) to +1 (closed); ``action`` is
``[primitive, target]`` with MuBlE's primitive names where one exists (``approach_grasp``, ``grasp``,
``release``, ``pick_up``, ``put_down``; ``weigh`` and ``squeeze`` keep their names). Objects carry the
scene-object fields plus the per-keyframe pose, world box corners, heuristics and measured weight.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from shopvrb2.io.layout import atomic_write_bytes, atomic_write_text
from shopvrb2.io.muble import _object_to_muble
from shopvrb2.records import Keyframe, ObjectState, Scene

MUBLE_PRIMITIVE = {"approach": "approach_grasp", "close_gripper": "grasp", "open_gripper": "release", "lift": "pick_up",
                   "lower": "put_down"}
FULL_OPENING = 0.08


def _xyzw(q) -> list[float]:
    return [q[1], q[2], q[3], q[0]]


def _corners(o: ObjectState) -> list[list[float]]:
    (x0, y0, z0), (x1, y1, z1) = o.aabb_min, o.aabb_max
    bottom = [[x1, y1, z0], [x0, y1, z0], [x0, y0, z0], [x1, y0, z0]]  # MuBlE's corner order
    return bottom + [[x, y, z1] for x, y, _ in bottom]


def _step(scene: Scene, keyframe: Keyframe, weight_reading: float, gt: bool) -> dict:
    a = keyframe.action
    target = a.side or (a.target if a.target >= 0 else None)
    held = next((o.index for o in keyframe.objects if o.in_gripper), None)
    robot = {"pos": list(keyframe.robot.eef_position), "ori": _xyzw(keyframe.robot.eef_orientation),
             "gripper_action": round(1.0 - 2.0 * keyframe.robot.gripper_opening / FULL_OPENING, 4),
             "gripper_closed": held is not None, "weight_measurement": weight_reading,
             "action": [MUBLE_PRIMITIVE.get(a.primitive, a.primitive), target]}
    if gt:
        robot["grasped_obj_idx"] = held
    objects = []
    for record, state in zip(scene.objects, keyframe.objects, strict=True):
        node = _object_to_muble(record)
        node.update({"bbox": _corners(state), "pos": list(state.position), "ori": _xyzw(state.orientation),
                     "in_hand": state.in_gripper, "raised": state.raised, "approached": state.approached,
                     "gripper_over": state.gripper_over,
                     "weight": (record.weight_g if gt else state.weight_g) if state.weight_g is not None else None})
        objects.append(node)
    return {"robot": robot, "objects": objects}


def sequence_to_muble(scene: Scene, keyframes: list[Keyframe], outcome: str | None = None) -> dict:
    """The MuBlE ``sequence.json`` document of one episode (``result`` = the outcome name, if known)."""
    if scene.goal:
        task = {"task": scene.goal, "target": [list(scene.target)]}
    else:
        task = {"task": scene.program[-1].type if scene.program else "", "target": [list(scene.answer)]}
    observations, observations_gt, reading = [], [], 0.0
    for k in keyframes:
        if k.result.measured == "weight" and k.result.value is not None:
            reading = k.result.value
        if not any(o.in_gripper for o in k.objects):
            reading = 0.0
        observations.append(_step(scene, k, reading, gt=False))
        observations_gt.append(_step(scene, k, reading, gt=True))
    return {"info": {"image_filename": scene.image.path, "instruction": scene.instruction, "task": task},
            "observations": observations, "observations_gt": observations_gt,
            "image_paths": [f"./{scene.scene_id}/{_frame_name(k)}" for k in keyframes], "result": outcome}


def _frame_name(keyframe: Keyframe) -> str:
    """``frame_0007.jpg``: the step, with the keyframe image's own extension."""
    return f"frame_{keyframe.step:04d}{Path(keyframe.image.path).suffix or '.png'}"


def export_sequences(scenes: list[Scene], episodes: dict[str, list[Keyframe]], out: Path) -> int:
    """Write ``OUT/<scene id>/sequence.json`` and its frames for every scene with an episode; returns how many."""
    written = 0
    for scene in scenes:
        keyframes = episodes.get(scene.scene_id)
        if not keyframes:
            continue
        folder = Path(out) / scene.scene_id
        for k in keyframes:
            if k.image.bytes:
                atomic_write_bytes(folder / _frame_name(k), k.image.bytes)
        doc = sequence_to_muble(scene, keyframes)
        atomic_write_text(folder / "sequence.json", json.dumps(doc, indent=1, default=_json_default) + "\n")
        written += 1
    return written


def _json_default(value):
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")
