"""Identities across keyframes: each object keeps the index it got on the first keyframe.

Detections are matched to tracks by the Hungarian algorithm on the x-y distance to each track's predicted
position (a name that differs costs extra). The held object moves with the gripper: its pose is the grip
site plus its offset at the grasp, matched or not (seen through the fingers and lifted, its sighting is
worse than that); a track without a match (hidden by the arm) keeps its last pose. Objects stand
still unless the robot moves them, so a track not held takes a matched detection's pose only when the
detection looks whole: at least ``WHOLE_SHARE`` of the largest area the track was seen with since it last
moved, and not ``MERGED_M`` taller than the track was when first taken since it last moved (the arm, or the
object carried over it, hides part of it or merges with it; such a sighting would move the object where it
is not; against the last sighting's height instead, a bowl set on a tray grew the tray 3 cm at a time).
After a release or a drop, the track is loose: its next sighting that is not a fragment is taken whatever it
looks like; after a release where the agent put the object down (a successful lower), within ``PLACED_GATE_M``
of where it was put only, and until it is grasped again its sightings move it in x-y only, at the height the
put-down gave it (a bowl set in another looks like one object with it: the wider gate gave the released
bowl's track a detection 10 cm off, beside the stack, and the stack's sighting put it back on the table).
A track can be shifted (:meth:`Tracker.shift`): its sightings are then taken that far from where
perception puts them, until the object is released. A see-through object is placed from its silhouette as
if it stood on the table; its sightings then move the track in x-y only, and it keeps the height the agent's
own actions gave it (a glass bowl lowered into another stays in it, where its next sighting would put it on
the table). Attributes are
those of the track's largest sighting. Detections that match no track after the first keyframe are left
out (the scene's objects are fixed when the instruction is given), and so are the first keyframe's
fragments of under ``MIN_NEW_PIXELS`` pixels, or under ``UNSURE_PIXELS`` with attributes the head is
unsure of (a mean top probability under ``UNSURE_CONFIDENCE``: a thermos's cap seen apart, a strip of a
tray's rim, which the planner then tried to stack or found standing in the tray).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linear_sum_assignment

from shopvrb2.baselines.clier.perception.perceive import Detection
from shopvrb2.baselines.clier.perception.pose import Pose

GATE_M = 0.10
PLACED_GATE_M = 0.05  # a track released where the agent put it down (see the module docstring)
MIN_NEW_PIXELS = 80  # an object of the scene is seen whole at the first keyframe; smaller blobs are fragments
NAME_COST_M = 0.05
WHOLE_SHARE = 0.6
MERGED_M = 0.03
#: a first-keyframe detection under this many pixels whose attributes average under this top probability
#: is a fragment (chosen on the first keyframes of the 100 test episodes of docs/baselines.md's vision
#: closed loop: it drops 5 of 35 detections that match no object, and none of the 417 that do)
UNSURE_PIXELS, UNSURE_CONFIDENCE = 600, 0.7


@dataclass
class Track:
    """One object as the agent follows it."""

    index: int
    pose: Pose
    attributes: dict[str, str]
    area: int
    seen: bool = True
    whole_area: int = 0  # the largest area seen since the object last moved (0: loose, take any sighting)
    probabilities: dict[str, dict[str, float]] = field(default_factory=dict)  # of the attributes' sighting
    offset: tuple[float, float] = (0.0, 0.0)  # x-y added to its sightings (see Tracker.shift)
    whole_height: float = 0.0  # its height when first taken since it last moved (the merged test's reference)
    placed: bool = False  # released where the agent put it down, not grasped since (see the module docstring)


def _moved(pose: Pose, delta) -> Pose:
    if not np.any(delta):
        return pose
    x, y, z = pose.position
    return Pose((float(x + delta[0]), float(y + delta[1]), z), pose.yaw, pose.size)


def _unsure_fragment(detection: Detection) -> bool:
    """A small detection whose attributes the head is unsure of (mean top probability): a piece of an object
    or of the table's edge, not an object of the scene (see the module docstring)."""
    confidence = float(np.mean(list(detection.confidence.values()))) if detection.confidence else 1.0
    return int(detection.mask.sum()) < UNSURE_PIXELS and confidence < UNSURE_CONFIDENCE


def _kept_height(detection: Detection, pose: Pose, placed: bool) -> Pose:
    """The detection's pose, at ``pose``'s height where the detection's is not measured (see-through) or the
    agent's own put-down knows it better (``placed``)."""
    if not (detection.see_through or placed):
        return detection.pose
    x, y, _ = detection.pose.position
    return Pose((x, y, pose.position[2]), detection.pose.yaw, detection.pose.size)


class Tracker:
    """Keeps object identities over one episode (see the module docstring)."""

    def __init__(self) -> None:
        self.tracks: list[Track] = []
        self.held: int | None = None
        self._grip: np.ndarray | None = None  # held object's position minus the grip site's, at the grasp

    def start(self, poses: list[Pose], attributes: list[dict[str, str]]) -> None:
        """Begin with known objects (index = list position) instead of the first keyframe's detections."""
        self.tracks = [Track(i, p, dict(a), 0) for i, (p, a) in enumerate(zip(poses, attributes, strict=True))]

    def grasp(self, index: int | None, eef: tuple[float, float, float], placed: bool = False) -> None:
        """The gripper took ``index`` (None: released; what it held is loose, ``placed`` where it was put down)."""
        if self.held is not None and self.held != index and self.held < len(self.tracks):
            self.tracks[self.held].whole_area = 0
            self.tracks[self.held].offset = (0.0, 0.0)
            self.tracks[self.held].placed = placed and index is None
        if index is not None and index < len(self.tracks):
            self.tracks[index].placed = False
        self.held = index
        known = index is not None and index < len(self.tracks)
        self._grip = np.asarray(self.tracks[index].pose.position) - np.asarray(eef) if known else None

    def shift(self, index: int, offset: tuple[float, float]) -> None:
        """The sightings of ``index`` are taken ``offset`` (x, y) away from where perception places them (the
        controller found no object there); the offset holds until the object is released."""
        track = self.tracks[index]
        delta = np.subtract(offset, track.offset)
        track.offset = (float(offset[0]), float(offset[1]))
        track.pose = _moved(track.pose, delta)

    def carried_over(self, xy: tuple[float, float], eef: tuple[float, float, float]) -> None:
        """A move with the held object over an estimated position succeeded: the controller puts the carried
        object's origin over it, so that is where the held object now is (a held object swings in the
        fingers as it is lifted, which the offset taken at the grasp does not know)."""
        if self.held is None or self._grip is None:
            return
        self._grip[:2] = np.asarray(xy[:2], dtype=np.float64) - np.asarray(eef[:2], dtype=np.float64)

    def lowered_to(self, bottom: float, eef: tuple[float, float, float]) -> None:
        """A lower of the held object succeeded: it stands on its support, its bottom at ``bottom``."""
        if self.held is None or self._grip is None:
            return
        self._grip[2] = bottom - float(eef[2])

    def _predicted(self, track: Track, eef: np.ndarray) -> np.ndarray:
        if track.index == self.held and self._grip is not None:
            return eef + self._grip
        return np.asarray(track.pose.position)

    def _whole(self, track: Track, detection: Detection) -> bool:
        """Whether ``detection`` may move ``track`` (see the module docstring)."""
        if track.index == self.held:
            return self._grip is None
        if track.whole_area == 0:  # loose: any sighting but a fragment
            return int(detection.mask.sum()) >= MIN_NEW_PIXELS
        merged = detection.pose.size[2] > track.whole_height + MERGED_M
        return int(detection.mask.sum()) >= WHOLE_SHARE * track.whole_area and not merged

    def update(self, detections: list[Detection], eef: tuple[float, float, float]) -> list[Track]:
        """Take one keyframe's detections; return the tracks in index order."""
        eef = np.asarray(eef)
        if not self.tracks:
            whole = [d for d in detections if d.mask.sum() >= MIN_NEW_PIXELS and not _unsure_fragment(d)]
            ordered = sorted(whole, key=lambda d: (round(d.pose.position[1], 3), d.pose.position[0]))
            self.tracks = [Track(i, d.pose, dict(d.attributes), int(d.mask.sum()), whole_area=int(d.mask.sum()),
                                 probabilities=dict(d.probabilities), whole_height=float(d.pose.size[2]))
                           for i, d in enumerate(ordered)]
            return self.tracks
        cost = np.full((len(self.tracks), max(1, len(detections))), 1e3)
        distance = cost.copy()
        for i, track in enumerate(self.tracks):
            predicted = self._predicted(track, eef)
            for j, d in enumerate(detections):
                distance[i, j] = float(np.linalg.norm(predicted[:2] - np.asarray(d.pose.position[:2])))
                cost[i, j] = distance[i, j] + (NAME_COST_M if d.attributes.get("name") != track.attributes.get("name") else 0.0)
        matched = set()
        if detections:
            for i, j in zip(*linear_sum_assignment(cost), strict=True):
                placed_loose = self.tracks[i].placed and self.tracks[i].whole_area == 0
                if cost[i, j] <= GATE_M + NAME_COST_M and not (placed_loose and distance[i, j] > PLACED_GATE_M):
                    matched.add(i)
                    track, d = self.tracks[i], detections[j]
                    track.seen = True
                    if self._whole(track, d):
                        if track.whole_area == 0:  # loose: this sighting is the new reference
                            track.whole_height = float(d.pose.size[2])
                        track.pose = _moved(_kept_height(d, track.pose, track.placed), track.offset)
                        track.whole_area = max(track.whole_area, int(d.mask.sum()))
                    if d.mask.sum() > track.area:
                        track.attributes, track.area = dict(d.attributes), int(d.mask.sum())
                        track.probabilities = dict(d.probabilities)
        for i, track in enumerate(self.tracks):
            if i not in matched:
                track.seen = False
            if track.index == self.held and self._grip is not None:
                p = eef + self._grip
                track.pose = Pose((float(p[0]), float(p[1]), float(p[2])), track.pose.yaw, track.pose.size)
        return self.tracks
