"""The random agent: the benchmark's floor. Uniform primitives and targets, seeded by the episode.

On the state track it names objects by index; on the vision track it names them by a guessed box at a
random spot of the table. With probability ``stop_probability`` per step it ends the episode: a random
answer (0–1000 g per object named) if the instruction is a question, ``done`` otherwise.
"""

from __future__ import annotations

import numpy as np

from shopvrb2.evaluator.protocol import answer, done, primitive
from shopvrb2.records import PRIMITIVES, AgentAction, EpisodeInfo, Observation, TargetEstimate

QUESTION_WORDS = ("how", "what", "weigh")


class RandomAgent:
    """Uniformly random actions (see the module docstring)."""

    def __init__(self, stop_probability: float = 0.1) -> None:
        self.stop_probability = stop_probability

    def reset(self, episode: EpisodeInfo) -> None:
        self.rng = np.random.default_rng(episode.seed)
        self.episode = episode
        self.count = max(1, len(episode.objects))
        text = episode.instruction.lower()
        self.question = text.endswith("?") or text.startswith(QUESTION_WORDS)

    def act(self, observation: Observation) -> AgentAction:
        rng = self.rng
        if rng.random() < self.stop_probability:
            return answer(*rng.uniform(0, 1000, size=1).round(1)) if self.question else done()
        name = PRIMITIVES[int(rng.integers(len(PRIMITIVES)))]
        if name == "move" and rng.random() < 0.3:
            return primitive(name, side=("left", "right")[int(rng.integers(2))])
        if self.episode.track == "vision":
            spot = (float(rng.uniform(0.3, 0.7)), float(rng.uniform(-0.3, 0.3)), 0.0)
            return primitive(name, estimate=TargetEstimate(position=spot, size=(0.06, 0.06, 0.1), category="mug"))
        return primitive(name, int(rng.integers(self.count)))
