"""The dataset manifest (``manifest.json``): what was generated, with which settings, and shard hashes."""

from __future__ import annotations

import json
from pathlib import Path

from pydantic import BaseModel, ConfigDict, ValidationError, field_validator

from shopvrb2.errors import DatasetFileError
from shopvrb2.io.layout import CARD_PATH, FORMAT_VERSION, MANIFEST_PATH, atomic_write_text, format_readable


class ShardEntry(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")
    path: str
    split: str
    rows: int
    first_index: int
    sha256: str


class LevelEntry(BaseModel):
    """A generalisation level of the dataset: its test split and how it was held out (docs/levels.md)."""

    model_config = ConfigDict(frozen=True, extra="forbid")
    name: str  # the split
    number: int
    title: str
    held_out: str
    episodes_per_family: int


class Manifest(BaseModel):
    """Deterministic description of a dataset folder (no timestamps: same seed → same bytes)."""

    model_config = ConfigDict(frozen=True, extra="forbid")
    format_version: str = FORMAT_VERSION
    shopvrb2_version: str
    dataset: str
    seed: int
    weight_profile: str = "default"  # hidden properties: 'default' or 'muble' (shopvrb2.catalog.hidden)
    settings: dict
    counts: dict[str, int]
    shards: list[ShardEntry]
    private_shards: list[ShardEntry] = []
    sequence_shards: list[ShardEntry] = []  # oracle demonstrations (Keyframe rows); private splits' under private/
    private_scene_shards: list[ShardEntry] = []  # challenge splits: the scene rows, only under private/
    split_kinds: dict[str, str] = {}  # split → public, reproducible (private, from the public seed) or challenge
    levels: list[LevelEntry] = []  # generalisation-level splits (generate --levels), in level order

    def split_kind(self, split: str) -> str:
        """How ``split`` is published: public, reproducible or challenge."""
        return self.split_kinds.get(split, "reproducible" if any(s.split == split for s in self.private_shards)
                                    else "public")

    @field_validator("counts")
    @classmethod
    def _split_order(cls, counts: dict[str, int]) -> dict[str, int]:
        order = {"train": 0, "val": 1, "test": 2}
        return dict(sorted(counts.items(), key=lambda kv: order.get(kv[0], 3)))


def write_manifest(root: Path, manifest: Manifest) -> None:
    atomic_write_text(root / MANIFEST_PATH, json.dumps(manifest.model_dump(mode="json"), indent=2, sort_keys=True) + "\n")


def finish_dataset(root: Path, manifest: Manifest) -> None:
    """Write the manifest and the dataset card: the last step of a job, after every shard is in place."""
    from shopvrb2.io.card import render_card

    write_manifest(root, manifest)
    atomic_write_text(root / CARD_PATH, render_card(manifest))


def read_manifest(root: Path) -> Manifest:
    """Read ``DIR/manifest.json``; a missing or malformed file is a :class:`DatasetFileError`."""
    path = Path(root) / MANIFEST_PATH
    if not path.exists():
        raise DatasetFileError(f"{root}: no {MANIFEST_PATH}; not a finished shopvrb2 dataset (run 'shopvrb2 generate --out {root}')")
    try:
        payload = json.loads(path.read_text())
        version = str(payload.get("format_version", "?")) if isinstance(payload, dict) else "?"
        if not format_readable(version):
            raise DatasetFileError(f"{root}: dataset format {version}, this shopvrb2 reads format {FORMAT_VERSION} "
                                   "(2.1 added keyframe table/robot masks and level splits); "
                                   "regenerate it with 'shopvrb2 generate' (same seed and settings) or install the "
                                   "shopvrb2 that wrote it")
        return Manifest.model_validate(payload)
    except (json.JSONDecodeError, ValidationError) as exc:
        raise DatasetFileError(f"{path}: malformed manifest ({str(exc).splitlines()[0]})") from None
