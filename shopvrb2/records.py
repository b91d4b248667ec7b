"""The typed records that cross module boundaries, and the one place their Parquet schema is derived.

Each record is a frozen pydantic model. :func:`arrow_schema` turns a record class into a pyarrow schema and
:func:`hf_features` into the Hugging Face ``datasets`` feature dictionary that travels in the Parquet
metadata, so the file format, the Python API and the docs cannot drift apart. Rows are
``record.model_dump()`` and records are ``Record.model_validate(row)``.

Units: metres, kilograms and newtons inside; weights in grams (as in SHOP-VRB2). Quaternions are wxyz.
"""

from __future__ import annotations

from types import UnionType
from typing import Annotated, Literal, Union, get_args, get_origin

import pyarrow as pa
from pydantic import BaseModel, ConfigDict, Field

SCHEMA_VERSION = "2.0"

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]


class Record(BaseModel):
    """Base class: immutable, strict about unknown fields."""

    model_config = ConfigDict(frozen=True, extra="forbid")


class ImageMarker:
    """Annotation marking an :class:`EncodedImage` field as a Hugging Face ``Image`` feature."""


class RLEMask(Record):
    """A binary mask in COCO run-length encoding (``counts`` as the compressed string, ``size`` = [H, W])."""

    size: tuple[int, int]
    counts: str


class EncodedImage(Record):
    """An encoded image in the Hugging Face layout ``struct{bytes, path}`` (PNG bytes; path = file name)."""

    bytes: bytes
    path: str


Image = Annotated[EncodedImage, ImageMarker()]


class SceneObject(Record):
    """One object on the table: catalog identity, sampled attributes, ground-truth physics and its pose."""

    index: int = Field(description="position in the scene's object list; programs and masks refer to it")
    model: str = Field(description="catalog key, e.g. 'mug1'")
    name: str = Field(description="category noun used in language, e.g. 'mug'")
    shape: str
    size: str = Field(description="'large', 'medium-sized' or 'small'")
    scale_factor: float = Field(description="SHOP-VRB2 size scale: 0.6 for the bigger size, 0.45 for the smaller")
    material: str
    colour: str
    rgba: tuple[float, float, float, float]
    weight_g: float | None = Field(description="ground-truth weight in grams (hidden from agents; None in the "
                                   "public rows of a private split)")
    stiffness: float | None = Field(description="ground-truth contact stiffness in N/m (hidden from agents; None in "
                                    "the public rows of a private split)")
    fill: float | None = Field(0.0, description="hidden fill fraction of a closed container (0-1; sets its mass, centre "
                               "of mass and inertia); 0 for other objects (hidden from agents; None in the public rows of "
                               "a private split)")
    movability: str
    stackable: bool
    stack_base: bool
    pickupable: bool
    position: Vec3 = Field(description="object origin (bottom centre) in the world frame, metres")
    orientation: Quat = Field(description="wxyz quaternion, world frame")
    yaw_deg: float
    bbox: Vec3 = Field(description="extent along the object's own x, y, z axes, metres")
    aabb_min: Vec3 = Field(description="world-frame axis-aligned bounding box, lower corner")
    aabb_max: Vec3
    pixel_coords: Vec3 = Field(description="(u, v, depth) of the bounding-box centre in the scene camera")
    visible_pixels: int
    mask: RLEMask


class Camera(Record):
    """A pinhole camera. MuJoCo convention: the camera looks along its -z axis with +y up."""

    name: str
    width: int
    height: int
    fovy_deg: float
    fx: float
    fy: float
    cx: float
    cy: float
    position: Vec3
    orientation: Quat = Field(description="camera-to-world rotation, wxyz")
    world_to_camera: list[float] = Field(description="4x4 row-major extrinsic matrix (OpenCV axes: x right, y down, z forward)")

    def resized(self, width: int, height: int) -> Camera:
        """The same camera rendering ``width`` x ``height`` images: the focal lengths and principal point
        scale with the image (pixel ``(u, v)`` back-projects to ``((u - cx) z / fx, (v - cy) z / fy, z)``)."""
        sx, sy = width / self.width, height / self.height
        return self.model_copy(update={"width": width, "height": height, "fx": self.fx * sx, "fy": self.fy * sy,
                                       "cx": self.cx * sx, "cy": self.cy * sy})


class Directions(Record):
    """Unit vectors of the scene directions as seen from the camera (SHOP-VRB2 ``directions``)."""

    left: Vec3
    right: Vec3
    front: Vec3
    behind: Vec3
    above: Vec3
    below: Vec3


class Relationships(Record):
    """``left[i]`` lists the indices j with object j to the left of object i (likewise for the others)."""

    left: list[list[int]]
    right: list[list[int]]
    front: list[list[int]]
    behind: list[list[int]]


class ProgramNode(Record):
    """One CLEVR-IEP program step with its ground-truth output (string form ``type[value]``).

    ``output`` holds object indices (filters, orders, actions; for ``stack`` the objects top first) and
    ``values`` the measured quantities of a query node (grams for ``query_weight``).
    """

    type: str
    inputs: list[int] = Field(default_factory=list)
    value: str = ""
    output: list[int] = Field(default_factory=list)
    values: list[float] = Field(default_factory=list)

    def __str__(self) -> str:
        return f"{self.type}[{self.value}]" if self.value else self.type


class HiddenProperties(Record):
    """An object's ground-truth hidden properties, opened by the ``hidden`` grant."""

    index: int
    weight_g: float
    stiffness: float
    fill: float = Field(0.0, description="hidden fill fraction of a closed container (see SceneObject.fill)")


class GroundTruth(Record):
    """The ground truth of one scene's task, kept in a private file for withheld splits."""

    scene_id: str
    family: str
    template_id: str
    program: list[ProgramNode]
    answer: list[float] = Field(description="query answer: grams for weight queries, in object order")
    goal: str = Field(description="final action: pick_up, move_to[left|right] or stack; empty for queries")
    target: list[int] = Field(description="goal objects (for stack, top first)")
    hidden: list[HiddenProperties] = Field(default_factory=list, description="every object's weight and stiffness")


class Scene(Record):
    """One generated scene: the settled initial state, its camera and its rendered observation."""

    scene_id: str
    index: int
    dataset: str
    split: str
    seed: int
    attempts: int = Field(description="placement attempts needed (1 = first sample accepted)")
    objects: list[SceneObject]
    camera: Camera
    directions: Directions
    relationships: Relationships
    table_mask: RLEMask
    robot_mask: RLEMask
    image: Image
    depth: Image = Field(description="16-bit PNG, depth along the optical axis in millimetres (0 = no hit)")
    instruction: str = Field("", description="the natural-language task ('' for a scene generated without one)")
    family: str = Field("", description="task family (Table I of the CLIER paper), e.g. 'stack_weight'")
    template_id: str = Field("", description="'<family>#<text variant>'")
    program: list[ProgramNode] = Field(default_factory=list, description="ground-truth program with every node's output (empty if withheld)")
    answer: list[float] = Field(default_factory=list, description="query answer (grams for weight queries); empty for actions or if withheld")
    goal: str = Field("", description="final action goal: pick_up, move_to[left|right], stack; empty for queries")
    target: list[int] = Field(default_factory=list, description="goal objects (stack: top first); empty for queries or if withheld")
    ground_truth_withheld: bool = Field(False, description="program/answer/goal/target are in the private file instead")
    instruction_resamples: int = Field(0, description="object sets rejected because the family could not be posed on them")


PRIMITIVES = ("move", "approach", "close_gripper", "open_gripper", "lift", "lower", "weigh", "squeeze")
FAILURE_REASONS = ("unreachable", "ungraspable", "hand_full", "nothing_held", "grasp_missed", "object_dropped",
                   "collision", "timeout", "bad_target")


class Action(Record):
    """A primitive action: ``target`` is an object index, or ``side`` a table part for ``move``."""

    primitive: Literal["START", "move", "approach", "close_gripper", "open_gripper", "lift", "lower", "weigh", "squeeze"]
    target: int = Field(-1, description="object index (-1: none)")
    side: str = Field("", description="'left' or 'right' for a move to a table part")

    def __str__(self) -> str:
        arg = self.side or (str(self.target) if self.target >= 0 else "")
        return f"{self.primitive}({arg})"


class PrimitiveResult(Record):
    """How a primitive ended: success, or a failure reason; a measurement for weigh/squeeze."""

    success: bool
    reason: str = Field("", description="failure reason: " + ", ".join(FAILURE_REASONS))
    measured: str = Field("", description="'weight' (grams) or 'stiffness' (N/m) when the primitive measured one")
    value: float | None = Field(None, description="the measurement")
    control_steps: int = Field(0, description="20 Hz control steps used")
    detail: str = Field("", description="a failure in words, e.g. 'no object 17: this scene has objects 0-3'")


class RobotState(Record):
    """Proprioception at a keyframe."""

    eef_position: Vec3 = Field(description="grip-site position, world frame (m)")
    eef_orientation: Quat = Field(description="grip-site orientation, wxyz")
    gripper_opening: float = Field(description="distance between the fingers (m, 0.08 = open)")
    gripper_closing: bool = Field(False, description="the fingers are commanded closed")
    arm_qpos: list[float] = Field(description="the 7 arm joint angles (rad)")


class ObjectState(Record):
    """One object at a keyframe: pose, box, heuristics and the hidden properties measured so far."""

    index: int
    position: Vec3
    orientation: Quat = Field(description="wxyz")
    aabb_min: Vec3
    aabb_max: Vec3
    in_gripper: bool = Field(description="touched by both fingers")
    approached: bool = Field(description="the open gripper is at a feasible grasp of it")
    raised: bool = Field(description="held and touching nothing but the gripper")
    gripper_over: bool = Field(description="the grip site is above its footprint")
    touching: list[int] = Field(default_factory=list, description="what it touches: object indices, -1 table, -2/-3 fingers, -4 arm")
    weight_g: float | None = Field(None, description="measured weight (g), None until weighed")
    stiffness: float | None = Field(None, description="measured stiffness (N/m), None until squeezed")


class Keyframe(Record):
    """One row of a demonstration: the action that just finished, its result, and the observation after it."""

    scene_id: str
    step: int = Field(description="0 = START, then one per primitive")
    action: Action
    result: PrimitiveResult
    robot: RobotState
    objects: list[ObjectState]
    image: Image
    depth: Image = Field(description="16-bit PNG depth in millimetres")
    masks: list[RLEMask] = Field(description="visible-pixel instance mask per object, in object order")
    table_mask: RLEMask | None = Field(None, description="visible table pixels (format 2.1; None without a camera)")
    robot_mask: RLEMask | None = Field(None, description="visible robot pixels (format 2.1; None without a camera)")
    sim_time: float = Field(description="simulated seconds since the episode start")


# ----------------------------------------------------------------------------------------------------
# Evaluation: what an agent sees and does, and what an episode's result records.

TRACKS = ("state", "vision")


class TargetEstimate(Record):
    """The vision track's target: the agent's estimate of an object, which the controller plans from."""

    position: Vec3 = Field(description="estimated object origin (bottom centre), world frame (m)")
    orientation: Quat = Field((1.0, 0.0, 0.0, 0.0), description="estimated orientation, wxyz")
    size: Vec3 = Field(description="estimated extent along the object's own x, y, z axes (m)")
    category: str = Field(description="category noun as in the catalog, e.g. 'mug'")


class AgentAction(Record):
    """What an agent returns from ``act``: a primitive with its target, an answer, done, or give up."""

    kind: Literal["primitive", "answer", "done", "give_up"]
    primitive: str = Field("", description="one of PRIMITIVES when kind = primitive")
    target: int = Field(-1, description="object index (state track)")
    side: str = Field("", description="'left' or 'right' for a move to a table part")
    estimate: TargetEstimate | None = Field(None, description="the target object as the agent sees it (vision track)")
    values: list[float] = Field(default_factory=list, description="the answer (grams for weight queries)")
    reason: str = Field("", description="give_up reason: program_error, recognition_error, output_error, scene_inconsistent")

    def __str__(self) -> str:
        if self.kind == "primitive":
            arg = self.side or (str(self.target) if self.target >= 0 else "")
            return f"{self.primitive}({arg}{'~' if self.estimate else ''})"
        return f"{self.kind}({', '.join(f'{v:g}' for v in self.values) or self.reason})"


class VisibleObject(Record):
    """What the state track tells an agent about an object up front: its visible attributes (no weight or
    stiffness)."""

    index: int
    name: str
    shape: str
    size: str
    material: str
    colour: str


class GrantedObject(VisibleObject):
    """An object's catalog attributes and initial pose, opened by the ``attributes`` grant."""

    stackable: bool
    stack_base: bool
    pickupable: bool
    position: Vec3 = Field(description="initial position, world frame (m)")
    bbox: Vec3 = Field((0.0, 0.0, 0.0), description="extent along the object's own x, y, z axes (m)")


class GrantedTruth(Record):
    """The ground truth the evaluator opened for a privileged agent (see ``shopvrb2.evaluator.grants``):
    only the parts of the opened grants are filled."""

    grants: list[str] = Field(default_factory=list, description="the grants opened for this run")
    program: list[ProgramNode] = Field(default_factory=list, description="program grant: the ground-truth program")
    family: str = Field("", description="program grant")
    goal: str = Field("", description="program grant")
    target: list[int] = Field(default_factory=list, description="program grant")
    objects: list[GrantedObject] = Field(default_factory=list, description="attributes grant")
    hidden: list[HiddenProperties] = Field(default_factory=list, description="hidden grant")


class EpisodeInfo(Record):
    """What ``Agent.reset`` receives: the instruction and the fixed facts of the episode (nothing else: no
    path, no simulator seed, no ground truth unless a grant opens it)."""

    scene_id: str
    dataset: str
    split: str
    index: int
    seed: int = Field(description="agent seed, for the agent's own randomness; unrelated to the simulator's")
    instruction: str
    track: Literal["state", "vision"]
    max_primitives: int
    camera: Camera
    objects: list[VisibleObject] = Field(default_factory=list, description="state track only")
    granted: GrantedTruth | None = Field(None, description="ground truth of the opened grants (None: no grant)")


class Observation(Record):
    """What ``Agent.act`` receives after each primitive (step 0: the initial keyframe).

    The state track fills ``objects`` (the scene graph: poses, boxes, heuristics, hidden properties once
    measured); the vision track fills ``rgb`` (PNG) and ``depth`` (16-bit PNG, millimetres) instead.
    """

    step: int
    track: Literal["state", "vision"]
    sim_time: float
    robot: RobotState
    last_action: AgentAction | None = None
    result: PrimitiveResult | None = Field(None, description="how the last primitive ended (its measurement, if any)")
    objects: list[ObjectState] = Field(default_factory=list)
    rgb: bytes = b""
    depth: bytes = b""
    granted_objects: list[ObjectState] = Field(default_factory=list, description="poses grant: the ground-truth "
                                               "object states (vision track; empty without the grant)")


class EpisodeResult(Record):
    """One evaluated episode: one row of ``results.parquet``. Deterministic: no wall-clock fields."""

    scene_id: str
    index: int
    split: str
    family: str
    track: str
    seed: int
    disturbance: str = Field("", description="'' or the disturbance applied: push, drop, scale_bias")
    code: str = Field(description="exit code (shopvrb2.evaluator.codes.ExitCode)")
    success: bool
    detail: str = Field("", description="what ended it, in words (the failing primitive, the exception, ...)")
    primitives: int = Field(description="primitives executed")
    failed_primitives: int
    measurements: int = Field(description="weigh and squeeze primitives that returned a value")
    answer: list[float] = Field(default_factory=list)
    sim_seconds: float
    oracle_primitives: int = Field(-1, description="primitives in the scene's oracle demonstration (-1: unknown)")
    oracle_measurements: int = Field(-1)
    digest: str = Field(description="sha256 over the simulator state after every step")


class ActionLogEntry(Record):
    """One agent action of an episode, as a submission logs it for replay (``actions.parquet``)."""

    scene_id: str
    step: int
    action: AgentAction
    digest: str = Field(description="running sha256 of the simulator states after this step")


class SubmissionMetadata(Record):
    """``metadata.json`` of an evaluation run / leaderboard submission."""

    agent: str = Field(description="the agent as named on the command line")
    agent_version: str = ""
    track: str
    commit: str = Field("", description="the agent's code commit, as the submitter gives it")
    shopvrb2_version: str
    dataset: str
    dataset_fingerprint: str = Field(description="sha256 over the dataset's manifest: which scenes were run")
    split: str
    seed: int = Field(description="evaluation seed (sensor noise, disturbances)")
    disturb: bool = False
    max_primitives: int
    episodes: int
    name: str = Field("", description="the entry's name on the leaderboard (default: the agent)")
    split_kind: str = Field("public", description="public, reproducible or challenge (from the manifest)")
    grants: list[str] = Field(default_factory=list, description="ground-truth grants opened (ranked only when empty)")
    partial: bool = Field(False, description="a filtered run (--episodes, --family, --scene): verifiable, never ranked")
    filters: dict[str, str] = Field(default_factory=dict, description="the filters of a partial run")
    weight_profile: str = Field("default", description="the hidden-weight profile of the dataset")
    protocol_version: str = Field("", description="benchmark protocol version the run followed")
    mujoco_version: str = ""
    sandbox: str = Field("", description="how the agent process was confined: landlock, none (why), hosted, inline")


# ----------------------------------------------------------------------------------------------------
# Schema derivation: record class → pyarrow schema and Hugging Face features.

_ARROW_SCALARS: dict[type, pa.DataType] = {
    int: pa.int64(),
    float: pa.float64(),
    str: pa.string(),
    bool: pa.bool_(),
    bytes: pa.binary(),
}
_HF_DTYPES = {int: "int64", float: "float64", str: "string", bool: "bool", bytes: "binary"}


def _strip(annotation):
    """Return (base type, is_image) for an annotation, unwrapping ``Annotated`` and ``X | None`` (every
    Arrow field is nullable)."""
    is_image = False
    if get_origin(annotation) is Annotated:
        base, *meta = get_args(annotation)
        is_image = any(isinstance(m, ImageMarker) for m in meta)
        annotation = base
    if get_origin(annotation) in (Union, UnionType):
        members = [a for a in get_args(annotation) if a is not type(None)]
        if len(members) == 1:
            annotation = members[0]
    return annotation, is_image


def _element(annotation):
    """The element annotation of a list or homogeneous tuple annotation, else None."""
    origin = get_origin(annotation)
    if origin in (list, tuple):
        args = [a for a in get_args(annotation) if a is not Ellipsis]
        return args[0]
    return None


def _arrow_type(annotation) -> pa.DataType:
    annotation, _ = _strip(annotation)
    element = _element(annotation)
    if element is not None:
        return pa.list_(_arrow_type(element))
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return pa.struct([pa.field(n, _arrow_type(f.annotation)) for n, f in annotation.model_fields.items()])
    if get_origin(annotation) is Literal:
        return pa.string()
    return _ARROW_SCALARS[annotation]


def arrow_schema(record: type[Record], metadata: dict[bytes, bytes] | None = None) -> pa.Schema:
    """The pyarrow schema of a record class (one column per field, nested records as structs)."""
    # nullable, as datasets expects: it keeps the metadata features only where the Arrow fields match exactly
    fields = [pa.field(n, _arrow_type(f.annotation)) for n, f in record.model_fields.items()]
    return pa.schema(fields, metadata=metadata)


def _hf_feature(annotation):
    annotation, is_image = _strip(annotation)
    if is_image:
        return {"_type": "Image"}
    element = _element(annotation)
    if element is not None:
        return [_hf_feature(element)]  # the list form every ``datasets`` version reads
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return {n: _hf_feature(f.annotation) for n, f in annotation.model_fields.items()}
    if get_origin(annotation) is Literal:
        return {"dtype": "string", "_type": "Value"}
    return {"dtype": _HF_DTYPES[annotation], "_type": "Value"}


def hf_features(record: type[Record]) -> dict:
    """The Hugging Face ``datasets`` features dictionary of a record class (images as ``Image``)."""
    # pydantic moves ``Annotated`` metadata of a field into ``FieldInfo.metadata``
    return {n: {"_type": "Image"} if any(isinstance(m, ImageMarker) for m in f.metadata) else _hf_feature(f.annotation)
            for n, f in record.model_fields.items()}


def field_table(record: type[Record], prefix: str = "") -> list[tuple[str, str, str]]:
    """(column path, arrow type, description) rows for the docs, nested records flattened with dots."""
    rows = []
    for name, info in record.model_fields.items():
        annotation, _ = _strip(info.annotation)
        element = _element(annotation)
        inner = element if element is not None else annotation
        inner, _ = _strip(inner)
        path = f"{prefix}{name}" + ("[]" if element is not None else "")
        rows.append((path, str(_arrow_type(info.annotation)) if not _is_record(inner) else "struct", info.description or ""))
        if _is_record(inner) and inner is not EncodedImage:
            rows.extend(field_table(inner, prefix=path + "."))
    return rows


def _is_record(annotation) -> bool:
    return isinstance(annotation, type) and issubclass(annotation, BaseModel)
