"""Geometric pose of a segmented object from its mask, the depth and the camera.

The mask's pixels are back-projected to the world. The footprint is the minimum-area rectangle around
their x-y positions (robust percentiles drop stray edge pixels); its centre gives the position and its
angle the yaw, and the object's bottom is the lowest of its points (the camera looks down at an angle, so
sides are seen down to near the support; below ``ON_TABLE_M`` it is the table). A round object (a
cylindrical or hemispherical shape by the attribute head) shows only its near half: its diameter is its
width across the line of sight, and its centre lies half a diameter beyond its nearest point; its yaw is 0.

Transparent objects return the depth of what is behind them (most of their points lie on the table):
their position comes instead from the silhouette (:func:`silhouette_position`): the mask's lowest pixels
are where the object's nearest edge meets the table, seen through :func:`ray_to_table`, and its centre lies
half the silhouette's width at that edge beyond it, along the line of sight. (A bottom-centre pixel
regressed by the attribute network, which this replaced, put wine glasses a median 3.9 cm off; the
silhouette, 0.5 cm: 42 wine glasses of the first 100 test scenes' first keyframes.)
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from shopvrb2.records import Camera, TargetEstimate

TRIM = 2.0  # percent of points dropped at each end, per axis
ROUND_SHAPES = frozenset({"cylindrical", "hemisphere"})
SEE_THROUGH_M = 0.004  # points lower than this are the table seen through the object
SEE_THROUGH_SHARE = 0.4
EDGE_ROWS = 4  # rows of the silhouette's bottom whose width is taken as the footprint's across the view
ON_TABLE_M = 0.015  # a lowest point below this is the table: the bottom is snapped to z = 0


@dataclass(frozen=True)
class Pose:
    """Bottom-centre position (world, m), yaw (rad), extent along the object's own x, y, z (m)."""

    position: tuple[float, float, float]
    yaw: float
    size: tuple[float, float, float]

    @property
    def aabb(self) -> tuple[np.ndarray, np.ndarray]:
        """The world axis-aligned box of the oriented box."""
        c, s = abs(np.cos(self.yaw)), abs(np.sin(self.yaw))
        half = np.array([c * self.size[0] + s * self.size[1], s * self.size[0] + c * self.size[1]]) / 2
        x, y, z = self.position
        return np.array([x - half[0], y - half[1], z]), np.array([x + half[0], y + half[1], z + self.size[2]])

    def estimate(self, category: str, round_shape: bool = False) -> TargetEstimate:
        yaw = 0.0 if round_shape else self.yaw
        return TargetEstimate(position=self.position, orientation=(float(np.cos(yaw / 2)), 0.0, 0.0, float(np.sin(yaw / 2))),
                              size=self.size, category=category)


def _rays(camera: Camera, u: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World origin (3,) and directions (N, 3) of the rays through pixels (u, v)."""
    extrinsic = np.asarray(camera.world_to_camera, dtype=np.float64).reshape(4, 4)
    rotation, translation = extrinsic[:3, :3], extrinsic[:3, 3]
    cam = np.stack([(u - camera.cx) / camera.fx, (v - camera.cy) / camera.fy, np.ones_like(u, dtype=np.float64)], -1)
    return -rotation.T @ translation, cam @ rotation


def ray_to_table(camera: Camera, u: float, v: float) -> tuple[float, float]:
    """Where the ray through pixel (u, v) meets the table plane z = 0 (x, y in the world)."""
    origin, ray = _rays(camera, np.array([u], np.float64), np.array([v], np.float64))
    t = -origin[2] / min(ray[0, 2], -1e-6)
    return float(origin[0] + t * ray[0, 0]), float(origin[1] + t * ray[0, 1])


def silhouette_position(camera: Camera, mask: np.ndarray) -> tuple[float, float] | None:
    """The footprint centre (x, y) of an object standing on the table, from its mask alone: the ray through
    the bottom of the mask meets the table at the object's nearest edge; the centre lies half the width of
    the mask's lowest ``EDGE_ROWS`` rows (at that edge's distance) beyond it, away from the camera."""
    vs, us = np.nonzero(mask)
    if len(vs) == 0:
        return None
    bottom = int(vs.max())
    edge = vs >= bottom - 1
    near = np.asarray(ray_to_table(camera, float(us[edge].mean()) + 0.5, bottom + 1.0))
    band = vs >= bottom - EDGE_ROWS
    left = np.asarray(ray_to_table(camera, float(us[band].min()), bottom + 1.0))
    right = np.asarray(ray_to_table(camera, float(us[band].max()) + 1.0, bottom + 1.0))
    view = near - np.asarray(camera.position[:2], dtype=np.float64)
    view /= max(float(np.linalg.norm(view)), 1e-9)
    centre = near + view * float(np.linalg.norm(right - left)) / 2
    return float(centre[0]), float(centre[1])


def estimate_pose(points: np.ndarray, mask: np.ndarray, camera_xy: tuple[float, float] | None = None) -> Pose | None:
    """The pose of the object whose pixels are ``mask`` in the world ``points`` (H, W, 3); None if too few.
    With the camera's x-y position, the object is taken as round (see the module docstring)."""
    xyz = points[mask]
    if len(xyz) < 8:
        return None
    lo, hi = np.percentile(xyz, (TRIM, 100 - TRIM), axis=0)
    inside = np.all((xyz >= lo) & (xyz <= hi), axis=1)
    xyz = xyz[inside] if inside.sum() >= 8 else xyz
    bottom, top = (float(q) for q in np.percentile(xyz[:, 2], (1, 99)))
    bottom = 0.0 if bottom < ON_TABLE_M else bottom
    height = max(top - bottom, 0.005)
    if camera_xy is not None:  # round: only the near half is seen; the width across the view is the diameter
        view = np.mean(xyz[:, :2], axis=0) - np.asarray(camera_xy)
        view /= max(float(np.linalg.norm(view)), 1e-9)
        lateral = np.array([-view[1], view[0]])
        along, across = xyz[:, :2] @ view, xyz[:, :2] @ lateral
        diameter = float(np.ptp(across))
        centre = view * (along.min() + diameter / 2) + lateral * (across.min() + diameter / 2)
        return Pose((float(centre[0]), float(centre[1]), bottom), 0.0, (diameter, diameter, height))
    (cx, cy), (a, b), angle = cv2.minAreaRect(xyz[:, :2].astype(np.float32))
    yaw = np.deg2rad(angle)
    if a < b:  # own x along the long side
        a, b, yaw = b, a, yaw + np.pi / 2
    yaw = float((yaw + np.pi / 2) % np.pi - np.pi / 2)
    return Pose((float(cx), float(cy), bottom), yaw, (float(a), float(b), height))
