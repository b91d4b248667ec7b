"""Plurals, the name/material clash, and the generated vocabulary (docs/templates.md) against the data files."""

from __future__ import annotations

import numpy as np
import pytest

from shopvrb2.catalog import OBJECT_SETS, get_object_set
from shopvrb2.generators.language import SYNONYMS, noun_phrase, plural
from shopvrb2.generators.vocabulary import family_texts, shared_words, vocabulary


@pytest.mark.parametrize("noun, plural_form", [
    ("thermos", "thermoses"), ("glass", "glasses"), ("food box", "food boxes"), ("mug", "mugs"), ("dish", "dishes"),
    ("flask", "flasks"), ("baking tray", "baking trays"), ("mustard bottle", "mustard bottles")])
def test_plurals(noun, plural_form):
    assert plural(noun) == plural_form


def test_a_glass_made_of_glass_is_a_glass_tumbler():
    phrases = {noun_phrase((("material", "glass"), ("name", "glass")), False, np.random.default_rng(s)) for s in range(40)}
    assert phrases == {"glass tumbler"}


def test_the_vocabulary_lists_every_catalog_value_and_synonym():
    words = vocabulary()
    listed = {(w.attribute, w.value) for w in words}
    for name in OBJECT_SETS:
        for spec in get_object_set(name).objects:
            assert ("name", spec.name) in listed and ("material", spec.material) in listed
    for attribute, table in SYNONYMS.items():
        for value, synonyms in table.items():
            word = next(w for w in words if (w.attribute, w.value) == (attribute, value))
            assert word.synonyms == synonyms
    assert "clear" not in {s for w in words for s in w.synonyms}  # a verb of the remove family
    assert shared_words(words) == {"glass": ["material", "name"]}
    assert next(w for w in words if w.value == "thermos").plurals[0] == "thermoses"
    assert len(family_texts()) == 12 and all(texts for texts in family_texts().values())
