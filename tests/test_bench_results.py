"""Bench runs that add keys to one results file at the same time must not lose each other's keys."""

import importlib.util
import json
import multiprocessing
import time
from pathlib import Path

SCRIPT = Path(__file__).resolve().parent.parent / "bench" / "results_file.py"


def _module():
    spec = importlib.util.spec_from_file_location("results_file", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _add_key_slowly(path: str, key: str) -> None:
    def update(results: dict) -> None:
        time.sleep(0.2)  # read, dawdle, write: without the lock every run would overwrite the others
        results[key] = {"run": key}

    _module().update_results(Path(path), update)


def test_concurrent_bench_runs_keep_every_key_and_the_old_ones(tmp_path):
    path = tmp_path / "results" / "clier.json"
    path.parent.mkdir()
    path.write_text(json.dumps({"earlier": 1}))
    context = multiprocessing.get_context("fork")
    runs = [context.Process(target=_add_key_slowly, args=(str(path), f"run{i}")) for i in range(4)]
    for run in runs:
        run.start()
    for run in runs:
        run.join(timeout=60)
        assert run.exitcode == 0
    assert json.loads(path.read_text()) == {"earlier": 1, **{f"run{i}": {"run": f"run{i}"} for i in range(4)}}
    assert sorted(p.name for p in path.parent.iterdir()) == [".results.lock", "clier.json"]  # no temporary left
