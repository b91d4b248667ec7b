"""Procedural object geometry: a visual trimesh and a concave-aware collision model per shape function.

Every shape function takes real-world dimensions in metres (the catalog entry's ``geometry``) and a size
``scale``, and returns a :class:`ShapeModel` with its origin at the bottom centre and +z up. Collision is a
set of convex parts (MuJoCo collides each mesh as its convex hull), so a bowl, a glass or a tray stays
hollow in simulation: a wall is cut into angular segments, each one convex, instead of one hull that
would fill the cavity.

To add a shape, write a function here and decorate it with ``@shape("name")``; a catalog entry then names
it in ``geometry.fn``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import trimesh

from shopvrb2.errors import CatalogError


@dataclass(frozen=True)
class Tint:
    """A fixed colour/material for a visual part that does not take the object's sampled appearance."""

    colour: str
    material: str


@dataclass(frozen=True)
class VisualPart:
    """A triangle mesh for rendering; ``tint`` None means it wears the object's material and colour."""

    vertices: np.ndarray
    faces: np.ndarray
    tint: Tint | None = None


@dataclass(frozen=True)
class CollisionPart:
    """One convex collision element: a MuJoCo primitive (box/cylinder) or a convex mesh.

    ``size`` follows MuJoCo: box half-extents, cylinder (radius, half-height). Mesh parts that share a
    ``mesh_key`` share one mesh asset (the angular segments of a revolved wall are one mesh, rotated).
    """

    kind: str
    pos: tuple[float, float, float]
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    size: tuple[float, ...] = ()
    mesh_key: str = ""
    vertices: np.ndarray | None = field(default=None, compare=False)


@dataclass(frozen=True)
class GraspGeometry:
    """Where a parallel gripper can hold a shape, in its local frame (origin at the bottom centre).

    ``side``: the fingers close on opposite outer faces ``width`` apart at height ``grip_z``; the closing
    axis may point along any of ``closing_yaws`` (local radians; empty = any direction, a round body).
    ``rim``: one finger inside the wall and one outside, on the wall's middle line at ``radius`` from the
    axis; the closing axis is radial, at any azimuth except within ``handle_clearance`` of ``handle_yaw``
    (a mug handle), or only at the azimuths ``closing_yaws`` when given (the walls of a box).
    ``wall_segments``: a side grasp of a revolved wall of this many flat segments prefers closing across
    segment middles (at a seam each pad presses two segments, springs in parallel: a squeeze reads 2x).
    ``hold_force``: the grip force (N per finger) that holds it, where the robot's default would crush it.
    """

    kind: str
    grip_z: float
    width: float
    radius: float = 0.0
    closing_yaws: tuple[float, ...] = ()
    handle_yaw: float | None = None
    handle_clearance: float = math.radians(60)
    wall_segments: int = 0
    hold_force: float | None = None


#: Widest outer span grasped from the side: the Panda hand opens 80 mm and each finger needs 7 mm clearance.
SIDE_GRASP_MAX_WIDTH = 0.066
RIM_GRIP_DEPTH = 0.016  # the finger pad's centre sits this far below the rim
SIDE_GRIP_DEPTH = 0.024  # ... this far below the top in a side grasp: the palm stays 7 mm above the top
#: N per finger holding a thin-walled vessel from the side. At the robot's 40 N a pad on one wall segment
#: of a soft plastic glass (2400 N/m) took 17 mm of penetration, deeper than its 2.6 mm wall, and the pads
#: went through it. A real planner grips a cup gently too; 15 N holds a 120 g glass with a wide margin
#: (pad friction 2).
THIN_WALL_HOLD_FORCE = 15.0


@dataclass(frozen=True)
class ShapeModel:
    """The geometry of one object at one size: visuals, convex collision parts, local extents, and how
    the gripper can hold it (``None``: too big for the Panda hand)."""

    visual: list[VisualPart]
    collision: list[CollisionPart]
    bbox: tuple[float, float, float]
    grasp: GraspGeometry | None = None


ShapeFunction = Callable[..., ShapeModel]
_SHAPES: dict[str, ShapeFunction] = {}
WALL_SEGMENTS = 12
MIN_FLOOR = 0.006  # collision floors are at least this thick: thinner ones let a dropped object tunnel through
#: A vessel stands on a thin square foot inscribed in its base disc; the disc and the wall segments start
#: this far above the foot's bottom. On a flat surface it then rests on one box–box contact patch (up to 4
#: contacts) instead of one contact per bottom wall segment, which was about half of every physics step's
#: collision and solver time (docs/performance.md); a tilt of about 1° brings the disc and wall down too.
WALL_CLEARANCE = 0.001
FOOT_HEIGHT = 0.003


def shape(name: str) -> Callable[[ShapeFunction], ShapeFunction]:
    """Register a shape function under ``name`` (refuses duplicates)."""

    def decorate(fn: ShapeFunction) -> ShapeFunction:
        if name in _SHAPES:
            raise ValueError(f"shape function {name!r} is already registered")
        _SHAPES[name] = fn
        return fn

    return decorate


def build_shape(geometry: dict, scale: float, where: str) -> ShapeModel:
    """Run the shape function named by ``geometry['fn']`` with the remaining keys as dimensions."""
    params = dict(geometry)
    fn_name = params.pop("fn", None)
    if fn_name not in _SHAPES:
        raise CatalogError(f"{where}: geometry.fn {fn_name!r} is not a shape function; available: {', '.join(sorted(_SHAPES))}")
    try:
        return _SHAPES[fn_name](scale=scale, **params)
    except TypeError as exc:
        raise CatalogError(f"{where}: bad geometry for shape {fn_name!r}: {exc}") from None


def shape_names() -> list[str]:
    return sorted(_SHAPES)


# ----------------------------------------------------------------------------------------------------
# Building blocks


def _mesh_part(mesh: trimesh.Trimesh, tint: Tint | None = None) -> VisualPart:
    return VisualPart(np.asarray(mesh.vertices, dtype=np.float64), np.asarray(mesh.faces, dtype=np.int32), tint)


def _box_mesh(extents, center) -> trimesh.Trimesh:
    return trimesh.creation.box(extents=extents, transform=trimesh.transformations.translation_matrix(center))


def _cylinder_mesh(radius, height, z0, sections=32) -> trimesh.Trimesh:
    transform = trimesh.transformations.translation_matrix((0, 0, z0 + height / 2))
    return trimesh.creation.cylinder(radius=radius, height=height, sections=sections, transform=transform)


def _box(extents, center) -> CollisionPart:
    return CollisionPart("box", tuple(float(c) for c in center), size=tuple(float(e) / 2 for e in extents))


def _cylinder(radius, height, z0) -> CollisionPart:
    return CollisionPart("cylinder", (0.0, 0.0, float(z0 + height / 2)), size=(float(radius), float(height / 2)))


def _standing_disc(radius: float, height: float, z0: float) -> list[CollisionPart]:
    """A base disc of ``height`` at ``z0`` that stands on a square foot: see ``WALL_CLEARANCE``."""
    half = 0.95 * radius / math.sqrt(2.0)
    return [_box((2 * half, 2 * half, FOOT_HEIGHT), (0.0, 0.0, z0 + FOOT_HEIGHT / 2)),
            _cylinder(radius, height, z0 + WALL_CLEARANCE)]


def _z_rotation(angle: float) -> tuple[float, float, float, float]:
    return (math.cos(angle / 2), 0.0, 0.0, math.sin(angle / 2))


def _offset_inward(outer: np.ndarray, thickness: float) -> np.ndarray:
    """Offset an (r, z) profile polyline by ``thickness`` towards the inside of the vessel."""
    tangents = np.diff(outer, axis=0)
    tangents /= np.linalg.norm(tangents, axis=1, keepdims=True)
    seg_normals = np.stack([-tangents[:, 1], tangents[:, 0]], axis=1)  # rotate +90°: points inwards/up
    normals = np.empty_like(outer)
    normals[0], normals[-1] = seg_normals[0], seg_normals[-1]
    normals[1:-1] = seg_normals[:-1] + seg_normals[1:]
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    return outer + thickness * normals


def _revolved_wall(outer: np.ndarray, thickness: float, z0: float, key: str):
    """Visual mesh and convex collision segments of a thin wall revolved from an outer (r, z) profile.

    The profile starts at the base edge (r > 0) and ends at the rim; the base disc is added as a cylinder.
    """
    outer = np.asarray(outer, dtype=np.float64)
    inner = _offset_inward(outer, thickness)
    inner[:, 0] = np.maximum(inner[:, 0], 1e-4)
    floor_z = max(thickness, float(inner[0, 1]))
    polygon = np.vstack([[1e-6, 0.0], outer, inner[::-1], [1e-6, floor_z]])
    polygon[:, 1] += z0
    visual = trimesh.creation.revolve(polygon, sections=48)
    half = math.pi / WALL_SEGMENTS
    stretch = 1.0 / math.cos(half)  # chords of the segments must cover the circle
    floor = max(floor_z, MIN_FLOOR)
    parts = _standing_disc(outer[0, 0], floor, z0) if z0 == 0.0 else [_cylinder(outer[0, 0], floor, z0 + WALL_CLEARANCE)]
    for band in range(len(outer) - 1):
        pts = []
        for (r, z) in (outer[band], outer[band + 1], inner[band], inner[band + 1]):
            for a in (-half, half):
                pts.append((r * stretch * math.cos(a), r * stretch * math.sin(a), z + z0 + WALL_CLEARANCE))
        vertices = np.asarray(pts)
        for k in range(WALL_SEGMENTS):
            parts.append(CollisionPart("mesh", (0.0, 0.0, 0.0), _z_rotation(2 * half * k), mesh_key=f"{key}_band{band}", vertices=vertices))
    return visual, parts


def _scaled(values: Sequence, scale: float) -> np.ndarray:
    return np.asarray(values, dtype=np.float64) * scale


# ----------------------------------------------------------------------------------------------------
# Shape functions


@shape("vessel")
def vessel(*, scale: float, profile: Sequence[Sequence[float]], thickness: float, handle: dict | None = None,
           stem: dict | None = None) -> ShapeModel:
    """A hollow revolved vessel (bowl, glass, mug, plate, wine glass).

    Args:
        profile: outer (radius, height) points from the base edge up to the rim.
        thickness: wall thickness.
        handle: optional mug handle ``{width, reach, bottom, top}`` on the +x side (heights from the base).
        stem: optional wine-glass foot and stem ``{foot_radius, foot_height, stem_radius, stem_height}``.
    """
    outer = _scaled(profile, scale)
    t = thickness * scale
    visual, collision = [], []
    z0 = 0.0
    if stem:
        foot_r, foot_h = stem["foot_radius"] * scale, stem["foot_height"] * scale
        stem_r, stem_h = stem["stem_radius"] * scale, stem["stem_height"] * scale
        visual += [_mesh_part(_cylinder_mesh(foot_r, foot_h, 0.0)), _mesh_part(_cylinder_mesh(stem_r, stem_h, foot_h, 16))]
        collision += [*_standing_disc(foot_r, foot_h, 0.0), _cylinder(stem_r, stem_h, foot_h)]
        z0 = foot_h + stem_h
    wall, parts = _revolved_wall(outer, t, z0, key="wall")
    visual.append(_mesh_part(wall))
    collision += parts
    radius = float(outer[:, 0].max())
    height = float(outer[-1, 1]) + z0
    extent_x = 2 * radius
    if handle:
        width, reach = handle["width"] * scale, handle["reach"] * scale
        bottom, top = handle["bottom"] * scale + z0, handle["top"] * scale + z0
        r_wall = float(np.interp((bottom + top) / 2 - z0, outer[:, 1], outer[:, 0])) - t / 2
        x_out = r_wall + reach
        bar = width * 0.8
        pieces = [
            ((reach, width, bar), (r_wall + reach / 2, 0, top - bar / 2)),
            ((reach, width, bar), (r_wall + reach / 2, 0, bottom + bar / 2)),
            ((bar, width, top - bottom), (x_out - bar / 2, 0, (top + bottom) / 2)),
        ]
        for extents, center in pieces:
            visual.append(_mesh_part(_box_mesh(extents, center)))
            collision.append(_box(extents, center))
        extent_x = radius + x_out
    if 2 * radius <= SIDE_GRASP_MAX_WIDTH and not handle and not stem:
        grasp = GraspGeometry("side", grip_z=max(height - SIDE_GRIP_DEPTH, height / 2), width=2 * radius,
                              wall_segments=WALL_SEGMENTS, hold_force=THIN_WALL_HOLD_FORCE)
    else:
        rim_radius = float(outer[-1, 0]) - t / 2
        grasp = GraspGeometry("rim", grip_z=height - min(RIM_GRIP_DEPTH, 0.6 * height), width=t, radius=rim_radius,
                              handle_yaw=0.0 if handle else None)
    return ShapeModel(visual, collision, (extent_x, 2 * radius, height), grasp)


@shape("open_box")
def open_box(*, scale: float, length: float, width: float, height: float, wall: float) -> ShapeModel:
    """A box open at the top (baking tray, square glass): a floor and four walls, each a convex box."""
    L, W, H, t = length * scale, width * scale, height * scale, wall * scale
    pieces = [
        ((L, W, t), (0, 0, t / 2)),
        ((L, t, H), (0, (W - t) / 2, H / 2)),
        ((L, t, H), (0, -(W - t) / 2, H / 2)),
        ((t, W - 2 * t, H), ((L - t) / 2, 0, H / 2)),
        ((t, W - 2 * t, H), (-(L - t) / 2, 0, H / 2)),
    ]
    visual = [_mesh_part(trimesh.util.concatenate([_box_mesh(e, c) for e, c in pieces]))]
    grasp = None
    if H >= 2 * RIM_GRIP_DEPTH:  # a glass, not a tray: grip the middle of a wall
        grasp = GraspGeometry("rim", grip_z=H - RIM_GRIP_DEPTH, width=t, radius=(min(L, W) - t) / 2,
                              closing_yaws=(0.0, math.pi / 2, math.pi, 3 * math.pi / 2) if L == W else (math.pi / 2, 3 * math.pi / 2))
    return ShapeModel(visual, [_box(e, c) for e, c in pieces], (L, W, H), grasp)


@shape("box")
def box(*, scale: float, length: float, width: float, height: float, lid_height: float = 0.0,
        lid: dict | None = None) -> ShapeModel:
    """A solid box (food box, chopping board, YCB boxes), optionally with a lid of a fixed colour."""
    L, W, H, lid_h = length * scale, width * scale, height * scale, lid_height * scale
    body_h = H - lid_h
    visual = [_mesh_part(_box_mesh((L, W, body_h), (0, 0, body_h / 2)))]
    collision = [_box((L, W, H), (0, 0, H / 2))]
    if lid_h > 0:
        visual.append(_mesh_part(_box_mesh((L, W, lid_h), (0, 0, body_h + lid_h / 2)), Tint(**lid) if lid else None))
    grasp = None
    if min(L, W) <= SIDE_GRASP_MAX_WIDTH and H >= 0.02:  # close across the narrower side
        grasp = GraspGeometry("side", grip_z=max(H - SIDE_GRIP_DEPTH, H / 2), width=min(L, W),
                              closing_yaws=(0.0, math.pi) if L <= W else (math.pi / 2, 3 * math.pi / 2))
    return ShapeModel(visual, collision, (L, W, H), grasp)


@shape("cylinder")
def cylinder(*, scale: float, diameter: float, height: float, cap_height: float = 0.0,
             cap_diameter: float | None = None, cap: dict | None = None) -> ShapeModel:
    """A solid cylinder (soda can, thermos, canister), optionally with a cap of a fixed colour."""
    r, H, cap_h = diameter * scale / 2, height * scale, cap_height * scale
    cap_r = (cap_diameter * scale / 2) if cap_diameter else r
    body_h = H - cap_h
    visual = [_mesh_part(_cylinder_mesh(r, body_h, 0.0))]
    # it stands on a square foot as a vessel does: a cylinder on the table top met it in one contact
    # point, on which a shoved can rocked and walked at a third of its friction (docs/performance.md)
    collision = _standing_disc(r, body_h - WALL_CLEARANCE, 0.0)
    if cap_h > 0:
        visual.append(_mesh_part(_cylinder_mesh(cap_r, cap_h, body_h), Tint(**cap) if cap else None))
        collision.append(_cylinder(cap_r, cap_h, body_h))
    d = 2 * max(r, cap_r)
    grasp = None
    if 2 * r <= SIDE_GRASP_MAX_WIDTH + 0.006 and H >= 0.02:  # a 72 mm thermos still leaves 4 mm per finger
        grasp = GraspGeometry("side", grip_z=max(H - SIDE_GRIP_DEPTH, H / 2), width=2 * max(r, cap_r))
    return ShapeModel(visual, collision, (d, d, H), grasp)


@shape("paddle")
def paddle(*, scale: float, length: float, width: float, thickness: float, handle_length: float,
           handle_width: float) -> ShapeModel:
    """A flat board with a handle along +x (irregular chopping board)."""
    L, W, T = length * scale, width * scale, thickness * scale
    hl, hw = handle_length * scale, handle_width * scale
    pieces = [((L, W, T), (-hl / 2, 0, T / 2)), ((hl, hw, T), ((L - hl) / 2 + hl / 2, 0, T / 2))]
    visual = [_mesh_part(trimesh.util.concatenate([_box_mesh(e, c) for e, c in pieces]))]
    return ShapeModel(visual, [_box(e, c) for e, c in pieces], (L + hl, W, T))
