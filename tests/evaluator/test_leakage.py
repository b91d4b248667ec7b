"""Leakage: the protocol's proprioception, control steps, timings and the held object's pose do not predict
an object's weight; the simulator's exact state would.

The design is counterfactual, so appearance cannot confound it: the same objects of real scenes are lifted
again and again with only their mass changed (drawn at random, 40–600 g; every run its own episode seed),
and a ridge regression (numpy, leave-one-out) tries to predict the weight from what an agent is told on the
way: proprioception before and after ``lift`` (arm sag), the gripper opening, every primitive's control
steps and the simulated time. The features are centred per object (the attacker is granted each object's
unloaded response, as a model learned on the public train split would give it). The same regression on
the simulator's full-precision state finds the sag (the attack is real); on the protocol's observations it
does no better than the appearance prior, which here (weights independent of appearance) is the mean.

The held object's own pose was a physical weight cue. Of its two causes the first is removed in the
controller: the hand sagged under the load at the end of ``lift`` (it does not know the payload), 1.5–2 mm
over 40–600 g; ``lift`` now settles at the top for a fixed time with the integral term on. The second was
the grasp: an object held off its centre of mass (a bowl by its rim, a wine glass, a mug) pivoted about the
axis through the two pad contacts, 5–35° growing with its weight, since only rolling friction resists that
turn; the pads now have it (``PAD_SPIN_ROLL_FRICTION``), and the tilt stays under a degree. As the protocol
reports it, the held pose predicts the weight no better than the prior. The residual sub-degree tilt still
follows the weight in the simulator's exact state (the attack is real, so the protocol's pose noise is what
hides it); an agent that averaged many observations of one grasp would approach that, and even noise-free
the pose is far too coarse to answer a query: the last test bounds it there.
"""

from __future__ import annotations

import numpy as np
import pytest

from shopvrb2.evaluator.protocol import done, primitive
from shopvrb2.evaluator.runner import InProcessAgent, run_episode
from shopvrb2.io.dataset import load_episodes
from shopvrb2.records import Observation
from shopvrb2.sim.checks import weight_tolerance_g
from shopvrb2.sim.simulation import Simulation
from shopvrb2.world.assembly import build_world

LIFT = ("move", "approach", "close_gripper", "lift")
WEIGHTS_PER_OBJECT = 5


class Lifter:
    """Grasps and lifts one object without weighing it, keeping every observation."""

    def __init__(self, target: int) -> None:
        self.target, self.observations = target, []

    def reset(self, episode) -> None:
        self.plan = iter(LIFT)

    def act(self, observation: Observation):
        self.observations.append(observation)
        name = next(self.plan, None)
        return primitive(name, self.target) if name else done()


def _features(robot_before, robot_after, steps: list[int], sim_time: float) -> list[float]:
    return [robot_after.eef_position[2] - robot_before.eef_position[2],
            *np.subtract(robot_after.arm_qpos, robot_before.arm_qpos), *robot_after.arm_qpos, *robot_after.eef_position,
            robot_after.gripper_opening, *steps, sim_time]


def _axis(quat) -> np.ndarray:
    """The body z axis of a wxyz quaternion."""
    w, x, y, z = quat
    return np.array([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])


def _held(before, after) -> list[float]:
    """The held object during ``lift``: its rise relative to the hand's (its slip in the grasp), its own
    rise, its height after it, and how far it tilted (degrees)."""
    rise = after[1].position[2] - before[1].position[2]
    tilt = np.degrees(np.arccos(np.clip(_axis(before[1].orientation) @ _axis(after[1].orientation), -1.0, 1.0)))
    return [rise - (after[0].eef_position[2] - before[0].eef_position[2]), rise, after[1].position[2], tilt]


def _centred(rows: list, column: int) -> tuple[np.ndarray, np.ndarray]:
    """Features centred per object, and the weights."""
    objects = sorted({r[0] for r in rows})
    x = np.array([r[column] for r in rows], dtype=float)
    for key in objects:
        mine = np.array([r[0] == key for r in rows])
        x[mine] -= x[mine].mean(0)
    return x, np.array([r[1] for r in rows])


def loo_rmse(features: np.ndarray, target: np.ndarray, ridge: float) -> float:
    """Leave-one-out RMSE of a standardised ridge regression with an intercept (0 columns: the mean)."""
    errors = []
    for i in range(len(target)):
        keep = np.arange(len(target)) != i
        x, y = features[keep], target[keep]
        mu, sd = x.mean(0), x.std(0) + 1e-12
        z = (x - mu) / sd
        coef = np.linalg.solve(z.T @ z + ridge * np.eye(z.shape[1]), z.T @ (y - y.mean())) if z.shape[1] else []
        errors.append(y.mean() + ((features[i] - mu) / sd) @ coef - target[i])
    return float(np.sqrt(np.mean(np.square(errors))))


@pytest.fixture(scope="module")
def lifts(small_dataset):
    sim = Simulation(build_world("shop-vrb2"))
    rng = np.random.default_rng(2024)
    rows, seed = [], 0
    for scene in load_episodes(small_dataset, "train", images=False):
        for obj in scene.objects[:3]:
            for weight in rng.uniform(40.0, 600.0, WEIGHTS_PER_OBJECT):
                seed += 1
                objects = [o.model_copy(update={"weight_g": float(weight)}) if o.index == obj.index else o
                           for o in scene.objects]
                agent, states = Lifter(obj.index), []
                run_episode(sim, scene.model_copy(update={"objects": objects}), InProcessAgent(agent), track="state",
                            seed=seed, on_keyframe=lambda states=states: states.append((sim.robot_state(), sim.object_states())))
                seen = agent.observations
                if len(seen) < 5 or not seen[-1].objects[obj.index].raised:
                    continue  # the grasp missed: nothing is held
                steps = [o.result.control_steps for o in seen[1:]]
                protocol = _features(seen[-2].robot, seen[-1].robot, steps, seen[-1].sim_time)
                raw = _features(states[-2][0], states[-1][0], steps, seen[-1].sim_time)
                held = _held((seen[-2].robot, seen[-2].objects[obj.index]), (seen[-1].robot, seen[-1].objects[obj.index]))
                true_held = _held((states[-2][0], states[-2][1][obj.index]), (states[-1][0], states[-1][1][obj.index]))
                rows.append(((scene.scene_id, obj.index), weight, protocol, raw, held, true_held))
    assert len(rows) >= 60, "too few successful lifts to fit anything"
    return rows


def test_full_precision_state_would_weigh_an_object_without_weigh(lifts):
    raw, weights = _centred(lifts, 3)
    prior = loo_rmse(np.zeros((len(weights), 0)), weights, 1.0)
    best = min(loo_rmse(raw, weights, ridge) for ridge in (1.0, 10.0, 100.0))
    assert best < 0.6 * prior, "the arm's sag under load is the attack the protocol must hide"


def test_the_protocol_predicts_weight_no_better_than_the_prior(lifts):
    protocol, weights = _centred(lifts, 2)
    prior = loo_rmse(np.zeros((len(weights), 0)), weights, 1.0)
    for ridge in (0.1, 1.0, 10.0, 100.0):
        assert loo_rmse(protocol, weights, ridge) > 0.95 * prior, f"ridge {ridge}: the protocol leaks the weight"


def test_the_held_objects_pose_as_reported_predicts_weight_no_better_than_the_prior(lifts):
    held, weights = _centred(lifts, 4)
    prior = loo_rmse(np.zeros((len(weights), 0)), weights, 1.0)
    for columns in ([0], [1], [2], [3], [0, 1, 2, 3]):
        for ridge in (1.0, 10.0, 100.0):
            assert loo_rmse(held[:, columns], weights, ridge) > 0.95 * prior, \
                f"columns {columns}, ridge {ridge}: the held object's slip or tilt leaks the weight"


def test_the_held_objects_true_pose_would_weigh_it(lifts):
    held, weights = _centred(lifts, 5)
    prior = loo_rmse(np.zeros((len(weights), 0)), weights, 1.0)
    assert min(loo_rmse(held[:, [k]], weights, 1.0) for k in range(held.shape[1])) < 0.8 * prior, \
        "the residual slip and tilt of a held object are the attack the protocol's noise must hide"


def test_even_the_held_objects_true_pose_is_far_too_coarse_to_replace_weigh(lifts):
    held, weights = _centred(lifts, 5)
    best = min(loo_rmse(held[:, columns], weights, ridge) for columns in ([0], [1], [2], [3], [0, 1, 2, 3]) for ridge in (1.0, 10.0))
    worst_tolerance = max(weight_tolerance_g(w) for w in weights)  # 8 g at 600 g; the RMSE here is ~73 g
    assert best > 5 * worst_tolerance, "the held object's pose would answer weight queries without weigh"
