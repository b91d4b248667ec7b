"""Named grants: the only way ground truth reaches an agent under evaluation.

An agent sees what a robot would (:class:`~shopvrb2.records.EpisodeInfo`, :class:`~shopvrb2.records.Observation`).
A privileged agent (the oracle, an ablation that substitutes one module by the truth) declares what it needs
as a class attribute ``grants = ("program", "planner")``, or the user opens grants with ``shopvrb2 evaluate
AGENT --grant program,planner``. The evaluator opens exactly those, records them in the run's (signed)
metadata, and only grant-free runs are ranked.

- ``program``: the ground-truth program, family, goal and target (``EpisodeInfo.granted``).
- ``attributes``: every object's catalog attributes and initial pose (``EpisodeInfo.granted.objects``).
- ``hidden``: every object's true weight and stiffness (``EpisodeInfo.granted.hidden``).
- ``poses``: the ground-truth object states at every keyframe (``Observation.granted_objects``; vision track).
- ``planner``: no data; it labels use of the oracle's planner (:func:`shopvrb2.generators.oracle.next_action`).
"""

from __future__ import annotations

from shopvrb2.errors import InvalidInputError, ShopVRB2Error
from shopvrb2.records import GrantedObject, GrantedTruth, HiddenProperties, Scene

GRANTS = ("program", "poses", "attributes", "hidden", "planner")


def parse_grants(text: str | list[str] | tuple[str, ...] | None) -> tuple[str, ...]:
    """``"program,planner"`` (or a list) → the grants in canonical order; an unknown name is refused."""
    if not text:
        return ()
    names = [n.strip() for n in (text.split(",") if isinstance(text, str) else text) if n.strip()]
    unknown = [n for n in names if n not in GRANTS]
    if unknown:
        raise InvalidInputError(f"unknown grant {unknown[0]!r}; the grants are {', '.join(GRANTS)}")
    return tuple(g for g in GRANTS if g in names)


def declared_grants(agent_factory) -> tuple[str, ...]:
    """The grants an agent class declares with a ``grants`` class attribute (none by default)."""
    declared = getattr(agent_factory, "grants", ())
    try:
        return parse_grants(list(declared))
    except InvalidInputError as exc:
        raise InvalidInputError(f"{getattr(agent_factory, '__name__', 'the agent')}.grants: {exc}") from None


def granted_truth(scene: Scene, grants: tuple[str, ...]) -> GrantedTruth | None:
    """What ``EpisodeInfo.granted`` holds for ``grants`` (None when no grant is open)."""
    if not grants:
        return None
    fields: dict = {"grants": list(grants)}
    if "program" in grants:
        fields.update(program=scene.program, family=scene.family, goal=scene.goal, target=scene.target)
    if "attributes" in grants:
        fields["objects"] = [GrantedObject(index=o.index, name=o.name, shape=o.shape, size=o.size, material=o.material,
                                           colour=o.colour, stackable=o.stackable, stack_base=o.stack_base,
                                           pickupable=o.pickupable, position=o.position, bbox=o.bbox)
                            for o in scene.objects]
    if "hidden" in grants:
        fields["hidden"] = [HiddenProperties(index=o.index, weight_g=o.weight_g, stiffness=o.stiffness, fill=o.fill)
                            for o in scene.objects]
    return GrantedTruth(**fields)


def probe_declared_grants(spec: str, deny: tuple[str, ...]) -> tuple[bool, tuple[str, ...] | str]:
    """In a fresh process: confine it (Landlock, ``deny``), load the agent ``spec`` and return (True, its
    declared grants), or (False, the load error in one line). Kept in this light module so the probe
    process imports little besides the agent."""
    from shopvrb2.evaluator.loading import load_agent_factory
    from shopvrb2.evaluator.sandbox import confine

    confine(list(deny))
    try:
        return True, declared_grants(load_agent_factory(spec))
    except ShopVRB2Error as exc:
        return False, str(exc)
