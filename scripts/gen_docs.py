"""Regenerate the parts of docs/ that are derived from code (the Parquet column table, the CLI reference).

Run: .venv/bin/python scripts/gen_docs.py          (tests/test_docs.py fails when the committed copy is stale)
"""

from __future__ import annotations

import re
import sys
from pathlib import Path
from typing import get_args, get_origin

from typer.testing import CliRunner

from shopvrb2.cli import app
from shopvrb2.records import (
    ActionLogEntry,
    EpisodeInfo,
    EpisodeResult,
    Observation,
    Record,
    Scene,
    field_table,
)

DOCS = Path(__file__).resolve().parent.parent / "docs"
COMMANDS = ("generate", "info", "show", "export", "import", "evaluate", "serve", "verify", "replay", "leaderboard",
            "doctor", "keygen", "train clier")
TABLES: dict[str, type[Record]] = {"columns": Scene, "results-columns": EpisodeResult, "actions-columns": ActionLogEntry}


def columns_markdown(record: type[Record]) -> str:
    rows = "\n".join(f"| `{path}` | {kind} | {doc} |" for path, kind, doc in field_table(record))
    return "| column | Arrow type | description |\n|---|---|---|\n" + rows + "\n"


def cli_markdown() -> str:
    runner = CliRunner()
    parts = ["# CLI reference\n\nGenerated from the typer app by `scripts/gen_docs.py`; do not edit by hand.\n"]
    for command in COMMANDS:
        result = runner.invoke(app, [*command.split(), "--help"], prog_name="shopvrb2",
                               env={"COLUMNS": "100", "NO_COLOR": "1", "TERM": "dumb"})
        text = "\n".join(line.rstrip() for line in re.sub(r"\x1b\[[0-9;]*m", "", result.output).strip().splitlines())
        parts.append(f"## shopvrb2 {command}\n\n```\n{text}\n```\n")
    return "\n".join(parts)


def vocabulary_markdown() -> str:
    """Every attribute value with the words that stand for it in instructions (from the data files)."""
    from shopvrb2.generators.vocabulary import vocabulary

    rows = [f"| {w.attribute} | `{w.value}` | {', '.join(w.synonyms) or '–'} | {', '.join(w.plurals) or '–'} | "
            f"{', '.join(w.datasets)} |" for w in vocabulary()]
    return ("| attribute | value (programs, `VisibleObject`) | also written | plurals (sets) | object sets |\n"
            "|---|---|---|---|---|\n" + "\n".join(rows) + "\n")


def family_texts_markdown() -> str:
    """Each family's text variants and the values of its non-object parameters."""
    from shopvrb2.generators.vocabulary import family_texts, parameter_values

    lines = [f"| `{family}` | " + "<br>".join(f"`{t}`" for t in texts) + " |" for family, texts in family_texts().items()]
    params = "; ".join(f"`<{kind}>`: {', '.join(values)}" for kind, values in parameter_values().items())
    return "| family | text variants |\n|---|---|\n" + "\n".join(lines) + f"\n\nParameter values: {params}.\n"


def _python_type(annotation) -> str:
    text = annotation.__name__ if isinstance(annotation, type) else str(annotation)
    return re.sub(r"\b(typing|shopvrb2\.records)\.", "", text).replace("NoneType", "None")


def _inner_record(annotation) -> tuple[type[Record] | None, bool]:
    """The record inside ``X``, ``X | None`` or ``list[X]``, and whether it is a list."""
    args = [a for a in get_args(annotation) if a is not type(None)] if get_args(annotation) else [annotation]
    is_list = get_origin(annotation) is list
    inner = args[0] if len(args) == 1 else None
    return (inner if isinstance(inner, type) and issubclass(inner, Record) else None), is_list


def protocol_rows(record: type[Record], prefix: str = "") -> list[tuple[str, str, str]]:
    """(field path, Python type, description) of every field of an agent-facing record, nested ones flattened."""
    rows = []
    for name, info in record.model_fields.items():
        inner, is_list = _inner_record(info.annotation)
        path = f"{prefix}{name}{'[]' if is_list else ''}"
        rows.append((path, _python_type(info.annotation), info.description or ""))
        if inner is not None:
            rows.extend(protocol_rows(inner, prefix=path + "."))
    return rows


#: words for the agent-facing fields that have no ``Field(description=...)`` in records.py (yet); a key that
#: names no field fails the generation, so this cannot outlive a rename
FIELD_NOTES = {
    "EpisodeInfo": {
        "scene_id": "the episode's scene, e.g. 'shop-vrb2_test_000042' (the key of its results row)",
        "dataset": "the object set: 'shop-vrb2' or 'ycb-vrb'", "split": "'train', 'val' or 'test'", "index": "the scene's index in the dataset",
        "instruction": "the task in English (docs/templates.md has every text variant and word)",
        "track": "'state' (scene graph, targets by index) or 'vision' (RGB-D, targets by TargetEstimate)",
        "max_primitives": "the primitive budget of the episode",
        "camera": "the scene camera, at the size of the frames sent (Observation.rgb / depth)",
        "camera.name": "'scene'", "camera.width": "image width of the frames sent (px)",
        "camera.height": "image height of the frames sent (px)", "camera.fovy_deg": "vertical field of view (degrees)",
        "camera.fx": "focal length (px) for these frames: u = fx x / z + cx", "camera.fy": "focal length (px): v = fy y / z + cy",
        "camera.cx": "principal point (px)", "camera.cy": "principal point (px)",
        "camera.position": "camera centre, world frame (m)",
        "objects[].index": "what a state-track primitive names as its target",
        "objects[].name": "category noun as in the catalog, e.g. 'mug'", "objects[].shape": "e.g. 'cylindrical'",
        "objects[].size": "'large', 'medium-sized' or 'small'", "objects[].material": "e.g. 'ceramic'",
        "objects[].colour": "e.g. 'red' (the vocabulary in docs/templates.md lists every value)",
    },
    "Observation": {
        "step": "0 at the start, then one per primitive executed", "track": "as in EpisodeInfo",
        "sim_time": "simulated seconds since the episode start", "robot": "proprioception at this keyframe",
        "last_action": "the action that led here (None at step 0)", "last_action.kind": "primitive, answer, done or give_up",
        "result.success": "whether the primitive did what it should",
        "objects[]": "state track: one per object, in index order (empty on the vision track)",
        "objects[].index": "the object's index", "objects[].position": "object origin (bottom centre), world frame (m)",
        "objects[].aabb_min": "world-frame bounding box, lower corner (m)", "objects[].aabb_max": "upper corner (m)",
        "rgb": "vision track: PNG of the scene camera, camera.width x camera.height, RGB (cv2 decodes it as BGR)",
        "depth": "vision track: 16-bit PNG, depth along the optical axis in millimetres, 0 = no hit "
                 "(decode with cv2.IMREAD_UNCHANGED)",
    },
}


def protocol_markdown(record: type[Record]) -> str:
    notes = FIELD_NOTES.get(record.__name__, {})
    rows = protocol_rows(record)
    stale = set(notes) - {path for path, _, _ in rows}
    if stale:
        raise SystemExit(f"FIELD_NOTES names fields {record.__name__} does not have: {', '.join(sorted(stale))}")
    body = "\n".join(f"| `{path}` | `{kind.replace('|', chr(92) + '|')}` | {doc or notes.get(path, '')} |"
                     for path, kind, doc in rows)
    return "| field | type | description |\n|---|---|---|\n" + body + "\n"


BLOCKS = {"vocabulary": vocabulary_markdown, "family-texts": family_texts_markdown,
          "episode-info": lambda: protocol_markdown(EpisodeInfo), "observation": lambda: protocol_markdown(Observation)}


def with_columns(path: Path) -> str:
    """``path``'s text with each block between ``<!-- NAME:start -->`` / ``<!-- NAME:end -->`` markers
    replaced by the current column table of the record ``TABLES[NAME]`` (or the text of ``BLOCKS[NAME]``)."""
    text = path.read_text()
    makers = {**{name: (lambda r=record: columns_markdown(r)) for name, record in TABLES.items()}, **BLOCKS}
    for name, make in makers.items():
        start, end = f"<!-- {name}:start -->\n", f"<!-- {name}:end -->"
        if start in text:
            head, rest = text.split(start, 1)
            text = head + start + make() + end + rest.split(end, 1)[1]
    return text


def expected() -> dict[Path, str]:
    pages = ("dataset-format.md", "evaluation.md", "templates.md", "agents.md")
    return {**{DOCS / p: with_columns(DOCS / p) for p in pages}, DOCS / "cli.md": cli_markdown()}


if __name__ == "__main__":
    for path, text in expected().items():
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
        print(f"wrote {path.relative_to(DOCS.parent)}")
    sys.exit(0)
