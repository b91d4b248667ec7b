"""The robot part of MuBlE's ``observations_gt`` (``robot_body``, ``gripper_body``, ``robot_mask``,
``table_mask``), from a recorded keyframe posed again in the world it was rendered in.

A keyframe records the arm's joint angles, the finger opening and every object's pose, which fix the
kinematics; the masks are a segmentation render of that pose at the scene camera (shopvrb2.render).
"""

from __future__ import annotations

import mujoco
import numpy as np

from shopvrb2.generators.scenes import encode_rle
from shopvrb2.records import Keyframe, Scene
from shopvrb2.render import SceneRenderer
from shopvrb2.world.assembly import build_world
from shopvrb2.world.staging import stage_scene

ARM_LINKS = tuple(f"link{k}" for k in range(8))  # MuBlE's robot_body keys (robosuite's Panda links)


def _pose(data: mujoco.MjData, body: int) -> list[list[float]]:
    return [[round(float(v), 6) for v in data.xpos[body]], [round(float(v), 6) for v in data.xquat[body]]]


class KeyframePoser:
    """Poses keyframes of one dataset's scenes in its pooled world; one renderer, reused."""

    def __init__(self, dataset: str, width: int, height: int) -> None:
        self.world = build_world(dataset, width=width, height=height)
        self.data = self.world.new_data()
        self.renderer = SceneRenderer(self.world, width, height, shadows=False)
        model = self.world.model
        self.links = {name: model.body(f"robot0_{name}").id for name in ARM_LINKS}
        self.gripper = {model.body(b).name.removeprefix("gripper0_"): b for b in range(model.nbody)
                        if model.body(b).name.startswith("gripper0_")}
        self._scene_id, self._slots = None, []

    def close(self) -> None:
        self.renderer.close()

    def robot_gt(self, scene: Scene, keyframe: Keyframe) -> dict:
        """``robot_body`` and ``gripper_body`` (body → [position, wxyz quaternion], world frame) and the robot
        and table masks (COCO RLE at the scene camera) of one keyframe."""
        world, data = self.world, self.data
        if self._scene_id != scene.scene_id:
            self._slots, self._scene_id = stage_scene(world, data, scene), scene.scene_id
        data.qpos[world.arm_qpos] = keyframe.robot.arm_qpos
        half = keyframe.robot.gripper_opening / 2.0
        data.qpos[world.gripper_qpos] = (half, -half)  # opening = q1 - q2 (shopvrb2.sim.robot.Robot.opening)
        for slot, state in zip(self._slots, keyframe.objects, strict=True):
            a = world.slots[slot].qpos
            data.qpos[a : a + 3], data.qpos[a + 3 : a + 7] = state.position, state.orientation
        mujoco.mj_kinematics(world.model, data)
        mujoco.mj_camlight(world.model, data)
        geoms = self.renderer.geom_ids(data)
        return {"robot_body": {name: _pose(data, b) for name, b in self.links.items()},
                "gripper_body": {name: _pose(data, b) for name, b in self.gripper.items()},
                "robot_mask": _rle(np.isin(geoms, world.robot_geoms)),
                "table_mask": _rle(np.isin(geoms, world.table_geoms))}


def _rle(binary: np.ndarray) -> dict:
    m = encode_rle(binary)
    return {"size": list(m.size), "counts": m.counts}
