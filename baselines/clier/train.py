"""Training CLIER's modules from a dataset's public splits: deterministic on CPU for a seed, resumable.

Each module trains for a fixed number of epochs on the train split and keeps the weights of the epoch with
the best validation metrics (program: exact match of the greedy program, ties broken by the exact match on
val instructions with words hidden and unknown words inserted; planner: next-action accuracy, target
included, ties broken by the same accuracy on the retry keyframes alone, which weigh ``retry_weight`` in
the planner's loss, then by the val log-likelihood of the labels, since the accuracies saturate). Val holds the val split's instructions and, as train does, one more per family for
each val scene drawn from the templates. Every ``save_every`` steps and at the end of each epoch the full
training state (weights, optimiser, position, best so far) is written atomically to
``OUT/MODULE/train-state.pt``; a rerun of the same command continues from there and ends with the same
bytes as an uninterrupted run. Batches come from a per-epoch permutation seeded by (seed, epoch), and the
weights are initialised from the seed alone.
"""

from __future__ import annotations

import io
import json
import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Literal

import numpy as np
import torch
from torch.nn import functional as F

from shopvrb2 import __version__
from shopvrb2.baselines.clier import data as clier_data
from shopvrb2.baselines.clier.checkpoint import write_module
from shopvrb2.baselines.clier.features import ACTIONS, GOAL_FEATURES, OBJECT_FEATURES
from shopvrb2.baselines.clier.models import ActionPlanner, ProgramGenerator
from shopvrb2.baselines.clier.tokens import (
    END,
    PAD,
    PLURAL,
    SPECIALS,
    START,
    TOKENISER,
    UNK,
    Vocabulary,
    plural_map,
    value_words,
    words,
)
from shopvrb2.errors import OutputDirError
from shopvrb2.io.layout import atomic_write_bytes
from shopvrb2.io.manifest import read_manifest

STATE = "train-state.pt"


@dataclass(frozen=True)
class TrainSettings:
    """What a training run depends on (a resume must have the same)."""

    module: str
    data: str
    fingerprint: str
    extra_data: tuple[str, ...] = ()  # program, planner: more datasets whose train/val splits are added (YCB-VRB)
    extra_fingerprints: tuple[str, ...] = ()
    seed: int = 0
    epochs: int = 30
    batch_size: int = 64
    lr: float = 2e-3
    schedule: Literal["constant", "cosine"] = "constant"  # cosine: the learning rate falls from ``lr`` to 0
    threads: int = 1
    save_every: int = 50
    resample: bool = True  # program: add instructions re-drawn from the templates for the train scenes
    paraphrase: bool = True  # program: add one re-wording per train scene with CLIER's own frames (paraphrases.yaml)
    compose: bool = True  # program: add one composed instruction per train scene (a measurement, then an action)
    word_dropout: float = 0.15  # program: share of instruction words replaced by <UNK> in training
    unk_insertion: float = 0.3  # program: chance of inserting a run of 1-4 <UNK>s, twice per instruction
    word_deletion: float = 0.05  # program: share of instruction words deleted in training
    frame_share: float = 0.25  # program: share of instructions whose frame words (no program value) are hidden ...
    frame_dropout: float = 0.5  # ... each with this chance
    retry_weight: float = 4.0  # planner: loss weight of a retry keyframe (data.episode_samples), the others 1
    proposals: str = ""  # attributes: a segmentation head's folder whose matched masks add crops (perception.training)


@dataclass
class Batches:
    """A training split as tensors, and how one batch becomes a loss."""

    tensors: tuple[torch.Tensor, ...]
    loss: Callable[[torch.nn.Module, tuple[torch.Tensor, ...]], torch.Tensor]
    validate: Callable[[torch.nn.Module], dict[str, float]]
    metrics: tuple[str, ...]  # compared in order: the first decides, the next ones break ties


def _pad(rows: list[list[int]]) -> torch.Tensor:
    out = torch.zeros((len(rows), max(map(len, rows))), dtype=torch.long)
    for i, row in enumerate(rows):
        out[i, :len(row)] = torch.tensor(row, dtype=torch.long)
    return out


def corrupt(rows: list[list[int]], unk: int, generator: torch.Generator, dropout: float, insertion: float,
            deletion: float, frame_words: frozenset[int] = frozenset(), frame_share: float = 0.0,
            frame_dropout: float = 0.0) -> list[list[int]]:
    """Instruction noise that stands in for unseen phrasings: each word is deleted with ``deletion`` or
    hidden as <UNK> with ``dropout``, and twice a run of 1-4 <UNK>s (words never seen) is inserted at a
    random place with ``insertion``. In a ``frame_share`` of the instructions the words of ``frame_words``
    (those that carry no program value) are hidden with ``frame_dropout`` instead, so the reader learns to
    get the program from the values, their number and the words it still knows. Generic: no held-out frame
    or word is needed to make it."""
    out = []
    for row in rows:
        frame = float(torch.rand(1, generator=generator)) < frame_share
        draws = torch.rand(len(row), 2, generator=generator).tolist()
        ids = [unk if d < (frame_dropout if frame and w in frame_words else dropout) else w
               for w, (x, d) in zip(row, draws, strict=True) if x >= deletion]
        for _ in range(2):
            chance, length, at = torch.rand(3, generator=generator).tolist()
            if chance < insertion:
                place = int(at * (len(ids) + 1))
                ids[place:place] = [unk] * (1 + int(length * 4))
        out.append(ids or [unk])
    return out


def program_accuracy(model: ProgramGenerator, word_vocab: Vocabulary, token_vocab: Vocabulary,
                     pairs: list[tuple[str, list[str]]], plurals: dict[str, str], batch_size: int = 256,
                     noise: Callable[[list[list[int]]], list[list[int]]] | None = None) -> float:
    """Share of instructions whose greedy program equals the ground-truth program token for token
    (``noise``: applied to the encoded instructions first)."""
    right = 0
    for start in range(0, len(pairs), batch_size):
        chunk = pairs[start:start + batch_size]
        encoded = [word_vocab.encode(words(text, plurals)) for text, _ in chunk]
        predicted = model.greedy(_pad(noise(encoded) if noise else encoded),
                                 token_vocab.index[START], token_vocab.index[END])
        right += sum(token_vocab.decode(p) == program for p, (_, program) in zip(predicted, chunk, strict=True))
    return right / max(1, len(pairs))


def _datasets(settings: TrainSettings) -> tuple[str, ...]:
    return (settings.data, *settings.extra_data)


def _program_pairs(settings: TrainSettings, split: str) -> list[tuple[str, list[str]]]:
    pairs = []
    for root in _datasets(settings):
        own = clier_data.program_pairs(root, split)
        scenes = len(own)
        if settings.resample:
            own += clier_data.resampled_pairs(root, split, settings.seed)
        if settings.paraphrase and split == "train":
            own += clier_data.paraphrased_pairs(root, split, settings.seed)
        if settings.compose and split == "train":
            own += clier_data.composed_pairs(own, scenes, settings.seed)
        pairs += own
    return pairs


def _program_setup(settings: TrainSettings) -> tuple[Callable[[], torch.nn.Module], Batches, dict]:
    train, val = _program_pairs(settings, "train"), _program_pairs(settings, "val")
    plurals = plural_map(text for text, _ in train)
    tokenised = [(words(text, plurals), program) for text, program in train]
    carriers = value_words(tokenised) | {PLURAL}
    word_vocab = Vocabulary(w for text, _ in tokenised for w in text)
    token_vocab = Vocabulary(t for _, program in train for t in program)
    sources = _pad([word_vocab.encode(text) for text, _ in tokenised])
    targets = _pad([token_vocab.encode([START, *program, END]) for _, program in train])
    unk = word_vocab.index[UNK]
    frame_words = frozenset(i for i, w in enumerate(word_vocab.tokens) if w not in carriers and w not in SPECIALS)

    def loss(model, batch):
        src, tgt = batch
        if settings.word_dropout or settings.unk_insertion or settings.word_deletion or settings.frame_share:
            generator = torch.Generator().manual_seed(int(src.sum()) * 7919 + settings.seed)
            rows = [[w for w in row if w] for row in src.tolist()]
            src = _pad(corrupt(rows, unk, generator, settings.word_dropout, settings.unk_insertion,
                               settings.word_deletion, frame_words, settings.frame_share, settings.frame_dropout))
        logits = model(src, tgt)
        return F.cross_entropy(logits.reshape(-1, logits.shape[-1]), tgt[:, 1:].reshape(-1),
                               ignore_index=token_vocab.index[PAD])

    def validate(model):
        generator = torch.Generator().manual_seed(12345)
        return {"val_exact_match": program_accuracy(model, word_vocab, token_vocab, val, plurals),
                "val_noisy_exact_match": program_accuracy(
                    model, word_vocab, token_vocab, val, plurals,
                    noise=lambda rows: corrupt(rows, unk, generator, 0.15, 0.5, 0.05)),
                "train_exact_match": program_accuracy(model, word_vocab, token_vocab, train[:200], plurals)}

    card = {"tokeniser": TOKENISER, "plurals": plurals, "value_words": sorted(carriers),
            "instruction_words": word_vocab.tokens, "program_tokens": token_vocab.tokens,
            "train_examples": len(train), "val_examples": len(val)}
    return (lambda: ProgramGenerator(len(word_vocab), len(token_vocab)),
            Batches((sources, targets), loss, validate, ("val_exact_match", "val_noisy_exact_match")), card)


def planner_accuracy(model: ActionPlanner, samples: clier_data.PlannerSamples) -> dict[str, float]:
    """Next-action accuracy (the action, and its target where it has one), action-only accuracy, the same on
    the retry keyframes, the early `done`s (a `done` where the label is not) and the log-likelihood of the labels."""
    with torch.no_grad():
        action, target = model(torch.from_numpy(samples.goal), torch.from_numpy(samples.objects),
                               torch.from_numpy(samples.mask))
        targeted = torch.from_numpy(samples.target >= 0)
        likelihood = -(F.cross_entropy(action, torch.from_numpy(samples.action)).item()
                       + (F.cross_entropy(target[targeted], torch.from_numpy(samples.target)[targeted]).item()
                          if targeted.any() else 0.0))
    action_ok = action.argmax(-1).numpy() == samples.action
    untargeted = samples.target < 0
    target_ok = untargeted | (target.argmax(-1).numpy() == samples.target)
    right = action_ok & target_ok
    done = samples.action == ACTIONS.index("done")
    return {"val_next_action_accuracy": float(np.mean(right)),
            "val_action_accuracy": float(np.mean(action_ok)),
            "val_retry_next_action_accuracy": float(np.mean(right[samples.retry])) if samples.retry.any() else 1.0,
            "val_retry_keyframes": int(samples.retry.sum()),
            "val_early_done": int(np.sum((action.argmax(-1).numpy() == ACTIONS.index("done")) & ~done)),
            "val_log_likelihood": likelihood}


def _planner_setup(settings: TrainSettings) -> tuple[Callable[[], torch.nn.Module], Batches, dict]:
    train = clier_data.concatenate([clier_data.planner_samples(root, "train") for root in _datasets(settings)])
    val = clier_data.concatenate([clier_data.planner_samples(root, "val") for root in _datasets(settings)])
    weight = np.where(train.retry, settings.retry_weight, 1.0).astype(np.float32)
    tensors = tuple(torch.from_numpy(a) for a in (train.goal, train.objects, train.mask, train.action, train.target,
                                                  weight))

    def loss(model, batch):
        goal, objects, mask, action, target, weight = batch
        action_logits, target_logits = model(goal, objects, mask)
        targeted = target >= 0
        action_loss = (F.cross_entropy(action_logits, action, reduction="none") * weight).sum() / weight.sum()
        if not targeted.any():
            return action_loss
        w = weight[targeted]
        pointer = (F.cross_entropy(target_logits[targeted], target[targeted], reduction="none") * w).sum() / w.sum()
        return action_loss + pointer

    card = {"actions": list(ACTIONS), "goal_features": list(GOAL_FEATURES), "object_features": list(OBJECT_FEATURES),
            "train_examples": len(train), "val_examples": len(val), "train_retry_examples": int(train.retry.sum())}
    return (lambda: ActionPlanner(len(GOAL_FEATURES), len(OBJECT_FEATURES), len(ACTIONS)),
            Batches(tensors, loss, lambda m: planner_accuracy(m, val),
                    ("val_next_action_accuracy", "val_retry_next_action_accuracy", "val_log_likelihood")),
            card)


def _perception_setups() -> dict:
    from shopvrb2.baselines.clier.perception.training import attributes_setup, segmentation_setup

    return {"segmentation": segmentation_setup, "attributes": attributes_setup}


SETUPS = {"program": _program_setup, "planner": _planner_setup}


def _save_state(path: Path, state: dict) -> None:
    buffer = io.BytesIO()
    torch.save(state, buffer)
    atomic_write_bytes(path, buffer.getvalue())


def learning_rate(settings: TrainSettings, step: int, total: int) -> float:
    """The learning rate of step ``step`` (0-based) of ``total``: constant, or a cosine from ``lr`` to 0."""
    if settings.schedule == "cosine":
        return settings.lr * 0.5 * (1.0 + math.cos(math.pi * step / total))
    if settings.schedule != "constant":
        raise ValueError(f"unknown learning-rate schedule {settings.schedule!r}: use constant or cosine")
    return settings.lr


def _dataset_entry(root: str, fingerprint: str) -> dict:
    manifest = read_manifest(Path(root))
    return {"dataset": manifest.dataset, "data_seed": manifest.seed, "dataset_fingerprint": fingerprint,
            "dataset_counts": manifest.counts}


def train_module(settings: TrainSettings, out: Path, command: str = "", *,
                 on_step: Callable[[int, int], None] | None = None, stop_after: int | None = None) -> dict | None:
    """Train one module into ``out/MODULE/`` and return its card (None when stopped by ``stop_after`` steps,
    which simulates an interruption for the tests). A rerun with the same settings resumes."""
    torch.use_deterministic_algorithms(True)
    torch.set_num_threads(settings.threads)
    folder = out / settings.module
    state_path = folder / STATE
    make_model, batches, card_extra = {**SETUPS, **_perception_setups()}[settings.module](settings)
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(settings.seed)
        model = make_model()
    optimiser = torch.optim.Adam(model.parameters(), lr=settings.lr)
    state = {"epoch": 0, "step": 0, "best": None, "best_epoch": -1, "best_weights": None, "seconds": 0.0, "history": []}
    if state_path.exists():
        saved = torch.load(state_path, weights_only=False)
        if saved["settings"] != asdict(settings):
            raise OutputDirError(f"{folder} holds a training run with other settings; rerun with the same ones to "
                                 "resume, or choose another --out")
        model.load_state_dict(saved["model"])
        optimiser.load_state_dict(saved["optimiser"])
        state = saved["progress"]
    n = len(batches.tensors[0])
    per_epoch = (n + settings.batch_size - 1) // settings.batch_size
    total, done_steps = settings.epochs * per_epoch, state["epoch"] * per_epoch + state["step"]
    started = time.perf_counter()
    steps_this_run = 0

    def checkpoint() -> None:
        progress = {**state, "seconds": state["seconds"] + time.perf_counter() - started}
        _save_state(state_path, {"settings": asdict(settings), "model": model.state_dict(),
                                 "optimiser": optimiser.state_dict(), "progress": progress})

    while state["epoch"] < settings.epochs:
        order = torch.randperm(n, generator=torch.Generator().manual_seed(settings.seed * 100_003 + state["epoch"]))
        model.train()
        while state["step"] < per_epoch:
            index = order[state["step"] * settings.batch_size:(state["step"] + 1) * settings.batch_size]
            loss = batches.loss(model, tuple(t[index] for t in batches.tensors))
            for group in optimiser.param_groups:
                group["lr"] = learning_rate(settings, done_steps, total)
            optimiser.zero_grad()
            loss.backward()
            torch.nn.utils.clip_grad_norm_(model.parameters(), 5.0)
            optimiser.step()
            state["step"] += 1
            done_steps += 1
            steps_this_run += 1
            if on_step:
                on_step(done_steps, total)
            if stop_after is not None and steps_this_run >= stop_after:
                checkpoint()
                return None
            if state["step"] % settings.save_every == 0:
                checkpoint()
        model.eval()
        metrics = batches.validate(model)
        state["history"].append({"epoch": state["epoch"], **metrics})
        if state["best"] is None or ([metrics[k] for k in batches.metrics]
                                     > [state["best"].get(k, -1.0) for k in batches.metrics]):
            state["best"], state["best_epoch"] = metrics, state["epoch"]
            state["best_weights"] = {k: v.clone() for k, v in model.state_dict().items()}
        state["epoch"], state["step"] = state["epoch"] + 1, 0
        checkpoint()
    model.load_state_dict(state["best_weights"])
    manifest = read_manifest(Path(settings.data))
    card = {"module": settings.module, "command": command, "data_seed": manifest.seed, "dataset": manifest.dataset,
            "dataset_fingerprint": settings.fingerprint, "dataset_counts": manifest.counts,
            "extra_datasets": [_dataset_entry(root, print_) for root, print_ in
                               zip(settings.extra_data, settings.extra_fingerprints, strict=True)],
            "training_seconds": round(state["seconds"] + time.perf_counter() - started, 1),
            "selected_epoch": state["best_epoch"], "val_metrics": state["best"], "history": state["history"],
            "settings": {k: v for k, v in asdict(settings).items()
                         if k not in ("data", "fingerprint", "extra_data", "extra_fingerprints")},
            "parameters": sum(p.numel() for p in model.parameters()), "shopvrb2_version": __version__,
            "torch_version": torch.__version__, **card_extra}
    write_module(folder, model, card)
    return json.loads((folder / "card.json").read_text())
