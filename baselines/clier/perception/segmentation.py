"""Instance segmentation: a small encoder-decoder predicting per-pixel class and object boundaries, grouped
into instances by connected components.

The network (a four-level U-Net: 64 k parameters at width 8, 143 k at the shipped width 12) runs at half
the frame size on RGB, depth and height above the table. Its classes are background, table, robot and
object (table and robot are predicted so that they can be discarded); a second output marks object pixels
that border another object, which splits touching or stacked objects. Pixels whose point is the table's
own are never object pixels. Instances are the connected components of object pixels off the boundaries,
grown back over the boundary pixels, then brought to full resolution and, unless most of the instance
sees through to the table (glass), trimmed to pixels standing above the table.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import cv2
import numpy as np
import torch
from torch import nn

from shopvrb2.baselines.clier.perception.frames import CHANNELS, SCALE
from shopvrb2.baselines.clier.perception.pose import SEE_THROUGH_SHARE
from shopvrb2.sim.primitives import TABLE_HI, TABLE_LO

CLASSES = ("background", "table", "robot", "object")
OBJECT = CLASSES.index("object")
MIN_PIXELS = 3  # at half resolution
ABOVE_TABLE_M = 0.003
STEP_M = 0.12
SPLIT_PIXELS = 40
UNDER_TOP_M, RIM_M = 0.008, 0.01  # see table_itself


def _block(cin: int, cout: int, stride: int = 1) -> nn.Sequential:
    # group norm: the same in training (on patches) and at run time (on whole frames), unlike batch norm
    return nn.Sequential(nn.Conv2d(cin, cout, 3, stride, 1, bias=False), nn.GroupNorm(2, cout), nn.ReLU(inplace=True))


class SegmentationNet(nn.Module):
    """(B, CHANNELS, H, W) → (B, len(CLASSES) + 1, H, W): class logits and a boundary logit."""

    def __init__(self, width: int = 8) -> None:
        super().__init__()
        self.config = {"width": width}
        w = width
        self.e1 = _block(CHANNELS, w)
        self.e2 = nn.Sequential(_block(w, 2 * w, 2), _block(2 * w, 2 * w))
        self.e3 = nn.Sequential(_block(2 * w, 4 * w, 2), _block(4 * w, 4 * w))
        self.e4 = nn.Sequential(_block(4 * w, 4 * w, 2), _block(4 * w, 4 * w))
        self.d3 = _block(8 * w, 4 * w)
        self.d2 = _block(6 * w, 2 * w)
        self.d1 = _block(3 * w, w)
        self.head = nn.Conv2d(w, len(CLASSES) + 1, 1)

    @staticmethod
    def _up(x: torch.Tensor, like: torch.Tensor) -> torch.Tensor:
        return nn.functional.interpolate(x, size=like.shape[-2:], mode="nearest")

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        e1 = self.e1(x)
        e2 = self.e2(e1)
        e3 = self.e3(e2)
        e4 = self.e4(e3)
        d3 = self.d3(torch.cat([self._up(e4, e3), e3], 1))
        d2 = self.d2(torch.cat([self._up(d3, e2), e2], 1))
        d1 = self.d1(torch.cat([self._up(d2, e1), e1], 1))
        return self.head(d1)


def targets(instance: np.ndarray, table: np.ndarray, robot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Half-resolution training targets from full-resolution labels: the class map (int64) and the boundary
    map (float32: object pixels with another object among their 8 neighbours). ``instance`` is (H, W) int
    with -1 off objects."""
    sub = (slice(SCALE // 2, None, SCALE), slice(SCALE // 2, None, SCALE))
    inst = instance[sub]
    cls = np.zeros(inst.shape, np.int64)
    cls[table[sub]] = CLASSES.index("table")
    cls[robot[sub]] = CLASSES.index("robot")
    cls[inst >= 0] = OBJECT
    padded = np.pad(inst, 1, constant_values=-1)
    boundary = np.zeros(inst.shape, bool)
    h, w = inst.shape
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            other = padded[1 + dy:1 + dy + h, 1 + dx:1 + dx + w]
            boundary |= (other >= 0) & (other != inst)
    boundary &= inst >= 0
    return cls, boundary.astype(np.float32)


@dataclass(frozen=True)
class Instance:
    """One segmented object: its full-resolution mask and the network's mean object probability."""

    mask: np.ndarray
    score: float


def depth_steps(points: np.ndarray) -> np.ndarray:
    """Pixels (h, w) with a 4-neighbour whose world point lies more than ``STEP_M`` away from theirs."""
    step = np.zeros(points.shape[:2], bool)
    dx = np.linalg.norm(points[:, 1:] - points[:, :-1], axis=-1) > STEP_M
    dy = np.linalg.norm(points[1:] - points[:-1], axis=-1) > STEP_M
    step[:, 1:] |= dx
    step[:, :-1] |= dx
    step[1:] |= dy
    step[:-1] |= dy
    return step


def grow(labels: np.ndarray, region: np.ndarray, steps: int | None = None) -> np.ndarray:
    """``labels`` grown over the unlabelled pixels of ``region``, one 3x3 dilation at a time, ``steps`` times
    or until no unlabelled pixel of it is reached."""
    for _ in itertools.count() if steps is None else range(steps):
        grown = cv2.dilate(labels.astype(np.uint16), np.ones((3, 3), np.uint8)).astype(np.int32)
        reached = (labels == 0) & region & (grown > 0)
        if not reached.any():
            break
        labels = np.where(reached, grown, labels)
    return labels


def split_at_depth_steps(labels: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Split each component that a depth step cuts into two or more parts of ``SPLIT_PIXELS`` or more."""
    step = depth_steps(points)
    out = labels.copy()
    nxt = int(labels.max()) + 1
    for k in range(1, int(labels.max()) + 1):
        comp = labels == k
        inner = comp & ~step
        n, sub = cv2.connectedComponents(inner.astype(np.uint8), connectivity=4)
        if n < 3:
            continue
        sizes = np.bincount(sub[inner], minlength=n)
        big = [c for c in range(1, n) if sizes[c] >= SPLIT_PIXELS]
        if len(big) < 2:
            continue
        new = np.zeros_like(labels)
        new[sub == big[0]] = k
        for c in big[1:]:
            new[sub == c] = nxt
            nxt += 1
        new = grow(new, comp)
        new[comp & (new == 0)] = k  # what no part reaches (cut off by the step) stays with the first
        out[comp] = new[comp]
    return out


def table_itself(points: np.ndarray) -> np.ndarray:
    """Pixels whose world point is the table's own: under its top over its footprint (its sides and legs), or
    level with the top along its rim. No object can be there (objects stand on the top, inside the rim;
    glass sees through to the top, not below it); the table's front edge was taken for objects."""
    xy, z = points[..., :2], points[..., 2]
    over = np.all((xy >= TABLE_LO - RIM_M) & (xy <= TABLE_HI + RIM_M), axis=-1)
    inside = np.all((xy >= TABLE_LO + RIM_M) & (xy <= TABLE_HI - RIM_M), axis=-1)
    return over & ((z < -UNDER_TOP_M) | (~inside & (z < ABOVE_TABLE_M)))


def group(logits: np.ndarray, points: np.ndarray, depth: np.ndarray) -> list[Instance]:
    """Instances from the network's output (len(CLASSES) + 1, h, w) and the full-resolution world points."""
    probs = np.exp(logits[:-1] - logits[:-1].max(0))
    probs /= probs.sum(0)
    half = points[SCALE // 2::SCALE, SCALE // 2::SCALE][:probs.shape[1], :probs.shape[2]]
    is_object = (probs.argmax(0) == OBJECT) & ~table_itself(half)
    core = is_object & (logits[-1] < 0)
    count, labels = cv2.connectedComponents(core.astype(np.uint8), connectivity=4)
    sizes = np.bincount(labels.ravel(), minlength=count)
    keep = np.flatnonzero(sizes >= MIN_PIXELS)
    keep = keep[keep > 0]
    lut = np.zeros(count, np.int32)
    lut[keep] = np.arange(1, len(keep) + 1)
    labels = lut[labels]
    labels = grow(labels, is_object, steps=3)  # the components back over the boundary pixels
    labels = split_at_depth_steps(labels, half)
    keep = np.arange(1, labels.max() + 1)
    h, w = depth.shape
    full = cv2.resize(labels.astype(np.uint16), (w, h), interpolation=cv2.INTER_NEAREST).astype(np.int32)
    low = (depth <= 0) | (points[..., 2] < ABOVE_TABLE_M)
    found = []
    for k in range(1, len(keep) + 1):
        mask = full == k
        if low[mask].mean() < SEE_THROUGH_SHARE:  # an opaque object: drop the table pixels at its edges
            mask &= ~low
        if mask.sum() >= MIN_PIXELS * SCALE * SCALE:
            found.append(Instance(mask, float(probs[OBJECT][labels == k].mean())))
    return found


def segment(model: SegmentationNet, inputs: np.ndarray, points: np.ndarray, depth: np.ndarray) -> list[Instance]:
    """Run the network on one frame's input and group its output."""
    with torch.no_grad():
        logits = model(torch.from_numpy(inputs)[None])[0].numpy()
    return group(logits, points, depth)
