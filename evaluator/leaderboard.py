"""The leaderboard: submission folders in, one static HTML page out.

A submission folder holds ``metadata.json`` (:class:`~shopvrb2.records.SubmissionMetadata`),
``results.parquet`` (one :class:`~shopvrb2.records.EpisodeResult` per row), ``actions.parquet`` and, once
the organiser evaluated or replayed it, ``signature.json``. The scores are always recomputed from the rows:
a claimed ``summary.json`` or ``verification.json`` is never trusted. An entry is verified only when the
configured organiser key signed exactly its files and it was run on the configured official dataset.

Boards are separate per (dataset, split, split kind, track, disturbance, weight profile, protocol version):
numbers from different conditions are not comparable. Within a board only verified, complete, grant-free,
on-protocol runs are ranked; the others are listed below them with the reason (their grants, partial, ...).
"""

from __future__ import annotations

import itertools
from pathlib import Path

from shopvrb2.errors import InvalidInputError
from shopvrb2.evaluator.codes import CATEGORIES
from shopvrb2.evaluator.metrics import Summary, family_key, summarize
from shopvrb2.evaluator.report import SUCCESS_CATEGORIES, template_environment
from shopvrb2.evaluator.signing import PROTOCOL, PROTOCOL_VERSION, check_signature
from shopvrb2.evaluator.submission import RESULTS, read_submission
from shopvrb2.io.layout import atomic_write_text
from shopvrb2.records import Record, SubmissionMetadata


class LeaderboardEntry(Record):
    """One submission as the leaderboard shows it."""

    metadata: SubmissionMetadata
    summary: Summary
    verified: bool
    name: str
    labels: list[str] = []  # why the entry is not ranked, and notes (grants, partial, MuJoCo version, ...)

    @property
    def ranked(self) -> bool:
        """Verified, complete, grant-free and on protocol."""
        meta = self.metadata
        return (self.verified and not meta.partial and not meta.grants and meta.protocol_version == PROTOCOL_VERSION
                and all(getattr(meta, k) == v for k, v in PROTOCOL.items()))

    @property
    def board(self) -> tuple:
        meta = self.metadata
        return (meta.dataset, meta.split, meta.split_kind, meta.track, meta.disturb, meta.weight_profile,
                meta.protocol_version)


def _labels(meta: SubmissionMetadata, reason: str, statement: dict | None, official: str | None) -> list[str]:
    labels = [] if statement else [f"not verified: {reason}"]
    if official is not None and meta.dataset_fingerprint != official:
        labels.append("not verified: run on another dataset than the official one")
    if meta.grants:
        labels.append("grants: " + ", ".join(meta.grants))
    if meta.partial:
        labels.append("partial: " + ", ".join(f"{k} {v}" for k, v in meta.filters.items()))
    labels += [f"off protocol: {k} {getattr(meta, k)}" for k, v in PROTOCOL.items() if getattr(meta, k) != v]
    if meta.protocol_version != PROTOCOL_VERSION:
        labels.append(f"off protocol: protocol version {meta.protocol_version or 'none'}")
    if (statement or {}).get("kind") == "replayed":
        labels.append("replayed: the participant's own run, checked by replay")
    replay = (statement or {}).get("verification", {})
    if replay.get("mujoco_version") and meta.mujoco_version and replay["mujoco_version"] != meta.mujoco_version:
        labels.append(f"replayed on MuJoCo {replay['mujoco_version']} (evaluated on {meta.mujoco_version})")
    return labels


def load_entry(submission_dir: Path, name: str | None = None, *, public_key=None,
               fingerprint: str | None = None) -> LeaderboardEntry:
    """Read a submission folder and score it from its rows; ``name`` defaults to the run's ``--name``.

    ``public_key`` (the organiser's Ed25519 key) and ``fingerprint`` (the official dataset's manifest
    sha256) decide whether it is verified. Raises :class:`InvalidInputError` naming the file when
    ``metadata.json`` or ``results.parquet`` is missing or malformed.
    """
    submission = read_submission(Path(submission_dir))
    try:
        summary = summarize(submission.results)
    except InvalidInputError as exc:  # an unknown exit code, or a success flag that contradicts it
        raise InvalidInputError(f"{submission.folder / RESULTS}: {exc}") from None
    meta = submission.metadata
    if public_key is None:
        check, statement = None, None
        reason = "no organiser key configured (leaderboard --public-key)"
    else:
        check = check_signature(submission.folder, public_key)
        replayed_ok = check.ok and (check.reason != "replayed" or check.statement["verification"].get("ok") is True)
        statement, reason = (check.statement if replayed_ok else None), check.reason
    verified = statement is not None and (fingerprint is None or meta.dataset_fingerprint == fingerprint)
    return LeaderboardEntry(metadata=meta, summary=summary, name=name or meta.name or meta.agent, verified=verified,
                            labels=_labels(meta, reason, statement, fingerprint))


def rank_entries(entries: list[LeaderboardEntry]) -> list[LeaderboardEntry]:
    """Ranked entries first, best first (higher overall success rate, then more episodes, then name); then
    the unranked ones in the same order."""
    return sorted(entries, key=lambda e: (not e.ranked, -e.summary.overall.rate, -e.summary.overall.n, e.name))


def render_leaderboard(entries: list[LeaderboardEntry], out: Path) -> Path:
    """Write the static leaderboard ``out/index.html`` and return its path.

    Entries are ranked within each board (see the module docstring); unranked ones get no rank number.
    """
    by_board = sorted(entries, key=lambda e: tuple(map(str, e.board)))
    boards = [(_board_title(key), _numbered(rank_entries(list(group))))
              for key, group in itertools.groupby(by_board, key=lambda e: e.board)]
    families = sorted({f.family for e in entries for f in e.summary.families}, key=family_key)
    level_splits, level_rows = level_table(entries)
    html = (
        template_environment()
        .get_template("leaderboard.html.j2")
        .render(
            boards=boards, families=families, categories=CATEGORIES, success_categories=SUCCESS_CATEGORIES,
            level_splits=level_splits, level_rows=level_rows,
        )
    )
    path = Path(out) / "index.html"
    atomic_write_text(path, html)
    return path


def level_table(entries: list[LeaderboardEntry]) -> tuple[list[str], list[tuple[str, str, list]]]:
    """Success per generalisation level next to the i.i.d. test split: the splits (test first) and one row
    (conditions, agent, entry per split or None) per agent and conditions; the best entry of each split."""
    from shopvrb2.generators.levels import load_levels

    present = [lv.name for lv in load_levels() if any(e.metadata.split == lv.name for e in entries)]
    if not present:
        return [], []
    splits = ["test", *present]
    cells: dict[tuple[str, str], dict[str, LeaderboardEntry]] = {}
    for e in rank_entries(entries):
        dataset, _, _, track, disturb, profile, protocol = e.board
        conditions = (f"{dataset} / {track} track{' / disturbed' if disturb else ''} / weights {profile}"
                      f" / protocol {protocol or 'none'}")
        cells.setdefault((conditions, e.name), {}).setdefault(e.metadata.split, e)
    return splits, [(conditions, name, [row.get(s) for s in splits]) for (conditions, name), row in sorted(cells.items())
                    if any(s in row for s in present)]


def _numbered(entries: list[LeaderboardEntry]) -> list[tuple[int | None, LeaderboardEntry]]:
    ranks = iter(range(1, len(entries) + 1))
    return [(next(ranks) if e.ranked else None, e) for e in entries]


def _board_title(board: tuple) -> str:
    dataset, split, kind, track, disturb, profile, protocol = board
    return (f"{dataset} / {split} ({kind}) / {track} track{' / disturbed' if disturb else ''} / weights {profile}"
            f" / protocol {protocol or 'none'}")
