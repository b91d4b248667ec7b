"""Agents for the agent-experience tests (loaded by file path): each records or does one thing."""

from __future__ import annotations

from shopvrb2.evaluator.protocol import answer, give_up, primitive


class Records:
    """Keeps what it was told (inline runs only), then gives up at once."""

    seen: list = []

    def reset(self, episode):
        Records.seen.append(episode)

    def act(self, observation):
        Records.seen.append(observation)
        return give_up("recognition_error")


class AnswersAList:
    """Answers with a list, as ``answer([a, b])``."""

    def reset(self, episode):
        pass

    def act(self, observation):
        return answer([1.0, 2.0])


class MovesToObject17:
    """Moves to an object that does not exist, then stops on the result it got."""

    last_result = None

    def reset(self, episode):
        pass

    def act(self, observation):
        if observation.result is not None:
            self.last_result = observation.result
            return give_up("program_error")
        return primitive("move", 17)


class RetriesObject17:
    """Moves to a missing object again and again."""

    def reset(self, episode):
        pass

    def act(self, observation):
        return primitive("move", 17)


class CrashesInAHelper:
    """Raises two frames deep, so the traceback has the agent's own lines."""

    def reset(self, episode):
        pass

    def act(self, observation):
        return self.plan(observation)

    def plan(self, observation):
        raise ValueError(f"no plan at step {observation.step}")


class MovesThenCrashes:
    """One valid primitive, then a crash: the agent did act."""

    def reset(self, episode):
        pass

    def act(self, observation):
        if observation.step == 0:
            return primitive("move", 0)
        raise RuntimeError("lost")
