"""``shopvrb2 tables``: on a tiny subset it writes the Markdown (ours next to the paper's) and partial
submissions that ``verify`` accepts; a row that cannot run (here: no YCB-VRB dataset given) fails in one named line."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("torch")

CLI = [sys.executable, "-m", "shopvrb2.cli"]


def test_tables_on_a_tiny_subset_write_markdown_and_verifiable_submissions(small_dataset, tmp_path):
    out = tmp_path / "tables"
    proc = subprocess.run([*CLI, "tables", "--shop-vrb2", str(small_dataset), "--rows", "shop-state,ycb-full",
                           "--episodes", "1", "--workers", "0", "--out", str(out)], capture_output=True, text=True)
    assert proc.returncode == 1, proc.stderr  # ycb-full cannot run here: named, not skipped
    failed = [line for line in proc.stderr.splitlines() if "ycb-full" in line]
    assert len(failed) == 1 and "no ycb-vrb dataset given" in failed[0], proc.stderr
    markdown = (out / "tables.md").read_text()
    assert "| **overall** | not run | 76.7 |" in markdown  # Table II beside the paper's YCB-VRB sim figure
    assert "`shop-state`" in markdown and "(n=1)" in markdown and "- `ycb-full`: " in markdown
    rows = {r["row"]["id"]: r for r in json.loads((out / "tables.json").read_text())}
    assert rows["shop-state"]["summary"]["overall"]["n"] == 1 and rows["ycb-full"]["summary"] is None
    metadata = json.loads((out / "shop-state" / "metadata.json").read_text())
    assert metadata["partial"] and metadata["grants"] == []
    head = subprocess.run(["git", "-C", str(Path(__file__).parent), "rev-parse", "HEAD"], capture_output=True, text=True)
    if head.returncode == 0:  # run from a git checkout: the rows record which code made them
        assert metadata["commit"].removesuffix("-dirty") == head.stdout.strip()
    verify = subprocess.run([*CLI, "verify", str(out / "shop-state"), "--data", str(small_dataset), "--workers", "0"],
                            capture_output=True, text=True)
    assert verify.returncode == 0 and "verified" in verify.stdout, verify.stdout + verify.stderr


def test_every_row_is_data_with_a_known_table_dataset_and_track():
    from shopvrb2.baselines.clier.tables import ROWS

    assert len({r.id for r in ROWS}) == len(ROWS)
    assert {(r.table, r.dataset) for r in ROWS} >= {("II", "shop-vrb2"), ("II", "ycb-vrb"), ("III", "ycb-vrb"),
                                                   ("robustness", "shop-vrb2")}
    assert all(r.track in ("state", "vision") for r in ROWS)
    # the full system (vision) and its reasoning alone (state) each under disturbance, on both datasets
    assert {(r.dataset, r.track) for r in ROWS if r.disturb} == {(d, t) for d in ("shop-vrb2", "ycb-vrb")
                                                                for t in ("state", "vision")}
    assert all(r.table == "robustness" and not r.gt for r in ROWS if r.disturb)
    assert [r.paper for r in ROWS if r.dataset == "ycb-vrb" and r.table == "III" and r.paper] == [86.7, 86.7, 90.0, 90.0]
