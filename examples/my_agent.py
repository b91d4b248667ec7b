"""my_agent.py: weigh the object the instruction describes, then answer. Run: shopvrb2 evaluate my_agent"""

from shopvrb2.evaluator.protocol import answer, done, primitive
from shopvrb2.generators.language import SYNONYMS  # the other words instructions use ("vacuum flask")


class Agent:
    def reset(self, episode):
        text = episode.instruction.lower()
        said = lambda a, v: any(w in text for w in (v, *SYNONYMS[a].get(v, ())))  # noqa: E731
        matches = {o.index: sum(said(a, getattr(o, a)) for a in SYNONYMS) for o in episode.objects}
        self.target = max(matches, key=matches.get)  # the object whose attributes the instruction names most
        self.plan = iter(["move", "approach", "close_gripper", "lift", "weigh"])

    def act(self, observation):
        result = observation.result  # how the last primitive ended (None at the start)
        if result is not None and not result.success:
            return done()  # no recovery in this example
        if result is not None and result.measured == "weight":
            return answer(result.value)  # grams
        step = next(self.plan, None)
        return primitive(step, self.target) if step else done()
