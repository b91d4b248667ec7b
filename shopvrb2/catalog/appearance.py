"""Colours and materials: the SHOP-VRB2 palette, the fixed colours, and how each material looks and feels."""

from __future__ import annotations

from dataclasses import dataclass

#: The 7 colours a recolourable object draws from (SHOP-VRB2 ``properties_ns_ap.json``, RGB 0–255).
PALETTE: dict[str, tuple[int, int, int]] = {
    "red": (173, 35, 35),
    "blue": (42, 75, 215),
    "green": (29, 105, 20),
    "brown": (129, 74, 25),
    "purple": (129, 38, 192),
    "cyan": (41, 208, 208),
    "yellow": (255, 238, 51),
}

#: Colours that only appear as an object's fixed default colour.
FIXED_COLOURS: dict[str, tuple[int, int, int]] = {
    "gray": (128, 128, 128),
    "white": (224, 224, 224),
    "transparent": (215, 232, 240),
    "black": (26, 26, 26),
    "metallic": (190, 192, 198),
    "orange": (230, 120, 30),
}

COLOURS: dict[str, tuple[int, int, int]] = {**PALETTE, **FIXED_COLOURS}

#: Placeholder in the catalog meaning "draw a palette colour".
PALETTE_COLOUR = "palette"


@dataclass(frozen=True)
class Material:
    """How a material renders (MuJoCo material parameters) and behaves (friction, contact stiffness)."""

    name: str
    specular: float
    shininess: float
    reflectance: float
    alpha: float
    friction: float
    # N/m, as a squeeze between the Panda's finger pads measures it (pad compliance included); realised as
    # the contact stiffness of the object's collision geoms. The range stops at 4e4 N/m because MuJoCo's
    # soft contacts stayed stable at a 2 ms step only up to about that stiffness on a 45 g glass.
    stiffness: float


MATERIALS: dict[str, Material] = {
    m.name: m
    for m in (
        Material("metal", specular=1.0, shininess=0.9, reflectance=0.25, alpha=1.0, friction=0.8, stiffness=4.0e4),
        Material("glass", specular=0.9, shininess=1.0, reflectance=0.1, alpha=0.35, friction=0.7, stiffness=3.4e4),
        Material("ceramic", specular=0.35, shininess=0.6, reflectance=0.0, alpha=1.0, friction=0.9, stiffness=2.5e4),
        Material("wooden", specular=0.05, shininess=0.1, reflectance=0.0, alpha=1.0, friction=1.0, stiffness=1.2e4),
        Material("plastic", specular=0.15, shininess=0.25, reflectance=0.0, alpha=1.0, friction=0.9, stiffness=6.0e3),
        Material("rubber", specular=0.02, shininess=0.05, reflectance=0.0, alpha=1.0, friction=1.2, stiffness=1.5e3),
        Material("cardboard", specular=0.02, shininess=0.05, reflectance=0.0, alpha=1.0, friction=1.0, stiffness=4.0e3),
    )
}


def rgba(colour: str, material: str) -> tuple[float, float, float, float]:
    """RGBA in 0–1 for a colour name on a material (glass is translucent unless it is coloured plastic)."""
    r, g, b = COLOURS[colour]
    return (round(r / 255, 4), round(g / 255, 4), round(b / 255, 4), MATERIALS[material].alpha)
