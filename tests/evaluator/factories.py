"""Hand-made evaluation records for the report and leaderboard tests (they are data, not behaviour)."""

from __future__ import annotations

from shopvrb2.evaluator.codes import ExitCode
from shopvrb2.evaluator.signing import PROTOCOL_VERSION
from shopvrb2.records import EpisodeResult, SubmissionMetadata


def episode_result(index: int, family: str, code: ExitCode, **fields) -> EpisodeResult:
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


def submission_metadata(**fields) -> SubmissionMetadata:
    """Metadata of a hand-made submission (``agent`` and ``episodes`` usually given)."""
    row = dict(agent="oracle", agent_version="1.0", track="state", commit="abc123def4567890", shopvrb2_version="0.1.0",
               dataset="SHOP-VRB2", dataset_fingerprint="f" * 64, split="test", seed=0, max_primitives=60, episodes=7,
               protocol_version=PROTOCOL_VERSION, split_kind="reproducible")
    return SubmissionMetadata(**{**row, **fields})
