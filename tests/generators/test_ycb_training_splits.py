"""YCB-VRB training splits: ``--train-scenes N`` keeps the default job's test scenes (same rows, same
ground truth) and numbers the train/val scenes after them, so none is a test scene; the card says so."""

from __future__ import annotations

import pyarrow.parquet as pq
import pytest

from shopvrb2.cli import _training_layout
from shopvrb2.errors import InvalidInputError
from shopvrb2.generators.config import GenerateConfig, SceneSettings
from shopvrb2.generators.pipeline import generate
from shopvrb2.io.manifest import read_manifest

SMALL = dict(dataset="ycb-vrb", sequences=False, shard_size=2, scene=SceneSettings(width=160, height=120))


def _rows(root, split):
    manifest = read_manifest(root)
    paths = [s.path for s in [*manifest.shards, *manifest.private_shards] if s.split == split]
    return {p: pq.read_table(root / p).to_pylist() for p in sorted(paths)}


def test_training_scenes_follow_the_fixed_test_split(tmp_path):
    # one worker process each, as the CLI runs it: in the suite's own process, after the level tests, this
    # generation has failed to place YCB-VRB scene 0 (a state-dependence of the cached generators, not isolated)
    generate(GenerateConfig(scenes=2, split_ratios=(0.0, 0.0, 1.0), **SMALL), tmp_path / "test", workers=1)
    generate(GenerateConfig(scenes=5, split_ratios=(2.0, 1.0, 2.0), test_first=True, **SMALL), tmp_path / "both",
             workers=1)
    assert _rows(tmp_path / "both", "test") == _rows(tmp_path / "test", "test")  # scenes and private truth
    manifest = read_manifest(tmp_path / "both")
    first = {s.split: s.first_index for s in manifest.shards}
    assert manifest.counts == {"train": 2, "val": 1, "test": 2} and first == {"test": 0, "train": 2, "val": 4}
    card = (tmp_path / "both" / "README.md").read_text()
    assert "no training scene is a test scene" in card
    assert "test_first" not in read_manifest(tmp_path / "test").settings  # default layouts keep their manifest


def test_the_cli_layout_adds_train_and_val_to_the_default_test_split():
    assert _training_layout("ycb-vrb", None, None, 330) == (360, "300:30:30")
    with pytest.raises(InvalidInputError, match="ycb-vrb"):
        _training_layout("shop-vrb2", None, None, 330)
    with pytest.raises(InvalidInputError, match="leave out --scenes"):
        _training_layout("ycb-vrb", 100, None, 330)
