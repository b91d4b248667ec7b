"""Parquet shards of scene records: write atomically with the schema in the metadata, read back to records."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from shopvrb2.errors import DatasetFileError
from shopvrb2.io.layout import FORMAT_VERSION, atomic_write_bytes, format_readable
from shopvrb2.records import SCHEMA_VERSION, Record, Scene, arrow_schema, hf_features

ROW_GROUP_SIZE = 20  # scenes per row group: a reader can fetch a few scenes without the whole shard


def record_schema(record: type[Record] = Scene) -> pa.Schema:
    """Arrow schema of a shard of ``record`` rows, carrying the shopvrb2 and Hugging Face metadata."""
    metadata = {
        b"shopvrb2": json.dumps({"format_version": FORMAT_VERSION, "schema_version": SCHEMA_VERSION,
                                 "record": record.__name__}).encode(),
        b"huggingface": json.dumps({"info": {"features": hf_features(record)}}).encode(),
    }
    return arrow_schema(record, metadata)


def encode_shard(records: list[Record], record: type[Record] = Scene) -> bytes:
    """Parquet bytes of ``records`` (deterministic: same records → same bytes)."""
    schema = record_schema(record)
    table = pa.Table.from_pylist([r.model_dump() for r in records], schema=schema)
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink, row_group_size=ROW_GROUP_SIZE, compression="zstd", use_dictionary=True,
                   write_statistics=False)
    return sink.getvalue().to_pybytes()


def write_shard(path: Path, records: list[Record], record: type[Record] = Scene) -> str:
    """Write a shard atomically; returns its sha256."""
    payload = encode_shard(records, record)
    atomic_write_bytes(path, payload)
    return hashlib.sha256(payload).hexdigest()


def read_table(path: Path, columns: list[str] | None = None) -> pa.Table:
    """Read a shard as an Arrow table, checking that it is a shopvrb2 shard of a known format version."""
    try:
        metadata = pq.read_schema(path).metadata or {}
        table = pq.read_table(path, columns=columns)
    except (OSError, pa.ArrowException) as exc:
        raise DatasetFileError(f"{path}: not a readable Parquet shard ({exc}); delete it and rerun the same generate command") from None
    info = metadata.get(b"shopvrb2")
    if info is None:
        raise DatasetFileError(f"{path}: Parquet file without shopvrb2 metadata; it was not written by shopvrb2")
    version = json.loads(info)["format_version"]
    if not format_readable(version):
        raise DatasetFileError(f"{path}: format version {version} is not readable by this shopvrb2 (format {FORMAT_VERSION}; "
                               "2.1 added keyframe table/robot masks); regenerate the dataset or install the matching shopvrb2")
    return table


def read_shard(path: Path, record: type[Record] = Scene) -> list:
    """Read a shard back into records (:class:`Scene` by default)."""
    return [record.model_validate(row) for row in read_table(path).to_pylist()]


def sha256_file(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()
