"""``shopvrb2 evaluate``: run an agent on every episode of a split, in parallel, resumably.

Episodes go out in chunks (up to 10 episodes, at least 4 chunks per worker) to an executor (a local process
pool, or Ray); each worker keeps one simulator and one agent link (the agent in its own child process by
default) for all its chunks. A finished chunk is written atomically to ``parts/``; a rerun of the same
command skips every episode with a result there, so an interrupted evaluation loses at most the chunks in
flight. At the end the parts are merged in scene order
into ``results.parquet`` (one :class:`EpisodeResult` per episode) and ``actions.parquet`` (the agent's
action log, for replay by ``shopvrb2 verify``), and ``summary.json`` and ``report.html`` are written.
Results depend only on the dataset, the agent and the evaluation seed: not on workers, chunks or executor.
"""

from __future__ import annotations

import hashlib
import hmac
import json
import math
import multiprocessing
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field, replace
from functools import lru_cache
from pathlib import Path

import numpy as np
import pyarrow.compute as pc

from shopvrb2 import __version__
from shopvrb2.errors import DatasetFileError, InvalidInputError, OutputDirError
from shopvrb2.evaluator.disturb import disturbance_for
from shopvrb2.evaluator.grants import declared_grants, parse_grants, probe_declared_grants
from shopvrb2.evaluator.loading import check_agent_exists, load_agent_factory, resolve_spec
from shopvrb2.evaluator.runner import Budgets, InProcessAgent, run_episode
from shopvrb2.evaluator.sandbox import sandbox_unavailable
from shopvrb2.evaluator.signing import PROTOCOL_VERSION, load_private_key, sign_submission
from shopvrb2.generators.demonstrations import KeyframeCamera
from shopvrb2.io.dataset import load_episodes
from shopvrb2.io.layout import CHALLENGE_KEYS_PATH, atomic_write_text
from shopvrb2.io.manifest import read_manifest
from shopvrb2.io.shards import read_shard, read_table, sha256_file, write_shard
from shopvrb2.parallel import make_executor
from shopvrb2.records import TRACKS, ActionLogEntry, EpisodeResult, Scene, SubmissionMetadata
from shopvrb2.registry import did_you_mean

ISOLATIONS = ("process", "inline")
MAX_CHUNK = 10
REMOTE_PREFIXES = ("tcp://", "ipc://")


@dataclass(frozen=True)
class EvaluationConfig:
    """What to evaluate and how. ``isolation='process'`` runs the agent in its own process with a per-call
    time limit; ``'inline'`` calls it in the simulator's process (no time limit; for debugging)."""

    agent: str
    root: str
    split: str = "test"
    track: str = "state"
    seed: int = 0
    max_primitives: int = 60
    disturb: bool = False
    isolation: str = "process"
    call_timeout: float = 10.0
    episodes: int | None = None  # the first N episodes of the split (None: all)
    chunk_size: int | None = None  # episodes per work item (None: up to 10, at least 4 items per worker)
    frame_size: tuple[int, int] = (320, 240)  # vision track and --record
    record: bool = False
    agent_version: str = ""
    commit: str = ""
    grants: tuple[str, ...] = ()  # ground-truth grants opened by --grant (the agent's declared ones are added)
    families: tuple[str, ...] = ()  # only these families (a partial run)
    scenes: tuple[int, ...] = ()  # only these scene indices (a partial run)
    name: str = ""  # the leaderboard name (default: the agent)
    sandbox: bool = True  # confine the agent process (Landlock) so it cannot read the dataset or the results
    sign_key: str = ""  # the organiser's Ed25519 private key: sign what was run


@dataclass(frozen=True)
class ChunkTask:
    config: EvaluationConfig
    scenes: list[Scene]
    oracle: dict[str, tuple[int, int]]
    noise_key: str = ""  # a challenge split's evaluation noise key ('' = from the public evaluation seed)
    deny: tuple[str, ...] = ()  # folders the sandboxed agent process may not read


@dataclass
class ChunkOutput:
    results: list[EpisodeResult]
    logs: list[ActionLogEntry]
    videos: dict[str, bytes] = field(default_factory=dict)


@dataclass
class EvaluationRun:
    """What an evaluation produced: the results in scene order, and how long it took."""

    out: Path
    results: list[EpisodeResult]
    metadata: SubmissionMetadata
    made: int
    skipped: int
    seconds: float


def episode_seed(evaluation_seed: int, index: int, noise_key: str = "") -> int:
    """The simulator seed of scene ``index``'s evaluation episode (sensor noise, disturbances). On a challenge
    split it is keyed by the split's secret noise key, so no one without ``private/`` can predict it."""
    if noise_key:
        message = f"{evaluation_seed}:{index}".encode()
        return int.from_bytes(hmac.new(bytes.fromhex(noise_key), message, hashlib.sha256).digest()[:4], "big")
    return int(np.random.SeedSequence([evaluation_seed, index, 0xE7A1]).generate_state(1)[0])


def agent_seed(evaluation_seed: int, index: int) -> int:
    """The seed an agent is told (``EpisodeInfo.seed``): its own stream, unrelated to the simulator's."""
    return int(np.random.SeedSequence([evaluation_seed, index, 0xA6E7]).generate_state(1)[0])


def noise_key(root: Path, split: str) -> str:
    """The evaluation noise key of a challenge split (from ``private/``); '' for the other splits."""
    if read_manifest(root).split_kind(split) != "challenge":
        return ""
    path = Path(root) / CHALLENGE_KEYS_PATH
    try:
        return json.loads(path.read_text())[split]
    except (OSError, ValueError, KeyError):
        raise DatasetFileError(f"{path}: missing or without split {split!r}; only the organiser's copy of the "
                               "dataset (with private/) can evaluate a challenge split") from None


def select_scenes(scenes: list[Scene], *, families: tuple[str, ...] = (), indices: tuple[int, ...] = (),
                  episodes: int | None = None) -> list[Scene]:
    """The scenes a (possibly filtered) run covers: by family, by scene index, then the first ``episodes``."""
    if families:
        known = sorted({s.family for s in scenes})
        unknown = [f for f in families if f not in known]
        if unknown:
            raise InvalidInputError(f"--family {unknown[0]!r} is not a family of this split; it has {', '.join(known)}")
        scenes = [s for s in scenes if s.family in families]
    if indices:
        present = {s.index for s in scenes}
        missing = [i for i in indices if i not in present]
        if missing:
            raise InvalidInputError(f"--scene {missing[0]} is not a scene of this split (indices "
                                    f"{min(present, default=0)}..{max(present, default=0)})")
        scenes = [s for s in scenes if s.index in indices]
    return scenes[:episodes]


def run_filters(config: EvaluationConfig) -> dict[str, str]:
    """The filters of a partial run, as the metadata records them ({} for a full run)."""
    filters = {}
    if config.episodes is not None:
        filters["episodes"] = str(config.episodes)
    if config.families:
        filters["families"] = ",".join(config.families)
    if config.scenes:
        filters["scenes"] = ",".join(str(i) for i in config.scenes)
    return filters


def oracle_costs(root: Path, split: str) -> dict[str, tuple[int, int]]:
    """(primitives, measurements) of each scene's oracle demonstration, where the dataset has them."""
    manifest = read_manifest(root)
    costs: dict[str, list[int]] = {}
    for shard in (s for s in manifest.sequence_shards if s.split == split):
        table = read_table(root / shard.path, columns=["scene_id", "step", "result"])
        measured = pc.struct_field(table.column("result"), "measured").to_pylist()
        for scene_id, step, m in zip(table.column("scene_id").to_pylist(), table.column("step").to_pylist(), measured,
                                     strict=True):
            cost = costs.setdefault(scene_id, [0, 0])
            cost[0] = max(cost[0], step)
            cost[1] += bool(m)
    return {k: (v[0], v[1]) for k, v in costs.items()}


def _validate(config: EvaluationConfig, kind: str) -> None:
    if config.track not in TRACKS:
        raise InvalidInputError(f"unknown track {config.track!r}.{did_you_mean(config.track, TRACKS)} Expected one "
                                f"of {', '.join(TRACKS)}")
    if config.isolation not in ISOLATIONS:
        raise InvalidInputError(f"unknown isolation {config.isolation!r}; expected one of {', '.join(ISOLATIONS)}")
    if config.max_primitives < 1 or config.call_timeout <= 0 or (config.chunk_size or 1) < 1:
        raise InvalidInputError("max_primitives and chunk_size must be >= 1 and call_timeout > 0")
    if kind == "challenge" and config.isolation == "inline":
        raise InvalidInputError(f"--inline is refused on the challenge split {config.split!r}: an agent in the "
                                "evaluator's process could read the organiser's data; serve it ('shopvrb2 serve')")
    parse_grants(config.grants)
    if config.agent.startswith(REMOTE_PREFIXES):
        from shopvrb2.evaluator.remote import check_server

        check_server(config.agent)  # an absent server fails here, in one line, before any work


def run_grants(config: EvaluationConfig, deny: tuple[str, ...] = ()) -> tuple[str, ...]:
    """The grants a run opens: ``--grant`` plus what the agent class declares (a served agent declares none).

    Loading the agent is also where a bad agent fails, in one line, before any work. With ``deny`` it is
    loaded in a confined child process, as the agent will run: its module-level code never runs unconfined
    beside the dataset.
    """
    if config.agent.startswith(REMOTE_PREFIXES):
        declared: tuple[str, ...] = ()
    elif deny:
        check_agent_exists(config.agent)  # a misspelt name fails here, with its did-you-mean
        with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn")) as pool:
            ok, value = pool.submit(probe_declared_grants, config.agent, deny).result()
        if not ok:
            raise InvalidInputError(value)
        declared = value
    else:
        declared = declared_grants(load_agent_factory(config.agent))
    return parse_grants([*parse_grants(config.grants), *declared])




def sandbox_label(config: EvaluationConfig) -> str:
    """How the agent process is confined, as the metadata records it."""
    if config.agent.startswith(REMOTE_PREFIXES):
        return "hosted"
    if config.isolation == "inline":
        return "inline"
    if not config.sandbox:
        return "none (--no-sandbox)"
    reason = sandbox_unavailable()
    return f"none ({reason})" if reason else "landlock"


def _metadata(config: EvaluationConfig, episodes: int, grants: tuple[str, ...], sandbox: str) -> SubmissionMetadata:
    import mujoco

    root = Path(config.root)
    manifest = read_manifest(root)
    return SubmissionMetadata(
        agent=config.agent, agent_version=config.agent_version, track=config.track, commit=config.commit,
        shopvrb2_version=__version__, dataset=manifest.dataset, dataset_fingerprint=sha256_file(root / "manifest.json"),
        split=config.split, seed=config.seed, disturb=config.disturb, max_primitives=config.max_primitives,
        episodes=episodes, name=config.name or config.agent, split_kind=manifest.split_kind(config.split),
        grants=list(grants), partial=bool(run_filters(config)), filters=run_filters(config),
        weight_profile=manifest.settings.get("weight_profile", "default"), protocol_version=PROTOCOL_VERSION,
        mujoco_version=mujoco.__version__, sandbox=sandbox)


def _claim_output(out: Path, metadata: SubmissionMetadata) -> None:
    path = out / "metadata.json"
    if path.exists():
        try:
            existing = SubmissionMetadata.model_validate_json(path.read_text())
        except ValueError:
            raise OutputDirError(f"{path}: not an evaluation's metadata; choose another --out") from None
        if existing != metadata:
            raise OutputDirError(f"{out} holds an evaluation with other settings ({_difference(existing, metadata)}); "
                                 "use another --out or delete it")
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, metadata.model_dump_json(indent=2) + "\n")


def _difference(a: SubmissionMetadata, b: SubmissionMetadata) -> str:
    return ", ".join(f"{k}: {v!r} vs {getattr(b, k)!r}" for k, v in a.model_dump().items() if getattr(b, k) != v)


def _part_paths(out: Path, start: int) -> tuple[Path, Path]:
    return out / "parts" / f"results-{start:06d}.parquet", out / "parts" / f"actions-{start:06d}.parquet"


def _finished(out: Path) -> set[str]:
    """Scene ids with a result on disk. A results part is written after its actions part, so it marks both;
    a torn or foreign part is ignored (its episodes run again and the part is rewritten)."""
    done = set()
    for path in sorted((out / "parts").glob("results-*.parquet")):
        try:
            done.update(read_table(path, columns=["scene_id"]).column("scene_id").to_pylist())
        except DatasetFileError:
            continue
    return done


def evaluate(config: EvaluationConfig, out: Path, *, workers: int = 1, executor: str = "local",
             address: str | None = None, on_start: Callable[[int, int], None] | None = None,
             on_chunk: Callable[[ChunkOutput], None] | None = None) -> EvaluationRun:
    """Evaluate ``config.agent`` on ``config.split`` of ``config.root`` into ``out`` (see the module docstring)."""
    t0 = time.perf_counter()
    root = Path(config.root)
    _validate(config, read_manifest(root).split_kind(config.split))
    sandbox = sandbox_label(config)
    deny = (str(root.resolve()), str(Path(out).resolve())) if sandbox == "landlock" else ()
    grants = run_grants(config, deny)
    scenes = select_scenes(load_episodes(root, config.split, images=False), families=config.families,
                           indices=config.scenes, episodes=config.episodes)
    if not scenes:
        raise InvalidInputError(f"split {config.split!r} of {root} has no episodes")
    if any(not s.instruction for s in scenes):
        raise InvalidInputError(f"{root} has scenes without tasks (generated without instructions); nothing to evaluate")
    metadata = _metadata(config, len(scenes), grants, sandbox)
    _claim_output(out, metadata)
    config = replace(config, root=str(root.resolve()), agent=resolve_spec(config.agent), grants=tuple(metadata.grants))
    costs = oracle_costs(root, config.split)
    key = noise_key(root, config.split)
    done = _finished(out)
    todo = [x for x in scenes if x.scene_id not in done]
    if on_start:
        on_start(len(scenes), len(scenes) - len(todo))
    size = config.chunk_size or max(1, min(MAX_CHUNK, math.ceil(len(todo) / (4 * max(1, workers)))))
    tasks = [ChunkTask(config, todo[k : k + size],
                       {x.scene_id: costs[x.scene_id] for x in todo[k : k + size] if x.scene_id in costs}, key, deny)
             for k in range(0, len(todo), size)]
    made = 0
    with make_executor(executor, workers, address=address) as pool:
        for output in pool.map_unordered(run_chunk, tasks):
            _write_chunk(out, output)
            made += len(output.results)
            if on_chunk:
                on_chunk(output)
    results = _merge(out, [x.scene_id for x in scenes])
    if config.sign_key:
        sign_submission(out, load_private_key(Path(config.sign_key)), kind="evaluated")
    if config.agent.startswith(REMOTE_PREFIXES):
        send_participant_scores(config, results)
    return EvaluationRun(out, results, metadata, made, len(scenes) - made, time.perf_counter() - t0)


def _write_chunk(out: Path, output: ChunkOutput) -> None:
    for scene_id, gif in output.videos.items():
        (out / "videos").mkdir(exist_ok=True)
        (out / "videos" / f"{scene_id}.gif").write_bytes(gif)
    results_path, actions_path = _part_paths(out, output.results[0].index)
    results_path.parent.mkdir(exist_ok=True)
    write_shard(actions_path, output.logs, ActionLogEntry)
    write_shard(results_path, output.results, EpisodeResult)  # last: its presence marks the chunk done


def _merge(out: Path, order: list[str]) -> list[EpisodeResult]:
    """The parts merged in scene order into ``results.parquet`` and ``actions.parquet``."""
    results: dict[str, EpisodeResult] = {}
    logs: dict[str, list[ActionLogEntry]] = {}
    for path in sorted((out / "parts").glob("results-*.parquet")):
        chunk = read_shard(path, EpisodeResult)
        entries = read_shard(path.with_name(path.name.replace("results-", "actions-")), ActionLogEntry)
        for r in chunk:
            results.setdefault(r.scene_id, r)
            logs.setdefault(r.scene_id, [e for e in entries if e.scene_id == r.scene_id])
    ordered = [results[i] for i in order]
    write_shard(out / "results.parquet", ordered, EpisodeResult)
    write_shard(out / "actions.parquet", [e for i in order for e in logs[i]], ActionLogEntry)
    return ordered


def participant_scores(results: list[EpisodeResult]) -> dict:
    """What a hosted evaluation tells the participant: success per family and overall, nothing per episode
    (per-episode outcomes would let an agent guess adaptively)."""
    from shopvrb2.evaluator.metrics import summarize

    summary = summarize(results)
    return {"overall": {"n": summary.overall.n, "successes": summary.overall.successes},
            "families": {f.family: {"n": f.n, "successes": f.successes} for f in summary.families}}


def send_participant_scores(config: EvaluationConfig, results: list[EpisodeResult]) -> None:
    """Send the per-family aggregates to the served agent (best effort: the organiser keeps the results)."""
    from shopvrb2.evaluator.remote import RemoteAgent
    from shopvrb2.evaluator.runner import AgentFailure

    link = RemoteAgent(config.agent, config.call_timeout)
    try:
        link.send_scores(participant_scores(results))
    except AgentFailure:
        pass
    finally:
        link.close()


def write_reports(run: EvaluationRun, workers: int, executor: str):
    """``summary.json`` (with the run's wall time) and ``report.html`` beside the results; returns the summary."""
    from shopvrb2.evaluator.metrics import summarize
    from shopvrb2.evaluator.report import write_html_report

    summary = summarize(run.results)
    payload = {"metadata": run.metadata.model_dump(), "summary": json.loads(summary.to_json()),
               "run": {"seconds": round(run.seconds, 2), "episodes_run": run.made, "episodes_resumed": run.skipped,
                       "workers": workers, "executor": executor}}
    atomic_write_text(run.out / "summary.json", json.dumps(payload, indent=2) + "\n")
    write_html_report(summary, run.results, run.metadata, run.out / "report.html")
    return summary


# -- worker side --------------------------------------------------------------------------------------


@lru_cache(maxsize=2)
def worker_simulation(dataset: str):
    from shopvrb2.sim.simulation import Simulation
    from shopvrb2.world.assembly import build_world

    return Simulation(build_world(dataset))


@lru_cache(maxsize=2)
def _frames(dataset: str, size: tuple[int, int]) -> KeyframeCamera:
    return KeyframeCamera(worker_simulation(dataset), *size)


@lru_cache(maxsize=2)
def _agent_link(spec: str, isolation: str, call_timeout: float, deny: tuple[str, ...] = ()):
    from shopvrb2.evaluator.remote import AgentProcess, RemoteAgent

    if spec.startswith(REMOTE_PREFIXES):
        return RemoteAgent(spec, call_timeout)
    if isolation == "inline":
        return InProcessAgent(load_agent_factory(spec)())
    return AgentProcess(spec, call_timeout, deny=deny)


def run_chunk(task: ChunkTask) -> ChunkOutput:
    """Run one chunk of episodes (in a worker; the simulator and the agent link are kept per process)."""
    config = task.config
    dataset = task.scenes[0].dataset
    sim = worker_simulation(dataset)
    agent = _agent_link(config.agent, config.isolation, config.call_timeout, task.deny)
    frames = _frames(dataset, config.frame_size) if config.track == "vision" or config.record else None
    budgets = Budgets(max_primitives=config.max_primitives)
    output = ChunkOutput([], [])
    for scene in task.scenes:
        scene = scene.model_copy(update={"camera": scene.camera.resized(*config.frame_size)})  # the frames sent
        seed = episode_seed(config.seed, scene.index, task.noise_key)
        disturbance = disturbance_for(scene.index, seed) if config.disturb else None
        recorder = _Recorder(frames) if config.record else None
        result, log = run_episode(sim, scene, agent, track=config.track, seed=seed, budgets=budgets,
                                  disturbance=disturbance, frames=frames if config.track == "vision" else None,
                                  agent_seed=agent_seed(config.seed, scene.index), grants=config.grants,
                                  on_keyframe=recorder)
        primitives, measurements = task.oracle.get(scene.scene_id, (-1, -1))
        output.results.append(result.model_copy(update={"oracle_primitives": primitives,
                                                        "oracle_measurements": measurements}))
        output.logs.extend(log)
        if recorder is not None:
            output.videos[scene.scene_id] = recorder.gif()
    return output


class _Recorder:
    """Collects one frame per keyframe and encodes the rollout as an animated GIF (``--record``)."""

    def __init__(self, frames: KeyframeCamera) -> None:
        self.frames, self.images = frames, []

    def __call__(self) -> None:
        from PIL import Image

        self.images.append(Image.fromarray(self.frames.rgb()))

    def gif(self) -> bytes:
        import io

        buffer = io.BytesIO()
        self.images[0].save(buffer, format="GIF", save_all=True, append_images=self.images[1:], duration=600, loop=0)
        return buffer.getvalue()
