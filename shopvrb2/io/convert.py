"""Whole-dataset conversion between a shopvrb2 dataset folder and MuBlE's JSON layout."""

from __future__ import annotations

import json
import re
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import shopvrb2
from shopvrb2.errors import DatasetFileError, InvalidInputError
from shopvrb2.io.dataset import load, load_episodes, load_sequences
from shopvrb2.io.layout import atomic_write_text, claim_output, sequence_path, shard_path
from shopvrb2.io.manifest import Manifest, ShardEntry, finish_dataset, read_manifest
from shopvrb2.io.muble import export_scenes, instructions_to_muble, unexpressed_in_muble
from shopvrb2.io.muble_source import SOURCE_FILE, read_source_layout, read_sources, write_sources
from shopvrb2.io.shards import write_shard
from shopvrb2.records import Keyframe

_SPLIT_NAME = re.compile(r"^[a-z][a-z0-9_]*$")


@dataclass
class ExportReport:
    """What an export wrote, and what MuBlE's format could not hold (one line each)."""

    files: list[Path] = field(default_factory=list)
    sequences: int = 0
    unexpressed: list[str] = field(default_factory=list)


def is_private(root: Path | str, split: str) -> bool:
    """Whether ``split``'s ground truth is withheld (the manifest keeps it under private/, or its scenes say so)."""
    manifest = read_manifest(root)
    if split in manifest.settings.get("private_splits", ()) or any(s.split == split for s in manifest.private_shards):
        return True
    if any(s.split == split and s.path.startswith("private/") for s in manifest.sequence_shards):
        return True
    return any(s.ground_truth_withheld for s in load(root, split))


def export_muble(root: Path | str, split: str, out: Path | str, include_private: bool = False) -> ExportReport:
    """Write one split in MuBlE's layout: ``OUT/<split>_scenes.json`` (combined), ``OUT/scenes/<stem>.json``
    (one per scene), ``OUT/<split>_instructions.json``, ``OUT/images/`` and, when the dataset has
    demonstrations of the split, ``OUT/sequences/<stem>/sequence.json`` with PNG frames.

    A private split (its programs, weights and sequences are the answers) is refused unless
    ``include_private``; then its withheld ground truth is filled in from ``private/``.
    """
    root, out = Path(root), Path(out)
    private = is_private(root, split)
    if private and not include_private:
        raise InvalidInputError(f"split {split!r} of {root} is private (its programs, weights and sequences are the "
                                "answers); add --include-private to export it anyway")
    scenes = load_episodes(root, split) if private else load(root, split)
    sources = read_sources(root)
    path = out / f"{split}_scenes.json"
    report = ExportReport(files=export_scenes(scenes, path, split=split, sources=sources))
    instructions = path.with_name(f"{split}_instructions.json")
    atomic_write_text(instructions, json.dumps(instructions_to_muble(scenes, split, sources), indent=1) + "\n")
    report.files.append(instructions)
    report.unexpressed = unexpressed_in_muble(scenes)
    shards = [s for s in read_manifest(root).sequence_shards if s.split == split]
    if shards:
        from shopvrb2.io.muble_sequences import export_sequences

        report.sequences, posed, dropped = export_sequences(scenes, load_sequences(root, split), out / "sequences", sources)
        report.unexpressed += [f"{n} '{name}' keyframes have no MuBlE primitive: left out of sequence.json"
                               for name, n in sorted(dropped.items())]
        if posed and any(s.program and s.program[-1].type == "query_weight" for s in scenes):
            report.unexpressed.append("weight readings in sequence.json are our noisy scale's (MuBlE's sim reads the "
                                      "exact weight_gt): MuBlE's exact-equality answer check rejects most of them")
        if posed:
            report.unexpressed.append("sequence.json gripper_body holds the Panda gripper's bodies (MuBlE records a "
                                      "Robotiq 85's); frames are PNG re-encodings of the keyframe images")
    return report


def import_muble(source: Path | str, out: Path | str, dataset: str = "shop-vrb2", shard_size: int = 100,
                 instructions: Path | str | None = None,
                 sequences: Path | str | None = None) -> tuple[Manifest, list[str]]:
    """Turn MuBlE JSON (a dataset folder, a combined scenes file, a folder of per-scene files, or an
    instruction file beside its scenes) into a shopvrb2 dataset folder.

    Every instruction becomes an episode (several on one scene become several episodes of that scene);
    an instruction whose scene is not among the imported ones is an error. Scenes keep their ``split`` and
    are written in index order; what MuBlE has and our records do not (camera rotation, lamps, template
    indices) goes to ``OUT/muble-source.json`` so that an export gives it back. Returns the manifest and the
    notes on the import (one line each).
    """
    source, out = Path(source), Path(out)
    layout = read_source_layout(source, dataset=dataset, instructions=Path(instructions) if instructions else None,
                                sequences=Path(sequences) if sequences else None)
    by_split: dict[str, list] = {}
    for scene in sorted(layout.episodes, key=lambda s: (s.split, s.index)):
        if not _SPLIT_NAME.match(scene.split):
            raise DatasetFileError(f"{source}: scene {scene.index}: split {scene.split!r} is not a valid split name")
        by_split.setdefault(scene.split, []).append(scene)
    settings = {"imported_from": source.name, "dataset": dataset, "shard_size": shard_size}
    claim_output(out, settings)
    entries, sequence_entries = [], []
    for split, items in by_split.items():
        chunks = [items[i : i + shard_size] for i in range(0, len(items), shard_size)]
        for k, chunk in enumerate(chunks):
            keyframes = [kf for s in chunk for kf in layout.sequences.get(s.scene_id, [])]
            if keyframes:
                path = sequence_path(out, split, k, len(chunks))
                sequence_entries.append(ShardEntry(path=path.relative_to(out).as_posix(), split=split,
                                                   rows=len(keyframes), first_index=chunk[0].index,
                                                   sha256=write_shard(path, keyframes, Keyframe)))
            path = shard_path(out, split, k, len(chunks))
            sha = write_shard(path, chunk)
            entries.append(ShardEntry(path=path.relative_to(out).as_posix(), split=split, rows=len(chunk),
                                      first_index=chunk[0].index, sha256=sha))
    if layout.sources:
        write_sources(out, layout.sources)
    manifest = Manifest(shopvrb2_version=shopvrb2.__version__, dataset=dataset, seed=0, settings=settings,
                        counts={s: len(v) for s, v in by_split.items()}, shards=entries,
                        sequence_shards=sequence_entries)
    finish_dataset(out, manifest)
    families = Counter(s.family for s in layout.episodes if s.family)
    notes = [*layout.notes, "families: " + ", ".join(f"{k} {v}" for k, v in sorted(families.items()))] if families \
        else list(layout.notes)
    return manifest, notes


__all__ = ["SOURCE_FILE", "ExportReport", "export_muble", "import_muble", "is_private"]
