"""Shared fixtures: one small real dataset generated once per test session (real MuJoCo, EGL rendering)."""

from __future__ import annotations

import pytest

import shopvrb2  # noqa: F401  (headless GL before mujoco loads)
from shopvrb2.generators.config import GenerateConfig
from shopvrb2.generators.pipeline import generate

SMALL = GenerateConfig(scenes=12, seed=7, shard_size=4)


@pytest.fixture(scope="session")
def small_config() -> GenerateConfig:
    """The settings of :func:`small_dataset`."""
    return SMALL


@pytest.fixture(scope="session")
def small_dataset(tmp_path_factory):
    """12 SHOP-VRB2 scenes (10 train / 1 val / 1 test) in 5 shards, generated inline."""
    out = tmp_path_factory.mktemp("data") / "small"
    generate(SMALL, out, workers=0)
    return out


@pytest.fixture(scope="session")
def small_scenes(small_dataset):
    return [s for split in ("train", "val", "test") for s in shopvrb2.load(small_dataset, split)]


CHALLENGE_SECRET = b"organiser-secret-for-the-tests-0123456789"


@pytest.fixture(scope="session")
def challenge_secret() -> bytes:
    return CHALLENGE_SECRET


@pytest.fixture(scope="session")
def challenge_config() -> GenerateConfig:
    from shopvrb2.generators.secret import secret_id

    return GenerateConfig(scenes=3, seed=7, shard_size=1, split_ratios=(1.0, 1.0, 1.0), sequences=False,
                          secret_id=secret_id(CHALLENGE_SECRET))


@pytest.fixture(scope="session")
def challenge_dataset(tmp_path_factory, challenge_config):
    """3 scenes (1 train / 1 val / 1 test) whose test split is a challenge split drawn from a secret."""
    out = tmp_path_factory.mktemp("challenge") / "challenge"
    generate(challenge_config, out, workers=0, secret=CHALLENGE_SECRET)
    return out
