"""Fixtures over the hand-made records of factories.py."""

from __future__ import annotations

import pytest
from factories import episode_result, submission_metadata


@pytest.fixture
def result():
    """``result(index, family, code, **fields)`` → an EpisodeResult whose success follows its code."""
    return episode_result


@pytest.fixture
def metadata():
    """``metadata(**fields)`` → SubmissionMetadata of a hand-made submission."""
    return submission_metadata
