"""What the trust layer costs: the Landlock sandbox, Ed25519 signing, and hosted evaluation over loopback ZMQ,
each against the local default on the same episodes in the same run.

Run: ``.venv/bin/python bench/integrity.py --episodes 100 --repeats 3``. The dataset (``--episodes``
scenes, all in the test split, no demonstrations) is generated once into ``--data-dir`` and reused. The
random agent (short episodes, so the fixed costs show) runs with one worker in every variant:

- ``local``: the default isolation (agent in its own process) without sandbox or signature: the baseline;
- ``sandbox``: the same with the agent process confined by Landlock;
- ``signed``: the baseline plus ``--sign-key`` (hashing the three files and an Ed25519 signature);
- ``hosted``: the agent served by ``shopvrb2 serve`` in another process, evaluated over ``tcp://127.0.0.1``.

The variants alternate ``--repeats`` times; the medians and their ratios to ``local`` are written to
``bench/results/integrity.json``. On a shared, loaded machine the end-to-end ratios carry the load's noise,
so the fixed costs are also timed on their own (``components``, medians of 20): confining a fresh process
(``confine``, in a spawned child) and signing / checking a finished results folder.
"""

from __future__ import annotations

import argparse
import json
import shutil
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import shopvrb2  # noqa: F401
from shopvrb2.evaluator.evaluate import EvaluationConfig, evaluate
from shopvrb2.evaluator.remote import RemoteAgent
from shopvrb2.evaluator.sandbox import sandbox_unavailable
from shopvrb2.evaluator.signing import keygen
from shopvrb2.generators.config import GenerateConfig
from shopvrb2.generators.pipeline import generate

RESULTS = Path(__file__).parent / "results"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _timed(config: EvaluationConfig, scratch: Path) -> float:
    out = Path(tempfile.mkdtemp(dir=scratch))
    t0 = time.perf_counter()
    evaluate(config, out, workers=1)
    seconds = time.perf_counter() - t0
    shutil.rmtree(out)
    return seconds


def _confine_seconds(denied: str) -> float:
    from shopvrb2.evaluator.sandbox import confine

    t0 = time.perf_counter()
    confine([denied])
    return time.perf_counter() - t0


def components(root: Path, scratch: Path, key: Path, repeats: int = 20) -> dict:
    """Median seconds of the fixed costs: Landlock confinement of a new process, signing and checking."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    from shopvrb2.evaluator.signing import check_signature, load_private_key, load_public_key, sign_submission

    out = scratch / "signed-folder"
    evaluate(EvaluationConfig(agent="random", root=str(root), split="test", sandbox=False), out, workers=1)
    private, public = load_private_key(key), load_public_key(key.with_suffix(".pub"))
    sign, check = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        sign_submission(out, private, kind="evaluated")
        sign.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        assert check_signature(out, public).ok
        check.append(time.perf_counter() - t0)
    confine = []
    if not sandbox_unavailable():
        for _ in range(repeats):  # one fresh process each: confinement is once per agent process
            with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn")) as pool:
                confine.append(pool.submit(_confine_seconds, str(root)).result())
    return {"sign_s": statistics.median(sign), "check_signature_s": statistics.median(check),
            "confine_s": statistics.median(confine) if confine else None,
            "results_bytes": (out / "results.parquet").stat().st_size + (out / "actions.parquet").stat().st_size}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--data-dir", type=Path, default=Path("/tmp/shopvrb2-bench"))
    args = parser.parse_args()
    root = args.data_dir / f"integrity-data-{args.episodes}"
    generate(GenerateConfig(scenes=args.episodes, seed=0, split_ratios=(0, 0, 1), sequences=False), root, workers=2)
    scratch = Path(tempfile.mkdtemp(dir=args.data_dir))
    key, _ = keygen(scratch / "organiser")
    port = _free_port()
    server = subprocess.Popen([sys.executable, "-m", "shopvrb2.cli", "serve", "random", "--port", str(port),
                               "--host", "127.0.0.1"], stderr=subprocess.DEVNULL)
    base = EvaluationConfig(agent="random", root=str(root), split="test", sandbox=False)
    variants = {"local": base, "sandbox": EvaluationConfig(**{**base.__dict__, "sandbox": True}),
                "signed": EvaluationConfig(**{**base.__dict__, "sign_key": str(key)}),
                "hosted": EvaluationConfig(**{**base.__dict__, "agent": f"tcp://127.0.0.1:{port}"})}
    times: dict[str, list[float]] = {name: [] for name in variants}
    try:
        for _ in range(args.repeats):
            for name, config in variants.items():
                times[name].append(_timed(config, scratch))
                print(f"{name}: {times[name][-1]:.2f} s", flush=True)
        parts = components(root, scratch, key)
        print(parts, flush=True)
    finally:
        link = RemoteAgent(f"tcp://127.0.0.1:{port}", 5.0)
        link.stop()
        link.close()
        server.wait(timeout=30)
        shutil.rmtree(scratch)
    medians = {name: statistics.median(t) for name, t in times.items()}
    report = {
        "command": f".venv/bin/python bench/integrity.py --episodes {args.episodes} --repeats {args.repeats}",
        "episodes": args.episodes, "repeats": args.repeats, "workers": 1, "agent": "random",
        "sandbox_available": sandbox_unavailable() or "yes",
        "seconds": times, "median_seconds": medians,
        "ratio_to_local": {name: round(m / medians["local"], 3) for name, m in medians.items()},
        "seconds_per_episode": {name: round(m / args.episodes, 4) for name, m in medians.items()},
        "components": parts,
        "component_share_of_local_run": {
            "sign_and_check": round((parts["sign_s"] + parts["check_signature_s"]) / medians["local"], 5),
            "confine": round(parts["confine_s"] / medians["local"], 5) if parts["confine_s"] else None},
    }
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / "integrity.json").write_text(json.dumps(report, indent=2) + "\n")
    print(json.dumps(report["ratio_to_local"]))


if __name__ == "__main__":
    main()
