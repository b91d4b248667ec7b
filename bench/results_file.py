"""Merge measurements into a shared ``bench/results/*.json`` file without losing another run's keys.

Several bench runs (say, two perception benches on different data) add their keys to one results file. Each
reads the file, adds its keys and writes it back, so without care the last writer wins and the other run's
keys are lost. :func:`update_results` holds an exclusive lock for the read-modify-write and writes atomically.
"""

from __future__ import annotations

import fcntl
import json
from collections.abc import Callable
from pathlib import Path

from shopvrb2.io.layout import atomic_write_text


def update_results(path: Path, update: Callable[[dict], None], sort_keys: bool = False) -> dict:
    """Re-read ``path`` under a lock, let ``update`` change the loaded dict in place, write it back atomically.

    The lock is a file beside the results (``.results.lock``, never replaced), so runs that wait for it read
    the file as the previous run left it. Returns the written dict.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path.parent / ".results.lock", "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        results = json.loads(path.read_text()) if path.exists() else {}
        update(results)
        atomic_write_text(path, json.dumps(results, indent=2, sort_keys=sort_keys) + "\n")
    return results
