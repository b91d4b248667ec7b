"""docs/ parts derived from code must be current (regenerate with scripts/gen_docs.py)."""

import importlib.util
from pathlib import Path

SCRIPT = Path(__file__).resolve().parent.parent / "scripts" / "gen_docs.py"


def test_generated_docs_are_current():
    spec = importlib.util.spec_from_file_location("gen_docs", SCRIPT)
    gen_docs = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(gen_docs)
    for path, text in gen_docs.expected().items():
        assert path.exists() and path.read_text() == text, f"{path.name} is stale: run .venv/bin/python scripts/gen_docs.py"


def test_the_agent_guide_shows_the_example_agent_verbatim():
    root = SCRIPT.parent.parent
    example = (root / "examples" / "my_agent.py").read_text()
    assert f"```python\n{example}```" in (root / "docs" / "agents.md").read_text()
    assert len(example.splitlines()) <= 25
