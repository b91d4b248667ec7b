"""Import and export of scenes as MuBlE / SHOP-VRB2 scene JSON (the format of the original Blender generator)."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from dataclasses import field as dc_field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from pycocotools import mask as mask_utils
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from shopvrb2.catalog import COLOURS, MATERIALS, rgba
from shopvrb2.errors import DatasetFileError
from shopvrb2.io.layout import atomic_write_bytes, atomic_write_text
from shopvrb2.records import (
    Camera,
    Directions,
    EncodedImage,
    ProgramNode,
    Quat,
    Relationships,
    RLEMask,
    Scene,
    SceneObject,
    Vec3,
)

#: Horizontal field of view assumed for an original MuBlE camera (its lens is not stored in the scene JSON):
#: fitted to the §1.9 reference example (f ≈ 611 px at 848 px wide), a RealSense-D435-like colour camera.
MUBLE_HFOV_DEG = 69.4
_REL_KEYS = ("behind", "front", "left", "right")
#: MuBlE's template_id → ours, where they differ (instruction_generation/templates/templates_neurips/*.json)
FAMILY_FROM_MUBLE = {"stack_simple": "stack", "pick_up_lightest": "pick_up_weight"}
FAMILY_TO_MUBLE = {ours: theirs for theirs, ours in FAMILY_FROM_MUBLE.items()}
#: MuBlE's template_overall_idx: its template files in sorted filename order (move_multi.json = remove first)
TEMPLATE_OVERALL_IDX = {name: k for k, name in enumerate(
    ("remove", "move_single", "move_weight", "pick_up_lightest", "stack_simple", "stack_order", "stack_three",
     "stack_weight", "measure_weight_multi", "measure_weight_single"))}


class _Loose(BaseModel):
    model_config = ConfigDict(extra="ignore")


class _Masked(_Loose):
    mask: RLEMask


class _BBox(_Loose):
    x: float
    y: float
    z: float


class _ObjExtra(_Loose):
    index: int
    rgba: tuple[float, float, float, float]
    stiffness: float
    yaw_deg: float
    aabb_min: Vec3
    aabb_max: Vec3
    visible_pixels: int
    pixel_coords: Vec3
    fill: float = 0.0


class _Obj(_Loose):
    file: str
    name: str
    shape: str
    size: str
    material: str
    coords: Vec3 = Field(alias="3d_coords")
    orientation: Quat
    rotation: float
    pixel_coords: Vec3
    colour: str
    weight_gt: float
    movability: str
    bbox: _BBox
    scale_factor: float
    stackable: bool
    stack_base: bool
    pickupable: bool
    mask: RLEMask
    shopvrb2: _ObjExtra | None = None


class _Cam(_Loose):
    position: Vec3
    rotation: Vec3 | None = None
    rotation_mode: str = "XYZ"
    rotation_quaternion_wxyz: Quat | None = None
    name: str = "scene"
    fovy_deg: float | None = None
    fx: float | None = None
    fy: float | None = None
    cx: float | None = None
    cy: float | None = None
    width: int | None = None
    height: int | None = None
    world_to_camera: list[float] | None = None


class _SceneExtra(_Loose):
    scene_id: str
    index: int
    dataset: str
    seed: int
    attempts: int
    depth_filename: str | None = None
    task: dict[str, Any] | None = None


_TASK_FIELDS = ("instruction", "family", "template_id", "program", "answer", "goal", "target",
                "ground_truth_withheld", "instruction_resamples")


class _Scene(_Loose):
    split: str
    image_index: int
    image_filename: str
    objects: list[_Obj]
    directions: Directions
    camera_params: _Cam
    lamp_params: dict[str, Any] = {}
    table: _Masked
    robot: _Masked
    relationships: Relationships
    shopvrb2: _SceneExtra | None = None


def scene_to_muble(scene: Scene, source: dict | None = None) -> dict:
    """One MuBlE scene dict, with a ``shopvrb2`` key (per object and per scene) holding what MuBlE lacks.

    ``orientation`` stays a wxyz quaternion, as in MuBlE scene files (only sequence files use xyzw).
    ``camera_params`` has MuBlE's ``position``, Euler ``rotation`` (degrees) and ``rotation_mode`` "EulerXYZ"
    (what Blender's camera takes), plus ``rotation_quaternion_wxyz`` (camera-to-world, looking along -z with
    +y up), the intrinsics and the OpenCV ``world_to_camera`` matrix. ``source`` holds what an imported MuBlE
    file had and our records do not (its camera rotation, ``lamp_params``, ``image_index``); without it
    ``lamp_params`` is empty (the MuJoCo scene has no lamps).
    """
    source = source or {}
    c = scene.camera
    camera = {"position": list(c.position), "rotation": euler_xyz_deg(c.orientation), "rotation_mode": "EulerXYZ",
              "rotation_quaternion_wxyz": list(c.orientation), "fovy_deg": c.fovy_deg, "fx": c.fx, "fy": c.fy,
              "cx": c.cx, "cy": c.cy, "width": c.width, "height": c.height,
              "world_to_camera": list(c.world_to_camera), "name": c.name}
    if "camera_rotation" in source:
        camera["rotation"], camera["rotation_mode"] = source["camera_rotation"], source["camera_rotation_mode"]
    return {
        "split": scene.split, "image_index": source.get("image_index", scene.index), "image_filename": scene.image.path,
        "objects": [_object_to_muble(o) for o in scene.objects],
        "directions": {k: list(getattr(scene.directions, k)) for k in (*_REL_KEYS, "above", "below")},
        "camera_params": camera,
        "lamp_params": source.get("lamp_params", {}),
        "table": {"mask": _mask_dict(scene.table_mask)},
        "robot": {"mask": _mask_dict(scene.robot_mask)},
        "relationships": {k: getattr(scene.relationships, k) for k in _REL_KEYS},
        "shopvrb2": {"scene_id": scene.scene_id, "index": scene.index, "dataset": scene.dataset, "seed": scene.seed,
                     "attempts": scene.attempts, "depth_filename": scene.depth.path,
                     "task": scene.model_dump(mode="json", include=set(_TASK_FIELDS))},
    }


def euler_xyz_deg(quat) -> list[float]:
    """Blender's "XYZ" Euler angles in degrees (R = Rz·Ry·Rx) of a wxyz quaternion."""
    r = _quat_to_mat(np.asarray(quat, dtype=np.float64))
    b = math.asin(max(-1.0, min(1.0, -r[2, 0])))
    if abs(r[2, 0]) < 1.0 - 1e-9:
        a, c = math.atan2(r[2, 1], r[2, 2]), math.atan2(r[1, 0], r[0, 0])
    else:  # gimbal lock: put the whole yaw into x
        a, c = math.atan2(-r[1, 2], r[1, 1]), 0.0
    return [round(math.degrees(v), 6) + 0.0 for v in (a, b, c)]


def _mask_dict(m: RLEMask) -> dict:
    return {"size": list(m.size), "counts": m.counts}


def _object_to_muble(o: SceneObject) -> dict:
    u, v, depth = o.pixel_coords
    return {
        "file": o.model, "name": o.name, "shape": o.shape, "size": o.size, "material": o.material,
        "3d_coords": list(o.position), "orientation": list(o.orientation), "rotation": o.yaw_deg,
        "pixel_coords": [round(u), round(v), depth], "colour": o.colour, "weight_gt": o.weight_g, "weight": None,
        "movability": o.movability, "bbox": dict(zip("xyz", o.bbox, strict=True)), "scale_factor": o.scale_factor,
        "stackable": o.stackable, "stack_base": o.stack_base, "pickupable": o.pickupable, "mask": _mask_dict(o.mask),
        "shopvrb2": {"index": o.index, "rgba": list(o.rgba), "stiffness": o.stiffness, "yaw_deg": o.yaw_deg,
                     "aabb_min": list(o.aabb_min), "aabb_max": list(o.aabb_max), "visible_pixels": o.visible_pixels,
                     "pixel_coords": list(o.pixel_coords), "fill": o.fill},
    }


def group_by_image(scenes: list[Scene]) -> list[list[Scene]]:
    """Episodes grouped by the scene image they share (several instructions on one MuBlE scene), in order."""
    groups: dict[str, list[Scene]] = {}
    for s in scenes:
        groups.setdefault(s.image.path, []).append(s)
    return list(groups.values())


def export_scenes(scenes: list[Scene], path: Path, split: str, write_images: bool = True,
                  sources: dict[str, dict] | None = None) -> list[Path]:
    """Write the combined MuBlE file ``{"info", "scenes"}``, one file per scene in ``scenes/`` beside it
    (``scenes/<image stem>.json``, where MuBlE's drivers look), and each scene's PNGs to ``images/``.

    Episodes that share a scene image (several instructions on one scene) become one MuBlE scene. ``info.date``
    is null so that the output is deterministic. Returns the files written (combined file first).
    """
    from shopvrb2 import __version__

    path, sources = Path(path), sources or {}
    docs = []
    for group in group_by_image(scenes):
        doc = scene_to_muble(group[0], sources.get(group[0].scene_id, {}).get("scene"))
        if len(group) > 1:  # the instructions live in the instruction file, one per episode
            doc["shopvrb2"].update(scene_id=Path(group[0].image.path).stem, task=None)
        docs.append(doc)
    doc = {"info": {"date": None, "version": __version__, "split": split, "license": "CC-BY 4.0"}, "scenes": docs}
    if write_images:
        for s in scenes:
            for img in (s.image, s.depth):
                if img.bytes:
                    atomic_write_bytes(path.parent / "images" / img.path, img.bytes)
    written = [path]
    atomic_write_text(path, json.dumps(doc, indent=1) + "\n")
    for d in docs:
        single = path.parent / "scenes" / f"{Path(d['image_filename']).stem}.json"
        atomic_write_text(single, json.dumps(d, indent=1) + "\n")
        written.append(single)
    return written


def muble_to_scene(d: dict, *, dataset: str = "shop-vrb2", image: bytes | None = None,
                   depth: bytes | None = None) -> Scene:
    """The inverse of :func:`scene_to_muble`; also reads original MuBlE scenes (no ``shopvrb2`` keys).

    For an original scene the missing values are derived: rgba and stiffness from the catalog's colours and
    materials, the world AABB from the position, yaw and ``bbox``, visible pixels from the mask area, seed
    and attempts 0, and the camera from its Euler ``rotation`` with :data:`MUBLE_HFOV_DEG`. Missing images
    become empty bytes. Raises :class:`DatasetFileError` naming the object and field.
    """
    where = f"scene {d.get('image_index', '?')}" if isinstance(d, dict) else "scene"
    return _to_scene(d, where, dataset, image, depth)


def _to_scene(d: Any, where: str, dataset: str, image: bytes | None, depth: bytes | None) -> Scene:
    if not isinstance(d, dict):
        raise DatasetFileError(f"{where}: not a JSON object")
    try:
        m = _Scene.model_validate(d)
        objects = [_to_object(i, o, where) for i, o in enumerate(m.objects)]
        extra = m.shopvrb2
        stem = Path(m.image_filename).stem
        return Scene(
            scene_id=extra.scene_id if extra else stem, index=extra.index if extra else m.image_index,
            dataset=extra.dataset if extra else dataset, split=m.split, seed=extra.seed if extra else 0,
            attempts=extra.attempts if extra else 0, objects=objects,
            camera=_to_camera(m.camera_params, m.table.mask.size, where),
            directions=m.directions, relationships=m.relationships, table_mask=m.table.mask, robot_mask=m.robot.mask,
            image=EncodedImage(bytes=image or b"", path=m.image_filename),
            depth=EncodedImage(bytes=depth or b"", path=(extra and extra.depth_filename) or f"{stem}_depth.png"),
            **((extra and extra.task) or {}),
        )
    except ValidationError as exc:
        err = exc.errors()[0]
        loc = list(err["loc"])
        if len(loc) >= 2 and loc[0] == "objects" and isinstance(loc[1], int):
            where, loc = f"{where}: object {loc[1]}", loc[2:]
        field = ".".join(str(p) for p in loc)
        what = f"missing field {field!r}" if err["type"] == "missing" else f"field {field!r}: {err['msg']}"
        raise DatasetFileError(f"{where}: {what}") from None


def _to_object(i: int, o: _Obj, where: str) -> SceneObject:
    x = o.shopvrb2
    if x is None:
        for field, value, known in (("colour", o.colour, COLOURS), ("material", o.material, MATERIALS)):
            if value not in known:
                raise DatasetFileError(f"{where}: object {i}: field {field!r}: unknown {field} {value!r}")
        c, s = abs(math.cos(math.radians(o.rotation))), abs(math.sin(math.radians(o.rotation)))
        half = ((c * o.bbox.x + s * o.bbox.y) / 2, (s * o.bbox.x + c * o.bbox.y) / 2)
        px, py, pz = o.coords
        x = _ObjExtra(index=i, rgba=rgba(o.colour, o.material), stiffness=MATERIALS[o.material].stiffness,
                      yaw_deg=o.rotation, aabb_min=(round(px - half[0], 6), round(py - half[1], 6), pz),
                      aabb_max=(round(px + half[0], 6), round(py + half[1], 6), pz + o.bbox.z),
                      visible_pixels=int(mask_utils.area(o.mask.model_dump())), pixel_coords=o.pixel_coords)
    return SceneObject(
        index=x.index, model=o.file, name=o.name, shape=o.shape, size=o.size, scale_factor=o.scale_factor,
        material=o.material, colour=o.colour, rgba=x.rgba, weight_g=o.weight_gt, stiffness=x.stiffness,
        movability=o.movability, stackable=o.stackable, stack_base=o.stack_base, pickupable=o.pickupable,
        position=o.coords, orientation=o.orientation, yaw_deg=x.yaw_deg, bbox=(o.bbox.x, o.bbox.y, o.bbox.z),
        aabb_min=x.aabb_min, aabb_max=x.aabb_max, pixel_coords=x.pixel_coords, visible_pixels=x.visible_pixels,
        mask=o.mask, fill=x.fill,
    )


def _to_camera(c: _Cam, size: tuple[int, int], where: str) -> Camera:
    if c.rotation_quaternion_wxyz is not None:
        quat = c.rotation_quaternion_wxyz
        r = _quat_to_mat(np.asarray(quat))
    elif c.rotation is not None:
        order = c.rotation_mode.upper().removeprefix("EULER")
        if sorted(order) != ["X", "Y", "Z"]:
            raise DatasetFileError(f"{where}: field 'camera_params.rotation_mode': unknown mode {c.rotation_mode!r}")
        r = np.eye(3)
        for axis in order:  # the mode names the order of application; rotation is always (x, y, z) angles
            r = _axis_rot(axis, math.radians(c.rotation["XYZ".index(axis)])) @ r
        quat = tuple(round(float(v), 6) for v in _mat_to_quat(r))
    else:
        raise DatasetFileError(f"{where}: missing field 'camera_params.rotation'")
    h, w = c.height or size[0], c.width or size[1]
    f = max(w, h) / 2 / math.tan(math.radians(MUBLE_HFOV_DEG) / 2)  # Blender's sensor fit AUTO: larger side
    fovy = c.fovy_deg if c.fovy_deg is not None else round(math.degrees(2 * math.atan(h / 2 / f)), 6)
    if c.world_to_camera is None:
        r_cv = r @ np.diag([1.0, -1.0, -1.0])  # OpenCV axes: x right, y down, z forward
        ext = np.eye(4)
        ext[:3, :3], ext[:3, 3] = r_cv.T, -r_cv.T @ np.asarray(c.position)
        w2c = [round(float(v), 6) for v in ext.flatten()]
    else:
        w2c = c.world_to_camera
    pick = lambda v, default: round(default, 6) if v is None else v  # noqa: E731
    return Camera(name=c.name, width=w, height=h, fovy_deg=fovy, fx=pick(c.fx, f), fy=pick(c.fy, f),
                  cx=pick(c.cx, w / 2), cy=pick(c.cy, h / 2), position=c.position, orientation=quat,
                  world_to_camera=w2c)


def _axis_rot(axis: str, a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    i, j = {"X": (1, 2), "Y": (2, 0), "Z": (0, 1)}[axis]
    r = np.eye(3)
    r[i, i], r[i, j], r[j, i], r[j, j] = c, -s, s, c
    return r


def _quat_to_mat(q: np.ndarray) -> np.ndarray:
    m = np.zeros(9)
    mujoco.mju_quat2Mat(m, np.asarray(q, dtype=np.float64) / np.linalg.norm(q))
    return m.reshape(3, 3)


def _mat_to_quat(m: np.ndarray) -> np.ndarray:
    """wxyz quaternion of a rotation matrix, with w >= 0."""
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(m, dtype=np.float64).flatten())
    return -q if q[0] < 0 else q


def read_scene_docs(path: Path) -> list[tuple[Path, int, dict]]:
    """The scene dicts of a combined MuBlE file, a single-scene file or a folder of single-scene ``*.json``
    files, as (file, position in the file, dict), in file order."""
    path = Path(path)
    files = sorted(path.glob("*.json")) if path.is_dir() else [path]
    if not files:
        raise DatasetFileError(f"{path}: no *.json scene files in the folder")
    out = []
    for file in files:
        try:
            doc = json.loads(file.read_text(encoding="utf-8"))
        except OSError as exc:
            raise DatasetFileError(f"{file}: cannot read: {exc.strerror or exc}") from None
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise DatasetFileError(f"{file.name}: not JSON: {exc}") from None
        items = doc["scenes"] if isinstance(doc, dict) and "scenes" in doc else [doc]
        if not isinstance(items, list):
            raise DatasetFileError(f"{file.name}: field 'scenes': not a list")
        out += [(file, i, d) for i, d in enumerate(items)]
    return out


def import_scenes(path: Path, dataset: str = "shop-vrb2") -> list[Scene]:
    """Read a combined MuBlE file, a single-scene file or a folder of single-scene ``*.json`` files.

    Images are read from ``images/`` beside the JSON or one level up, when present. Every problem raises
    :class:`DatasetFileError` naming the file, the scene and the field.
    """
    return [scene_from_doc(file, i, d, dataset) for file, i, d in read_scene_docs(path)]


def scene_from_doc(file: Path, i: int, d: Any, dataset: str) -> Scene:
    """One scene of :func:`read_scene_docs` as a record, with its images from ``images/`` when present."""
    meta = d if isinstance(d, dict) else {}
    extra = meta.get("shopvrb2") if isinstance(meta.get("shopvrb2"), dict) else {}
    image = _find_image(file.parent, meta.get("image_filename"))
    depth = _find_image(file.parent, extra.get("depth_filename"))
    return _to_scene(d, f"{file.name}: scene {i}", dataset, image, depth)


def _find_image(folder: Path, name: Any) -> bytes | None:
    if not isinstance(name, str) or not name:
        return None
    for candidate in (folder / "images" / name, folder.parent / "images" / name):
        if candidate.is_file():
            return candidate.read_bytes()
    return None


_MUBLE_TASK = {"measure_weight_single": "measure_weight", "measure_weight_multi": "measure_weight",
               "pick_up_weight": "pick_up", "move_single": "move", "remove": "move", "move_weight": "move",
               "stack": "stack", "stack_weight": "stack", "stack_three": "stack", "stack_order": "stack"}
#: node types MuBlE's executor (model/program_executor.py) knows; filter_<prop> nodes carry their own output as
#: ``input`` (a quirk of MuBlE's generator, programs.py), the others the objects they read
_MUBLE_NODES = {"scene", "filter_colour", "filter_material", "filter_name", "filter_table_part", "filter_weight",
                "order_weight", "query_weight", "pick_up", "move_to", "stack"}
_OWN_OUTPUT_AS_INPUT = ("filter_colour", "filter_material", "filter_name")


def _muble_node(node: ProgramNode, program: list[ProgramNode]) -> dict:
    if node.type in ("query_weight", "query_stiffness"):
        output: list = list(node.values)
    elif node.type == "stack":  # one list per branch, top first: [[top], [bottom]], or [[sorted...]] for one branch
        output = [list(program[i].output) for i in node.inputs]
    else:
        output = list(node.output)
    if node.type in ("scene", "stack"):
        inputs = None
    elif node.type in _OWN_OUTPUT_AS_INPUT:
        inputs = list(node.output)
    else:
        inputs = [i for k in node.inputs for i in program[k].output]
    return {"type": node.type, "input": inputs, "input_value": node.value or None, "output": output}


def instruction_to_muble(scene: Scene, k: int, source: dict | None = None) -> dict:
    """One MuBlE instruction (CLEVR-IEP nodes ``type/input/input_value/output``, MuBlE's family names)."""
    source = source or {}
    template = FAMILY_TO_MUBLE.get(scene.family, scene.family)
    return {"split": source.get("split", scene.split), "image_filename": scene.image.path,
            "image_index": source.get("image_index", scene.index), "instruction": scene.instruction,
            "program": [_muble_node(n, scene.program) for n in scene.program],
            "template_id": source.get("template_id", template),
            "task_id": source.get("task_id", _MUBLE_TASK.get(scene.family, scene.family)),
            "template_internal_idx": source.get("template_internal_idx", 0),
            "template_overall_idx": source.get("template_overall_idx", TEMPLATE_OVERALL_IDX.get(template, -1)),
            "instruction_idx": source.get("instruction_idx", k)}


def instructions_to_muble(scenes: list[Scene], split: str, sources: dict[str, dict] | None = None) -> dict:
    """The MuBlE instruction file ``{"info", "instructions"}``: one entry per episode with an instruction."""
    from shopvrb2 import __version__

    sources = sources or {}
    with_text = [s for s in scenes if s.instruction]
    instructions = [instruction_to_muble(s, k, sources.get(s.scene_id, {}).get("instruction"))
                    for k, s in enumerate(with_text)]
    return {"info": {"date": None, "version": __version__, "split": split, "license": "CC-BY 4.0"},
            "instructions": instructions}


def unexpressed_in_muble(scenes: list[Scene]) -> list[str]:
    """What MuBlE's scene and instruction format cannot hold, one line each (with how many episodes)."""
    lines = []
    families = sorted({s.family for s in scenes if s.family and s.family not in _MUBLE_TASK})
    for family in families:
        n = sum(s.family == family for s in scenes)
        lines.append(f"family {family!r} ({n} episode{'s' if n != 1 else ''}) has no MuBlE template: written with our family name "
                     "and program; MuBlE's executor cannot run it")
    nodes = sorted({n.type for s in scenes for n in s.program} - _MUBLE_NODES)
    if nodes:
        lines.append(f"program functions {', '.join(nodes)} are not in MuBlE's executor (model/program_executor.py)")
    composed = sum(bool(s.goal and s.answer) for s in scenes)
    if composed:
        lines.append(f"{composed} composed episode{'s' if composed != 1 else ''} (a measurement, then an action: level 6): "
                     "MuBlE's task is one action, so sequence.json's info.task holds the action part and "
                     "info.shopvrb2.answer the measurement's answer (the program has both parts); MuBlE's own "
                     "completion check scores only the action")
    if any(s.dataset != "shop-vrb2" for s in scenes):
        lines.append("object models outside SHOP-VRB2's catalog (ycb-vrb) have no .blend file in MuBlE's assets")
    if scenes:
        lines.append("stiffness (N/m), world AABBs, visible pixels and the depth image have no MuBlE field: "
                     "kept under the 'shopvrb2' key, which MuBlE ignores")
    return lines


def _node_from_muble(k: int, d: dict, previous: list[ProgramNode], where: str) -> ProgramNode:
    from shopvrb2.programs.program import link_inputs

    node_type, value, output = d.get("type"), d.get("input_value") or "", d.get("output") or []
    if not isinstance(node_type, str):
        raise DatasetFileError(f"{where}: program node {k}: missing field 'type'")
    inputs = link_inputs([p.type for p in previous] + [node_type])[-1]
    if node_type in ("query_weight", "query_stiffness"):
        source = previous[inputs[0]].output if inputs else []
        return ProgramNode(type=node_type, inputs=inputs, value=value, output=list(source), values=[float(v) for v in output])
    if node_type == "stack":  # MuBlE writes one list per branch or the concatenated [[top, ..., bottom]]
        output = [int(i) for branch in output for i in (branch if isinstance(branch, list) else [branch])]
    return ProgramNode(type=node_type, inputs=inputs, value=str(value), output=[int(i) for i in output])


@dataclass(frozen=True)
class MubleInstruction:
    """One entry of a MuBlE instruction file: the scene it is posed on, our task fields and MuBlE's own."""

    image_filename: str
    image_index: int
    task: dict  # instruction, family, program, answer, goal, target (the task fields of a Scene)
    source: dict  # template_id, task_id, template_internal_idx, template_overall_idx, instruction_idx, image_index
    raw: dict = dc_field(default_factory=dict, compare=False)  # the entry as the file has it


def read_instructions(path: Path) -> list[MubleInstruction]:
    """Every instruction of a MuBlE instruction file, in file order; MuBlE's family names mapped to ours.
    Errors name the file, the instruction and the field."""
    path = Path(path)
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
        items = doc["instructions"]
    except (OSError, json.JSONDecodeError, UnicodeDecodeError, KeyError, TypeError) as exc:
        raise DatasetFileError(f"{path.name}: not a MuBlE instruction file ({type(exc).__name__}: {exc})") from None
    out = []
    for k, item in enumerate(items):
        where = f"{path.name}: instruction {k}"
        try:
            nodes: list[ProgramNode] = []
            for j, node in enumerate(item["program"]):
                nodes.append(_node_from_muble(j, node, nodes, where))
            last = nodes[-1]
            is_action = last.type in ("pick_up", "move_to", "stack")
            queries = [n for n in nodes if n.type in ("query_weight", "query_stiffness")]
            template = str(item["template_id"])
            task = {  # a composed program (level 6) has its queries' answer and its last part's goal
                "instruction": str(item["instruction"]), "family": FAMILY_FROM_MUBLE.get(template, template),
                "program": nodes, "answer": list(queries[-1].values) if queries else [],
                "goal": (f"{last.type}[{last.value}]" if last.value else last.type) if is_action else "",
                "target": list(last.output) if is_action else [],
            }
            source = {key: item[key] for key in ("template_id", "task_id", "template_internal_idx",
                                                  "template_overall_idx", "instruction_idx", "image_index", "split")
                      if key in item}
            out.append(MubleInstruction(str(item["image_filename"]), int(item["image_index"]), task, source, item))
        except KeyError as exc:
            raise DatasetFileError(f"{where}: missing field {exc.args[0]!r}") from None
        except (IndexError, TypeError, ValueError) as exc:
            raise DatasetFileError(f"{where}: malformed program ({exc})") from None
    return out
