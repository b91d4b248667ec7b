"""Catalog entries (:class:`ObjectSpec`) and object sets, loaded and validated from the YAML data files."""

from __future__ import annotations

from functools import cache, cached_property
from importlib import resources
from pathlib import Path
from typing import Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from shopvrb2.catalog.appearance import COLOURS, MATERIALS, PALETTE_COLOUR
from shopvrb2.catalog.shapes import ShapeModel, build_shape
from shopvrb2.errors import CatalogError
from shopvrb2.registry import Registry

SIZE_NAMES = ("large", "medium-sized", "small")


class Appearance(BaseModel):
    """A material with its colour; colour ``palette`` means one of the 7 palette colours is drawn."""

    model_config = ConfigDict(frozen=True, extra="forbid")
    material: str
    colour: str

    @field_validator("material")
    @classmethod
    def _known_material(cls, v: str) -> str:
        if v not in MATERIALS:
            raise ValueError(f"unknown material {v!r}; known: {', '.join(MATERIALS)}")
        return v

    @field_validator("colour")
    @classmethod
    def _known_colour(cls, v: str) -> str:
        if v != PALETTE_COLOUR and v not in COLOURS:
            raise ValueError(f"unknown colour {v!r}; use {PALETTE_COLOUR!r} or one of {', '.join(COLOURS)}")
        return v


class ObjectSpec(BaseModel):
    """One catalog model: identity, attribute rules, nominal weight, flags and geometry.

    ``sizes`` holds one size name (fixed size) or two (bigger, smaller: each drawn with p = 0.5).
    ``alternative`` is the swapped appearance drawn with p = 0.5 (SHOP-VRB2 ``change_material``).
    """

    model_config = ConfigDict(frozen=True, extra="forbid")
    key: str
    name: str
    shape: str
    weight_g: float = Field(gt=0)
    flags: tuple[Literal["stackable", "stack_base", "pickupable"], ...] = ()
    geometry: dict
    material: str
    colour: str
    alternative: Appearance | None = None
    sizes: tuple[str, ...] = Field(min_length=1, max_length=2)
    movability: Literal["portable", "movable"] = "portable"
    hidden: Literal["contents", "wall", "density"] | None = None  # None: from the shape (catalog/hidden.py)

    @field_validator("sizes")
    @classmethod
    def _known_sizes(cls, v: tuple[str, ...]) -> tuple[str, ...]:
        for size in v:
            if size not in SIZE_NAMES:
                raise ValueError(f"unknown size {size!r}; known: {', '.join(SIZE_NAMES)}")
        return v

    @model_validator(mode="after")
    def _check_default_appearance(self) -> ObjectSpec:
        Appearance(material=self.material, colour=self.colour)
        return self

    @property
    def default(self) -> Appearance:
        return Appearance(material=self.material, colour=self.colour)

    def flag(self, name: str) -> bool:
        return name in self.flags

    @property
    def hidden_cause(self) -> str:
        """Why this model's weight varies unseen: ``contents``, ``wall`` or ``density``."""
        from shopvrb2.catalog.hidden import cause_of

        return self.hidden or cause_of(self.geometry["fn"], self.name)


class ObjectSet(BaseModel):
    """A named catalog: its objects and the two size scales (weights scale with ``scale_factor``)."""

    model_config = ConfigDict(frozen=True, extra="forbid")
    dataset: str
    size_scales: dict[Literal["bigger", "smaller"], float]
    objects: tuple[ObjectSpec, ...]

    @model_validator(mode="after")
    def _unique_keys(self) -> ObjectSet:
        keys = [o.key for o in self.objects]
        dupes = sorted({k for k in keys if keys.count(k) > 1})
        if dupes:
            raise ValueError(f"duplicate object keys: {', '.join(dupes)}")
        return self

    @cached_property
    def by_key(self) -> dict[str, ObjectSpec]:
        return {o.key: o for o in self.objects}

    def scale_factor(self, spec: ObjectSpec, size: str) -> float:
        """SHOP-VRB2 scale of a size: the first listed size is the bigger one."""
        return self.size_scales["bigger" if size == spec.sizes[0] else "smaller"]

    def geometry_scale(self, spec: ObjectSpec, size: str) -> float:
        """Factor applied to the real-world dimensions (1.0 for the bigger size)."""
        return self.scale_factor(spec, size) / self.size_scales["bigger"]

    def variants(self) -> list[tuple[ObjectSpec, str]]:
        """Every (object, size) pair: each is a distinct rigid body in the world."""
        return [(spec, size) for spec in self.objects for size in spec.sizes]

    def shape_of(self, spec: ObjectSpec, size: str) -> ShapeModel:
        """Build the geometry of one variant (the world builder calls this once per variant)."""
        return build_shape(spec.geometry, self.geometry_scale(spec, size), f"{self.dataset}: object {spec.key!r}")


OBJECT_SETS: Registry[ObjectSet] = Registry("object set")


def load_object_set(path: Path | str) -> ObjectSet:
    """Load and validate a catalog YAML file; errors name the file, the entry and the field."""
    path = Path(path)
    try:
        raw = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise CatalogError(f"{path}: cannot read catalog: {exc}") from None
    try:
        object_set = ObjectSet.model_validate(raw)
    except ValidationError as exc:
        err = exc.errors()[0]
        loc = list(err["loc"])
        where = str(path)
        if len(loc) >= 2 and loc[0] == "objects" and isinstance(loc[1], int):
            entry = raw["objects"][loc[1]]
            key = entry.get("key", f"#{loc[1]}") if isinstance(entry, dict) else f"#{loc[1]}"
            where += f": object {key!r}"
            loc = loc[2:]
        field = ".".join(str(p) for p in loc)
        raise CatalogError(f"{where}: field {field!r}: {err['msg']}") from None
    for spec in object_set.objects:  # every shape must build, so a bad geometry fails at load time
        for size in spec.sizes:
            build_shape(spec.geometry, object_set.geometry_scale(spec, size), f"{path}: object {spec.key!r}")
    return object_set


def _builtin(filename: str) -> ObjectSet:
    return load_object_set(resources.files("shopvrb2.catalog") / "data" / filename)


@cache
def get_object_set(name: str) -> ObjectSet:
    """The registered object set ``name`` ('shop-vrb2' or 'ycb-vrb'), loaded once per process."""
    return OBJECT_SETS.get(name)()


def _with_instances() -> ObjectSet:
    """The SHOP-VRB2 models plus the held-out instances of generalisation level 4 (generators/levels.py)."""
    base, extra = get_object_set("shop-vrb2"), _builtin("shop_vrb2_instances.yaml")
    return ObjectSet(dataset=extra.dataset, size_scales=base.size_scales, objects=base.objects + extra.objects)


OBJECT_SETS.register("shop-vrb2")(lambda: _builtin("shop_vrb2.yaml"))
OBJECT_SETS.register("ycb-vrb")(lambda: _builtin("ycb_vrb.yaml"))
OBJECT_SETS.register("shop-vrb2-instances")(_with_instances)
