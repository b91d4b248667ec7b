"""One evaluation episode, closed loop: the agent picks an action, the robot executes it in MuJoCo, the
keyframe observation goes back, until the agent answers, says done or gives up, or a budget or check ends it.

Every episode ends with one :class:`~shopvrb2.evaluator.codes.ExitCode`. Primitive failures (a missed grasp,
an unreachable target) are reported to the agent in the next observation and the episode goes on, so an
agent can recover; a primitive that does not finish within its step budget is an ``execution_error``
(MuBlE's rule). Success is checked on the ground-truth simulator state (:mod:`shopvrb2.sim.checks`).
"""

from __future__ import annotations

import hashlib
import traceback
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from shopvrb2.evaluator.codes import COMPOSED_FAILURE, GIVE_UP_CODES, ExitCode
from shopvrb2.evaluator.disturb import Disturbance
from shopvrb2.evaluator.grants import granted_truth
from shopvrb2.evaluator.protocol import MalformedAction, parse_action
from shopvrb2.generators.demonstrations import KeyframeCamera
from shopvrb2.records import (
    Action,
    ActionLogEntry,
    AgentAction,
    EpisodeInfo,
    EpisodeResult,
    ObjectState,
    Observation,
    PrimitiveResult,
    RobotState,
    Scene,
    TargetEstimate,
    VisibleObject,
)
from shopvrb2.sim.checks import answer_correct, answer_quantity, goal_achieved
from shopvrb2.sim.primitives import execute
from shopvrb2.sim.simulation import PoseEstimate, Simulation

LOOP_REPEATS = 3  # the same action from the same state this many times is a loop
# What the protocol reports carries sensor noise and is rounded: the arm sags ~0.25 mm per 100 g held, so
# exact proprioception would weigh an object without ``weigh`` (tests/evaluator/test_leakage.py). The noise
# comes from its own stream of the simulator seed (unknown to the agent); it is far below what a plan needs.
POSITION_DIGITS = 3  # m → 1 mm
ANGLE_DIGITS = 3  # rad and quaternion components → 0.001
EEF_NOISE_M, JOINT_NOISE_RAD, QUAT_NOISE, OBJECT_NOISE_M = 0.003, 0.01, 0.005, 0.001  # σ per keyframe
ASSOCIATION_MARGIN = 0.03  # m: an estimate names the object whose footprint (grown by this) holds its position


@dataclass(frozen=True)
class Budgets:
    """Episode limits. ``max_primitives`` defaults to 60 (the longest oracle demonstration is under 50)."""

    max_primitives: int = 60
    loop_repeats: int = LOOP_REPEATS


class AgentFailure(Exception):
    """The agent crashed or hung: ends the episode with ``code``."""

    def __init__(self, code: ExitCode, detail: str) -> None:
        super().__init__(detail)
        self.code, self.detail = code, detail


class AgentLink(Protocol):
    """How the runner talks to an agent: in this process, in a child process, or over ZMQ."""

    def reset(self, episode: EpisodeInfo) -> None: ...

    def act(self, observation: Observation) -> Any: ...


class InProcessAgent:
    """Calls an agent object directly; an exception is an ``agent_crash`` (no time limit in-process)."""

    def __init__(self, agent) -> None:
        self.agent = agent

    def reset(self, episode: EpisodeInfo) -> None:
        self._call(self.agent.reset, episode)

    def act(self, observation: Observation) -> Any:
        return self._call(self.agent.act, observation)

    @staticmethod
    def _call(method, arg):
        try:
            return method(arg)
        except Exception as exc:  # the agent's own bug: the episode ends, the evaluation goes on
            raise AgentFailure(ExitCode.AGENT_CRASH, crash_detail(exc)) from None


def crash_detail(exc: BaseException) -> str:
    """An agent's exception as ``EpisodeResult.detail``: ``Type: message`` on the first line, then its
    traceback from the agent's frame on (``shopvrb2 evaluate`` shows it when every episode crashed)."""
    frames = traceback.extract_tb(exc.__traceback__)[1:]  # the first frame is the harness calling the agent
    trace = "".join(traceback.format_list(frames)).rstrip()
    return f"{type(exc).__name__}: {exc}" + (f"\nTraceback (the agent's frames):\n{trace}" if trace else "")


@dataclass
class _Episode:
    """The running tally of one episode."""

    primitives: int = 0
    failed: int = 0
    measurements: int = 0
    answer: list[float] = field(default_factory=list)
    log: list[ActionLogEntry] = field(default_factory=list)
    seen: Counter = field(default_factory=Counter)
    digest: Any = field(default_factory=hashlib.sha256)


def episode_info(scene: Scene, track: str, agent_seed: int, budgets: Budgets,
                 grants: tuple[str, ...] = ()) -> EpisodeInfo:
    """What the agent is told at the start: never the program, answer, goal or hidden properties (unless a
    grant opens them), never a path or the simulator's seed."""
    objects = [VisibleObject(index=o.index, name=o.name, shape=o.shape, size=o.size, material=o.material, colour=o.colour)
               for o in scene.objects] if track == "state" else []
    return EpisodeInfo(scene_id=scene.scene_id, dataset=scene.dataset, split=scene.split, index=scene.index,
                       seed=agent_seed, instruction=scene.instruction, track=track, max_primitives=budgets.max_primitives,
                       camera=scene.camera, objects=objects, granted=granted_truth(scene, grants))


def _round(values, digits: int) -> tuple:
    return tuple(round(float(v), digits) for v in values)


def protocol_robot(state: RobotState, rng: np.random.Generator) -> RobotState:
    """Proprioception as the protocol reports it: noisy, rounded (see ``EEF_NOISE_M``), no force reading."""
    quat = np.asarray(state.eef_orientation) + rng.normal(0.0, QUAT_NOISE, 4)
    return state.model_copy(update={
        "eef_position": _round(np.asarray(state.eef_position) + rng.normal(0.0, EEF_NOISE_M, 3), POSITION_DIGITS),
        "eef_orientation": _round(quat / np.linalg.norm(quat), ANGLE_DIGITS),
        "gripper_opening": round(max(0.0, state.gripper_opening + float(rng.normal(0.0, OBJECT_NOISE_M))), POSITION_DIGITS),
        "arm_qpos": list(_round(np.asarray(state.arm_qpos) + rng.normal(0.0, JOINT_NOISE_RAD, len(state.arm_qpos)),
                                ANGLE_DIGITS))})


def protocol_objects(states: list[ObjectState], rng: np.random.Generator) -> list[ObjectState]:
    """The scene graph as the protocol reports it: each pose (and its box with it) shifted by noise, rounded."""
    seen = []
    for o in states:
        shift = rng.normal(0.0, OBJECT_NOISE_M, 3)
        quat = np.asarray(o.orientation) + rng.normal(0.0, QUAT_NOISE, 4)
        seen.append(o.model_copy(update={"position": _round(np.asarray(o.position) + shift, POSITION_DIGITS),
                                         "orientation": _round(quat / np.linalg.norm(quat), ANGLE_DIGITS),
                                         "aabb_min": _round(np.asarray(o.aabb_min) + shift, POSITION_DIGITS),
                                         "aabb_max": _round(np.asarray(o.aabb_max) + shift, POSITION_DIGITS)}))
    return seen


def observation_noise(seed: int) -> np.random.Generator:
    """The proprioception noise stream of an episode (its own stream of the simulator seed)."""
    return np.random.default_rng(np.random.SeedSequence([seed, 0x9209]))


def observe(sim: Simulation, track: str, step: int, action: AgentAction | None, result: PrimitiveResult | None,
            frames: KeyframeCamera | None, grants: tuple[str, ...], noise: np.random.Generator) -> Observation:
    """The keyframe observation of the track: the scene graph (state) or RGB-D (vision), with proprioception
    (no force reading: ``weigh`` is the only scale)."""
    robot = protocol_robot(sim.robot_state(), noise)
    if track == "state":
        return Observation(step=step, track=track, sim_time=round(sim.sim_time, 4), robot=robot,
                           last_action=action, result=result, objects=protocol_objects(sim.object_states(), noise))
    rgb, depth = frames.frames() if frames is not None else (b"", b"")  # no frames: a replay needs none
    return Observation(step=step, track=track, sim_time=round(sim.sim_time, 4), robot=robot,
                       last_action=action, result=result, rgb=rgb, depth=depth,
                       granted_objects=sim.object_states() if "poses" in grants else [])


def estimate_to_pose(estimate: TargetEstimate) -> PoseEstimate:
    """The pose and world box the controller plans with, from an agent's estimate."""
    w, x, y, z = estimate.orientation
    rotation = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                         [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                         [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
    sx, sy, sz = estimate.size
    corners = np.array([[a * sx / 2, b * sy / 2, c * sz] for a in (-1, 1) for b in (-1, 1) for c in (0, 1)])
    world = corners @ rotation.T + np.asarray(estimate.position)
    return PoseEstimate(np.asarray(estimate.position, dtype=np.float64), float(np.arctan2(rotation[1, 0], rotation[0, 0])),
                        world.min(axis=0), world.max(axis=0))


def associate(sim: Simulation, estimate: TargetEstimate) -> int | None:
    """The object an estimate refers to: the one of that category whose footprint holds the estimated
    position (else any object's), nearest first; None if no footprint holds it."""
    xy = np.asarray(estimate.position[:2])
    candidates = []
    for i in range(sim.count):
        lo, hi = sim.aabb(i)
        if np.all(xy >= lo[:2] - ASSOCIATION_MARGIN) and np.all(xy <= hi[:2] + ASSOCIATION_MARGIN):
            same = sim.scene.objects[i].name == estimate.category
            candidates.append((not same, float(np.linalg.norm(sim.pose(i)[0][:2] - xy)), i))
    return min(candidates)[2] if candidates else None


def _state_key(sim: Simulation) -> tuple:
    """A coarse signature of the state (1 cm), to tell a repeated action without progress."""
    objects = tuple(tuple(np.round(sim.pose(i)[0] * 100).astype(int).tolist()) for i in range(sim.count))
    hand = tuple(np.round(sim.robot.eef_pose()[0] * 100).astype(int).tolist())
    measured = tuple(sorted((p, i) for p, values in sim.measured.items() for i in values))
    return sim.held_object(), objects, hand, measured


def _to_sim_action(sim: Simulation, action: AgentAction) -> tuple[Action, PoseEstimate | None]:
    if action.estimate is None:
        return Action(primitive=action.primitive, target=action.target, side=action.side), None
    target = associate(sim, action.estimate)
    return Action(primitive=action.primitive, target=-1 if target is None else target), estimate_to_pose(action.estimate)


def _execute(sim: Simulation, action: AgentAction) -> PrimitiveResult:
    sim_action, estimate = _to_sim_action(sim, action)
    if estimate is not None and sim_action.target < 0 and action.primitive in ("move", "approach"):
        return PrimitiveResult(success=False, reason="bad_target", detail=_bad_target(sim, action))
    if estimate is not None and sim_action.target >= 0:
        sim.estimates[sim_action.target] = estimate
    try:
        result = execute(sim, sim_action)
    finally:
        sim.estimates.clear()
    if result.reason == "bad_target" and not result.detail:
        result = result.model_copy(update={"detail": _bad_target(sim, action)})
    return result


def _bad_target(sim: Simulation, action: AgentAction) -> str:
    """Why a primitive's target is not one, in words the agent can act on."""
    if action.estimate is not None:
        x, y = action.estimate.position[:2]
        return f"no object's footprint (grown by {ASSOCIATION_MARGIN * 100:g} cm) holds the estimate at ({x:.3f}, {y:.3f})"
    if action.target >= sim.count:
        return f"no object {action.target}: this scene has objects 0-{sim.count - 1}"
    if action.target >= 0 and action.target == sim.held_object():
        return f"object {action.target} is the one held: move it over another object or to a side"
    if action.target < 0 and not action.side:
        return f"{action.primitive} needs a target object" + (" or a side" if action.primitive == "move" else "")
    return f"{action} cannot be done with this target"


def _finish(scene: Scene, action: AgentAction, sim: Simulation, track: str) -> tuple[ExitCode, str]:
    """The code of a terminal action (answer, done, give up) on the ground-truth state. On the vision track
    an agent is never told the objects' indices, so several values are compared in ascending order. A
    composed task (a measurement, then an action: level 6) ends with the answer, given once its goal holds."""
    query, composed = not scene.goal, bool(scene.goal and scene.answer)
    if action.kind == "give_up":
        return GIVE_UP_CODES[action.reason], "the agent gave up"
    if action.kind == "answer":
        if not query and not composed:
            return ExitCode.TASK_FAILURE, "answered an action task"
        values, truth = list(action.values), list(scene.answer)
        if track == "vision":
            values, truth = sorted(values), sorted(truth)
        ok = answer_correct(values, truth, answer_quantity(scene.program))
        if composed and ok:  # a measurement, then an action: the answer counts with the goal holding
            achieved = goal_achieved(sim, scene.goal, list(scene.target))
            return (ExitCode.TASK_SUCCESS, "answered") if achieved else (ExitCode.TASK_FAILURE, COMPOSED_FAILURE)
        return (ExitCode.CORRECT_ANSWER if ok else ExitCode.INCORRECT_ANSWER), "answered"  # no truth in results
    if query or composed:
        return ExitCode.INCORRECT_ANSWER, "said done on a query without answering"
    ok = goal_achieved(sim, scene.goal, list(scene.target))
    return (ExitCode.TASK_SUCCESS if ok else ExitCode.TASK_FAILURE), "said done"


def run_episode(sim: Simulation, scene: Scene, agent: AgentLink, *, track: str, seed: int, budgets: Budgets = Budgets(),
                disturbance: Disturbance | None = None, frames: KeyframeCamera | None = None,
                agent_seed: int = 0, grants: tuple[str, ...] = (), on_keyframe: Callable[[], None] | None = None,
                ) -> tuple[EpisodeResult, list[ActionLogEntry]]:
    """Run ``agent`` on ``scene`` (with its ground truth) from the scene's initial state; return the result
    and the agent's action log. ``seed`` seeds the simulator (sensor noise), ``agent_seed`` is what the agent
    is told; ``grants`` are the ground-truth grants open to it. ``on_keyframe`` is called at every keyframe
    (to record a rollout)."""
    sim.reset(scene, seed)
    if disturbance is not None:
        disturbance.start(sim)
    tally = _Episode()
    tally.digest.update(sim.state_digest())
    code, detail = _loop(sim, scene, agent, track, agent_seed, budgets, disturbance, frames, grants, tally,
                         on_keyframe or (lambda: None), observation_noise(seed))
    if disturbance is not None:
        disturbance.finish(sim)
        detail = f"{detail} [{disturbance.note or 'not triggered'}]"
    result = EpisodeResult(
        scene_id=scene.scene_id, index=scene.index, split=scene.split, family=scene.family, track=track, seed=seed,
        disturbance=disturbance.kind if disturbance else "", code=code.value, success=code.success, detail=detail,
        primitives=tally.primitives, failed_primitives=tally.failed, measurements=tally.measurements,
        answer=tally.answer, sim_seconds=round(sim.sim_time, 3), digest=tally.digest.hexdigest())
    return result, tally.log


def _loop(sim, scene, agent, track, agent_seed, budgets, disturbance, frames, grants, tally,
          on_keyframe, noise) -> tuple[ExitCode, str]:
    try:
        agent.reset(episode_info(scene, track, agent_seed, budgets, grants))
        on_keyframe()
        observation = observe(sim, track, 0, None, None, frames, grants, noise)
        for step in range(1, budgets.max_primitives + 2):
            try:
                action = parse_action(agent.act(observation), track)
            except MalformedAction as exc:
                return ExitCode.MALFORMED_ACTION, str(exc)
            tally.log.append(ActionLogEntry(scene_id=scene.scene_id, step=step, action=action, digest=""))
            if action.kind != "primitive":
                tally.answer = list(action.values)
                code = _finish(scene, action, sim, track)
                tally.log[-1] = tally.log[-1].model_copy(update={"digest": tally.digest.hexdigest()})
                return code
            if tally.primitives >= budgets.max_primitives:
                return ExitCode.TIMEOUT, f"{budgets.max_primitives} primitives used"
            key = (str(action), action.estimate, _state_key(sim))
            tally.seen[key] += 1
            if tally.seen[key] >= budgets.loop_repeats:
                last = observation.result
                why = f" (its result: {last.reason}{': ' + last.detail if last.detail else ''})" if last and last.reason else ""
                return ExitCode.LOOP_DETECTED, f"{action} from the same state {budgets.loop_repeats} times{why}"
            if disturbance is not None:
                disturbance.before_primitive(sim, action, step)
            result = _execute(sim, action)
            if disturbance is not None:
                disturbance.after_primitive(sim, step)
            tally.primitives += 1
            tally.failed += not result.success
            tally.measurements += bool(result.measured) and result.value is not None
            tally.digest.update(sim.state_digest())
            tally.log[-1] = tally.log[-1].model_copy(update={"digest": tally.digest.hexdigest()})
            if sim.unstable():
                return ExitCode.PHYSICS_ERROR, "the simulation went unstable"
            if sim.off_table():
                return ExitCode.PHYSICS_ERROR, f"object {sim.off_table()[0]} fell off the table"
            if result.reason == "timeout":
                return ExitCode.EXECUTION_ERROR, f"{action} did not finish in its step budget"
            on_keyframe()
            observation = observe(sim, track, step, action, result, frames, grants, noise)
        return ExitCode.TIMEOUT, f"{budgets.max_primitives} primitives used"
    except AgentFailure as failure:
        return failure.code, failure.detail
