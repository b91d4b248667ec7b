"""The primitive actions of the benchmark, executed for real on the simulated Panda.

Every primitive plans from the ground-truth simulator state at its start (``move`` and ``approach``: from
the agent's estimate of the target where the vision track set one, :meth:`Simulation.planning_pose`), runs
the control loop until its own termination condition (or its step budget), and reports success or a failure reason: ``unreachable``,
``ungraspable``, ``hand_full``, ``nothing_held``, ``grasp_missed``, ``object_dropped``, ``collision``,
``timeout`` or ``bad_target``. Grasps are friction grasps between the finger pads; nothing is attached.

Motion rules: the hand travels at a safe height (the tallest object under consideration plus what it
carries plus a margin), so other objects are avoided; it descends vertically; it turns only about the
vertical (the gripper always points down, its closing axis chosen by :mod:`shopvrb2.sim.grasp`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from shopvrb2.records import Action, PrimitiveResult
from shopvrb2.sim.grasp import (
    FOREARM_BOTTOM,
    FOREARM_RADIUS,
    HAND_BOTTOM,
    box_distances,
    forearm_line,
    hand_outline,
    plan_grasp,
    reference_yaw,
)
from shopvrb2.sim.robot import CONTROL_HZ, closing_yaw, gripper_down
from shopvrb2.sim.sensors import READING_SECONDS, stiffness_from_squeeze
from shopvrb2.sim.simulation import FINGER_1, FINGER_2, ROBOT, Simulation
from shopvrb2.world.assembly import TABLE_CENTER_X, TABLE_SIZE

HOVER = 0.08  # m above an object's top where an empty hand waits
CARRY_CLEARANCE = 0.04  # m between a carried object's bottom and the top of what it is moved over
TRAVEL_MARGIN = 0.05  # m above the tallest obstacle while travelling
LIFT_HEIGHT = 0.12  # m
LIFT_SETTLE_STEPS = 20  # control steps the hand holds the top of a lift: it ends there, not sagging by the load
RETREAT = 0.04  # m the hand backs off upwards after letting an object go
RELEASE_GAP = 0.03  # m a side grasp opens by to let go
CARRY_SPEED = 0.35  # m/s while carrying: a rim grasp holds a bowl by its edge
CARRY_ACCELERATION = 1.5  # m/s² while carrying (lift, move, lower), for the same reason
CARRYING = {"speed": CARRY_SPEED, "acceleration": CARRY_ACCELERATION}
MAX_HEIGHT = 0.55  # m: the highest the grip site is sent
REACH = (0.27, 0.80)  # m: horizontal distance from the robot base the hand can work at, pointing down
ZONES = {"left": -1.0, "right": 1.0}  # sign of y
ZONE_X, ZONE_Y = (0.28, 0.72), (0.05, 0.33)
SIDE_MARGIN = 0.01  # m: a put-down footprint stays this far from the table's middle line
# m: the farthest the hand is sent from the base to put an object down. Carrying, the hand is 0.15-0.3 m
# up, where the controller stretches the elbow (joint 4) to its limit beyond about 0.74 m and then sinks
# instead of reaching (a thermos carried to 0.744 m ended 10 cm under its set-point out of move's budget)
PLACE_REACH = 0.72
#: m: the nearest to the base a grasp point is preferred and a carried object is brought: nearer, low over the
#: table, the folded elbow (joint 4) meets its limit (a glass rim-grasped at 0.276 m ended 2 cm short and the
#: arm could not leave it in budget; a bowl carried to 0.27 m, 0.12 m up, did not get there)
GRASP_REACH = (0.30, REACH[1])
#: (height, reach) in m: the farthest from the base a rising hand is sent at each height (linear between, the
#: last reach above the last height). Stretched farther, the arm sags or straightens its elbow and cannot
#: come back in: empty-handed it holds 0.80 m out up to 0.20 m high, 0.76 m up to 0.25 m, and straightens
#: its elbow at 0.76 m and 0.30 m (bench/arm_workspace.py); a thermos lifted at 0.73 m and risen there to
#: 0.44 m fell 28 cm onto another, and a hand that squeezed a bowl 0.80 m out could not rise there to 0.27 m
HOLD_REACH = ((0.20, 0.78), (0.30, 0.64))
CARRY_TURNS = np.radians(np.arange(15, 181, 15))  # turns of the hand tried, both ways, to bring a carry into reach
#: rad: the most a turned hand's closing axis is sent from the heading the arm's wrist reaches at home (joint
#: 7 spans -166..166 degrees about a home of 45)
WRIST_SPAN = 2.0
HAND_CLEARANCE = 0.01  # m a carrying hand keeps from the boxes of objects taller than its bottom at a placement
EMPTY_ZONE_HEIGHT = 0.20
MIN_SPOT_CLEARANCE = 0.008
SPOT_GRIDS = (0.02, 0.01)  # m: free-spot search grids, the finer one tried where the coarser has no spot
FLAT_SUPPORT_HEIGHT = 0.035  # m: lower stack bases count as table surface for a free spot
FLAT_SUPPORT_MARGIN = 0.015  # m: a footprint put on a flat support stays this far inside its outline (rims)
#: m: what stands on a flat support is the object's part up to this far above the support's top (a tray's
#: rim included), measured from the object's base; a bowl's wall above it may overhang the outline
FLAT_RIM_ALLOWANCE = 0.005
ON_FLAT_ROOM = 0.02  # m: a free spot on a flat support ranks as one with this much room on the table, at most
SPOT_ROOM_CAP = 0.06  # m: free spots rank by their room up to this, then by nearness to SPOT_MIDDLE
SPOT_MIDDLE = (0.5, 0.19)  # m: (x, |y|) of the middle of a table part, where the hand works best
WEIGH_SECONDS = READING_SECONDS  # the scale averages the wrist force this long
PRESS_DEPTH = 0.003  # m the set-point goes below the landing point of a lowered object
# m below the table top that a lowered object is searched down to for contact: a bowl held by its rim
# swings in the grasp, so its lowest point while descending is not where it hung when the search began
SEARCH_DEPTH = 0.03
RIM_BAND = 0.02  # m from a round object's rim circle within which a finger counts as over its rim
FINGER_RIM_CLEARANCE = 0.006  # m above the top of an object a lowering finger is over, where it stops (it ends 2-3 mm lower)
REST_SPEED = 0.005  # m/s: an object moving slower than this (its origin, and its rim turning) is at rest
RELEASE_QUIET_STEPS = 2  # control steps everything stays at rest for before a released object counts as put down
CLOSE_STEPS = 24  # control steps; the fingers settle on an object in 5-10, on a thin rim in up to 20
CENTRE_STEPS = 24  # control steps a close touching with one pad pushes on for (_centre_on_pads)
SQUEEZE_CONTACT_STEPS = 40  # control steps a squeeze waits at each force for both pads to touch
BUDGET = {"move": 500, "approach": 300, "lift": 120, "lower": 200}
TABLE_LO = np.array([TABLE_CENTER_X - TABLE_SIZE[0] / 2, -TABLE_SIZE[1] / 2])
TABLE_HI = np.array([TABLE_CENTER_X + TABLE_SIZE[0] / 2, TABLE_SIZE[1] / 2])


def _ok(steps: int, **kw) -> PrimitiveResult:
    return PrimitiveResult(success=True, control_steps=steps, **kw)


def _fail(reason: str, steps: int = 0, **kw) -> PrimitiveResult:
    return PrimitiveResult(success=False, reason=reason, control_steps=steps, **kw)


class _Budget:
    """Counts control steps across the legs of one primitive."""

    def __init__(self, total: int) -> None:
        self.left, self.used = total, 0

    def spend(self, steps: int) -> None:
        self.left -= steps
        self.used += steps


def _top_of_others(sim: Simulation, exclude: set[int]) -> float:
    tops = [sim.aabb(i)[1][2] for i in range(sim.count) if i not in exclude]
    return max(tops, default=0.0)


def _carry(sim: Simulation, held: int | None) -> tuple[np.ndarray, float]:
    """(held object's origin minus the grip site, in xy; how far its bottom hangs below the grip site)."""
    if held is None:
        return np.zeros(2), 0.0
    eef = sim.robot.eef_pose()[0]
    return sim.pose(held)[0][:2] - eef[:2], float(eef[2] - sim.aabb(held)[0][2])


def _reachable(xy: np.ndarray) -> bool:
    return REACH[0] <= float(np.hypot(*xy)) <= REACH[1]


def _into_reach(xy: np.ndarray) -> np.ndarray:
    """The point of the reachable ring nearest ``xy`` (a little inside it)."""
    r = float(np.hypot(*xy))
    return xy * (np.clip(r, REACH[0] + 0.005, REACH[1] - 0.005) / max(r, 1e-9))


def _go(sim: Simulation, position, rotation, budget: _Budget, **kw) -> bool:
    if budget.left <= 0:
        return False
    outcome = sim.robot.move_to(position, rotation, budget=budget.left, **kw)
    budget.spend(outcome.control_steps)
    return outcome.reached or outcome.stopped


def _travel(sim: Simulation, goal_xy: np.ndarray, goal_z: float, rotation, budget: _Budget, exclude: set[int],
            hang: float, carrying: bool = False) -> bool:
    """Cross at a safe height to above ``goal_xy`` (turning to ``rotation``), then descend to ``goal_z``.

    The safe height clears the tallest object (not in ``exclude``) by ``TRAVEL_MARGIN`` plus what the hand
    carries; the hand rises to it vertically if it is lower, and glides down to it if it is higher (high
    poses far from the base are near the arm's workspace boundary)."""
    eef = sim.robot.eef_pose()[0]
    safe = min(MAX_HEIGHT, max(goal_z, _top_of_others(sim, exclude) + hang + TRAVEL_MARGIN))
    legs = []
    if np.hypot(*(goal_xy - eef[:2])) > 0.005:
        if safe - eef[2] > 0.005:
            legs += [(point, None) for point in _rise(eef, safe)]
        legs.append(((goal_xy[0], goal_xy[1], safe), rotation))
    legs.append(((goal_xy[0], goal_xy[1], goal_z), rotation))
    last = len(legs) - 1
    motion = CARRYING if carrying else {}
    return all(_go(sim, p, r, budget, via=k < last, **motion) for k, (p, r) in enumerate(legs))


_HOLD_HEIGHTS, _HOLD_REACHES = zip(*HOLD_REACH, strict=True)


def _hold_reach(z: float) -> float:
    """The farthest from the base the arm holds the hand at height ``z`` (``HOLD_REACH``)."""
    return float(np.interp(z, _HOLD_HEIGHTS, _HOLD_REACHES))


def _hold_height(reach: float) -> float:
    """The highest the arm holds the hand at ``reach`` from the base (no limit inside the last reach)."""
    if reach <= _HOLD_REACHES[-1]:
        return math.inf
    return float(np.interp(reach, _HOLD_REACHES[::-1], _HOLD_HEIGHTS[::-1]))


def _rise(eef: np.ndarray, safe: float) -> list[np.ndarray]:
    """The points a hand at ``eef`` rises through to height ``safe``: straight up as high as the arm holds it
    where it is (clear of what it let go of), then in towards the base as it rises on, to where the arm holds
    that height."""
    xy, reach = eef[:2], float(np.hypot(*eef[:2]))
    inner = _hold_reach(safe)
    if reach <= inner:
        return [np.array([xy[0], xy[1], safe])]
    points = []
    up = min(safe, _hold_height(reach))
    if up - eef[2] > 0.005:
        points.append(np.array([xy[0], xy[1], up]))
    inward = xy * (inner / reach)
    return points + [np.array([inward[0], inward[1], safe])]


def _still_held(sim: Simulation, held: int | None) -> bool:
    return held is None or sim.held_object() == held


def _rect_gaps(lo_a: np.ndarray, hi_a: np.ndarray, lo_b: np.ndarray, hi_b: np.ndarray) -> np.ndarray:
    """Distances between axis-aligned rectangles ``lo_a``..``hi_a`` (shape (N, 2)) and one other (0 where
    they overlap)."""
    gap = np.maximum(0.0, np.maximum(lo_a - hi_b, lo_b - hi_a))
    return np.sqrt(gap[:, 0] * gap[:, 0] + gap[:, 1] * gap[:, 1])


def _is_round(sim: Simulation, i: int) -> bool:
    """Whether object ``i``'s footprint is round (a bowl, a plate, a can): its catalogue box is square."""
    extent = sim.world.slots[sim.slots[i]].extents
    return bool(abs(extent[0] - extent[1]) < 1e-6)


def _flat_support(sim: Simulation, i: int) -> bool:
    """A low stack base (tray, board, plate) that an object may be put down on when cleared to a side."""
    return sim.scene.objects[i].stack_base and sim.aabb(i)[1][2] < FLAT_SUPPORT_HEIGHT


class _Flat:
    """A flat support's own outline (a rotated rectangle; a circle for a round one such as a plate), and its
    world box."""

    def __init__(self, sim: Simulation, i: int) -> None:
        self.center, yaw = sim.pose(i)[0][:2], sim.yaw(i)
        self.top = float(sim.aabb(i)[1][2])
        self.rotation = np.array([[math.cos(yaw), math.sin(yaw)], [-math.sin(yaw), math.cos(yaw)]])  # world → own
        self.round = _is_round(sim, i)
        self.outer = np.asarray(sim.world.slots[sim.slots[i]].extents[:2]) / 2
        self.half = self.outer - FLAT_SUPPORT_MARGIN

    def _local(self, points: np.ndarray) -> np.ndarray:
        return (points - self.center) @ self.rotation.T

    def holds(self, lo: np.ndarray, hi: np.ndarray, radius: float | None = None) -> np.ndarray:
        """Whether each footprint box ``lo``..``hi`` (rows of (N, 2) arrays; the circle of ``radius`` inscribed
        in it, for a round object) lies wholly on the support, clear of its rim."""
        if radius is not None:
            centre = (lo + hi) / 2
            if self.round:
                return np.linalg.norm(centre - self.center, axis=1) + radius <= self.half[0]
            return np.all(np.abs(self._local(centre)) + radius <= self.half, axis=1)
        corners = np.stack([np.column_stack([x[:, 0], y[:, 1]]) for x in (lo, hi) for y in (lo, hi)], axis=1)
        if self.round:
            return np.all(np.linalg.norm(corners - self.center, axis=2) <= self.half[0], axis=1)
        return np.all(np.abs(self._local(corners)) <= self.half, axis=(1, 2))

    def clearance(self, centres: np.ndarray, radius: float) -> np.ndarray:
        """Distances from circles (footprints, or the circles around them) at ``centres`` (N, 2) to the
        support's own outline."""
        local = self._local(centres)
        if self.round:
            return np.linalg.norm(local, axis=1) - self.outer[0] - radius
        return np.linalg.norm(np.maximum(np.abs(local) - self.outer, 0.0), axis=1) - radius


def upright_footprint(sim: Simulation, i: int) -> tuple[np.ndarray, np.ndarray]:
    """Object ``i``'s xy box relative to its origin as it will stand upright on its base at its present
    heading (its geometry turned by its yaw only): an object that hangs tilted (a grasp knocked askew; the
    pads' rolling friction keeps a rim-held one within a degree) rights itself when put down, so the box it
    hangs in is not where it lands."""
    xy = _upright_outline(sim, i)
    return xy.min(axis=0), xy.max(axis=0)


def _upright_outline(sim: Simulation, i: int) -> np.ndarray:
    """Object ``i``'s xy points relative to its origin as it will stand upright at its present heading."""
    slot = sim.world.slots[sim.slots[i]]
    yaw = sim.yaw(i)
    c, s = math.cos(yaw), math.sin(yaw)
    return slot.vertices[:, :2] @ np.array([[c, s], [-s, c]])


def free_spot(sim: Simulation, side: str, held: int, offset: np.ndarray) -> np.ndarray | None:
    """Where on a table part the held object's footprint (the box it hangs in together with its upright
    footprint, both relative to its origin) lies wholly on the half and farthest from every other object's
    (on a flat support only where the table has little room), with the hand and the forearm clear of the objects
    taller than they reach down and the fingers ``RIM_BAND`` outside the rims of the round ones taller than the
    fingers' bottom (where :func:`lower` would stop them), by a grid search over the spots the hand (at
    ``offset`` from the object's origin) can reach, on a finer grid where the coarse one has none; None if
    nothing fits with ``MIN_SPOT_CLEARANCE``."""
    origin = sim.pose(held)[0][:2]
    lo, hi = sim.aabb(held)
    # where it stands once released (an object held off its centre of mass hangs tilted and rights itself on
    # landing), and, for the clearance from the neighbours, that together with the box it hangs in
    stand_below, stand_above = upright_footprint(sim, held)
    below, above = np.minimum(lo[:2] - origin, stand_below), np.maximum(hi[:2] - origin, stand_above)
    radius = sim.world.slots[sim.slots[held]].extents[0] / 2 if _is_round(sim, held) else None
    footprint_radius = radius or float(np.linalg.norm(stand_above - stand_below)) / 2
    held_disk = _containing_disk(np.vstack([sim.outline(held) - origin, _upright_outline(sim, held)]), below, above)
    eef, hand_rotation = sim.robot.eef_pose()
    grip_z = eef[2] - lo[2]  # over the table, once put down
    fingers = sim.robot.finger_bottoms()
    fingers_xy, finger_z = fingers[:, :2] - eef[:2], float(fingers[:, 2].min() - lo[2])  # from the hand; over the table
    others = [i for i in range(sim.count) if i != held and not _flat_support(sim, i)]
    flats = [_Flat(sim, i) for i in range(sim.count) if i != held and _flat_support(sim, i)]
    flats = [(flat, _low_footprint(sim, held, flat.top + FLAT_RIM_ALLOWANCE)) for flat in flats]
    neighbours = [_Neighbour(sim, i) for i in others]
    tall = [(n.lo, n.hi) for n in neighbours if n.top > grip_z + HAND_BOTTOM]
    under_forearm = [(n.lo, n.hi) for n in neighbours if n.top > grip_z + FOREARM_BOTTOM]
    under_fingers = [n for n in neighbours if n.round and n.top + FINGER_RIM_CLEARANCE > finger_z]
    axis = hand_rotation[:2, 0]
    axis = axis / max(float(np.linalg.norm(axis)), 1e-9)
    across = np.array([-axis[1], axis[0]])
    footprint = _HeldFootprint(below, above, stand_below, stand_above, radius, footprint_radius, *held_disk)
    for step in SPOT_GRIDS:  # a finer grid only where the coarse one has no spot
        spot = _best_spot(side, step, offset, footprint, neighbours, flats, tall, under_forearm, axis, across,
                          fingers_xy, under_fingers)
        if spot is not None:
            return spot
    return None


def _low_footprint(sim: Simulation, i: int, height: float) -> tuple[np.ndarray, np.ndarray]:
    """The upright xy box (as :func:`upright_footprint`) of object ``i``'s part lower than ``height`` above
    its base: the part that has to stand on a flat support; the rest (a bowl's flaring wall) may overhang."""
    z = sim.world.slots[sim.slots[i]].vertices[:, 2]
    xy = _upright_outline(sim, i)[z < z.min() + height]
    return xy.min(axis=0), xy.max(axis=0)


def _containing_disk(points: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, float]:
    """(centre, radius) of the disk about the middle of box ``lo``..``hi`` that holds every xy point."""
    centre = (lo + hi) / 2
    return centre, float(np.max(np.linalg.norm(points - centre, axis=1)))


class _Neighbour:
    """Another object's footprint as two shapes that each contain it: its world box and the disk about the
    box's middle that holds its outline (much tighter at a round object's corners)."""

    def __init__(self, sim: Simulation, i: int) -> None:
        lo, hi = sim.aabb(i)
        self.lo, self.hi, self.top = lo[:2], hi[:2], float(hi[2])
        self.centre, self.radius = _containing_disk(sim.outline(i), self.lo, self.hi)
        self.round = _is_round(sim, i)


@dataclass(frozen=True)
class _HeldFootprint:
    """The held object's footprint relative to its origin: the box it hangs in together with the one it will
    stand in (``below``..``above``), the standing box alone, its radius if round (and the radius around
    its standing box), and the disk that contains both boxes' outlines."""

    below: np.ndarray
    above: np.ndarray
    stand_below: np.ndarray
    stand_above: np.ndarray
    radius: float | None
    standing_radius: float
    disk_centre: np.ndarray
    disk_radius: float

    def gaps(self, points: np.ndarray, other: _Neighbour) -> np.ndarray:
        """Distances from the footprint put at each of ``points`` to ``other``, from below: each footprint
        lies in its box and in its disk, so the distance between any one shape of each is a lower bound, and
        the largest of the four is the tightest."""
        lo, hi, centres = points + self.below, points + self.above, points + self.disk_centre
        return np.maximum.reduce([
            _rect_gaps(lo, hi, other.lo, other.hi),
            np.linalg.norm(centres - other.centre, axis=1) - self.disk_radius - other.radius,
            box_distances(centres, other.lo, other.hi) - self.disk_radius,
            box_distances(other.centre, lo, hi) - other.radius,
        ])


def _best_spot(side: str, step: float, offset: np.ndarray, footprint: _HeldFootprint, neighbours: list[_Neighbour],
               flats: list, tall: list, under_forearm: list, axis: np.ndarray, across: np.ndarray,
               fingers_xy: np.ndarray, under_fingers: list[_Neighbour]) -> np.ndarray | None:
    """:func:`free_spot`'s search on a grid of ``step`` metres; ``tall`` and ``under_forearm``: the xy boxes
    the hand's and the forearm's footprints keep clear of; ``under_fingers``: the round neighbours whose rim
    circle each finger (at ``fingers_xy`` from the hand) keeps ``RIM_BAND`` outside."""
    # the grid, in scan order (x outer), cut to the spots the hand reaches
    x, y_abs = (g.ravel() for g in np.meshgrid(np.arange(ZONE_X[0], ZONE_X[1] + 1e-9, step),
                                               np.arange(ZONE_Y[0], ZONE_Y[1] + 1e-9, step), indexing="ij"))
    points = np.column_stack([x, ZONES[side] * y_abs])
    reach = np.hypot(*(points - offset).T)
    keep = (REACH[0] <= reach) & (reach <= min(REACH[1], PLACE_REACH))
    x, y_abs, points = x[keep], y_abs[keep], points[keep]
    foot_lo, foot_hi = points + footprint.below, points + footprint.above
    # the whole footprint, as it hangs and as it will stand, on the named half with room to settle: the goal
    # check's rule, and the oracle's test (on the box it hangs in) that it has been carried far enough
    on_half = foot_lo[:, 1] > SIDE_MARGIN if ZONES[side] > 0 else foot_hi[:, 1] < -SIDE_MARGIN
    x, y_abs, points = x[on_half], y_abs[on_half], points[on_half]
    if not len(points):
        return None
    stand_lo, stand_hi = points + footprint.stand_below, points + footprint.stand_above
    gap = np.min([footprint.gaps(points, n) for n in neighbours], axis=0) if neighbours else np.ones(len(points))
    on_flat = np.zeros(len(points), dtype=bool)
    for flat, (low_below, low_above) in flats:  # on a tray or board: standing on it, or clear of its outline
        clear = np.minimum(gap, flat.clearance((stand_lo + stand_hi) / 2, footprint.standing_radius))
        low_radius = None if footprint.radius is None else float(np.max(low_above - low_below)) / 2
        holds = flat.holds(points + low_below, points + low_above, low_radius)
        gap, on_flat = np.where(holds, gap, clear), on_flat | holds
    if tall:
        outline = hand_outline(points - offset, axis, across)
        for b_lo, b_hi in tall:
            gap = np.minimum(gap, box_distances(outline, b_lo, b_hi).min(axis=1))
    if under_forearm:  # a wine glass between the spot and the base met the forearm as the hand went down
        line = forearm_line(points - offset)
        for b_lo, b_hi in under_forearm:
            gap = np.minimum(gap, box_distances(line, b_lo, b_hi).min(axis=1) - FOREARM_RADIUS)
    for n in under_fingers:  # a finger over a round neighbour's rim: lower would stop there, above the table
        for finger in fingers_xy:
            outside = np.linalg.norm(points - offset + finger - n.centre, axis=1) - n.radius
            gap = np.where(outside >= RIM_BAND, gap, -np.inf)
    best, best_key = None, None
    for k in np.flatnonzero(gap >= MIN_SPOT_CLEARANCE):
        # the table before a plate, tray or board (a rim, a curved or soft floor) wherever it has room
        room = min(float(gap[k]), ON_FLAT_ROOM if on_flat[k] else SPOT_ROOM_CAP)
        key = (round(room, 3), -float(np.hypot(x[k] - SPOT_MIDDLE[0], y_abs[k] - SPOT_MIDDLE[1])))
        if best_key is None or key > best_key:
            best, best_key = points[k].copy(), key
    return best


# -- the primitives ---------------------------------------------------------------------------------


def _carry_turn(sim: Simulation, target_xy: np.ndarray, offset: np.ndarray,
                tall: list[tuple[np.ndarray, np.ndarray]]) -> tuple[np.ndarray | None, np.ndarray] | None:
    """(hand rotation, None to keep the heading; hand xy) that carries the held object's origin over
    ``target_xy``: the hand's heading kept where the hand works there (``_works_at``) and stays
    ``HAND_CLEARANCE`` from the xy boxes ``tall`` of the objects it would meet there, else the hand turned
    about the vertical by the smallest of ``CARRY_TURNS`` that does both (the object, at ``offset`` from the
    hand, turns with it); failing that, the smallest turn that works; None if none does. A bowl held by the
    rim on its far side from the base, carried over an object near the base, would need the hand nearer the
    base than it can work; held on the side of a thermos standing next to the bowl it goes onto, the hand
    would strike the thermos."""
    yaw = closing_yaw(sim.robot.eef_pose()[1])
    workable = None
    for turn in (0.0, *(sign * a for a in CARRY_TURNS for sign in (1.0, -1.0))):
        c, s = math.cos(turn), math.sin(turn)
        hand = target_xy - np.array([c * offset[0] - s * offset[1], s * offset[0] + c * offset[1]])
        heading = yaw + turn
        if not _works_at(hand) or (turn and abs(math.remainder(heading - reference_yaw(hand), 2 * math.pi)) > WRIST_SPAN):
            continue
        rotation = gripper_down(heading) if turn else None
        if _hand_clearance(hand, heading, tall) >= HAND_CLEARANCE:
            return rotation, hand
        workable = workable or (rotation, hand)
    return workable


def _hand_clearance(hand: np.ndarray, heading: float, boxes: list[tuple[np.ndarray, np.ndarray]]) -> float:
    """The distance from the hand's footprint at ``hand`` (closing axis along ``heading``) to xy boxes."""
    axis = np.array([math.cos(heading), math.sin(heading)])
    outline = hand_outline(hand, axis, np.array([-axis[1], axis[0]]))
    return min((float(box_distances(outline, lo, hi).min()) for lo, hi in boxes), default=math.inf)


def _works_at(xy: np.ndarray) -> bool:
    """Whether a carrying hand at ``xy`` is where the arm works well: within ``GRASP_REACH[0]`` to
    ``PLACE_REACH`` of the base (``REACH`` is where it works at all)."""
    return GRASP_REACH[0] <= float(np.hypot(*xy)) <= PLACE_REACH


def move(sim: Simulation, action: Action) -> PrimitiveResult:
    """Fly over an object (a carried object's origin over the target's) or to a free spot of a table part."""
    held = sim.held_object()
    offset, hang = _carry(sim, held)
    budget = _Budget(BUDGET["move"])
    rotation = None  # the hand keeps its heading
    if action.side:
        if action.side not in ZONES:
            return _fail("bad_target")
        if held is None:
            goal_xy, goal_z = np.array([0.5, ZONES[action.side] * 0.165]), EMPTY_ZONE_HEIGHT
        else:
            spot = free_spot(sim, action.side, held, offset)
            if spot is None:
                return _fail("unreachable")
            goal_xy, goal_z = spot - offset, hang + CARRY_CLEARANCE
    else:
        if not 0 <= action.target < sim.count or action.target == held:
            return _fail("bad_target")
        position, _, _, target_hi = sim.planning_pose(action.target)
        top = target_hi[2]
        goal_xy = position[:2] - offset
        if held is None:  # hover over the reachable part of the object (its far edge may be out of reach)
            goal_xy = _into_reach(goal_xy)
        else:  # clear of what stands taller than the hand's bottom once the object is put down there
            hand_bottom = top + hang + HAND_BOTTOM
            tall = [(lo[:2], hi[:2]) for lo, hi in (sim.aabb(j) for j in range(sim.count) if j not in (held, action.target))
                    if hi[2] > hand_bottom]
            if (turned := _carry_turn(sim, position[:2], offset, tall)) is not None:
                rotation, goal_xy = turned
        goal_z = top + (CARRY_CLEARANCE + hang if held is not None else HOVER)
    if not _reachable(goal_xy):
        return _fail("unreachable")
    exclude = {held} if held is not None else set()
    if not _travel(sim, goal_xy, min(goal_z, MAX_HEIGHT), rotation, budget, exclude, hang, carrying=held is not None):
        return _fail("object_dropped" if not _still_held(sim, held) else "timeout", budget.used)
    if not _still_held(sim, held):
        return _fail("object_dropped", budget.used)
    return _ok(budget.used)


def _touches_anything(sim: Simulation, allowed: int | None = None) -> bool:
    """Whether the hand touches anything (other than ``allowed``)."""
    hand = (FINGER_1, FINGER_2, ROBOT)
    return any((a in hand) != (b in hand) and allowed not in (a, b) for a, b in sim.touching())


def approach(sim: Simulation, action: Action) -> PrimitiveResult:
    """Bring the open, pre-shaped gripper to a grasp of the target that fits its shape (side or rim)."""
    if sim.held_object() is not None:
        return _fail("hand_full")
    i = action.target
    if not 0 <= i < sim.count:
        return _fail("bad_target")
    slot = sim.world.slots[sim.slots[i]]
    if slot.grasp is None or not sim.scene.objects[i].pickupable:
        return _fail("ungraspable")
    position, yaw, _, target_hi = sim.planning_pose(i)
    obstacles = [(lo[:2], hi[:2], hi[2]) for lo, hi in (sim.aabb(j) for j in range(sim.count) if j != i)]
    grasp = plan_grasp(slot.grasp, position, yaw, obstacles, (TABLE_LO, TABLE_HI), reach=GRASP_REACH,
                       avoid=tuple(sim.collided_headings.get(i, ())))
    if not _reachable(grasp.position[:2]):
        return _fail("unreachable")
    sim.grasps[i] = grasp
    robot, budget = sim.robot, _Budget(BUDGET["approach"])
    robot.set_grip_force(grasp.hold_force or robot.limits.grip_force)  # what the next close holds it with
    robot.command_gripper(False, grasp.opening)
    rotation = gripper_down(grasp.yaw)
    hover = target_hi[2] + HOVER
    if not _travel(sim, grasp.position[:2], hover, rotation, budget, set(), 0.0):
        return _fail("timeout", budget.used)
    if _touches_anything(sim):
        return _collided(sim, i, grasp, budget)
    fast_to = grasp.position + np.array([0.0, 0.0, 0.03])
    if not _go(sim, fast_to, rotation, budget, stop=lambda: _touches_anything(sim), via=True,
               end_speed=sim.robot.limits.slow_speed):
        return _fail("timeout", budget.used)
    if not _go(sim, grasp.position, rotation, budget, speed=sim.robot.limits.slow_speed,
               stop=lambda: _touches_anything(sim, allowed=i)):
        return _fail("timeout", budget.used)
    if _touches_anything(sim, allowed=i):
        return _collided(sim, i, grasp, budget)
    return _ok(budget.used)


def _avoid_next_time(sim: Simulation, i: int, grasp) -> None:
    """Remember a grasp of ``i`` that collided or missed, so the next approach of ``i`` tries another."""
    sim.collided_headings.setdefault(i, []).append(grasp.avoid_key)


def _collided(sim: Simulation, i: int, grasp, budget: _Budget) -> PrimitiveResult:
    """A collision on the way to a grasp: see ``_avoid_next_time``."""
    _avoid_next_time(sim, i, grasp)
    return _fail("collision", budget.used)


def _one_pad_touches(sim: Simulation) -> bool:
    """Whether exactly one finger pad touches an object (a grasp closed off the object's centre)."""
    pairs = sim.touching()
    return any(len(sim.contacts_of(i, pairs) & {FINGER_1, FINGER_2}) == 1 for i in range(sim.count))


def _centre_on_pads(sim: Simulation) -> int:
    """Close on under force control, as the Panda's grasp action does, for ``CENTRE_STEPS``: the finger
    servos stop pushing where their set-point is reached, so a pad on a wall off the grasp's centre (a rim
    grasp planned from an estimate a few millimetres off) leaves the other pad short of it; the
    force-controlled pad pushes the wall to it. A fixed time, as the close's own (the steps are reported);
    the servo's grip force is restored. Returns the control steps used."""
    robot = sim.robot
    force = robot.grip_force()
    robot.set_grip_force(force, exact=True)
    steps = robot.actuate_gripper(True, budget=CENTRE_STEPS, min_steps=CENTRE_STEPS)
    robot.set_grip_force(force)
    return steps


def close_gripper(sim: Simulation, action: Action) -> PrimitiveResult:
    """Close the fingers with the grip force for a fixed time (``CLOSE_STEPS``, longer only in the rare grasp
    that has not settled by then); where one pad alone touches an object, push on under force control for
    ``CENTRE_STEPS`` more (:func:`_centre_on_pads`); fails with ``grasp_missed`` if nothing ends up between
    them. The fixed times matter: how long the fingers take to settle depends on the object's mass (its
    contact spring follows MuJoCo's regulariser), and the step count is reported to the agent."""
    steps = sim.robot.actuate_gripper(True, min_steps=CLOSE_STEPS)
    sim.robot.hold(2)
    if sim.held_object() is None and _one_pad_touches(sim):
        steps += _centre_on_pads(sim)
    if sim.held_object() is None:
        grasp = sim.grasps.get(action.target)
        if grasp is not None:  # like a collision: the next approach of the target tries another grasp
            _avoid_next_time(sim, action.target, grasp)
        return _fail("grasp_missed", steps + 2)
    return _ok(steps + 2)


def _resting(sim: Simulation, i: int) -> bool:
    """Object ``i`` barely moves: its origin, and its body turning (at its own size)."""
    slot = sim.world.slots[sim.slots[i]]
    spin = float(np.linalg.norm(sim.data.qvel[slot.qvel + 3 : slot.qvel + 6])) * max(slot.extents) / 2
    return sim.speed(i) < REST_SPEED and spin < REST_SPEED


def open_gripper(sim: Simulation, action: Action) -> PrimitiveResult:
    """Open the fingers, wait for the released object and what it was let go onto to come to rest (at most
    one second) and back off upwards. A rim grasp opens
    only to its pre-shape width: opened fully, the finger inside a narrow vessel would push its far wall; a
    side grasp opens by ``RELEASE_GAP``, which clears the object sooner than opening fully."""
    pairs = sim.touching()
    held = sim.held_object(pairs)
    grasp = sim.grasps.get(held) if held is not None else None
    opening = None  # fully
    if grasp is not None:
        opening = grasp.opening if grasp.kind == "rim" else min(grasp.opening, sim.robot.opening() + RELEASE_GAP)
    # an object that slipped to one finger (on landing) is let go of like a held one
    released = held if held is not None else next(
        (i for i in range(sim.count) if sim.contacts_of(i, pairs) & {FINGER_1, FINGER_2}), None)
    missed = released is None and sim.robot.closing()  # closed on nothing: back off too, so the next grasp
    steps = sim.robot.actuate_gripper(False, opening=opening)  # of it is approached afresh, not repeated
    if released is not None:
        quiet = 0  # what it was let go onto may go on moving (a stack settling or tipping): all at rest
        for _ in range(CONTROL_HZ):
            sim.robot.hold(1)
            steps += 1
            quiet = quiet + 1 if all(_resting(sim, j) for j in range(sim.count)) else 0
            if quiet >= RELEASE_QUIET_STEPS:
                break
    if released is not None or missed:
        eef = sim.robot.eef_pose()[0]  # back off vertically, so no finger keeps touching what was let go of
        outcome = sim.robot.move_to((eef[0], eef[1], min(MAX_HEIGHT, eef[2] + RETREAT)), None, budget=40,
                                    speed=sim.robot.limits.slow_speed * 2, via=True)
        steps += outcome.control_steps
    return _ok(steps)


def lift(sim: Simulation, action: Action) -> PrimitiveResult:
    """Raise the hand by ``LIFT_HEIGHT`` and settle there; with an object it must still be held at the top.

    The hand settles for a fixed ``LIFT_SETTLE_STEPS`` with the integral term on, so it ends at the top
    whatever it carries: ending while it still sagged by the load (the arm's controller does not know the
    payload) let the held object's height tell its weight without ``weigh`` (tests/evaluator/test_leakage.py).
    """
    held = sim.held_object()
    if held is None:
        return _fail("nothing_held")
    eef = sim.robot.eef_pose()[0]
    budget = _Budget(BUDGET["lift"])
    ok = _go(sim, (eef[0], eef[1], min(MAX_HEIGHT, eef[2] + LIFT_HEIGHT)), None, budget, via=True, end_speed=0.0,
             **CARRYING)
    if ok:
        sim.robot.settle(LIFT_SETTLE_STEPS)
        budget.spend(LIFT_SETTLE_STEPS)
    if not _still_held(sim, held):
        return _fail("object_dropped", budget.used)
    return _ok(budget.used) if ok else _fail("timeout", budget.used)


def _rims_under_fingers(sim: Simulation, supports: list[int]) -> np.ndarray:
    """Per finger, the highest top below it of the round ``supports`` (the objects under the held one: a
    bowl, a plate) whose rim it is over, within ``RIM_BAND`` of the rim's circle; -inf where there is none.
    A finger well inside a wide bowl may go down into it beside a glass set in there; a tray's or a board's
    edge is left to the landing (a bowl put on a tray near its edge stopped short of the floor)."""
    rims = np.full(2, -np.inf)
    round_supports = [n for n in (_Neighbour(sim, j) for j in supports) if n.round]
    for k, tip in enumerate(sim.robot.finger_bottoms()):
        for support in round_supports:
            if support.top >= tip[2]:
                continue
            if abs(support.radius - float(np.linalg.norm(tip[:2] - support.centre))) < RIM_BAND:
                rims[k] = max(rims[k], support.top)
    return rims


def lower(sim: Simulation, action: Action) -> PrimitiveResult:
    """Lower the held object until it touches its support (the table or the object underneath), or until a
    finger comes within ``FINGER_RIM_CLEARANCE`` of the rim of a round object it is over: a bowl set into a
    bowl sinks below the lower one's rim, and the finger outside the held wall would go down between the
    two walls and be pinched there. From that height, letting go drops it the rest of the way."""
    held = sim.held_object()
    if held is None:
        return _fail("nothing_held")
    lo, hi = sim.aabb(held)
    under = [j for j in range(sim.count) if j != held and np.all(sim.aabb(j)[0][:2] < hi[:2])
             and np.all(sim.aabb(j)[1][:2] > lo[:2])]
    support = max((sim.aabb(j)[1][2] for j in under), default=0.0)
    eef = sim.robot.eef_pose()[0]
    hang = eef[2] - lo[2]
    budget = _Budget(BUDGET["lower"])
    rims = _rims_under_fingers(sim, under) + FINGER_RIM_CLEARANCE

    def touches() -> bool:
        return bool(sim.contacts_of(held) - {FINGER_1, FINGER_2, ROBOT})

    def landed() -> bool:
        return touches() or bool(np.any(sim.robot.finger_bottoms()[:, 2] <= rims))

    fast_z = support + hang + 0.02
    if eef[2] > fast_z:
        _go(sim, (eef[0], eef[1], fast_z), None, budget, stop=landed, via=True, **CARRYING)
    if not landed():  # search for the support slowly, down to SEARCH_DEPTH below the table top
        outcome = sim.robot.move_to((eef[0], eef[1], hang - SEARCH_DEPTH), None, budget=budget.left,
                                    speed=sim.robot.limits.slow_speed, stop=landed)
        budget.spend(outcome.control_steps)
    if not landed():
        return _fail("object_dropped" if not _still_held(sim, held) else "timeout", budget.used)
    if not touches():  # a finger at the rim below: let go from here
        return _ok(budget.used)
    sim.robot.press(PRESS_DEPTH, 3)  # press lightly, so the contact is established and not a bounce
    budget.spend(3)
    return _ok(budget.used)


def _wait_still(sim: Simulation, limit_steps: int) -> int:
    for steps in range(1, limit_steps + 1):
        sim.robot.hold(1)
        if sim.robot.eef_speed() < 0.003:
            return steps
    return limit_steps


def weigh(sim: Simulation, action: Action) -> PrimitiveResult:
    """Hold still and read the wrist scale: the load difference to the empty-hand tare, in grams."""
    steps = _wait_still(sim, 12)
    samples = sim.robot.still_reading(WEIGH_SECONDS)
    grams = sim.scale.grams(samples)
    steps += int(round(WEIGH_SECONDS * CONTROL_HZ))
    held = sim.held_object()
    if held is None:
        return _fail("nothing_held", steps, measured="weight", value=grams)
    sim.measured["weight"][held] = grams
    return _ok(steps, measured="weight", value=grams)


def _until_both_pads_touch(sim: Simulation, budget: int = SQUEEZE_CONTACT_STEPS) -> int:
    """Control steps held until both pads touch the object and the fingers are still, at most ``budget``.
    Under the light grip force a finger still short of a thin wall creeps towards it slower than the
    fingers' stop speed; read then, the closure counted its creep (a wine glass read 73 % soft)."""
    for steps in range(budget):
        if sim.held_object() is not None and sim.robot.finger_speed() < 1e-3:
            return steps
        sim.robot.hold(1)
    return budget


def squeeze(sim: Simulation, action: Action) -> PrimitiveResult:
    """Close on the object between the fingers at two force levels; stiffness from the finger closure."""
    robot, settings = sim.robot, sim.squeeze_settings
    hold_force, openings, steps = robot.grip_force(), [], 0
    for force in (settings.low_force, settings.high_force):
        robot.set_grip_force(force, exact=True)
        steps += robot.actuate_gripper(True, min_steps=4)
        steps += _until_both_pads_touch(sim)
        robot.hold(2)
        steps += 2
        openings.append(robot.opening() + float(sim.rng.normal(0.0, settings.encoder_std_m)))
    robot.set_grip_force(hold_force)
    held = sim.held_object()
    if held is None:
        return _fail("grasp_missed", steps)
    k = stiffness_from_squeeze(settings.low_force, settings.high_force, *openings)
    if not math.isfinite(k):
        return _fail("grasp_missed", steps)
    value = round(k, 1)
    sim.measured["stiffness"][held] = value
    return _ok(steps, measured="stiffness", value=value)


PRIMITIVE_FUNCTIONS = {"move": move, "approach": approach, "close_gripper": close_gripper, "open_gripper": open_gripper,
                       "lift": lift, "lower": lower, "weigh": weigh, "squeeze": squeeze}


def execute(sim: Simulation, action: Action) -> PrimitiveResult:
    """Run ``action`` on ``sim``."""
    if action.primitive not in PRIMITIVE_FUNCTIONS:
        return _fail("bad_target")
    return PRIMITIVE_FUNCTIONS[action.primitive](sim, action)
