"""Whether a table part has room for the objects a ``move_to`` task carries there.

The generator asks this before it poses such a task, so that a crowded half (6–8 objects on the clutter
level) never makes a task that no agent can carry out. Two tests, the cheap one first:

- :func:`table_part_has_room`, on the settled layout before any grasp: each object to move gets, one after
  another, the spot of the named half that :func:`shopvrb2.sim.primitives.free_spot` would rank first, as
  a disk around its footprint; the half has room when every such spot keeps ``ROOM_CLEARANCE`` from the
  neighbours. ``free_spot`` itself also keeps the hand (21 cm along its closing axis), the forearm and the
  fingers clear, which depend on the grasp; over 280 crowded hand-built halves, no layout this test passed
  left ``move`` without a spot (``docs/levels.md``, "Room on a table part").
- :func:`move_finds_spots`, where the first says no: the benchmark's own primitives carry each object there
  with the grasp any agent's ``approach`` gets, and ``move(side)`` is asked for its spot.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from shopvrb2.records import Action
from shopvrb2.sim.checks import wholly_on_side
from shopvrb2.sim.grasp import (
    FOREARM_BOTTOM,
    FOREARM_RADIUS,
    HAND_BOTTOM,
    HAND_HALF_LENGTH,
    box_distances,
    forearm_line,
)
from shopvrb2.sim.primitives import (
    MIN_SPOT_CLEARANCE,
    PLACE_REACH,
    REACH,
    SIDE_MARGIN,
    ZONE_X,
    ZONE_Y,
    ZONES,
    execute,
)
from shopvrb2.sim.simulation import Simulation
from shopvrb2.world.assembly import World
from shopvrb2.world.staging import world_aabb, world_outline

#: m between a spot's disk and any neighbour's footprint: ``free_spot``'s 8 mm and a finger's 2 cm band
#: outside a round neighbour's rim
ROOM_CLEARANCE = MIN_SPOT_CLEARANCE + 0.028
ROOM_GRID = 0.01  # m


@dataclass(frozen=True)
class Footprint:
    """What the room test knows of one object: its world xy points, its top over the table (m), and the
    height over its base a grasp holds it at (m; None: not graspable)."""

    outline: np.ndarray
    top: float
    grip_height: float | None


def layout_footprints(world: World, data: mujoco.MjData, slots: list[int]) -> list[Footprint]:
    """The footprints of the objects staged in ``slots`` (in scene order)."""
    out = []
    for slot in slots:
        lo, hi = world_aabb(world, data, slot)
        grasp = world.slots[slot].grasp
        out.append(Footprint(world_outline(world, data, slot), float(hi[2] - lo[2]), grasp.grip_z if grasp else None))
    return out


def _disk(outline: np.ndarray) -> tuple[np.ndarray, float]:
    """(centre, radius) of the disk about the middle of an xy outline's box that holds all of it."""
    centre = (outline.min(axis=0) + outline.max(axis=0)) / 2
    return centre, float(np.max(np.linalg.norm(outline - centre, axis=1)))


def _gaps(points: np.ndarray, radius: float, outline: np.ndarray) -> np.ndarray:
    """Distances from disks of ``radius`` at ``points`` to a neighbour's footprint, from below: the larger of
    the gap to its containing disk and the gap to its box."""
    centre, r = _disk(outline)
    to_disk = np.linalg.norm(points - centre, axis=1) - r
    to_box = box_distances(points, outline.min(axis=0), outline.max(axis=0))
    return np.maximum(to_disk, to_box) - radius


def _spot_gaps(spots: np.ndarray, mover: Footprint, others: list[Footprint]) -> np.ndarray:
    """Per spot, the least room (m) the mover put down there leaves: its disk to every neighbour, the hand
    (at any heading, anywhere over the mover) to every neighbour taller than the hand's bottom, and the
    forearm to every one taller than the forearm's, each less what that part must keep clear of it."""
    _, radius = _disk(mover.outline)
    grip = mover.grip_height or 0.0
    hand_reach = HAND_HALF_LENGTH + radius  # the grip site lies over the object; the hand turns with the grasp
    forearm = forearm_line(spots)
    gap = np.full(len(spots), np.inf)
    for other in others:
        gap = np.minimum(gap, _gaps(spots, radius, other.outline))
        if other.top > grip + HAND_BOTTOM:
            gap = np.minimum(gap, _gaps(spots, hand_reach, other.outline) + ROOM_CLEARANCE - MIN_SPOT_CLEARANCE)
        if other.top > grip + FOREARM_BOTTOM:
            lo, hi = other.outline.min(axis=0), other.outline.max(axis=0)
            to_forearm = box_distances(forearm, lo, hi).min(axis=1) - FOREARM_RADIUS - radius
            gap = np.minimum(gap, to_forearm + ROOM_CLEARANCE - MIN_SPOT_CLEARANCE)
    return gap


def table_part_has_room(footprints: list[Footprint], targets: list[int], side: str) -> bool:
    """Whether each object of ``targets`` (indices into ``footprints``) not yet wholly on ``side``'s half can
    be put down there, in turn, within the hand's reach and ``ROOM_CLEARANCE`` clear of every other object
    (the ones put down before it included), with the hand and the forearm clear of the tall ones."""
    x, y = (g.ravel() for g in np.meshgrid(np.arange(ZONE_X[0], ZONE_X[1] + 1e-9, ROOM_GRID),
                                           np.arange(ZONE_Y[0], ZONE_Y[1] + 1e-9, ROOM_GRID), indexing="ij"))
    points = np.column_stack([x, ZONES[side] * y])
    reach = np.hypot(points[:, 0], points[:, 1])
    points = points[(REACH[0] <= reach) & (reach <= PLACE_REACH)]
    placed = list(footprints)
    for i in [i for i in targets if not (ZONES[side] * footprints[i].outline[:, 1] > 0).all()]:
        centre, radius = _disk(footprints[i].outline)
        spots = points[ZONES[side] * points[:, 1] - radius > SIDE_MARGIN]
        if not len(spots):
            return False
        gap = _spot_gaps(spots, footprints[i], [f for j, f in enumerate(placed) if j != i])
        if gap.max() < ROOM_CLEARANCE:
            return False
        # free_spot's choice: the most room up to 6 cm, then the nearest to the middle of the half
        room = np.minimum(gap, 0.06).round(3)
        middle = -np.hypot(spots[:, 0] - 0.5, np.abs(spots[:, 1]) - 0.19)
        best = spots[np.lexsort((middle, room))[-1]]
        placed[i] = Footprint(footprints[i].outline - centre + best, footprints[i].top, footprints[i].grip_height)
    return True


def move_finds_spots(sim: Simulation, targets: list[int], side: str) -> bool:
    """Whether ``move(side)`` finds a spot for each of ``targets`` not yet wholly on the half, carried there
    in turn as the oracle does (approach, close, lift, move, lower, open) on ``sim`` (reset to the scene).
    Only room is asked: a primitive that fails for another reason ends the test with True."""
    for i in targets:
        if wholly_on_side(sim, i, side):
            continue
        steps = [Action(primitive=p, target=i) for p in ("approach", "close_gripper", "lift")]
        steps += [Action(primitive="move", side=side), Action(primitive="lower", target=i), Action(primitive="open_gripper")]
        for action in steps:
            result = execute(sim, action)
            if not result.success:
                return not (action.side and result.reason == "unreachable")
    return True
