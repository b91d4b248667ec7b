"""Attributes of a segmented object from an RGB-D crop: name, shape, material, colour and size, and where
its bottom centre projects in the image (for transparent objects, whose depth is the table behind them).

The crop is the mask's bounding square, resampled to the head's crop size (``CROP`` pixels for new
heads), with five channels (RGB, the mask, height above the table); a few metric features ride along
(the depth-based extent, the crop's size in pixels, how much of the mask sees through to the table),
since SHOP-VRB2's size classes are metric. The class lists come from the catalog of the dataset the heads
are trained for, so a YCB-VRB run is just another ``--data``.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import torch
from torch import nn

from shopvrb2.baselines.clier.perception.frames import HEIGHT_RANGE
from shopvrb2.baselines.clier.perception.pose import SEE_THROUGH_M, Pose, estimate_pose
from shopvrb2.catalog import COLOURS, get_object_set

CROP = 32  # the crop side of newly trained heads; a head's own is in its config
LEGACY_CROP = 24  # heads whose card has no crop size were trained on 24-pixel crops
ATTRIBUTES = ("name", "shape", "material", "colour", "size")
SIZES = ("large", "medium-sized", "small")
EXTRAS = 7
REGRESSION = 5  # (du, dv) of the projected bottom centre in crop units, bbox (x, y, z) in decimetres


def label_space(dataset: str) -> dict[str, list[str]]:
    """The class names of every attribute head, from the dataset's catalog (sorted, so stable)."""
    objects = get_object_set(dataset).objects
    materials = {o.material for o in objects} | {o.alternative.material for o in objects if o.alternative}
    return {"name": sorted({o.name for o in objects}), "shape": sorted({o.shape for o in objects}),
            "material": sorted(materials), "colour": sorted(COLOURS), "size": list(SIZES)}


@dataclass(frozen=True)
class Crop:
    """A network input for one object and the square it was cut from (x0, y0, side) in frame pixels."""

    image: np.ndarray  # (5, size, size) float32
    extras: np.ndarray  # (EXTRAS,) float32
    box: tuple[float, float, float]
    pose: Pose | None  # the mask's pose as an object that is not round (its extent is among the extras)


def crop(rgb: np.ndarray, depth: np.ndarray, points: np.ndarray, mask: np.ndarray, size: int) -> Crop | None:
    """The ``size``-pixel crop of the object ``mask`` (None for an empty mask)."""
    v, u = np.nonzero(mask)
    if len(u) == 0:
        return None
    side = max(u.max() - u.min() + 1, v.max() - v.min() + 1) * 1.25 + 4
    x0, y0 = (u.max() + u.min() + 1) / 2 - side / 2, (v.max() + v.min() + 1) / 2 - side / 2
    scale = size / side
    # only the square (and a pixel around it for the interpolation) is stacked and resampled
    (wx0, wy0), (wx1, wy1) = np.maximum(np.floor([x0 - 1, y0 - 1]), 0).astype(int), np.minimum(
        np.ceil([x0 + side + 1, y0 + side + 1]), mask.shape[::-1]).astype(int)
    window = (slice(wy0, wy1), slice(wx0, wx1))
    affine = np.float32([[scale, 0, (wx0 - x0) * scale], [0, scale, (wy0 - y0) * scale]])
    height = np.where(depth[window] > 0, points[window][..., 2], 0.0).astype(np.float32)
    stack = np.dstack([rgb[window].astype(np.float32) / 255.0, mask[window].astype(np.float32),
                       np.clip(height, -0.05, HEIGHT_RANGE) / HEIGHT_RANGE])
    image = cv2.warpAffine(stack, affine, (size, size), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)
    z = points[mask][:, 2]
    pose = estimate_pose(points, mask)
    extent = pose.size if pose is not None else (0.0, 0.0, 0.0)
    extras = np.array([*(e * 10 for e in extent), side / 100, float(np.median(depth[mask])) / 2,
                       float(np.mean(z < SEE_THROUGH_M)), len(u) / 1000], np.float32)
    return Crop(image.transpose(2, 0, 1).copy(), extras, (float(x0), float(y0), float(side)), pose)


class AttributeNet(nn.Module):
    """(B, 5, crop, crop), (B, EXTRAS) → one logit vector per attribute, and the REGRESSION outputs."""

    def __init__(self, classes: dict[str, int], width: int = 24, crop: int = LEGACY_CROP) -> None:
        super().__init__()
        self.config = {"classes": dict(classes), "width": width, "crop": crop}
        w = width

        def block(cin, cout):
            return nn.Sequential(nn.Conv2d(cin, cout, 3, 1, 1, bias=False), nn.BatchNorm2d(cout), nn.ReLU(inplace=True),
                                 nn.MaxPool2d(2))
        self.features = nn.Sequential(block(5, w), block(w, 2 * w), block(2 * w, 3 * w), block(3 * w, 4 * w),
                                      nn.AdaptiveAvgPool2d(1), nn.Flatten())
        self.trunk = nn.Sequential(nn.Linear(4 * w + EXTRAS, 128), nn.ReLU(inplace=True))
        self.heads = nn.ModuleDict({k: nn.Linear(128, n) for k, n in classes.items()})
        self.regress = nn.Linear(128, REGRESSION)

    def forward(self, image: torch.Tensor, extras: torch.Tensor) -> tuple[dict[str, torch.Tensor], torch.Tensor]:
        h = self.trunk(torch.cat([self.features(image), extras], 1))
        return {k: head(h) for k, head in self.heads.items()}, self.regress(h)


def regression_target(camera, position, bbox, box: tuple[float, float, float]) -> np.ndarray:
    """(du, dv) of the projected bottom centre relative to the crop's centre, in crop sides; bbox in dm."""
    extrinsic = np.asarray(camera.world_to_camera, dtype=np.float64).reshape(4, 4)
    p = extrinsic[:3, :3] @ np.asarray(position) + extrinsic[:3, 3]
    u, v = camera.fx * p[0] / p[2] + camera.cx, camera.fy * p[1] / p[2] + camera.cy
    x0, y0, side = box
    return np.array([(u - x0) / side - 0.5, (v - y0) / side - 0.5, *(b * 10 for b in bbox)], np.float32)


def projected_pixel(outputs: np.ndarray, box: tuple[float, float, float]) -> tuple[float, float]:
    """The frame pixel (u, v) of the predicted bottom centre."""
    x0, y0, side = box
    return x0 + (outputs[0] + 0.5) * side, y0 + (outputs[1] + 0.5) * side
