"""state_agent.py: a competent state-track agent, written from docs/ alone.

It parses the instruction with the template files (docs/templates.md: the text variants, the vocabulary),
runs the program it parsed on what it knows of the scene with the library's executor, and plans primitives
from the scene graph of each observation. Run: shopvrb2 evaluate examples/state_agent.py
"""

from __future__ import annotations

import re
from itertools import pairwise

from shopvrb2.evaluator.protocol import answer, done, give_up, primitive
from shopvrb2.generators.templates import builtin_templates
from shopvrb2.generators.vocabulary import vocabulary
from shopvrb2.programs import GraphObject, Status, execute, nodes_from_strings

FINGERS = {-2, -3}  # ObjectState.touching: -1 table, -2/-3 fingers, -4 arm
SLOT_WORDS = {"table_part": "left|right", "weight_specifier": "lightest|heaviest",
              "stiffness_specifier": "softest|hardest"}
OPPOSITE = {"left": "right", "right": "left"}


def text_pattern(text: str, params: dict[str, str]) -> re.Pattern:
    """A template text variant as a regex: ``[optional]`` words may be missing, ``<SLOT>``s are groups."""
    pattern = ""
    for part in re.split(r"(\[[^\]]*\]|<[A-Z0-9]+>)", text):
        if part.startswith("["):
            pattern += rf"(?:{re.escape(part[1:-1])}\b\s*)?"  # whole words: [the] is not in "thermos"
        elif part.startswith("<"):
            name = part[1:-1]
            seen = f"(?P<{name}>" in pattern  # a slot written twice must say the same both times
            pattern += f"(?P={name})" if seen else f"(?P<{name}>{SLOT_WORDS.get(params[name], '.+?')})"
        else:
            pattern += re.escape(part).replace(r"\ ", r"\s*")  # optional words leave single spaces
    return re.compile(pattern, re.IGNORECASE)


def word_table() -> dict[str, dict[str, tuple[str, bool]]]:
    """Written form -> (canonical value, is plural), per attribute, from the generated vocabulary."""
    table: dict[str, dict[str, tuple[str, bool]]] = {"name": {}, "colour": {}, "material": {}}
    for w in vocabulary():
        for form in (w.value, *w.synonyms):
            table[w.attribute][form] = (w.value, False)
        for form in w.plurals:
            table[w.attribute][form] = (w.value, True)
    return table


WORDS = word_table()
TEMPLATES = [(t, [text_pattern(x, t.params) for x in t.texts]) for t in builtin_templates(("stiffness",))]


def noun_phrase(phrase: str) -> tuple[dict[str, str], bool] | None:
    """'red ceramic mugs' -> ({'colour': 'red', 'material': 'ceramic', 'name': 'mug'}, plural)."""
    words = phrase.lower().split()
    for k in range(min(3, len(words)), 0, -1):  # the noun ends the phrase; the longest written form wins
        if " ".join(words[-k:]) in WORDS["name"]:
            name, is_plural = WORDS["name"][" ".join(words[-k:])]
            break
    else:
        return None
    descriptor = {} if name == "object" else {"name": name}
    for word in words[:-k]:  # adjectives: a colour or a material ('glass' before a noun is the material)
        attribute = next((a for a in ("colour", "material") if word in WORDS[a]), None)
        if attribute is None:
            return None
        descriptor[attribute] = WORDS[attribute][word][0]
    return descriptor, is_plural


def parse(instruction: str, objects=None) -> list | None:
    """The program of the first template text that matches and whose noun phrases name objects here (any
    objects, when ``objects`` is None: the vision track has no list of them)."""
    for template, patterns in TEMPLATES:
        for pattern in patterns:
            match = pattern.fullmatch(instruction.strip())
            descriptors = {}
            for name, kind in template.params.items():
                if match is None or kind != "object":
                    continue
                parsed = noun_phrase(match[name])
                members = objects is None or any(parsed and all(getattr(o, a) == v for a, v in parsed[0].items())
                                                 for o in objects)
                if not parsed or not members or parsed[1] != (template.arity(name) == "NON_UNIQUE"):
                    match = None
                else:
                    descriptors[name] = parsed[0]
            if match is not None:
                return nodes_from_strings(program_strings(template.program, match.groupdict(), descriptors))
    return None


def program_strings(tokens, slots: dict[str, str], descriptors: dict[str, dict[str, str]]) -> list[str]:
    """Fill a template program: ``filter:OBJ1`` -> one filter per attribute, ``<TP1>`` -> its value."""
    strings = []
    for token in tokens:
        if token.startswith("filter:"):
            strings += [f"filter_{a}[{v}]" for a, v in descriptors[token.removeprefix("filter:")].items()]
            continue
        filled = re.sub(r"<([A-Z0-9]+)>", lambda m: slots[m[1]].lower(), token)
        strings.append(re.sub(r"opposite:(left|right)", lambda m: OPPOSITE[m[1]], filled))
    return strings


class Agent:
    def reset(self, episode):
        self.objects = episode.objects  # visible attributes: name, colour, material, ...
        self.program = parse(episode.instruction, self.objects)
        self.start_y: list[float] = []

    def act(self, observation):
        if self.program is None:
            return give_up("program_error")
        self.obs = {o.index: o for o in observation.objects}
        if not self.start_y:  # table parts in the program refer to where things were at the start
            self.start_y = [o.position[1] for o in observation.objects]
        graph = [GraphObject(v.index, v.name, v.colour, v.material, self.start_y[v.index],
                             weight_g=self.obs[v.index].weight_g, stiffness=self.obs[v.index].stiffness)
                 for v in self.objects]
        result = execute(self.program, graph)
        if result.status == Status.ANSWER:
            return answer(result.answer)
        if result.status == Status.FAILURE:
            return give_up("program_error")
        held = next((o.index for o in observation.objects if o.in_gripper), None)
        if held is None and observation.robot.gripper_closing:
            return primitive("open_gripper")  # closed on air, or just put something down
        if result.status == Status.SUBGOAL:
            step = self.measure(result.subgoal_target, result.subgoal, held)
        elif result.goal == "pick_up":
            step = self.pick_up(result.target[0], held)
        elif result.goal.startswith("move_to"):
            step = self.move_to(result.goal[8:-1], result.target, held)
        else:
            step = self.stack(result.target, held)
        return step or done()

    # -- planning from the scene graph: each returns the next primitive, or None when the goal holds --

    def reach(self, t):
        o = self.obs[t]
        return primitive("close_gripper") if o.approached else primitive("approach" if o.gripper_over else "move", t)

    def free_hand(self, held):
        return primitive("lower") if self.obs[held].raised else primitive("open_gripper")

    def measure(self, t, what, held):
        if held is not None and held != t:
            return self.free_hand(held)
        if what == "measure_stiffness":
            return primitive("squeeze") if held == t or self.obs[t].approached else self.reach(t)
        if held == t:
            return primitive("weigh") if self.obs[t].raised else primitive("lift")
        return self.reach(t)

    def pick_up(self, t, held):
        if held == t:
            return None if self.obs[t].raised else primitive("lift")
        return self.free_hand(held) if held is not None else self.reach(t)

    def on_side(self, i, side):
        y = self.obs[i].position[1]
        return y < 0 if side == "left" else y > 0

    def move_to(self, side, targets, held):
        if held is not None and held not in targets:
            return self.free_hand(held)
        if held is not None:
            raised = self.obs[held].raised
            if self.on_side(held, side):
                return primitive("lower") if raised else primitive("open_gripper")
            return primitive("move", side=side) if raised else primitive("lift")
        remaining = [t for t in targets if not self.on_side(t, side)]
        return self.reach(remaining[0]) if remaining else None

    def rests_on(self, top, bottom):
        o = self.obs[top]
        return bottom in o.touching and not FINGERS & set(o.touching) and o.position[2] > self.obs[bottom].position[2]

    def stack(self, targets, held):
        for top, bottom in reversed(list(pairwise(targets))):  # bottom level first; targets are top first
            if held != top and self.rests_on(top, bottom):
                continue
            if held is not None and held != top:
                return self.free_hand(held)
            if held != top:
                return self.reach(top)
            if bottom in self.obs[top].touching:
                return primitive("open_gripper")
            if not self.obs[top].raised:
                return primitive("lift")
            (x, y, _), (bx, by, _) = self.obs[top].position, self.obs[bottom].position
            return primitive("lower") if (x - bx) ** 2 + (y - by) ** 2 < 0.02 ** 2 else primitive("move", bottom)
        return None
