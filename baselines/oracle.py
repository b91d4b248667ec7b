"""The oracle agent: ground-truth program and perception, through the public protocol (state track).

It holds every grant (:mod:`shopvrb2.evaluator.grants`): the evaluator hands it the ground-truth program and
the objects' attributes in ``EpisodeInfo.granted``, and it plans with the same receding-horizon oracle that
makes the demonstrations (:mod:`shopvrb2.generators.oracle`), from what the state-track observation says:
poses, boxes, contacts, the heuristics and the properties measured so far. It is the benchmark's ceiling:
what the robot and primitives allow when reasoning and perception are perfect. Its runs are labelled with
their grants and never ranked.
"""

from __future__ import annotations

import numpy as np

from shopvrb2.evaluator.grants import GRANTS
from shopvrb2.evaluator.protocol import answer, done, give_up, primitive
from shopvrb2.generators import oracle
from shopvrb2.programs import GraphObject, Status, execute
from shopvrb2.programs.executor import with_measurement
from shopvrb2.records import AgentAction, EpisodeInfo, GrantedTruth, Observation, ProgramNode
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


def granted_task(episode: EpisodeInfo) -> tuple[list[ProgramNode], GrantedTruth]:
    """The ground-truth program and the granted truth it runs on (the ``program`` and ``attributes`` grants)."""
    granted = episode.granted
    if granted is None or not granted.program or not granted.objects:
        raise ValueError("the oracle needs the program and attributes grants (shopvrb2 evaluate oracle opens them)")
    return granted.program, granted


def known_graph(granted: GrantedTruth, measured: dict[str, dict[int, float]]) -> list[GraphObject]:
    """The scene graph as far as it is known: the granted attributes, and weight / stiffness only where
    measured (``{"weight": {index: grams}, "stiffness": {index: N/m}}``)."""
    graph = [GraphObject(o.index, o.name, o.colour, o.material, o.position[1], o.stackable, o.stack_base, o.pickupable)
             for o in granted.objects]
    for prop, attr in (("weight", "weight_g"), ("stiffness", "stiffness")):
        for i, value in measured.get(prop, {}).items():
            graph = with_measurement(graph, i, **{attr: value})
    return graph


class OracleAgent:
    """Ground-truth program + the oracle planner over the state-track observation."""

    grants = GRANTS

    def reset(self, episode: EpisodeInfo) -> None:
        if episode.track != "state":
            raise ValueError("the oracle agent runs on the state track (it reads the scene graph)")
        self.program, self.granted = granted_task(episode)

    def act(self, observation: Observation) -> AgentAction:
        measured = {"weight": {o.index: o.weight_g for o in observation.objects if o.weight_g is not None},
                    "stiffness": {o.index: o.stiffness for o in observation.objects if o.stiffness is not None}}
        result = execute(self.program, known_graph(self.granted, measured))
        if result.status == Status.FAILURE:
            return give_up("program_error")
        if result.status == Status.ANSWER:
            return answer(*result.answer)
        action = oracle.next_action(ObservedScene(observation), result)
        if action is None:  # a composed task answers its query once the goal holds
            return answer(*result.answer) if result.answer else done()
        return primitive(action.primitive, action.target, action.side)
