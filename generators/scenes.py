"""Scene generation: sample → place → settle in MuJoCo → check visibility → render → a :class:`Scene` record.

A :class:`SceneGenerator` owns one pooled world and one renderer and is reused for every scene a process
makes. Scene ``index`` of dataset ``seed`` always draws from ``SeedSequence(seed, spawn_key=(index,))``
and its re-samples from ``(index, attempt)``, so a scene does not depend on which worker makes it.
"""

from __future__ import annotations

import math
from dataclasses import replace

import cv2
import numpy as np
from pycocotools import mask as mask_utils

from shopvrb2.catalog import rgba
from shopvrb2.errors import PlacementError
from shopvrb2.generators.balance import prior_of
from shopvrb2.generators.compositions import ComposedTemplate, can_pose, compose_instruction
from shopvrb2.generators.config import SceneSettings
from shopvrb2.generators.instructions import Instruction, generate_instruction, valid_bindings
from shopvrb2.generators.levels import SamplingPolicy
from shopvrb2.generators.sampling import ObjectDraw, place, sample_hidden_properties, sample_objects
from shopvrb2.generators.templates import Template
from shopvrb2.programs.executor import GraphObject
from shopvrb2.records import Camera, Directions, EncodedImage, Relationships, RLEMask, Scene, SceneObject
from shopvrb2.render import SceneRenderer
from shopvrb2.sim.room import layout_footprints, move_finds_spots, table_part_has_room
from shopvrb2.sim.simulation import Simulation
from shopvrb2.world.assembly import World, build_world
from shopvrb2.world.staging import StagedObject, object_pose, settle, stage, world_aabb

MAX_DRIFT_M = 0.01  # an object that slides or tips further than this while settling re-samples the scene
MAX_TILT_RAD = math.radians(5.0)
PLACEMENTS_PER_OBJECT_SET = 10
MAX_OBJECT_SETS = 2000  # object-set draws (cheap, no physics) to find one on which a family can be posed
REST_SPEED = 0.005  # m/s: below this every object counts as settled


def scene_rng(seed: int, index: int, attempt: int) -> np.random.Generator:
    """The generator of scene ``index``'s ``attempt``-th sample (independent of workers and order)."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(index, attempt)))


def encode_rle(binary: np.ndarray) -> RLEMask:
    """COCO RLE of a boolean (H, W) mask."""
    rle = mask_utils.encode(np.asfortranarray(binary.astype(np.uint8)))
    return RLEMask(size=(int(rle["size"][0]), int(rle["size"][1])), counts=rle["counts"].decode("ascii"))


def depth_millimetres(depth: np.ndarray) -> np.ndarray:
    """Metric depth (m) as the uint16 millimetres of the depth PNGs (0 = no hit)."""
    return np.clip(np.round(depth * 1000.0), 0, 65535).astype(np.uint16)


def encode_png(image: np.ndarray, compression: int) -> bytes:
    """PNG bytes of an RGB uint8 or a single-channel uint16 image."""
    if image.ndim == 3:
        image = image[:, :, ::-1]  # OpenCV wants BGR
    ok, buf = cv2.imencode(".png", image, [cv2.IMWRITE_PNG_COMPRESSION, compression])
    assert ok, "PNG encoding failed"
    return buf.tobytes()


def encode_jpeg(rgb: np.ndarray, quality: int) -> bytes:
    """JPEG bytes (baseline, 4:2:0) of an RGB uint8 image."""
    ok, buf = cv2.imencode(".jpg", rgb[:, :, ::-1], [cv2.IMWRITE_JPEG_QUALITY, quality])
    assert ok, "JPEG encoding failed"
    return buf.tobytes()


class SceneGenerator:
    """Makes scene records for one dataset and settings; holds the world and renderer of this process."""

    def __init__(self, dataset: str, settings: SceneSettings) -> None:
        self.dataset, self.settings = dataset, settings
        self.world: World = build_world(dataset, width=settings.width, height=settings.height, msaa=settings.msaa)
        self.data = self.world.new_data()
        self.renderer = SceneRenderer(self.world, settings.width, settings.height)
        self.camera = self._camera_record()
        self._room_sim: Simulation | None = None  # built on the first layout whose room needs the primitives

    def close(self) -> None:
        self.renderer.close()

    # -- the pipeline -----------------------------------------------------------------------------

    def make(self, index: int, seed: int, split: str, template: Template | ComposedTemplate | None = None,
             policy: SamplingPolicy | None = None) -> Scene:
        """Generate scene ``index``, posing ``template``'s task on it when one is given; ``policy`` (a
        generalisation level's, generators/levels.py) refuses or requires some attribute combinations.

        The scene is sampled conditioned on the family: an object set on which the family cannot be posed
        (no valid binding) is replaced, so every scene gets its instruction and no family is dropped.
        Raises :class:`PlacementError` after ``max_attempts`` placements.
        """
        s = self.settings
        # The object count is drawn once, and a drawn object set gets several placements before it is
        # replaced: re-sampling everything on every failure would bias scenes towards fewer, smaller objects.
        count = int(scene_rng(seed, index, 0).integers(s.min_objects, s.max_objects + 1))
        draws, resamples, hidden = None, 0, 0
        for attempt in range(s.max_attempts):
            rng = scene_rng(seed, index, attempt + 1)
            if draws is None or attempt % PLACEMENTS_PER_OBJECT_SET == 0:
                draws, rejected = self._draw_objects(count, template, rng, policy)
                resamples += rejected
                count = len(draws)  # more objects where the family could not be posed on ``count``
            poses = place(draws, self.world, s, rng)
            if poses is None or not self._settle(draws, poses):
                continue
            geoms = self.renderer.geom_ids(self.data)
            instance = self.renderer.instances_of(geoms)
            visible = [int(np.count_nonzero(instance == d.slot)) for d in draws]
            if min(visible) < s.min_pixels:
                hidden += 1
                continue
            instruction = None
            if template is not None:
                settled = [replace(o, y=float(object_pose(self.world, self.data, d.slot)[0][1]))
                           for o, d in zip(_graph_of(draws), draws, strict=True)]
                keep = (lambda r, d=draws: policy.keeps(r, d)) if policy else None
                instruction = _instruct(template, settled, rng, self._priors(draws), keep)
                if instruction is None:  # a table-part family that the settled layout cannot pose
                    draws, resamples = None, resamples + 1
                    continue
            scene = self._record(index, seed, split, attempt + 1, draws, geoms, instance, visible)
            if instruction is None:
                return scene
            scene = _with_instruction(scene, instruction, resamples)
            if not self._has_room(draws, scene):  # a move to a half too full to take what it moves
                draws, resamples = None, resamples + 1
                continue
            return scene
        if hidden > s.max_attempts // 2:  # placed and settled, but some object too small in the image
            raise PlacementError(
                f"scene {index}: in {hidden} of {s.max_attempts} placements an object covered fewer than "
                f"{s.min_pixels} pixels at {s.width}x{s.height}. Fix: raise --resolution")
        raise PlacementError(
            f"scene {index}: no valid placement of {s.min_objects}-{s.max_objects} objects"
            + (f" for family {template.family!r}" if template else "") + f" in {s.max_attempts} attempts. "
            "Fixes: 1. widen --x-range/--y-range; 2. lower --margin or --min-weight-gap; 3. raise max_attempts"
        )

    def _draw_objects(self, count: int, template: Template | ComposedTemplate | None, rng: np.random.Generator,
                      policy: SamplingPolicy | None = None):
        """An object set (with weights) on which ``template`` can be posed, and how many sets were rejected.

        Families without table parts are checked here, before any physics; the rest after settling. Where
        no set of ``count`` objects poses the family in ``MAX_OBJECT_SETS`` draws (a held-out level's
        required object and an ordering task on four objects, say), sets of one more object are drawn, up to
        the settings' ``max_objects``.
        """
        allowed = policy.allowed if policy else None
        rejected, largest = 0, max(count, self.settings.max_objects)
        for n in range(count, largest + 1):
            for _ in range(MAX_OBJECT_SETS):
                objects = sample_objects(self.world.object_set, self.world, n, rng, allowed)
                if not policy or policy.accepts(objects):
                    draws = sample_hidden_properties(objects, self.settings, rng)
                    keep = (lambda r, d=draws: policy.keeps(r, d)) if policy else None
                    if draws is not None and (template is None or template.uses_table_part
                                              or _poses(template, _graph_of(draws), self._priors(draws), keep)):
                        return draws, rejected
                rejected += 1
        what = f"family {template.family!r} could not be posed on" if template else "no admissible weights for"
        raise PlacementError(
            f"{what} any of {MAX_OBJECT_SETS} object sets of each size {count}-{largest} "
            f"drawn from the {self.dataset} catalog; check the template's constraints against the catalog's "
            "flags, or lower --min-weight-gap"
        )

    def _priors(self, draws: list[ObjectDraw]) -> list | None:
        """Appearance priors for answer balancing (default profile; None: the original MuBlE rule)."""
        if self.settings.weight_profile != "default":
            return None
        return [prior_of(d.spec.hidden_cause, d.spec.weight_g * d.scale_factor, d.material, i) for i, d in enumerate(draws)]

    def _has_room(self, draws: list[ObjectDraw], scene: Scene) -> bool:
        """Whether a ``move_to`` task's half has room for what it moves there (always, for other goals):
        :mod:`shopvrb2.sim.room`'s layout test, then, where that says no, the primitives themselves."""
        if not scene.goal.startswith("move_to["):
            return True
        side = scene.goal[len("move_to["):-1]
        if table_part_has_room(layout_footprints(self.world, self.data, [d.slot for d in draws]), scene.target, side):
            return True
        if self._room_sim is None:
            self._room_sim = Simulation(self.world)
        self._room_sim.reset(scene, seed=0)
        return move_finds_spots(self._room_sim, scene.target, side)

    def _settle(self, draws: list[ObjectDraw], poses) -> bool:
        staged = [
            StagedObject(d.slot, d.material, d.colour, d.weight_g / 1000.0, (x, y, 0.0005), yaw, fill=d.fill)
            for d, (x, y, yaw) in zip(draws, poses, strict=True)
        ]
        stage(self.world, self.data, staged)
        if not settle(self.world, self.data, self.settings.settle_s, REST_SPEED):
            return False
        for d, (x, y, _) in zip(draws, poses, strict=True):
            pos, quat = object_pose(self.world, self.data, d.slot)
            tilt = 2 * math.acos(min(1.0, math.hypot(quat[0], quat[3])))
            if math.hypot(pos[0] - x, pos[1] - y) > MAX_DRIFT_M or tilt > MAX_TILT_RAD:
                return False
        return True

    # -- records ----------------------------------------------------------------------------------

    def _camera_record(self) -> Camera:
        import mujoco

        model, data = self.world.model, self.data
        mujoco.mj_forward(model, data)
        cam = self.world.camera
        w, h = self.settings.width, self.settings.height
        fovy = float(model.cam_fovy[cam])
        f = h / 2 / math.tan(math.radians(fovy) / 2)
        pos = data.cam_xpos[cam].copy()
        r_mj = data.cam_xmat[cam].reshape(3, 3)
        r_cv = r_mj @ np.diag([1.0, -1.0, -1.0])  # OpenCV axes: y down, z forward
        extrinsic = np.eye(4)
        extrinsic[:3, :3] = r_cv.T
        extrinsic[:3, 3] = -r_cv.T @ pos
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, r_mj.flatten())
        self._world_to_camera = extrinsic
        return Camera(name="scene", width=w, height=h, fovy_deg=fovy, fx=f, fy=f, cx=w / 2, cy=h / 2,
                      position=tuple(pos.round(6)), orientation=tuple(quat.round(6)),
                      world_to_camera=[round(float(v), 6) for v in extrinsic.flatten()])

    def project(self, point: np.ndarray) -> tuple[float, float, float]:
        """(u, v, depth) of a world point in the scene camera."""
        c = self.camera
        p = self._world_to_camera[:3, :3] @ point + self._world_to_camera[:3, 3]
        return (float(c.fx * p[0] / p[2] + c.cx), float(c.fy * p[1] / p[2] + c.cy), float(p[2]))

    def directions(self) -> Directions:
        rot = self._world_to_camera[:3, :3].T  # camera-to-world, OpenCV axes
        right = rot[:, 0] * [1, 1, 0]
        behind = rot[:, 2] * [1, 1, 0]
        right, behind = right / np.linalg.norm(right), behind / np.linalg.norm(behind)
        vec = lambda v: tuple(round(float(x), 5) for x in v)  # noqa: E731
        return Directions(left=vec(-right), right=vec(right), front=vec(-behind), behind=vec(behind),
                          above=(0.0, 0.0, 1.0), below=(0.0, 0.0, -1.0))

    def _record(self, index, seed, split, attempts, draws, geoms, instance, visible) -> Scene:
        s, world, data = self.settings, self.world, self.data
        rgb, depth = self.renderer.rgb_depth(data)
        objects = []
        for i, (d, n_visible) in enumerate(zip(draws, visible, strict=True)):
            pos, quat = object_pose(world, data, d.slot)
            lo, hi = world_aabb(world, data, d.slot)
            slot = world.slots[d.slot]
            bbox = slot.vertices.max(axis=0) - slot.vertices.min(axis=0)
            yaw = math.degrees(2 * math.atan2(quat[3], quat[0])) % 360.0
            objects.append(SceneObject(
                index=i, model=d.spec.key, name=d.spec.name, shape=d.spec.shape, size=d.size,
                scale_factor=d.scale_factor, material=d.material, colour=d.colour, rgba=rgba(d.colour, d.material),
                weight_g=d.weight_g, stiffness=d.stiffness, fill=d.fill, movability=d.spec.movability,
                stackable=d.spec.flag("stackable"), stack_base=d.spec.flag("stack_base"),
                pickupable=d.spec.flag("pickupable"), position=_vec(pos), orientation=_vec(quat), yaw_deg=round(yaw, 4),
                bbox=_vec(bbox), aabb_min=_vec(lo), aabb_max=_vec(hi),
                pixel_coords=_vec(self.project((lo + hi) / 2)), visible_pixels=n_visible,
                mask=encode_rle(instance == d.slot),
            ))
        positions = [np.asarray(o.position) for o in objects]
        dirs = self.directions()
        rel = {name: [[j for j in range(len(objects)) if j != i and (positions[j] - positions[i]) @ getattr(dirs, name) > 0]
                      for i in range(len(objects))] for name in ("left", "right", "front", "behind")}
        scene_id = f"{self.dataset}_{split}_{index:06d}"
        depth_mm = depth_millimetres(depth)
        return Scene(
            scene_id=scene_id, index=index, dataset=self.dataset, split=split, seed=seed, attempts=attempts,
            objects=objects, camera=self.camera, directions=dirs, relationships=Relationships(**rel),
            table_mask=encode_rle(np.isin(geoms, world.table_geoms)),
            robot_mask=encode_rle(np.isin(geoms, world.robot_geoms)),
            image=EncodedImage(bytes=encode_png(rgb, s.png_compression), path=f"{scene_id}.png"),
            depth=EncodedImage(bytes=encode_png(depth_mm, s.png_compression), path=f"{scene_id}_depth.png"),
        )


def _poses(template: Template | ComposedTemplate, graph: list[GraphObject], priors, keep) -> bool:
    """Whether ``template`` (a family or a composition of two) can be posed on ``graph``."""
    if isinstance(template, ComposedTemplate):
        return can_pose(template, graph, priors, keep)
    return bool(valid_bindings(template, graph, priors, keep))


def _instruct(template: Template | ComposedTemplate, graph: list[GraphObject], rng: np.random.Generator, priors,
              keep) -> Instruction | None:
    if isinstance(template, ComposedTemplate):
        return compose_instruction(template, graph, rng, priors, keep)
    return generate_instruction(template, graph, rng, priors, keep)


def _graph_of(draws: list[ObjectDraw]) -> list[GraphObject]:
    """The ground-truth scene graph of drawn objects before placement (positions not yet known)."""
    return [GraphObject(i, d.spec.name, d.colour, d.material, 0.0, d.spec.flag("stackable"), d.spec.flag("stack_base"),
                        d.spec.flag("pickupable"), d.weight_g, d.stiffness) for i, d in enumerate(draws)]


def _with_instruction(scene: Scene, instruction: Instruction, resamples: int) -> Scene:
    return scene.model_copy(update={
        "instruction": instruction.text, "family": instruction.family, "template_id": instruction.template_id,
        "program": instruction.program, "answer": instruction.answer, "goal": instruction.goal,
        "target": instruction.target, "instruction_resamples": resamples,
    })


def _vec(v) -> tuple[float, ...]:
    return tuple(round(float(x), 6) for x in v)
