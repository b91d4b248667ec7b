"""Stage a scene's objects into a pooled :class:`~shopvrb2.world.assembly.World` and read their state back.

Staging changes only runtime model fields (contact filters, geom groups, materials, mass) and the state in
``MjData``; it never recompiles. Parked bodies float out of view with gravity compensation and no contacts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from shopvrb2.catalog import MATERIALS
from shopvrb2.catalog.hidden import SHELL_FACTOR, WEIGHT_FACTORS
from shopvrb2.records import Scene
from shopvrb2.world.assembly import HIDDEN_GROUP, VISUAL_GROUP, World, yaw_quat

CONTACT_SOLIMP = (0.95, 0.95, 0.001, 0.5, 2.0)  # constant impedance: a linear contact spring
CONTACT_DAMPING_RATIO = 1.0
MAX_CONTACT_K = 2.5e4  # 1/s²: the stiffest contact spring, K·dt² ≈ 0.28 at the 3.3 ms step (a 57 g glass at 4e4 chattered in a bowl)
#: MuJoCo's translational inverse weight (``body_invweight0``, 1/kg) of a finger pad's body, which its
#: contacts' regularisation uses (0.331–0.332 at the Panda's qpos0; tests/sim check it against the model)
FINGER_INVERSE_WEIGHT = 0.332


@dataclass(frozen=True)
class StagedObject:
    """What a scene asks of one pooled body: its appearance, its mass and its initial pose."""

    slot: int
    material: str
    colour: str
    mass: float  # kg
    position: tuple[float, float, float]
    yaw: float  # radians about +z
    orientation: tuple[float, float, float, float] | None = None  # wxyz; overrides ``yaw`` (a settled pose)
    stiffness: float | None = None  # N/m; None = the material's nominal stiffness
    fill: float = 0.0  # a closed container's hidden fill: moves the centre of mass down (catalog/hidden.py)


def _set_active(world: World, slot_index: int, active: bool) -> None:
    model, slot = world.model, world.slots[slot_index]
    model.body_gravcomp[slot.body] = 0.0 if active else 1.0
    model.geom_contype[slot.collision_geoms] = 1 if active else 0
    model.geom_conaffinity[slot.collision_geoms] = 1 if active else 0
    # MuJoCo's broad phase filters on the per-body union of the geoms' bits as well
    model.body_contype[slot.body] = model.body_conaffinity[slot.body] = 1 if active else 0
    model.geom_group[slot.visual_geoms] = VISUAL_GROUP if active else HIDDEN_GROUP


def stage(world: World, data: mujoco.MjData, objects: list[StagedObject]) -> None:
    """Reset ``data`` to a clean state with ``objects`` placed, the rest parked and the robot at home."""
    model = world.model
    wanted = [o.slot for o in objects]
    for slot_index in set(world.active) - set(wanted):
        _set_active(world, slot_index, False)
    mujoco.mj_resetData(model, data)  # qpos0 puts every pooled body at its parking spot (its compiled position)
    for obj in objects:
        slot = world.slots[obj.slot]
        _set_active(world, obj.slot, True)
        if len(slot.visual_geoms):  # a physics-only world has neither visual geoms nor materials
            model.geom_matid[slot.visual_geoms[slot.tinted]] = world.materials[(obj.material, obj.colour)]
        model.geom_friction[slot.collision_geoms, 0] = MATERIALS[obj.material].friction
        model.geom_solref[slot.collision_geoms] = contact_solref(obj.stiffness or MATERIALS[obj.material].stiffness, obj.mass)
        model.geom_solimp[slot.collision_geoms] = CONTACT_SOLIMP
        model.body_mass[slot.body] = obj.mass
        # the inverse weights mj_setConst would give at this mass (MuJoCo regularises contacts with them)
        model.body_invweight0[slot.body] = slot.base_invweight * (slot.base_mass / obj.mass)
        model.body_subtreemass[slot.body] = obj.mass
        com, inertia, iquat = _mass_distribution(world, slot, obj)
        model.body_ipos[slot.body], model.body_inertia[slot.body], model.body_iquat[slot.body] = com, inertia, iquat
        data.qpos[slot.qpos : slot.qpos + 3] = obj.position
        data.qpos[slot.qpos + 3 : slot.qpos + 7] = obj.orientation if obj.orientation else yaw_quat(obj.yaw)
    world.active = wanted
    model.geom_solimp[world.robot_geoms] = CONTACT_SOLIMP  # so a finger contact takes the object's spring unmixed
    data.qpos[world.arm_qpos] = world.home_arm
    data.qpos[world.gripper_qpos] = world.gripper_open
    data.ctrl[world.gripper_actuators] = world.gripper_open
    mujoco.mj_forward(model, data)
    hold_robot(world, data)


def _mass_distribution(world: World, slot, obj: StagedObject):
    """Centre of mass, principal inertia and inertia frame of a staged body (a container's fill included)."""
    from shopvrb2.catalog.hidden import mass_properties

    if slot.base_com is None:
        return np.zeros(3), slot.base_inertia * (obj.mass / slot.base_mass), np.array([1.0, 0.0, 0.0, 0.0])
    shell = 0.0
    if obj.fill > 0.0:  # the shell is the empty container: mass at fill 0
        lo, hi = WEIGHT_FACTORS["contents"]
        shell = obj.mass * SHELL_FACTOR / (lo + (hi - lo) * obj.fill)
    return mass_properties(obj.mass, obj.fill, shell, slot.base_mass, slot.base_com, slot.base_inertia,
                           slot.base_iquat, slot.extents, slot.round_body)


def stage_scene(world: World, data: mujoco.MjData, scene: Scene) -> list[int]:
    """Stage a scene record at its settled poses (the start of every episode on it); returns the slot of
    each object, in object order. The k-th copy of a variant in the scene takes the variant's k-th slot."""
    used: dict[tuple[str, str], int] = {}
    slots = []
    for obj in scene.objects:
        key = (obj.model, obj.size)
        slots.append(world.slots_by_variant[key][used.get(key, 0)])
        used[key] = used.get(key, 0) + 1
    stage(world, data, [
        StagedObject(slot, o.material, o.colour, o.weight_g / 1000.0, tuple(o.position), 0.0, tuple(o.orientation),
                     o.stiffness, o.fill) for slot, o in zip(slots, scene.objects, strict=True)])
    return slots


def contact_solref(stiffness: float, mass: float) -> tuple[float, float]:
    """MuJoCo ``solref`` in direct form (−k, −b) under which a finger pressing the object meets a contact
    spring of ``applied_stiffness(stiffness, mass)`` N/m (critically damped).

    MuJoCo's soft constraints are regularised by an approximation of the contact's inverse mass,
    Â = ``body_invweight0`` of the two bodies (the pad's ``FINGER_INVERSE_WEIGHT`` plus 1/mass, as
    :func:`stage` sets it): R = (1−d)/d·Â with the impedance d (constant, ``CONTACT_SOLIMP``), and the
    reference acceleration is −(k/d²)·d·depth. At rest a contact row's force is aref/R, so the contact
    pushes back with k/((1−d)·Â) per metre of penetration, whatever the configuration: k = K·(1−d)·Â.
    """
    d = CONTACT_SOLIMP[0]
    k = applied_stiffness(stiffness, mass) * (1.0 - d) * (FINGER_INVERSE_WEIGHT + 1.0 / mass)
    return -k, -2.0 * math.sqrt(k) * CONTACT_DAMPING_RATIO


def applied_stiffness(stiffness: float, mass: float) -> float:
    """The finger-contact spring (N/m) the simulator applies for ``stiffness`` on a ``mass`` kg object:
    the same, unless the spring would exceed ``MAX_CONTACT_K`` (light, stiff objects), where it is capped."""
    d = CONTACT_SOLIMP[0]
    return min(stiffness, MAX_CONTACT_K / ((1.0 - d) * (FINGER_INVERSE_WEIGHT + 1.0 / mass)))


def hold_robot(world: World, data: mujoco.MjData) -> None:
    """Hold the arm still where it is by commanding its gravity and Coriolis torques (qvel is zero at rest)."""
    data.ctrl[world.arm_actuators] = data.qfrc_bias[world.arm_dofs]


def settle(world: World, data: mujoco.MjData, max_seconds: float, rest_speed: float = 0.005,
           check_every: int = 25) -> bool:
    """Step until every staged object moves slower than ``rest_speed`` (m/s, checked every ``check_every``
    steps after the first check) or ``max_seconds`` pass; the arm holds its pose. Returns whether all rest."""
    budget = max(1, round(max_seconds / world.model.opt.timestep))
    steps = 0
    while steps < budget:
        n = min(2 * check_every if steps == 0 else check_every, budget - steps)
        mujoco.mj_step(world.model, data, nstep=n)
        steps += n
        if all(object_speed(world, data, s) < rest_speed for s in world.active):
            return True
    return False


def object_pose(world: World, data: mujoco.MjData, slot_index: int) -> tuple[np.ndarray, np.ndarray]:
    """(position, wxyz quaternion) of a pooled body's origin."""
    slot = world.slots[slot_index]
    return data.qpos[slot.qpos : slot.qpos + 3].copy(), data.qpos[slot.qpos + 3 : slot.qpos + 7].copy()


def object_speed(world: World, data: mujoco.MjData, slot_index: int) -> float:
    """Linear speed (m/s) of a pooled body."""
    slot = world.slots[slot_index]
    return float(np.linalg.norm(data.qvel[slot.qvel : slot.qvel + 3]))


def world_yaw(world: World, data: mujoco.MjData, slot_index: int) -> float:
    """A pooled body's heading about the vertical (rad)."""
    rot = data.xmat[world.slots[slot_index].body].reshape(3, 3)
    return math.atan2(rot[1, 0], rot[0, 0])


def world_outline(world: World, data: mujoco.MjData, slot_index: int) -> np.ndarray:
    """The xy points of a pooled body's geometry in the world (its support outline is their convex hull)."""
    slot = world.slots[slot_index]
    rot = data.xmat[slot.body].reshape(3, 3)
    return (slot.vertices @ rot[:2].T) + data.xpos[slot.body][:2]


def world_aabb(world: World, data: mujoco.MjData, slot_index: int) -> tuple[np.ndarray, np.ndarray]:
    """World-frame axis-aligned bounding box of a pooled body's visual geometry."""
    slot = world.slots[slot_index]
    rot = data.xmat[slot.body].reshape(3, 3)
    # the body frame origin is the object origin (free joint at the body frame)
    points = slot.vertices @ rot.T + data.xpos[slot.body]
    return points.min(axis=0), points.max(axis=0)
