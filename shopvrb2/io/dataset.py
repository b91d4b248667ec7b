"""Reading a generated dataset: ``shopvrb2.load`` (records or a DataFrame) and a PyTorch ``Dataset``."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from shopvrb2.errors import DatasetFileError, InvalidInputError
from shopvrb2.io.manifest import read_manifest
from shopvrb2.io.shards import read_shard, read_table
from shopvrb2.records import GroundTruth, Keyframe, Scene
from shopvrb2.registry import did_you_mean


def shard_paths(root: Path | str, split: str) -> list[Path]:
    """The shard files of ``split`` listed in the manifest, checked to exist."""
    root = Path(root)
    manifest = read_manifest(root)
    if split not in manifest.counts:
        raise InvalidInputError(f"unknown split {split!r}.{did_you_mean(split, manifest.counts)} {root} has: "
                                f"{', '.join(manifest.counts)}")
    if manifest.split_kind(split) == "challenge":
        raise DatasetFileError(f"split {split!r} of {root} is a challenge split: it publishes no rows (counts and "
                               "fingerprint only); its organiser evaluates agents on it (docs/challenge.md)")
    paths = [root / s.path for s in manifest.shards if s.split == split]
    for path in paths:
        if not path.exists():
            raise DatasetFileError(f"{path}: shard listed in the manifest is missing; rerun the generate command to restore it")
    return paths


def load(root: Path | str, split: str = "train", as_: Literal["records", "pandas"] = "records"):
    """Load one split of a dataset folder.

    Args:
        root: the folder written by ``shopvrb2 generate``.
        split: 'train', 'val' or 'test'.
        as_: 'records' → ``list[Scene]``; 'pandas' → a DataFrame with one row per scene.

    >>> scenes = shopvrb2.load("shopvrb2-data/shop-vrb2", split="val")        # doctest: +SKIP
    >>> scenes[0].objects[0].weight_g                                        # doctest: +SKIP
    """
    paths = shard_paths(root, split)
    if as_ == "records":
        return [scene for path in paths for scene in read_shard(path)]
    if as_ == "pandas":
        import pandas as pd

        frames = [read_table(path).to_pandas() for path in paths]
        return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()
    raise InvalidInputError(f"as_ must be 'records' or 'pandas', got {as_!r}")


def load_ground_truth(root: Path | str, split: str = "test") -> dict[str, GroundTruth]:
    """The withheld task ground truth of ``split`` by scene id (from ``private/``; for scoring)."""
    root = Path(root)
    manifest = read_manifest(root)
    paths = [root / s.path for s in manifest.private_shards if s.split == split]
    if not paths:
        raise DatasetFileError(f"{root}: no private ground truth for split {split!r} (it was generated public)")
    _check_private(root, split, paths)
    return {gt.scene_id: gt for path in paths for gt in read_shard(path, GroundTruth)}


def _check_private(root: Path, split: str, paths: list[Path]) -> None:
    if not all(p.exists() for p in paths):
        raise DatasetFileError(f"split {split!r} of {root} is private and this folder has no private/ (a public "
                               "release): the dataset's organiser holds its ground truth; evaluate on train or val, "
                               "or submit to the organiser's hosted evaluation (docs/challenge.md)")


def _challenge_scenes(root: Path, split: str, images: bool) -> list[Scene]:
    manifest = read_manifest(root)
    paths = [root / s.path for s in manifest.private_scene_shards if s.split == split]
    _check_private(root, split, paths)
    columns = None if images else [f for f in Scene.model_fields if f not in ("image", "depth")]
    empty = {"bytes": b"", "path": ""}
    return [Scene.model_validate(row if images else {**row, "image": empty, "depth": empty})
            for path in paths for row in read_table(path, columns=columns).to_pylist()]


def load_episodes(root: Path | str, split: str = "test", images: bool = True) -> list[Scene]:
    """The scenes of ``split`` with their task ground truth filled in from ``private/`` where it was withheld
    (for the evaluator and privileged agents; never hand these to an agent under test). ``images=False``
    leaves the rendered RGB and depth out (empty), which the simulator does not need."""
    if read_manifest(root).split_kind(split) == "challenge":
        return _challenge_scenes(Path(root), split, images)
    if images:
        scenes = load(root, split)
    else:
        columns = [f for f in Scene.model_fields if f not in ("image", "depth")]
        empty = {"bytes": b"", "path": ""}
        scenes = [Scene.model_validate({**row, "image": empty, "depth": empty})
                  for path in shard_paths(root, split) for row in read_table(path, columns=columns).to_pylist()]
    if not any(s.ground_truth_withheld for s in scenes):
        return scenes
    truth = load_ground_truth(root, split)
    return [with_ground_truth(s, truth[s.scene_id]) if s.ground_truth_withheld else s for s in scenes]


def with_ground_truth(scene: Scene, truth: GroundTruth) -> Scene:
    """A withheld public scene with its private ground truth (task and hidden properties) filled back in."""
    hidden = {h.index: h for h in truth.hidden}
    objects = [o.model_copy(update={"weight_g": hidden[o.index].weight_g, "stiffness": hidden[o.index].stiffness,
                                    "fill": hidden[o.index].fill})
               if o.index in hidden else o for o in scene.objects]
    fields = ("family", "template_id", "program", "answer", "goal", "target")
    return scene.model_copy(update={"objects": objects, **{f: getattr(truth, f) for f in fields}})


def load_sequences(root: Path | str, split: str = "train") -> dict[str, list[Keyframe]]:
    """The oracle demonstrations of ``split``: keyframes in order, by scene id."""
    root = Path(root)
    manifest = read_manifest(root)
    paths = [root / s.path for s in manifest.sequence_shards if s.split == split]
    if not paths:
        raise DatasetFileError(f"{root}: no demonstrations for split {split!r} (generated with --no-sequences?)")
    episodes: dict[str, list[Keyframe]] = {}
    for path in paths:
        for keyframe in read_shard(path, Keyframe):
            episodes.setdefault(keyframe.scene_id, []).append(keyframe)
    return episodes


class SceneDataset:
    """A PyTorch map-style dataset over one split: ``dataset[i]`` → dict of tensors and attributes.

    Each item has ``image`` (3, H, W) uint8, ``depth`` (H, W) float32 metres, ``masks`` (N, H, W) bool,
    ``weights_g`` (N,) float32 and the :class:`Scene` record under ``scene``. Use ``collate_fn=list`` or a
    custom collate, as object counts differ between scenes.
    """

    def __init__(self, root: Path | str, split: str = "train") -> None:
        self.scenes: list[Scene] = load(root, split)

    def __len__(self) -> int:
        return len(self.scenes)

    def __getitem__(self, i: int) -> dict:
        import cv2
        import numpy as np
        import torch
        from pycocotools import mask as mask_utils

        scene = self.scenes[i]
        rgb = cv2.imdecode(np.frombuffer(scene.image.bytes, np.uint8), cv2.IMREAD_COLOR)[:, :, ::-1]
        depth = cv2.imdecode(np.frombuffer(scene.depth.bytes, np.uint8), cv2.IMREAD_UNCHANGED)
        masks = np.stack([mask_utils.decode({"size": list(o.mask.size), "counts": o.mask.counts}) for o in scene.objects])
        return {
            "image": torch.from_numpy(np.ascontiguousarray(rgb.transpose(2, 0, 1))),
            "depth": torch.from_numpy(depth.astype(np.float32) / 1000.0),
            "masks": torch.from_numpy(masks.astype(bool)),
            "weights_g": torch.tensor([float("nan") if o.weight_g is None else o.weight_g for o in scene.objects],
                                      dtype=torch.float32),
            "scene": scene,
        }


def get_scene(root: Path | str, index: int) -> Scene:
    """The scene with global ``index`` (generated datasets number train, then val, then test)."""
    import pyarrow.compute as pc

    root = Path(root)
    manifest = read_manifest(root)
    for shard in manifest.shards:
        path = root / shard.path
        if index in read_table(path, columns=["index"]).column("index").to_pylist():
            table = read_table(path)
            return Scene.model_validate(table.filter(pc.equal(table.column("index"), index)).to_pylist()[0])
    total = sum(manifest.counts.values())
    raise InvalidInputError(f"scene {index} is not in {root}: it holds {total} scenes (indices 0..{total - 1} when generated)")
