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

from shopvrb2.sim.controller import CONTROL_HZ, PHYSICS_HZ, TORQUE_EVERY, OperationalSpaceController
from shopvrb2.world.assembly import World

SUBSTEPS = PHYSICS_HZ // CONTROL_HZ
GRAVITY = 9.81


@dataclass(frozen=True)
class MotionLimits:
    """Set-point speeds, arrival tolerances and the default grip force."""

    speed: float = 0.8  # m/s
    acceleration: float = 4.0  # m/s², of the set-point's speed profile
    corner_speed: float = 0.2  # m/s at a via point
    slow_speed: float = 0.08  # m/s, for the last centimetres of a descent or a search for contact
    turn_rate: float = 2.5  # rad/s
    tolerance: float = 0.003  # m
    via_tolerance: float = 0.015  # m: a via point (a corner of a path) counts as passed this close
    angle_tolerance: float = 0.03  # rad
    still_speed: float = 0.01  # m/s: the end effector counts as still below this
    settle_steps: int = 40  # control steps of settling after which a still hand near the pose counts as there
    near_tolerance: float = 0.025  # m, and near_tilt (rad, of the hand's axis; its heading is free): "near"
    near_tilt: float = 0.1  # for a pose that the arm cannot quite reach
    integral_gain: float = 0.15  # per control step
    #: m: the longest shift of the set-point the integral term makes; shorter than ``integral_zone``, so a hand
    #: at rest where the term has shifted it is close enough for the term to keep working and unwind
    integral_limit: float = 0.02
    integral_zone: float = 0.03  # m: the integral term accumulates only this close to the target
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


def _rotation_axis(start: np.ndarray, end: np.ndarray) -> np.ndarray:
    """Unit axis (world frame) of the rotation taking ``start`` to ``end``."""
    quat, axis = np.zeros(4), np.zeros(3)
    mujoco.mju_mat2Quat(quat, (end @ start.T).flatten())
    norm = np.linalg.norm(quat[1:])
    if norm > 1e-12:
        axis = np.sign(quat[0] or 1.0) * quat[1:] / norm
    return axis


def speed_profile(length: float, start_speed: float, cruise: float, acceleration: float,
                  end_speed: float = 0.0) -> list[tuple[float, float, float]]:
    """(arc length, speed, mean acceleration) of a set-point at the end of each control step along a path
    of ``length``: a trapezoid accelerating from ``start_speed`` to at most ``cruise`` and braking to
    ``end_speed`` (0: rest), sampled from the continuous profile at the control rate."""
    dt = 1.0 / CONTROL_HZ
    if length <= 1e-9:
        return []
    v0, ve, a = min(start_speed, cruise), min(end_speed, cruise), acceleration
    if v0**2 - ve**2 > 2.0 * a * length:  # too fast to brake at the nominal rate: brake harder
        a = (v0**2 - ve**2) / (2.0 * length)
    peak = max(v0, ve, min(cruise, float(np.sqrt((2.0 * a * length + v0**2 + ve**2) / 2.0))))
    t1, t3 = (peak - v0) / a, (peak - ve) / a
    cruise_length = max(0.0, length - (peak**2 - v0**2) / (2 * a) - (peak**2 - ve**2) / (2 * a))
    t2 = cruise_length / peak if peak > 0 else 0.0
    total = t1 + t2 + t3

    def at(t: float) -> tuple[float, float]:
        if t <= t1:
            return v0 * t + a * t * t / 2, v0 + a * t
        s1 = v0 * t1 + a * t1 * t1 / 2
        if t <= t1 + t2:
            return s1 + peak * (t - t1), peak
        u = min(t - t1 - t2, t3)
        return min(length, s1 + peak * t2 + peak * u - a * u * u / 2), peak - a * u

    out, v_before = [], v0
    for k in range(1, int(np.ceil(total / dt - 1e-9)) + 1):
        s, v = at(min(k * dt, total))
        out.append((s if k * dt < total else length, v, (v - v_before) / dt))
        v_before = v
    return out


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
        self._velocity = np.zeros(6)  # the set-point's twist and its rate, fed forward to the controller
        self._acceleration = np.zeros(6)
        self._leg_speed = 0.0  # the speed a via point was passed at: the next leg starts from it
        self.target_position, self.target_rotation = self.controller.site_pose(data)
        self._start_position = self.target_position.copy()  # the set-point at the start of the control step

    # -- state ------------------------------------------------------------------------------------

    def reset(self) -> None:
        """Forget the integral term and the last target, and restore the default grip force (after staging)."""
        self._integral[:] = 0.0
        self._clear_motion()
        self.physics_steps = 0
        self.step_hook = None
        self.set_grip_force(self.limits.grip_force)
        self.target_position, self.target_rotation = self.controller.site_pose(self.data)
        self._start_position = self.target_position.copy()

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

    def finger_bottoms(self) -> np.ndarray:
        """(2, 3): each finger's xy (the middle of its geometry) and the lowest height its geometry reaches."""
        bottoms = np.empty((2, 3))
        for k, geoms in enumerate(self.finger_geoms):
            rot = self.data.geom_xmat[geoms].reshape(-1, 3, 3)
            centre = self.data.geom_xpos[geoms] + np.einsum("gij,gj->gi", rot, self.model.geom_aabb[geoms, :3])
            half = np.einsum("gij,gj->gi", np.abs(rot), self.model.geom_aabb[geoms, 3:])
            bottoms[k, :2] = centre[:, :2].mean(axis=0)
            bottoms[k, 2] = float((centre[:, 2] - half[:, 2]).min())
        return bottoms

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

    def set_grip_force(self, force: float, *, exact: bool = False) -> None:
        """Limit the finger servos to ``force`` (N per finger). ``exact``: force control, as the Panda's
        grasp action does: the closing fingers push with exactly ``force`` wherever they stop (the servo's
        target lies beyond closed), not with the servo's position error (a few newtons on a rim)."""
        self.model.actuator_forcerange[self.finger_actuators] = (-force, force)
        beyond = 2.0 * force if exact else 0.0  # N of bias: saturates the servo at any opening
        self.model.actuator_biasprm[self.finger_actuators, 0] = (-beyond, beyond)

    def grip_force(self) -> float:
        """The finger servos' present force limit (N per finger)."""
        return float(self.model.actuator_forcerange[self.finger_actuators[0], 1])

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
        self._velocity[:] = 0.0
        self._acceleration[:] = 0.0
        self._run(control_steps)

    def press(self, depth: float, control_steps: int) -> None:
        """Push the hand ``depth`` below where it is now for ``control_steps``: the set-point the controller
        sees, integral term included (after a carried load lands, the term still lifts by its sag)."""
        self.target_position = self.eef_pose()[0] - self._integral - np.array([0.0, 0.0, depth])
        self.hold(control_steps)

    def settle(self, control_steps: int) -> None:
        """Hold the last target for ``control_steps`` with the integral term on, so a carried load's sag is
        taken out (a fixed duration: how long settling took would tell the load)."""
        self._velocity[:] = 0.0
        self._acceleration[:] = 0.0
        for _ in range(control_steps):
            self._integrate()
            self._run(1)

    def _run(self, control_steps: int) -> None:
        for _ in range(control_steps):
            self.controller.step(self.data, self.target_position + self._integral, self.target_rotation,
                                 start_position=self._start_position + self._integral,
                                 target_velocity=self._velocity, target_acceleration=self._acceleration)
            self._start_position = self.target_position.copy()
            self.physics_steps += SUBSTEPS
            if self.step_hook is not None:
                self.step_hook()

    def _integrate(self) -> None:
        """Accumulate the remaining position error (only near the target: far off, it would wind up)."""
        error = self.target_position - self.data.site_xpos[self.controller.site]
        if np.linalg.norm(error) > self.limits.integral_zone:
            return
        integral = self._integral + self.limits.integral_gain * error
        length = float(np.linalg.norm(integral))
        if length > self.limits.integral_limit:
            integral *= self.limits.integral_limit / length
        self._integral = integral

    def move_to(self, position, rotation=None, *, speed: float | None = None, budget: int = 200,
                stop: Callable[[], bool] | None = None, via: bool = False, end_speed: float | None = None,
                acceleration: float | None = None) -> MotionOutcome:
        """Move the grip site along a straight line to ``position`` (and ``rotation``), then settle there.

        The set-point follows a trapezoidal speed profile (``acceleration``, cruise at ``speed``; both default
        to the limits') and the controller is fed its velocity, so the hand tracks it closely. A ``via``
        point (a corner of a path) is passed at ``corner_speed`` (or ``end_speed``, if given) and counts as
        reached once the hand is within ``via_tolerance``; the next motion starts from that speed. Any other
        motion ends when the pose is within tolerance and the hand is still, or, after ``settle_steps`` of
        settling, when the still hand is within ``near_tolerance`` and its axis within ``near_tilt``,
        whatever its heading (a pose that joint limits keep the arm from quite reaching). ``stop()``
        (checked every control step) ends it early; so does the ``budget`` of control steps.
        """
        lim = self.limits
        start_p, start_r = self.target_position.copy(), self.target_rotation.copy()
        goal_p = np.asarray(position, dtype=np.float64)
        goal_r = start_r if rotation is None else np.asarray(rotation, dtype=np.float64)
        cruise = speed or lim.speed
        distance, angle = float(np.linalg.norm(goal_p - start_p)), rotation_angle(start_r, goal_r)
        length = max(distance, angle * cruise / lim.turn_rate)  # path length in "metres at cruise speed"
        axis = _rotation_axis(start_r, goal_r) if angle > 1e-6 else np.zeros(3)
        if end_speed is None:
            end_speed = min(cruise, lim.corner_speed) if via else 0.0
        profile = speed_profile(length, min(cruise, self._leg_speed), cruise, acceleration or lim.acceleration, end_speed)
        steps = 0
        direction = np.concatenate([(goal_p - start_p), axis * angle]) / max(length, 1e-12)
        for s, v, rate in profile:
            if steps >= budget:
                return self._end(False, False, steps)
            f = s / length
            self.target_position = start_p + f * (goal_p - start_p)
            self.target_rotation = _slerp_rotation(start_r, goal_r, f) if angle > 1e-6 else goal_r
            self._velocity[:] = direction * v
            self._acceleration[:] = direction * rate
            self._run(1)
            steps += 1
            if stop is not None and stop():
                self._freeze()
                return self._end(False, True, steps)
        self._clear_motion()
        if via and profile:
            self._leg_speed = profile[-1][1]
        while steps < budget:
            position_now, rotation_now = self.eef_pose()
            error = np.linalg.norm(position_now - goal_p)
            if via and error < lim.via_tolerance:
                return MotionOutcome(True, False, steps)
            still = self.eef_speed() < lim.still_speed
            if error < lim.tolerance and rotation_angle(rotation_now, goal_r) < lim.angle_tolerance and still:
                return self._end(True, False, steps)
            tilt = float(np.arccos(np.clip(rotation_now[:, 2] @ goal_r[:, 2], -1.0, 1.0)))
            if steps - len(profile) >= lim.settle_steps and error < lim.near_tolerance and tilt < lim.near_tilt and still:
                return self._end(True, False, steps)  # as close as the arm gets (joint limits: near the base, wrist)
            self._integrate()
            self._run(1)
            steps += 1
            if stop is not None and stop():
                self._freeze()
                return self._end(False, True, steps)
        return self._end(False, False, steps)

    def _end(self, reached: bool, stopped: bool, steps: int) -> MotionOutcome:
        self._clear_motion()
        return MotionOutcome(reached, stopped, steps)

    def _clear_motion(self) -> None:
        """A set-point at rest: no feed-forward, and the next motion starts from standstill."""
        self._velocity[:] = 0.0
        self._acceleration[:] = 0.0
        self._leg_speed = 0.0

    def _freeze(self) -> None:
        """Make the current position the target (after a stop)."""
        self.target_position = self.data.site_xpos[self.controller.site].copy()

    def actuate_gripper(self, close: bool, *, opening: float | None = None, budget: int = 40, min_steps: int = 3) -> int:
        """Open (fully or to ``opening``) or close the fingers and wait until they stop moving (an opening
        also ends within 4 mm of its width: the fingers creep the last millimetres); returns the control steps used."""
        self.command_gripper(close, opening)
        width = None if close else float(self.world.gripper_open[0] - self.world.gripper_open[1]) if opening is None else opening
        for steps in range(1, budget + 1):
            self._run(1)
            if steps >= min_steps and (self.finger_speed() < 1e-3 or (width is not None and abs(self.opening() - width) < 0.004)):
                return steps
        return budget

    def still_reading(self, seconds: float, torque_every: int = TORQUE_EVERY) -> np.ndarray:
        """Wrist force samples (N, world frame) at the physics rate (``PHYSICS_HZ``, as a real F/T sensor streams),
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
