"""One scene under manipulation: the staged world, the robot, its sensors, and the ground-truth state.

:class:`Simulation` is the closed loop's physical half. ``reset(scene, seed)`` restores the episode's exact
initial state (the scene's settled poses, a clean ``MjData`` including the solver's warm start, fresh sensor
noise from the seed), :func:`shopvrb2.sim.primitives.execute` runs one primitive on it, and
:meth:`Simulation.object_states` / :meth:`Simulation.robot_state` give the keyframe state with the scene-graph
heuristics, all computed from contacts and poses of the simulator.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from shopvrb2.records import ObjectState, RobotState, Scene
from shopvrb2.sim.robot import PHYSICS_HZ, MotionLimits, Robot
from shopvrb2.sim.sensors import TARE_SECONDS, ScaleNoise, SqueezeSettings, WristScale
from shopvrb2.world.assembly import World, build_scene_world
from shopvrb2.world.staging import stage_scene, world_aabb, world_outline, world_yaw

TABLE, FINGER_1, FINGER_2, ROBOT, OTHER = -1, -2, -3, -4, -5
APPROACH_RADIUS = 0.015  # m: the grip site within this of a grasp point counts as "approached"
START_SETTLE_STEPS = 4  # control steps before the first keyframe, so every contact is established
DEFAULT_SCALE_NOISE, DEFAULT_SQUEEZE, DEFAULT_LIMITS = ScaleNoise(), SqueezeSettings(), MotionLimits()
RAISED_GAP = 0.02  # m between a raised object's bottom and what is under it


def support_height(boxes: list[tuple[np.ndarray, np.ndarray]], lo: np.ndarray, hi: np.ndarray) -> float:
    """The highest top, below ``lo``'s height, of the ``boxes`` under the xy box ``lo``..``hi`` (0: the table)."""
    tops = [0.0]
    for j_lo, j_hi in boxes:
        if np.all(j_lo[:2] < hi[:2]) and np.all(j_hi[:2] > lo[:2]) and j_hi[2] <= lo[2] + 0.005:
            tops.append(float(j_hi[2]))
    return max(tops)


@dataclass(frozen=True)
class PoseEstimate:
    """An agent's estimate of an object's pose and box, which ``move`` and ``approach`` plan from (vision track)."""

    position: np.ndarray
    yaw: float
    aabb_min: np.ndarray
    aabb_max: np.ndarray


class Simulation:
    """The physics of one episode at a time (reuse it across episodes).

    ``pool`` is the pooled world that scenes are generated and rendered in. Each episode steps a
    physics-only world compiled for its own objects (:func:`build_scene_world`, cached), which costs about
    half as much per ``mj_step``; :meth:`render_data` mirrors its state into the pooled world for the camera.
    """

    def __init__(self, world: World, *, scale_noise: ScaleNoise = DEFAULT_SCALE_NOISE,
                 squeeze: SqueezeSettings = DEFAULT_SQUEEZE, limits: MotionLimits = DEFAULT_LIMITS) -> None:
        self.pool, self.limits = world, limits
        self._use_world(world)
        self._render_data: mujoco.MjData | None = None
        self._render_active: list[int] | None = None
        self.render_slots: list[int] = []  # the pooled slot of each object, once rendered
        self.scale_noise, self.squeeze_settings = scale_noise, squeeze
        self.scene: Scene | None = None
        self.slots: list[int] = []
        self.measured: dict[str, dict[int, float]] = {"weight": {}, "stiffness": {}}
        self.rng = np.random.default_rng(0)
        self.scale = WristScale(scale_noise, self.rng)
        self.grasps: dict[int, object] = {}  # object index → the GraspPose of the last approach
        self.estimates: dict[int, PoseEstimate] = {}  # what move/approach plan from instead of the truth
        self.collided_headings: dict[int, list[float]] = {}  # per object, the avoid keys of grasps that collided or missed

    # -- episode ----------------------------------------------------------------------------------

    def _use_world(self, world: World) -> None:
        self.world, self.model = world, world.model
        self.data = world.new_data()
        self.robot = Robot(world, self.data, self.limits)
        self._owner = np.full(self.model.ngeom, OTHER, dtype=np.int64)

    def reset(self, scene: Scene, seed: int) -> None:
        """Stage ``scene`` at its settled poses with the robot at home; sensor noise comes from ``seed``."""
        world = build_scene_world(scene.dataset, tuple((o.model, o.size) for o in scene.objects))
        if world is not self.world:
            self._use_world(world)
        self.scene = scene
        self.render_slots = []
        self.slots = stage_scene(self.world, self.data, scene)
        self.robot.reset()
        owner = self._owner
        owner[:] = OTHER
        owner[self.world.robot_geoms] = ROBOT
        owner[self.robot.finger_geoms[0]] = FINGER_1
        owner[self.robot.finger_geoms[1]] = FINGER_2
        owner[self.world.table_geoms] = TABLE
        for i, slot in enumerate(self.slots):
            owner[self.world.slots[slot].collision_geoms] = i
        self.measured = {"weight": {}, "stiffness": {}}
        self.grasps = {}
        self.estimates = {}
        self.collided_headings = {}
        self.rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence([seed, 0x5CA1E])))
        self.scale = WristScale(self.scale_noise, self.rng)
        self.robot.hold(START_SETTLE_STEPS)
        self.scale.tare(self.robot.still_reading(TARE_SECONDS))
        self.robot.physics_steps = 0

    def render_data(self) -> mujoco.MjData:
        """The current state mirrored into the pooled world (its kinematics only), for rendering there;
        :attr:`render_slots` gives each object's pooled slot."""
        pool = self.pool
        if self._render_data is None:
            self._render_data = pool.new_data()
        data = self._render_data
        if not self.render_slots or pool.active is not self._render_active:  # restaged by someone else since
            self.render_slots = stage_scene(pool, data, self.scene)
            self._render_active = pool.active
        robot_nq = self.world.slots[0].qpos if self.world.slots else self.model.nq
        data.qpos[:robot_nq] = self.data.qpos[:robot_nq]
        for mine, theirs in zip(self.slots, self.render_slots, strict=True):
            a, b = self.world.slots[mine].qpos, pool.slots[theirs].qpos
            data.qpos[b : b + 7] = self.data.qpos[a : a + 7]
        mujoco.mj_kinematics(pool.model, data)
        mujoco.mj_camlight(pool.model, data)
        return data

    @property
    def sim_time(self) -> float:
        return self.robot.physics_steps / PHYSICS_HZ

    # -- ground-truth state -----------------------------------------------------------------------

    @property
    def count(self) -> int:
        return len(self.slots)

    def pose(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        slot = self.world.slots[self.slots[i]]
        return self.data.qpos[slot.qpos : slot.qpos + 3].copy(), self.data.qpos[slot.qpos + 3 : slot.qpos + 7].copy()

    def yaw(self, i: int) -> float:
        return world_yaw(self.world, self.data, self.slots[i])

    def aabb(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        return world_aabb(self.world, self.data, self.slots[i])

    def planning_pose(self, i: int) -> tuple[np.ndarray, float, np.ndarray, np.ndarray]:
        """(origin, yaw, aabb min, aabb max) of object ``i`` as the controller plans with it: the agent's
        estimate where one is set, else the ground truth."""
        estimate = self.estimates.get(i)
        if estimate is not None:
            return estimate.position, estimate.yaw, estimate.aabb_min, estimate.aabb_max
        return (self.pose(i)[0], self.yaw(i), *self.aabb(i))

    def com(self, i: int) -> np.ndarray:
        """World position of object ``i``'s centre of mass (its hidden fill included)."""
        return self.data.xipos[self.world.slots[self.slots[i]].body].copy()

    def outline(self, i: int) -> np.ndarray:
        """The xy points of object ``i``'s geometry in the world (its support outline is their convex hull)."""
        return world_outline(self.world, self.data, self.slots[i])

    def speed(self, i: int) -> float:
        slot = self.world.slots[self.slots[i]]
        return float(np.linalg.norm(self.data.qvel[slot.qvel : slot.qvel + 3]))

    def touching(self) -> set[tuple[int, int]]:
        """Unordered owner pairs in contact now (object indices, or TABLE / FINGER_1 / FINGER_2 / ROBOT)."""
        n = self.data.ncon
        if n == 0:
            return set()
        geoms = np.stack([self.data.contact.geom1[:n], self.data.contact.geom2[:n]], axis=1)
        dist = self.data.contact.dist[:n]
        owners = self._owner[geoms[dist < 1e-3]]
        return {(min(a, b), max(a, b)) for a, b in owners.tolist()}

    def contacts_of(self, i: int, pairs: set[tuple[int, int]] | None = None) -> set[int]:
        """What object ``i`` touches (other owners)."""
        pairs = self.touching() if pairs is None else pairs
        return {b if a == i else a for a, b in pairs if i in (a, b) and a != b}

    def held_object(self, pairs: set[tuple[int, int]] | None = None) -> int | None:
        """The object touched by both fingers, if any."""
        pairs = self.touching() if pairs is None else pairs
        for i in range(self.count):
            touch = self.contacts_of(i, pairs)
            if FINGER_1 in touch and FINGER_2 in touch:
                return i
        return None

    def is_raised(self, i: int, pairs: set[tuple[int, int]] | None = None) -> bool:
        """Held, touching nothing else, and at least ``RAISED_GAP`` above whatever is under it (a grasp that
        tips an object for an instant does not count)."""
        touch = self.contacts_of(i, pairs)
        if not (FINGER_1 in touch and FINGER_2 in touch) or touch - {FINGER_1, FINGER_2, ROBOT}:
            return False
        lo, hi = self.aabb(i)
        return bool(lo[2] - self.support_height(lo, hi, exclude=i) >= RAISED_GAP)

    def support_height(self, lo: np.ndarray, hi: np.ndarray, exclude: int) -> float:
        """The highest top, below ``lo``'s height, of the objects under the xy box ``lo``..``hi`` (0: the table)."""
        return support_height([self.aabb(j) for j in range(self.count) if j != exclude], lo, hi)

    def gripper_closing(self) -> bool:
        return self.robot.closing()

    def rests_on(self, top: int, bottom: int, pairs: set[tuple[int, int]] | None = None) -> bool:
        """``top`` touches ``bottom`` from above and is not held."""
        touch = self.contacts_of(top, pairs)
        return bottom in touch and not ({FINGER_1, FINGER_2} & touch) and self.pose(top)[0][2] > self.pose(bottom)[0][2]

    def approached(self, i: int, opening_min: float = 0.02) -> bool:
        """The open gripper is at a feasible grasp of ``i``: the grip site near the planned grasp point."""
        grasp = self.grasps.get(i)
        if grasp is None or self.robot.opening() < opening_min:
            return False
        return bool(np.linalg.norm(self.robot.eef_pose()[0] - grasp.position) < APPROACH_RADIUS)

    def gripper_over(self, i: int) -> bool:
        lo, hi = self.aabb(i)
        p = self.robot.eef_pose()[0]
        return bool(lo[0] <= p[0] <= hi[0] and lo[1] <= p[1] <= hi[1] and p[2] > hi[2])

    def object_states(self) -> list[ObjectState]:
        """The scene graph's physical part: poses, boxes, heuristics and the measured properties."""
        pairs = self.touching()
        held = self.held_object(pairs)
        states = []
        for i in range(self.count):
            pos, quat = self.pose(i)
            lo, hi = self.aabb(i)
            states.append(ObjectState(
                index=i, position=tuple(pos.tolist()), orientation=tuple(quat.tolist()), aabb_min=tuple(lo.tolist()),
                aabb_max=tuple(hi.tolist()), in_gripper=held == i, approached=held != i and self.approached(i),
                raised=held == i and self.is_raised(i, pairs), gripper_over=self.gripper_over(i),
                touching=sorted(self.contacts_of(i, pairs)),
                weight_g=self.measured["weight"].get(i), stiffness=self.measured["stiffness"].get(i)))
        return states

    def robot_state(self) -> RobotState:
        pos, rot = self.robot.eef_pose()
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, rot.flatten())
        return RobotState(eef_position=tuple(pos.tolist()), eef_orientation=tuple(quat.tolist()),
                          gripper_opening=self.robot.opening(), gripper_closing=self.robot.closing(),
                          arm_qpos=self.data.qpos[self.world.arm_qpos].tolist())

    def state_digest(self) -> bytes:
        """The exact physical state (qpos, qvel, warm start, actuator state) as bytes, for determinism checks."""
        d = self.data
        return b"".join(np.ascontiguousarray(a).tobytes() for a in (d.qpos, d.qvel, d.qacc_warmstart, d.ctrl, d.act))

    def unstable(self) -> bool:
        """Whether the physics diverged (non-finite state, or MuJoCo flagged a bad acceleration)."""
        bad_qacc = self.data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number > 0
        return bool(bad_qacc or not np.all(np.isfinite(self.data.qpos)))

    def off_table(self) -> list[int]:
        """Objects that fell off the table (origin below the table top by more than 5 cm)."""
        return [i for i in range(self.count) if self.pose(i)[0][2] < -0.05]

