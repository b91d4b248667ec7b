"""Synthetic evaluated episodes: EpisodeResult rows built by hand (they are data, not behaviour)."""

from __future__ import annotations

import pytest

from shopvrb2.evaluator.codes import ExitCode
from shopvrb2.records import EpisodeResult


def _result(index: int, family: str, code: ExitCode, **fields) -> EpisodeResult:
    row = dict(
        scene_id=f"SHOP_VRB2_test_{index:06d}",
        index=index,
        split="test",
        family=family,
        track="state",
        seed=index,
        code=code.value,
        success=code.success,
        primitives=10,
        failed_primitives=0,
        measurements=1,
        sim_seconds=20.0,
        digest="0" * 64,
    )
    row.update(fields)
    return EpisodeResult(**row)


@pytest.fixture
def result():
    """``result(index, family, code, **fields)`` → an EpisodeResult whose success follows its code."""
    return _result
