"""Loading the splits: shopvrb2.load (records, pandas), Hugging Face datasets, the torch Dataset, corrupt files."""

import shutil

import datasets
import numpy as np
import pytest

import shopvrb2
from shopvrb2.errors import DatasetFileError, InvalidInputError
from shopvrb2.io.dataset import SceneDataset, get_scene


def test_load_returns_records_and_dataframes(small_dataset):
    train = shopvrb2.load(small_dataset, "train")
    assert len(train) == 10 and train[0].split == "train"
    frame = shopvrb2.load(small_dataset, "val", as_="pandas")
    assert len(frame) == 1 and "objects" in frame.columns


def test_datasets_load_dataset_finds_the_splits_and_decodes_images(small_dataset, tmp_path):
    ds = datasets.load_dataset(str(small_dataset), cache_dir=str(tmp_path / "hf"))
    assert {k: len(v) for k, v in ds.items()} == {"train": 10, "val": 1, "test": 1}
    row = ds["test"][0]
    assert row["image"].size == (640, 480) and row["depth"].mode.startswith("I")
    assert ds["train"][0]["objects"][0]["weight_g"] > 0
    # the public rows of the private test split withhold hidden properties and the task's ground truth
    assert row["objects"][0]["weight_g"] is None and row["objects"][0]["stiffness"] is None
    assert (row["family"], row["template_id"], row["program"], row["answer"], row["goal"], row["target"]) == (
        "", "", [], [], "", [])


def test_torch_dataset_yields_tensors(small_dataset):
    torch = pytest.importorskip("torch")
    item = SceneDataset(small_dataset, "train")[0]
    assert item["image"].shape == (3, 480, 640) and item["image"].dtype == torch.uint8
    assert item["masks"].shape[0] == len(item["scene"].objects) == item["weights_g"].shape[0]
    assert float(item["depth"].max()) < 10.0


def test_get_scene_finds_a_scene_by_global_index(small_dataset):
    assert get_scene(small_dataset, 11).split == "test"
    with pytest.raises(InvalidInputError, match="holds 12 scenes"):
        get_scene(small_dataset, 99)


def test_a_corrupt_shard_is_a_clear_error(small_dataset, tmp_path):
    copy = tmp_path / "copy"
    shutil.copytree(small_dataset, copy)
    shard = sorted((copy / "data").glob("val-*.parquet"))[0]
    shard.write_bytes(shard.read_bytes()[: 1000])
    with pytest.raises(DatasetFileError, match="not a readable Parquet shard"):
        shopvrb2.load(copy, "val")


def test_an_unknown_split_names_the_available_ones(small_dataset):
    with pytest.raises(InvalidInputError, match="train, val, test"):
        shopvrb2.load(small_dataset, "dev")


def test_depth_in_the_torch_item_is_metres(small_dataset):
    pytest.importorskip("torch")
    item = SceneDataset(small_dataset, "test")[0]
    depth = item["depth"].numpy()
    assert np.all((depth == 0) | ((depth > 0.05) & (depth < 10.0)))
