"""The object catalog: SHOP-VRB2 and YCB-VRB models, their attribute rules and procedural geometry."""

from shopvrb2.catalog.appearance import COLOURS, MATERIALS, PALETTE, PALETTE_COLOUR, Material, rgba
from shopvrb2.catalog.shapes import CollisionPart, ShapeModel, VisualPart, shape, shape_names
from shopvrb2.catalog.spec import (
    OBJECT_SETS,
    Appearance,
    ObjectSet,
    ObjectSpec,
    get_object_set,
    load_object_set,
)

__all__ = [
    "COLOURS", "MATERIALS", "PALETTE", "PALETTE_COLOUR", "OBJECT_SETS", "Appearance", "CollisionPart", "Material",
    "ObjectSet", "ObjectSpec", "ShapeModel", "VisualPart", "get_object_set", "load_object_set", "rgba", "shape",
    "shape_names",
]
