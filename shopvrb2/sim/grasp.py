"""Grasp poses from an object's grasp geometry and pose: side grasps for narrow bodies, rim grasps for wide
open vessels, chosen among candidate closing directions by clearance from the neighbours and the table edge.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from shopvrb2.catalog.shapes import GraspGeometry

PAD_HALF_THICKNESS = 0.004  # the Panda finger pad along the closing axis
PAD_HALF_WIDTH = 0.008  # ... and across it
RIM_PAD_GAP = 0.012  # for a rim grasp each pad starts this far from the wall's face
HOME_YAW = math.pi / 2  # closing-axis heading of the home pose; candidates stay within ±90° of it (joint 7 limits)
CANDIDATES = 24  # headings tried for round bodies and rims


@dataclass(frozen=True)
class GraspPose:
    """Where the grip site goes (world frame), the closing-axis heading, and the opening to pre-shape to."""

    position: np.ndarray
    yaw: float
    opening: float  # m between the pads' travel positions before closing
    kind: str
    clearance: float  # m from the pads' swept boxes to the nearest neighbour footprint


def _wrap_half_turn(yaw: float) -> float:
    """The equivalent heading (a parallel gripper is symmetric under 180°) closest to ``HOME_YAW``."""
    return (yaw - HOME_YAW + math.pi / 2) % math.pi - math.pi / 2 + HOME_YAW


def _candidates(grasp: GraspGeometry, position: np.ndarray, yaw: float, full_opening: float):
    """(grip point xy, closing heading, opening) candidates in the world frame."""
    if grasp.kind == "side":
        local = grasp.closing_yaws or tuple(2 * math.pi * k / CANDIDATES for k in range(CANDIDATES // 2))
        for a in local:
            yield position[:2].copy(), yaw + a, full_opening
        return
    opening = grasp.width + 2 * (RIM_PAD_GAP + PAD_HALF_THICKNESS)
    azimuths = grasp.closing_yaws or tuple(2 * math.pi * k / CANDIDATES for k in range(CANDIDATES))
    for a in azimuths:
        if grasp.handle_yaw is not None and abs(math.remainder(a - grasp.handle_yaw, 2 * math.pi)) < grasp.handle_clearance:
            continue
        heading = yaw + a
        point = position[:2] + grasp.radius * np.array([math.cos(heading), math.sin(heading)])
        yield point, heading, opening


def _box_distance(point: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> float:
    """Distance from a 2-D point to an axis-aligned rectangle (0 inside)."""
    return float(np.linalg.norm(np.maximum(0.0, np.maximum(lo - point, point - hi))))


def plan_grasp(grasp: GraspGeometry, position: np.ndarray, yaw: float, obstacles: list[tuple[np.ndarray, np.ndarray]],
               table_bounds: tuple[np.ndarray, np.ndarray], full_opening: float = 0.08) -> GraspPose:
    """The candidate grasp whose finger pads keep the most clearance from ``obstacles`` (xy AABBs of the
    other objects) and the table edge; ties go to the heading closest to the home heading."""
    best, best_key = None, None
    for point, heading, opening in _candidates(grasp, position, yaw, full_opening):
        heading = _wrap_half_turn(heading)
        axis = np.array([math.cos(heading), math.sin(heading)])
        across = np.array([-axis[1], axis[0]])
        clearance = math.inf
        for sign in (-1.0, 1.0):
            pad = point + sign * axis * (opening / 2 + PAD_HALF_THICKNESS)
            corners = [pad + c * across * PAD_HALF_WIDTH for c in (-1.0, 1.0)]
            for lo, hi in obstacles:
                clearance = min(clearance, *(_box_distance(c, lo, hi) for c in corners))
            lo, hi = table_bounds
            clearance = min(clearance, *(float(np.min(np.concatenate([c - lo, hi - c]))) for c in corners))
        key = (round(min(clearance, 0.05), 3), -abs(heading - HOME_YAW))
        if best_key is None or key > best_key:
            best_key = key
            best = GraspPose(np.array([point[0], point[1], position[2] + grasp.grip_z]), heading, opening, grasp.kind,
                             float(clearance))
    if best is None:
        raise ValueError("grasp geometry has no admissible candidate")
    return best
