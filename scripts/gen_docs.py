"""Regenerate the parts of docs/ that are derived from code (the Parquet column table, the CLI reference).

Run: .venv/bin/python scripts/gen_docs.py          (tests/test_docs.py fails when the committed copy is stale)
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

from typer.testing import CliRunner

from shopvrb2.cli import app
from shopvrb2.records import ActionLogEntry, EpisodeResult, Record, Scene, field_table

DOCS = Path(__file__).resolve().parent.parent / "docs"
COMMANDS = ("generate", "info", "show", "export", "import", "evaluate", "serve", "verify", "leaderboard", "doctor",
            "train clier")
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


def with_columns(path: Path) -> str:
    """``path``'s text with each block between ``<!-- NAME:start -->`` / ``<!-- NAME:end -->`` markers
    replaced by the current column table of the record ``TABLES[NAME]``."""
    text = path.read_text()
    for name, record in TABLES.items():
        start, end = f"<!-- {name}:start -->\n", f"<!-- {name}:end -->"
        if start in text:
            head, rest = text.split(start, 1)
            text = head + start + columns_markdown(record) + end + rest.split(end, 1)[1]
    return text


def expected() -> dict[Path, str]:
    pages = ("dataset-format.md", "evaluation.md")
    return {**{DOCS / p: with_columns(DOCS / p) for p in pages}, DOCS / "cli.md": cli_markdown()}


if __name__ == "__main__":
    for path, text in expected().items():
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
        print(f"wrote {path.relative_to(DOCS.parent)}")
    sys.exit(0)
