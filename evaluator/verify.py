"""``shopvrb2 verify``: check a submission by replaying its action logs in the deterministic simulator.

The leaderboard never runs submitted code and never trusts a claimed number. A submission is accepted
only if its files are well formed, it was run on this very dataset (the manifest's sha256), it covers
exactly the split's scene set (or, for a partial run, exactly the set its recorded filters select) with the
evaluation seeds the protocol prescribes, and replaying every logged action from the episode's initial state
reproduces each claimed result exactly: every field the scores use (exit code, family, counts, answer,
simulated time, the oracle's costs) and the hash of the simulator state after every step. Episodes that
ended in the agent (crash, timeout, malformed reply) replay up to their last logged action; such a claim
can only cost the submitter. Settings off the fixed protocol (seed, budgets) are reported, never ranked.

``verification.json`` records the outcome for reading; it proves nothing by itself. With ``sign_key`` (the
organiser's) the outcome is signed into ``signature.json``, which is what the leaderboard trusts.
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
from shopvrb2.evaluator.evaluate import (
    episode_seed,
    noise_key,
    oracle_costs,
    select_scenes,
    worker_simulation,
)
from shopvrb2.evaluator.runner import AgentFailure, Budgets, run_episode
from shopvrb2.evaluator.signing import PROTOCOL, PROTOCOL_VERSION, load_private_key, sign_submission
from shopvrb2.evaluator.submission import VERIFICATION, read_actions, read_submission
from shopvrb2.io.dataset import load_episodes
from shopvrb2.io.layout import atomic_write_text
from shopvrb2.io.shards import sha256_file
from shopvrb2.parallel import make_executor
from shopvrb2.records import TRACKS, ActionLogEntry, EpisodeResult, Scene, SubmissionMetadata

COMPARED = ("code", "success", "primitives", "failed_primitives", "measurements", "answer", "sim_seconds", "digest",
            "seed", "track", "disturbance", "family", "index", "split", "oracle_primitives", "oracle_measurements")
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
    off_protocol: list[str] = field(default_factory=list)  # settings that keep a reproduced run off the boards
    notes: list[str] = field(default_factory=list)  # e.g. replayed on another MuJoCo version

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
    episodes: list[tuple[Scene, EpisodeResult, list[ActionLogEntry]]]
    oracle: dict[str, tuple[int, int]] = field(default_factory=dict)


def replay_chunk(task: ReplayTask) -> list[tuple[str, EpisodeResult]]:
    """Replay a chunk of episodes (in a worker); returns (scene id, replayed result) pairs."""
    meta = task.metadata
    replayed = []
    for scene, claimed, entries in task.episodes:
        sim = worker_simulation(scene.dataset)
        disturbance = disturbance_for(scene.index, claimed.seed) if meta.disturb else None
        result, log = run_episode(sim, scene, ScriptedAgent(entries, claimed), track=meta.track, seed=claimed.seed,
                                  budgets=Budgets(max_primitives=meta.max_primitives), disturbance=disturbance)
        primitives, measurements = task.oracle.get(scene.scene_id, (-1, -1))
        result = result.model_copy(update={"oracle_primitives": primitives, "oracle_measurements": measurements})
        if [e.digest for e in log] != [e.digest for e in entries]:
            result = result.model_copy(update={"digest": "log digests differ"})
        replayed.append((scene.scene_id, result))
    return replayed


def protocol_deviations(metadata: SubmissionMetadata) -> list[str]:
    """The settings in which a run departs from the fixed benchmark protocol (empty: on protocol)."""
    found = [f"{k} {getattr(metadata, k)} is not the protocol's {v}" for k, v in PROTOCOL.items()
             if getattr(metadata, k) != v]
    if metadata.protocol_version != PROTOCOL_VERSION:
        found.append(f"protocol version {metadata.protocol_version!r} is not {PROTOCOL_VERSION!r}")
    if metadata.track not in TRACKS:
        found.append(f"track {metadata.track!r} is not one of {', '.join(TRACKS)}")
    return found


def _coverage(metadata: SubmissionMetadata, results: list[EpisodeResult], all_scenes: list[Scene]) -> list[Rejection]:
    """Exactly the split's scene set, or exactly what the recorded filters of a partial run select."""
    filters = metadata.filters
    if metadata.partial != bool(filters):
        return [Rejection("*", "partial is set without filters, or filters without partial")]
    try:
        expected = select_scenes(all_scenes, families=tuple(f for f in filters.get("families", "").split(",") if f),
                                 indices=tuple(int(i) for i in filters.get("scenes", "").split(",") if i),
                                 episodes=int(filters["episodes"]) if "episodes" in filters else None)
    except (InvalidInputError, ValueError) as exc:
        return [Rejection("*", f"the recorded filters do not select scenes of this split ({exc})")]
    want, have = [s.scene_id for s in expected], {r.scene_id for r in results}
    missing = [i for i in want if i not in have]
    if missing:
        return [Rejection("*", f"{len(missing)} of the {len(want)} episodes the run must cover are missing "
                               f"(first: {missing[0]})")]
    extra = sorted(have - set(want))
    return [Rejection(i, "not an episode the run's recorded filters select") for i in extra]


def _static_checks(metadata: SubmissionMetadata, results: list[EpisodeResult], scenes: dict[str, Scene],
                   actions: dict[str, list[ActionLogEntry]], key: str = "") -> list[Rejection]:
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
        elif r.seed != episode_seed(metadata.seed, scene.index, key):
            rejected.append(Rejection(r.scene_id, "seed is not the evaluation seed of this episode"))
        elif r.code not in ENDED_BY_AGENT and not actions.get(r.scene_id) and r.primitives:
            rejected.append(Rejection(r.scene_id, "no action log"))
        seen.add(r.scene_id)
    return rejected


def verify(submission_dir: Path, root: Path, *, workers: int = 1, executor: str = "local",
           address: str | None = None, sign_key: Path | None = None) -> Verification:
    """Validate and replay a submission against the dataset at ``root``; writes ``verification.json`` (and,
    with the organiser's ``sign_key``, a signed ``signature.json`` when the replay reproduced everything)."""
    import mujoco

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
    all_scenes = load_episodes(root, meta.split, images=False)
    scenes = {s.scene_id: s for s in all_scenes}
    key = noise_key(root, meta.split)
    report = Verification(len(submission.results), submission.results_sha256,
                          _coverage(meta, submission.results, all_scenes)
                          + _static_checks(meta, submission.results, scenes, actions, key),
                          off_protocol=protocol_deviations(meta))
    if meta.mujoco_version and meta.mujoco_version != mujoco.__version__:
        report.notes.append(f"evaluated on MuJoCo {meta.mujoco_version}, replayed on MuJoCo {mujoco.__version__}: "
                            "state digests can differ between versions")
    bad = {r.scene_id for r in report.rejected}
    todo = [(scenes[r.scene_id], r, sorted(actions.get(r.scene_id, []), key=lambda e: e.step))
            for r in submission.results if r.scene_id not in bad and r.scene_id in scenes]
    costs = oracle_costs(root, meta.split)
    tasks = [ReplayTask(meta, todo[k : k + REPLAY_CHUNK], {s.scene_id: costs[s.scene_id] for s, _, _ in
                                                             todo[k : k + REPLAY_CHUNK] if s.scene_id in costs})
             for k in range(0, len(todo), REPLAY_CHUNK)]
    claimed = {r.scene_id: r for r in submission.results}
    with make_executor(executor, workers, address=address) as pool:
        for chunk in pool.map_unordered(replay_chunk, tasks):
            for scene_id, replayed in chunk:
                diffs = [f for f in COMPARED if getattr(replayed, f) != getattr(claimed[scene_id], f)]
                if diffs:
                    shown = ", ".join(f"{f} {getattr(claimed[scene_id], f)!r} ≠ replay {getattr(replayed, f)!r}"
                                      for f in diffs[:2])
                    version = f" ({report.notes[0].split(':')[0]})" if report.notes else ""
                    report.rejected.append(Rejection(scene_id, f"claimed result differs from the replay: {shown}{version}"))
    report.rejected.sort(key=lambda r: r.scene_id)
    payload = {"ok": report.ok, "results_sha256": report.results_sha256, "episodes": report.episodes,
               "rejected": [{"scene_id": r.scene_id, "reason": r.reason} for r in report.rejected],
               "off_protocol": report.off_protocol, "notes": report.notes, "partial": meta.partial,
               "grants": meta.grants, "shopvrb2_version": __version__, "mujoco_version": mujoco.__version__}
    atomic_write_text(submission.folder / VERIFICATION, json.dumps(payload, indent=2) + "\n")
    if sign_key is not None and report.ok:
        sign_submission(submission.folder, load_private_key(sign_key), kind="replayed",
                        extra={"verification": {k: payload[k] for k in ("ok", "off_protocol", "notes", "mujoco_version")}})
    return report
