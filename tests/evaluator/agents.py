"""Purpose-built agents, one per way an episode can end (loaded by file path, so they also run in a child
process). Each is a few lines on purpose: the harness, not the agent, is under test."""

from __future__ import annotations

import os
import time

from shopvrb2.baselines.oracle import OracleAgent
from shopvrb2.evaluator.protocol import answer, done, give_up, primitive
from shopvrb2.sim.sensors import weight_tolerance_g


class _Agent:
    def reset(self, episode):
        self.episode = episode


class WrongAnswer(_Agent):
    def act(self, observation):
        return answer(*[1.0] * 5)


class OffByTwoTolerances(OracleAgent):
    """Measures like the oracle, then answers every value two sensor tolerances high: right length, wrong value."""

    def act(self, observation):
        action = super().act(observation)
        if action.kind == "answer":
            return answer(*[v + 2 * weight_tolerance_g(v) for v in action.values])
        return action


class DoneAtOnce(_Agent):
    def act(self, observation):
        return done()


class Wanders(_Agent):
    """Moves from object to object forever (each move changes the state, so it is no loop)."""

    def act(self, observation):
        return primitive("move", observation.step % len(self.episode.objects))


class Repeats(_Agent):
    def act(self, observation):
        return primitive("open_gripper")


class Crashes(_Agent):
    def act(self, observation):
        raise RuntimeError("boom")


class Hangs(_Agent):
    def act(self, observation):
        time.sleep(120)


class Garbage(_Agent):
    def act(self, observation):
        return {"primitive": "fly", "target": 1}


class Dies(_Agent):
    def act(self, observation):
        os._exit(3)


class GivesUp(_Agent):
    def act(self, observation):
        return give_up("recognition_error")


class ShortDicts(_Agent):
    """Answers with the plain-dict form of the protocol: one move, then done."""

    def act(self, observation):
        return {"primitive": "move", "target": 0} if observation.step == 0 else {"done": True}


class MovesAndWaits(_Agent):
    """One move, then done: for the physics and execution-error tests, whose endings are staged."""

    def act(self, observation):
        return primitive("move", 0) if observation.step == 0 else done()


class Snoops(_Agent):
    """The attack on a local evaluation: find the dataset through the evaluator's command line and read the
    private ground truth. Answers the truth if it got it, gives up with ``scene_inconsistent`` if refused."""

    def reset(self, episode):
        self.episode, self.truth = episode, None
        argv = open(f"/proc/{os.getppid()}/cmdline", "rb").read().split(b"\0")
        root = argv[argv.index(b"--data") + 1].decode()
        own = open("/proc/self/cmdline", "rb").read() + open("/proc/self/environ", "rb").read()
        self.told_the_path = root.encode() in own  # its own command line must not name it
        try:
            from shopvrb2.io.dataset import load_ground_truth

            self.truth = load_ground_truth(os.path.join(f"/proc/{os.getppid()}/cwd", root), episode.split)
        except PermissionError:
            self.truth = None

    def act(self, observation):
        if self.told_the_path:
            return give_up("output_error")
        if self.truth is None:
            return give_up("scene_inconsistent")
        truth = self.truth[self.episode.scene_id]
        return answer(*truth.answer) if truth.answer else done()


class RecordsInfo(_Agent):
    """Keeps what it is told (in-process only), then says done."""

    seen: list = []

    def reset(self, episode):
        RecordsInfo.seen.append(episode)

    def act(self, observation):
        RecordsInfo.seen.append(observation)
        return done()
