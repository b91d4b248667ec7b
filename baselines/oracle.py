"""The oracle agent: ground-truth program and perception, through the public protocol (state track).

It reads the scene's ground-truth program from the dataset folder (privileged: ``EpisodeInfo.dataset_root``;
for the test split the private ground truth), and plans with the same receding-horizon oracle that makes the
demonstrations (:mod:`shopvrb2.generators.oracle`), but from what the state-track observation says: poses,
boxes, contacts, the heuristics and the properties measured so far. It is the benchmark's ceiling: what
the robot and primitives allow when reasoning and perception are perfect.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from shopvrb2.evaluator.protocol import answer, done, give_up, primitive
from shopvrb2.generators import oracle
from shopvrb2.io.dataset import load_episodes
from shopvrb2.programs import Status, execute
from shopvrb2.records import AgentAction, EpisodeInfo, Observation, Scene
from shopvrb2.sim.simulation import FINGER_1, FINGER_2, support_height


class ObservedScene:
    """The oracle's :class:`~shopvrb2.generators.oracle.SceneView` of a state-track observation."""

    def __init__(self, observation: Observation) -> None:
        self.observation = observation
        self.objects = observation.objects
        self._boxes = [(np.asarray(o.aabb_min), np.asarray(o.aabb_max)) for o in self.objects]

    def pose(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        return np.asarray(self.objects[i].position), np.asarray(self.objects[i].orientation)

    def aabb(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        return self._boxes[i]

    def support_height(self, lo: np.ndarray, hi: np.ndarray, exclude: int) -> float:
        return support_height([b for j, b in enumerate(self._boxes) if j != exclude], lo, hi)

    def contacts_of(self, i: int) -> set[int]:
        return set(self.objects[i].touching)

    def held_object(self) -> int | None:
        return next((o.index for o in self.objects if o.in_gripper), None)

    def is_raised(self, i: int) -> bool:
        return self.objects[i].raised

    def rests_on(self, top: int, bottom: int) -> bool:
        touch = self.contacts_of(top)
        return bottom in touch and not ({FINGER_1, FINGER_2} & touch) and self.pose(top)[0][2] > self.pose(bottom)[0][2]

    def com(self, i: int) -> np.ndarray:
        lo, hi = self._boxes[i]
        return (lo + hi) / 2  # the observed box's centre stands in for the (hidden) centre of mass

    def outline(self, i: int) -> np.ndarray:
        lo, hi = self._boxes[i]
        return np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])

    def approached(self, i: int) -> bool:
        return self.objects[i].approached

    def gripper_over(self, i: int) -> bool:
        return self.objects[i].gripper_over

    def gripper_closing(self) -> bool:
        return self.observation.robot.gripper_closing


@lru_cache(maxsize=4)
def _episodes(root: str, split: str) -> dict[str, Scene]:
    return {s.scene_id: s for s in load_episodes(root, split, images=False)}


class OracleAgent:
    """Ground-truth program + the oracle planner over the state-track observation."""

    def reset(self, episode: EpisodeInfo) -> None:
        if episode.track != "state":
            raise ValueError("the oracle agent runs on the state track (it reads the scene graph)")
        self.scene = _episodes(episode.dataset_root, episode.split)[episode.scene_id]

    def act(self, observation: Observation) -> AgentAction:
        measured = {"weight": {o.index: o.weight_g for o in observation.objects if o.weight_g is not None},
                    "stiffness": {o.index: o.stiffness for o in observation.objects if o.stiffness is not None}}
        result = execute(self.scene.program, oracle.known_graph(self.scene, measured))
        if result.status == Status.FAILURE:
            return give_up("program_error")
        if result.status == Status.ANSWER:
            return answer(*result.answer)
        action = oracle.next_action(ObservedScene(observation), result)
        if action is None:
            return done()
        return primitive(action.primitive, action.target, action.side)
