"""The leaderboard: submission folders in, one static HTML page out.

A submission folder holds ``metadata.json`` (:class:`~shopvrb2.records.SubmissionMetadata`) and
``results.parquet`` (one :class:`~shopvrb2.records.EpisodeResult` per row), and, once ``shopvrb2 verify``
has replayed it, ``verification.json``. The scores are always recomputed from the rows: a claimed
``summary.json`` is never read, and an entry counts as verified only while ``verification.json`` names the
sha256 of the very ``results.parquet`` that was scored.
"""

from __future__ import annotations

import itertools
from pathlib import Path

from shopvrb2.errors import InvalidInputError
from shopvrb2.evaluator.codes import CATEGORIES
from shopvrb2.evaluator.metrics import Summary, family_key, summarize
from shopvrb2.evaluator.report import SUCCESS_CATEGORIES, template_environment
from shopvrb2.evaluator.submission import RESULTS, is_verified, read_submission
from shopvrb2.io.layout import atomic_write_text
from shopvrb2.records import Record, SubmissionMetadata


class LeaderboardEntry(Record):
    """One submission as the leaderboard shows it."""

    metadata: SubmissionMetadata
    summary: Summary
    verified: bool
    name: str


def load_entry(submission_dir: Path, name: str | None = None) -> LeaderboardEntry:
    """Read a submission folder and score it from its rows; ``name`` defaults to the agent's name.

    Raises :class:`InvalidInputError` naming the file when ``metadata.json`` or ``results.parquet`` is
    missing or malformed.
    """
    submission = read_submission(Path(submission_dir))
    try:
        summary = summarize(submission.results)
    except InvalidInputError as exc:  # an unknown exit code, or a success flag that contradicts it
        raise InvalidInputError(f"{submission.folder / RESULTS}: {exc}") from None
    return LeaderboardEntry(metadata=submission.metadata, summary=summary, name=name or submission.metadata.agent,
                            verified=is_verified(submission))


def rank_entries(entries: list[LeaderboardEntry]) -> list[LeaderboardEntry]:
    """Best first: higher overall success rate, then more episodes, then name."""
    return sorted(entries, key=lambda e: (-e.summary.overall.rate, -e.summary.overall.n, e.name))


def render_leaderboard(entries: list[LeaderboardEntry], out: Path) -> Path:
    """Write the static leaderboard ``out/index.html`` and return its path.

    Entries are ranked within each (dataset, split): scores on different scene sets are not comparable.
    """
    by_board = sorted(entries, key=lambda e: (e.metadata.dataset, e.metadata.split))
    boards = [
        (f"{dataset} / {split}", list(enumerate(rank_entries(list(group)), start=1)))
        for (dataset, split), group in itertools.groupby(
            by_board, key=lambda e: (e.metadata.dataset, e.metadata.split)
        )
    ]
    families = sorted({f.family for e in entries for f in e.summary.families}, key=family_key)
    html = (
        template_environment()
        .get_template("leaderboard.html.j2")
        .render(
            boards=boards, families=families, categories=CATEGORIES, success_categories=SUCCESS_CATEGORIES
        )
    )
    path = Path(out) / "index.html"
    atomic_write_text(path, html)
    return path
