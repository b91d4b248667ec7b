"""A gymnasium environment over one episode: primitive actions in, keyframe observations out.

>>> env = shopvrb2.make_env(scene, obs_mode="state")            # doctest: +SKIP
>>> obs, info = env.reset(seed=0)
>>> obs, reward, terminated, truncated, info = env.step({"primitive": 0, "target": 2})  # move(2)

Action: ``{"primitive": k, "target": t}`` with k indexing :data:`shopvrb2.records.PRIMITIVES` and t an
object index, or ``MAX_OBJECTS`` / ``MAX_OBJECTS + 1`` for the left / right table part. Observation
(``state``): the robot's proprioception and, per object slot, pose, box, the four heuristics and the
hidden properties measured so far (-1 until measured; padded slots are zero with ``present`` = 0);
``rgbd`` adds the camera's RGB and depth (metres). The reward is 1 when the episode's final goal is
reached (the ground-truth check of :mod:`shopvrb2.sim.checks`), which terminates it; the step budget truncates.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from shopvrb2.records import PRIMITIVES, Action, Scene
from shopvrb2.sim.checks import goal_achieved, goal_holds
from shopvrb2.sim.primitives import execute
from shopvrb2.sim.simulation import Simulation
from shopvrb2.world.assembly import build_world

MAX_OBJECTS = 5
OBJECT_FEATURES = 3 + 4 + 3 + 3 + 4 + 2 + 1  # position, quaternion, aabb min/max, flags, weight/stiffness, present
ROBOT_FEATURES = 3 + 4 + 1 + 3
UNKNOWN = -1.0  # a hidden property not measured yet
BOUND = 1e6  # observation boxes: generous finite bounds (forces in N, stiffness in N/m)


class ShopVrb2Env(gym.Env):
    """One scene as a gymnasium environment (see the module docstring)."""

    metadata = {"render_modes": ["rgb_array"]}

    def __init__(self, scene: Scene, obs_mode: str = "state", max_primitives: int = 60, width: int = 320,
                 height: int = 240) -> None:
        if obs_mode not in ("state", "rgbd"):
            raise ValueError(f"obs_mode must be 'state' or 'rgbd', got {obs_mode!r}")
        self.scene, self.obs_mode, self.max_primitives = scene, obs_mode, max_primitives
        self.render_mode = "rgb_array"
        self.sim = Simulation(build_world(scene.dataset))
        self._renderer = None
        self.width, self.height = width, height
        self.action_space = spaces.Dict({"primitive": spaces.Discrete(len(PRIMITIVES)),
                                         "target": spaces.Discrete(MAX_OBJECTS + 2)})
        obs = {"robot": spaces.Box(-BOUND, BOUND, (ROBOT_FEATURES,), np.float64),
               "objects": spaces.Box(-BOUND, BOUND, (MAX_OBJECTS, OBJECT_FEATURES), np.float64)}
        if obs_mode == "rgbd":
            obs["rgb"] = spaces.Box(0, 255, (height, width, 3), np.uint8)
            obs["depth"] = spaces.Box(0.0, 100.0, (height, width), np.float32)
        self.observation_space = spaces.Dict(obs)
        self._steps = 0

    def _get_renderer(self):
        if self._renderer is None:
            from shopvrb2.render import SceneRenderer

            self._renderer = SceneRenderer(self.sim.pool, self.width, self.height)
        return self._renderer

    def _observation(self) -> dict:
        robot = self.sim.robot_state()
        robot_vec = np.array([*robot.eef_position, *robot.eef_orientation, robot.gripper_opening, *self.sim.robot.wrist_force()])
        objects = np.zeros((MAX_OBJECTS, OBJECT_FEATURES))
        for o in self.sim.object_states()[:MAX_OBJECTS]:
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
        self.sim.reset(self.scene, 0 if seed is None else seed)
        self._steps = 0
        return self._observation(), {"instruction": self.scene.instruction, "family": self.scene.family}

    def step(self, action: dict):
        primitive = PRIMITIVES[int(action["primitive"])]
        target = int(action["target"])
        side = ("left", "right")[target - MAX_OBJECTS] if target >= MAX_OBJECTS else ""
        result = execute(self.sim, Action(primitive=primitive, target=-1 if side else target, side=side))
        self._steps += 1
        goal, target = self.scene.goal, list(self.scene.target)
        success = bool(goal) and goal_holds(self.sim, goal, target) and goal_achieved(self.sim, goal, target)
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
