"""One keyframe's perception: segment, then per instance the attributes and the pose.

Opaque objects take the geometric pose of :mod:`pose` (depth); a glass object, or one whose mask sees
through to the table, takes its position from its silhouette (:func:`~.pose.silhouette_position`: the mask's
bottom edge on the table, half its width beyond), and its box from the attribute network's regressed
extent. Objects stand on the table: a
detection whose centre lies outside the table top (a fixture beyond its far edge) is dropped.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch

from shopvrb2.baselines.clier.perception.attributes import ATTRIBUTES, AttributeNet, crop, projected_pixel
from shopvrb2.baselines.clier.perception.frames import decode, network_input, world_points
from shopvrb2.baselines.clier.perception.pose import (
    ROUND_SHAPES,
    SEE_THROUGH_M,
    SEE_THROUGH_SHARE,
    Pose,
    estimate_pose,
    ray_to_table,
    silhouette_position,
)
from shopvrb2.baselines.clier.perception.segmentation import SegmentationNet, segment
from shopvrb2.records import Camera
from shopvrb2.sim.primitives import TABLE_HI, TABLE_LO


@dataclass(frozen=True)
class Detection:
    """A perceived object: mask, segmentation score, attributes (with their probabilities) and pose;
    ``probabilities`` has the attribute head's whole distribution (attribute → label → probability)."""

    mask: np.ndarray
    score: float
    attributes: dict[str, str]
    confidence: dict[str, float]
    pose: Pose
    probabilities: dict[str, dict[str, float]] = field(default_factory=dict)
    see_through: bool = False  # placed from its silhouette, standing on the table: its height is not measured


class Perception:
    """The trained segmentation and attribute networks with the label space of their card."""

    def __init__(self, segmentation: SegmentationNet, attributes: AttributeNet, labels: dict[str, list[str]]) -> None:
        self.segmentation, self.attributes, self.labels = segmentation.eval(), attributes.eval(), labels

    def frame(self, camera: Camera, rgb_png: bytes, depth_png: bytes) -> list[Detection]:
        rgb, depth = decode(rgb_png, depth_png)
        if (depth.shape[1], depth.shape[0]) != (camera.width, camera.height):
            camera = camera.resized(depth.shape[1], depth.shape[0])
        points = world_points(camera, depth)
        instances = segment(self.segmentation, network_input(rgb, depth, points), points, depth)
        crops = [crop(rgb, depth, points, inst.mask, self.attributes.config["crop"]) for inst in instances]
        if not instances:
            return []
        with torch.no_grad():
            logits, regressed = self.attributes(torch.from_numpy(np.stack([c.image for c in crops])),
                                                torch.from_numpy(np.stack([c.extras for c in crops])))
        regressed = regressed.numpy()
        found = []
        for k, (inst, c) in enumerate(zip(instances, crops, strict=True)):
            attrs, conf, dist = {}, {}, {}
            for name in ATTRIBUTES:
                p = torch.softmax(logits[name][k], 0)
                attrs[name], conf[name] = self.labels[name][int(p.argmax())], float(p.max())
                dist[name] = {label: float(q) for label, q in zip(self.labels[name], p.tolist(), strict=True)}
            see_through = (attrs["material"] == "glass"
                           or np.mean(points[inst.mask][:, 2] < SEE_THROUGH_M) > SEE_THROUGH_SHARE)
            round_shape = attrs["shape"] in ROUND_SHAPES
            pose = None if see_through else (estimate_pose(points, inst.mask, camera.position[:2]) if round_shape
                                             else c.pose)
            placed_on_table = pose is None
            if pose is None:
                xy = silhouette_position(camera, inst.mask)
                x, y = xy if xy is not None else ray_to_table(camera, *projected_pixel(regressed[k], c.box))
                box = tuple(float(max(b, 0.05)) / 10 for b in regressed[k][2:])
                pose = Pose((x, y, 0.0), 0.0, box)
            if np.all(np.asarray(pose.position[:2]) >= TABLE_LO) and np.all(np.asarray(pose.position[:2]) <= TABLE_HI):
                found.append(Detection(inst.mask, inst.score, attrs, conf, pose, dist, placed_on_table))
        return found
