"""Whole-dataset conversion between a shopvrb2 dataset folder and MuBlE scene JSON."""

from __future__ import annotations

import json
import re
from pathlib import Path

import shopvrb2
from shopvrb2.errors import DatasetFileError
from shopvrb2.io.dataset import load, load_sequences
from shopvrb2.io.layout import atomic_write_text, claim_output, shard_path
from shopvrb2.io.manifest import Manifest, ShardEntry, finish_dataset, read_manifest
from shopvrb2.io.muble import export_scenes, import_instructions, import_scenes, instructions_to_muble
from shopvrb2.io.muble_sequences import export_sequences
from shopvrb2.io.shards import write_shard

_SPLIT_NAME = re.compile(r"^[a-z][a-z0-9_]*$")


def export_muble(root: Path | str, split: str, out: Path | str) -> Path:
    """Write one split as ``OUT/<split>_scenes.json``, ``OUT/<split>_instructions.json``, ``OUT/images/`` and,
    when the dataset has public demonstrations of the split, ``OUT/sequences/<scene id>/sequence.json``.

    Returns the scenes file. Withheld ground truth stays withheld (programs are empty in the export, and
    private demonstrations are not exported).
    """
    scenes = load(root, split)
    path = Path(out) / f"{split}_scenes.json"
    export_scenes(scenes, path, split=split)
    atomic_write_text(path.with_name(f"{split}_instructions.json"),
                      json.dumps(instructions_to_muble(scenes, split), indent=1) + "\n")
    public = [s for s in read_manifest(root).sequence_shards if s.split == split and not s.path.startswith("private/")]
    if public:
        export_sequences(scenes, load_sequences(root, split), Path(out) / "sequences")
    return path


def import_muble(source: Path | str, out: Path | str, dataset: str = "shop-vrb2", shard_size: int = 100) -> Manifest:
    """Turn MuBlE scene JSON (a combined file, one scene, or a folder) into a shopvrb2 dataset folder.

    Scenes keep their ``split`` and are written in index order; the folder then loads like a generated one.
    """
    source, out = Path(source), Path(out)
    scenes = import_scenes(source, dataset=dataset)
    beside = source.with_name(source.name.replace("_scenes.json", "_instructions.json"))
    if source.is_file() and beside != source and beside.exists():  # MuBlE ships instructions in a sibling file
        tasks = import_instructions(beside)
        scenes = [s.model_copy(update=tasks[s.index]) if s.index in tasks and not s.instruction else s for s in scenes]
    by_split: dict[str, list] = {}
    for scene in sorted(scenes, key=lambda s: (s.split, s.index)):
        if not _SPLIT_NAME.match(scene.split):
            raise DatasetFileError(f"{source}: scene {scene.index}: split {scene.split!r} is not a valid split name")
        by_split.setdefault(scene.split, []).append(scene)
    settings = {"imported_from": source.name, "dataset": dataset, "shard_size": shard_size}
    claim_output(out, settings)
    entries = []
    for split, items in by_split.items():
        chunks = [items[i : i + shard_size] for i in range(0, len(items), shard_size)]
        for k, chunk in enumerate(chunks):
            path = shard_path(out, split, k, len(chunks))
            sha = write_shard(path, chunk)
            entries.append(ShardEntry(path=path.relative_to(out).as_posix(), split=split, rows=len(chunk),
                                      first_index=chunk[0].index, sha256=sha))
    manifest = Manifest(shopvrb2_version=shopvrb2.__version__, dataset=dataset, seed=0, settings=settings,
                        counts={s: len(v) for s, v in by_split.items()}, shards=entries)
    finish_dataset(out, manifest)
    return manifest
