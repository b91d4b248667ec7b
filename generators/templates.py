"""Instruction templates: the data files in ``templates/``, loaded and validated.

A template file describes one task family: its parameters, constraints, program and text variants.
Adding a family is adding a file (docs/templates.md). A malformed file fails with one line naming the
file, the template and the field.
"""

from __future__ import annotations

import re
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Literal

import yaml
from pydantic import BaseModel, ConfigDict, ValidationError, model_validator

from shopvrb2.errors import InvalidInputError, TemplateError
from shopvrb2.programs.program import check_node

PARAM_VALUES = {"table_part": ("left", "right"), "weight_specifier": ("lightest", "heaviest"),
                "stiffness_specifier": ("softest", "hardest")}
_TOKEN = re.compile(r"^(?:filter:(?P<filter>[A-Z][A-Z0-9]*)|(?P<type>[a-z_]+)(?:\[(?P<value>[^\]]+)\])?)$")
_SLOT = re.compile(r"<([A-Z][A-Z0-9]*)>")


class Constraint(BaseModel):
    """One constraint: UNIQUE / NON_UNIQUE / IS (flag) / NOT_TP (part) on a parameter, or a program-level
    check: GOAL_NOT_DONE (a move must move something), VALID_STACK (a stack that can be built)."""

    model_config = ConfigDict(frozen=True, extra="forbid")
    type: Literal["UNIQUE", "NON_UNIQUE", "IS", "NOT_TP", "GOAL_NOT_DONE", "VALID_STACK"]
    target: str | None = None
    flag: Literal["stackable", "stack_base", "pickupable"] | None = None
    part: str | None = None

    @model_validator(mode="after")
    def _arity(self) -> Constraint:
        needs = {"UNIQUE": ("target",), "NON_UNIQUE": ("target",), "IS": ("target", "flag"),
                 "NOT_TP": ("target", "part"), "GOAL_NOT_DONE": (), "VALID_STACK": ()}[self.type]
        for name in ("target", "flag", "part"):
            given = getattr(self, name) is not None
            if given != (name in needs):
                raise ValueError(f"{self.type} {'needs' if name in needs else 'takes no'} {name!r}")
        return self


class Template(BaseModel):
    """A task family: parameters, constraints, program tokens and text variants."""

    model_config = ConfigDict(frozen=True, extra="forbid")
    family: str
    task: Literal["measure_weight", "measure_stiffness", "pick_up", "move", "stack"]
    params: dict[str, Literal["object", "table_part", "weight_specifier", "stiffness_specifier"]]
    constraints: tuple[Constraint, ...] = ()
    program: tuple[str, ...]
    texts: tuple[str, ...]
    #: the weight profiles whose scenes can pose it (a query whose answer appearance would guess too often
    #: under the default profile's balancing is posed only in 'muble'); ``why`` says why, where not both
    profiles: tuple[Literal["default", "muble"], ...] = ("default", "muble")
    why: str = ""

    @model_validator(mode="after")
    def _consistent(self) -> Template:
        objects = [p for p, t in self.params.items() if t == "object"]
        arity = {c.target: c.type for c in self.constraints if c.type in ("UNIQUE", "NON_UNIQUE")}
        for c in self.constraints:
            if c.target is not None and c.target not in self.params:
                raise ValueError(f"constraint {c.type} names unknown parameter {c.target!r}")
            if c.part is not None and self.params.get(c.part) != "table_part":
                raise ValueError(f"constraint {c.type}: {c.part!r} is not a table_part parameter")
        for p in objects:
            if p not in arity:
                raise ValueError(f"object parameter {p!r} needs a UNIQUE or NON_UNIQUE constraint")
        for k, token in enumerate(self.program):
            match = _TOKEN.match(token)
            if not match:
                raise ValueError(f"program[{k}] {token!r} is not 'function', 'function[value]' or 'filter:PARAM'")
            if match["filter"]:
                if match["filter"] not in objects:
                    raise ValueError(f"program[{k}] filters on {match['filter']!r}, which is not an object parameter")
                continue
            value = match["value"] or ""
            for slot in _SLOT.findall(value):
                if slot not in self.params:
                    raise ValueError(f"program[{k}] uses unknown parameter <{slot}>")
            if not _SLOT.search(value):
                try:
                    check_node(match["type"], value, f"program[{k}]")
                except InvalidInputError as exc:
                    raise ValueError(str(exc)) from None
        for k, text in enumerate(self.texts):
            for slot in _SLOT.findall(text):
                if slot not in self.params:
                    raise ValueError(f"texts[{k}] uses unknown parameter <{slot}>")
            missing = [p for p in self.params if f"<{p}>" not in text]
            if missing:
                raise ValueError(f"texts[{k}] does not mention {', '.join(missing)}")
            if text.count("[") != text.count("]"):
                raise ValueError(f"texts[{k}] has unbalanced [optional] brackets")
        return self

    def arity(self, param: str) -> str:
        """'UNIQUE' (one object) or 'NON_UNIQUE' (a set of at least two) for an object parameter."""
        return next(c.type for c in self.constraints if c.target == param and c.type in ("UNIQUE", "NON_UNIQUE"))

    def flags(self, param: str) -> list[str]:
        return [c.flag for c in self.constraints if c.type == "IS" and c.target == param]

    def has(self, constraint: str) -> bool:
        return any(c.type == constraint for c in self.constraints)

    @property
    def uses_table_part(self) -> bool:
        return "table_part" in self.params.values()


def load_template(path: Path) -> Template:
    """Load and validate one template file."""
    try:
        raw = yaml.safe_load(Path(path).read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise TemplateError(f"{Path(path).name}: cannot read template: {str(exc).splitlines()[0]}") from None
    name = raw.get("family", "?") if isinstance(raw, dict) else "?"
    try:
        return Template.model_validate(raw)
    except ValidationError as exc:
        err = exc.errors()[0]
        field = ".".join(str(p) for p in err["loc"]) or "template"
        msg = err["msg"].removeprefix("Value error, ")
        raise TemplateError(f"{Path(path).name}: template {name!r}: field {field!r}: {msg}") from None


def _folder(extension: str | None) -> Path:
    root = Path(str(resources.files("shopvrb2.templates")))
    return root / "extensions" / extension if extension else root


def extension_names() -> list[str]:
    return sorted(p.name for p in (_folder(None) / "extensions").iterdir() if p.is_dir())


@cache
def builtin_templates(extensions: tuple[str, ...] = ()) -> tuple[Template, ...]:
    """The 10 SHOP-VRB2 families in Table I order, plus the extension families named (e.g. 'stiffness')."""
    templates = [load_template(p) for p in sorted(_folder(None).glob("*.yaml"))]
    for ext in extensions:
        if ext not in extension_names():
            raise InvalidInputError(f"unknown family extension {ext!r}; available: {', '.join(extension_names())}")
        found = [load_template(p) for p in sorted(_folder(ext).glob("*.yaml"))]
        templates += found
    families = [t.family for t in templates]
    if len(set(families)) != len(families):
        raise TemplateError(f"duplicate families: {families}")
    return tuple(templates)


def resolve_families(spec: str, profile: str = "default") -> tuple[Template, ...]:
    """Parse ``--families``: 'all' (the 10 SHOP-VRB2 families), '+stiffness' (the 10 plus an extension),
    or a comma list of family names (extension families need their '+extension' too). An extension adds
    only the families that ``profile`` (the weight profile) can pose; naming one it cannot is an error."""
    parts = [p.strip() for p in spec.split(",") if p.strip()]
    extensions = tuple(p[1:] for p in parts if p.startswith("+"))
    names = [p for p in parts if not p.startswith("+") and p != "all"]
    templates = builtin_templates(extensions)
    if not names:
        return tuple(t for t in templates if profile in t.profiles)
    known = {t.family: t for t in templates}
    for name in names:
        if name not in known:
            raise InvalidInputError(f"unknown family {name!r}; known: {', '.join(known)}")
        if profile not in known[name].profiles:
            raise InvalidInputError(f"family {name!r} cannot be posed in the {profile!r} weight profile "
                                    f"({known[name].why}); use --weights {known[name].profiles[0]} or leave it out")
    return tuple(known[n] for n in names)
