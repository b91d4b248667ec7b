"""Held-out phrasings: re-word a split's instructions with sentence frames and synonyms the generator
never uses (``templates/heldout/phrasings.yaml``), keeping each scene and its program.

The template's slots are read back from the scene's ground-truth program (the filters give each object's
descriptor, ``filter_weight`` the specifier, ``move_to`` / ``filter_table_part`` the side), then a held-out
frame of the same family is filled in, with a held-out synonym for a value with p = 0.5. Each scene gets
its own generator from ``SeedSequence(seed, scene index)``, so the split is deterministic.
"""

from __future__ import annotations

from functools import cache
from importlib import resources
from pathlib import Path

import numpy as np
import yaml

from shopvrb2.errors import TemplateError
from shopvrb2.generators.language import ATTRIBUTES, SYNONYMS, plural, realise
from shopvrb2.generators.templates import builtin_templates
from shopvrb2.records import ProgramNode

HELDOUT_PATH = "heldout/phrasings.yaml"
SYNONYM_P = 0.5
_OPPOSITE = {"left": "right", "right": "left"}
_FILTERS = {f"filter_{a}": a for a in ATTRIBUTES}


@cache
def _templates() -> tuple:
    """The families' templates, read once (every re-wording needs its family's)."""
    return builtin_templates(("stiffness",))


@cache
def heldout_phrasings(path: str | None = None) -> dict:
    """The held-out frames (by family) and synonyms (by attribute and value)."""
    file = Path(path) if path else Path(str(resources.files("shopvrb2.templates"))) / HELDOUT_PATH
    data = yaml.safe_load(file.read_text())
    if not isinstance(data, dict) or not isinstance(data.get("texts"), dict):
        raise TemplateError(f"{file}: expected 'texts' (family → list of frames) and 'synonyms'")
    return data


def slots_from_program(family: str, program: list[ProgramNode]) -> dict[str, tuple]:
    """The template slots of a family read back from a ground-truth program: an object slot gives its
    descriptor ((attribute, value), ...), a value slot its value."""
    template = next((t for t in _templates() if t.family == family), None)
    if template is None:
        raise TemplateError(f"no template for family {family!r}")
    slots: dict[str, tuple] = {}
    k = 0
    for token in template.program:
        if token.startswith("filter:"):
            descriptor = []
            while k < len(program) and program[k].type in _FILTERS:
                descriptor.append((_FILTERS[program[k].type], program[k].value))
                k += 1
            slots[token[len("filter:"):]] = tuple(sorted(descriptor, key=lambda d: ATTRIBUTES.index(d[0])))
            continue
        node = program[k]
        k += 1
        if "[<" in token or "[opposite:<" in token:
            name = token[token.index("<") + 1:token.index(">")]
            slots[name] = (_OPPOSITE[node.value] if "opposite:" in token else node.value,)
    return slots


def _phrase(descriptor: tuple, is_set: bool, synonyms: dict, rng: np.random.Generator) -> str:
    def word(attr: str, value: str) -> str:
        options = synonyms.get(attr, {}).get(value)
        return options[int(rng.integers(len(options)))] if options and rng.random() < SYNONYM_P else value

    values = dict(descriptor)
    adjectives = [word(a, values[a]) for a in ("colour", "material") if a in values]
    noun = word("name", values.get("name", "object"))
    if noun in adjectives:  # "glass glass" (material and name), as the generator words it: "glass tumbler"
        noun = SYNONYMS["name"][values["name"]][0]
    return " ".join([*adjectives, plural(noun) if is_set else noun])


def rephrase(family: str, program: list[ProgramNode], seed: int, index: int, path: str | None = None,
             synonyms: bool = True) -> str:
    """A held-out wording of the task (family, program) for scene ``index``; ``synonyms=False`` keeps the
    canonical value words (held-out frames only)."""
    data = heldout_phrasings(path)
    rng = np.random.default_rng(np.random.SeedSequence([seed, index]))
    template = next(t for t in _templates() if t.family == family)
    frames = data["texts"].get(family)
    if not frames:
        raise TemplateError(f"held-out phrasings have no frames for family {family!r}")
    frame = frames[int(rng.integers(len(frames)))]
    slots = {}
    for name, value in slots_from_program(family, program).items():
        if template.params[name] == "object":
            table = data.get("synonyms", {}) if synonyms else {}
            slots[name] = _phrase(value, template.arity(name) == "NON_UNIQUE", table, rng)
        else:
            slots[name] = value[0]
    return realise(frame, slots, rng)
