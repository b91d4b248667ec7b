"""Sampling a scene's contents before physics: object variants, appearances, weights and footprint placement.

Everything here is a pure function of a ``numpy.random.Generator``; no global RNG, no clock.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from shopvrb2.catalog import MATERIALS, PALETTE, PALETTE_COLOUR, ObjectSet, ObjectSpec
from shopvrb2.catalog.hidden import draw_hidden
from shopvrb2.generators.config import SceneSettings
from shopvrb2.sim.sensors import weight_tolerance_g
from shopvrb2.world.assembly import TABLE_CENTER_X, TABLE_SIZE, World
from shopvrb2.world.staging import applied_stiffness

ROBOT_BASE_RADIUS = 0.12  # keep-out disc around the robot base (link0 radius ≈ 0.1 m)
TABLE_EDGE = 0.02  # footprints stay this far inside the table edge


@dataclass(frozen=True)
class ObjectDraw:
    """A sampled object: which model and pooled slot, its attributes and its weight (grams)."""

    spec: ObjectSpec
    slot: int
    size: str
    scale_factor: float
    material: str
    colour: str
    weight_g: float
    stiffness: float  # N/m, the contact spring the simulator applies
    fill: float = 0.0  # a closed container's hidden fill fraction (default profile)


def _with_hidden(draw: ObjectDraw, weight_g: float, stiffness: float, fill: float = 0.0) -> ObjectDraw:
    return ObjectDraw(draw.spec, draw.slot, draw.size, draw.scale_factor, draw.material, draw.colour, weight_g,
                      stiffness, fill)


def sample_objects(object_set: ObjectSet, world: World, count: int, rng: np.random.Generator,
                   allowed: Callable[[ObjectSpec, str, str], bool] | None = None) -> list[ObjectDraw]:
    """Draw ``count`` objects with the SHOP-VRB2 attribute rules (model uniform with replacement).

    A variant is drawn again when the scene already uses every pooled copy of it, or when ``allowed``
    (spec, material, colour) refuses its appearance (a held-out combination, generators/levels.py).
    """
    used: dict[tuple[str, str], int] = {}
    draws: list[ObjectDraw] = []
    while len(draws) < count:
        spec = object_set.objects[int(rng.integers(len(object_set.objects)))]
        palette_colour = list(PALETTE)[int(rng.integers(len(PALETTE)))]
        size = spec.sizes[int(rng.integers(2))] if len(spec.sizes) == 2 else spec.sizes[0]
        appearance = spec.default
        if spec.alternative is not None and rng.random() < 0.5:
            appearance = spec.alternative
        colour = palette_colour if appearance.colour == PALETTE_COLOUR else appearance.colour
        if allowed is not None and not allowed(spec, appearance.material, colour):
            continue
        copies = world.slots_by_variant[(spec.key, size)]
        n_used = used.get((spec.key, size), 0)
        if n_used >= len(copies):
            continue
        used[(spec.key, size)] = n_used + 1
        scale = object_set.scale_factor(spec, size)
        draws.append(ObjectDraw(spec, copies[n_used], size, scale, appearance.material, colour, 0.0, 0.0))
    return draws


def sample_hidden_properties(draws: list[ObjectDraw], settings: SceneSettings, rng: np.random.Generator) -> list[ObjectDraw] | None:
    """Weights = nominal × scale × (1 ± jitter), rounded to 0.1 g, pairwise at least ``min_weight_gap`` apart;
    stiffness = the material's × (1 ± ``stiffness_jitter``).

    Returns None when some object finds no admissible weight in 100 draws (the caller re-samples the scene).
    This is the ``muble`` profile; the default profile is :func:`sample_hidden_model`.
    """
    if settings.weight_profile == "default":
        return sample_hidden_model(draws, rng)
    weights: list[float] = []
    for draw in draws:
        nominal = draw.spec.weight_g * draw.scale_factor
        for _ in range(100):
            w = round(nominal * (1.0 + rng.uniform(-settings.weight_jitter, settings.weight_jitter)), 1)
            if all(abs(w - o) / min(w, o) >= settings.min_weight_gap for o in weights):
                weights.append(w)
                break
        else:
            return None
    stiffness = [round(MATERIALS[d.material].stiffness * (1 + rng.uniform(-settings.stiffness_jitter, settings.stiffness_jitter)), 1)
                 for d in draws]
    return [_with_hidden(d, w, k) for d, w, k in zip(draws, weights, stiffness, strict=True)]


def sample_hidden_model(draws: list[ObjectDraw], rng: np.random.Generator) -> list[ObjectDraw] | None:
    """The default profile (:mod:`shopvrb2.catalog.hidden`): each object's weight, fill and stiffness drawn
    from its hidden cause, weights pairwise at least two sensor tolerances apart (so a scale decides every
    comparison), stiffness the spring the simulator applies at that mass. None after 100 draws of one object.
    """
    out: list[ObjectDraw] = []
    for draw in draws:
        nominal = draw.spec.weight_g * draw.scale_factor
        for _ in range(100):
            hidden = draw_hidden(draw.spec.hidden_cause, nominal, MATERIALS[draw.material].stiffness, rng)
            w = hidden.weight_g
            if all(abs(w - o.weight_g) >= weight_tolerance_g(w) + weight_tolerance_g(o.weight_g) for o in out):
                k = round(applied_stiffness(hidden.stiffness, w / 1000.0), 1)
                out.append(_with_hidden(draw, w, k, hidden.fill))
                break
        else:
            return None
    return out


def footprint(local_min: np.ndarray, local_max: np.ndarray, x: float, y: float, yaw: float, grow: float) -> np.ndarray:
    """World (4, 2) corners of an object's local x-y bounding rectangle, grown by ``grow`` on every side."""
    lo, hi = local_min[:2] - grow, local_max[:2] + grow
    corners = np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])
    c, s = math.cos(yaw), math.sin(yaw)
    return corners @ np.array([[c, s], [-s, c]]) + (x, y)


def rectangles_overlap(a: np.ndarray, b: np.ndarray) -> bool:
    """Separating-axis test for two convex quadrilaterals given as (4, 2) corners."""
    for poly in (a, b):
        for i in range(4):
            edge = poly[(i + 1) % 4] - poly[i]
            axis = np.array([-edge[1], edge[0]])
            pa, pb = a @ axis, b @ axis
            if pa.max() < pb.min() or pb.max() < pa.min():
                return False
    return True


def _inside_table(corners: np.ndarray) -> bool:
    x_lo = TABLE_CENTER_X - TABLE_SIZE[0] / 2 + TABLE_EDGE
    x_hi = TABLE_CENTER_X + TABLE_SIZE[0] / 2 - TABLE_EDGE
    y_hi = TABLE_SIZE[1] / 2 - TABLE_EDGE
    return bool((corners[:, 0] > x_lo).all() and (corners[:, 0] < x_hi).all() and (np.abs(corners[:, 1]) < y_hi).all())


def _clear_of_robot(corners: np.ndarray) -> bool:
    closest = np.clip(0.0, corners.min(axis=0), corners.max(axis=0))  # nearest point of the box's AABB to the base
    return bool(np.linalg.norm(closest) > ROBOT_BASE_RADIUS)


def place(draws: list[ObjectDraw], world: World, settings: SceneSettings, rng: np.random.Generator) -> list[tuple[float, float, float]] | None:
    """Draw collision-free (x, y, yaw) poses; None when an object exhausts ``max_retries`` (re-sample the scene).

    Footprints are the objects' rotated bounding rectangles, kept ``margin`` apart, inside the table and
    clear of the robot base. Both table halves (y < 0 and y > 0) must hold at least one object.
    """
    placed: list[np.ndarray] = []
    poses: list[tuple[float, float, float]] = []
    for draw in draws:
        slot = world.slots[draw.slot]
        local_min, local_max = slot.vertices.min(axis=0), slot.vertices.max(axis=0)
        for _ in range(settings.max_retries):
            x = rng.uniform(*settings.x_range)
            y = rng.uniform(*settings.y_range)
            yaw = rng.uniform(0.0, 2 * math.pi)
            corners = footprint(local_min, local_max, x, y, yaw, settings.margin / 2)
            if not (_inside_table(footprint(local_min, local_max, x, y, yaw, 0.0)) and _clear_of_robot(corners)):
                continue
            if any(rectangles_overlap(corners, other) for other in placed):
                continue
            placed.append(corners)
            poses.append((float(x), float(y), float(yaw)))
            break
        else:
            return None
    ys = [p[1] for p in poses]
    if len(poses) >= 2 and (min(ys) >= 0 or max(ys) < 0):
        return None
    return poses
