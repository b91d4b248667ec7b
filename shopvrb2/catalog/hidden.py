"""The hidden-property model: what an object's weight and stiffness are, beyond what its appearance shows.

Two objects that look the same (same model, size, material and colour) differ in ways only a measurement
reveals, each with a physical cause:

- ``contents``: a closed container (can, thermos, food box, the YCB cans and boxes) holds an unseen fill
  of 0–100 %; its weight is the empty shell plus the fill, and the fill sits at the bottom, so the centre
  of mass drops and the inertia changes with it (:func:`mass_properties`).
- ``wall``: an open vessel (glass, mug, bowl, plate, tray) has a thinner or thicker wall, or a denser
  glass or clay body: its mass scales as a whole.
- ``density``: a solid object (a chopping board) is made of a lighter or heavier wood or plastic.

Stiffness has soft and firm variants of every material (a soft-touch plastic, a hard rubber): a
log-uniform factor on the material's nominal stiffness. The ranges of different materials overlap.

Profiles: ``default`` draws from this model; ``muble`` keeps the original SHOP-VRB2 rule (nominal weight
× scale × (1 ± 5 %), stiffness by material), for comparison with the paper.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

WEIGHT_PROFILES = ("default", "muble")
HiddenCause = Literal["contents", "wall", "density"]

#: Weight factor on the nominal (scaled) catalog weight: (lowest, highest).
WEIGHT_FACTORS: dict[str, tuple[float, float]] = {
    "contents": (0.05, 1.95),  # the empty shell weighs 5 % of the nominal weight (a soda can: 15 of 385 g)
    "wall": (0.55, 1.45),
    "density": (0.6, 1.4),
}
SHELL_FACTOR = WEIGHT_FACTORS["contents"][0]
STIFFNESS_FACTORS = (0.4, 2.5)  # log-uniform factor on the material's nominal stiffness
FILL_HEIGHT = 0.9  # a full container's contents reach this fraction of its height


@dataclass(frozen=True)
class HiddenDraw:
    """One object's hidden properties: weight (g), the fill fraction of a container (0 otherwise), and the
    stiffness asked of the simulator (N/m, before the contact-spring cap of the light objects)."""

    weight_g: float
    fill: float
    stiffness: float


def cause_of(fn: str, name: str) -> HiddenCause:
    """The hidden-weight cause of a catalog shape function (``name`` tells a board from a box)."""
    if fn in ("vessel", "open_box"):
        return "wall"
    if fn == "paddle" or "board" in name:
        return "density"
    return "contents"


def weight_from_fill(nominal_g: float, fill: float) -> float:
    """A container's weight (g) at ``fill`` (0–1): shell plus contents."""
    lo, hi = WEIGHT_FACTORS["contents"]
    return nominal_g * (lo + (hi - lo) * fill)


def draw_hidden(cause: HiddenCause, nominal_g: float, material_stiffness: float,
                rng: np.random.Generator) -> HiddenDraw:
    """Draw one object's hidden weight and stiffness (default profile)."""
    u = float(rng.random())
    lo, hi = WEIGHT_FACTORS[cause]
    fill = u if cause == "contents" else 0.0
    weight = weight_from_fill(nominal_g, u) if cause == "contents" else nominal_g * (lo + (hi - lo) * u)
    k_lo, k_hi = np.log(STIFFNESS_FACTORS)
    stiffness = material_stiffness * float(np.exp(rng.uniform(k_lo, k_hi)))
    return HiddenDraw(round(weight, 1), round(fill, 4), stiffness)


def prior_weights(cause: HiddenCause, nominal_g: float, u: np.ndarray) -> np.ndarray:
    """Weights (g) at uniform quantiles ``u``: what appearance alone allows (for balancing the tasks)."""
    lo, hi = WEIGHT_FACTORS[cause]
    return nominal_g * (lo + (hi - lo) * u)


def prior_stiffness(material_stiffness: float, u: np.ndarray) -> np.ndarray:
    """Stiffness (N/m) at uniform quantiles ``u`` (before the cap of the light objects)."""
    k_lo, k_hi = np.log(STIFFNESS_FACTORS)
    return material_stiffness * np.exp(k_lo + (k_hi - k_lo) * u)


def mass_properties(mass: float, fill: float, shell_mass: float, base_mass: float, base_com: np.ndarray,
                    base_inertia: np.ndarray, base_iquat: np.ndarray, extents: tuple[float, float, float],
                    round_body: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(centre of mass, principal inertia, inertia frame quaternion wxyz) of a body of ``mass`` kg.

    Without a fill the compiled body's mass distribution is scaled to ``mass``. With one, a shell of
    ``shell_mass`` keeps the compiled distribution and the rest is a solid fill in the bottom ``fill`` of
    the container (a cylinder for a round body, else a box), combined by the parallel-axis theorem.
    """
    if fill <= 0.0 or mass <= shell_mass:
        return base_com.copy(), base_inertia * (mass / base_mass), base_iquat.copy()
    rot = _quat_to_mat(base_iquat)
    shell_i = rot @ np.diag(base_inertia * (shell_mass / base_mass)) @ rot.T
    m_fill = mass - shell_mass
    h = max(1e-3, fill * FILL_HEIGHT * extents[2])
    fill_com = np.array([0.0, 0.0, h / 2])
    if round_body:
        r = extents[0] / 2
        fill_i = np.diag([m_fill * (3 * r**2 + h**2) / 12] * 2 + [m_fill * r**2 / 2])
    else:
        a, b = extents[0], extents[1]
        fill_i = np.diag([m_fill * (b**2 + h**2) / 12, m_fill * (a**2 + h**2) / 12, m_fill * (a**2 + b**2) / 12])
    com = (shell_mass * base_com + m_fill * fill_com) / mass
    total = np.zeros((3, 3))
    for m, c, inertia in ((shell_mass, base_com, shell_i), (m_fill, fill_com, fill_i)):
        d = c - com
        total += inertia + m * (d @ d * np.eye(3) - np.outer(d, d))
    values, vectors = np.linalg.eigh(total)
    if np.linalg.det(vectors) < 0:
        vectors[:, 0] = -vectors[:, 0]
    return com, values, _mat_to_quat(vectors)


def _quat_to_mat(q: np.ndarray) -> np.ndarray:
    w, x, y, z = q / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def _mat_to_quat(m: np.ndarray) -> np.ndarray:
    import mujoco

    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(m).flatten())
    return q
