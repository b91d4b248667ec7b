"""Reading MuBlE's dataset layouts into episodes, and what an import keeps of MuBlE's own fields.

MuBlE ships a dataset as a combined ``<name>_scenes.json`` and/or a ``scenes/`` folder of per-scene files,
one or more ``<name>_instructions.json`` (several instructions may be posed on one scene) and
``<stem>/sequence.json`` recordings. :func:`read_source_layout` finds the parts, pairs every instruction with
its scene and says what it did, one line each. Fields MuBlE has and our records do not (the camera's Euler
rotation, ``lamp_params``, template indices) are kept in ``muble-source.json`` in the dataset folder, so that
``shopvrb2 export`` writes them back.
"""

from __future__ import annotations

import json
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from shopvrb2.errors import DatasetFileError
from shopvrb2.io.layout import atomic_write_text
from shopvrb2.io.muble import (
    FAMILY_FROM_MUBLE,
    MubleInstruction,
    instruction_to_muble,
    read_instructions,
    read_scene_docs,
    scene_from_doc,
    scene_to_muble,
)
from shopvrb2.io.muble_sequence_import import find_sequences, keyframes_from_muble, read_sequence
from shopvrb2.records import Keyframe, Scene

SOURCE_FILE = "muble-source.json"
_FLOAT_TOLERANCE = 1e-9


@dataclass
class SourceLayout:
    """The episodes read from a MuBlE source, MuBlE's own fields per episode, and notes on the import."""

    episodes: list[Scene]
    sources: dict[str, dict] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    sequences: dict[str, list[Keyframe]] = field(default_factory=dict)  # scene id → demonstration keyframes


def _load_json(path: Path) -> Any:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise DatasetFileError(f"{path}: cannot read: {exc.strerror or exc}") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise DatasetFileError(f"{path.name}: not JSON: {exc}") from None


def _kind(path: Path) -> str:
    """'scenes', 'instructions' or 'sequence' for a MuBlE JSON file."""
    doc = _load_json(path)
    if isinstance(doc, dict) and "instructions" in doc:
        return "instructions"
    if isinstance(doc, dict) and "observations" in doc and "info" in doc:
        return "sequence"
    return "scenes"


def _one(paths: list[Path], what: str, where: Path) -> Path | None:
    if len(paths) > 1:
        raise DatasetFileError(f"{where}: {len(paths)} {what} files ({', '.join(p.name for p in paths)}); "
                               "name the one to import with --instructions")
    return paths[0] if paths else None


def _instruction_files(folder: Path) -> list[Path]:
    return sorted(p for p in folder.glob("*instructions*.json") if p.is_file())


def locate(source: Path, instructions: Path | None) -> tuple[Path, Path | None]:
    """The scenes (a file or a folder of per-scene files) and the instruction file of a MuBlE source."""
    if not source.exists():
        raise DatasetFileError(f"{source}: no such file or folder")
    if source.is_file():
        kind = _kind(source)
        if kind == "sequence":
            raise DatasetFileError(
                f"{source}: a MuBlE sequence.json (one recorded episode, no scene camera, split or relations); "
                "import the scenes it was recorded on (the dataset folder, its *_scenes.json or scenes/), then "
                "regenerate demonstrations with shopvrb2")
        if kind == "instructions":
            stem = source.name.replace("_instructions.json", "")
            candidates = [source.with_name(f"{stem}_scenes.json"), source.parent / "scenes"]
            scenes = next((c for c in candidates if c.exists()), None)
            if scenes is None:
                raise DatasetFileError(f"{source}: an instruction file needs its scenes; pass the scenes file or "
                                       f"folder as SOURCE and add --instructions {source}")
            return scenes, instructions or source
        sibling = source.with_name(source.name.replace("_scenes.json", "_instructions.json"))
        if instructions is None and sibling != source and sibling.exists():
            instructions = sibling
        return source, instructions or _one(_instruction_files(source.parent), "instruction", source.parent)
    combined = sorted(source.glob("*_scenes.json"))
    if combined or (source / "scenes").is_dir():
        scenes = _one(combined, "combined scene", source) if combined else source / "scenes"
        return scenes, instructions or _one(_instruction_files(source), "instruction", source)
    found = instructions or _one(_instruction_files(source), "instruction", source) or _one(
        _instruction_files(source.parent), "instruction", source.parent)
    return source, found


def read_source_layout(source: Path, dataset: str = "shop-vrb2", instructions: Path | None = None,
                       sequences: Path | None = None) -> SourceLayout:
    """Every scene and instruction of a MuBlE source as episodes, with the recorded sequences (``sequences``,
    or a dataset folder's ``sequences/``) as their demonstrations. An instruction whose scene, or a sequence
    whose episode, is not in the source raises :class:`DatasetFileError` (nothing is dropped)."""
    scenes_path, instructions_path = locate(Path(source), instructions)
    docs = read_scene_docs(scenes_path)
    scenes = [scene_from_doc(file, i, d, dataset) for file, i, d in docs]
    raw = {s.image.path: d for s, (_, _, d) in zip(scenes, docs, strict=True)}
    if len(raw) < len(scenes):
        twice = Counter(s.image.path for s in scenes).most_common(1)[0][0]
        raise DatasetFileError(f"{scenes_path}: two scenes share image_filename {twice!r}; MuBlE pairs instructions "
                               "with scenes by it, so each scene needs its own")
    items = read_instructions(instructions_path) if instructions_path else []
    by_image: dict[str, list[MubleInstruction]] = {}
    known = {s.image.path for s in scenes}
    for k, item in enumerate(items):
        if item.image_filename not in known:
            raise DatasetFileError(
                f"{instructions_path.name}: instruction {k} is posed on {item.image_filename}, which is not among the "
                f"{len(scenes)} scenes of {scenes_path.name}; import the scenes it belongs to as well")
        by_image.setdefault(item.image_filename, []).append(item)
    several = any(len(v) > 1 for v in by_image.values())
    episodes, sources = [], {}
    for scene in sorted(scenes, key=lambda s: (s.split, s.index)):
        doc = raw[scene.image.path]
        original = not (isinstance(doc, dict) and "shopvrb2" in doc)
        posed = by_image.get(scene.image.path, [])
        for j, item in enumerate(posed or [None]):
            episode = scene
            if item is not None and not (scene.instruction == item.task["instruction"] and scene.program):
                episode = scene.model_copy(update=item.task)
            if several:
                episode = episode.model_copy(update={"scene_id": f"{Path(scene.image.path).stem}-{j}",
                                                     "index": len(episodes)})
            kept: dict[str, Any] = {}
            if original:
                camera = doc.get("camera_params", {})
                kept["scene"] = {"image_index": doc.get("image_index"), "lamp_params": doc.get("lamp_params", {})}
                if "rotation" in camera:
                    kept["scene"].update(camera_rotation=camera["rotation"],
                                         camera_rotation_mode=camera.get("rotation_mode", "EulerXYZ"))
            if item is not None and item.source:
                kept["instruction"] = item.source
            if kept:
                sources[episode.scene_id] = kept
            episodes.append(episode)
    notes = [f"{len(scenes)} scenes from {scenes_path.name}, {len(items)} instructions"
             + (f" from {instructions_path.name}" if instructions_path else "")
             + f": {len(episodes)} episodes" + (" (scenes with several instructions: one episode each, "
                                                 "ids <image stem>-<k>)" if several else "")]
    bare = sum(1 for s in scenes if s.image.path not in by_image and not s.instruction)
    if bare:
        notes.append(f"{bare} scenes have no instruction: imported as scenes without a task")
    mapped = Counter(i.source.get("template_id") for i in items if i.source.get("template_id") in FAMILY_FROM_MUBLE)
    if mapped:
        notes.append("family names mapped: " + ", ".join(f"{k} → {FAMILY_FROM_MUBLE[k]} ({v})"
                                                        for k, v in sorted(mapped.items())))
    notes += round_trip_notes(episodes, sources, raw, items)
    layout = SourceLayout(episodes, sources, notes)
    if sequences is None and Path(source).is_dir():
        folder = Path(source) / "sequences"
        sequences = folder if folder.is_dir() else (Path(source) if find_sequences(Path(source)) else None)
    if sequences is not None:
        _attach_sequences(layout, find_sequences(sequences), sequences)
    return layout


def _attach_sequences(layout: SourceLayout, paths: list[Path], where: Path) -> None:
    if not paths:
        raise DatasetFileError(f"{where}: no sequence.json files (expected <scene>/sequence.json)")
    from shopvrb2.io.muble_sequences import sequence_to_muble

    by_task = {(e.image.path, e.instruction): e for e in layout.episodes}
    changed: Counter = Counter()
    for path in paths:
        doc = read_sequence(path)
        info = doc["info"]
        episode = by_task.get((info.get("image_filename"), info.get("instruction")))
        if episode is None:
            raise DatasetFileError(f"{path}: records {info.get('instruction')!r} on {info.get('image_filename')}, "
                                   "which no imported episode has; import its scenes and instruction file too")
        if episode.scene_id in layout.sequences:
            raise DatasetFileError(f"{path}: a second sequence of the episode {episode.scene_id}")
        keyframes, kept = keyframes_from_muble(doc, episode, path)
        layout.sequences[episode.scene_id] = keyframes
        layout.sources.setdefault(episode.scene_id, {})["sequence"] = kept
        back, _, _ = sequence_to_muble(episode, keyframes, source=kept)
        changed.update(set(field_differences(doc, back)))
    steps = sum(len(v) for v in layout.sequences.values())
    layout.notes.append(f"{len(paths)} sequences ({steps} steps) imported as demonstrations; MuBlE records no "
                        "joint angles, wrist force, sim time or depth: arm_qpos is [], the others 0 or empty")
    layout.notes += [f"round trip: sequence {p} changes in {n} files" for p, n in sorted(changed.items())] or [
        "round trip of the sequences: every MuBlE field comes back unchanged"]


def _differs(a: Any, b: Any) -> bool:
    if isinstance(a, bool) or isinstance(b, bool):
        return a != b
    if isinstance(a, int | float) and isinstance(b, int | float):
        return abs(a - b) > _FLOAT_TOLERANCE * max(1.0, abs(a))
    return a != b


def field_differences(original: Any, exported: Any, path: str = "") -> list[str]:
    """The field paths (list indices as ``[]``) where ``exported`` lacks or changes a value of ``original``;
    keys only ``exported`` has (our additions, which MuBlE ignores) do not count."""
    if isinstance(original, dict):
        if not isinstance(exported, dict):
            return [path or "."]
        out = []
        for key, value in original.items():
            sub = f"{path}.{key}" if path else key
            out += [sub] if key not in exported else field_differences(value, exported[key], sub)
        return out
    if isinstance(original, list):
        if not isinstance(exported, list) or len(original) != len(exported):
            return [path]
        return [d for a, b in zip(original, exported, strict=True) for d in field_differences(a, b, f"{path}[]")]
    return [path] if _differs(original, exported) else []


def round_trip_notes(episodes: list[Scene], sources: dict[str, dict], raw: dict[str, Any],
                     items: list[MubleInstruction]) -> list[str]:
    """What an export of the imported episodes would write differently from the MuBlE source, per field."""
    counts: Counter = Counter()
    first: dict[str, Scene] = {}
    for e in episodes:
        first.setdefault(e.image.path, e)
    for image, episode in first.items():
        exported = scene_to_muble(episode, sources.get(episode.scene_id, {}).get("scene"))
        counts.update({f"scene {p}" for p in field_differences(raw[image], exported)})
    with_text = [e for e in episodes if e.instruction]
    originals = {(i.image_filename, i.task["instruction"]): i for i in items}
    for k, e in enumerate(with_text):
        item = originals.get((e.image.path, e.instruction))
        if item is None:
            continue
        exported = instruction_to_muble(e, k, sources.get(e.scene_id, {}).get("instruction"))
        counts.update({f"instruction {p}" for p in field_differences(item.raw, exported)})
    if not counts:
        return ["round trip MuBlE → shopvrb2 → MuBlE: every MuBlE field comes back unchanged"]
    return [f"round trip: {path} changes in {n} files" for path, n in sorted(counts.items())]


def write_sources(root: Path, sources: dict[str, dict]) -> None:
    """Keep MuBlE's own fields of an import beside the dataset (``muble-source.json``)."""
    atomic_write_text(Path(root) / SOURCE_FILE, json.dumps(sources, indent=1, sort_keys=True) + "\n")


def read_sources(root: Path) -> dict[str, dict]:
    """The MuBlE fields kept by an import (empty for a generated dataset)."""
    path = Path(root) / SOURCE_FILE
    if not path.is_file():
        return {}
    doc = _load_json(path)
    if not isinstance(doc, dict):
        raise DatasetFileError(f"{path}: not a JSON object; delete it or re-run shopvrb2 import")
    return doc
