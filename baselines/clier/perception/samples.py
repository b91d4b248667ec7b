"""Perception training and test samples: demonstration keyframes of a dataset's public splits with their
instance, table and robot masks, the scene's camera and each object's visible attributes.

Only public files are read (``data/`` for the scenes, ``sequences/`` for the keyframes); a keyframe
written before format 2.1 has no table or robot mask and is refused by the dataset reader.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pycocotools import mask as mask_utils

from shopvrb2.baselines.clier.perception.frames import decode, world_points
from shopvrb2.errors import DatasetFileError
from shopvrb2.io.layout import PRIVATE_DIR
from shopvrb2.io.manifest import read_manifest
from shopvrb2.io.shards import read_table
from shopvrb2.records import Camera, Keyframe, RLEMask, SceneObject

SCENE_COLUMNS = ["scene_id", "camera", "objects"]


@dataclass
class Frame:
    """One keyframe decoded: RGB, depth (m), world points, the per-object masks and the scene's facts."""

    scene_id: str
    step: int
    rgb: np.ndarray
    depth: np.ndarray
    points: np.ndarray
    masks: list[np.ndarray]
    table: np.ndarray
    robot: np.ndarray
    keyframe: Keyframe
    objects: list[SceneObject]
    camera: Camera

    def instance_map(self) -> np.ndarray:
        """(H, W) int32: the object index of each pixel, -1 elsewhere."""
        out = np.full(self.depth.shape, -1, np.int32)
        for i, m in enumerate(self.masks):
            out[m] = i
        return out


def rle_decode(rle: RLEMask) -> np.ndarray:
    return mask_utils.decode({"size": list(rle.size), "counts": rle.counts.encode("ascii")}).astype(bool)


def scenes_of(root: Path, split: str) -> dict[str, tuple[Camera, list[SceneObject]]]:
    """Camera and objects of every scene of a split (the public rows), by scene id."""
    out = {}
    for shard in read_manifest(root).shards:
        if shard.split != split or shard.path.startswith(f"{PRIVATE_DIR}/"):
            continue
        for row in read_table(root / shard.path, columns=SCENE_COLUMNS).to_pylist():
            out[row["scene_id"]] = (Camera.model_validate(row["camera"]),
                                    [SceneObject.model_validate(o) for o in row["objects"]])
    return out


def frames(root: Path | str, split: str, every: int = 1, private: bool = False) -> Iterator[Frame]:
    """Every ``every``-th keyframe of a split's public demonstrations (with ``private``, for a benchmark
    of the test split: its private ones too), decoded, in file order."""
    root = Path(root)
    scenes = scenes_of(root, split)
    paths = [s.path for s in read_manifest(root).sequence_shards
             if s.split == split and (private or not s.path.startswith(f"{PRIVATE_DIR}/"))]
    if not paths:
        raise DatasetFileError(f"{root}: no public demonstrations for split {split!r} (generated with --no-sequences?)")
    k = 0
    for path in paths:
        for row in read_table(root / path).to_pylist():
            k += 1
            if (k - 1) % every:
                continue
            keyframe = Keyframe.model_validate(row)
            if keyframe.table_mask is None or keyframe.robot_mask is None or keyframe.scene_id not in scenes:
                continue
            camera, objects = scenes[keyframe.scene_id]
            rgb, depth = decode(keyframe.image.bytes, keyframe.depth.bytes)
            camera = camera.resized(depth.shape[1], depth.shape[0])
            yield Frame(keyframe.scene_id, keyframe.step, rgb, depth, world_points(camera, depth),
                        [rle_decode(m) for m in keyframe.masks], rle_decode(keyframe.table_mask),
                        rle_decode(keyframe.robot_mask), keyframe, objects, camera)
