"""CLIER's scene graph on the vision track: perceived objects as the state-track records the reasoning uses.

Each keyframe, :class:`VisionScene` turns perception (or, under the ``poses`` / ``attributes`` grants, the
ground truth they open) into ``VisibleObject``s (fixed at the first keyframe) and ``ObjectState``s, so that
the program executor and the planner run unchanged. What the state track reports as flags comes from the
agent's own action history and geometry: ``approached`` after a successful approach, held after a successful
close (the approached object, else the one at the grip site: a close after an approach that answered a
collision can still take the object, and its weight must attach to it), ``raised`` after a lift,
``gripper_over`` from the grip site above the perceived box (over its footprint and higher than its top, as
the simulator's flag; never for the held object, whose grip site is between the fingers, inside it, however
its perceived height errs), contacts from the perceived boxes (one on
the other, or one's bottom inside the other's height: a container); after a successful lower the held object's
bottom is at its support's top; after a move over an object with one held, the held object is where the
controller puts it (its origin over the target's estimate). Measurements attach to the held object's track.
Targets leave as ``TargetEstimate``s of the tracked pose.

A grasp that closes on nothing (``grasp_missed``) says the estimate of that object is off: the perceived
pose is the same from the same view, so an approach to it again would repeat the miss. The next approaches
of that object search around it instead: the k-th miss shifts its estimate by ``RETRY_OFFSETS[k - 1]``
(metres along the camera's line of sight to the object, and across it; the line of sight is where a
pose from one view errs most). A round object that dropped from the grasp (a mug held near its handle,
whose side its round pose does not know) is approached next with its yaw turned by ``RETRY_TURN`` per
drop, so the controller picks other grip points around it. The planner's choice of primitive and target
is untouched; ``retries`` counts the estimates sent shifted.

A move or approach answered ``bad_target`` (no object's footprint holds the estimate) says the object is not
where it was perceived. The outliers are see-through objects whose stem and foot the segmentation missed: the
silhouette's bottom edge is then the bowl of a wine glass, and the object is placed 9-16 cm too far along the
line of sight (18 of 141 glass detections on the first keyframes of 100 test scenes, all of them too far, none
across). The sightings of an object perceived as glass are then taken ``NOT_THERE_STEPS`` nearer the camera in
turn (each counted in ``retries``), until it is released; the first step is the outliers' typical error.

The program names objects the instruction says are there. Where a filter of it selects none of the
perceived objects (a colour, material or name the attribute head got wrong: a yellow plastic thermos seen
as metal, a glass bowl as a wine glass), :meth:`VisionScene.relabelled` gives that attribute the filter's
value on the candidate the head found likeliest to have it (the object among the filter's input with the
highest probability of that value, at least ``RELABEL_MIN_P``), and runs the program again, up to
``MAX_RELABELS`` times: the instruction is evidence about the scene, as the second most likely reading of
an image is. It changes the agent's belief about the objects, never the planner's choice; the agent counts
the relabels in ``stats["relabel"]``.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from scipy.optimize import linear_sum_assignment

from shopvrb2.baselines.clier.perception.perceive import Detection, Perception
from shopvrb2.baselines.clier.perception.pose import ROUND_SHAPES, Pose
from shopvrb2.baselines.clier.perception.tracking import Tracker
from shopvrb2.programs import GraphObject, ProgramNode, Status, execute
from shopvrb2.records import EpisodeInfo, ObjectState, Observation, TargetEstimate, VisibleObject
from shopvrb2.sim.simulation import support_height

ON_TABLE_M, CONTACT_M = 0.012, 0.015
WITHIN_AREA = 1.5  # see VisionScene._holder
GRIPPED_MARGIN_M = 0.02  # see VisionScene._gripped
#: a round object's yaw turn (sent as 0: its pose from one view has none) per grasp that dropped it
RETRY_TURN = np.pi / 2
#: metres nearer the camera along the line of sight, for the estimates after the 1st, 2nd, ... move or
#: approach that found no object where the estimate put one
NOT_THERE_STEPS = (0.12, 0.09, 0.15, 0.06, 0.03, 0.0)
#: the program filters a relabel may satisfy, and the attribute each reads
RELABELLED = {"filter_colour": "colour", "filter_material": "material", "filter_name": "name"}
#: the least probability the attribute head gave the filter's value for a relabel to take it; at most this
#: many relabels per program
RELABEL_MIN_P, MAX_RELABELS = 0.01, 3
#: (along the line of sight, across it) in m, for the approaches after the 1st, 2nd, ... missed grasp of an object
RETRY_OFFSETS = ((0.015, 0.0), (-0.015, 0.0), (0.0, 0.015), (0.0, -0.015), (0.03, 0.0), (-0.03, 0.0),
                 (0.0, 0.03), (0.0, -0.03))


def _overlap(a: tuple[np.ndarray, np.ndarray], b: tuple[np.ndarray, np.ndarray]) -> bool:
    return bool(np.all(a[0][:2] < b[1][:2]) and np.all(b[0][:2] < a[1][:2]))


def _stacked(lo: float, hi: float, lo_j: float, hi_j: float) -> bool:
    """Whether two objects whose footprints overlap touch, from their heights: one's bottom at the other's
    top, or one's bottom inside the other's height (a can in a bowl: a container's box is not its floor)."""
    on = abs(lo - hi_j) < CONTACT_M or abs(lo_j - hi) < CONTACT_M
    inside = lo_j + CONTACT_M < lo < hi_j or lo + CONTACT_M < lo_j < hi
    return on or inside


def _pose_of_state(state: ObjectState, bbox: tuple[float, float, float] | None) -> Pose:
    """A ground-truth state as a pose (own-axis box from the granted bbox, else from the world box)."""
    w, x, y, z = state.orientation
    yaw = float(np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))
    lo, hi = np.asarray(state.aabb_min), np.asarray(state.aabb_max)
    size = tuple(float(v) for v in (bbox or (hi - lo)))
    return Pose(tuple(float(v) for v in state.position), yaw if bbox else 0.0, size)


class VisionScene:
    """One episode's perceived scene (see the module docstring)."""

    def __init__(self, episode: EpisodeInfo, perception: Perception | None, gt: tuple[str, ...]) -> None:
        self.camera, self.perception = episode.camera, perception
        self.gt_pose, self.gt_attributes = "pose" in gt, "attributes" in gt
        self.granted = {o.index: o for o in episode.granted.objects} if self.gt_attributes else {}
        self.tracker = Tracker()
        self.objects: list[VisibleObject] = []
        self.weight: dict[int, float] = {}
        self.stiffness: dict[int, float] = {}
        self.approached: int | None = None
        self.raised = False
        self.put_down = False  # the last primitive was a successful lower
        self.poses: list[Pose] = []
        self.misses: dict[int, int] = {}  # missed grasps per object
        self.not_there: dict[int, int] = {}  # moves or approaches to it that found no object there, per object
        self.drops: dict[int, int] = {}  # grasps that let the object drop, per object
        self.retries = 0  # estimates sent shifted by RETRY_OFFSETS
        self.within: dict[int, int] = {}  # object → the one it stands in though level with it (_holder)
        self.probabilities: dict[int, dict[str, dict[str, float]]] = {}  # per object: the attribute head's

    # --- what is seen ----------------------------------------------------------------------------
    def _detect(self, observation: Observation) -> list[Detection]:
        return self.perception.frame(self.camera, observation.rgb, observation.depth)

    def _first(self, observation: Observation) -> None:
        """Fix the objects: their indices and visible attributes."""
        if self.gt_attributes:
            self.objects = [VisibleObject(**{k: getattr(o, k) for k in VisibleObject.model_fields}) for o in self.granted.values()]
            if not self.gt_pose:  # the tracks take the granted objects' indices, matched by initial position
                granted = list(self.granted.values())
                aligned = self._align(self._detect(observation), [o.position for o in granted])
                self.tracker.start([d.pose if d else Pose(o.position, 0.0, o.bbox) for o, d in zip(granted, aligned, strict=True)],
                                   [{"name": o.name} for o in granted])
            return
        detections = self._detect(observation)
        if self.gt_pose:  # perceived attributes, attached to the granted states by position
            states = observation.granted_objects
            aligned = self._align(detections, [s.position for s in states])
            self.objects = [VisibleObject(index=s.index, **self._attributes(d)) for s, d in zip(states, aligned, strict=True)]
            self.probabilities = {s.index: d.probabilities for s, d in zip(states, aligned, strict=True) if d}
            return
        tracks = self.tracker.update(detections, observation.robot.eef_position)
        self.objects = [VisibleObject(index=t.index, **t.attributes) for t in tracks]
        self.probabilities = {t.index: t.probabilities for t in tracks}

    @staticmethod
    def _attributes(detection: Detection | None) -> dict[str, str]:
        keys = ("name", "shape", "size", "material", "colour")
        return {k: detection.attributes[k] if detection else "" for k in keys}

    @staticmethod
    def _align(detections: list[Detection], positions) -> list[Detection | None]:
        """The detection nearest each position (Hungarian on x-y distance; None where none is near)."""
        out: list[Detection | None] = [None] * len(positions)
        if not detections:
            return out
        cost = np.array([[np.linalg.norm(np.asarray(p[:2]) - np.asarray(d.pose.position[:2])) for d in detections]
                         for p in positions])
        for i, j in zip(*linear_sum_assignment(cost), strict=True):
            if cost[i, j] < 0.1:
                out[i] = detections[j]
        return out

    def relabelled(self, program: list[ProgramNode], graph: list[GraphObject]) -> list[tuple[int, str, str]]:
        """The attribute changes under which ``program`` runs on ``graph`` where, as perceived, a filter of
        it selects no object (see the module docstring); [] when none do."""
        if not self.probabilities:
            return []
        graph, changes = list(graph), []
        for _ in range(MAX_RELABELS):
            result = execute(program, graph)
            k = len(result.nodes)
            if result.status != Status.FAILURE or k >= len(program) or "selects no object" not in result.reason:
                break
            node = program[k]
            attribute = RELABELLED.get(node.type)
            if attribute is None:
                break
            chosen = result.nodes[node.inputs[0]].output
            p, i = max((self.probabilities.get(graph[i].index, {}).get(attribute, {}).get(node.value, 0.0), i)
                       for i in chosen)
            if p < RELABEL_MIN_P:
                break
            graph[i] = replace(graph[i], **{attribute: node.value})
            changes.append((graph[i].index, attribute, node.value))
        return changes if changes and result.status != Status.FAILURE else []

    # --- the state-track view --------------------------------------------------------------------
    def _history(self, observation: Observation) -> None:
        action, result = observation.last_action, observation.result
        if action is None or result is None:
            return
        name = action.primitive
        put_down, self.put_down = self.put_down, name == "lower" and result.success
        if name in ("move", "approach") and result.reason == "bad_target" and action.estimate is not None:
            self._not_there(action.estimate)
        if name == "approach":
            self.approached = self._target_of(action.estimate) if result.success else None
            return
        if name == "close_gripper" and result.reason == "grasp_missed" and self.approached is not None:
            self.misses[self.approached] = self.misses.get(self.approached, 0) + 1
        if result.reason == "object_dropped" and self.tracker.held is not None:
            self.drops[self.tracker.held] = self.drops.get(self.tracker.held, 0) + 1
        if name == "close_gripper" and result.success:
            self.tracker.grasp(self._gripped(observation), observation.robot.eef_position)
        elif name == "open_gripper" or result.reason in ("object_dropped", "nothing_held"):
            self.tracker.grasp(None, observation.robot.eef_position, placed=name == "open_gripper" and put_down)
            self.raised = False
        if name == "move" and result.success and action.estimate is not None:  # the carried object is over it
            self.tracker.carried_over(action.estimate.position[:2], observation.robot.eef_position)
        if name == "lift" and result.success:
            self.raised = self.tracker.held is not None
        elif name == "lower":
            self.raised = False
            if result.success:
                self._lowered(observation)
        self.approached = None
        if result.measured and result.value is not None and self.tracker.held is not None:
            (self.weight if result.measured == "weight" else self.stiffness)[self.tracker.held] = result.value

    def _gripped(self, observation: Observation) -> int | None:
        """The object a successful close took: the approached one, else (the approach before it answered a
        collision or ``bad_target``, yet the hand stopped at an object) the object whose perceived footprint,
        grown by ``GRIPPED_MARGIN_M``, holds the grip site, nearest first; None where none does."""
        if self.approached is not None:
            return self.approached
        eef = np.asarray(observation.robot.eef_position[:2])
        near = [(float(np.linalg.norm(np.asarray(p.position[:2]) - eef)), i) for i, p in enumerate(self.poses)
                if np.all(eef >= p.aabb[0][:2] - GRIPPED_MARGIN_M) and np.all(eef <= p.aabb[1][:2] + GRIPPED_MARGIN_M)]
        return min(near)[1] if near else None

    def _not_there(self, estimate: TargetEstimate) -> None:
        """The controller found no object where ``estimate`` puts one: the next estimates of that object are
        searched nearer the camera along the line of sight, ``NOT_THERE_STEPS`` in turn (see the module
        docstring); for an object perceived as glass only."""
        index = self._target_of(estimate)
        if index is None or index == self.tracker.held or index >= len(self.tracker.tracks):
            return
        obj = next((o for o in self.objects if o.index == index), None)
        if obj is None or obj.material != "glass":  # what the outliers were; an opaque object's depth places it
            return
        self.not_there[index] = self.not_there.get(index, 0) + 1
        step = NOT_THERE_STEPS[(self.not_there[index] - 1) % len(NOT_THERE_STEPS)]
        xy = np.asarray(self.poses[index].position[:2]) - np.asarray(self.tracker.tracks[index].offset)
        view = xy - np.asarray(self.camera.position[:2])
        view /= max(float(np.linalg.norm(view)), 1e-9)
        self.tracker.shift(index, tuple(-step * view))
        self.retries += 1

    def _lowered(self, observation: Observation) -> None:
        """After a successful lower the held object stands on what is under it (the controller lowers until
        it touches its support): its bottom goes to the highest perceived top under its footprint, the
        table's 0 where none is (as the controller finds the support)."""
        held = self.tracker.held
        if held is None or held >= len(self.poses):
            return
        lo, hi = self.poses[held].aabb
        tops = [float(b[1][2]) for j, b in enumerate(p.aabb for p in self.poses)
                if j != held and np.all(b[0][:2] < hi[:2]) and np.all(b[1][:2] > lo[:2])]
        self.tracker.lowered_to(max(tops, default=0.0), observation.robot.eef_position)

    def _resting(self, poses: list[Pose]) -> list[Pose]:
        """Objects not held rest on something: a perceived bottom above the highest perceived top under its
        footprint (the table's 0 where none is) goes down to it (the lowest points seen of a tall object can
        lie above its base, which the grasp height is planned from), unless its centre is over another's
        footprint and its bottom inside that one's height (a container's box is not its floor; see
        :func:`_stacked`; a thermos whose base a box in front hides, its box a few millimetres into the box's,
        stood 3 cm in the air and every grasp of it missed). One that stands in a larger object though
        level with its bottom (:meth:`_holder`) is raised ``ON_TABLE_M`` above that bottom, off the table, and
        touches it."""
        boxes = [p.aabb for p in poses]
        out = []
        for i, pose in enumerate(poses):
            lo, hi = boxes[i]
            others = [b for j, b in enumerate(boxes) if j != i and j != self.tracker.held]
            support = support_height(others, lo, hi)
            centre = np.asarray(pose.position[:2])
            inside = any(np.all(b[0][:2] <= centre) and np.all(centre <= b[1][:2]) and b[0][2] + CONTACT_M < lo[2] < b[1][2]
                         for b in others)
            if i != self.tracker.held and pose.position[2] > support and not inside:
                pose = Pose((pose.position[0], pose.position[1], support), pose.yaw, pose.size)
            out.append(pose)
        self.within = {}
        for i, pose in enumerate(out):
            j = self._holder(out, i)
            if j is not None:
                self.within[i] = j
                z = max(pose.position[2], out[j].position[2] + ON_TABLE_M)
                out[i] = Pose((pose.position[0], pose.position[1], z), pose.yaw, pose.size)
        return out

    def _holder(self, poses: list[Pose], i: int) -> int | None:
        """The object ``i`` stands in or on though its bottom is level with that object's (a bowl in a baking
        tray, whose floor is below its rim: neither on its top nor inside its height): one with a footprint
        ``WITHIN_AREA`` times larger whose own footprint (turned by its yaw) holds ``i``'s centre and whose
        top is above ``i``'s bottom; two objects standing on the table cannot be so."""
        held = self.tracker.held
        if i == held:
            return None
        pose = poses[i]
        for j, other in enumerate(poses):
            if j in (i, held) or other.size[0] * other.size[1] < WITHIN_AREA * pose.size[0] * pose.size[1]:
                continue
            c, s = np.cos(other.yaw), np.sin(other.yaw)
            dx, dy = pose.position[0] - other.position[0], pose.position[1] - other.position[1]
            along, across = c * dx + s * dy, -s * dx + c * dy
            top = other.position[2] + other.size[2]
            if (abs(along) <= other.size[0] / 2 and abs(across) <= other.size[1] / 2
                    and other.position[2] - CONTACT_M <= pose.position[2] < top):
                return j
        return None

    def _target_of(self, estimate: TargetEstimate | None) -> int | None:
        if estimate is None or not self.poses:
            return None
        xy = np.asarray(estimate.position[:2])
        return int(np.argmin([np.linalg.norm(np.asarray(p.position[:2]) - xy) for p in self.poses]))

    def states(self, observation: Observation) -> list[ObjectState]:
        """This keyframe's objects as the planner and executor expect them."""
        if not self.objects:
            self._first(observation)
        self._history(observation)
        if self.gt_pose:
            states = list(observation.granted_objects)
            bbox = {i: o.bbox for i, o in self.granted.items()}
            self.poses = [_pose_of_state(s, bbox.get(s.index)) for s in states]
            return states
        self.poses = self._resting([t.pose for t in self.tracker.update(self._detect(observation),
                                                                         observation.robot.eef_position)])
        boxes = [p.aabb for p in self.poses]
        eef = np.asarray(observation.robot.eef_position)
        held = self.tracker.held
        out = []
        for i, pose in enumerate(self.poses):
            lo, hi = boxes[i]
            touching = [-2, -3] if i == held else []
            if not (i == held and self.raised) and lo[2] < ON_TABLE_M:
                touching.append(-1)
            for j, (lo_j, hi_j) in enumerate(boxes):
                if j != i and _overlap(boxes[i], boxes[j]) and _stacked(lo[2], hi[2], lo_j[2], hi_j[2]):
                    touching.append(j)
                if self.within.get(i) == j or self.within.get(j) == i:
                    touching.append(j)
            w, z = np.cos(pose.yaw / 2), np.sin(pose.yaw / 2)
            out.append(ObjectState(index=i, position=pose.position, orientation=(float(w), 0.0, 0.0, float(z)),
                                   aabb_min=tuple(map(float, lo)), aabb_max=tuple(map(float, hi)), in_gripper=i == held,
                                   approached=i == self.approached, raised=i == held and self.raised,
                                   gripper_over=i != held and bool(np.all(eef[:2] >= lo[:2]) and np.all(eef[:2] <= hi[:2])
                                                                      and eef[2] > hi[2]),
                                   touching=sorted(set(touching)), weight_g=self.weight.get(i),
                                   stiffness=self.stiffness.get(i)))
        return out

    def estimate(self, index: int) -> TargetEstimate | None:
        """The target estimate of object ``index`` (None when it is not in the scene)."""
        if not 0 <= index < len(self.poses):
            return None
        obj = next((o for o in self.objects if o.index == index), None)
        name = obj.name if obj else ""
        pose = self.poses[index]
        round_shape = obj is not None and obj.shape in ROUND_SHAPES
        misses, drops = self.misses.get(index, 0), self.drops.get(index, 0)
        if misses and index != self.tracker.held:
            pose = self._shifted(pose, RETRY_OFFSETS[(misses - 1) % len(RETRY_OFFSETS)])
            self.retries += 1
        if drops and round_shape and index != self.tracker.held:  # the grasp around it turned (a handle)
            self.retries += 1
            return Pose(pose.position, RETRY_TURN * drops, pose.size).estimate(name)
        return pose.estimate(name, round_shape=round_shape)

    def _shifted(self, pose: Pose, offset: tuple[float, float]) -> Pose:
        """``pose`` moved by ``offset`` (along the camera's line of sight to it, across it)."""
        xy = np.asarray(pose.position[:2])
        view = xy - np.asarray(self.camera.position[:2])
        view /= max(float(np.linalg.norm(view)), 1e-9)
        moved = xy + offset[0] * view + offset[1] * np.array([-view[1], view[0]])
        return Pose((float(moved[0]), float(moved[1]), pose.position[2]), pose.yaw, pose.size)
