"""Packaging hygiene: every importable folder is a listed package, and no generated file is committed."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

tomllib = pytest.importorskip("tomllib")  # Python 3.11+
ROOT = Path(__file__).resolve().parents[1]
GENERATED = ("MUJOCO_LOG.TXT",)


def _pyproject() -> dict:
    return tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))


def test_every_folder_under_a_package_is_listed():
    """setuptools warns ("Package would be ignored") about importable folders missing from `packages`."""
    tool = _pyproject()["tool"]["setuptools"]
    listed = set(tool["packages"])
    found = set()
    for package, folder in tool["package-dir"].items():
        for sub in (ROOT / folder).rglob("*"):
            if sub.is_dir() and "__pycache__" not in sub.parts and any(f.is_file() for f in sub.iterdir()):
                found.add(".".join([package, *sub.relative_to(ROOT / folder).parts]))
    assert found <= listed, f"folders missing from [tool.setuptools] packages: {sorted(found - listed)}"


def test_license_is_an_spdx_string():
    assert isinstance(_pyproject()["project"]["license"], str)


@pytest.mark.skipif(shutil.which("git") is None or not (ROOT / ".git").exists(), reason="not a git checkout")
def test_no_generated_file_is_committed():
    tracked = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True).stdout.split()
    assert not [f for f in tracked if Path(f).name in GENERATED]
    ignored = subprocess.run(["git", "check-ignore", *GENERATED], cwd=ROOT, capture_output=True, text=True).stdout
    assert ignored.split() == list(GENERATED)
