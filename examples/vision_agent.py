"""vision_agent.py: a minimal vision-track agent. It weighs one object named by its colour, seen in RGB-D.

Decode the frames, back-project every pixel with the documented intrinsics (EpisodeInfo.camera describes
the frames sent), keep what stands above the table, split it into blobs, pick the blob of the colour the
instruction names and send it as a TargetEstimate. Other tasks it gives up on (the success table shows
what a real perception module has to add). Run: shopvrb2 evaluate examples/vision_agent.py --track vision
"""

from __future__ import annotations

import sys
from pathlib import Path

import cv2
import numpy as np

from shopvrb2.catalog import COLOURS
from shopvrb2.evaluator.protocol import answer, done, give_up, primitive
from shopvrb2.records import TargetEstimate

sys.path.insert(0, str(Path(__file__).resolve().parent))
from state_agent import parse  # noqa: E402  (the instruction parser of the state-track example)

ABOVE_TABLE_M = 0.004  # depth is in whole millimetres; the table top is z = 0
MIN_PIXELS = 40


def decode(observation) -> tuple[np.ndarray, np.ndarray]:
    """RGB (H, W, 3) uint8 and depth in metres (H, W); cv2 decodes colour as BGR, depth needs IMREAD_UNCHANGED."""
    bgr = cv2.imdecode(np.frombuffer(observation.rgb, np.uint8), cv2.IMREAD_COLOR)
    depth_mm = cv2.imdecode(np.frombuffer(observation.depth, np.uint8), cv2.IMREAD_UNCHANGED)  # uint16, 0 = no hit
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), depth_mm.astype(np.float64) / 1000.0


def back_project(camera, depth: np.ndarray) -> np.ndarray:
    """World coordinates (H, W, 3) of every pixel: pinhole intrinsics, then the inverse of world_to_camera."""
    v, u = np.indices(depth.shape)
    camera_points = np.stack([(u - camera.cx) * depth / camera.fx, (v - camera.cy) * depth / camera.fy, depth], -1)
    world_to_camera = np.asarray(camera.world_to_camera).reshape(4, 4)
    rotation, translation = world_to_camera[:3, :3], world_to_camera[:3, 3]
    return (camera_points - translation) @ rotation  # R^T (p - t), row-wise


def colour_name(rgb: np.ndarray) -> str:
    """The catalog colour nearest to a pixel colour, compared in CIE Lab with lightness at half weight."""
    def lab(c):
        return cv2.cvtColor(np.uint8([[c]]), cv2.COLOR_RGB2LAB)[0, 0].astype(float) * (0.5, 1, 1)
    return min(COLOURS, key=lambda name: np.linalg.norm(lab(COLOURS[name]) - lab(rgb)))


def blobs(camera, observation) -> list[tuple[str, TargetEstimate]]:
    """(colour, estimate) of each connected region standing above the table, in front of the robot."""
    rgb, depth = decode(observation)
    points = back_project(camera, depth)
    solid = (depth > 0) & (points[..., 2] > ABOVE_TABLE_M) & (points[..., 2] < 0.3) & (points[..., 0] > 0.2)
    count, labels = cv2.connectedComponents(solid.astype(np.uint8))
    found = []
    for k in range(1, count):
        mask = labels == k
        if mask.sum() < MIN_PIXELS:
            continue
        xyz = points[mask]
        lo, hi = np.percentile(xyz, 5, axis=0), np.percentile(xyz, 95, axis=0)
        centre = (lo[:2] + hi[:2]) / 2
        size = (hi[0] - lo[0], hi[1] - lo[1], hi[2])  # the top is seen, the bottom stands on the table
        found.append((colour_name(np.median(rgb[mask], axis=0)),
                      TargetEstimate(position=(centre[0], centre[1], 0.0), size=size, category="")))
    return found


class Agent:
    def reset(self, episode):
        self.camera = episode.camera  # intrinsics of the frames as sent (320x240 by default)
        program = parse(episode.instruction) or []
        kinds = [node.type for node in program]
        self.colour = next((n.value for n in program if n.type == "filter_colour"), None)
        self.name = next((n.value for n in program if n.type == "filter_name"), "")
        self.supported = kinds[-1:] == ["query_weight"] and "filter_weight" not in kinds and self.colour is not None
        self.plan = iter(["move", "approach", "close_gripper", "lift", "weigh"])
        self.estimate = None

    def act(self, observation):
        if not self.supported:
            return give_up("program_error")  # only single objects named by colour, in this example
        if observation.result is not None and not observation.result.success:
            return done()  # no recovery in this example
        if observation.result is not None and observation.result.measured == "weight":
            return answer(observation.result.value)
        if self.estimate is None:
            matches = [e for colour, e in blobs(self.camera, observation) if colour == self.colour]
            if len(matches) != 1:
                return give_up("recognition_error")
            self.estimate = matches[0].model_copy(update={"category": self.name})
        step = next(self.plan)
        return primitive(step, estimate=self.estimate) if step in ("move", "approach") else primitive(step)
