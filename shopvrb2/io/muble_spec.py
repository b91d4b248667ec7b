"""What MuBlE's own code reads from its JSON files: every field path and shape, in one place.

Each entry names the MuBlE file and function that reads the field (repository ``michaal94/MuBlE``, commit
4fae182). :func:`problems` checks a document against them, so an export can be judged without MuBlE's code;
``tests/io/test_muble_interop.py`` also runs MuBlE's own functions when a checkout is available.

Path syntax: ``a.b`` is a key, ``a[]`` every element of a list, ``a[0]`` / ``a[-1]`` one element.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

#: MuBlE's primitive names (environment/actions.py ActionExecutor.set_action and step); "START" opens a sequence
#: (model/inference.py InferenceTool.run: update_sequence_json(observation, ('START', None))).
MUBLE_ACTIONS = ("move", "approach_grasp", "grasp", "release", "pick_up", "put_down")
_SIDES = ("left", "right", "front", "back")  # ActionExecutor._set_move: table parts


def _num(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _vec(n: int) -> Callable[[Any], bool]:
    return lambda v: isinstance(v, list) and len(v) == n and all(_num(x) for x in v)


def _corners(v: Any) -> bool:
    return isinstance(v, list) and len(v) == 8 and all(_vec(3)(c) for c in v)


def _rle(v: Any) -> bool:
    return isinstance(v, dict) and _vec(2)(v.get("size")) and isinstance(v.get("counts"), str)


def _pose_map(v: Any) -> bool:
    return isinstance(v, dict) and bool(v) and all(
        isinstance(p, list) and len(p) == 2 and _vec(3)(p[0]) and _vec(4)(p[1]) for p in v.values())


def _action(v: Any) -> bool:
    if not (isinstance(v, list) and len(v) == 2):
        return False
    name, target = v
    if name == "START":
        return target is None
    if name == "release":
        return target is None
    if name == "move":
        return target in _SIDES or (isinstance(target, int) and not isinstance(target, bool))
    return name in MUBLE_ACTIONS and isinstance(target, int) and not isinstance(target, bool)


def _task_target(doc: dict) -> bool:
    """model/inference.py _check_task_completion: target[0][0] is an index (stack: _check_stack reads
    target[0][0] as the list top..bottom), built by _get_task_from_instruction as [[...]] or [[[...]]]."""
    task, target = doc.get("task"), doc.get("target")
    if not (isinstance(target, list) and len(target) == 1 and isinstance(target[0], list)):
        return False
    inner = target[0]
    if task == "stack":
        return len(inner) == 1 and isinstance(inner[0], list) and len(inner[0]) >= 2 and all(
            isinstance(i, int) for i in inner[0])
    if task == "query_weight":
        return all(_num(x) for x in inner)
    return bool(inner) and all(isinstance(i, int) and not isinstance(i, bool) for i in inner)


@dataclass(frozen=True)
class Read:
    """One field MuBlE reads: where, what shape, and which MuBlE function reads it."""

    path: str
    check: Callable[[Any], bool]
    shape: str
    reader: str


_STR, _BOOL = (lambda v: isinstance(v, str)), (lambda v: isinstance(v, bool))
_PRESENT = lambda v: True  # noqa: E731  (the key must exist; None is a valid value)
_OBJECT_READS = [
    Read("objects[].file", _STR, "str", "environment/scene_parser.py SceneParser.parse_scene; renderer.py _add_objects"),
    Read("objects[].name", _STR, "str", "scene_parser.py parse_scene; model/program_executor.py filter_name"),
    Read("objects[].3d_coords", _vec(3), "[x, y, z]", "scene_parser.py parse_scene; renderer.py _add_objects"),
    Read("objects[].orientation", _vec(4), "[w, x, y, z]", "scene_parser.py parse_scene; renderer.py _add_objects"),
    Read("objects[].scale_factor", _num, "number", "scene_parser.py parse_scene; renderer.py _add_objects"),
    Read("objects[].material", _STR, "str", "renderer.py _add_objects; program_executor.py filter_material"),
    Read("objects[].colour", _STR, "str", "renderer.py _add_objects; program_executor.py filter_colour"),
    Read("objects[].weight", _PRESENT, "null or grams", "program_executor.py _call_filter_actionable (None = unknown)"),
]

#: what a scene file (combined ``scenes[]`` entry or a per-scene file) must hold
SCENE_READS: list[Read] = [
    Read("image_filename", _STR, "str", "instruction lookup of the per-scene file (demo_sequence_generation.py main)"),
    Read("camera_params.position", _vec(3), "[x, y, z]", "environment/renderer.py BlenderRenderer.init_scene"),
    Read("camera_params.rotation_mode", lambda v: isinstance(v, str) and v.startswith("Euler"), "'EulerXYZ'",
         "renderer.py BlenderRenderer.init_scene"),
    Read("camera_params.rotation", _vec(3), "[rx, ry, rz] degrees", "renderer.py BlenderRenderer.init_scene"),
    Read("lamp_params", lambda v: isinstance(v, dict) and all(_vec(3)(p) for p in v.values()), "{lamp: [x, y, z]}",
         "renderer.py BlenderRenderer.init_scene"),
    *_OBJECT_READS,
    Read("objects[].bbox", lambda v: isinstance(v, dict) and all(_num(v.get(k)) for k in "xyz"), "{x, y, z}",
         "scene_parser.py SceneParser._get_local_bounding_box"),
]

#: what each entry of an instruction file's ``instructions[]`` must hold
INSTRUCTION_READS: list[Read] = [
    Read("instruction", _STR, "str", "model/inference.py InferenceTool.load_instruction"),
    Read("image_filename", _STR, "str", "demo_sequence_generation.py main (finds scenes/<stem>.json)"),
    Read("image_index", lambda v: isinstance(v, int), "int", "instruction_generation/collect_scenes_instructions.py"),
    Read("split", _STR, "str", "instruction_generation/collect_scenes_instructions.py"),
    Read("program[].type", _STR, "str", "model/instruction_inference.py InstructionGTLoader.get_program"),
    Read("program[].input_value", lambda v: v is None or isinstance(v, str), "str or null",
         "InstructionGTLoader.get_program"),
    Read("program[].input", lambda v: v is None or (isinstance(v, list) and all(isinstance(i, int) for i in v)),
         "object list or null", "instruction_generation/generate_instructions.py (written as object lists)"),
    Read("program[-1].output", lambda v: isinstance(v, list) and bool(v), "list",
         "InferenceTool._get_task_from_instruction and _check_answer"),
    Read("template_id", _STR, "str", "instruction_generation/generate_instructions.py (family)"),
    Read("task_id", _STR, "str", "instruction_generation/generate_instructions.py"),
    Read("template_internal_idx", lambda v: isinstance(v, int), "int", "instruction_generation/generate_instructions.py"),
    Read("template_overall_idx", lambda v: isinstance(v, int), "int", "instruction_generation/generate_instructions.py"),
    Read("instruction_idx", lambda v: isinstance(v, int), "int", "instruction_generation/instruction_collector.py"),
]

_STEP_OBJECT_READS = [
    Read("objects[].bbox", _corners, "8 world corners, object-aligned",
         "environment/actions.py ActionExecutor._set_move / _set_put_down; inference.py _check_eef_in_bbox"),
    Read("objects[].pos", _vec(3), "[x, y, z]", "actions.py _set_move; inference.py _check_stack / _check_move"),
    Read("objects[].ori", _vec(4), "[x, y, z, w]", "inference.py InferenceTool._update_scene_graph"),
    Read("objects[].in_hand", _BOOL, "bool", "actions.py _set_move; model/action_planner.py ActionGTPlanner"),
    Read("objects[].raised", _BOOL, "bool", "action_planner.py ActionGTPlanner; inference.py _check_task_completion"),
    Read("objects[].approached", _BOOL, "bool", "action_planner.py ActionGTPlanner._get_subsequence"),
    Read("objects[].gripper_over", _BOOL, "bool", "action_planner.py ActionGTPlanner._get_subsequence"),
    *_OBJECT_READS,
]
_STEP_ROBOT_READS = [
    Read("robot.pos", _vec(3), "[x, y, z]", "actions.py ActionExecutor.step (obs['robot0_eef_pos'])"),
    Read("robot.ori", _vec(4), "[x, y, z, w]", "actions.py ActionExecutor.step (obs['robot0_eef_quat'])"),
    Read("robot.gripper_action", _num, "-1 open .. 1 closed", "inference.py InferenceTool._update_scene_graph"),
    Read("robot.gripper_closed", _BOOL, "bool", "inference.py InferenceTool._update_scene_graph"),
    Read("robot.weight_measurement", _num, "grams", "inference.py _check_task_completion / _update_scene_graph"),
    Read("robot.action", _action, "[primitive, target]", "actions.py ActionExecutor.set_action and step"),
]

#: what a ``sequence.json`` must hold (written by model/inference.py InferenceTool.update_sequence_json)
SEQUENCE_READS: list[Read] = [
    Read("info.image_filename", _STR, "str", "inference.py update_sequence_json"),
    Read("info.instruction", _STR, "str", "inference.py update_sequence_json"),
    Read("info.task", lambda v: isinstance(v, dict) and isinstance(v.get("task"), str) and _task_target(v),
         "{task, target: [[i, ...]] or stack [[[top, ..., bottom]]]}",
         "inference.py _check_task_completion / _check_stack (target[0][0])"),
    Read("image_paths", lambda v: isinstance(v, list) and all(isinstance(p, str) and p.endswith(".png") for p in v),
         "frame PNG paths", "inference.py update_sequence_json (Blender renders frame_NNNN.png)"),
    Read("result", lambda v: v is None or isinstance(v, int), "InferenceCode int or null", "inference.py outcome_to_json"),
    *[Read(f"observations[].{r.path}", r.check, r.shape, r.reader) for r in _STEP_ROBOT_READS + _STEP_OBJECT_READS],
    *[Read(f"observations_gt[].{r.path}", r.check, r.shape, r.reader) for r in _STEP_ROBOT_READS[:-1] + _STEP_OBJECT_READS],
    Read("observations_gt[].robot.grasped_obj_idx", lambda v: v is None or isinstance(v, int), "int or null",
         "inference.py _update_scene_graph (gt)"),
    Read("observations_gt[].robot.robot_body", _pose_map, "{link: [pos, quat wxyz]}", "inference.py update_sequence_json"),
    Read("observations_gt[].robot.gripper_body", _pose_map, "{body: [pos, quat wxyz]}",
         "inference.py update_sequence_json"),
    Read("observations_gt[].robot.robot_mask", _rle, "COCO RLE", "inference.py update_sequence_json"),
    Read("observations_gt[].robot.table_mask", _rle, "COCO RLE", "inference.py update_sequence_json"),
    Read("observations_gt[].objects[].mask", _rle, "COCO RLE", "inference.py update_sequence_json"),
]

_MISSING = object()


def _values(doc: Any, parts: list[str], where: str):
    if not parts:
        yield where, doc
        return
    head, rest = parts[0], parts[1:]
    key, _, index = head.partition("[")
    value = doc.get(key, _MISSING) if isinstance(doc, dict) else _MISSING
    here = f"{where}.{key}" if where else key
    if value is _MISSING:
        yield here, _MISSING
        return
    if not index:
        yield from _values(value, rest, here)
        return
    if not isinstance(value, list):
        yield here, _MISSING
        return
    index = index.rstrip("]")
    if index == "":
        for i, item in enumerate(value):
            yield from _values(item, rest, f"{here}[{i}]")
    elif value:
        i = int(index) % len(value)
        yield from _values(value[i], rest, f"{here}[{i}]")


def problems(doc: Any, reads: list[Read]) -> list[str]:
    """Every field of ``reads`` that ``doc`` lacks or holds in another shape, as ``path: missing`` or
    ``path: expected SHAPE (read by ...)``; empty when MuBlE's code finds everything it reads."""
    out = []
    for read in reads:
        for where, value in _values(doc, read.path.split("."), ""):
            if value is _MISSING:
                out.append(f"{where}: missing (read by {read.reader})")
            elif not read.check(value):
                out.append(f"{where}: expected {read.shape} (read by {read.reader})")
    return out
