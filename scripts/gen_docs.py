"""Regenerate the parts of docs/ that are derived from code (the Parquet column table, the CLI reference).

Run: .venv/bin/python scripts/gen_docs.py          (tests/test_docs.py fails when the committed copy is stale)
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

from typer.testing import CliRunner

from shopvrb2.cli import app
from shopvrb2.records import Scene, field_table

DOCS = Path(__file__).resolve().parent.parent / "docs"
COMMANDS = ("generate", "info", "show", "export", "import", "doctor")


def columns_markdown() -> str:
    rows = "\n".join(f"| `{path}` | {kind} | {doc} |" for path, kind, doc in field_table(Scene))
    return "| column | Arrow type | description |\n|---|---|---|\n" + rows + "\n"


def cli_markdown() -> str:
    runner = CliRunner()
    parts = ["# CLI reference\n\nGenerated from the typer app by `scripts/gen_docs.py`; do not edit by hand.\n"]
    for command in COMMANDS:
        result = runner.invoke(app, [command, "--help"], prog_name="shopvrb2",
                               env={"COLUMNS": "100", "NO_COLOR": "1", "TERM": "dumb"})
        text = "\n".join(line.rstrip() for line in re.sub(r"\x1b\[[0-9;]*m", "", result.output).strip().splitlines())
        parts.append(f"## shopvrb2 {command}\n\n```\n{text}\n```\n")
    return "\n".join(parts)


def with_columns(path: Path) -> str:
    """``path``'s text with the block between the ``columns`` markers replaced by the current table."""
    text = path.read_text()
    start, end = "<!-- columns:start -->\n", "<!-- columns:end -->"
    head, rest = text.split(start, 1)
    return head + start + columns_markdown() + end + rest.split(end, 1)[1]


def expected() -> dict[Path, str]:
    return {DOCS / "dataset-format.md": with_columns(DOCS / "dataset-format.md"), DOCS / "cli.md": cli_markdown()}


if __name__ == "__main__":
    for path, text in expected().items():
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
        print(f"wrote {path.relative_to(DOCS.parent)}")
    sys.exit(0)
