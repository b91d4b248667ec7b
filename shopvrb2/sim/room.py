"""Whether a table part has room for the objects a ``move_to`` task carries there.

The generator asks this before it poses such a task, so that a crowded half (6–8 objects on the clutter
level) never makes a task that no agent can carry out. Two tests, the cheap one first:

- :func:`table_part_has_room`, on the settled layout before any grasp: each object to move gets, one after
  another, the spot of the named half that :func:`shopvrb2.sim.primitives.free_spot` would rank first, as
  a disk around its footprint; the half has room when every such spot keeps ``ROOM_CLEARANCE`` from the
  neighbours and the hand and the forearm, placed as the grasp ``approach`` plans holds the object, keep
  ``PART_CLEARANCE`` from the tall ones. Of 200 crowded hand-built halves it passed 75, and ``move`` found a
  spot in every one (``docs/levels.md``, "Room on a table part").
- :func:`move_finds_spots`, where the first says no: the benchmark's own primitives carry each object there
  with the grasp any agent's ``approach`` gets, and ``move(side)`` is asked for its spot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import cached_property

import mujoco
import numpy as np

from shopvrb2.catalog.shapes import GraspGeometry
from shopvrb2.records import Action
from shopvrb2.sim import grasp as gripper
from shopvrb2.sim.checks import wholly_on_side
from shopvrb2.sim.primitives import (
    GRASP_REACH,
    MIN_SPOT_CLEARANCE,
    PLACE_REACH,
    REACH,
    SIDE_MARGIN,
    SPOT_MIDDLE,
    SPOT_ROOM_CAP,
    TABLE_HI,
    TABLE_LO,
    ZONE_X,
    ZONE_Y,
    ZONES,
    execute,
)
from shopvrb2.sim.simulation import Simulation
from shopvrb2.world.assembly import World
from shopvrb2.world.staging import object_pose, world_aabb, world_outline, world_yaw

#: m between a spot's disk and any neighbour's footprint: ``free_spot``'s 8 mm and a finger's 2 cm band
#: outside a round neighbour's rim, with margin
ROOM_CLEARANCE = MIN_SPOT_CLEARANCE + 0.028
#: m the hand and the forearm keep from a tall neighbour: ``free_spot``'s 8 mm and 1.5 cm for what the arm
#: nudges on its way in (a neighbour moved 1.3 cm towards the forearm in a crowded hand-built half)
PART_CLEARANCE = MIN_SPOT_CLEARANCE + 0.015
ROOM_GRID = 0.01  # m


@dataclass(frozen=True)
class Footprint:
    """What the room test knows of one object: its world xy points and box, its origin and heading, and
    how a grasp holds it (None: not graspable)."""

    outline: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    origin: np.ndarray
    yaw: float
    grasp: GraspGeometry | None

    @cached_property
    def disk(self) -> tuple[np.ndarray, float]:
        """(centre, radius) of the disk about the middle of its xy box that holds all of its outline."""
        centre = (self.lo[:2] + self.hi[:2]) / 2
        return centre, float(np.max(np.linalg.norm(self.outline - centre, axis=1)))

    def moved_to(self, origin: np.ndarray) -> Footprint:
        """The same object standing with its origin at ``origin`` (xy), its heading kept."""
        shift = np.append(origin - self.origin[:2], 0.0)
        return replace(self, outline=self.outline + shift[:2], lo=self.lo + shift, hi=self.hi + shift,
                       origin=self.origin + shift)


def layout_footprints(world: World, data: mujoco.MjData, slots: list[int]) -> list[Footprint]:
    """The footprints of the objects staged in ``slots`` (in scene order)."""
    out = []
    for slot in slots:
        lo, hi = world_aabb(world, data, slot)
        out.append(Footprint(world_outline(world, data, slot), lo, hi, object_pose(world, data, slot)[0],
                             world_yaw(world, data, slot), world.slots[slot].grasp))
    return out


def _gaps(points: np.ndarray, radius: float, other: Footprint) -> np.ndarray:
    """Distances from disks of ``radius`` at ``points`` to a neighbour's footprint, from below: the larger of
    the gap to its containing disk and the gap to its box."""
    centre, r = other.disk
    to_disk = np.linalg.norm(points - centre, axis=1) - r
    return np.maximum(to_disk, gripper.box_distances(points, other.lo[:2], other.hi[:2])) - radius


def _planned_hand(mover: Footprint, others: list[Footprint]) -> tuple[np.ndarray, np.ndarray, float]:
    """(the object's origin minus the grip site in xy, the hand's closing axis, the grip site's height over
    the object's base) of the grasp ``approach`` plans on this layout; the hand keeps both while it carries."""
    obstacles = [(f.lo[:2], f.hi[:2], float(f.hi[2])) for f in others]
    grasp = gripper.plan_grasp(mover.grasp, mover.origin, mover.yaw, obstacles, (TABLE_LO, TABLE_HI), reach=GRASP_REACH)
    axis = np.array([math.cos(grasp.yaw), math.sin(grasp.yaw)])
    return mover.origin[:2] - grasp.position[:2], axis, float(grasp.position[2] - mover.lo[2])


def _spot_gaps(spots: np.ndarray, mover: Footprint, others: list[Footprint]) -> np.ndarray:
    """Per spot (the object's origin put there), the least room (m) it leaves: its disk to every neighbour,
    the hand (as planned, within its reach) to every neighbour taller than the hand's bottom and the forearm
    to every one taller than it hangs, each less what that part keeps clear of it (-inf out of reach). The
    hand and the forearm are tested only where the disk has ``ROOM_CLEARANCE``."""
    radius = mover.disk[1]
    gap = np.min([_gaps(spots, radius, other) for other in others], axis=0) if others else np.full(len(spots), 1.0)
    roomy = np.flatnonzero(gap >= ROOM_CLEARANCE)
    if not len(roomy):
        return gap
    offset, axis, grip = _planned_hand(mover, others)
    hands = spots[roomy] - offset
    reach = np.hypot(hands[:, 0], hands[:, 1])
    near = np.where((REACH[0] <= reach) & (reach <= PLACE_REACH), gap[roomy], -np.inf)
    hand, forearm = gripper.hand_outline(hands, axis, np.array([-axis[1], axis[0]])), gripper.forearm_line(hands)
    extra = ROOM_CLEARANCE - PART_CLEARANCE  # the hand's and the forearm's gaps ranked as the disk's
    for other in others:
        top, lo, hi = float(other.hi[2] - mover.lo[2]), other.lo[:2], other.hi[:2]
        if top > grip + gripper.HAND_BOTTOM:
            near = np.minimum(near, gripper.box_distances(hand, lo, hi).min(axis=1) + extra)
        if top > grip + gripper.FOREARM_BOTTOM:
            near = np.minimum(near, gripper.box_distances(forearm, lo, hi).min(axis=1) - gripper.FOREARM_RADIUS + extra)
    gap[roomy] = near
    return gap


def table_part_has_room(footprints: list[Footprint], targets: list[int], side: str) -> bool:
    """Whether each object of ``targets`` (indices into ``footprints``) not yet wholly on ``side``'s half can
    be put down there, in turn, with the grasp ``approach`` plans for it, within the hand's reach and
    ``ROOM_CLEARANCE`` clear of every other object (the ones put down before it included), the hand and the
    forearm clear of the tall ones."""
    x, y = (g.ravel() for g in np.meshgrid(np.arange(ZONE_X[0], ZONE_X[1] + 1e-9, ROOM_GRID),
                                           np.arange(ZONE_Y[0], ZONE_Y[1] + 1e-9, ROOM_GRID), indexing="ij"))
    points = np.column_stack([x, ZONES[side] * y])
    placed = list(footprints)
    for i in [i for i in targets if not (ZONES[side] * footprints[i].outline[:, 1] > 0).all()]:
        mover = footprints[i]
        if mover.grasp is None:
            return False
        # the object's footprint relative to its origin, wholly on the half
        below, above = mover.outline.min(axis=0) - mover.origin[:2], mover.outline.max(axis=0) - mover.origin[:2]
        on_half = points[:, 1] + below[1] > SIDE_MARGIN if ZONES[side] > 0 else points[:, 1] + above[1] < -SIDE_MARGIN
        spots = points[on_half]
        if not len(spots):
            return False
        gap = _spot_gaps(spots, mover, [f for j, f in enumerate(placed) if j != i])
        if gap.max() < ROOM_CLEARANCE:
            return False
        # free_spot's choice: the most room up to SPOT_ROOM_CAP, then the nearest to the middle of the half
        room = np.minimum(gap, SPOT_ROOM_CAP).round(3)
        middle = -np.hypot(spots[:, 0] - SPOT_MIDDLE[0], np.abs(spots[:, 1]) - SPOT_MIDDLE[1])
        placed[i] = mover.moved_to(spots[np.lexsort((middle, room))[-1]])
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
