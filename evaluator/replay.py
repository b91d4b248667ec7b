"""``shopvrb2 replay``: watch one episode of a submission. Its logged actions are replayed in the
deterministic simulator from the scene's initial state (as ``shopvrb2 verify`` does) and the scene camera
renders one frame per 20 Hz control step, or one per keyframe, into an MP4 (imageio-ffmpeg) or a GIF
(Pillow). The replay needs the scene's task ground truth to end the episode the way the evaluator did, so
on a private split it runs only where the dataset's ``private/`` folder is (the evaluation host).
"""

from __future__ import annotations

import io
import os
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from shopvrb2.errors import DatasetFileError, InvalidInputError
from shopvrb2.evaluator.disturb import disturbance_for
from shopvrb2.evaluator.evaluate import worker_simulation
from shopvrb2.evaluator.runner import Budgets, run_episode
from shopvrb2.evaluator.submission import read_actions, read_submission
from shopvrb2.evaluator.verify import ScriptedAgent
from shopvrb2.generators.demonstrations import KeyframeCamera
from shopvrb2.io.dataset import load_episodes
from shopvrb2.io.layout import atomic_write_bytes
from shopvrb2.io.shards import sha256_file
from shopvrb2.records import EpisodeResult
from shopvrb2.registry import did_you_mean
from shopvrb2.sim.robot import CONTROL_HZ

FORMATS = (".mp4", ".gif")
KEYFRAME_SECONDS = 0.6  # how long a keyframe stays on screen in a keyframe clip


@dataclass(frozen=True)
class Clip:
    """What ``replay`` wrote: the clip, its frames, and whether the replay reproduced the recorded episode."""

    path: Path
    scene_id: str
    frames: int
    recorded: EpisodeResult
    replayed: EpisodeResult

    @property
    def reproduced(self) -> bool:
        return self.replayed.digest == self.recorded.digest and self.replayed.code == self.recorded.code


def replay(results: Path, data: Path, scene_id: str, out: Path, *, keyframes: bool = False, fps: int | None = None,
           size: tuple[int, int] = (320, 240), on_frame: Callable[[], None] | None = None) -> Clip:
    """Replay episode ``scene_id`` of the submission folder ``results`` on the dataset ``data`` into ``out``
    (``.mp4`` or ``.gif``): one frame per control step (``keyframes=True``: per keyframe), ``fps`` frames per
    second of video (default: real time for steps, 0.6 s per keyframe)."""
    out = Path(out)
    if out.suffix.lower() not in FORMATS:
        raise InvalidInputError(f"--out {out}: write a .mp4 or a .gif clip")
    submission = read_submission(results)
    meta = submission.metadata
    if sha256_file(Path(data) / "manifest.json") != meta.dataset_fingerprint:
        raise InvalidInputError(f"{results} was evaluated on another dataset ({meta.dataset}, split {meta.split}) "
                                f"than {data}; pass that dataset's folder with --data")
    recorded = {r.scene_id: r for r in submission.results}
    if scene_id not in recorded:
        raise InvalidInputError(f"scene {scene_id!r} is not in {results}.{did_you_mean(scene_id, recorded)} "
                                f"It has {len(recorded)} episodes, e.g. {next(iter(recorded), 'none')}")
    scene = _scene(Path(data), meta.split, scene_id)
    claimed = recorded[scene_id]
    entries = [e for e in read_actions(results) if e.scene_id == scene_id]
    per_step = not keyframes and not meta.disturb  # a disturbance may own the robot's step hook
    writer = _Writer(out, fps or (CONTROL_HZ if per_step else round(1 / KEYFRAME_SECONDS, 3)))
    sim = worker_simulation(scene.dataset)
    camera = KeyframeCamera(sim, *size)

    def frame() -> None:
        writer.add(camera.rgb())
        if on_frame is not None:
            on_frame()

    def keyframe() -> None:
        frame()
        if per_step:
            sim.robot.step_hook = frame  # (re)installed at every keyframe: a reset clears it

    try:
        disturbance = disturbance_for(scene.index, claimed.seed) if meta.disturb else None
        replayed, _ = run_episode(sim, scene, ScriptedAgent(entries, claimed), track=meta.track, seed=claimed.seed,
                                  budgets=Budgets(max_primitives=meta.max_primitives), disturbance=disturbance,
                                  on_keyframe=keyframe)
        sim.robot.step_hook = None
        writer.close()
    finally:
        camera.close()
        writer.discard()
    return Clip(out, scene_id, writer.frames, claimed, replayed)


def _scene(root: Path, split: str, scene_id: str):
    try:
        scenes = load_episodes(root, split, images=False)
    except DatasetFileError:
        if not (root / "private").is_dir():
            raise InvalidInputError(f"{split!r} of {root} is a private split: replay needs its private/ folder "
                                    "(the evaluation host has it)") from None
        raise
    return next(s for s in scenes if s.scene_id == scene_id)


class _Writer:
    """Frames to a clip, written atomically on :meth:`close`: MP4 streamed through imageio-ffmpeg, GIF
    gathered and saved by Pillow."""

    def __init__(self, out: Path, fps: float) -> None:
        self.out, self.fps, self.frames = out, fps, 0
        self._images: list = []
        self._temp: Path | None = None
        self._video = None
        if out.suffix.lower() == ".mp4":
            try:
                import imageio.v2 as imageio
            except ImportError:
                raise InvalidInputError("an .mp4 clip needs imageio-ffmpeg: pip install 'shopvrb2[video]', or "
                                        "write a .gif") from None
            out.parent.mkdir(parents=True, exist_ok=True)
            handle, name = tempfile.mkstemp(suffix=".mp4", prefix=f".{out.stem}-", dir=out.parent)
            os.close(handle)
            self._temp = Path(name)
            self._video = imageio.get_writer(self._temp, fps=fps, codec="libx264", quality=7, macro_block_size=8,
                                             ffmpeg_log_level="error")

    def add(self, rgb: np.ndarray) -> None:
        self.frames += 1
        if self._video is not None:
            self._video.append_data(rgb)
        else:
            from PIL import Image

            self._images.append(Image.fromarray(rgb).quantize(colors=255))

    def close(self) -> None:
        if self._video is not None:
            self._video.close()
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(self._temp, 0o666 & ~umask)  # mkstemp makes it private
            os.replace(self._temp, self.out)
            self._temp = None
            return
        buffer = io.BytesIO()
        self._images[0].save(buffer, format="GIF", save_all=True, append_images=self._images[1:],
                             duration=round(1000 / self.fps), loop=0)
        atomic_write_bytes(self.out, buffer.getvalue())

    def discard(self) -> None:
        """Remove a half-written MP4 (after a failure; nothing to do once closed)."""
        if self._temp is not None:
            if self._video is not None:
                self._video.close()
            self._temp.unlink(missing_ok=True)
