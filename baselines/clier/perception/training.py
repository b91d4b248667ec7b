"""The training setups of the perception modules, plugged into CLIER's training loop (``train.py``):
``segmentation`` (per-pixel class + boundary on keyframes, kept by recall at IoU 0.5 on val) and
``attributes`` (crops of the keyframes' ground-truth masks, and with ``proposals`` also of a trained
segmentation head's masks matched to them, as Mask R-CNN trains its heads on proposals: the masks the head
sees at run time; kept by the lowest attribute accuracy on val).
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch
from torch.nn import functional as F

from shopvrb2.baselines.clier.checkpoint import WEIGHTS, load_module
from shopvrb2.baselines.clier.perception import samples
from shopvrb2.baselines.clier.perception.attributes import (
    ATTRIBUTES,
    CROP,
    AttributeNet,
    crop,
    label_space,
    regression_target,
)
from shopvrb2.baselines.clier.perception.frames import network_input
from shopvrb2.baselines.clier.perception.metrics import mask_ap, mask_iou, recall_at
from shopvrb2.baselines.clier.perception.segmentation import CLASSES, SegmentationNet, group, segment, targets
from shopvrb2.errors import DatasetFileError
from shopvrb2.io.manifest import read_manifest

TRAIN_EVERY, VAL_EVERY = 2, 3  # keyframes of one episode change little: every other one is kept
PROPOSAL_IOU = 0.5  # a proposal takes the attributes of the ground-truth mask it overlaps this much
ATTRIBUTE_EVERY = 3  # attributes do not change within an episode at all
MIN_CROP_PIXELS = 40
BOUNDARY_WEIGHT = 20.0  # boundary pixels are about 1 % of object pixels
WIDTH = 12  # the U-Net base width of newly trained segmentation heads (a head's own is in its config)
PATCH = (64, 96)  # segmentation trains on random patches of the half-resolution frames (fully convolutional)


def _segmentation_arrays(root: str, split: str, every: int, keep_frames: bool):
    inputs, classes, boundaries, truth, held = [], [], [], [], []
    for frame in samples.frames(root, split, every):
        inputs.append(network_input(frame.rgb, frame.depth, frame.points).astype(np.float16))
        cls, boundary = targets(frame.instance_map(), frame.table, frame.robot)
        classes.append(cls.astype(np.uint8))
        boundaries.append(boundary.astype(np.uint8))
        if keep_frames:  # what the validation's grouping needs
            truth.append([m for m in frame.masks if m.any()])
            held.append((frame.points, frame.depth))
    if not inputs:
        raise DatasetFileError(f"{root}: no keyframes with masks in split {split!r}")
    return np.stack(inputs), np.stack(classes), np.stack(boundaries), truth, held


def segmentation_scores(model: SegmentationNet, inputs: np.ndarray, truth, geometry) -> dict[str, float]:
    """Recall at IoU 0.5 (all masks, and masks of >= 50 pixels) and COCO mask AP of the grouped output."""
    predicted = []
    with torch.no_grad():
        for k in range(len(inputs)):
            logits = model(torch.from_numpy(inputs[k:k + 1].astype(np.float32)))[0].numpy()
            predicted.append([(i.mask, i.score) for i in group(logits, *geometry[k])])
    masks = [[m for m, _ in p] for p in predicted]
    large = [[g for g in gts if g.sum() >= 50] for gts in truth]
    return {"val_recall50": recall_at(truth, masks), "val_recall50_50px": recall_at(large, masks),
            **{f"val_{k}": v for k, v in mask_ap(truth, predicted).items()}}


def segmentation_setup(settings) -> tuple[Callable[[], torch.nn.Module], object, dict]:
    from shopvrb2.baselines.clier.train import Batches

    x, cls, boundary, _, _ = _segmentation_arrays(settings.data, "train", TRAIN_EVERY, False)
    vx, _, _, vtruth, vgeometry = _segmentation_arrays(settings.data, "val", VAL_EVERY, True)
    tensors = (torch.from_numpy(x), torch.from_numpy(cls), torch.from_numpy(boundary))

    def loss(model, batch):
        inputs, c, b = batch
        generator = torch.Generator().manual_seed(int(c.sum()) * 7919 + settings.seed)
        y0 = int(torch.randint(0, inputs.shape[2] - PATCH[0] + 1, (1,), generator=generator))
        x0 = int(torch.randint(0, inputs.shape[3] - PATCH[1] + 1, (1,), generator=generator))
        window = (..., slice(y0, y0 + PATCH[0]), slice(x0, x0 + PATCH[1]))
        inputs, c, b = inputs[window], c[window], b[window]
        out = model(inputs.float())
        c = c.long()
        is_object = (c == CLASSES.index("object")).float()
        edge = F.binary_cross_entropy_with_logits(out[:, -1], b.float(), reduction="none",
                                                  pos_weight=torch.tensor(BOUNDARY_WEIGHT))
        return F.cross_entropy(out[:, :-1], c) + (edge * is_object).sum() / is_object.sum().clamp(min=1.0)

    card = {"classes": list(CLASSES), "train_examples": len(x), "val_examples": len(vx),
            "frame_size": [int(x.shape[3] * 2), int(x.shape[2] * 2)]}
    return (lambda: SegmentationNet(WIDTH), Batches(tensors, loss, lambda m: segmentation_scores(m, vx, vtruth, vgeometry),
                                               ("val_recall50",)), card)


def _matched_proposals(proposer: SegmentationNet, frame) -> list[tuple[int, np.ndarray]]:
    """(object index, mask) of each of the head's masks that overlaps a ground-truth mask with IoU >= PROPOSAL_IOU."""
    matched = []
    for instance in segment(proposer, network_input(frame.rgb, frame.depth, frame.points), frame.points, frame.depth):
        ious = [mask_iou(instance.mask, m) for m in frame.masks]
        best = int(np.argmax(ious)) if ious else -1
        if best >= 0 and ious[best] >= PROPOSAL_IOU:
            matched.append((best, instance.mask))
    return matched


def _attribute_arrays(root: str, split: str, every: int, labels: dict[str, list[str]],
                      proposer: SegmentationNet | None = None):
    images, extras, y, regression = [], [], [], []
    for frame in samples.frames(root, split, every):
        masks = list(enumerate(frame.masks)) + (_matched_proposals(proposer, frame) if proposer else [])
        for i, mask in masks:
            if mask.sum() < MIN_CROP_PIXELS:
                continue
            c = crop(frame.rgb, frame.depth, frame.points, mask, CROP)
            o = frame.objects[i]
            images.append(c.image)
            extras.append(c.extras)
            y.append([labels[a].index(getattr(o, a)) for a in ATTRIBUTES])
            regression.append(regression_target(frame.camera, frame.keyframe.objects[i].position, o.bbox, c.box))
    if not images:
        raise DatasetFileError(f"{root}: no object crops in split {split!r}")
    return (torch.from_numpy(np.stack(images)), torch.from_numpy(np.stack(extras)),
            torch.from_numpy(np.asarray(y, np.int64)), torch.from_numpy(np.stack(regression)))


def attribute_scores(model: AttributeNet, data) -> dict[str, float]:
    """Accuracy of every attribute head and the mean error of the regressed outputs."""
    image, extras, y, regression = data
    with torch.no_grad():
        logits, out = model(image, extras)
    scores = {f"val_{a}_accuracy": float((logits[a].argmax(1) == y[:, k]).float().mean()) for k, a in enumerate(ATTRIBUTES)}
    scores["val_min_accuracy"] = min(scores.values())
    scores["val_pixel_error_crop"] = float((out[:, :2] - regression[:, :2]).norm(dim=1).median())
    return scores


def attributes_setup(settings) -> tuple[Callable[[], torch.nn.Module], object, dict]:
    from shopvrb2.baselines.clier.train import Batches

    labels = label_space(read_manifest(settings.data).dataset)
    proposer = load_module(Path(settings.proposals), "segmentation")[0].eval() if settings.proposals else None
    train = _attribute_arrays(settings.data, "train", ATTRIBUTE_EVERY, labels, proposer)
    val = _attribute_arrays(settings.data, "val", VAL_EVERY, labels, proposer)

    def loss(model, batch):
        image, extras, y, regression = batch
        logits, out = model(image, extras)
        return sum(F.cross_entropy(logits[a], y[:, k]) for k, a in enumerate(ATTRIBUTES)) + 5 * F.smooth_l1_loss(out, regression, beta=0.05)

    card = {"labels": labels, "train_examples": len(train[0]), "val_examples": len(val[0])}
    if proposer is not None:
        card["proposals_weights_sha256"] = hashlib.sha256((Path(settings.proposals) / WEIGHTS).read_bytes()).hexdigest()
    return (lambda: AttributeNet({a: len(labels[a]) for a in ATTRIBUTES}, crop=CROP),
            Batches(train, loss, lambda m: attribute_scores(m, val), ("val_min_accuracy",)), card)
