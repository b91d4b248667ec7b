"""``shopvrb2 replay``: one episode of a submission back on screen, frame by frame, and its refusals."""

from __future__ import annotations

import importlib.util
import shutil
import subprocess
import sys
from pathlib import Path

import pyarrow.parquet as pq
import pytest
from PIL import Image

from shopvrb2.evaluator.evaluate import EvaluationConfig, evaluate
from shopvrb2.evaluator.replay import replay

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "state_agent.py"


@pytest.fixture(scope="module")
def submission(small_dataset, tmp_path_factory):
    out = tmp_path_factory.mktemp("replay") / "state_agent"
    return evaluate(EvaluationConfig(agent=str(EXAMPLE), root=str(small_dataset), split="train", episodes=2,
                                     isolation="inline"), out, workers=0)


def test_a_keyframe_gif_has_one_frame_per_keyframe_and_reproduces_the_episode(small_dataset, submission, tmp_path):
    recorded = submission.results[0]
    clip = replay(submission.out, small_dataset, recorded.scene_id, tmp_path / "clip.gif", keyframes=True)
    assert clip.reproduced and clip.replayed.code == recorded.code
    with Image.open(clip.path) as gif:
        assert gif.n_frames == clip.frames == recorded.primitives + 1


@pytest.mark.skipif(importlib.util.find_spec("imageio_ffmpeg") is None, reason="needs shopvrb2[video]")
def test_an_mp4_has_one_frame_per_control_step(small_dataset, submission, tmp_path):
    import imageio.v2 as imageio

    recorded = submission.results[1]
    clip = replay(submission.out, small_dataset, recorded.scene_id, tmp_path / "clip.mp4")
    assert clip.reproduced
    reader = imageio.get_reader(clip.path)
    frames = reader.count_frames()
    assert frames == clip.frames > 10 * (recorded.primitives + 1)  # many control steps per primitive
    assert reader.get_meta_data()["fps"] == 20 and reader.get_data(frames // 2).shape == (240, 320, 3)


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "shopvrb2.cli", "replay", *map(str, args)], capture_output=True,
                          text=True, timeout=300)


def test_replay_refuses_a_private_split_without_private_and_a_foreign_dataset(small_dataset, tmp_path):
    out = tmp_path / "test-split"
    evaluate(EvaluationConfig(agent="random", root=str(small_dataset), split="test", max_primitives=2,
                              isolation="inline"), out, workers=0)
    scene_id = pq.read_table(out / "results.parquet")["scene_id"][0].as_py()
    public = tmp_path / "public"
    shutil.copytree(small_dataset, public, ignore=shutil.ignore_patterns("private"))
    done = _cli(out, "--data", public, "--scene", scene_id, "--out", tmp_path / "x.gif")
    assert done.returncode == 2 and "private split: replay needs its private/ folder" in done.stderr, done.stderr
    assert not (tmp_path / "x.gif").exists()
    done = _cli(out, "--data", small_dataset, "--scene", scene_id, "--out", tmp_path / "x.gif", "--keyframes")
    assert done.returncode == 0 and (tmp_path / "x.gif").exists(), done.stderr  # where private/ is, it replays
    (public / "manifest.json").write_text((public / "manifest.json").read_text() + " ")  # another fingerprint
    done = _cli(out, "--data", public, "--scene", scene_id, "--out", tmp_path / "y.gif")
    assert done.returncode == 2 and "evaluated on another dataset" in done.stderr
    done = _cli(out, "--data", small_dataset, "--scene", scene_id + "x", "--out", tmp_path / "y.gif")
    assert done.returncode == 2 and f"Did you mean {scene_id!r}" in done.stderr
