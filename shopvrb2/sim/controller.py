"""Operational-space control of the Panda's end effector, prepared once and stepped on raw MuJoCo.

The same law as robosuite's ``OSC_POSE`` (task-space PD through the operational-space inertia, gravity and
Coriolis compensation, a joint-posture task in the null space), but every index and buffer is resolved when
the controller is built, the mass matrix is only ever used through MuJoCo's sparse factorisation (the pooled
object bodies make the full matrix 405×405), and the loop calls ``mujoco.mj_step`` directly.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from shopvrb2.world.assembly import PHYSICS_HZ, World

CONTROL_HZ = 20
TORQUE_EVERY = PHYSICS_HZ // 100  # physics steps per torque update: a 100 Hz torque loop


def _block(indices) -> slice | np.ndarray:
    """``indices`` as a slice if they are one contiguous ascending block, else as an index array."""
    indices = np.asarray(indices)
    if len(indices) and np.array_equal(indices, np.arange(indices[0], indices[0] + len(indices))):
        return slice(int(indices[0]), int(indices[0]) + len(indices))
    return indices


@dataclass(frozen=True)
class OSCGains:
    """Task-space stiffness (N/m, N·m/rad), damping ratio, and null-space posture stiffness."""

    kp_position: float = 300.0
    kp_orientation: float = 300.0
    damping_ratio: float = 1.0
    kp_null: float = 10.0


class OperationalSpaceController:
    """Computes arm torques that drive the grip site to a target pose; see :meth:`torques`."""

    def __init__(self, world: World, site: str = "gripper0_grip_site", gains: OSCGains = OSCGains()) -> None:
        model = world.model
        self.world, self.model, self.gains = world, model, gains
        self.site = model.site(site).id
        # contiguous blocks index as slices: views instead of fancy-indexed copies in the hot loop
        self.dofs, self.qpos, self.actuators = (_block(world.arm_dofs), _block(world.arm_qpos),
                                                _block(world.arm_actuators))
        self._arm_columns = np.asarray(world.arm_dofs)  # Jacobian columns, gathered as a contiguous copy
        self.low, self.high = model.actuator_ctrlrange[self.actuators].T
        self.posture = np.asarray(world.home_arm, dtype=np.float64)
        self._jac = np.zeros((6, model.nv))
        self._minv_jt = np.zeros((6, model.nv))
        self._error = np.zeros(6)
        self._wrench, self._null_wrench = np.zeros(6), np.zeros(6)
        self._full, self._tau0 = np.zeros(model.nv), np.zeros(model.nv)
        self._kp = np.array([gains.kp_position] * 3 + [gains.kp_orientation] * 3)
        self._kd = 2.0 * np.sqrt(self._kp) * gains.damping_ratio
        self._kd_null = 2.0 * np.sqrt(gains.kp_null)
        self._diagonal = np.diag_indices(6)

    def site_pose(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """(position, 3×3 rotation) of the controlled site."""
        return data.site_xpos[self.site].copy(), data.site_xmat[self.site].reshape(3, 3).copy()

    def torques(self, data: mujoco.MjData, target_position: np.ndarray, target_rotation: np.ndarray,
                target_velocity: np.ndarray | None = None, target_acceleration: np.ndarray | None = None) -> np.ndarray:
        """Arm torques for the current state (needs ``mj_forward``/``mj_step`` quantities of ``data``).

        ``target_velocity`` and ``target_acceleration`` (linear, angular; world frame) are the set-point's own
        motion: damping acts on the velocity error and the acceleration is fed forward, so a moving set-point
        is tracked without the lag of a pure PD towards it.

        Uses MuJoCo's own sparse factorisation of the mass matrix (``mj_solveM``, ``mj_mulM``) and a 6×6
        Cholesky solve in C: no dense inverse, no BLAS threads in the hot loop.
        """
        model, jac = self.model, self._jac
        mujoco.mj_jacSite(model, data, jac[:3], jac[3:], self.site)
        rotation = data.site_xmat[self.site].reshape(3, 3)
        error = self._error
        error[:3] = target_position - data.site_xpos[self.site]
        # ½ Σᵢ rᵢ × dᵢ over the axes of the current (r) and target (d) frames, as vee(D Rᵀ − R Dᵀ) / 2
        s = target_rotation @ rotation.T
        error[3], error[4], error[5] = 0.5 * (s[2, 1] - s[1, 2]), 0.5 * (s[0, 2] - s[2, 0]), 0.5 * (s[1, 0] - s[0, 1])
        mujoco.mj_solveM(model, data, self._minv_jt, jac)  # rows: (M⁻¹ Jᵀ)ᵀ
        lambda_inv = jac @ self._minv_jt.T
        lambda_inv[self._diagonal] += 1e-6
        mujoco.mju_cholFactor(lambda_inv, 0.0)
        qvel = data.qvel[self.dofs]
        jac_arm = jac[:, self._arm_columns]
        velocity_error = jac_arm @ qvel
        if target_velocity is not None:
            velocity_error -= target_velocity
        force = self._kp * error - self._kd * velocity_error
        if target_acceleration is not None:
            force += target_acceleration
        mujoco.mju_cholSolve(self._wrench, lambda_inv, force)  # Λ (kp e − kd ẋ)
        # posture task, projected into the null space: τ0 − Jᵀ Λ J M⁻¹ τ0 with τ0 = M (kp (q* − q) − kd q̇)
        self._full[:] = 0.0
        self._full[self.dofs] = self.gains.kp_null * (self.posture - data.qpos[self.qpos]) - self._kd_null * qvel
        mujoco.mj_mulM(model, data, self._tau0, self._full)
        mujoco.mj_solveM(model, data, self._full[None, :], self._tau0[None, :])
        mujoco.mju_cholSolve(self._null_wrench, lambda_inv, jac @ self._full)
        tau = jac_arm.T @ (self._wrench - self._null_wrench) + self._tau0[self.dofs] + data.qfrc_bias[self.dofs]
        return np.minimum(np.maximum(tau, self.low), self.high)  # np.clip, without its overhead

    def step(self, data: mujoco.MjData, target_position, target_rotation, *, start_position=None,
             target_velocity=None, target_acceleration=None, control_steps: int = 1,
             recompute_every: int = TORQUE_EVERY) -> None:
        """Run ``control_steps`` steps of ``CONTROL_HZ`` towards the target, recomputing the torques every
        ``recompute_every`` physics steps and holding them in between (by default a 100 Hz torque loop, which
        keeps the loop above 0.7 of raw ``mj_step`` throughput; bench/control_loop.py).

        With a ``start_position`` (where a moving set-point was when the control step began), the position
        is interpolated from it to ``target_position`` over the control step, so the set-point moves
        smoothly instead of jumping once per control step."""
        substeps = PHYSICS_HZ // CONTROL_HZ
        target_position = np.asarray(target_position, dtype=np.float64)
        target_rotation = np.asarray(target_rotation, dtype=np.float64)
        for _ in range(control_steps):
            for k in range(0, substeps, recompute_every):
                position = target_position
                if start_position is not None:
                    fraction = min(1.0, (k + recompute_every / 2) / substeps)
                    position = start_position + fraction * (target_position - start_position)
                data.ctrl[self.actuators] = self.torques(data, position, target_rotation, target_velocity,
                                                         target_acceleration)
                mujoco.mj_step(self.model, data, nstep=min(recompute_every, substeps - k))
