"""The robustness track (``--disturb``): one seeded disturbance per episode, to measure recovery.

- ``push``: after a random early keyframe, an object the hand is not holding is pushed aside 4–7 cm (to a
  free spot of the table, then left to settle), as if someone moved it.
- ``drop``: during the first ``move`` that carries an object, the fingers open part-way along the path.
- ``scale_bias``: the wrist scale is miscalibrated for the whole episode (gain 4–8 % off, offset 3–6 g).

The kind cycles with the scene index (push, drop, scale_bias, push, ...) so each kind gets a third of the
episodes; the parameters come from the episode seed, so a disturbed run is as reproducible as any other.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from shopvrb2.records import AgentAction
from shopvrb2.sim.simulation import TABLE, Simulation

DISTURBANCES = ("push", "drop", "scale_bias")
PUSH_DISTANCE = (0.04, 0.07)  # m
PUSH_KEYFRAMES = (1, 6)  # the push happens after one of these keyframes
DROP_AFTER_STEPS = (8, 20)  # control steps into the carrying move
SCALE_GAIN_ERROR, SCALE_OFFSET_G = (0.04, 0.08), (3.0, 6.0)
PUSH_REGION = ((0.30, 0.70), (-0.35, 0.35))  # where a pushed object may end up (x, y)
SETTLE_STEPS = 10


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
    """Shift a free-standing object (touching only the table) to a free spot 4–7 cm away."""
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
        shift = distance * np.array([math.cos(angle), math.sin(angle)])
        new_lo, new_hi = lo[:2] + shift, hi[:2] + shift
        inside = all(PUSH_REGION[a][0] <= new_lo[a] and new_hi[a] <= PUSH_REGION[a][1] for a in (0, 1))
        clear = all(np.any(new_hi < o_lo[:2] - 0.01) or np.any(new_lo > o_hi[:2] + 0.01) for o_lo, o_hi in others)
        if inside and clear:
            slot = sim.world.slots[sim.slots[i]]
            sim.data.qpos[slot.qpos : slot.qpos + 2] += shift
            sim.data.qvel[slot.qvel : slot.qvel + 6] = 0.0
            mujoco.mj_forward(sim.model, sim.data)
            sim.robot.hold(SETTLE_STEPS)
            return f"object {i} pushed {distance * 100:.1f} cm"
    return ""
