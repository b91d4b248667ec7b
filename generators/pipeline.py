"""The generation job: split plan → shard tasks → workers → atomic shards → manifest and dataset card.

Resumable: a shard is written whole (temp file + rename) and skipped on a rerun of the same command, so a
killed job loses at most the shards in flight. The folder's job file pins the settings; a rerun with other
settings is refused instead of mixing two datasets.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

import shopvrb2
from shopvrb2.errors import InvalidInputError
from shopvrb2.generators.config import SPLITS, GenerateConfig, SceneSettings
from shopvrb2.generators.levels import level_entries, level_of, policy_for, resolve_levels, reword
from shopvrb2.generators.secret import derive_key, derive_seed, secret_id
from shopvrb2.generators.templates import resolve_families
from shopvrb2.io.layout import (
    CHALLENGE_KEYS_PATH,
    DATA_DIR,
    PRIVATE_DIR,
    atomic_write_text,
    claim_output,
    private_scenes_path,
    sequence_path,
    shard_path,
)
from shopvrb2.io.manifest import Manifest, ShardEntry, finish_dataset
from shopvrb2.io.shards import sha256_file, write_shard
from shopvrb2.parallel import make_executor
from shopvrb2.records import GroundTruth, HiddenProperties, Keyframe, Scene


@dataclass(frozen=True)
class ShardTask:
    """One unit of work: scenes ``start``..``stop`` (global indices) of one split, written to ``path``."""

    config: GenerateConfig
    split: str
    index: int
    count: int
    start: int
    stop: int
    split_start: int  # first global index of the split: families cycle from there
    path: Path  # the public shard (a challenge split's scenes: under private/)
    scene_seed: int = 0  # what the scenes are drawn from: the dataset seed, or a challenge split's secret seed
    demo_seed: int = 0  # what the demonstrations' sensor noise is drawn from

    @property
    def kind(self) -> str:
        return self.config.split_kind(self.split)

    @property
    def private_path(self) -> Path | None:
        """Where the withheld ground truth of this shard goes (None for public splits)."""
        if self.kind != "reproducible":
            return None
        return self.path.parent.parent / shard_path(Path(), self.split, self.index, self.count, private=True)

    @property
    def sequence_path(self) -> Path | None:
        """Where the demonstrations of this shard go (None without sequences)."""
        if not self.config.sequences:
            return None
        private = self.kind != "public"
        return sequence_path(self.path.parent.parent, self.split, self.index, self.count, private=private)


@dataclass(frozen=True)
class ShardResult:
    task: ShardTask
    seconds: float
    attempts: list[int]
    outcomes: list[str] = field(default_factory=list)  # demonstration outcome per scene


@dataclass
class GenerationSummary:
    """What a job did: counts per split, scenes made now vs found done, time and re-sampling rate."""

    out: Path
    counts: dict[str, int]
    made: int = 0
    skipped: int = 0
    seconds: float = 0.0
    attempts: list[int] = field(default_factory=list)
    outcomes: list[str] = field(default_factory=list)  # demonstrations made by this run

    @property
    def demonstration_success(self) -> float:
        ok = sum(o in ("correct_answer", "task_success") for o in self.outcomes)
        return ok / len(self.outcomes) if self.outcomes else 0.0

    @property
    def scenes_per_second(self) -> float:
        return self.made / self.seconds if self.seconds > 0 else 0.0

    @property
    def resampled_fraction(self) -> float:
        return sum(a > 1 for a in self.attempts) / len(self.attempts) if self.attempts else 0.0


def split_counts(total: int, ratios: tuple[float, float, float]) -> dict[str, int]:
    """Scenes per split by the largest-remainder rule (12000 at 10:1:1 → 10000 / 1000 / 1000)."""
    exact = [total * r / sum(ratios) for r in ratios]
    counts = [math.floor(x) for x in exact]
    for i in sorted(range(3), key=lambda i: exact[i] - counts[i], reverse=True)[: total - sum(counts)]:
        counts[i] += 1
    return dict(zip(SPLITS, counts, strict=True))


def all_counts(config: GenerateConfig) -> dict[str, int]:
    """Scenes per split: the i.i.d. splits by ratio, then ``level_episodes`` per family for each level (a
    compositions level: per composition of the generated families)."""
    families = resolve_families(config.families, config.scene.weight_profile)
    return {**split_counts(config.scenes, config.split_ratios),
            **{level.name: config.level_episodes * len(level.templates(families))
               for level in resolve_levels(",".join(config.levels))}}


def plan(config: GenerateConfig, out: Path, secret: bytes | None = None) -> list[ShardTask]:
    """Shard tasks in index order: train scenes first, then val, then test (with ``test_first``: test, then
    train, then val), then the level splits. A challenge split draws from seeds derived from ``secret``, and
    its scene rows go under private/."""
    if config.secret_id and (secret is None or secret_id(secret) != config.secret_id):
        raise InvalidInputError("this job's challenge splits need the organiser's secret (--secret FILE) it was started with")
    tasks, start = [], 0
    counts = all_counts(config)
    order = ("test", "train", "val", *config.levels) if config.test_first else tuple(counts)
    for split, n in ((s, counts[s]) for s in order):
        count = math.ceil(n / config.shard_size)
        challenge = config.split_kind(split) == "challenge"
        scene_seed = derive_seed(secret, config.dataset, split, "scenes") if challenge else config.seed
        demo_seed = derive_seed(secret, config.dataset, split, "demonstrations") if challenge else config.seed
        for i in range(count):
            lo = start + i * config.shard_size
            hi = min(lo + config.shard_size, start + n)
            path = private_scenes_path(out, split, i, count) if challenge else shard_path(out, split, i, count)
            tasks.append(ShardTask(config, split, i, count, lo, hi, start, path, scene_seed, demo_seed))
        start += n
    return tasks


def _shard_done(task: ShardTask) -> bool:
    if not task.path.exists():
        return False
    try:
        return pq.read_metadata(task.path).num_rows == task.stop - task.start
    except Exception:  # a torn or foreign file: regenerate it (the rewrite is atomic)
        return False


@lru_cache(maxsize=4)
def _generator(dataset: str, settings: SceneSettings):
    from shopvrb2.generators.scenes import SceneGenerator

    return SceneGenerator(dataset, settings)


@lru_cache(maxsize=4)
def _demonstrator(dataset: str, settings: SceneSettings, keyframe_size: tuple[int, int], rgb_format: str,
                  jpeg_quality: int):
    from shopvrb2.generators.demonstrations import KeyframeCamera
    from shopvrb2.sim.simulation import Simulation

    sim = Simulation(_generator(dataset, settings).world)
    return sim, KeyframeCamera(sim, *keyframe_size, png_compression=settings.png_compression, rgb_format=rgb_format,
                               jpeg_quality=jpeg_quality)


def episode_seed(dataset_seed: int, index: int) -> int:
    """The seed of scene ``index``'s demonstration (sensor noise): independent of workers and shards."""
    return int(np.random.SeedSequence([dataset_seed, index, 0xDE30]).generate_state(1)[0])


def _write_demonstrations(task: ShardTask, scenes: list[Scene]) -> list[str]:
    from shopvrb2.generators.demonstrations import demonstrate

    config = task.config
    sim, camera = _demonstrator(_object_set(task), _settings(task), config.keyframe_size, config.keyframe_format,
                                config.keyframe_jpeg_quality)
    demos = [demonstrate(sim, s, episode_seed(task.demo_seed, s.index), camera) for s in scenes]
    write_shard(task.sequence_path, [k for d in demos for k in d.keyframes], Keyframe)
    return [d.outcome for d in demos]


def make_shard(task: ShardTask) -> ShardResult:
    """Generate and write one shard (runs in a worker; the world and renderer are reused per process).

    Write order: demonstrations, private ground truth, then the public shard, so a public shard on disk
    implies the rest of its files.
    """
    t0 = time.perf_counter()
    generator = _generator(_object_set(task), _settings(task))
    levels = resolve_levels(",".join(task.config.levels))
    level = level_of(task.split, levels)
    templates = resolve_families(task.config.families, task.config.scene.weight_profile)
    templates = level.templates(templates) if level is not None else templates
    policy = policy_for(task.split, levels)
    scenes = [generator.make(i, task.scene_seed, task.split, templates[(i - task.split_start) % len(templates)], policy)
              for i in range(task.start, task.stop)]
    if level is not None and level.kind == "phrasings":
        scenes = [reword(s, task.scene_seed) for s in scenes]
    outcomes = _write_demonstrations(task, scenes) if task.sequence_path is not None else []
    if task.private_path is not None:  # written first: a public shard on disk implies its private one
        write_shard(task.private_path, [ground_truth_of(s) for s in scenes], GroundTruth)
        scenes = [withhold(s) for s in scenes]
    write_shard(task.path, scenes)
    return ShardResult(task, time.perf_counter() - t0, [s.attempts for s in scenes], outcomes)


def _settings(task: ShardTask) -> SceneSettings:
    """The scene settings of a task's split (a level may change them, e.g. more objects)."""
    level = level_of(task.split, resolve_levels(",".join(task.config.levels)))
    return level.settings(task.config.scene) if level is not None else task.config.scene


def _object_set(task: ShardTask) -> str:
    """The object set a task's scenes draw from (the held-out instance level has its own)."""
    level = level_of(task.split, resolve_levels(",".join(task.config.levels)))
    return level.object_set if level is not None and level.object_set else task.config.dataset


def ground_truth_of(scene: Scene) -> GroundTruth:
    return GroundTruth(scene_id=scene.scene_id, family=scene.family, template_id=scene.template_id,
                       program=scene.program, answer=scene.answer, goal=scene.goal, target=scene.target,
                       hidden=[HiddenProperties(index=o.index, weight_g=o.weight_g, stiffness=o.stiffness, fill=o.fill)
                               for o in scene.objects])


def withhold(scene: Scene) -> Scene:
    """The public copy of a scene of a private split: no task ground truth, family, template or hidden property."""
    objects = [o.model_copy(update={"weight_g": None, "stiffness": None, "fill": None}) for o in scene.objects]
    return scene.model_copy(update={"objects": objects, "family": "", "template_id": "", "program": [], "answer": [],
                                    "goal": "", "target": [], "ground_truth_withheld": True})


def generate(config: GenerateConfig, out: Path, *, workers: int = 1, executor: str = "local",
             on_start: Callable[[int, int], None] | None = None,
             on_shard: Callable[[ShardResult], None] | None = None, secret: bytes | None = None) -> GenerationSummary:
    """Run (or resume) a generation job into ``out``.

    Args:
        config: what to generate; it fixes the output bytes.
        out: dataset folder (created; must be empty, absent, or this job's folder).
        workers: parallel workers (0 = inline); does not change the output.
        executor: registered executor name.
        on_start: called with (scenes to make, scenes already done) before work starts.
        on_shard: called after every finished shard (progress bars).
        secret: the organiser's secret (with ``config.secret_id`` set): private splits become challenge splits.
    """
    out = Path(out)
    tasks = plan(config, out, secret)
    claim_output(out, config.recorded())
    for stale in [*(out / DATA_DIR).glob(".*.tmp"), *(out / PRIVATE_DIR).glob(".*.tmp"), *(out / "sequences").glob(".*.tmp")]:
        stale.unlink()  # a temp file left by a killed worker
    todo = [t for t in tasks if not _shard_done(t)]
    summary = GenerationSummary(out, all_counts(config))
    summary.skipped = sum(t.stop - t.start for t in tasks) - sum(t.stop - t.start for t in todo)
    if on_start:
        on_start(sum(t.stop - t.start for t in todo), summary.skipped)
    t0 = time.perf_counter()
    with make_executor(executor, min(workers, len(todo))) as pool:
        for result in pool.map_unordered(make_shard, todo):
            summary.made += result.task.stop - result.task.start
            summary.attempts += result.attempts
            summary.outcomes += result.outcomes
            if on_shard:
                on_shard(result)
    summary.seconds = time.perf_counter() - t0
    _finish(out, config, tasks, secret)
    return summary


def _finish(out: Path, config: GenerateConfig, tasks: list[ShardTask], secret: bytes | None) -> None:
    def entry(t: ShardTask, path: Path) -> ShardEntry:
        return ShardEntry(path=path.relative_to(out).as_posix(), split=t.split, rows=t.stop - t.start,
                          first_index=t.start, sha256=sha256_file(path))

    manifest = Manifest(shopvrb2_version=shopvrb2.__version__, dataset=config.dataset, seed=config.seed,
                        weight_profile=config.scene.weight_profile, settings=config.recorded(),
                        counts=all_counts(config), levels=level_entries(config),
                        shards=[entry(t, t.path) for t in tasks if t.kind != "challenge"],
                        sequence_shards=[entry(t, t.sequence_path) for t in tasks if t.sequence_path is not None],
                        private_shards=[entry(t, t.private_path) for t in tasks if t.private_path is not None],
                        private_scene_shards=[entry(t, t.path) for t in tasks if t.kind == "challenge"],
                        split_kinds={split: config.split_kind(split) for split in config.split_names})
    challenge = [split for split in config.split_names if config.split_kind(split) == "challenge"]
    if challenge:
        keys = {split: derive_key(secret, config.dataset, split, "evaluation") for split in challenge}
        atomic_write_text(out / CHALLENGE_KEYS_PATH, json.dumps(keys, indent=2, sort_keys=True) + "\n")
    finish_dataset(out, manifest)
