"""The simulated Panda: Cartesian motions and gripper commands stepped on raw MuJoCo, and its sensors.

:class:`Robot` owns the control loop of one ``MjData``. Motions move a set-point along a straight line at a
bounded speed (rotation slerped along), hand it to the operational-space controller at ``CONTROL_HZ`` and end
on their own condition: the pose is reached and the arm is still, a ``stop`` predicate fires (e.g. a held
object touches its support), or the step budget runs out. A slow integral term on the set-point removes the
steady-state sag under a held load, so placement accuracy does not depend on what the hand carries.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np

from shopvrb2.sim.controller import CONTROL_HZ, PHYSICS_HZ, OperationalSpaceController
from shopvrb2.world.assembly import World

SUBSTEPS = PHYSICS_HZ // CONTROL_HZ
GRAVITY = 9.81


@dataclass(frozen=True)
class MotionLimits:
    """Set-point speeds, arrival tolerances and the default grip force."""

    speed: float = 0.4  # m/s
    slow_speed: float = 0.08  # m/s, for the last centimetres of a descent or a search for contact
    turn_rate: float = 2.5  # rad/s
    tolerance: float = 0.003  # m
    via_tolerance: float = 0.015  # m: a via point (a corner of a path) counts as passed this close
    angle_tolerance: float = 0.03  # rad
    still_speed: float = 0.01  # m/s: the end effector counts as still below this
    integral_gain: float = 0.15  # per control step
    integral_limit: float = 0.03  # m
    grip_force: float = 40.0  # N per finger (the Panda hand holds 70 N continuously)


@dataclass(frozen=True)
class MotionOutcome:
    """How a motion ended: ``reached`` its pose, ``stopped`` by its predicate, or neither (out of budget)."""

    reached: bool
    stopped: bool
    control_steps: int


def gripper_down(yaw: float) -> np.ndarray:
    """Rotation of a gripper pointing straight down whose closing (finger) axis has heading ``yaw``."""
    closing = np.array([np.cos(yaw), np.sin(yaw), 0.0])  # the Panda's fingers slide along the site's x axis
    approach = np.array([0.0, 0.0, -1.0])
    return np.column_stack([closing, np.cross(approach, closing), approach])


def closing_yaw(rotation: np.ndarray) -> float:
    """Heading of a gripper rotation's closing axis."""
    return float(np.arctan2(rotation[1, 0], rotation[0, 0]))


def _slerp_rotation(start: np.ndarray, end: np.ndarray, fraction: float) -> np.ndarray:
    q0, q1, out = np.zeros(4), np.zeros(4), np.zeros(4)
    mujoco.mju_mat2Quat(q0, start.flatten())
    mujoco.mju_mat2Quat(q1, end.flatten())
    if q0 @ q1 < 0:
        q1 = -q1
    omega = np.arccos(np.clip(q0 @ q1, -1.0, 1.0))
    if omega < 1e-9:
        out = q1
    else:
        out = (np.sin((1 - fraction) * omega) * q0 + np.sin(fraction * omega) * q1) / np.sin(omega)
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, out / np.linalg.norm(out))
    return mat.reshape(3, 3)


def rotation_angle(a: np.ndarray, b: np.ndarray) -> float:
    """Angle (rad) of the rotation between two rotation matrices."""
    return float(np.arccos(np.clip((np.trace(a.T @ b) - 1.0) / 2.0, -1.0, 1.0)))


class Robot:
    """The Panda of a :class:`World`, driven on one ``MjData``; call :meth:`reset` after staging a scene."""

    def __init__(self, world: World, data: mujoco.MjData, limits: MotionLimits = MotionLimits()) -> None:
        model = world.model
        self.world, self.model, self.data, self.limits = world, model, data, limits
        self.controller = OperationalSpaceController(world)
        self.finger_qpos = np.asarray(world.gripper_qpos)
        self.finger_dofs = np.array([model.jnt_dofadr[model.actuator_trnid[a, 0]] for a in world.gripper_actuators])
        self.finger_actuators = np.asarray(world.gripper_actuators)
        force_sensor = model.sensor("gripper0_force_ee").id
        self.force_adr = int(model.sensor_adr[force_sensor])
        self.force_site = int(model.sensor_objid[force_sensor])
        fingers = [model.body(n).id for n in ("gripper0_leftfinger", "gripper0_rightfinger")]
        tips = [model.body(n).id for n in ("gripper0_finger_joint1_tip", "gripper0_finger_joint2_tip")]
        self.finger_geoms = [np.flatnonzero(np.isin(model.geom_bodyid, [f, t])) for f, t in zip(fingers, tips, strict=True)]
        self.hand_geoms = np.asarray(world.robot_geoms)
        self.physics_steps = 0
        self.step_hook: Callable[[], None] | None = None  # called after every control step (disturbances)
        self._integral = np.zeros(3)
        self.target_position, self.target_rotation = self.controller.site_pose(data)

    # -- state ------------------------------------------------------------------------------------

    def reset(self) -> None:
        """Forget the integral term and the last target, and restore the default grip force (after staging)."""
        self._integral[:] = 0.0
        self.physics_steps = 0
        self.step_hook = None
        self.set_grip_force(self.limits.grip_force)
        self.target_position, self.target_rotation = self.controller.site_pose(self.data)

    def eef_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Grip-site position and rotation (world frame)."""
        return self.controller.site_pose(self.data)

    def eef_speed(self) -> float:
        vel = np.zeros(6)
        mujoco.mj_objectVelocity(self.model, self.data, mujoco.mjtObj.mjOBJ_SITE, self.controller.site, vel, 0)
        return float(np.linalg.norm(vel[3:]))

    def opening(self) -> float:
        """Distance between the finger pads' travel positions (0 closed, 0.08 m fully open)."""
        q = self.data.qpos[self.finger_qpos]
        return float(q[0] - q[1])

    def closing(self) -> bool:
        """Whether the fingers are commanded closed (by close_gripper or squeeze)."""
        return bool(np.all(self.data.ctrl[self.finger_actuators] == 0.0))

    def finger_speed(self) -> float:
        return float(np.abs(self.data.qvel[self.finger_dofs]).max())

    def wrist_force(self) -> np.ndarray:
        """The wrist force sensor's reading in the world frame (N): the load the hand carries."""
        rot = self.data.site_xmat[self.force_site].reshape(3, 3)
        return rot @ self.data.sensordata[self.force_adr : self.force_adr + 3]

    # -- commands ---------------------------------------------------------------------------------

    def set_grip_force(self, force: float) -> None:
        self.model.actuator_forcerange[self.finger_actuators] = (-force, force)

    def command_gripper(self, close: bool, opening: float | None = None) -> None:
        """Close fully, or open fully / to ``opening`` (m between the fingers)."""
        if close:
            self.data.ctrl[self.finger_actuators] = 0.0
        elif opening is None:
            self.data.ctrl[self.finger_actuators] = self.world.gripper_open
        else:
            self.data.ctrl[self.finger_actuators] = (opening / 2, -opening / 2)

    def hold(self, control_steps: int) -> None:
        """Keep the last target for ``control_steps``."""
        self._run(control_steps)

    def _run(self, control_steps: int) -> None:
        for _ in range(control_steps):
            self.controller.step(self.data, self.target_position + self._integral, self.target_rotation)
            self.physics_steps += SUBSTEPS
            if self.step_hook is not None:
                self.step_hook()

    def _integrate(self) -> None:
        error = self.target_position - self.data.site_xpos[self.controller.site]
        lim = self.limits.integral_limit
        self._integral = np.clip(self._integral + self.limits.integral_gain * error, -lim, lim)

    def move_to(self, position, rotation=None, *, speed: float | None = None, budget: int = 200,
                stop: Callable[[], bool] | None = None, via: bool = False) -> MotionOutcome:
        """Move the grip site along a straight line to ``position`` (and ``rotation``), then settle there.

        Ends when the pose is within tolerance and the hand is still (a ``via`` point: as soon as the hand
        is within ``via_tolerance``, moving on), when ``stop()`` returns True (checked every control step),
        or after ``budget`` control steps.
        """
        lim = self.limits
        start_p, start_r = self.target_position.copy(), self.target_rotation.copy()
        goal_p = np.asarray(position, dtype=np.float64)
        goal_r = start_r if rotation is None else np.asarray(rotation, dtype=np.float64)
        dt = 1.0 / CONTROL_HZ
        distance, angle = float(np.linalg.norm(goal_p - start_p)), rotation_angle(start_r, goal_r)
        n = max(1, int(np.ceil(max(distance / ((speed or lim.speed) * dt), angle / (lim.turn_rate * dt)))))
        steps = 0
        for k in range(1, n + 1):
            if steps >= budget:
                return MotionOutcome(False, False, steps)
            f = k / n
            self.target_position = start_p + f * (goal_p - start_p)
            self.target_rotation = _slerp_rotation(start_r, goal_r, f) if angle > 1e-6 else goal_r
            self._run(1)
            steps += 1
            if stop is not None and stop():
                self._freeze()
                return MotionOutcome(False, True, steps)
        while steps < budget:
            self._integrate()
            self._run(1)
            steps += 1
            if stop is not None and stop():
                self._freeze()
                return MotionOutcome(False, True, steps)
            position_now, rotation_now = self.eef_pose()
            if via and np.linalg.norm(position_now - goal_p) < lim.via_tolerance:
                return MotionOutcome(True, False, steps)
            if (np.linalg.norm(position_now - goal_p) < lim.tolerance
                    and rotation_angle(rotation_now, goal_r) < lim.angle_tolerance and self.eef_speed() < lim.still_speed):
                return MotionOutcome(True, False, steps)
        return MotionOutcome(False, False, steps)

    def _freeze(self) -> None:
        """Make the current position the target (after a stop)."""
        self.target_position = self.data.site_xpos[self.controller.site].copy()

    def actuate_gripper(self, close: bool, *, opening: float | None = None, budget: int = 40, min_steps: int = 3) -> int:
        """Open (fully or to ``opening``) or close the fingers and wait until they stop moving; returns the
        control steps used."""
        self.command_gripper(close, opening)
        for steps in range(1, budget + 1):
            self._run(1)
            if steps >= min_steps and self.finger_speed() < 1e-3:
                return steps
        return budget

    def still_reading(self, seconds: float, torque_every: int = 5) -> np.ndarray:
        """Wrist force samples (N, world frame) at the physics rate (500 Hz, as a real F/T sensor streams),
        taken while holding still for ``seconds``; torques are recomputed every ``torque_every`` steps, as in
        the hot loop, so the motion is the same as :meth:`hold`'s."""
        samples = []
        n = max(1, int(round(seconds * CONTROL_HZ)))
        for _ in range(n):
            for k in range(SUBSTEPS):
                if k % torque_every == 0:
                    self.data.ctrl[self.controller.actuators] = self.controller.torques(
                        self.data, self.target_position + self._integral, self.target_rotation)
                mujoco.mj_step(self.model, self.data)
                samples.append(self.wrist_force())
            self.physics_steps += SUBSTEPS
        return np.asarray(samples)
