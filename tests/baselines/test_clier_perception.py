"""CLIER on the vision track: the committed perception checkpoints on freshly generated keyframes, training
is deterministic for a seed, the ``--gt`` switches replace exactly the module they name, and the vision
agent runs episodes through the real evaluator."""

from __future__ import annotations

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("safetensors")

from shopvrb2.baselines.clier import data as clier_data  # noqa: E402
from shopvrb2.baselines.clier.agent import GRANT_OF, ClierAgent, parse_gt  # noqa: E402
from shopvrb2.baselines.clier.checkpoint import SHIPPED, load_module  # noqa: E402
from shopvrb2.baselines.clier.perception import samples  # noqa: E402
from shopvrb2.baselines.clier.perception.attributes import ATTRIBUTES, CROP, LEGACY_CROP  # noqa: E402
from shopvrb2.baselines.clier.perception.metrics import recall_at  # noqa: E402
from shopvrb2.baselines.clier.perception.perceive import Perception  # noqa: E402
from shopvrb2.baselines.clier.train import TrainSettings, train_module  # noqa: E402
from shopvrb2.baselines.clier.vision import VisionScene  # noqa: E402
from shopvrb2.evaluator.runner import Budgets, InProcessAgent, episode_info, observe, run_episode  # noqa: E402
from shopvrb2.generators.demonstrations import KeyframeCamera  # noqa: E402
from shopvrb2.io.dataset import load_episodes  # noqa: E402
from shopvrb2.sim.simulation import Simulation  # noqa: E402
from shopvrb2.world.assembly import build_world  # noqa: E402


@pytest.fixture(scope="module")
def perception() -> Perception:
    segmentation, _ = load_module(SHIPPED / "segmentation", "segmentation")
    attributes, card = load_module(SHIPPED / "attributes", "attributes")
    return Perception(segmentation, attributes, card["labels"])


def test_shipped_perception_meets_its_goals_on_fresh_keyframes(small_dataset, perception):
    """Keyframes of a dataset the checkpoints never saw (another seed): recall at IoU 0.5, attribute
    accuracy of the matched instances and the median position error, with a margin for ~20 frames."""
    truth, found, matches = _matched(perception, small_dataset, every=5)
    right = sum(d.attributes[a] == getattr(frame.objects[i], a) for frame, i, d in matches for a in ATTRIBUTES)
    errors = [np.linalg.norm(np.subtract(d.pose.position, frame.keyframe.objects[i].position))
              for frame, i, d in matches if not frame.keyframe.objects[i].in_gripper]
    assert len(truth) >= 15
    assert recall_at(truth, found) >= RECALL_FLOOR
    assert right / (len(matches) * len(ATTRIBUTES)) >= ATTRIBUTE_FLOOR
    assert np.median(errors) <= POSITION_CEILING_M


def _matched(perception: Perception, root, every: int) -> tuple[list, list, list]:
    """Per keyframe of ``root``'s train split (every ``every``-th), the ground-truth masks and the detected
    ones, and each ground-truth object matched at IoU 0.5 as (frame, object index, detection)."""
    truth, found, matches = [], [], []
    for frame in samples.frames(root, "train", every=every):
        detections = perception.frame(frame.camera, frame.keyframe.image.bytes, frame.keyframe.depth.bytes)
        gts = [(i, m) for i, m in enumerate(frame.masks) if m.any()]
        truth.append([m for _, m in gts])
        found.append([d.mask for d in detections])
        for i, g in gts:
            ious = [(g & d.mask).sum() / (g | d.mask).sum() for d in detections]
            if ious and max(ious) >= 0.5:
                matches.append((frame, i, detections[int(np.argmax(ious))]))
    return truth, found, matches


# Floors that catch a broken module, not the goals (recall 0.95, attributes 0.95: measured on 300
# fresh scenes with scene-resampled intervals, docs/baselines.md "Perception figures"). The sample is 28 keyframes of 10 scenes, so the scene draw moves it: recall read 0.83
# and 0.78 on two draws of the same settings (before and after the scale's tolerance changed the balancing).
RECALL_FLOOR, ATTRIBUTE_FLOOR, POSITION_CEILING_M = 0.72, 0.85, 0.02


@pytest.mark.parametrize("module", ["segmentation", "attributes"])
def test_perception_training_is_deterministic_for_a_seed(small_dataset, tmp_path, module):
    settings = TrainSettings(module=module, data=str(small_dataset), fingerprint=clier_data.fingerprint(small_dataset),
                             seed=3, epochs=1, batch_size=16, save_every=100)
    train_module(settings, tmp_path / "a")
    train_module(settings, tmp_path / "b")
    weights = (tmp_path / "a" / module / "model.safetensors").read_bytes()
    assert weights == (tmp_path / "b" / module / "model.safetensors").read_bytes()
    model, card = load_module(tmp_path / "a" / module, module)
    assert card["dataset_fingerprint"] == settings.fingerprint and card["training_seconds"] > 0
    if module == "attributes":  # the crop size travels with the head; cards without one are 24-pixel heads
        assert model.config["crop"] == card["config"]["crop"] == CROP
        legacy = {k: v for k, v in card["config"].items() if k != "crop"}
        assert type(model)(**legacy).config["crop"] == LEGACY_CROP
    other = TrainSettings(**{**settings.__dict__, "seed": 4})
    train_module(other, tmp_path / "c")
    assert (tmp_path / "c" / module / "model.safetensors").read_bytes() != weights


def test_attributes_also_train_on_the_segmentation_heads_masks_that_match_an_object(small_dataset, tmp_path):
    """With ``proposals``, each of the head's masks that overlaps an object's mask at IoU >= 0.5 adds a crop
    labelled with that object (the masks the attribute head is given at run time); the card names the head."""
    import hashlib

    from shopvrb2.baselines.clier.perception.training import PROPOSAL_IOU, _matched_proposals

    head, _ = load_module(SHIPPED / "segmentation", "segmentation")
    matched = 0
    for frame in samples.frames(small_dataset, "train", every=6):
        for i, mask in _matched_proposals(head.eval(), frame):
            ious = [(mask & m).sum() / max(1, (mask | m).sum()) for m in frame.masks]
            assert int(np.argmax(ious)) == i and ious[i] >= PROPOSAL_IOU
            assert not (mask == frame.masks[i]).all()  # the head's own outline, not the ground truth
            matched += 1
    assert matched >= 10
    settings = TrainSettings(module="attributes", data=str(small_dataset), seed=3, epochs=1, batch_size=16,
                             fingerprint=clier_data.fingerprint(small_dataset), save_every=100)
    plain = train_module(settings, tmp_path / "plain")
    with_proposals = train_module(TrainSettings(**{**settings.__dict__, "proposals": str(SHIPPED / "segmentation")}),
                                  tmp_path / "proposals")
    assert with_proposals["train_examples"] > plain["train_examples"]
    digest = hashlib.sha256((SHIPPED / "segmentation" / "model.safetensors").read_bytes()).hexdigest()
    assert with_proposals["proposals_weights_sha256"] == digest and "proposals_weights_sha256" not in plain


@pytest.mark.parametrize("module", ["segmentation", "attributes"])
def test_perception_training_selects_among_epochs(small_dataset, tmp_path, module):
    """From the second epoch on, the val metrics are compared with the best so far (the selection metric
    was once a bare string, read letter by letter: KeyError 'v' at the second validation)."""
    settings = TrainSettings(module=module, data=str(small_dataset), fingerprint=clier_data.fingerprint(small_dataset),
                             seed=3, epochs=2, batch_size=16, save_every=100)
    card = train_module(settings, tmp_path)
    assert [h["epoch"] for h in card["history"]] == [0, 1] and card["selected_epoch"] in (0, 1)
    key = "val_recall50" if module == "segmentation" else "val_min_accuracy"
    assert card["val_metrics"][key] == max(h[key] for h in card["history"])


def test_gt_parts_map_to_named_grants():
    assert parse_gt("attributes,pose") == ("pose", "attributes")
    assert parse_gt("planner,pose") == ("program", "planner", "pose")
    assert {GRANT_OF[p] for p in parse_gt("pose,attributes")} == {"poses", "attributes"}


@pytest.fixture(scope="module")
def sim():
    return Simulation(build_world("shop-vrb2"))


def _sent(scene):
    """The scene with the camera of the frames sent, as the evaluator hands it over."""
    return scene.model_copy(update={"camera": scene.camera.resized(320, 240)})


def _first_view(sim, scene, gt: tuple[str, ...], perception):
    """What the vision agent feeds its reasoning at step 0 under the ``gt`` parts: (objects, states)."""
    scene = _sent(scene)
    grants = tuple(GRANT_OF[p] for p in gt)
    sim.reset(scene, 0)
    camera = KeyframeCamera(sim, 320, 240)
    try:
        observation = observe(sim, "vision", 0, None, None, camera, grants, np.random.default_rng(0))
    finally:
        camera.close()
    episode = episode_info(scene, "vision", 0, Budgets(), grants=grants)
    view = VisionScene(episode, perception, gt)
    states = view.states(observation)
    return view.objects, states


def _attributes(objects):
    return sorted((o.name, o.shape, o.size, o.material, o.colour) for o in objects)


def _positions(states):
    return sorted(tuple(round(p, 6) for p in s.position) for s in states)


def test_gt_switches_replace_exactly_the_module_they_name(small_dataset, sim, perception):
    """``pose`` swaps the perceived states for the granted ones and leaves the attributes perceived;
    ``attributes`` swaps the attributes and leaves the poses perceived."""
    scene = load_episodes(small_dataset, "train")[0]
    learned = _first_view(sim, scene, (), perception)
    pose = _first_view(sim, scene, ("pose",), perception)
    attributes = _first_view(sim, scene, ("attributes",), perception)
    both = _first_view(sim, scene, ("pose", "attributes"), None)
    true_attributes = _attributes(scene.objects)
    true_positions = sorted(tuple(round(p, 6) for p in s.position) for s in sim.object_states())
    assert _positions(pose[1]) == true_positions == _positions(both[1])
    granted_start = {tuple(round(p, 6) for p in o.position) for o in scene.objects}  # in the attributes grant
    assert _positions(learned[1]) != true_positions != _positions(attributes[1])
    assert set(_positions(attributes[1])) <= set(_positions(learned[1])) | granted_start
    assert _attributes(attributes[0]) == true_attributes == _attributes(both[0])
    unseen = ("",) * 5  # a granted state no detection is near
    assert set(_attributes(pose[0])) - {unseen} <= set(_attributes(learned[0]))


def test_the_vision_agent_runs_episodes_through_the_real_evaluator(small_dataset, sim):
    agent = ClierAgent(SHIPPED)
    scenes = [_sent(s) for s in load_episodes(small_dataset, "train")[:3]]
    camera = KeyframeCamera(sim, 320, 240)
    try:
        results = [run_episode(sim, s, InProcessAgent(agent), track="vision", seed=s.index, frames=camera)[0]
                   for s in scenes]
    finally:
        camera.close()
    assert all(r.code != "agent_crash" for r in results), [r.detail for r in results]
    assert sum(r.success for r in results) >= 1, [(r.code, r.detail) for r in results]


def _first_frame(sim, scene):
    """The first keyframe the evaluator sends for ``scene`` (camera as sent, no grants)."""
    scene = _sent(scene)
    sim.reset(scene, 0)
    camera = KeyframeCamera(sim, 320, 240)
    try:
        observation = observe(sim, "vision", 0, None, None, camera, (), np.random.default_rng(0))
    finally:
        camera.close()
    return scene, observation


def test_see_through_objects_are_placed_from_their_silhouette(small_dataset, sim, perception):
    """Glass objects (depth sees the table through them) take their position from the mask's bottom edge on
    the table: within 2 cm of the truth in the median on fresh keyframes (the regressed bottom-centre pixel
    it replaced put wine glasses a median 3.9 cm off)."""
    errors = []
    for split in ("train", "val", "test"):
        for scene in load_episodes(small_dataset, split):
            scene, observation = _first_frame(sim, scene)
            found = perception.frame(scene.camera, observation.rgb, observation.depth)
            for i, o in enumerate(scene.objects):
                if o.material != "glass" or not found:
                    continue
                truth = sim.pose(i)[0][:2]
                errors.append(min(float(np.linalg.norm(np.asarray(d.pose.position[:2]) - truth)) for d in found))
    assert len(errors) >= 5, errors
    assert np.median(errors) <= 0.02, errors


def test_the_tracker_keeps_an_object_that_is_only_partly_seen(small_dataset, sim, perception):
    """An object not held keeps its pose when a sighting is a part of it (the arm over it) or taller than it
    (merged with what is carried over it); a whole sighting moves it; once released it is loose and takes
    its next sighting; a carried move re-anchors the held object over the target."""
    from dataclasses import replace

    from shopvrb2.baselines.clier.perception.pose import Pose
    from shopvrb2.baselines.clier.perception.tracking import MIN_NEW_PIXELS, WHOLE_SHARE, Tracker

    scene, observation = _first_frame(sim, load_episodes(small_dataset, "train")[0])
    found = perception.frame(scene.camera, observation.rgb, observation.depth)
    tracker = Tracker()
    eef = observation.robot.eef_position
    tracks = tracker.update(found, eef)
    big = max(tracks, key=lambda t: t.area)
    assert big.area * WHOLE_SHARE > MIN_NEW_PIXELS
    detection = next(d for d in found if int(d.mask.sum()) == big.area)
    start = big.pose.position

    def moved(d, dx, mask=None, dz=0.0):
        p = d.pose
        return replace(d, mask=d.mask if mask is None else mask,
                       pose=Pose((p.position[0] + dx, p.position[1], p.position[2]), p.yaw,
                                 (p.size[0], p.size[1], p.size[2] + dz)))

    part = detection.mask.copy()
    rows = np.nonzero(part.any(axis=1))[0]
    part[rows[len(rows) // 2]:] = False  # its lower half hidden
    others = [d for d in found if d is not detection]
    assert tracker.update([*others, moved(detection, 0.04, part)], eef)[big.index].pose.position == start
    assert tracker.update([*others, moved(detection, 0.04, dz=0.06)], eef)[big.index].pose.position == start
    whole = tracker.update([*others, moved(detection, 0.02)], eef)[big.index].pose.position
    assert whole[0] == pytest.approx(start[0] + 0.02)
    tracker.grasp(big.index, eef)
    over = (start[0] + 0.03, start[1])  # where a carried move put it
    tracker.carried_over(over, (eef[0] + 0.1, eef[1], eef[2] + 0.1))
    held = tracker.update(others, (eef[0] + 0.1, eef[1], eef[2] + 0.1))[big.index].pose.position
    assert held[:2] == pytest.approx(over)
    tracker.grasp(None, eef)  # released: loose, the next sighting that is not a fragment is taken
    assert tracker.update([*others, moved(detection, 0.05, part)], eef)[big.index].pose.position[0] == pytest.approx(start[0] + 0.05)


def test_an_object_put_down_is_looked_for_where_it_was_put(small_dataset, sim, perception):
    """Released after a successful lower, a track takes a sighting only within PLACED_GATE_M of where it
    was put, and until it is grasped again its sightings move it in x-y only (a bowl set in another is seen
    as one object with it, at the lower one's height); a drop leaves it loose for any sighting."""
    from dataclasses import replace

    from shopvrb2.baselines.clier.perception.pose import Pose
    from shopvrb2.baselines.clier.perception.tracking import GATE_M, PLACED_GATE_M, Tracker

    scene, observation = _first_frame(sim, load_episodes(small_dataset, "train")[0])
    found = perception.frame(scene.camera, observation.rgb, observation.depth)
    eef = observation.robot.eef_position
    big = max(found, key=lambda d: int(d.mask.sum()))

    def sighted(dx, z):
        p = big.pose
        return replace(big, see_through=False, pose=Pose((p.position[0] + dx, p.position[1], z), p.yaw, p.size))

    others = [d for d in found if d is not big]
    for placed in (True, False):
        tracker = Tracker()
        index = next(t.index for t in tracker.update(found, eef) if t.area == int(big.mask.sum()))
        start = tracker.tracks[index].pose.position
        tracker.grasp(index, eef)
        tracker.lowered_to(start[2] + 0.05, eef)  # put down 5 cm up, on something
        put = tracker.update(others, eef)[index].pose.position
        tracker.grasp(None, eef, placed=placed)
        far = (PLACED_GATE_M + GATE_M) / 2
        after = tracker.update([*others, sighted(far, 0.0)], eef)[index].pose.position
        assert (after == put) == placed
        if placed:
            near = tracker.update([*others, sighted(PLACED_GATE_M / 2, 0.0)], eef)[index].pose.position
            assert near[0] == pytest.approx(big.pose.position[0] + PLACED_GATE_M / 2) and near[2] == put[2]
            tracker.grasp(index, eef)
            assert not tracker.tracks[index].placed


def test_a_missed_grasp_makes_the_next_approach_search_around_the_estimate(small_dataset, sim, perception):
    """After close_gripper reports ``grasp_missed``, the approached object's estimates are shifted by the
    retry offsets (never the identical estimate again from the same view), and the agent counts them."""
    from shopvrb2.baselines.clier.vision import RETRY_OFFSETS
    from shopvrb2.evaluator.protocol import primitive
    from shopvrb2.records import PrimitiveResult

    scene, observation = _first_frame(sim, load_episodes(small_dataset, "train")[0])
    view = VisionScene(episode_info(scene, "vision", 0, Budgets()), perception, ())
    view.states(observation)
    first = view.estimate(0)
    approached = observation.model_copy(update={"last_action": primitive("approach", estimate=first),
                                                "result": PrimitiveResult(success=True)})
    view.states(approached)
    sent = {first.position}
    for _ in range(len(RETRY_OFFSETS)):
        missed = observation.model_copy(update={"last_action": primitive("close_gripper"),
                                                "result": PrimitiveResult(success=False, reason="grasp_missed")})
        view.states(missed)
        shifted = view.estimate(0)
        assert shifted.position not in sent
        assert 0.01 <= float(np.linalg.norm(np.subtract(shifted.position[:2], first.position[:2]))) <= 0.035
        sent.add(shifted.position)
        view.states(observation.model_copy(update={"last_action": primitive("approach", estimate=shifted),
                                                   "result": PrimitiveResult(success=True)}))
    assert view.misses == {0: len(RETRY_OFFSETS)} and view.retries == len(RETRY_OFFSETS)


def test_a_round_object_dropped_from_its_grasp_is_approached_turned(small_dataset, sim, perception):
    """A round object's estimate carries yaw 0; after a grasp of it dropped it, the next estimate is turned
    by RETRY_TURN per drop (other grip points around it), counted as a retry."""
    from shopvrb2.baselines.clier.perception.pose import ROUND_SHAPES
    from shopvrb2.baselines.clier.vision import RETRY_TURN
    from shopvrb2.evaluator.protocol import primitive
    from shopvrb2.records import PrimitiveResult

    for scene in load_episodes(small_dataset, "train"):
        scene, observation = _first_frame(sim, scene)
        view = VisionScene(episode_info(scene, "vision", 0, Budgets()), perception, ())
        view.states(observation)
        r = next((o.index for o in view.objects if o.shape in ROUND_SHAPES), None)
        if r is not None:
            break
    assert r is not None
    first = view.estimate(r)
    assert first.orientation == (1.0, 0.0, 0.0, 0.0)
    steps = [(primitive("approach", estimate=first), PrimitiveResult(success=True)),
             (primitive("close_gripper"), PrimitiveResult(success=True)),
             (primitive("lift"), PrimitiveResult(success=False, reason="object_dropped"))]
    for action, result in steps:
        view.states(observation.model_copy(update={"last_action": action, "result": result}))
    assert view.drops == {r: 1} and view.tracker.held is None
    w, _, _, z = view.estimate(r).orientation
    assert 2 * np.arctan2(z, w) == pytest.approx(RETRY_TURN) and view.retries == 1


def test_objects_not_held_rest_on_what_is_under_them(small_dataset):
    """A perceived bottom above the highest top under the footprint goes down to it (the table's 0 where
    nothing is under it); one whose centre is over a container, inside its height, stays (and touches the
    container); one whose box merely grazes a box beside it goes down to the table."""
    from shopvrb2.baselines.clier.perception.pose import Pose
    from shopvrb2.baselines.clier.vision import _stacked

    scene = load_episodes(small_dataset, "train")[0]
    view = VisionScene(episode_info(_sent(scene), "vision", 0, Budgets()), None, ())
    board = Pose((0.4, 0.0, 0.0), 0.0, (0.3, 0.2, 0.02))
    on_board = Pose((0.4, 0.0, 0.05), 0.0, (0.06, 0.06, 0.1))  # seen from above its base
    alone = Pose((0.6, 0.2, 0.03), 0.0, (0.06, 0.06, 0.19))  # a tall object whose base was not seen
    bowl = Pose((0.6, -0.2, 0.0), 0.0, (0.15, 0.15, 0.064))
    can_in_bowl = Pose((0.6, -0.2, 0.03), 0.0, (0.06, 0.06, 0.12))
    box = Pose((0.4, -0.25, 0.0), 0.0, (0.2, 0.1, 0.07))
    behind_box = Pose((0.27, -0.25, 0.032), 0.0, (0.064, 0.064, 0.19))  # its base hidden by the box; boxes 2 mm into each other
    rested = view._resting([board, on_board, alone, bowl, can_in_bowl, box, behind_box])
    assert [p.position[2] for p in rested] == pytest.approx([0.0, 0.02, 0.0, 0.0, 0.03, 0.0, 0.0])
    assert _stacked(0.03, 0.15, 0.0, 0.064) and _stacked(0.02, 0.12, 0.0, 0.02)
    assert not _stacked(0.0, 0.1, 0.0, 0.2)  # side by side on the table


def test_the_held_object_is_never_under_the_gripper(small_dataset, sim, perception):
    """``gripper_over`` as the simulator's flag: the grip site over the perceived footprint and above its top;
    never for the held object (the grip site is between the fingers, inside it, whatever height it was
    perceived with). A planner trained on the state track lowered again and again when it was set."""
    from shopvrb2.evaluator.protocol import primitive
    from shopvrb2.records import PrimitiveResult

    scene, observation = _first_frame(sim, load_episodes(small_dataset, "train")[0])
    view = VisionScene(episode_info(scene, "vision", 0, Budgets()), perception, ())
    states = view.states(observation)
    lo, hi = np.asarray(states[0].aabb_min), np.asarray(states[0].aabb_max)
    centre = (lo + hi) / 2

    def at(z, action=None, result=None):
        robot = observation.robot.model_copy(update={"eef_position": (float(centre[0]), float(centre[1]), z)})
        return observation.model_copy(update={"robot": robot, "last_action": action, "result": result})

    assert view.states(at(float(hi[2]) + 0.05))[0].gripper_over
    assert not view.states(at(float(hi[2]) - 0.01))[0].gripper_over  # inside its box: not over it
    view.states(at(float(hi[2]) + 0.05, primitive("approach", estimate=view.estimate(0)), PrimitiveResult(success=True)))
    held = view.states(at(float(hi[2]) + 0.05, primitive("close_gripper"), PrimitiveResult(success=True)))[0]
    assert held.in_gripper and not held.gripper_over


def test_a_close_after_a_failed_approach_holds_what_is_at_the_grip_site(small_dataset, sim, perception):
    """An approach that answered a collision leaves no approached object, yet the close after it can take
    the object the hand stopped at: the agent holds the object whose footprint holds the grip site, and the
    weight measured next attaches to it (it was measured and lost before)."""
    from shopvrb2.evaluator.protocol import primitive
    from shopvrb2.records import PrimitiveResult

    scene, observation = _first_frame(sim, load_episodes(small_dataset, "train")[0])
    view = VisionScene(episode_info(scene, "vision", 0, Budgets()), perception, ())
    states = view.states(observation)
    target = len(states) - 1
    centre = (np.asarray(states[target].aabb_min) + np.asarray(states[target].aabb_max)) / 2
    robot = observation.robot.model_copy(update={"eef_position": (float(centre[0]), float(centre[1]), float(centre[2]))})
    steps = [(primitive("approach", estimate=view.estimate(target)), PrimitiveResult(success=False, reason="collision")),
             (primitive("close_gripper"), PrimitiveResult(success=True)),
             (primitive("lift"), PrimitiveResult(success=True)),
             (primitive("weigh"), PrimitiveResult(success=True, measured="weight", value=123.0))]
    for action, result in steps:
        states = view.states(observation.model_copy(update={"robot": robot, "last_action": action, "result": result}))
    assert view.tracker.held == target and states[target].in_gripper and states[target].weight_g == 123.0
    far = observation.robot.model_copy(update={"eef_position": (0.0, 0.9, 0.5)})  # over no object: nothing held
    view = VisionScene(episode_info(scene, "vision", 0, Budgets()), perception, ())
    view.states(observation)
    view.states(observation.model_copy(update={"robot": far, "last_action": primitive("close_gripper"),
                                               "result": PrimitiveResult(success=True)}))
    assert view.tracker.held is None


def test_the_table_itself_is_never_an_object(small_dataset, sim, perception):
    """The table's front edge (the rim, level with the top, and the side face under it) was taken for
    objects on most first keyframes by a width-8 segmentation head trained on 584 scenes (371 phantoms on
    100 keyframes, which the planner then tried to grasp; the shipped width-12 head makes none). Points of
    the table's own are no object pixels, while a glass seeing through to the top and the floor seen beyond
    the back edge stay candidates; and the shipped heads put no detection at the rim."""
    from shopvrb2.baselines.clier.perception.segmentation import table_itself
    from shopvrb2.sim.primitives import TABLE_HI, TABLE_LO

    points = np.array([[TABLE_HI[0] - 0.001, 0.0, -0.007],  # the rim row, just under the top's plane
                       [TABLE_HI[0], 0.1, -0.03],  # the side face
                       [0.3, 0.2, -0.4],  # a leg
                       [0.5, 0.0, 0.0],  # the top seen through a glass
                       [0.5, 0.0, 0.002],  # an object's bottom
                       [TABLE_LO[0] - 0.2, 0.0, -0.75]], np.float32)  # the floor beyond the back edge
    assert table_itself(points[None])[0].tolist() == [True, True, True, False, False, False]
    scenes = load_episodes(small_dataset, "test") + load_episodes(small_dataset, "train")[:4]
    detections = 0
    for scene in scenes:
        scene, observation = _first_frame(sim, scene)
        found = perception.frame(scene.camera, observation.rgb, observation.depth)
        detections += len(found)
        at_rim = [d.pose.position for d in found if d.pose.position[0] > TABLE_HI[0] - 0.05]
        assert not at_rim, (scene.scene_id, at_rim)  # objects stand at x <= 0.70 (the table's edge: 0.80)
    assert detections >= 3 * len(scenes)


def test_a_component_a_depth_step_cuts_is_split_in_two():
    """Two objects the network's grouping joined (a can seen against the tray behind it): where a depth
    step of more than STEP_M runs through a component and leaves two parts of SPLIT_PIXELS or more, they
    become two instances; a step around a small part (a handle, a rim) leaves the component whole."""
    from shopvrb2.baselines.clier.perception.segmentation import SPLIT_PIXELS, STEP_M, split_at_depth_steps

    h, w = 20, 30
    v, u = np.indices((h, w), dtype=np.float32)
    points = np.stack([0.5 + 0.0 * u, 0.005 * u, 0.005 * v], -1)  # a flat front 5 mm per pixel
    labels = np.zeros((h, w), np.int32)
    labels[2:18, 2:28] = 1
    behind = (u >= 15)
    points[behind, 0] += STEP_M + 0.05  # the right half lies beyond a step
    split = split_at_depth_steps(labels, points)
    assert set(np.unique(split[labels == 1])) == {1, 2}
    assert (split[2:18, 2:14] == 1).all() and (split[2:18, 16:28] == 2).all()
    assert (split[labels == 0] == 0).all()
    points[behind, 0] -= STEP_M + 0.05
    small = (u >= 24) & (v < 6)  # a part of (4 x 4 =) 16 pixels inside the component
    assert (small & (labels == 1)).sum() < SPLIT_PIXELS
    points[small, 0] += STEP_M + 0.05
    assert (split_at_depth_steps(labels, points)[labels == 1] == 1).all()


def test_a_filter_the_perceived_attributes_miss_takes_the_likeliest_object(small_dataset, sim, perception):
    """A program whose colour, material or name filter selects none of the perceived objects runs once that
    value is given to the object the attribute head found likeliest to have it (at least RELABEL_MIN_P);
    the agent keeps the relabel and counts it; with no object likely enough the program still fails."""
    from shopvrb2.baselines.clier.graph import SceneGraph
    from shopvrb2.baselines.clier.vision import RELABEL_MIN_P
    from shopvrb2.programs import Status, nodes_from_strings

    for scene in load_episodes(small_dataset, "train")[:6]:  # a scene where an unseen value is likely enough
        scene, observation = _first_frame(sim, scene)
        view = VisionScene(episode_info(scene, "vision", 0, Budgets()), perception, ())
        graph = SceneGraph(view.objects) if view.states(observation) else None
        p, index, attribute, value = max(
            (q, i, a, v) for a in ("colour", "material", "name") for i, d in view.probabilities.items()
            for v, q in d[a].items() if v not in {getattr(o, a) for o in view.objects})
        if p >= RELABEL_MIN_P:
            break
    assert p >= RELABEL_MIN_P, "no scene of six has an unperceived value the heads find likely enough"
    program = nodes_from_strings(["scene", f"filter_{attribute}[{value}]", "pick_up"])
    assert graph.run(program).status == Status.FAILURE
    assert view.relabelled(program, graph.executor_graph()) == [(index, attribute, value)]
    unlikely = min((max(d["colour"][c] for d in view.probabilities.values()), c) for c in perception.labels["colour"])
    if unlikely[0] < RELABEL_MIN_P:
        assert view.relabelled(nodes_from_strings(["scene", f"filter_colour[{unlikely[1]}]", "pick_up"]),
                               graph.executor_graph()) == []
    agent = ClierAgent(SHIPPED)
    agent.reset(episode_info(scene, "vision", 0, Budgets()))
    agent.program = program
    action = agent.act(observation)
    assert action.kind == "primitive" and agent.stats["relabel"] == 1
    assert getattr(next(o for o in agent.graph.objects if o.index == index), attribute) == value


def test_an_estimate_with_no_object_there_is_searched_nearer_the_camera(small_dataset, sim, perception):
    """A move answered ``bad_target`` shifts the sightings of an object perceived as glass NOT_THERE_STEPS
    nearer the camera along the line of sight (a wine glass whose stem the segmentation missed is placed
    too far), step by step, counted as retries; an opaque object stays where its depth puts it."""
    from shopvrb2.baselines.clier.vision import NOT_THERE_STEPS
    from shopvrb2.evaluator.protocol import primitive
    from shopvrb2.records import PrimitiveResult

    for scene in load_episodes(small_dataset, "train"):
        scene, observation = _first_frame(sim, scene)
        view = VisionScene(episode_info(scene, "vision", 0, Budgets()), perception, ())
        view.states(observation)
        glass = next((o.index for o in view.objects if o.material == "glass"), None)
        opaque = next((o.index for o in view.objects if o.material != "glass"), None)
        if glass is not None and opaque is not None:
            break
    assert glass is not None and opaque is not None
    camera = np.asarray(scene.camera.position[:2])

    def not_there(index):
        sent = view.estimate(index)
        view.states(observation.model_copy(update={"last_action": primitive("move", estimate=sent),
                                                   "result": PrimitiveResult(success=False, reason="bad_target")}))
        return np.asarray(sent.position[:2]), np.asarray(view.estimate(index).position[:2])

    first, shifted = not_there(glass)
    assert np.linalg.norm(shifted - first) == pytest.approx(NOT_THERE_STEPS[0], abs=2e-3)
    assert np.linalg.norm(shifted - camera) < np.linalg.norm(first - camera)  # nearer the camera, on its line
    (ax, ay), (bx, by) = first - camera, shifted - camera
    assert abs(ax * by - ay * bx) / np.linalg.norm(first - camera) < 2e-3
    _, again = not_there(glass)
    assert np.linalg.norm(again - first) == pytest.approx(NOT_THERE_STEPS[1], abs=2e-3)
    assert view.retries == 2
    before, after = not_there(opaque)
    assert np.allclose(before, after) and view.retries == 2


def _tracked_largest(small_dataset, sim, perception):
    """A tracker after the first keyframe of a train scene, its largest track, that track's detection, all the
    detections and the grip site."""
    from shopvrb2.baselines.clier.perception.tracking import Tracker

    scene, observation = _first_frame(sim, load_episodes(small_dataset, "train")[0])
    found = perception.frame(scene.camera, observation.rgb, observation.depth)
    tracker = Tracker()
    eef = observation.robot.eef_position
    track = max(tracker.update(found, eef), key=lambda t: t.area)
    return tracker, track, next(d for d in found if int(d.mask.sum()) == track.area), found, eef


def test_a_see_through_sighting_moves_its_track_in_x_y_only(small_dataset, sim, perception):
    """A see-through detection is placed as if on the table; the track keeps the height the agent's actions
    gave it (a glass bowl lowered into another) and takes the sighting's x-y; a measured sighting moves it
    in height too."""
    from dataclasses import replace

    from shopvrb2.baselines.clier.perception.pose import Pose

    tracker, track, detection, found, eef = _tracked_largest(small_dataset, sim, perception)
    x, y, _ = track.pose.position
    track.pose = Pose((x, y, 0.04), track.pose.yaw, track.pose.size)  # lowered onto something
    others = [d for d in found if d is not detection]
    seen = replace(detection, see_through=True, pose=Pose((x + 0.01, y, 0.0), detection.pose.yaw, detection.pose.size))
    moved = tracker.update([*others, seen], eef)[track.index].pose.position
    assert moved == pytest.approx((x + 0.01, y, 0.04))
    measured = replace(seen, see_through=False)
    assert tracker.update([*others, measured], eef)[track.index].pose.position[2] == 0.0


def test_an_object_in_a_tray_stands_in_it(small_dataset):
    """A bowl whose centre lies in a baking tray's footprint, its bottom level with the tray's (the tray's
    floor is below its rim), stands in the tray: raised off the table, touching it; a can beside a turned
    board, inside the board's world box but not its own footprint, stays on the table."""
    from shopvrb2.baselines.clier.perception.pose import Pose
    from shopvrb2.baselines.clier.vision import ON_TABLE_M

    scene = load_episodes(small_dataset, "train")[0]
    view = VisionScene(episode_info(_sent(scene), "vision", 0, Budgets()), None, ())
    tray = Pose((0.55, -0.12, 0.0), 0.0, (0.3, 0.2, 0.03))
    bowl = Pose((0.56, -0.13, 0.0), 0.0, (0.12, 0.12, 0.075))
    board = Pose((0.4, 0.2, 0.0), np.pi / 4, (0.3, 0.06, 0.02))
    can = Pose((0.4 + 0.08, 0.2 - 0.08, 0.0), 0.0, (0.05, 0.05, 0.12))  # beside the board's long side
    rested = view._resting([tray, bowl, board, can])
    assert view.within == {1: 0}
    assert rested[1].position[2] == pytest.approx(ON_TABLE_M) and rested[3].position[2] == 0.0


def test_a_sighting_that_grows_a_little_at_a_time_is_still_merged(small_dataset, sim, perception):
    """The merged test compares a sighting's height with the track's when it was first taken since it last
    moved: sightings each under MERGED_M taller than the last cannot grow a tray under a bowl set on it."""
    from dataclasses import replace

    from shopvrb2.baselines.clier.perception.pose import Pose
    from shopvrb2.baselines.clier.perception.tracking import MERGED_M

    tracker, track, detection, found, eef = _tracked_largest(small_dataset, sim, perception)
    others = [d for d in found if d is not detection]
    height = detection.pose.size[2]

    def taller(dz):
        p = detection.pose
        return replace(detection, pose=Pose(p.position, p.yaw, (p.size[0], p.size[1], height + dz)))

    assert tracker.update([*others, taller(0.8 * MERGED_M)], eef)[track.index].pose.size[2] == pytest.approx(height + 0.8 * MERGED_M)
    assert tracker.update([*others, taller(1.6 * MERGED_M)], eef)[track.index].pose.size[2] == pytest.approx(height + 0.8 * MERGED_M)


def test_a_small_detection_the_heads_are_unsure_of_is_no_object(small_dataset, sim, perception):
    """At the first keyframe a detection under UNSURE_PIXELS whose attributes average under
    UNSURE_CONFIDENCE is a fragment and gets no track; the same detection named confidently is an object."""
    from dataclasses import replace

    from shopvrb2.baselines.clier.perception.tracking import UNSURE_CONFIDENCE, UNSURE_PIXELS, Tracker

    scene, observation = _first_frame(sim, load_episodes(small_dataset, "train")[0])
    found = perception.frame(scene.camera, observation.rgb, observation.depth)
    eef = observation.robot.eef_position
    seen = len(Tracker().update(found, eef))
    small = next(d for d in found if 80 <= int(d.mask.sum()) < UNSURE_PIXELS or int(d.mask.sum()) >= UNSURE_PIXELS)
    mask = small.mask.copy()
    if int(mask.sum()) >= UNSURE_PIXELS:  # cut it down to a fragment's size
        keep = np.flatnonzero(mask.ravel())[:UNSURE_PIXELS // 2]
        mask = np.zeros_like(mask)
        mask.ravel()[keep] = True
    fragment = replace(small, mask=mask, confidence={k: UNSURE_CONFIDENCE - 0.2 for k in small.confidence})
    sure = replace(fragment, confidence={k: 0.99 for k in small.confidence})
    others = [d for d in found if d is not small]
    assert len(Tracker().update([*others, fragment], eef)) == seen - 1
    assert len(Tracker().update([*others, sure], eef)) == seen


# --- YCB-VRB: its own heads, chosen by the episode's dataset ---------------------------------------------

YCB_RECALL_FLOOR, YCB_NAME_FLOOR = 0.75, 0.8  # floors that catch a broken module (figures: docs/baselines.md)


@pytest.fixture(scope="module")
def ycb_keyframes(tmp_path_factory):
    """Two YCB-VRB scenes of a seed the training never used, with demonstration keyframes as the evaluator
    sends them (320x240 PNG)."""
    from shopvrb2.generators.config import GenerateConfig, SceneSettings
    from shopvrb2.generators.pipeline import generate

    out = tmp_path_factory.mktemp("ycb") / "ycb"
    generate(GenerateConfig(dataset="ycb-vrb", scenes=2, seed=11, split_ratios=(1.0, 0.0, 0.0), shard_size=2,
                            keyframe_format="png", scene=SceneSettings(width=320, height=240)), out, workers=0)
    return out


def test_shipped_ycb_heads_detect_and_name_ycb_objects(ycb_keyframes):
    from shopvrb2.catalog import get_object_set

    agent = ClierAgent(SHIPPED)
    perception = agent.perception("ycb-vrb")
    assert perception is not agent.perception("shop-vrb2")
    assert perception.labels["name"] == sorted({o.name for o in get_object_set("ycb-vrb").objects})
    assert "cracker box" not in agent.perception("shop-vrb2").labels["name"]
    truth, found, matches = _matched(perception, ycb_keyframes, every=3)
    right = sum(d.attributes["name"] == frame.objects[i].name for frame, i, d in matches)
    assert len(truth) >= 4 and sum(map(len, truth)) >= 16
    assert recall_at(truth, found) >= YCB_RECALL_FLOOR
    assert right / len(matches) >= YCB_NAME_FLOOR


def test_heads_of_another_dataset_are_refused(tmp_path, monkeypatch):
    """A checkpoint with SHOP-VRB2 heads only: a YCB-VRB episode's agent and the evaluation's check refuse
    it in one line instead of naming YCB objects with SHOP-VRB2 names."""
    import shutil

    from shopvrb2.baselines.clier.agent import CHECKPOINT_ENV
    from shopvrb2.baselines.clier.checkpoint import CheckpointError, perception_folder
    from shopvrb2.baselines.clier.command import configure_evaluation

    monkeypatch.setenv(CHECKPOINT_ENV, str(SHIPPED))  # restored after the test (configure_evaluation sets it)
    for module in ("program", "planner", "segmentation", "attributes"):
        shutil.copytree(SHIPPED / module, tmp_path / module)
    assert perception_folder(tmp_path, "ycb-vrb", "attributes") == tmp_path / "attributes"
    assert perception_folder(SHIPPED, "ycb-vrb", "attributes") == SHIPPED / "ycb-vrb" / "attributes"
    with pytest.raises(CheckpointError, match="cannot name 'ycb-vrb' objects"):
        ClierAgent(tmp_path).perception("ycb-vrb")
    with pytest.raises(CheckpointError, match="cannot name 'ycb-vrb' objects"):
        configure_evaluation(tmp_path, "", "ycb-vrb")
    assert configure_evaluation(tmp_path, "attributes", "ycb-vrb")[1] == ("attributes",)  # granted: not needed
    shop, _ = configure_evaluation(SHIPPED, "", "shop-vrb2")
    assert shop != configure_evaluation(SHIPPED, "", "ycb-vrb")[0]  # the digest names the heads used
