"""Grasp poses from an object's grasp geometry and pose: side grasps for narrow bodies, rim grasps for wide
open vessels, chosen among candidate closing directions by clearance from the neighbours and the table edge.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from shopvrb2.catalog.shapes import WALL_SEGMENTS, GraspGeometry

PAD_HALF_THICKNESS = 0.004  # the Panda finger pad along the closing axis
PAD_HALF_WIDTH = 0.008  # ... and across it
RIM_PAD_GAP = 0.012  # for a rim grasp each pad starts this far from the wall's face
HOME_YAW = math.pi / 2  # closing-axis heading of the home pose, relative to the arm's azimuth (see reference_yaw)
CANDIDATES = 24  # headings tried for round bodies and rims
#: m: under this clearance a seam of a segmented wall is as good a heading as a segment middle. The wrist
#: decides there: in a clutter-level scene boxed in by a thermos and a mug, the middle with the same zero
#: clearance collided where the seam next to it went in.
TIGHT_CLEARANCE = 0.01
AVOID_ANGLE = math.radians(40)  # a new grasp keeps its heading this far from one that collided before
#: The Panda hand's body around the grip site (m): half-length along the closing axis, half-width across it,
#: and how far above the grip site its bottom is (measured from robosuite's collision mesh).
HAND_HALF_LENGTH, HAND_HALF_WIDTH, HAND_BOTTOM = 0.104, 0.032, 0.031
#: The wrist and forearm (links 5–7) reach back from the hand towards the base above this height over the
#: grip site, within this radius of the line to the base, over this distance.
FOREARM_BOTTOM, FOREARM_RADIUS, FOREARM_REACH = 0.09, 0.06, 0.2


@dataclass(frozen=True)
class GraspPose:
    """Where the grip site goes (world frame), the closing-axis heading, and the opening to pre-shape to."""

    position: np.ndarray
    yaw: float
    opening: float  # m between the pads' travel positions before closing
    kind: str
    clearance: float  # m from the pads (and the hand, over tall neighbours) to the nearest neighbour footprint
    #: what a collision is remembered by (``plan_grasp``'s ``avoid``): the closing heading for a side grasp
    #: (a parallel gripper is the same turned by 180 degrees); for a rim grasp the direction from the object's
    #: origin to the gripped point, since the far and the near side of a rim share a heading but not a path
    avoid_key: float = 0.0
    hold_force: float | None = None  # N per finger that holds it (None: the robot's grip force)


def reference_yaw(point) -> float:
    """The closing-axis heading the arm reaches at ``point`` with its wrist (joint 7) at the home angle: the
    base joint turns towards the point and carries the hand's heading with it."""
    return HOME_YAW + math.atan2(point[1], point[0])


def _wrap_half_turn(yaw: float, reference: float) -> float:
    """The equivalent heading (a parallel gripper is symmetric under 180°) closest to ``reference``, so the
    wrist stays within ±90° of its home angle, well inside joint 7's limits."""
    return (yaw - reference + math.pi / 2) % math.pi - math.pi / 2 + reference


def _meets_segment_middles(grasp: GraspGeometry, local_yaw: float) -> bool:
    """Whether a side grasp at ``local_yaw`` closes across the middles of a segmented wall's segments."""
    if not grasp.wall_segments:
        return True
    step = 2 * math.pi / grasp.wall_segments
    return abs(math.remainder(local_yaw, step)) < 1e-6


def _candidates(grasp: GraspGeometry, position: np.ndarray, yaw: float, full_opening: float):
    """(grip point xy, closing heading, opening, whether it meets segment middles) candidates in the world
    frame."""
    if grasp.kind == "side":
        local = grasp.closing_yaws or tuple(2 * math.pi * k / CANDIDATES for k in range(CANDIDATES // 2))
        for a in local:
            yield position[:2].copy(), yaw + a, full_opening, _meets_segment_middles(grasp, a)
        return
    opening = grasp.width + 2 * (RIM_PAD_GAP + PAD_HALF_THICKNESS)
    # a revolved wall is cut into WALL_SEGMENTS convex segments: each pad meets the middle of one, never a seam
    azimuths = grasp.closing_yaws or tuple(2 * math.pi * k / WALL_SEGMENTS for k in range(WALL_SEGMENTS))
    for a in azimuths:
        if grasp.handle_yaw is not None and abs(math.remainder(a - grasp.handle_yaw, 2 * math.pi)) < grasp.handle_clearance:
            continue
        heading = yaw + a
        point = position[:2] + grasp.radius * np.array([math.cos(heading), math.sin(heading)])
        yield point, heading, opening, True


def box_distances(points: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Distances from 2-D points (shape (..., 2)) to an axis-aligned rectangle (0 inside)."""
    gap = np.maximum(0.0, np.maximum(lo - points, points - hi))
    return np.sqrt(gap[..., 0] * gap[..., 0] + gap[..., 1] * gap[..., 1])


_OUTLINE = [(a, c) for a in (-1.0, 0.0, 1.0) for c in (-1.0, 0.0, 1.0) if (a, c) != (0.0, 0.0)]


def hand_outline(points: np.ndarray, axis: np.ndarray, across: np.ndarray) -> np.ndarray:
    """Corners and edge midpoints (..., 8, 2) of the hand's footprint at grasp points (..., 2)."""
    along = np.array([a * axis * HAND_HALF_LENGTH for a, _ in _OUTLINE])
    side = np.array([c * across * HAND_HALF_WIDTH for _, c in _OUTLINE])
    return np.asarray(points)[..., None, :] + along + side


def forearm_line(points: np.ndarray) -> np.ndarray:
    """Points (..., 4, 2) of the forearm's footprint: from grasp points (..., 2) back towards the robot base."""
    points = np.asarray(points)
    back = -points / np.maximum(np.linalg.norm(points, axis=-1, keepdims=True), 1e-9)
    return points[..., None, :] + back[..., None, :] * np.linspace(0.05, FOREARM_REACH, 4)[:, None]


def plan_grasp(grasp: GraspGeometry, position: np.ndarray, yaw: float,
               obstacles: list[tuple[np.ndarray, np.ndarray, float]], table_bounds: tuple[np.ndarray, np.ndarray],
               full_opening: float = 0.08, reach: tuple[float, float] = (0.0, math.inf),
               avoid: tuple[float, ...] = ()) -> GraspPose:
    """The candidate grasp that keeps the most clearance between the finger pads and ``obstacles`` (xy
    AABBs and top heights of the other objects) and the table edge, and between the hand and every
    obstacle taller than the hand's bottom, and between the forearm and every obstacle taller than it
    hangs; grasp points within ``reach`` (horizontal distance from the base) come first, and before them
    headings more than ``AVOID_ANGLE`` from every heading in ``avoid`` (grasps that collided before); ties
    go to a heading across segment middles of a segmented wall (where the hand has ``TIGHT_CLEARANCE`` or
    more; a seam where it is clearer), then to the heading that turns the wrist least."""
    best, best_key = None, None
    grip_z = position[2] + grasp.grip_z
    lows, highs = (np.array([o[k] for o in obstacles], dtype=np.float64).reshape(-1, 2) for k in (0, 1))
    tops = np.array([o[2] for o in obstacles], dtype=np.float64)
    over_hand, over_forearm = tops > grip_z + HAND_BOTTOM, tops > grip_z + FOREARM_BOTTOM
    table_lo, table_hi = table_bounds
    for point, raw, opening, middles in _candidates(grasp, position, yaw, full_opening):
        reference = reference_yaw(point)
        heading = _wrap_half_turn(raw, reference)
        axis = np.array([math.cos(heading), math.sin(heading)])
        across = np.array([-axis[1], axis[0]])
        pads = np.array([point + sign * axis * (opening / 2 + PAD_HALF_THICKNESS) + c * across * PAD_HALF_WIDTH
                         for sign in (-1.0, 1.0) for c in (-1.0, 1.0)])
        distances = [np.concatenate([pads - table_lo, table_hi - pads], axis=1)]  # to the table edge
        if len(obstacles):
            distances.append(box_distances(pads[:, None], lows, highs))
            if over_hand.any():
                distances.append(box_distances(hand_outline(point, axis, across)[:, None], lows[over_hand], highs[over_hand]))
            if over_forearm.any():
                distances.append(box_distances(forearm_line(point)[:, None], lows[over_forearm], highs[over_forearm])
                                 - FOREARM_RADIUS)
        clearance = float(min(d.min() for d in distances))
        reachable = reach[0] <= float(np.hypot(*point)) <= reach[1]
        key_angle, period = (raw, 2 * math.pi) if grasp.kind == "rim" else (heading, math.pi)
        fresh = all(abs(math.remainder(key_angle - a, period)) > AVOID_ANGLE for a in avoid)
        preferred = middles or clearance < TIGHT_CLEARANCE
        key = (fresh, reachable, round(min(clearance, 0.05), 3), preferred, -abs(heading - reference))
        if best_key is None or key > best_key:
            best_key = key
            best = GraspPose(np.array([point[0], point[1], grip_z]), heading, opening, grasp.kind,
                             float(clearance), key_angle, grasp.hold_force)
    if best is None:
        raise ValueError("grasp geometry has no admissible candidate")
    return best
