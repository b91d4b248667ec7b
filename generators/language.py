"""Referring expressions and text realisation: minimal descriptors, plurals, synonyms, optional words.

A descriptor is a set of (attribute, value) pairs over colour, material and name. A single object is
referred to by a *minimal unique* descriptor (the fewest attributes that pick out only it); a set by a
*minimal shared* descriptor (the fewest attributes whose matches are exactly that set, of two or more).
"""

from __future__ import annotations

import itertools
import re

import numpy as np

from shopvrb2.programs.executor import GraphObject

ATTRIBUTES = ("colour", "material", "name")
Descriptor = tuple[tuple[str, str], ...]  # ((attribute, value), ...) in ATTRIBUTES order

#: words a value may be replaced with in text, per attribute (the program keeps the canonical value); not
#: "clear" for transparent: it is also a verb of the remove family ("Clear the left part of the table ...")
SYNONYMS: dict[str, dict[str, tuple[str, ...]]] = {
    "name": {"mug": ("cup",), "plate": ("dish",), "thermos": ("flask", "vacuum flask"), "soda can": ("can", "drink can"),
             "chopping board": ("cutting board",), "baking tray": ("baking sheet", "oven tray"),
             "food box": ("food container",), "wine glass": ("stemmed glass",), "glass": ("tumbler",),
             "object": ("item", "thing"), "coffee can": ("coffee tin",), "soup can": ("soup tin",), "tuna can": ("tuna tin",)},
    "colour": {"gray": ("grey",), "transparent": ("see-through",), "metallic": ("silver",)},
    "material": {"wooden": ("wood",)},
}
SYNONYM_P = 0.3
OPTIONAL_P = 0.5


def matches(obj: GraphObject, descriptor: Descriptor) -> bool:
    return all(getattr(obj, attr) == value for attr, value in descriptor)


def descriptor_of(obj: GraphObject, attrs: tuple[str, ...]) -> Descriptor:
    return tuple((a, getattr(obj, a)) for a in attrs)


def unique_descriptors(obj: GraphObject, graph: list[GraphObject]) -> list[Descriptor]:
    """All minimal-length descriptors that match ``obj`` and no other object (empty if none exists)."""
    for k in range(1, len(ATTRIBUTES) + 1):
        found = [d for attrs in itertools.combinations(ATTRIBUTES, k)
                 if [o.index for o in graph if matches(o, d := descriptor_of(obj, attrs))] == [obj.index]]
        if found:
            return found
    return []


def shared_descriptors(graph: list[GraphObject]) -> list[tuple[tuple[int, ...], Descriptor]]:
    """(set, descriptor) pairs: each set of ≥ 2 objects that some descriptor matches exactly, with its
    minimal descriptors (a descriptor is dropped when a shorter one matches the same set)."""
    best: dict[tuple[int, ...], list[Descriptor]] = {}
    for k in range(1, len(ATTRIBUTES) + 1):
        for attrs in itertools.combinations(ATTRIBUTES, k):
            for d in sorted({descriptor_of(o, attrs) for o in graph}):
                members = tuple(o.index for o in graph if matches(o, d))
                if len(members) < 2:
                    continue
                if members not in best:
                    best[members] = [d]
                elif len(best[members][0]) == k:
                    best[members].append(d)
    return [(members, d) for members, ds in sorted(best.items()) for d in ds]


def _word(attribute: str, value: str, rng: np.random.Generator) -> str:
    options = SYNONYMS[attribute].get(value)
    if options and rng.random() < SYNONYM_P:
        return options[int(rng.integers(len(options)))]
    return value


def plural(noun: str) -> str:
    """'mug' -> 'mugs', 'glass' -> 'glasses', 'thermos' -> 'thermoses', 'food box' -> 'food boxes'."""
    if noun.endswith(("s", "x", "z", "ch", "sh")):
        return noun + "es"
    return noun[:-1] + "ies" if noun.endswith("y") and noun[-2:-1] not in "aeiou" else noun + "s"


def noun_phrase(descriptor: Descriptor, is_set: bool, rng: np.random.Generator) -> str:
    """'red ceramic mug', 'glass object'; for sets the plural: 'red objects', 'wine glasses'."""
    values = dict(descriptor)
    adjectives = [_word(a, values[a], rng) for a in ("colour", "material") if a in values]
    noun = _word("name", values.get("name", "object"), rng)
    if noun in adjectives:  # "glass glass" (material and name): the name takes its synonym, "glass tumbler"
        noun = SYNONYMS["name"][values["name"]][0]
    return " ".join([*adjectives, plural(noun) if is_set else noun])


def realise(text: str, slots: dict[str, str], rng: np.random.Generator) -> str:
    """Fill ``<SLOT>``s, keep each ``[optional]`` part with p = 0.5, tidy spaces and capitalise."""
    for name, value in slots.items():
        text = text.replace(f"<{name}>", value)
    text = re.sub(r"\[([^\[\]]*)\]", lambda m: m.group(1) if rng.random() < OPTIONAL_P else "", text)
    text = re.sub(r"\s+", " ", text).strip()
    text = re.sub(r"\s+([.,?!])", r"\1", text)
    return text[0].upper() + text[1:]


def word_count(text: str) -> int:
    return len(re.findall(r"[A-Za-z0-9'-]+", text))
