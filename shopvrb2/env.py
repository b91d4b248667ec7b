"""A gymnasium environment over one episode: primitive actions in, keyframe observations out.

>>> env = shopvrb2.make_env(scene, obs_mode="state")            # doctest: +SKIP
>>> obs, info = env.reset(seed=0)
>>> obs, reward, terminated, truncated, info = env.step({"primitive": 0, "target": 2})  # move(2)

Action: ``{"primitive": k, "target": t, "answer": values, "answer_count": n}`` with k indexing
:data:`shopvrb2.records.PRIMITIVES`, or ``ANSWER`` to answer with the first n ``values`` (grams, or N/m for
a stiffness); t an object index, or ``MAX_OBJECTS`` / ``MAX_OBJECTS + 1`` for the left / right table part
(``answer`` and ``answer_count`` are read only when answering). Observation (``state``): what the
evaluator's protocol reports (:func:`shopvrb2.evaluator.runner.observe`): noisy proprioception with no
force reading, and per object slot the noisy pose, box, the four heuristics and the hidden properties
measured so far (-1 until measured; padded slots are zero with ``present`` = 0); ``rgbd`` adds the camera's
RGB and depth (metres). The reward is 1 when the task is done as the evaluator scores it (the ground-truth
checks of :mod:`shopvrb2.sim.checks`): an action task when its goal is reached; a query when its answer is
within the tolerance; a composed task (level 6) when it is answered within the tolerance with its goal
holding. Reaching the goal or answering terminates the episode; the step budget truncates it.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from shopvrb2.evaluator.runner import observation_noise, protocol_objects, protocol_robot
from shopvrb2.records import PRIMITIVES, Action, Scene
from shopvrb2.sim.checks import answer_correct, answer_quantity, goal_achieved, goal_holds
from shopvrb2.sim.primitives import execute
from shopvrb2.sim.simulation import Simulation
from shopvrb2.world.assembly import build_world

MAX_OBJECTS = 8  # the most objects a scene holds (SceneSettings.max_objects; level 5's clutter)
ANSWER = len(PRIMITIVES)  # the action index that answers
OBJECT_FEATURES = 3 + 4 + 3 + 3 + 4 + 2 + 1  # position, quaternion, aabb min/max, flags, weight/stiffness, present
ROBOT_FEATURES = 3 + 4 + 1  # eef position, eef quaternion, gripper opening
UNKNOWN = -1.0  # a hidden property not measured yet
BOUND = 1e6  # observation boxes: generous finite bounds (stiffness in N/m)


class ShopVrb2Env(gym.Env):
    """One scene as a gymnasium environment (see the module docstring)."""

    metadata = {"render_modes": ["rgb_array"]}

    def __init__(self, scene: Scene, obs_mode: str = "state", max_primitives: int = 60, width: int = 320,
                 height: int = 240) -> None:
        if obs_mode not in ("state", "rgbd"):
            raise ValueError(f"obs_mode must be 'state' or 'rgbd', got {obs_mode!r}")
        if len(scene.objects) > MAX_OBJECTS:
            raise ValueError(f"scene {scene.scene_id} has {len(scene.objects)} objects; the env holds {MAX_OBJECTS}")
        if not scene.program:
            raise ValueError(f"scene {scene.scene_id} has no ground truth (a private split's public row: load it "
                             "with shopvrb2.io.dataset.load_episodes from a folder with private/)")
        self.scene, self.obs_mode, self.max_primitives = scene, obs_mode, max_primitives
        self.render_mode = "rgb_array"
        self.sim = Simulation(build_world(scene.dataset))
        self._renderer = None
        self.width, self.height = width, height
        self.action_space = spaces.Dict({"primitive": spaces.Discrete(len(PRIMITIVES) + 1),
                                         "target": spaces.Discrete(MAX_OBJECTS + 2),
                                         "answer": spaces.Box(0.0, BOUND, (MAX_OBJECTS,), np.float64),
                                         "answer_count": spaces.Discrete(MAX_OBJECTS + 1)})
        obs = {"robot": spaces.Box(-BOUND, BOUND, (ROBOT_FEATURES,), np.float64),
               "objects": spaces.Box(-BOUND, BOUND, (MAX_OBJECTS, OBJECT_FEATURES), np.float64)}
        if obs_mode == "rgbd":
            obs["rgb"] = spaces.Box(0, 255, (height, width, 3), np.uint8)
            obs["depth"] = spaces.Box(0.0, 100.0, (height, width), np.float32)
        self.observation_space = spaces.Dict(obs)
        self._steps = 0
        self._noise = np.random.default_rng(0)

    def _get_renderer(self):
        if self._renderer is None:
            from shopvrb2.render import SceneRenderer

            self._renderer = SceneRenderer(self.sim.pool, self.width, self.height)
        return self._renderer

    def _observation(self) -> dict:
        robot = protocol_robot(self.sim.robot_state(), self._noise)
        robot_vec = np.array([*robot.eef_position, *robot.eef_orientation, robot.gripper_opening])
        objects = np.zeros((MAX_OBJECTS, OBJECT_FEATURES))
        for o in protocol_objects(self.sim.object_states(), self._noise):
            measured = [UNKNOWN if o.weight_g is None else o.weight_g, UNKNOWN if o.stiffness is None else o.stiffness]
            objects[o.index] = [*o.position, *o.orientation, *o.aabb_min, *o.aabb_max, o.in_gripper, o.approached,
                                o.raised, o.gripper_over, *measured, 1.0]
        obs = {"robot": robot_vec, "objects": objects}
        if self.obs_mode == "rgbd":
            obs["rgb"], obs["depth"] = self.render_rgbd()
        return obs

    def render_rgbd(self) -> tuple[np.ndarray, np.ndarray]:
        return self._get_renderer().rgb_depth(self.sim.render_data())

    def render(self) -> np.ndarray:
        return self.render_rgbd()[0]

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        seed = 0 if seed is None else seed
        self.sim.reset(self.scene, seed)
        self._noise = observation_noise(seed)
        self._steps = 0
        return self._observation(), {"instruction": self.scene.instruction, "family": self.scene.family}

    def _answered(self, values: list[float]) -> bool:
        """The evaluator's verdict on an answer: within the tolerance, and a composed task's goal holding."""
        scene = self.scene
        if not scene.answer or not answer_correct(values, list(scene.answer), answer_quantity(scene.program)):
            return False
        return not scene.goal or goal_achieved(self.sim, scene.goal, list(scene.target))

    def _goal_reached(self) -> bool:
        """An action task (one without an answer) whose goal holds, at rest."""
        goal, target = self.scene.goal, list(self.scene.target)
        return bool(goal) and not self.scene.answer and goal_holds(self.sim, goal, target) \
            and goal_achieved(self.sim, goal, target)

    def step(self, action: dict):
        self._steps += 1
        primitive, target = int(action["primitive"]), int(action["target"])
        if primitive == ANSWER:
            values = [float(v) for v in np.asarray(action["answer"])[:int(action["answer_count"])]]
            success = self._answered(values)
            info = {"result": None, "answer": values, "success": success}
            return self._observation(), float(success), True, False, info
        side = ("left", "right")[target - MAX_OBJECTS] if target >= MAX_OBJECTS else ""
        result = execute(self.sim, Action(primitive=PRIMITIVES[primitive], target=-1 if side else target, side=side))
        success = self._goal_reached()
        info = {"result": result.model_dump(), "success": success}
        truncated = self._steps >= self.max_primitives and not success
        return self._observation(), float(success), success, truncated, info

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


def make_env(episode: Scene, obs_mode: str = "state", **kwargs) -> ShopVrb2Env:
    """A gymnasium env over ``episode`` (a generated :class:`~shopvrb2.records.Scene` with its task)."""
    return ShopVrb2Env(episode, obs_mode=obs_mode, **kwargs)
