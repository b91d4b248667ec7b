"""Pictures a person would rather look at: a scene image with instance masks, outlines and labels."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
from pycocotools import mask as mask_utils

from shopvrb2.io.layout import atomic_write_bytes
from shopvrb2.records import Scene

_OVERLAY = [(230, 25, 75), (60, 180, 75), (255, 225, 25), (0, 130, 200), (245, 130, 48), (145, 30, 180), (70, 240, 240), (240, 50, 230)]


def decode_image(data: bytes) -> np.ndarray:
    """RGB uint8 (H, W, 3) from PNG bytes."""
    return cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)[:, :, ::-1]


def draw_scene(scene: Scene, alpha: float = 0.45) -> np.ndarray:
    """The scene's RGB image with each object's mask tinted, outlined and labelled ("0 red mug 84.1 g")."""
    canvas = decode_image(scene.image.bytes).copy()
    for obj in scene.objects:
        colour = np.array(_OVERLAY[obj.index % len(_OVERLAY)], dtype=np.float32)
        mask = mask_utils.decode({"size": list(obj.mask.size), "counts": obj.mask.counts}).astype(bool)
        canvas[mask] = (canvas[mask] * (1 - alpha) + colour * alpha).astype(np.uint8)
        contours, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        cv2.drawContours(canvas, contours, -1, tuple(int(c) for c in colour), 2)
    for obj in scene.objects:
        u, v, _ = obj.pixel_coords
        label = f"{obj.index} {obj.colour} {obj.material} {obj.name} {'?' if obj.weight_g is None else f'{obj.weight_g:.1f}'} g"
        org = (int(np.clip(u - 60, 2, canvas.shape[1] - 200)), int(np.clip(v, 14, canvas.shape[0] - 4)))
        cv2.putText(canvas, label, org, cv2.FONT_HERSHEY_SIMPLEX, 0.42, (0, 0, 0), 3, cv2.LINE_AA)
        cv2.putText(canvas, label, org, cv2.FONT_HERSHEY_SIMPLEX, 0.42, (255, 255, 255), 1, cv2.LINE_AA)
    return canvas


def write_png(path: str | Path, rgb: np.ndarray) -> None:
    """Write an RGB image as PNG, atomically."""
    ok, buf = cv2.imencode(".png", rgb[:, :, ::-1])
    assert ok, "PNG encoding failed"
    atomic_write_bytes(Path(path), buf.tobytes())
