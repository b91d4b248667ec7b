"""CLIER checkpoints: weights in ``safetensors`` and a ``card.json`` beside them.

A module's folder holds ``model.safetensors`` and ``card.json``: the command that made it, the data seed and
dataset fingerprint, the training time, the validation metrics, and what the weights need from the code
(the vocabularies or feature and action names, and the layer sizes). :func:`load_module` refuses, in one
line, a card that does not match the code or a weight file that does not match its card.
"""

from __future__ import annotations

import json
from pathlib import Path

import torch
from safetensors.torch import load_file, save

from shopvrb2.baselines.clier.features import ACTIONS, GOAL_FEATURES, OBJECT_FEATURES
from shopvrb2.baselines.clier.models import ActionPlanner, ProgramGenerator
from shopvrb2.baselines.clier.tokens import SPECIALS, TOKENISER, Vocabulary
from shopvrb2.errors import InvalidInputError
from shopvrb2.io.layout import atomic_write_bytes, atomic_write_text
from shopvrb2.programs.program import nodes_from_strings

MODULES = ("program", "planner", "segmentation", "attributes")
PERCEPTION = ("segmentation", "attributes")
WEIGHTS, CARD = "model.safetensors", "card.json"
SHIPPED = Path(__file__).parent / "checkpoints"


class CheckpointError(InvalidInputError):
    """A checkpoint folder that is missing, or does not match the code."""


def write_module(folder: Path, model: torch.nn.Module, card: dict) -> None:
    """Write ``model``'s weights and its card (atomically; the card last)."""
    tensors = {k: v.detach().contiguous().clone() for k, v in model.state_dict().items()}
    atomic_write_bytes(folder / WEIGHTS, save(tensors, metadata={"module": card["module"]}))
    atomic_write_text(folder / CARD, json.dumps({**card, "config": model.config}, indent=2, sort_keys=True) + "\n")


def read_card(folder: Path) -> dict:
    path = folder / CARD
    if not path.is_file() or not (folder / WEIGHTS).is_file():
        raise CheckpointError(f"{folder}: no {CARD} and {WEIGHTS}; train one with 'shopvrb2 train clier' or "
                              f"use the shipped {SHIPPED}")
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise CheckpointError(f"{path}: not a CLIER card ({exc.msg}); retrain with 'shopvrb2 train clier'") from None


def _expect(folder: Path, what: str, card_value, code_value) -> None:
    if card_value != code_value:
        raise CheckpointError(f"{folder}: the card's {what} does not match this code's; retrain with 'shopvrb2 train "
                              "clier' (the card says how the checkpoint was made)")


def _model_for(folder: Path, card: dict) -> torch.nn.Module:
    config = card.get("config", {})
    try:
        if card.get("module") == "program":
            tokens = card["program_tokens"]
            _expect(folder, "instruction normaliser", card.get("tokeniser"), TOKENISER)
            if not isinstance(card.get("plurals"), dict):
                raise KeyError("plurals")
            _expect(folder, "special tokens", card["instruction_words"][:4] + tokens[:4], list(SPECIALS) * 2)
            try:
                nodes_from_strings(tokens[len(SPECIALS):])
            except InvalidInputError as exc:
                raise CheckpointError(f"{folder}: a program token the executor does not know ({exc})") from None
            _expect(folder, "vocabulary sizes", (config["n_words"], config["n_tokens"]),
                    (len(card["instruction_words"]), len(tokens)))
            return ProgramGenerator(**config)
        if card.get("module") == "planner":
            _expect(folder, "action vocabulary", card["actions"], list(ACTIONS))
            _expect(folder, "goal features", card["goal_features"], list(GOAL_FEATURES))
            _expect(folder, "object features", card["object_features"], list(OBJECT_FEATURES))
            _expect(folder, "input and output sizes", (config["goal_features"], config["object_features"],
                    config["n_actions"]), (len(GOAL_FEATURES), len(OBJECT_FEATURES), len(ACTIONS)))
            return ActionPlanner(**config)
        if card.get("module") == "segmentation":
            from shopvrb2.baselines.clier.perception.segmentation import CLASSES, SegmentationNet

            _expect(folder, "pixel classes", card["classes"], list(CLASSES))
            return SegmentationNet(**config)
        if card.get("module") == "attributes":
            from shopvrb2.baselines.clier.perception.attributes import ATTRIBUTES, AttributeNet

            _expect(folder, "attribute heads", sorted(card["labels"]), sorted(ATTRIBUTES))
            _expect(folder, "head sizes", config["classes"], {a: len(card["labels"][a]) for a in ATTRIBUTES})
            return AttributeNet(**config)
    except (KeyError, TypeError) as exc:
        raise CheckpointError(f"{folder}: the card lacks {exc}; retrain with 'shopvrb2 train clier'") from None
    raise CheckpointError(f"{folder}: card module {card.get('module')!r} is not one of {', '.join(MODULES)}")


def load_module(folder: Path | str, module: str) -> tuple[torch.nn.Module, dict]:
    """The model of ``module`` in ``folder`` with its card, in eval mode."""
    folder = Path(folder)
    card = read_card(folder)
    if card.get("module") != module:
        raise CheckpointError(f"{folder}: holds a {card.get('module')!r} checkpoint, expected {module!r}")
    model = _model_for(folder, card)
    tensors = load_file(folder / WEIGHTS)
    expected = {k: tuple(v.shape) for k, v in model.state_dict().items()}
    found = {k: tuple(v.shape) for k, v in tensors.items()}
    if expected != found:
        wrong = sorted(k for k in set(expected) | set(found) if expected.get(k) != found.get(k))
        raise CheckpointError(f"{folder}: weights do not match the card's shapes ({', '.join(wrong[:3])}); "
                              "retrain with 'shopvrb2 train clier'")
    model.load_state_dict(tensors)
    return model.eval(), card


def perception_folder(folder: Path | str, dataset: str, module: str) -> Path:
    """Where perception ``module`` of checkpoint ``folder`` is for episodes of ``dataset``: FOLDER/DATASET/MODULE
    when the folder has one (the shipped YCB-VRB heads are ``checkpoints/ycb-vrb/``: heads trained on one
    catalog cannot name another's objects), else FOLDER/MODULE (the default, and what ``shopvrb2 train clier
    --out FOLDER`` writes)."""
    own = Path(folder) / dataset / module
    return own if (own / CARD).is_file() and (own / WEIGHTS).is_file() else Path(folder) / module


def check_perception_dataset(folder: Path, card: dict, dataset: str) -> None:
    """Refuse attribute heads trained on another dataset's catalog (their names are not this dataset's)."""
    trained = card.get("dataset")
    if trained != dataset:
        raise CheckpointError(f"{folder}: attribute heads trained on {trained!r} cannot name {dataset!r} objects; "
                              f"train them on a {dataset} dataset ('shopvrb2 train clier --data DIR --module "
                              f"attributes') and put them in CHECKPOINT/{dataset}/ or pass that folder as --checkpoint")


def vocabularies(card: dict) -> tuple[Vocabulary, Vocabulary]:
    """(instruction words, program tokens) of a program card, in the card's order."""
    return Vocabulary.from_listed(card["instruction_words"]), Vocabulary.from_listed(card["program_tokens"])
