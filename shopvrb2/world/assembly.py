"""World assembly: robosuite's Panda, gripper and table arena plus catalog objects, compiled into worlds.

This is the only module that edits MJCF. A :class:`World` holds one compiled ``mujoco.MjModel`` and its index
tables. The *pooled* world (:func:`build_world`, once per process) holds every (object, size) variant of an
object set ``copies`` times as a free body: a scene *stages* the bodies it needs
(:mod:`shopvrb2.world.staging`) and parks the rest out of sight without contacts, so one model and one render
context serve every scene in a process. A *scene* world (:func:`build_scene_world`) holds one episode's
objects only and no visual geometry: episodes step it, at about half the cost per step.

Frames: the world origin is the robot base, the table top is z = 0, the camera looks from +x towards the
robot, so "left" is y < 0 and "right" is y > 0 in the image.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from functools import cache, lru_cache

import mujoco
import numpy as np

from shopvrb2.catalog import COLOURS, MATERIALS, ObjectSet, get_object_set
from shopvrb2.catalog.shapes import GraspGeometry, ShapeModel

TABLE_HEIGHT = 0.8  # robosuite's table top height, removed by shifting the whole arena down
TABLE_SIZE = (0.9, 1.0, 0.05)  # x, y, thickness; the robot stands on the table, as the real Panda does
TABLE_CENTER_X = 0.35
VISUAL_GROUP, COLLISION_GROUP, HIDDEN_GROUP = 1, 0, 5  # robosuite counts only group 0 for inertia
BACKDROP_GROUP = 2  # the floor and walls: drawn in RGB-D, left out of the segmentation pass (never in front of an object)
DEFAULT_COPIES = 2
# 300 Hz (3.3 ms) steps an episode in 0.6 of the 500 Hz steps at the same success (docs/performance.md);
# at 200 Hz the stiffest finger contacts lose their grasps
PHYSICS_HZ = 300
#: Arm joint angles at rest: the gripper points down 0.43 m above the table at x = 0.37 (MuBlE: link7 ≈ 0.44 m up).
HOME_ARM = (0.0, -0.6, 0.0, -2.4, 0.0, 1.8, 0.785)


@dataclass(frozen=True)
class CameraPose:
    """The scene camera: position and look-at point in the world frame, vertical field of view."""

    position: tuple[float, float, float] = (1.30, 0.0, 0.62)
    target: tuple[float, float, float] = (0.45, 0.0, 0.0)
    fovy_deg: float = 45.0


@dataclass
class Slot:
    """One pooled rigid body: a copy of one (object, size) variant and the model indices that drive it."""

    key: str
    size: str
    body: int
    qpos: int  # address of the free joint's 7 qpos
    qvel: int
    visual_geoms: np.ndarray
    tinted: np.ndarray  # bool per visual geom: wears the object's sampled appearance
    collision_geoms: np.ndarray
    base_mass: float
    base_inertia: np.ndarray
    vertices: np.ndarray  # local visual vertices, for world bounding boxes
    extents: tuple[float, float, float]  # local bounding box (x, y, z), origin at the bottom centre
    grasp: GraspGeometry | None  # how the hand can hold it (None: not graspable)
    base_com: np.ndarray | None = None  # compiled centre of mass (body frame)
    base_iquat: np.ndarray | None = None  # compiled inertia frame (wxyz)
    round_body: bool = False  # a cylinder: a container's fill is a cylinder too
    base_invweight: np.ndarray | None = None  # compiled body_invweight0 (translational, rotational) at base_mass


@dataclass
class World:
    """A compiled world and the index tables that the stager, the renderer and the sim use."""

    object_set: ObjectSet
    model: mujoco.MjModel
    slots: list[Slot]
    slots_by_variant: dict[tuple[str, str], list[int]]
    materials: dict[tuple[str, str], int]  # (material, colour) → material id; empty in a physics-only world
    camera: int
    camera_pose: CameraPose
    robot_geoms: np.ndarray
    table_geoms: np.ndarray
    arm_qpos: np.ndarray
    arm_dofs: np.ndarray
    arm_actuators: np.ndarray
    gripper_qpos: np.ndarray
    gripper_actuators: np.ndarray
    home_arm: np.ndarray
    gripper_open: np.ndarray
    geom_instance: np.ndarray = field(repr=False)  # geom id → slot index, -1 table/robot/other
    active: list[int] = field(default_factory=list)  # slots staged by the last scene

    def new_data(self) -> mujoco.MjData:
        return mujoco.MjData(self.model)


def _look_at_quat(position, target) -> tuple[float, float, float, float]:
    """wxyz quaternion of a MuJoCo camera (looking along -z, +y up) at ``position`` facing ``target``."""
    forward = np.asarray(target, float) - np.asarray(position, float)
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    rot = np.stack([right, up, -forward], axis=1)  # columns: camera x, y, z in world
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, rot.flatten())
    return tuple(float(q) for q in quat)


FINGER_BIT = 2  # contact bit of the finger meshes: the table has it, objects do not
PAD_CROWN = 0.012  # m: radius of the finger pads' faces along the finger
#: m: ... and across it, well under the smallest rim's inner radius (26 mm): a pad meets one of the wall's
#: flat segments, not two or three in parallel (a flat 16 mm pad read a small mug's spring 2x; at 14 mm a
#: soft narrow glass's neighbouring segments still took some of the squeeze, +15 %).
PAD_CROWN_ACROSS = 0.012
MIN_PAD_HALF_THICKNESS = 0.0005  # m: the crowned faces' corners keep this much of the pad
# m: the pads' torsional and rolling friction (condim 6). A pad meets a thin wall at one point, so the two
# pads make an axis along the rim and the weight's couple turns the object about it; only rolling friction
# resists that (docs/challenge.md, "The held object's pose").
PAD_SPIN_ROLL_FRICTION = 0.1


def _robosuite_spec() -> mujoco.MjSpec:
    from robosuite.models.arenas import TableArena
    from robosuite.models.grippers import PandaGripper
    from robosuite.models.robots import Panda
    from robosuite.models.tasks import ManipulationTask

    robot = Panda()
    robot.add_gripper(PandaGripper())
    robot.set_base_xpos((0.0, 0.0, TABLE_HEIGHT))
    arena = TableArena(table_full_size=TABLE_SIZE, table_offset=(TABLE_CENTER_X, 0.0, TABLE_HEIGHT))
    xml = ManipulationTask(mujoco_arena=arena, mujoco_robots=[robot], mujoco_objects=[]).get_xml()
    spec = mujoco.MjSpec.from_string(xml)
    for material in spec.materials:
        if material.name == "table_ceramic":  # a darker table top than robosuite's white, so white objects stand out
            material.rgba = [0.62, 0.58, 0.54, 1.0]
    root = spec.worldbody
    for element in [*root.bodies, *root.geoms, *root.lights, *root.cameras, *root.sites]:
        element.pos = [element.pos[0], element.pos[1], element.pos[2] - TABLE_HEIGHT]
    _fingertip_contacts(spec)
    return spec


def _fingertip_contacts(spec: mujoco.MjSpec) -> None:
    """The fingers touch objects only through their pads, each pad a convex mesh: one contact per pad and
    object geom (a box pad met a box wall in up to 4, and the finger's own mesh touched beside the pad),
    so a squeeze closes against exactly the object's contact spring (docs/robot.md). The pad's faces are
    crowned along the finger (radius ``PAD_CROWN``), so on a sloping wall both pads touch near their
    middle, not at opposite edges (a couple that tilted the vessel), and across it (``PAD_CROWN_ACROSS``),
    so on a narrow rim a pad presses one wall segment; they resist rolling and spinning
    (``PAD_SPIN_ROLL_FRICTION``). The finger meshes still collide with the table (bit 2 of its contype)."""
    for geom in spec.geoms:
        if geom.name.endswith("_pad_collision"):
            hx, hy, hz = geom.size
            vertices = []
            for z in np.linspace(-hz, hz, 9):
                for x in np.linspace(-hx, hx, 9):
                    sag = PAD_CROWN - math.sqrt(PAD_CROWN**2 - z * z) + PAD_CROWN_ACROSS - math.sqrt(PAD_CROWN_ACROSS**2 - x * x)
                    y = max(hy - sag, MIN_PAD_HALF_THICKNESS)
                    vertices += [(x, sy * y, z) for sy in (-1, 1)]
            spec.add_mesh(name=f"{geom.name}_mesh", uservert=[c for v in vertices for c in v])
            geom.type, geom.meshname = mujoco.mjtGeom.mjGEOM_MESH, f"{geom.name}_mesh"
            geom.condim = 6
            geom.friction = [geom.friction[0], PAD_SPIN_ROLL_FRICTION, PAD_SPIN_ROLL_FRICTION]
        elif geom.name.startswith("gripper0_finger") and geom.name.endswith("_collision"):
            geom.conaffinity = FINGER_BIT
        elif geom.name == "table_collision":
            geom.contype = geom.contype | FINGER_BIT


def _simplify_robot_visuals(spec: mujoco.MjSpec, keep: float) -> None:
    """Decimate the Panda's visual meshes to ``keep`` of their triangles (collision meshes are untouched).

    The Panda's 322k visual vertices cost about 20 ms of every software-rasterised frame and most of the
    render-context upload; at keep = 0.2 the arm looks the same at 640x480 (docs/performance.md).
    """
    import fast_simplification
    import trimesh

    visual = {g.meshname for g in spec.geoms if g.group == VISUAL_GROUP and g.type == mujoco.mjtGeom.mjGEOM_MESH}
    for mesh in spec.meshes:
        if mesh.name not in visual or not mesh.file.startswith("/"):
            continue
        loaded = trimesh.load(mesh.file, force="mesh")
        loaded.merge_vertices(merge_tex=True, merge_norm=True)  # OBJ seams split vertices; decimation needs them joined
        if len(loaded.faces) < 400:
            continue
        vertices, faces = fast_simplification.simplify(np.asarray(loaded.vertices, np.float32),
                                                       np.asarray(loaded.faces, np.int32), target_reduction=1.0 - keep)
        mesh.file = ""
        mesh.uservert = np.asarray(vertices, np.float64).flatten().tolist()
        mesh.userface = np.asarray(faces, np.int32).flatten().tolist()


def _add_materials(spec: mujoco.MjSpec) -> None:
    for material in MATERIALS.values():
        for colour, (r, g, b) in COLOURS.items():
            spec.add_material(
                name=f"mat_{material.name}_{colour}",
                rgba=[r / 255, g / 255, b / 255, material.alpha],
                specular=material.specular,
                shininess=material.shininess,
                reflectance=material.reflectance,
            )


def _add_variant_body(spec: mujoco.MjSpec, name: str, variant: str, shape: ShapeModel, friction: float, park,
                      meshes: set[str]) -> None:
    """Add one pooled copy of a variant; its mesh assets are shared by all copies (``meshes`` = names added)."""
    body = spec.worldbody.add_body(name=name, pos=list(park), gravcomp=1.0)
    body.add_freejoint(name=f"{name}_joint")
    for i, part in enumerate(shape.visual):
        mesh_name = f"{variant}_vis{i}"
        if mesh_name not in meshes:
            spec.add_mesh(name=mesh_name, uservert=part.vertices.flatten().tolist(), userface=part.faces.flatten().tolist())
            meshes.add(mesh_name)
        material = f"mat_{part.tint.material}_{part.tint.colour}" if part.tint else "mat_plastic_white"
        body.add_geom(name=f"{name}_visual{i}_{'tint' if part.tint else 'body'}", type=mujoco.mjtGeom.mjGEOM_MESH,
                      meshname=mesh_name, material=material, group=HIDDEN_GROUP, contype=0, conaffinity=0, density=0)
    for i, part in enumerate(shape.collision):
        geom = body.add_geom(name=f"{name}_col{i}", group=COLLISION_GROUP, pos=list(part.pos), quat=list(part.quat),
                             contype=0, conaffinity=0, condim=4, friction=[friction, 0.005, 0.0001], density=1000)
        if part.kind == "mesh":
            mesh_name = f"{variant}_{part.mesh_key}"
            if mesh_name not in meshes:
                spec.add_mesh(name=mesh_name, uservert=part.vertices.flatten().tolist())
                meshes.add(mesh_name)
            geom.type, geom.meshname = mujoco.mjtGeom.mjGEOM_MESH, mesh_name
        else:
            geom.type = mujoco.mjtGeom.mjGEOM_BOX if part.kind == "box" else mujoco.mjtGeom.mjGEOM_CYLINDER
            geom.size = list(part.size) + [0.0] * (3 - len(part.size))


def _geoms_of_body(model: mujoco.MjModel, body: int) -> np.ndarray:
    return np.flatnonzero(model.geom_bodyid == body)


@cache
def _shape(dataset: str, key: str, size: str) -> ShapeModel:
    object_set = get_object_set(dataset)
    return object_set.shape_of(object_set.by_key[key], size)


def _finish_spec(spec: mujoco.MjSpec, width: int, height: int, msaa: int, camera_pose: CameraPose,
                 materials: bool = True) -> None:
    """The physics step, offscreen buffer, the object materials (unless not ``materials``: a world that is
    never rendered), the scene camera and the key light."""
    spec.option.timestep = 1.0 / PHYSICS_HZ
    spec.visual.global_.offwidth = max(width, 640)
    spec.visual.global_.offheight = max(height, 480)
    spec.visual.quality.offsamples = msaa
    spec.visual.map.znear = 0.01
    spec.visual.map.zfar = 20.0
    if materials:
        _add_materials(spec)
    spec.worldbody.add_camera(name="scene", pos=list(camera_pose.position),
                              quat=list(_look_at_quat(camera_pose.position, camera_pose.target)),
                              fovy=camera_pose.fovy_deg)
    spec.worldbody.add_light(name="key", pos=[1.6, -1.2, 2.2], dir=[-0.55, 0.45, -0.7], diffuse=[0.45] * 3,
                             specular=[0.3] * 3, castshadow=False)


def _add_bodies(spec: mujoco.MjSpec, object_set: ObjectSet, variants, *, visuals: bool) -> list:
    """One free body per (object, size) in ``variants``, in order, parked apart; returns the naming records
    that :func:`_index_world` reads."""
    names, meshes = [], set()
    for spec_obj, size in variants:
        shape = _shape(object_set.dataset, spec_obj.key, size)
        i = len(names)
        park = np.array([-4.0 - 0.6 * (i % 12), -4.0 - 0.6 * (i // 12), 3.0])
        name = f"pool{i:03d}_{spec_obj.key}_{size.replace('-', '_')}"
        variant = f"{spec_obj.key}_{size.replace('-', '_')}"
        _add_variant_body(spec, name, variant, shape if visuals else replace(shape, visual=[]),
                          MATERIALS[spec_obj.material].friction, park, meshes)
        names.append((spec_obj, size, shape, name))
    return names


@lru_cache(maxsize=4)
def build_world(dataset: str = "shop-vrb2", copies: int = DEFAULT_COPIES, width: int = 640, height: int = 480,
                msaa: int = 0, camera_pose: CameraPose = CameraPose(), robot_detail: float = 0.1) -> World:
    """Build (once per process and settings) the pooled world of an object set: the one that scenes are
    generated and rendered in.

    Args:
        dataset: registered object set name.
        copies: bodies per (object, size) variant, the most copies of one variant a scene may hold.
        width, height: the largest image the renderer will be asked for (sets the offscreen buffer).
        msaa: offscreen multisampling (0 is about 2x faster on a software rasteriser).
        camera_pose: the scene camera.
        robot_detail: share of the Panda's visual triangles kept (1.0 = robosuite's full meshes).
    """
    object_set = get_object_set(dataset)
    spec = _robosuite_spec()
    if robot_detail < 1.0:
        _simplify_robot_visuals(spec, robot_detail)
    for geom in spec.worldbody.geoms:
        if geom.group == VISUAL_GROUP:
            geom.group = BACKDROP_GROUP
    _finish_spec(spec, width, height, msaa, camera_pose)
    variants = [variant for variant in object_set.variants() for _ in range(copies)]
    names = _add_bodies(spec, object_set, variants, visuals=True)
    return _index_world(object_set, spec.compile(), names, camera_pose)


@lru_cache(maxsize=1)
def _physics_robot_spec() -> mujoco.MjSpec:
    """robosuite's Panda and table without any visual geometry, materials or textures (compiles in about
    3 ms; decoding the arena's textures alone took 14)."""
    spec = _robosuite_spec()
    for geom in [g for g in spec.geoms if g.group == VISUAL_GROUP]:
        spec.delete(geom)
    for geom in spec.geoms:
        geom.material = ""
    for element in [*spec.materials, *spec.textures]:
        spec.delete(element)
    used = {g.meshname for g in spec.geoms}
    for mesh in [m for m in spec.meshes if m.name not in used]:
        spec.delete(mesh)
    return spec


@lru_cache(maxsize=8)
def build_scene_world(dataset: str, variants: tuple[tuple[str, str], ...]) -> World:
    """A physics-only world holding exactly ``variants`` ((object key, size), in scene order) beside the
    robot: no visual geometry, no parked bodies, so each ``mj_step`` costs about half as much as in the
    pooled world (docs/performance.md). Compiles in about 6 ms; render its states in the pooled world
    (:meth:`shopvrb2.sim.simulation.Simulation.render_data`)."""
    object_set = get_object_set(dataset)
    spec = _physics_robot_spec().copy()
    _finish_spec(spec, 640, 480, 0, CameraPose(), materials=False)
    names = _add_bodies(spec, object_set, [(object_set.by_key[key], size) for key, size in variants], visuals=False)
    return _index_world(object_set, spec.compile(), names, CameraPose())


def _index_world(object_set, model, names, camera_pose) -> World:
    slots, by_variant = [], {}
    geom_instance = np.full(model.ngeom, -1, dtype=np.int32)
    for i, (spec_obj, size, shape, name) in enumerate(names):
        body = model.body(name).id
        joint = model.body_jntadr[body]
        geoms = _geoms_of_body(model, body)
        visual = np.array([g for g in geoms if model.geom_group[g] == HIDDEN_GROUP], dtype=np.int64)
        collision = np.array([g for g in geoms if model.geom_group[g] == COLLISION_GROUP], dtype=np.int64)
        tinted = np.array([model.geom(g).name.endswith("_body") for g in visual], dtype=bool)
        vertices = np.vstack([p.vertices for p in shape.visual])
        slots.append(Slot(spec_obj.key, size, body, int(model.jnt_qposadr[joint]), int(model.jnt_dofadr[joint]),
                          visual, tinted, collision, float(model.body_mass[body]), model.body_inertia[body].copy(),
                          vertices, shape.bbox, shape.grasp, model.body_ipos[body].copy(), model.body_iquat[body].copy(),
                          spec_obj.geometry["fn"] == "cylinder", model.body_invweight0[body].copy()))
        by_variant.setdefault((spec_obj.key, size), []).append(i)
        geom_instance[geoms] = i
    robot_bodies = [b for b in range(model.nbody) if model.body(b).name.startswith(("robot0_", "gripper0_"))]
    robot_geoms = np.flatnonzero(np.isin(model.geom_bodyid, robot_bodies))
    table = model.body("table").id
    table_geoms = _geoms_of_body(model, table)
    arm_joints = [model.joint(f"robot0_joint{k}").id for k in range(1, 8)]
    finger_joints = [model.joint(n).id for n in ("gripper0_finger_joint1", "gripper0_finger_joint2")]
    materials = {(m, c): model.material(f"mat_{m}_{c}").id for m in MATERIALS for c in COLOURS} if model.nmat else {}
    # finger 1 opens towards its upper limit, finger 2 towards its lower one
    gripper_open = np.array([model.jnt_range[finger_joints[0]][1], model.jnt_range[finger_joints[1]][0]])
    return World(
        object_set=object_set, model=model, slots=slots, slots_by_variant=by_variant, materials=materials,
        camera=model.camera("scene").id, camera_pose=camera_pose, robot_geoms=robot_geoms, table_geoms=table_geoms,
        arm_qpos=model.jnt_qposadr[arm_joints], arm_dofs=model.jnt_dofadr[arm_joints],
        arm_actuators=np.array([model.actuator(f"robot0_torq_j{k}").id for k in range(1, 8)]),
        gripper_qpos=model.jnt_qposadr[finger_joints],
        gripper_actuators=np.array([model.actuator(f"gripper0_gripper_finger_joint{k}").id for k in (1, 2)]),
        home_arm=np.array(HOME_ARM), gripper_open=gripper_open, geom_instance=geom_instance,
    )


def yaw_quat(yaw: float) -> np.ndarray:
    """wxyz quaternion of a rotation by ``yaw`` radians about +z."""
    return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])
