"""RGB-D frames as the vision track sends them: decoding, back-projection and the network inputs.

Frames are PNG RGB and 16-bit PNG depth in millimetres at ``EpisodeInfo.camera`` size. The segmentation
network sees them at half resolution with five channels: RGB, depth and height above the table (the
back-projected world z), which makes table and objects easy to tell apart.
"""

from __future__ import annotations

import cv2
import numpy as np

from shopvrb2.records import Camera

SCALE = 2  # the segmentation network runs at 1/SCALE of the frame size
CHANNELS = 5
HEIGHT_RANGE = 0.4  # m: heights are clipped to [-0.05, 0.4] and divided by this


def decode(rgb_png: bytes, depth_png: bytes) -> tuple[np.ndarray, np.ndarray]:
    """RGB (H, W, 3) uint8 and depth in metres (H, W) float32 (0 = no hit)."""
    bgr = cv2.imdecode(np.frombuffer(rgb_png, np.uint8), cv2.IMREAD_COLOR)
    depth = cv2.imdecode(np.frombuffer(depth_png, np.uint8), cv2.IMREAD_UNCHANGED)
    if bgr is None or depth is None:
        raise ValueError("undecodable RGB-D frame")
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), depth.astype(np.float32) / 1000.0


def world_points(camera: Camera, depth: np.ndarray) -> np.ndarray:
    """World coordinates (H, W, 3) float32 of every pixel (pinhole intrinsics, inverse extrinsic)."""
    v, u = np.indices(depth.shape, dtype=np.float32)
    cam = np.stack([(u - camera.cx) * depth / camera.fx, (v - camera.cy) * depth / camera.fy, depth], -1)
    extrinsic = np.asarray(camera.world_to_camera, dtype=np.float32).reshape(4, 4)
    return ((cam - extrinsic[:3, 3]) @ extrinsic[:3, :3]).astype(np.float32)


def network_input(rgb: np.ndarray, depth: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(CHANNELS, H/SCALE, W/SCALE) float32: RGB in [0, 1], depth / 2 m, height above the table."""
    h, w = depth.shape
    size = (w // SCALE, h // SCALE)
    small_rgb = cv2.resize(rgb, size, interpolation=cv2.INTER_AREA).astype(np.float32) / 255.0
    small_depth = depth[SCALE // 2::SCALE, SCALE // 2::SCALE]
    height = np.where(depth > 0, points[..., 2], 0.0)[SCALE // 2::SCALE, SCALE // 2::SCALE]
    height = np.clip(height, -0.05, HEIGHT_RANGE) / HEIGHT_RANGE
    return np.concatenate([small_rgb.transpose(2, 0, 1), small_depth[None] / 2.0, height[None]]).astype(np.float32)
