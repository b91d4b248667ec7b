"""The words instructions are made of, read from the data files: every attribute value of the object sets,
each word that may stand for it in text (synonyms, plurals), and each task family's text variants.

scripts/gen_docs.py writes these into docs/templates.md, so an instruction parser can be written from the
docs alone and the table cannot drift from the generator.
"""

from __future__ import annotations

from dataclasses import dataclass

from shopvrb2.catalog import OBJECT_SETS, PALETTE, PALETTE_COLOUR, get_object_set
from shopvrb2.generators.language import SYNONYMS, plural
from shopvrb2.generators.templates import PARAM_VALUES, builtin_templates, extension_names


@dataclass(frozen=True)
class Word:
    """One attribute value: the canonical value (as in programs and ``VisibleObject``) and its written forms."""

    attribute: str  # name, colour or material
    value: str
    synonyms: tuple[str, ...]
    plurals: tuple[str, ...]  # names only: the value's and its synonyms' plurals ('sets' of objects)
    datasets: tuple[str, ...]


def _values(dataset: str) -> dict[str, set[str]]:
    found: dict[str, set[str]] = {"name": {"object"}, "colour": set(), "material": set()}
    for spec in get_object_set(dataset).objects:
        found["name"].add(spec.name)
        for look in (spec.default, spec.alternative):
            if look is not None:
                found["material"].add(look.material)
                found["colour"].update(PALETTE if look.colour == PALETTE_COLOUR else {look.colour})
    return found


def vocabulary() -> list[Word]:
    """Every name, colour and material of the registered object sets ('object' is the noun of a descriptor
    without a name), sorted by attribute and value."""
    by_value: dict[tuple[str, str], list[str]] = {}
    for dataset in OBJECT_SETS:
        for attribute, values in _values(dataset).items():
            for value in values:
                by_value.setdefault((attribute, value), []).append(dataset)
    words = []
    for attribute in ("name", "colour", "material"):
        for (a, value), datasets in sorted(by_value.items()):
            if a != attribute:
                continue
            synonyms = SYNONYMS[attribute].get(value, ())
            plurals = tuple(plural(w) for w in (value, *synonyms)) if attribute == "name" else ()
            words.append(Word(attribute, value, synonyms, plurals, tuple(datasets)))
    return words


def shared_words(words: list[Word]) -> dict[str, list[str]]:
    """Written forms that belong to more than one attribute ('glass': a material and a name)."""
    owners: dict[str, set[str]] = {}
    for w in words:
        for form in (w.value, *w.synonyms):
            owners.setdefault(form, set()).add(w.attribute)
    return {form: sorted(attrs) for form, attrs in sorted(owners.items()) if len(attrs) > 1}


def parameter_values() -> dict[str, tuple[str, ...]]:
    """The values of the non-object template parameters (table parts, weight and stiffness specifiers)."""
    return dict(PARAM_VALUES)


def family_texts() -> dict[str, tuple[str, ...]]:
    """Each family's text variants, the 10 of Table I and the extensions' (``<SLOT>``, ``[optional]``)."""
    return {t.family: t.texts for t in builtin_templates(tuple(extension_names()))}
