"""The on-disk layout of a shopvrb2 dataset folder, in one place.

::

    DIR/
      README.md                                  dataset card (YAML ``configs`` for ``datasets.load_dataset``)
      manifest.json                              version, seed, settings, counts, shard hashes (written last)
      .shopvrb2-job.json                         the settings of the job that owns the folder (resume check)
      data/train-00000-of-00100.parquet          Parquet shards, Hugging Face naming
      data/val-00000-of-00010.parquet
      data/test-00000-of-00010.parquet           (test ground truth withheld: program/answer/goal/target empty)
      private/test-ground-truth-00000-of-00010.parquet   the withheld ground truth, for scoring; omit when publishing
      private/test-scenes-00000-of-00010.parquet         a challenge split's scenes (no public rows at all)
      private/challenge-keys.json                         evaluation noise keys of the challenge splits
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

from shopvrb2.errors import OutputDirError

FORMAT_VERSION = "2.1"  # 2.0: private splits (reproducible / challenge), no wrist force in keyframes, hidden fill
# 2.1: keyframes carry table and robot masks; generalisation-level test splits (manifest "levels")
OLDEST_READABLE = (2, 1)
CARD_PATH = "README.md"
MANIFEST_PATH = "manifest.json"
JOB_PATH = ".shopvrb2-job.json"
DATA_DIR = "data"
PRIVATE_DIR = "private"
SHARD_PATTERN = "data/{split}-{index:05d}-of-{count:05d}.parquet"
PRIVATE_PATTERN = "private/{split}-ground-truth-{index:05d}-of-{count:05d}.parquet"
SPLIT_GLOB = "data/{split}-*.parquet"
SEQUENCE_PATTERN = "sequences/{split}-{index:05d}-of-{count:05d}.parquet"
PRIVATE_SEQUENCE_PATTERN = "private/sequences-{split}-{index:05d}-of-{count:05d}.parquet"
PRIVATE_SCENES_PATTERN = "private/{split}-scenes-{index:05d}-of-{count:05d}.parquet"  # challenge splits: no public rows
CHALLENGE_KEYS_PATH = "private/challenge-keys.json"  # evaluation noise keys of the challenge splits


def shard_path(root: Path, split: str, index: int, count: int, private: bool = False) -> Path:
    return root / (PRIVATE_PATTERN if private else SHARD_PATTERN).format(split=split, index=index, count=count)


def private_scenes_path(root: Path, split: str, index: int, count: int) -> Path:
    """Where a challenge split's scene rows go: only under private/ (its images and poses would be a lookup table)."""
    return root / PRIVATE_SCENES_PATTERN.format(split=split, index=index, count=count)


def sequence_path(root: Path, split: str, index: int, count: int, private: bool = False) -> Path:
    """Where the demonstration keyframes of a shard go (private/ for splits whose ground truth is withheld:
    a demonstration reveals the target)."""
    pattern = PRIVATE_SEQUENCE_PATTERN if private else SEQUENCE_PATTERN
    return root / pattern.format(split=split, index=index, count=count)


def atomic_write_bytes(path: Path, payload: bytes) -> None:
    """Write ``payload`` to ``path`` through a temporary file and a rename: readers never see half a file."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(payload)
            handle.flush()
            os.fsync(handle.fileno())
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600 files; give the usual permissions
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_text(path: Path, text: str) -> None:
    atomic_write_bytes(path, text.encode("utf-8"))


def claim_output(out: Path, settings: dict) -> None:
    """Make ``out`` a dataset folder owned by a job with ``settings``.

    ``out`` may be absent, empty, or a folder of a job with the very same settings (a resume). A folder
    with other files, or of a job with other settings, is refused and left untouched.
    """
    job_file = out / JOB_PATH
    if out.exists() and not out.is_dir():
        raise OutputDirError(f"--out {out} is a file, not a folder")
    if job_file.exists():
        recorded = json.loads(job_file.read_text())
        if recorded != settings:
            changed = sorted(k for k in set(recorded) | set(settings) if recorded.get(k) != settings.get(k))
            raise OutputDirError(f"{out} holds a dataset made with other settings ({', '.join(changed)} differ); "
                                 "rerun with the same settings to resume, or choose another --out")
        return
    if out.exists() and any(out.iterdir()):
        shown = ", ".join(sorted(p.name for p in out.iterdir())[:3])
        raise OutputDirError(f"--out {out} already holds other files ({shown}); choose an empty or new folder")
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(job_file, json.dumps(settings, indent=2, sort_keys=True) + "\n")


def format_readable(version: str) -> bool:
    """Whether this shopvrb2 reads a dataset of format ``version`` (same major, at least ``OLDEST_READABLE``)."""
    try:
        major, minor = (int(p) for p in version.split(".")[:2])
    except ValueError:
        return False
    return major == OLDEST_READABLE[0] and minor >= OLDEST_READABLE[1]
