"""A submission folder on disk, read strictly: ``metadata.json``, ``results.parquet``, ``actions.parquet``
(and ``verification.json`` once ``shopvrb2 verify`` has replayed it).

Every malformed or missing file is an :class:`InvalidInputError` that names the file, so the CLI prints one
line and exits with 2.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
from pydantic import ValidationError

from shopvrb2.errors import InvalidInputError
from shopvrb2.records import ActionLogEntry, EpisodeResult, Record, SubmissionMetadata

METADATA = "metadata.json"
RESULTS = "results.parquet"
ACTIONS = "actions.parquet"
VERIFICATION = "verification.json"


@dataclass(frozen=True)
class Submission:
    """The parsed files of a submission folder; ``results_sha256`` is the hash of the bytes parsed."""

    folder: Path
    metadata: SubmissionMetadata
    results: list[EpisodeResult]
    results_sha256: str


def first_error(exc: ValidationError) -> str:
    err = exc.errors()[0]
    return f"{'.'.join(str(p) for p in err['loc']) or 'value'}: {err['msg']}"


def read_bytes(path: Path) -> bytes:
    try:
        return path.read_bytes()
    except FileNotFoundError:
        raise InvalidInputError(f"{path}: missing; a submission folder needs {METADATA}, {RESULTS} and {ACTIONS} "
                                "(shopvrb2 evaluate writes them)") from None
    except OSError as exc:
        raise InvalidInputError(f"{path}: cannot be read ({exc.strerror})") from None


def load_metadata(path: Path) -> SubmissionMetadata:
    try:
        return SubmissionMetadata.model_validate_json(read_bytes(path))
    except ValidationError as exc:
        raise InvalidInputError(f"{path}: not valid submission metadata ({first_error(exc)})") from None


def load_rows(path: Path, payload: bytes, record: type[Record]) -> list:
    """Parquet bytes → records, validating every row."""
    try:
        rows = pq.read_table(pa.BufferReader(payload)).to_pylist()
    except pa.ArrowException as exc:
        raise InvalidInputError(f"{path}: not a readable Parquet file ({exc})") from None
    records = []
    for k, row in enumerate(rows):
        try:
            records.append(record.model_validate(row))
        except ValidationError as exc:
            raise InvalidInputError(f"{path}: row {k} is not a valid {record.__name__} ({first_error(exc)})") from None
    return records


def read_submission(folder: Path) -> Submission:
    """Read ``metadata.json`` and ``results.parquet`` of a submission folder."""
    folder = Path(folder)
    metadata = load_metadata(folder / METADATA)
    payload = read_bytes(folder / RESULTS)  # hash and parse the same bytes
    results = load_rows(folder / RESULTS, payload, EpisodeResult)
    return Submission(folder, metadata, results, hashlib.sha256(payload).hexdigest())


def read_actions(folder: Path) -> list[ActionLogEntry]:
    path = Path(folder) / ACTIONS
    return load_rows(path, read_bytes(path), ActionLogEntry)
