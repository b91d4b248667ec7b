"""Held-out phrasings: the slots read back from a program rebuild that program, the re-worded text uses
only held-out frames (never a template's own), and the wording is deterministic per scene."""

from __future__ import annotations

import re

from shopvrb2.generators.instructions import build_program
from shopvrb2.generators.phrasings import heldout_phrasings, rephrase, slots_from_program
from shopvrb2.generators.templates import builtin_templates
from shopvrb2.io.dataset import load_episodes
from shopvrb2.programs import nodes_to_strings


def _frame_pattern(frame: str) -> re.Pattern:
    """A regex matching any realisation of a frame (slots and optional parts free)."""
    text = re.escape(frame)
    text = re.sub(r"\\\[[^\]]*\\\]", ".*", text)
    text = re.sub(r"<[A-Z0-9]+>", ".+", text)
    return re.compile(text.replace(r"\ ", r"\s*"), re.IGNORECASE)


def test_slots_rebuild_the_program_and_the_text_is_held_out(small_dataset):
    templates = {t.family: t for t in builtin_templates()}
    frames = heldout_phrasings()["texts"]
    for scene in load_episodes(small_dataset, "train", images=False):
        template = templates[scene.family]
        slots = slots_from_program(scene.family, scene.program)
        binding = {k: (None, v) if template.params[k] == "object" else v[0] for k, v in slots.items()}
        assert nodes_to_strings(build_program(template, binding)) == nodes_to_strings(scene.program)
        text = rephrase(scene.family, scene.program, 0, scene.index)
        assert text == rephrase(scene.family, scene.program, 0, scene.index)
        assert any(_frame_pattern(f).fullmatch(text) for f in frames[scene.family]), text
        assert not any(_frame_pattern(f).fullmatch(text) for f in template.texts), text


def test_heldout_frames_never_repeat_a_template_frame():
    for template in builtin_templates():
        held = {f.lower() for f in heldout_phrasings()["texts"][template.family]}
        assert not held & {t.lower() for t in template.texts}


def test_a_glass_made_of_glass_is_worded_as_the_generator_words_it():
    """Material and name both 'glass': 'glass tumbler', never 'glass glass' (a bug the held-out split had)."""
    from shopvrb2.records import ProgramNode

    program = [ProgramNode(type="scene"), ProgramNode(type="filter_material", value="glass", inputs=[0]),
               ProgramNode(type="filter_name", value="glass", inputs=[1]), ProgramNode(type="query_weight", inputs=[2])]
    texts = {rephrase("measure_weight_single", program, 0, k, synonyms=False) for k in range(20)}
    assert all("glass tumbler" in t and "glass glass" not in t for t in texts), texts
