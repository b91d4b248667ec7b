"""The robustness track (``--disturb``): one seeded disturbance per episode, to measure recovery.

- ``push``: after a random early keyframe, an object the hand is not holding is pushed aside about 4–7 cm
  towards a free stretch of the table, as if someone shoved it: a horizontal force through MuJoCo
  (``xfrc_applied``) that slides it along a gentle speed profile, with the torque of a push low on it so
  that it does not tip. No pose is ever written.
- ``drop``: during the first ``move`` that carries an object, the fingers open part-way along the path.
- ``scale_bias``: the wrist scale is miscalibrated for the whole episode (gain 4–8 % off, offset 3–6 g).

The kind cycles with the scene index (push, drop, scale_bias, push, ...) so each kind gets a third of the
episodes; the parameters come from the episode seed, so a disturbed run is as reproducible as any other.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from shopvrb2.records import AgentAction
from shopvrb2.sim.robot import CONTROL_HZ, GRAVITY
from shopvrb2.sim.simulation import TABLE, Simulation

DISTURBANCES = ("push", "drop", "scale_bias")
PUSH_DISTANCE = (0.04, 0.07)  # m
PUSH_KEYFRAMES = (1, 6)  # the push happens after one of these keyframes
DROP_AFTER_STEPS = (8, 20)  # control steps into the carrying move
SCALE_GAIN_ERROR, SCALE_OFFSET_G = (0.04, 0.08), (3.0, 6.0)
PUSH_REGION = ((0.30, 0.70), (-0.35, 0.35))  # where a pushed object may end up (x, y)
SETTLE_STEPS = 60  # control steps for a shoved object to come to rest
PUSH_SPEED, PUSH_ACCELERATION, PUSH_GAIN = 0.15, 0.6, 30.0  # m/s, m/s², 1/s of the shove's speed profile
PUSH_MAX_STEPS = 150  # control steps the shove may last
PUSH_CORRECTION = 2 * PUSH_ACCELERATION  # m/s²: how far the shove's force may stray from the sliding friction


@dataclass
class Disturbance:
    """One episode's disturbance; the runner calls :meth:`start`, :meth:`before_primitive` and
    :meth:`after_primitive`. ``note`` says what was actually done."""

    kind: str
    rng: np.random.Generator
    at_step: int = 0
    note: str = ""
    _fired: bool = field(default=False, repr=False)

    def start(self, sim: Simulation) -> None:
        if self.kind == "scale_bias":
            gain = self.rng.choice((-1.0, 1.0)) * self.rng.uniform(*SCALE_GAIN_ERROR)
            offset = self.rng.choice((-1.0, 1.0)) * self.rng.uniform(*SCALE_OFFSET_G)
            sim.scale.gain *= 1.0 + gain
            sim.scale.offset_g += offset
            self.note = f"scale gain {gain:+.1%}, offset {offset:+.1f} g"

    def before_primitive(self, sim: Simulation, action: AgentAction, step: int) -> None:
        if self.kind != "drop" or self._fired or action.primitive != "move" or sim.held_object() is None:
            return
        self._fired = True
        after = int(self.rng.integers(*DROP_AFTER_STEPS))
        counter = iter(range(after))

        def open_fingers() -> None:
            if next(counter, None) is None:
                sim.robot.command_gripper(False)
                sim.robot.step_hook = None

        sim.robot.step_hook = open_fingers
        self.note = f"fingers opened {after} control steps into move at step {step}"

    def after_primitive(self, sim: Simulation, step: int) -> None:
        if self.kind != "push" or self._fired or step < self.at_step:
            return
        self._fired = True
        self.note = _push(sim, self.rng) or "nothing free to push"

    def finish(self, sim: Simulation) -> None:
        sim.robot.step_hook = None


def disturbance_for(kind_index: int, seed: int) -> Disturbance:
    """The disturbance of an episode: kind by ``kind_index`` (the scene index), parameters by ``seed``."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, 0xD157]))
    kind = DISTURBANCES[kind_index % len(DISTURBANCES)]
    return Disturbance(kind, rng, at_step=int(rng.integers(PUSH_KEYFRAMES[0], PUSH_KEYFRAMES[1] + 1)))


def _push(sim: Simulation, rng: np.random.Generator) -> str:
    """Shove a free-standing object (touching only the table) towards a free stretch 4–7 cm away."""
    pairs = sim.touching()
    free = [i for i in range(sim.count) if sim.contacts_of(i, pairs) == {TABLE}]
    if not free:
        return ""
    i = int(rng.choice(free))
    distance, start = rng.uniform(*PUSH_DISTANCE), rng.uniform(0, 2 * math.pi)
    lo, hi = sim.aabb(i)
    others = [sim.aabb(j) for j in range(sim.count) if j != i]
    for k in range(8):
        angle = start + k * math.pi / 4
        direction = np.array([math.cos(angle), math.sin(angle)])
        shift = distance * direction
        new_lo, new_hi = lo[:2] + shift, hi[:2] + shift
        inside = all(PUSH_REGION[a][0] <= new_lo[a] and new_hi[a] <= PUSH_REGION[a][1] for a in (0, 1))
        clear = all(np.any(new_hi < o_lo[:2] - 0.01) or np.any(new_lo > o_hi[:2] + 0.01) for o_lo, o_hi in others)
        if inside and clear:
            travelled = _shove(sim, i, direction, distance)
            return f"object {i} pushed {travelled * 100:.1f} cm"
    return ""


def _shove(sim: Simulation, i: int, direction: np.ndarray, distance: float) -> float:
    """Slide object ``i`` by about ``distance`` along ``direction`` with a force and torque through MuJoCo's
    ``xfrc_applied``: the force tracks a gentle speed profile (up to ``PUSH_SPEED``, speeding up and braking
    at ``PUSH_ACCELERATION``, on the speed of the object's mass) and acts at the object's base (a force at the
    centre of mass plus its moment), as a hand pushing low on it would, so friction does not tip it. The force
    stays within ``PUSH_CORRECTION`` of the sliding friction: one that overpowered friction (up to twice it)
    made a tall object hop and stick in turn at the control rate. Past the distance the hand lets go.
    Returns how far the mass went once at rest."""
    slot = sim.world.slots[sim.slots[i]]
    body, model, data = slot.body, sim.model, sim.data
    mass = float(model.body_mass[body])
    friction = float(max(model.geom_friction[slot.collision_geoms, 0].max(), model.geom_friction[sim.world.table_geoms, 0].max()))
    axis = np.array([*direction, 0.0])
    start = sim.com(i)[:2]
    for step in range(PUSH_MAX_STEPS):
        travelled = float((sim.com(i)[:2] - start) @ direction)
        speed = _com_velocity(sim, i)[:2] @ direction
        wanted = min(PUSH_SPEED, PUSH_ACCELERATION * (step + 1) / CONTROL_HZ,
                     math.sqrt(2.0 * PUSH_ACCELERATION * max(distance - travelled, 0.0)))
        if wanted < 1e-3 and speed < 0.01:
            break
        sliding = friction * GRAVITY if wanted > 0 else 0.0
        force = mass * float(np.clip(sliding + PUSH_GAIN * (wanted - speed), max(sliding - PUSH_CORRECTION, 0.0),
                                     friction * GRAVITY + PUSH_CORRECTION))
        height = sim.com(i)[2] - sim.aabb(i)[0][2]
        data.xfrc_applied[body, :3] = force * axis
        data.xfrc_applied[body, 3:] = np.cross([0.0, 0.0, -height], force * axis)  # the force acts at the base
        sim.robot.hold(1)
    data.xfrc_applied[body] = 0.0
    sim.robot.hold(SETTLE_STEPS)
    return float(np.linalg.norm(sim.com(i)[:2] - start))


def _com_velocity(sim: Simulation, i: int) -> np.ndarray:
    """World velocity of object ``i``'s centre of mass. A tall object rocks on its foot while it slides, and
    its body origin (the bottom centre) then swings at several times the speed of its mass."""
    slot = sim.world.slots[sim.slots[i]]
    body, data = slot.body, sim.data
    spin = data.xmat[body].reshape(3, 3) @ data.qvel[slot.qvel + 3 : slot.qvel + 6]  # a free joint's is local
    return data.qvel[slot.qvel : slot.qvel + 3] + np.cross(spin, data.xipos[body] - data.xpos[body])
