"""Ground-truth demonstrations: the oracle runs each episode closed-loop in the simulator, re-planning at
every keyframe, and every keyframe (action, result, robot state, scene graph, images) becomes a row.

The loop is MuBlE's (reference §11) with our primitives: execute the program on the scene graph known so
far (hidden properties only once measured); an answer ends a query; a sub-goal or goal asks the oracle for
the next primitive, which runs to its own end; the keyframe is observed; repeat. Episodes are seeded from
(dataset seed, scene index), so a demonstration is byte-identical whatever the worker count.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field

import mujoco
import numpy as np

from shopvrb2.generators import oracle
from shopvrb2.generators.scenes import depth_millimetres, encode_jpeg, encode_png, encode_rle
from shopvrb2.programs import Status, execute
from shopvrb2.records import Action, EncodedImage, Keyframe, PrimitiveResult, Scene
from shopvrb2.render import SceneRenderer
from shopvrb2.sim.checks import answer_correct, answer_quantity, goal_achieved
from shopvrb2.sim.primitives import execute as run_primitive
from shopvrb2.sim.simulation import Simulation

MAX_PRIMITIVES = 60
START = Action(primitive="START")


@dataclass
class Demonstration:
    """One oracle episode: how it ended, its keyframes, and what it cost."""

    scene_id: str
    family: str
    outcome: str  # correct_answer, incorrect_answer, task_success, task_failure, execution_error, ...
    reason: str = ""
    keyframes: list[Keyframe] = field(default_factory=list)
    answer: list[float] = field(default_factory=list)
    sim_seconds: float = 0.0
    physics_steps: int = 0
    digest: str = ""  # sha256 over the keyframe states

    @property
    def success(self) -> bool:
        return self.outcome in ("correct_answer", "task_success")

    @property
    def primitives(self) -> int:
        return max(0, len(self.keyframes) - 1)


class KeyframeCamera:
    """Renders keyframe observations: RGB (PNG, or JPEG with ``rgb_format="jpeg"``), depth (16-bit PNG) and
    instance masks (COCO RLE)."""

    def __init__(self, sim: Simulation, width: int, height: int, png_compression: int = 1,
                 rgb_format: str = "png", jpeg_quality: int = 95) -> None:
        if rgb_format not in ("png", "jpeg"):
            raise ValueError(f"unknown keyframe RGB format {rgb_format!r}: use 'png' or 'jpeg'")
        self.sim, self.compression, self.rgb_format, self.jpeg_quality = sim, png_compression, rgb_format, jpeg_quality
        self.renderer = SceneRenderer(sim.pool, width, height)

    def rgb(self) -> np.ndarray:
        """The current state's RGB image."""
        return self.renderer.rgb_depth(self.sim.render_data())[0]

    def frames(self, data: mujoco.MjData | None = None) -> tuple[bytes, bytes]:
        """Encoded RGB and depth (16-bit PNG, millimetres) of the current state (or of the mirrored ``data``)."""
        rgb, depth = self.renderer.rgb_depth(self.sim.render_data() if data is None else data)
        rgb_bytes = encode_jpeg(rgb, self.jpeg_quality) if self.rgb_format == "jpeg" else encode_png(rgb, self.compression)
        return rgb_bytes, encode_png(depth_millimetres(depth), self.compression)

    def observe(self, scene_id: str, step: int):
        sim = self.sim
        data = sim.render_data()  # mirrored once for both passes
        rgb, depth = self.frames(data)
        name = f"{scene_id}_{step:03d}"
        suffix = "jpg" if self.rgb_format == "jpeg" else "png"
        geoms = self.renderer.geom_ids(data)
        instance = self.renderer.instances_of(geoms)
        world = self.renderer.world
        return (EncodedImage(bytes=rgb, path=f"{name}.{suffix}"), EncodedImage(bytes=depth, path=f"{name}_depth.png"),
                [encode_rle(instance == slot) for slot in sim.render_slots],
                encode_rle(np.isin(geoms, world.table_geoms)), encode_rle(np.isin(geoms, world.robot_geoms)))

    def close(self) -> None:
        self.renderer.close()


_NO_IMAGE = EncodedImage(bytes=b"", path="")


def _keyframe(sim: Simulation, scene: Scene, step: int, action: Action, result: PrimitiveResult,
              camera: KeyframeCamera | None) -> Keyframe:
    image, depth, masks, table, robot = (camera.observe(scene.scene_id, step) if camera
                                         else (_NO_IMAGE, _NO_IMAGE, [], None, None))
    return Keyframe(scene_id=scene.scene_id, step=step, action=action, result=result, robot=sim.robot_state(),
                    objects=sim.object_states(), image=image, depth=depth, masks=masks, table_mask=table,
                    robot_mask=robot, sim_time=round(sim.sim_time, 4))


def _goal_outcome(sim: Simulation, scene: Scene, result) -> str:
    """How an action episode ends when the oracle is done, as the evaluator judges it: the ground-truth goal
    checked (the oracle's own target is another object where a reading misled it), and a composed task's
    answer."""
    if result.status != Status.GOAL or not goal_achieved(sim, scene.goal, list(scene.target)):
        return "task_failure"
    if scene.answer and not answer_correct(result.answer, scene.answer, answer_quantity(scene.program)):
        return "incorrect_answer"
    return "task_success"


def demonstrate(sim: Simulation, scene: Scene, seed: int, camera: KeyframeCamera | None = None,
                max_primitives: int = MAX_PRIMITIVES) -> Demonstration:
    """Run the oracle on ``scene`` (which must carry its ground-truth program) from its initial state."""
    sim.reset(scene, seed)
    digest = hashlib.sha256()
    demo = Demonstration(scene.scene_id, scene.family, "timeout")
    keyframe = _keyframe(sim, scene, 0, START, PrimitiveResult(success=True), camera)
    demo.keyframes.append(keyframe)
    digest.update(sim.state_digest())
    last_plans: list[str] = []
    for step in range(1, max_primitives + 1):
        result = execute(scene.program, oracle.known_graph(scene, sim.measured))
        if result.status == Status.FAILURE:
            demo.outcome, demo.reason = "program_failure", result.reason
            break
        if result.status == Status.ANSWER:
            demo.answer = list(result.answer)
            demo.outcome = "correct_answer" if answer_correct(result.answer, scene.answer, answer_quantity(scene.program)) else "incorrect_answer"
            break
        action = oracle.next_action(sim, result)
        if action is None:
            demo.outcome = _goal_outcome(sim, scene, result)
            break
        plan = f"{action}|{sim.held_object()}"
        if last_plans.count(plan) >= 2:
            demo.outcome, demo.reason = "loop_detected", str(action)
            break
        last_plans = (last_plans + [plan])[-2:]
        outcome = run_primitive(sim, action)
        demo.keyframes.append(_keyframe(sim, scene, step, action, outcome, camera))
        digest.update(sim.state_digest())
        if sim.off_table():
            demo.outcome, demo.reason = "physics_error", "object off the table"
            break
        if not outcome.success:
            demo.outcome, demo.reason = "execution_error", f"{action}: {outcome.reason}"
            break
    demo.sim_seconds = round(sim.sim_time, 3)
    demo.physics_steps = sim.robot.physics_steps
    demo.digest = digest.hexdigest()
    return demo
