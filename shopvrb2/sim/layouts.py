"""Hand-built layouts: a :class:`~shopvrb2.records.Scene` holding only what the simulation reads, for tests
and sensor benchmarks that place known objects at known spots."""

from __future__ import annotations

from shopvrb2.catalog import MATERIALS, get_object_set
from shopvrb2.records import Scene, SceneObject


def hand_built_scene(objects: list[dict], dataset: str = "shop-vrb2") -> Scene:
    """A scene of ``objects``: dicts with ``model``, ``material``, ``weight_g``, ``xy`` and optionally
    ``stiffness`` (N/m; default the material's), ``fill`` (a container's hidden fill, default 0), ``z`` (m),
    ``orientation`` (wxyz; default: standing upright on the table) and ``size`` (default its bigger one)."""
    catalog = get_object_set(dataset).by_key
    records = []
    for i, o in enumerate(objects):
        spec = catalog[o["model"]]
        records.append(SceneObject.model_construct(
            index=i, model=o["model"], name=spec.name, size=o.get("size") or spec.sizes[0], material=o["material"], colour="red",
            weight_g=o["weight_g"], stiffness=o.get("stiffness", MATERIALS[o["material"]].stiffness), fill=o.get("fill", 0.0),
            pickupable=spec.flag("pickupable"), stackable=spec.flag("stackable"), stack_base=spec.flag("stack_base"),
            position=(o["xy"][0], o["xy"][1], o.get("z", 0.0005)), orientation=tuple(o.get("orientation", (1.0, 0.0, 0.0, 0.0)))))
    return Scene.model_construct(scene_id="hand-built", dataset=dataset, objects=records)
