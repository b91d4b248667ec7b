"""``shopvrb2 verify``: check a submission by replaying its action logs in the deterministic simulator.

The leaderboard never runs submitted code and never trusts a claimed number. A submission is accepted
only if its files are well formed, it was run on this very dataset (the manifest's sha256), it covers the
episodes it claims with the evaluation seeds the protocol prescribes, and replaying every logged action
from the episode's initial state reproduces each claimed result exactly: exit code, counts, answer,
simulated time and the hash of the simulator state after every step. Episodes that ended in the agent
(crash, timeout, malformed reply) replay up to their last logged action; such a claim can only cost the
submitter. ``verification.json`` records the outcome together with the sha256 of the results it covers.
"""

from __future__ import annotations

import json
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

from shopvrb2 import __version__
from shopvrb2.errors import InvalidInputError
from shopvrb2.evaluator.codes import ExitCode
from shopvrb2.evaluator.disturb import disturbance_for
from shopvrb2.evaluator.evaluate import episode_seed, worker_simulation
from shopvrb2.evaluator.runner import AgentFailure, Budgets, run_episode
from shopvrb2.evaluator.submission import VERIFICATION, read_actions, read_submission
from shopvrb2.io.dataset import load_episodes
from shopvrb2.io.layout import atomic_write_text
from shopvrb2.io.shards import sha256_file
from shopvrb2.parallel import make_executor
from shopvrb2.records import ActionLogEntry, EpisodeResult, Scene, SubmissionMetadata

COMPARED = ("code", "success", "primitives", "failed_primitives", "measurements", "answer", "sim_seconds", "digest",
            "seed", "track", "disturbance")
ENDED_BY_AGENT = (ExitCode.AGENT_CRASH.value, ExitCode.AGENT_TIMEOUT.value, ExitCode.MALFORMED_ACTION.value)
REPLAY_CHUNK = 10


@dataclass(frozen=True)
class Rejection:
    scene_id: str
    reason: str


@dataclass
class Verification:
    """What a replay found: ``ok`` when nothing was rejected."""

    episodes: int
    results_sha256: str
    rejected: list[Rejection] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.rejected


class ScriptedAgent:
    """Plays back one episode's logged actions; after the last one it ends the way the result claims."""

    def __init__(self, entries: list[ActionLogEntry], claimed: EpisodeResult) -> None:
        self.entries, self.claimed = list(entries), claimed

    def reset(self, episode) -> None:
        self.step = 0

    def act(self, observation):
        if self.step < len(self.entries):
            self.step += 1
            return self.entries[self.step - 1].action
        if self.claimed.code == ExitCode.MALFORMED_ACTION.value:
            return "the malformed reply the log could not hold"
        if self.claimed.code in ENDED_BY_AGENT:
            raise AgentFailure(ExitCode(self.claimed.code), self.claimed.detail)
        raise AgentFailure(ExitCode.AGENT_CRASH, "the action log ended before the episode did")


@dataclass(frozen=True)
class ReplayTask:
    metadata: SubmissionMetadata
    root: str
    episodes: list[tuple[Scene, EpisodeResult, list[ActionLogEntry]]]


def replay_chunk(task: ReplayTask) -> list[tuple[str, EpisodeResult]]:
    """Replay a chunk of episodes (in a worker); returns (scene id, replayed result) pairs."""
    meta = task.metadata
    replayed = []
    for scene, claimed, entries in task.episodes:
        sim = worker_simulation(scene.dataset)
        disturbance = disturbance_for(scene.index, claimed.seed) if meta.disturb else None
        result, log = run_episode(sim, scene, ScriptedAgent(entries, claimed), track=meta.track, seed=claimed.seed,
                                  budgets=Budgets(max_primitives=meta.max_primitives), disturbance=disturbance,
                                  dataset_root=task.root)
        if [e.digest for e in log] != [e.digest for e in entries]:
            result = result.model_copy(update={"digest": "log digests differ"})
        replayed.append((scene.scene_id, result))
    return replayed


def _static_checks(metadata: SubmissionMetadata, results: list[EpisodeResult], scenes: dict[str, Scene],
                   actions: dict[str, list[ActionLogEntry]]) -> list[Rejection]:
    rejected = []
    if len(results) != metadata.episodes:
        rejected.append(Rejection("*", f"metadata claims {metadata.episodes} episodes, results.parquet has {len(results)}"))
    seen = set()
    for r in results:
        scene = scenes.get(r.scene_id)
        if r.scene_id in seen:
            rejected.append(Rejection(r.scene_id, "appears twice"))
        elif scene is None:
            rejected.append(Rejection(r.scene_id, f"not an episode of split {metadata.split!r} of this dataset"))
        elif r.index != scene.index or r.family != scene.family:
            rejected.append(Rejection(r.scene_id, "index or family differs from the dataset"))
        elif r.seed != episode_seed(metadata.seed, scene.index):
            rejected.append(Rejection(r.scene_id, "seed is not the evaluation seed of this episode"))
        elif r.code not in ENDED_BY_AGENT and not actions.get(r.scene_id) and r.primitives:
            rejected.append(Rejection(r.scene_id, "no action log"))
        seen.add(r.scene_id)
    return rejected


def verify(submission_dir: Path, root: Path, *, workers: int = 1, executor: str = "local",
           address: str | None = None) -> Verification:
    """Validate and replay a submission against the dataset at ``root``; writes ``verification.json``."""
    submission = read_submission(Path(submission_dir))
    meta = submission.metadata
    root = Path(root)
    if not (root / "manifest.json").exists():
        raise InvalidInputError(f"{root}: not a dataset folder (no manifest.json)")
    if sha256_file(root / "manifest.json") != meta.dataset_fingerprint:
        raise InvalidInputError(f"{submission.folder}: was evaluated on another dataset than {root} (manifest sha256 differs)")
    actions: dict[str, list[ActionLogEntry]] = defaultdict(list)
    for entry in read_actions(submission.folder):
        actions[entry.scene_id].append(entry)
    scenes = {s.scene_id: s for s in load_episodes(root, meta.split, images=False)}
    report = Verification(len(submission.results), submission.results_sha256,
                          _static_checks(meta, submission.results, scenes, actions))
    bad = {r.scene_id for r in report.rejected}
    todo = [(scenes[r.scene_id], r, sorted(actions.get(r.scene_id, []), key=lambda e: e.step))
            for r in submission.results if r.scene_id not in bad and r.scene_id in scenes]
    tasks = [ReplayTask(meta, str(root.resolve()), todo[k : k + REPLAY_CHUNK]) for k in range(0, len(todo), REPLAY_CHUNK)]
    claimed = {r.scene_id: r for r in submission.results}
    with make_executor(executor, workers, address=address) as pool:
        for chunk in pool.map_unordered(replay_chunk, tasks):
            for scene_id, replayed in chunk:
                diffs = [f for f in COMPARED if getattr(replayed, f) != getattr(claimed[scene_id], f)]
                if diffs:
                    shown = ", ".join(f"{f} {getattr(claimed[scene_id], f)!r} ≠ replay {getattr(replayed, f)!r}"
                                      for f in diffs[:2])
                    report.rejected.append(Rejection(scene_id, f"claimed result differs from the replay: {shown}"))
    report.rejected.sort(key=lambda r: r.scene_id)
    payload = {"ok": report.ok, "results_sha256": report.results_sha256, "episodes": report.episodes,
               "rejected": [{"scene_id": r.scene_id, "reason": r.reason} for r in report.rejected],
               "shopvrb2_version": __version__}
    atomic_write_text(submission.folder / VERIFICATION, json.dumps(payload, indent=2) + "\n")
    return report
