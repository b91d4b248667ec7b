"""MuBlE ``sequence.json`` recordings as our demonstration keyframes (the inverse of muble_sequences).

Each step becomes a :class:`Keyframe`: MuBlE's primitive mapped to ours (``pick_up`` → ``lift``, which carries
the scale reading MuBlE takes there), the end-effector pose (xyzw → wxyz), the finger opening from
``gripper_action``, every object's ground-truth pose, box, heuristics and mask, and the frame PNG when it is
beside the file. MuBlE records no joint angles, wrist force, simulated time or depth: those stay empty
(``arm_qpos`` []) or zero, and the import says so. What our keyframes cannot hold (the link and gripper body
poses, robot and table masks, box corners and per-step scale readings) is kept for the export.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from shopvrb2.errors import DatasetFileError
from shopvrb2.io.muble_sequences import FULL_OPENING, KEPT_ROBOT_GT, MUBLE_PRIMITIVE
from shopvrb2.records import (
    Action,
    EncodedImage,
    Keyframe,
    ObjectState,
    PrimitiveResult,
    RLEMask,
    RobotState,
    Scene,
)

OUR_PRIMITIVE = {muble: ours for ours, muble in MUBLE_PRIMITIVE.items()}


def find_sequences(path: Path) -> list[Path]:
    """``sequence.json`` files: the file itself, or ``<folder>/*/sequence.json``."""
    path = Path(path)
    if path.is_file():
        return [path]
    return sorted(path.glob("*/sequence.json"))


def read_sequence(path: Path) -> dict:
    """A MuBlE sequence document; errors name the file."""
    try:
        doc = json.loads(Path(path).read_text(encoding="utf-8"))
    except OSError as exc:
        raise DatasetFileError(f"{path}: cannot read: {exc.strerror or exc}") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise DatasetFileError(f"{path}: not JSON: {exc}") from None
    if not (isinstance(doc, dict) and isinstance(doc.get("info"), dict) and isinstance(doc.get("observations"), list)):
        raise DatasetFileError(f"{path}: not a MuBlE sequence.json (needs 'info' and 'observations')")
    return doc


def _wxyz(q) -> tuple[float, float, float, float]:
    return (float(q[3]), float(q[0]), float(q[1]), float(q[2]))


def _action(value: Any, where: str) -> Action:
    if not (isinstance(value, list) and len(value) == 2) or value[0] not in OUR_PRIMITIVE:
        raise DatasetFileError(f"{where}: robot.action {value!r} is not a MuBlE primitive "
                               f"({', '.join(OUR_PRIMITIVE)})")
    name, target = value
    if isinstance(target, str):
        return Action(primitive=OUR_PRIMITIVE[name], side=target)
    return Action(primitive=OUR_PRIMITIVE[name], target=-1 if target is None else int(target))


def keyframes_from_muble(doc: dict, scene: Scene, path: Path) -> tuple[list[Keyframe], dict]:
    """The keyframes of one sequence on ``scene``, and what the export needs back (per step)."""
    folder = Path(path).parent
    keyframes, kept = [], []
    steps = list(zip(doc["observations"], doc.get("observations_gt") or doc["observations"], strict=False))
    paths = doc.get("image_paths") or []
    for n, (belief, truth) in enumerate(steps):
        where = f"{path}: step {n}"
        try:
            robot, objects = belief["robot"], truth["objects"]
            if len(objects) != len(scene.objects):
                raise DatasetFileError(f"{where}: {len(objects)} objects, the scene has {len(scene.objects)}")
            action = _action(robot["action"], where)
            reading = float(robot["weight_measurement"])
            measured = action.primitive == "lift" and reading > 0
            states, masks = [], []
            for i, (o, b) in enumerate(zip(objects, belief["objects"], strict=True)):
                corners = o["bbox"]
                lo = tuple(min(c[k] for c in corners) for k in range(3))
                hi = tuple(max(c[k] for c in corners) for k in range(3))
                states.append(ObjectState(index=i, position=tuple(o["pos"]), orientation=_wxyz(o["ori"]),
                                          aabb_min=lo, aabb_max=hi, in_gripper=bool(o["in_hand"]),
                                          approached=bool(o["approached"]), raised=bool(o["raised"]),
                                          gripper_over=bool(o["gripper_over"]),
                                          weight_g=None if b.get("weight") is None else float(b["weight"])))
                mask = o.get("mask") or {}
                masks.append(RLEMask(size=tuple(mask.get("size", (0, 0))), counts=str(mask.get("counts", ""))))
            opening = (1.0 - float(robot["gripper_action"])) / 2.0 * FULL_OPENING
            frame = folder / Path(paths[n]).name if n < len(paths) else None
            image = frame.read_bytes() if frame is not None and frame.is_file() else b""
            keyframes.append(Keyframe(
                scene_id=scene.scene_id, step=n, action=action,
                result=PrimitiveResult(success=True, measured="weight" if measured else "",
                                       value=reading if measured else None),
                robot=RobotState(eef_position=tuple(robot["pos"]), eef_orientation=_wxyz(robot["ori"]),
                                 gripper_opening=opening, gripper_closing=bool(robot["gripper_closed"]),
                                 arm_qpos=[]),
                objects=states, image=EncodedImage(bytes=image, path=f"{scene.scene_id}_{n:03d}.png"),
                depth=EncodedImage(bytes=b"", path=f"{scene.scene_id}_{n:03d}_depth.png"), masks=masks,
                sim_time=0.0))
            kept.append({"weight_measurement": robot["weight_measurement"],
                         "bbox": [o["bbox"] for o in objects], "belief_bbox": [o["bbox"] for o in belief["objects"]],
                         **{k: truth["robot"][k] for k in KEPT_ROBOT_GT if k in truth.get("robot", {})}})
        except KeyError as exc:
            raise DatasetFileError(f"{where}: missing field {exc.args[0]!r}") from None
        except (TypeError, ValueError, IndexError) as exc:
            raise DatasetFileError(f"{where}: malformed ({exc})") from None
    return keyframes, {"steps": kept, "image_paths": paths, "result": doc.get("result")}
