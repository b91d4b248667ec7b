"""The generation job: byte-identical output for any worker count, resume after SIGKILL, split plan."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from shopvrb2.generators.config import GenerateConfig
from shopvrb2.generators.pipeline import generate, plan, split_counts
from shopvrb2.io.manifest import read_manifest


def _files(root: Path) -> dict[str, bytes]:
    return {p.relative_to(root).as_posix(): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def test_split_counts_follow_the_ratios():
    assert split_counts(12000, (10, 1, 1)) == {"train": 10000, "val": 1000, "test": 1000}
    assert split_counts(30, (0, 0, 1)) == {"train": 0, "val": 0, "test": 30}
    assert sum(split_counts(13, (10, 1, 1)).values()) == 13


def test_plan_covers_every_index_once(tmp_path):
    tasks = plan(GenerateConfig(scenes=23, shard_size=4), tmp_path)
    indices = [i for t in tasks for i in range(t.start, t.stop)]
    assert indices == list(range(23))
    assert {t.path.name for t in tasks} >= {"train-00000-of-00005.parquet", "val-00000-of-00001.parquet"}


def test_two_workers_write_the_same_bytes_as_one_inline_run(small_dataset, small_config, tmp_path):
    out = tmp_path / "parallel"
    generate(small_config, out, workers=2)
    assert _files(out) == _files(small_dataset)


def test_rerunning_a_finished_job_does_nothing(small_dataset, small_config):
    before = _files(small_dataset)
    summary = generate(small_config, small_dataset, workers=0)
    assert summary.made == 0 and summary.skipped == small_config.scenes
    assert _files(small_dataset) == before


def test_a_killed_job_resumes_without_redoing_or_corrupting_shards(tmp_path):
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "shopvrb2.cli", "generate", "--scenes", "10", "--shard-size", "2", "--seed", "5",
           "--workers", "1", "--no-sequences", "--out", str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.time() + 240
    while time.time() < deadline and len(list((out / "data").glob("*.parquet")) if (out / "data").exists() else []) < 2:
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGKILL)  # the CLI and its worker, mid-job
    proc.wait()
    survivors = {p.name: p.stat().st_mtime_ns for p in (out / "data").glob("*.parquet")}
    assert 2 <= len(survivors) < 5 and not (out / "manifest.json").exists()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    for name, mtime in survivors.items():
        assert (out / "data" / name).stat().st_mtime_ns == mtime, f"{name} was regenerated"
    reference = tmp_path / "reference"
    generate(GenerateConfig(scenes=10, shard_size=2, seed=5, sequences=False), reference, workers=0)
    assert _files(out) == _files(reference)
    assert not list((out / "data").glob(".*"))  # no temp files left behind


def test_manifest_records_settings_counts_and_hashes(small_dataset, small_config):
    manifest = read_manifest(small_dataset)
    assert manifest.seed == small_config.seed and manifest.counts == {"train": 10, "val": 1, "test": 1}
    assert manifest.settings == small_config.recorded()
    assert len(manifest.shards) == 5 and all(len(s.sha256) == 64 for s in manifest.shards)


def test_each_split_has_an_equal_share_of_the_families(small_scenes):
    from shopvrb2.generators.templates import builtin_templates

    train = [s for s in small_scenes if s.split == "train"]
    assert sorted(s.family for s in train) == sorted(t.family for t in builtin_templates())
    public = [s for s in small_scenes if not s.ground_truth_withheld]
    assert all(s.instruction and s.template_id.startswith(s.family + "#") for s in public)
    assert all(s.instruction and not s.family and not s.template_id for s in small_scenes if s.ground_truth_withheld)


def test_the_test_split_withholds_its_ground_truth_in_a_private_file(small_dataset, small_scenes):
    from shopvrb2.io.dataset import load_ground_truth, with_ground_truth
    from shopvrb2.programs import execute, graph_from_scene

    test = [s for s in small_scenes if s.split == "test"]
    assert test and all(s.ground_truth_withheld and not s.program and not s.target and not s.family for s in test)
    assert all(o.weight_g is None and o.stiffness is None and o.fill is None for s in test for o in s.objects), \
        "a container's hidden fill gives its weight away"
    truth = load_ground_truth(small_dataset, "test")
    for scene in test:
        gt = truth[scene.scene_id]
        restored = with_ground_truth(scene, gt).objects
        assert [(o.weight_g, o.stiffness, o.fill) for o in restored] == [(h.weight_g, h.stiffness, h.fill) for h in gt.hidden]
        replay = execute(gt.program, graph_from_scene(with_ground_truth(scene, gt)))
        assert replay.nodes == gt.program and (replay.goal, replay.target, replay.answer) == (gt.goal, gt.target, gt.answer)
    train = [s for s in small_scenes if s.split == "train"]
    assert all(s.program and not s.ground_truth_withheld for s in train)
    assert read_manifest(small_dataset).private_shards


def test_splits_are_disjoint(small_scenes):
    by_split = {}
    for s in small_scenes:
        by_split.setdefault(s.split, set()).add(s.index)
    assert sum(len(v) for v in by_split.values()) == len({s.index for s in small_scenes}) == len(small_scenes)
    assert len({s.scene_id for s in small_scenes}) == len(small_scenes)
