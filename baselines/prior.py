"""The ``prior`` reference agent: it never measures. It predicts every hidden property from what the objects
look like, then acts with the oracle's planner on its predictions; the yardstick of the benchmark's premise.

A model is fitted on the public train split of the dataset being evaluated (its scenes' visible attributes
and their true weights and stiffnesses) before the run, by ``shopvrb2 evaluate prior`` (:func:`prepare_model`,
outside the agent's sandbox, which hides the dataset), and handed to the agent processes as a file named by
``SHOPVRB2_PRIOR_MODEL``: for every appearance key seen in
training (name, shape, size, material and box dimensions, which tell the model apart) the value that a guess within the
answer tolerance hits most often among that key's training objects, and for unseen keys a gradient-boosted
regressor (scikit-learn ``HistGradientBoostingRegressor`` on the same features, log scale). A query is
answered with these guesses. A choice (lightest, heaviest, softest, hardest, an order) takes the outcome
most probable under the training objects of each key: the program runs on ``CHOICE_SAMPLES`` joint draws
of the objects' hidden properties (each object's from its key's training objects) and the agent acts on
a draw that gives the most frequent outcome, which is the best a predictor of appearance can do.

Grants: ``program`` (the program's structure; the agent strips its ground-truth outputs), ``attributes``
(each object's attributes and box, as a perfect perception would give them) and ``planner`` (the oracle's
planner, :func:`shopvrb2.generators.oracle.next_action`); never ``hidden``.
"""

from __future__ import annotations

import os
import pickle
import tempfile
from dataclasses import dataclass, replace
from functools import lru_cache
from pathlib import Path

import numpy as np

from shopvrb2.baselines.oracle import ObservedScene, known_graph
from shopvrb2.errors import InvalidInputError
from shopvrb2.evaluator.protocol import answer, done, give_up, primitive
from shopvrb2.generators import oracle
from shopvrb2.io.dataset import load_episodes
from shopvrb2.programs import GraphObject, Status, execute
from shopvrb2.records import AgentAction, EpisodeInfo, Observation, ProgramNode, Scene
from shopvrb2.sim.checks import answer_tolerance

FEATURES = ("name", "shape", "size", "material", "colour")
MODEL_ENV = "SHOPVRB2_PRIOR_MODEL"
MIN_KEY_SAMPLES = 3  # a key seen fewer times in training falls back to the regressor
CHOICE_SAMPLES = 256


@dataclass(frozen=True)
class Looks:
    """What an image shows of an object: its visible attributes and its box."""

    name: str
    shape: str
    size: str
    material: str
    colour: str
    bbox: tuple[float, float, float]


def granted_program(episode: EpisodeInfo) -> tuple[list[ProgramNode], list[GraphObject], list[Looks]]:
    """From the ``program`` and ``attributes`` grants: the program's structure (node types, values and inputs;
    the outputs, which hold the answer, are dropped), the visible scene graph (no hidden property) and each
    object's looks."""
    granted = episode.granted
    if granted is None or not granted.program or not granted.objects:
        raise ValueError("the prior needs the program and attributes grants (shopvrb2 evaluate prior opens them)")
    program = [ProgramNode(type=n.type, inputs=n.inputs, value=n.value) for n in granted.program]
    looks = [Looks(o.name, o.shape, o.size, o.material, o.colour, tuple(o.bbox)) for o in granted.objects]
    return program, known_graph(granted, {}), looks


def _key(o) -> tuple:
    """An appearance key: everything but the colour (which no hidden property depends on) and the box."""
    return (*(getattr(o, f) for f in FEATURES if f != "colour"), *np.round(np.asarray(o.bbox), 3).tolist())


@dataclass
class PriorModel:
    """Predicts an object's weight (g) and stiffness (N/m) from its appearance."""

    best: dict[tuple, tuple[float, float]]
    regressors: dict[str, object]
    categories: dict[str, list[str]]
    seen: dict[tuple, np.ndarray] | None = None  # per key: the (weight, stiffness) of its training objects, shape (n, 2)

    def _row(self, o) -> list[float]:
        cats = [float(self.categories[f].index(getattr(o, f))) if getattr(o, f) in self.categories[f] else np.nan
                for f in FEATURES]
        return cats + [float(v) for v in o.bbox]

    def predict(self, o) -> tuple[float, float]:
        if _key(o) in self.best:
            return self.best[_key(o)]
        x = np.array([self._row(o)])
        return tuple(float(np.exp(self.regressors[p].predict(x)[0])) for p in ("weight_g", "stiffness"))

    def draws(self, o, rng: np.random.Generator, n: int) -> np.ndarray:
        """``n`` draws (n, 2) of an object's (weight, stiffness): its key's training objects, resampled
        (the point prediction where the key is too rare)."""
        seen = (self.seen or {}).get(_key(o))
        if seen is None:
            return np.tile(self.predict(o), (n, 1))
        return seen[rng.integers(0, len(seen), size=n)]


def _best_guess(values: np.ndarray, quantity: str) -> float:
    """The single guess that lands within the answer tolerance of the most ``values``."""
    tolerance = np.array([answer_tolerance(float(v), quantity) for v in values])
    guesses = np.unique(np.concatenate([values, values + tolerance, values - tolerance]))
    hits = (np.abs(guesses[:, None] - values[None, :]) <= tolerance[None, :]).sum(axis=1)
    return float(guesses[int(hits.argmax())])


def fit_prior(scenes: list[Scene]) -> PriorModel:
    """Fit the appearance → hidden-property model on training scenes."""
    from sklearn.ensemble import HistGradientBoostingRegressor

    objects = [o for s in scenes for o in s.objects]
    categories = {f: sorted({getattr(o, f) for o in objects}) for f in FEATURES}
    by_key: dict[tuple, list] = {}
    for o in objects:
        by_key.setdefault(_key(o), []).append(o)
    best = {k: (_best_guess(np.array([o.weight_g for o in group]), "weight"),
                _best_guess(np.array([o.stiffness for o in group]), "stiffness"))
            for k, group in by_key.items() if len(group) >= MIN_KEY_SAMPLES}
    seen = {k: np.array([(o.weight_g, o.stiffness) for o in group]) for k, group in by_key.items()
            if len(group) >= MIN_KEY_SAMPLES}
    model = PriorModel(best, {}, categories, seen)
    x = np.array([model._row(o) for o in objects])
    for prop in ("weight_g", "stiffness"):
        regressor = HistGradientBoostingRegressor(categorical_features=list(range(len(FEATURES))), max_iter=200,
                                                  random_state=0)
        model.regressors[prop] = regressor.fit(x, np.log([getattr(o, prop) for o in objects]))
    return model


def prepare_model(root: str | Path) -> Path:
    """Fit the prior on ``root``'s public train split, save it to a fresh temporary file and name that file in
    ``SHOPVRB2_PRIOR_MODEL`` for the agent processes; return its path."""
    scenes = load_episodes(root, "train", images=False)
    if not scenes:
        raise InvalidInputError(f"the prior agent fits on the train split of the dataset it is evaluated on, and "
                                f"{root} has no train scenes (generate it with a train share in --split-ratios)")
    model = fit_prior(scenes)
    path = Path(tempfile.mkdtemp(prefix="shopvrb2-prior-")) / "prior.pkl"
    path.write_bytes(pickle.dumps(model))
    os.environ[MODEL_ENV] = str(path)
    return path


@lru_cache(maxsize=2)
def _load_model(path: str) -> PriorModel:
    if not path or not Path(path).is_file():
        raise ValueError(f"the prior agent needs its fitted model: run it as 'shopvrb2 evaluate prior --data DIR' "
                         f"(which fits it on DIR's train split) or set {MODEL_ENV} to a file from prepare_model")
    return pickle.loads(Path(path).read_bytes())


class PriorAgent:
    """Predicted hidden properties + the oracle planner: never weighs, never squeezes."""

    grants = ("program", "attributes", "planner")

    def reset(self, episode: EpisodeInfo) -> None:
        if episode.track != "state":
            raise ValueError("the prior agent runs on the state track (it plans on the scene graph)")
        self.program, graph, looks = granted_program(episode)
        model = _load_model(os.environ.get(MODEL_ENV, ""))
        self.graph = [replace(g, weight_g=w, stiffness=k) for g, (w, k) in zip(graph, map(model.predict, looks), strict=True)]
        if not self.program[-1].type.startswith("query"):
            self.graph = _most_probable(self.program, graph, looks, model, episode.seed)

    def act(self, observation: Observation) -> AgentAction:
        result = execute(self.program, self.graph)
        if result.status == Status.FAILURE:
            return give_up("program_error")
        if result.status == Status.ANSWER:
            return answer(*result.answer)
        action = oracle.next_action(ObservedScene(observation), result)
        if action is None or action.primitive in ("weigh", "squeeze"):
            return answer(*result.answer) if result.answer else done()  # a composed task: the predicted answer
        return primitive(action.primitive, action.target, action.side)


def _most_probable(program: list[ProgramNode], graph: list[GraphObject], looks: list[Looks], model: PriorModel,
                   seed: int) -> list[GraphObject]:
    """A draw of the hidden properties under which the program's outcome (goal and targets) is the most
    frequent one among ``CHOICE_SAMPLES`` draws."""
    rng = np.random.default_rng(np.random.SeedSequence([0x9A1, seed]))
    draws = np.stack([model.draws(look, rng, CHOICE_SAMPLES) for look in looks], axis=1)  # (samples, objects, 2)
    outcomes: dict[tuple, list[int]] = {}
    for i, sample in enumerate(draws):
        drawn = [replace(g, weight_g=float(w), stiffness=float(k)) for g, (w, k) in zip(graph, sample, strict=True)]
        result = execute(program, drawn)
        outcomes.setdefault((result.status, result.goal, tuple(result.target)), []).append(i)
    best = max(outcomes.values(), key=len)[0]
    return [replace(g, weight_g=float(w), stiffness=float(k)) for g, (w, k) in zip(graph, draws[best], strict=True)]
