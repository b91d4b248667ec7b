"""Answer balancing against appearance priors (as CLEVR balances its answers): a weight or stiffness task is
posed only where what the objects look like does not decide its answer.

Realism keeps some weights apart by kind (a baking tray outweighs an empty can), so the hidden-property
model (:mod:`shopvrb2.catalog.hidden`) alone would let a lookup answer many tasks. For every binding the
instruction generator considers, :func:`appearance_decides` asks what the best possible guesser that knows
each object's model, size and material (everything an image shows) but no measurement would achieve,
from Monte-Carlo samples of the hidden model:

- a choice among ``k`` (lightest, heaviest, softest, hardest): its most likely pick must not be right more
  often than ``1/k + CHOICE_MARGIN``;
- an order of ``k`` (stack from heaviest to lightest): its most likely order at most ``1/k! + CHOICE_MARGIN``;
- a query: the best guess of every queried value within the answer tolerance at most ``QUERY_MAX`` of the time.

The decision depends only on the visible attributes, never on the drawn hidden values, so a task being
posed tells a guesser nothing about its answer beyond what the generator also demands of the drawn values
(a stiffness choice's extreme ``STIFFNESS_GAP`` apart from the rest): the choice's prior is conditioned on
that demand. The samples come from a fixed seed (deterministic).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from shopvrb2.catalog import MATERIALS
from shopvrb2.catalog.hidden import prior_stiffness, prior_weights
from shopvrb2.programs.executor import ExecutionResult
from shopvrb2.sim.checks import STIFFNESS_TOLERANCE
from shopvrb2.sim.sensors import ScaleNoise, weighing_sigma_g
from shopvrb2.world.staging import applied_stiffness

PRIOR_SAMPLES = 512
CHOICE_MARGIN = 0.05
QUERY_MAX = 0.045
MIN_KEPT = 64  # prior samples that must remain after conditioning a choice on its decidability gap
_GUESSES = 64  # candidate guesses of a query (quantiles of the prior)
_SEED = 0xBA1A


@dataclass(frozen=True)
class Prior:
    """What appearance allows of one object: samples of its weight (g) and of its stiffness (N/m)."""

    weight: np.ndarray
    stiffness: np.ndarray


@lru_cache(maxsize=4096)
def _prior(cause: str, nominal_g: float, material_stiffness: float, slot: int) -> Prior:
    rng = np.random.default_rng(np.random.SeedSequence([_SEED, slot]))
    weight = prior_weights(cause, nominal_g, rng.random(PRIOR_SAMPLES))
    stiffness = prior_stiffness(material_stiffness, rng.random(PRIOR_SAMPLES))
    stiffness = np.minimum(stiffness, [applied_stiffness(np.inf, w / 1000.0) for w in weight])
    return Prior(weight, stiffness)


def prior_of(cause: str, nominal_g: float, material: str, position: int) -> Prior:
    """The prior of the object at ``position`` in its scene (independent samples per position)."""
    return _prior(cause, round(nominal_g, 3), MATERIALS[material].stiffness, position)


def _choice_too_easy(samples: np.ndarray, largest: bool, min_gap: float = 0.0) -> bool:
    """With ``min_gap``, only the samples whose extreme is that far (relative) from every other count: the
    generator poses the choice only then, so a guesser may condition on it."""
    k = samples.shape[0]
    pick = samples.argmax(axis=0) if largest else samples.argmin(axis=0)
    if min_gap:
        extreme = samples[pick, np.arange(samples.shape[1])]
        others = np.where(np.arange(k)[:, None] == pick[None, :], np.nan, samples)
        ratio = np.nanmin(np.abs(extreme[None, :] - others) / np.minimum(extreme[None, :], others), axis=0)
        kept = ratio >= min_gap
        if kept.sum() < MIN_KEPT:
            return True  # a gap this appearance almost never shows: posing it would tell the answer
        pick = pick[kept]
    return np.bincount(pick, minlength=k).max() / len(pick) > 1.0 / k + CHOICE_MARGIN


def _order_too_easy(samples: np.ndarray) -> bool:
    k = samples.shape[0]
    orders = np.argsort(samples, axis=0).T
    _, counts = np.unique(orders, axis=0, return_counts=True)
    return counts.max() / samples.shape[1] > 1.0 / math.factorial(k) + CHOICE_MARGIN


def best_guess_rate(samples: np.ndarray, tolerance: np.ndarray) -> float:
    """How often the best single guess lands within ``tolerance`` (per sample) of the sampled truth."""
    guesses = np.quantile(samples, np.linspace(0.0, 1.0, _GUESSES))
    hits = np.abs(guesses[:, None] - samples[None, :]) <= tolerance[None, :]
    return float(hits.mean(axis=1).max())


def _weight_tolerance(w: np.ndarray) -> np.ndarray:
    from shopvrb2.sim.sensors import SIMULATED_BIAS_G, TOLERANCE_SIGMAS

    noise = ScaleNoise()
    return np.array([TOLERANCE_SIGMAS * weighing_sigma_g(float(x), noise) + SIMULATED_BIAS_G for x in w])


def _gap(node_type: str) -> float:
    from shopvrb2.generators.instructions import STIFFNESS_GAP

    return STIFFNESS_GAP if node_type == "filter_stiffness" else 0.0


def appearance_decides(result: ExecutionResult, priors: list[Prior]) -> bool:
    """Whether a guesser that sees every object but measures nothing would answer ``result``'s task too
    well (see the module docstring); False for tasks that need no hidden property."""
    for node in result.nodes:
        if node.type in ("filter_weight", "filter_stiffness", "order_weight"):
            members = list(result.nodes[node.inputs[0]].output)
            prop = "stiffness" if node.type == "filter_stiffness" else "weight"
            samples = np.stack([getattr(priors[i], prop) for i in members])
            if node.type == "order_weight":
                if _order_too_easy(samples):
                    return True
            elif _choice_too_easy(samples, node.value in ("heaviest", "hardest"), _gap(node.type)):
                return True
        elif node.type in ("query_weight", "query_stiffness"):
            rate = 1.0
            for i in node.output:
                if node.type == "query_weight":
                    w = priors[i].weight
                    rate *= best_guess_rate(w, _weight_tolerance(w))
                else:
                    k = priors[i].stiffness
                    rate *= best_guess_rate(k, STIFFNESS_TOLERANCE * k)
            if rate > QUERY_MAX:
                return True
    return False
