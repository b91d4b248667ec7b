"""Generalisation levels: extra test splits, each defined in ``templates/heldout/levels.yaml``, that hold
something out of every other split (attribute combinations, phrasings) or change the scenes (clutter) or
the tasks (compositions of two families, generators/compositions.py).

A level is a private test split named after it. :func:`policy_for` says how a split's object sets are
drawn when levels are generated: the held-out combinations are redrawn in every split but their own level,
whose scenes must hold one that the task refers to.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from shopvrb2.catalog import PALETTE, PALETTE_COLOUR, ObjectSpec, get_object_set
from shopvrb2.errors import InvalidInputError, TemplateError
from shopvrb2.generators.compositions import ComposedTemplate
from shopvrb2.generators.config import SceneSettings
from shopvrb2.generators.templates import Template, builtin_templates
from shopvrb2.io.manifest import LevelEntry
from shopvrb2.records import Scene

LEVELS_PATH = "heldout/levels.yaml"
Combo = tuple[str, str, str]  # (object name, material, colour)


class Combination(BaseModel):
    """Palette colours held out for one (object name, material)."""

    model_config = ConfigDict(frozen=True, extra="forbid")
    name: str
    material: str
    colours: tuple[str, ...] = Field(min_length=1)


class Level(BaseModel):
    """One generalisation level: a test split and what it holds out."""

    model_config = ConfigDict(frozen=True, extra="forbid")
    name: str = Field(pattern=r"^[a-z][a-z0-9_]*$")
    number: int = Field(ge=1)
    kind: Literal["placements", "combinations", "phrasings", "instances", "clutter", "compositions"]
    title: str
    held_out: str
    scene: dict = {}  # SceneSettings overrides
    combinations: tuple[Combination, ...] = ()
    object_set: str = ""  # the catalog its scenes draw from ('' = the dataset's): held-out instances live only there
    compositions: tuple[tuple[str, str], ...] = ()  # (measuring family, action family) pairs of a compositions level
    frames: tuple[str, ...] = ()  # how a composition joins its parts' wordings: '{first}, then {then}.'

    def instances(self) -> frozenset[str]:
        """Model keys of this level's object set that the dataset's own catalog lacks (its held-out instances)."""
        if not self.object_set:
            return frozenset()
        return frozenset(get_object_set(self.object_set).by_key) - frozenset(get_object_set("shop-vrb2").by_key)

    def settings(self, base: SceneSettings) -> SceneSettings:
        """The scene settings of this level's split: ``base`` with the level's overrides."""
        return SceneSettings.model_validate({**base.model_dump(), **self.scene})

    def templates(self, available: tuple[Template, ...]) -> tuple[Template | ComposedTemplate, ...]:
        """The task families of this level's split: its compositions whose two families are ``available``
        (a compositions level), else ``available`` itself."""
        if self.kind != "compositions":
            return available
        known = {t.family: t for t in available}
        return tuple(ComposedTemplate(known[a], known[b], self.frames) for a, b in self.compositions
                     if a in known and b in known)

    def combos(self) -> frozenset[Combo]:
        return frozenset((c.name, c.material, colour) for c in self.combinations for colour in c.colours)


def _fixed_appearances(spec: ObjectSpec) -> list[tuple[str, str]]:
    options = [spec.default, *([spec.alternative] if spec.alternative else [])]
    return [(a.material, a.colour) for a in options if a.colour != PALETTE_COLOUR]


def _check_combinations(level: Level, where: str) -> None:
    specs = get_object_set("shop-vrb2").objects
    for c in level.combinations:
        palette_drawn = [s for s in specs if s.name == c.name and any(
            a.material == c.material and a.colour == PALETTE_COLOUR
            for a in [s.default, *([s.alternative] if s.alternative else [])])]
        if not palette_drawn:
            raise TemplateError(f"{where}: level {level.name!r}: no catalog {c.name!r} draws a palette colour in "
                                f"{c.material!r}; hold out only palette-drawn combinations")
        for colour in c.colours:
            if colour not in PALETTE:
                raise TemplateError(f"{where}: level {level.name!r}: {colour!r} is not a palette colour ({', '.join(PALETTE)})")
            if any((c.material, colour) in _fixed_appearances(s) for s in specs if s.name == c.name):
                raise TemplateError(f"{where}: level {level.name!r}: {colour} {c.material} {c.name} is a fixed "
                                    "appearance of a catalog model, which would vanish from train")


def _check_compositions(level: Level, where: str) -> None:
    tasks = {t.family: t.task for t in builtin_templates(("stiffness",))}
    if (level.kind == "compositions") != bool(level.compositions):
        raise TemplateError(f"{where}: level {level.name!r}: compositions go with kind compositions, and it needs some")
    for first, then in level.compositions:
        if not tasks.get(first, "").startswith("measure") or tasks.get(then, "measure").startswith("measure"):
            raise TemplateError(f"{where}: level {level.name!r}: composition ({first}, {then}) must be a measuring "
                                "family, then an action family")
    for frame in level.frames:
        if sorted(re.findall(r"\{(\w*)\}", frame)) != ["first", "then"]:
            raise TemplateError(f"{where}: level {level.name!r}: frame {frame!r} needs {{first}} and {{then}} once each")
    if level.compositions and not level.frames:
        raise TemplateError(f"{where}: level {level.name!r}: compositions need frames")


@cache
def load_levels(path: str | None = None) -> tuple[Level, ...]:
    """The levels of the data file (default: the shipped ``templates/heldout/levels.yaml``), in number order."""
    file = Path(path) if path else Path(str(resources.files("shopvrb2.templates"))) / LEVELS_PATH
    try:
        raw = yaml.safe_load(file.read_text())
        levels = tuple(Level.model_validate(entry) for entry in raw["levels"])
    except (OSError, yaml.YAMLError, KeyError, TypeError) as exc:
        raise TemplateError(f"{file}: cannot read the levels ({str(exc).splitlines()[0]})") from None
    except ValidationError as exc:
        err = exc.errors()[0]
        raise TemplateError(f"{file}: field {'.'.join(map(str, err['loc']))!r}: {err['msg']}") from None
    names = [level.name for level in levels]
    if len(set(names)) != len(names) or {"train", "val", "test"} & set(names):
        raise TemplateError(f"{file}: level names must be unique and not train/val/test, got {names}")
    for level in levels:
        _check_combinations(level, str(file))
        _check_compositions(level, str(file))
    return tuple(sorted(levels, key=lambda level: level.number))


def resolve_levels(spec: str) -> tuple[Level, ...]:
    """Parse ``--levels``: '' (none), 'all', or a comma list of level names or numbers."""
    parts = [p.strip() for p in spec.split(",") if p.strip()]
    levels = load_levels()
    if not parts:
        return ()
    if parts == ["all"]:
        return levels
    known = {level.name: level for level in levels} | {str(level.number): level for level in levels}
    for part in parts:
        if part not in known:
            raise InvalidInputError(f"unknown level {part!r}; known: {', '.join(f'{lv.number} {lv.name}' for lv in levels)}")
    chosen = {known[p].name for p in parts}
    return tuple(level for level in levels if level.name in chosen)


@dataclass(frozen=True)
class SamplingPolicy:
    """How one split draws objects: combinations it never draws, and whether a scene must refer to an object
    of a ``required`` combination or model (the held-out combination and instance levels)."""

    excluded: frozenset[Combo] = frozenset()
    required: frozenset[Combo] = frozenset()
    required_models: frozenset[str] = frozenset()

    def allowed(self, spec: ObjectSpec, material: str, colour: str) -> bool:
        """May an object of this appearance be drawn (else it is redrawn)?"""
        return (spec.name, material, colour) not in self.excluded

    def marked(self, draws) -> set[int]:
        """Indices of the drawn objects (sampling.ObjectDraw) with a required combination or model."""
        return {i for i, d in enumerate(draws)
                if (d.spec.name, d.material, d.colour) in self.required or d.spec.key in self.required_models}

    @property
    def requires(self) -> bool:
        return bool(self.required or self.required_models)

    def accepts(self, draws) -> bool:
        """Can this object set serve the split (a required object present, where one is required)?"""
        return not self.requires or bool(self.marked(draws))

    def keeps(self, result, draws) -> bool:
        """Does this well-posed task refer to a required object: the set some filter chain picks, or the target?"""
        if not self.requires:
            return True
        marked = self.marked(draws)
        nodes = result.nodes
        referred = set(result.target)
        for k, node in enumerate(nodes):
            chain_end = node.type.startswith("filter_") and (k + 1 == len(nodes) or not nodes[k + 1].type.startswith("filter_"))
            if chain_end:
                referred |= set(node.output)
        return bool(referred & marked)


def policy_for(split: str, levels: tuple[Level, ...]) -> SamplingPolicy | None:
    """The sampling policy of ``split`` when ``levels`` are generated (None: draw as usual)."""
    combos = frozenset().union(*(level.combos() for level in levels))
    level = level_of(split, levels)
    own = level.combos() if level else frozenset()
    models = level.instances() if level else frozenset()
    if not combos and not models:
        return None
    return SamplingPolicy(excluded=combos - own, required=own, required_models=models)


def level_of(split: str, levels: tuple[Level, ...]) -> Level | None:
    return next((level for level in levels if level.name == split), None)


def reword(scene: Scene, seed: int) -> Scene:
    """The scene with its instruction re-worded by a held-out frame and synonyms (same program and goal)."""
    from shopvrb2.generators.phrasings import rephrase

    text = rephrase(scene.family, scene.program, seed, scene.index)
    return scene.model_copy(update={"instruction": text, "template_id": f"{scene.family}#heldout"})


def level_entries(config) -> list[LevelEntry]:
    """What the manifest says about each level of a generation job (``config``: a GenerateConfig)."""
    return [LevelEntry(name=level.name, number=level.number, title=level.title, held_out=level.held_out,
                       episodes_per_family=config.level_episodes)
            for level in resolve_levels(",".join(config.levels))]
