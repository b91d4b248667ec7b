"""What the trust layer costs: the Landlock sandbox, Ed25519 signing, and hosted evaluation over loopback ZMQ,
each against the local default on the same episodes in the same run.

Run: ``.venv/bin/python bench/integrity.py --episodes 100 --repeats 3``. The dataset (``--episodes``
scenes, all in the test split, no demonstrations) is generated once into ``--data-dir`` and reused. The
random agent (short episodes, so the fixed costs show; ``--agent`` picks another) runs with one worker in
every variant (``--variants`` picks which):

- ``local``: the default isolation (agent in its own process) without sandbox or signature: the baseline;
- ``sandbox``: the same with the agent process confined by Landlock;
- ``signed``: the baseline plus ``--sign-key`` (hashing the three files and an Ed25519 signature);
- ``hosted``: the agent served by ``shopvrb2 serve`` in another process, evaluated over ``tcp://127.0.0.1``.

The variants alternate ``--repeats`` times; the medians and their ratios to ``local`` are written to
``bench/results/integrity.json`` (``--result`` names another file). The hosted figure at full size is
``--episodes 1000 --repeats 1 --agent examples/state_agent.py --variants local,hosted --concurrent
--no-components --result integrity_hosted_1000.json``: the two variants run side by side, so both see
the same load on a shared machine. On a shared, loaded machine the end-to-end ratios carry the load's noise,
so the fixed costs are also timed on their own (``components``, medians of 20): confining a fresh process
(``confine``, in a spawned child) and signing / checking a finished results folder.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import shutil
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pyarrow.parquet as pq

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


def _timed(config: EvaluationConfig, scratch: Path) -> tuple[float, dict]:
    """Seconds of one evaluation, and what it scored (successes, and a hash of the per-episode outcomes)."""
    out = Path(tempfile.mkdtemp(dir=scratch))
    t0 = time.perf_counter()
    evaluate(config, out, workers=1)
    seconds = time.perf_counter() - t0
    return seconds, _scored(out)


def _concurrent(variants: dict[str, EvaluationConfig], scratch: Path) -> dict[str, tuple[float, dict]]:
    """Run every variant at the same time, each as its own ``shopvrb2 evaluate`` process with one worker,
    so that all of them see the same machine load (for long runs on a shared machine)."""
    outs = {name: Path(tempfile.mkdtemp(dir=scratch)) / "run" for name in variants}
    started, procs = {}, {}
    for name, config in variants.items():
        command = [sys.executable, "-m", "shopvrb2.cli", "evaluate", config.agent, "--data", config.root,
                   "--split", config.split, "--workers", "1", "--out", str(outs[name]),
                   "--sandbox" if config.sandbox else "--no-sandbox"]
        if config.sign_key:
            command += ["--sign-key", config.sign_key]
        started[name] = time.perf_counter()
        procs[name] = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    report = {}
    for name, proc in procs.items():
        if proc.wait() != 0:
            raise SystemExit(f"variant {name} failed with exit code {proc.returncode}")
        seconds = time.perf_counter() - started[name]
        report[name] = (seconds, _scored(outs[name]))
    return report


def _scored(out: Path) -> dict:
    rows = pq.read_table(out / "results.parquet", columns=["scene_id", "code", "success", "digest"]).to_pylist()
    outcome = hashlib.sha256(json.dumps(sorted(map(str, rows))).encode()).hexdigest()
    shutil.rmtree(out)
    return {"successes": sum(r["success"] for r in rows), "episodes": len(rows), "outcomes_sha256": outcome}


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
    parser.add_argument("--agent", default="random", help="the agent every variant runs (a registered name or FILE.py)")
    parser.add_argument("--variants", default="local,sandbox,signed,hosted", help="comma list; local is the baseline")
    parser.add_argument("--no-components", dest="components", action="store_false",
                        help="skip timing the fixed costs on their own")
    parser.add_argument("--concurrent", action="store_true",
                        help="run the variants at the same time (same load), each in its own evaluate process")
    parser.add_argument("--result", default="integrity.json", help="file name under bench/results/")
    args = parser.parse_args()
    chosen = args.variants.split(",")
    if "local" not in chosen:
        parser.error("--variants must include local, the baseline")
    root = args.data_dir / f"integrity-data-{args.episodes}"
    generate(GenerateConfig(scenes=args.episodes, seed=0, split_ratios=(0, 0, 1), sequences=False), root, workers=2)
    scratch = Path(tempfile.mkdtemp(dir=args.data_dir))
    key, _ = keygen(scratch / "organiser")
    port = _free_port()
    server = subprocess.Popen([sys.executable, "-m", "shopvrb2.cli", "serve", args.agent, "--port", str(port),
                               "--host", "127.0.0.1"], stderr=subprocess.DEVNULL)
    base = EvaluationConfig(agent=args.agent, root=str(root), split="test", sandbox=False)
    variants = {"local": base, "sandbox": EvaluationConfig(**{**base.__dict__, "sandbox": True}),
                "signed": EvaluationConfig(**{**base.__dict__, "sign_key": str(key)}),
                "hosted": EvaluationConfig(**{**base.__dict__, "agent": f"tcp://127.0.0.1:{port}"})}
    variants = {name: config for name, config in variants.items() if name in chosen}
    times: dict[str, list[float]] = {name: [] for name in variants}
    scored: dict[str, dict] = {}
    try:
        for _ in range(args.repeats):
            runs = (_concurrent(variants, scratch) if args.concurrent else
                    {name: _timed(config, scratch) for name, config in variants.items()})
            for name, (seconds, scored[name]) in runs.items():
                times[name].append(seconds)
                print(f"{name}: {seconds:.2f} s, {scored[name]}", flush=True)
        parts = components(root, scratch, key) if args.components else None
        print(parts, flush=True)
    finally:
        link = RemoteAgent(f"tcp://127.0.0.1:{port}", 5.0)
        link.stop()
        link.close()
        server.wait(timeout=30)
        shutil.rmtree(scratch)
    medians = {name: statistics.median(t) for name, t in times.items()}
    report = {
        "command": ".venv/bin/python bench/integrity.py " + " ".join(sys.argv[1:]),
        "episodes": args.episodes, "repeats": args.repeats, "workers": 1, "agent": args.agent,
        "concurrent": args.concurrent,
        "sandbox_available": sandbox_unavailable() or "yes",
        "seconds": times, "median_seconds": medians, "scored": scored,
        "same_outcomes_in_every_variant": len({s["outcomes_sha256"] for s in scored.values()}) == 1,
        "ratio_to_local": {name: round(m / medians["local"], 3) for name, m in medians.items()},
        "seconds_per_episode": {name: round(m / args.episodes, 4) for name, m in medians.items()},
    }
    if parts is not None:
        report["components"] = parts
        report["component_share_of_local_run"] = {
            "sign_and_check": round((parts["sign_s"] + parts["check_signature_s"]) / medians["local"], 5),
            "confine": round(parts["confine_s"] / medians["local"], 5) if parts["confine_s"] else None}
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / args.result).write_text(json.dumps(report, indent=2) + "\n")
    print(json.dumps(report["ratio_to_local"]))


if __name__ == "__main__":
    main()
