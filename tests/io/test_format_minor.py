"""Format 2.1 added keyframe table and robot masks: a 2.0 folder is refused in one line that says so."""

from __future__ import annotations

import json
import shutil

import pytest

from shopvrb2.errors import DatasetFileError
from shopvrb2.io.layout import FORMAT_VERSION, format_readable
from shopvrb2.io.manifest import read_manifest


def test_format_versions_readable():
    assert format_readable(FORMAT_VERSION) and format_readable("2.7")
    assert not format_readable("2.0") and not format_readable("3.1") and not format_readable("x")


def test_a_2_0_folder_is_refused_in_one_line(small_dataset, tmp_path):
    old = tmp_path / "old"
    shutil.copy2(small_dataset / "manifest.json", tmp_path / "manifest.json")
    old.mkdir()
    manifest = json.loads((tmp_path / "manifest.json").read_text())
    (old / "manifest.json").write_text(json.dumps({**manifest, "format_version": "2.0"}))
    with pytest.raises(DatasetFileError, match="2.1 added keyframe table/robot masks") as info:
        read_manifest(old)
    assert "\n" not in str(info.value)


def test_keyframes_carry_table_and_robot_masks(small_dataset):
    from shopvrb2.baselines.clier.perception.samples import frames

    frame = next(frames(small_dataset, "train"))
    assert frame.table.any() and frame.robot.any()
    assert not (frame.table & frame.robot).any() and not any((m & frame.table).any() for m in frame.masks)
