"""MuBlE ``sequence.json`` export of the oracle demonstrations (reference: muble-data-generation.md §3.3).

One folder per episode, ``<image stem>/sequence.json`` beside ``frame_0000.png, frame_0001.png, …`` (PNG, as
MuBlE's Blender renders are). MuBlE conventions: robot and object orientations are **xyzw**;
``gripper_action`` runs from −1 (open) to +1 (closed); ``action`` is ``[primitive, target]`` in MuBlE's
vocabulary (``move``, ``approach_grasp``, ``grasp``, ``release``, ``pick_up``, ``put_down``; environment/
actions.py). MuBlE has no ``weigh``: its scale is read at ``pick_up``, so a ``weigh`` keyframe is folded into
the ``pick_up`` before it (its reading and the belief weight appear there). ``squeeze`` has no MuBlE
primitive and is left out, and said so. Objects carry the scene-object fields plus the per-keyframe pose, the
8 object-aligned box corners (MuBlE's SceneParser order), the heuristics and the weight.
"""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

import cv2
import numpy as np

from shopvrb2.io.layout import atomic_write_bytes, atomic_write_text
from shopvrb2.io.muble import _object_to_muble, _quat_to_mat
from shopvrb2.records import Keyframe, ObjectState, Scene, SceneObject

MUBLE_PRIMITIVE = {"approach": "approach_grasp", "close_gripper": "grasp", "open_gripper": "release", "lift": "pick_up",
                   "lower": "put_down", "move": "move", "START": "START"}
FOLDED = {"weigh": "pick_up"}  # our primitive → the MuBlE primitive before it that carries its reading
FULL_OPENING = 0.08
KEPT_ROBOT_GT = ("grasped_obj_idx", "robot_body", "gripper_body", "robot_mask", "table_mask")  # kept by an import of MuBlE's files


def _xyzw(q) -> list[float]:
    return [q[1], q[2], q[3], q[0]]


def oriented_corners(record: SceneObject, state: ObjectState) -> list[list[float]]:
    """The 8 corners of the object-aligned box (extent ``record.bbox``, origin at the bottom centre) at the
    keyframe pose, in MuBlE's order (environment/scene_parser.py SceneParser._get_local_bounding_box)."""
    hx, hy, hz = record.bbox[0] / 2, record.bbox[1] / 2, record.bbox[2]
    local = np.array([[hx, hy, 0], [-hx, hy, 0], [-hx, -hy, 0], [hx, -hy, 0],
                      [hx, hy, hz], [-hx, hy, hz], [-hx, -hy, hz], [hx, -hy, hz]])
    rot = _quat_to_mat(np.asarray(state.orientation, dtype=np.float64))
    corners = local @ rot.T + np.asarray(state.position)
    return [[round(float(v), 6) for v in c] for c in corners]


def muble_steps(keyframes: list[Keyframe]) -> tuple[list[tuple[Keyframe, float, list]], Counter]:
    """The keyframes MuBlE's vocabulary can express, each with its scale reading (g) and every object's
    measured weight (None until weighed), and a count of the primitives left out. A ``weigh`` is folded into
    the ``pick_up`` keyframe before it: MuBlE reads the scale there."""
    steps: list[tuple[Keyframe, float, list]] = []
    dropped: Counter = Counter()
    for k in keyframes:
        primitive = k.action.primitive
        weights = [o.weight_g for o in k.objects]
        if primitive in FOLDED and steps and MUBLE_PRIMITIVE.get(steps[-1][0].action.primitive) == FOLDED[primitive]:
            if k.result.measured == "weight" and k.result.value is not None:
                steps[-1] = (steps[-1][0], k.result.value, weights)
            continue
        if primitive not in MUBLE_PRIMITIVE:
            dropped[primitive] += 1
            continue
        held = any(o.in_gripper for o in k.objects)
        if k.result.measured == "weight" and k.result.value is not None:  # a lift that read the scale (imported)
            reading = k.result.value
        else:
            reading = steps[-1][1] if steps and held else 0.0
        steps.append((k, reading, weights))
    return steps, dropped


def _step(scene: Scene, keyframe: Keyframe, reading: float, weights: list, gt: bool, robot_gt: dict | None,
          kept: dict | None) -> dict:
    a = keyframe.action
    name = MUBLE_PRIMITIVE[a.primitive]
    if name == "START" or name == "release":
        target = None
    else:
        target = a.side or (a.target if a.target >= 0 else None)
    held = next((o.index for o in keyframe.objects if o.in_gripper), None)
    robot = {"pos": list(keyframe.robot.eef_position), "ori": _xyzw(keyframe.robot.eef_orientation),
             "gripper_action": 1.0 - 2.0 * keyframe.robot.gripper_opening / FULL_OPENING,
             "gripper_closed": held is not None, "weight_measurement": reading}
    if gt:
        robot["grasped_obj_idx"] = held
        robot.update(robot_gt or {})
    else:
        robot["action"] = [name, target]
    objects = []
    for i, (record, state) in enumerate(zip(scene.objects, keyframe.objects, strict=True)):
        node = _object_to_muble(record)
        node.pop("shopvrb2")
        weight = weights[i]
        corners = kept[("bbox" if gt else "belief_bbox")][i] if kept else oriented_corners(record, state)
        node.update({"bbox": corners, "pos": list(state.position),
                     "ori": _xyzw(state.orientation), "in_hand": state.in_gripper, "raised": state.raised,
                     "approached": state.approached, "gripper_over": state.gripper_over,
                     "weight": (record.weight_g if gt else weight) if weight is not None else None})
        if gt and i < len(keyframe.masks):
            node["mask"] = {"size": list(keyframe.masks[i].size), "counts": keyframe.masks[i].counts}
        objects.append(node)
    return {"robot": robot, "objects": objects}


def muble_task(scene: Scene) -> dict:
    """``info.task`` as MuBlE's InferenceTool._get_task_from_instruction builds it: the last node's type
    (``move_to[side]`` for moves) and ``[output]``, a stack's branches flattened into one list: [[[top, …]]]."""
    if scene.goal == "stack":
        return {"task": "stack", "target": [[list(scene.target)]]}
    if scene.goal:
        return {"task": scene.goal, "target": [list(scene.target)]}
    return {"task": scene.program[-1].type if scene.program else "", "target": [list(scene.answer)]}


def sequence_to_muble(scene: Scene, keyframes: list[Keyframe], outcome: int | None = None, poser=None,
                      source: dict | None = None) -> tuple[dict, list[Keyframe], Counter]:
    """The MuBlE ``sequence.json`` document of one episode, the keyframes it keeps (frame n = the n-th) and
    the primitives it left out. ``poser`` (:class:`shopvrb2.io.muble_pose.KeyframePoser`) adds the robot
    bodies and masks of ``observations_gt``; ``outcome`` is MuBlE's InferenceCode, if known. ``source`` is
    what an import of a MuBlE sequence kept (muble_sequence_import), given back here."""
    steps, dropped = muble_steps(keyframes)
    kept_steps = (source or {}).get("steps") or []
    if len(kept_steps) != len(steps):
        kept_steps = [None] * len(steps)
    stem = Path(scene.image.path).stem
    observations, observations_gt = [], []
    for (k, reading, weights), kept in zip(steps, kept_steps, strict=True):
        if kept is not None:
            reading = kept["weight_measurement"]
            robot_gt = {key: kept[key] for key in KEPT_ROBOT_GT if key in kept}
        else:
            robot_gt = poser.robot_gt(scene, k) if poser is not None and k.robot.arm_qpos else None
        observations.append(_step(scene, k, reading, weights, gt=False, robot_gt=None, kept=kept))
        observations_gt.append(_step(scene, k, reading, weights, gt=True, robot_gt=robot_gt, kept=kept))
    paths = (source or {}).get("image_paths")
    info = {"image_filename": scene.image.path, "instruction": scene.instruction, "task": muble_task(scene)}
    if scene.goal and scene.answer:  # a composed task: MuBlE's task holds its action, ours keeps the answer
        info["shopvrb2"] = {"answer": list(scene.answer)}
    doc = {"info": info,
           "observations": observations, "observations_gt": observations_gt,
           "image_paths": paths if paths and len(paths) == len(steps)
           else [f"./{stem}/frame_{n:04d}.png" for n in range(len(steps))],
           "result": (source or {}).get("result", outcome)}
    return doc, [k for k, _, _ in steps], dropped


def _png(image: bytes) -> bytes:
    """A keyframe image as PNG (JPEG keyframes are decoded and written losslessly from there)."""
    if image[:8] == b"\x89PNG\r\n\x1a\n":
        return image
    ok, buf = cv2.imencode(".png", cv2.imdecode(np.frombuffer(image, np.uint8), cv2.IMREAD_UNCHANGED))
    if not ok:
        raise ValueError("cannot re-encode a keyframe image as PNG")
    return buf.tobytes()


def export_sequences(scenes: list[Scene], episodes: dict[str, list[Keyframe]], out: Path,
                     sources: dict[str, dict] | None = None) -> tuple[int, int, Counter]:
    """Write ``OUT/<image stem>/sequence.json`` and its PNG frames for every scene with an episode; returns
    how many, how many were posed from our recorded state (not an imported MuBlE recording) and the count of
    primitives MuBlE's vocabulary could not hold. ``sources``: what an import kept."""
    from shopvrb2.io.muble_pose import KeyframePoser

    written, posed, dropped = 0, 0, Counter()
    posers: dict[tuple[str, int, int], KeyframePoser] = {}
    try:
        for scene in scenes:
            keyframes = episodes.get(scene.scene_id)
            if not keyframes:
                continue
            source = (sources or {}).get(scene.scene_id, {}).get("sequence")
            poser = None
            if source is None and keyframes[0].robot.arm_qpos:  # a recorded state to pose the robot from
                key = (scene.dataset, scene.camera.width, scene.camera.height)
                poser = posers[key] = posers.get(key) or KeyframePoser(*key)
                posed += 1
            doc, kept, left_out = sequence_to_muble(scene, keyframes, poser=poser, source=source)
            dropped.update(left_out)
            folder = Path(out) / Path(scene.image.path).stem
            for n, k in enumerate(kept):
                if k.image.bytes:
                    atomic_write_bytes(folder / f"frame_{n:04d}.png", _png(k.image.bytes))
            atomic_write_text(folder / "sequence.json", json.dumps(doc, indent=1, default=_json_default) + "\n")
            written += 1
    finally:
        for poser in posers.values():
            poser.close()
    return written, posed, dropped


def _json_default(value):
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")
