"""Sensor models: the wrist force/torque scale and the gripper's squeeze stiffness estimate, with noise.

Both read physical quantities of the simulation (the wrist force sensor, the finger joint positions under
two actuator force limits) and add seeded noise and bias, so an agent's measurement is as good as a real
robot's, not a lookup of the answer.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from shopvrb2.sim.controller import PHYSICS_HZ
from shopvrb2.sim.robot import GRAVITY


@dataclass(frozen=True)
class ScaleNoise:
    """Wrist-scale errors. The defaults are a calibrated wrist scale: readings within about 3 g (bench/sensors.py);
    the CLIER paper's real Panda read ±10 % over 0–200 g before calibration.

    ``sample_std_n``: white noise per force sample (N, one sample per physics step); ``offset_std_g``: a
    per-episode zero offset (g); ``gain_std``: a per-episode relative gain error. Set all to 0 for an ideal
    scale. The default, 0.077 N at 300 Hz, is the noise density of 0.1 N at 500 Hz: a 0.4 s reading keeps
    σ ≈ 0.7 g.
    """

    sample_std_n: float = 0.077
    offset_std_g: float = 1.5
    gain_std: float = 0.003


@dataclass(frozen=True)
class SqueezeSettings:
    """The two grip-force levels of a squeeze (N per finger, force-controlled) and the finger encoder noise
    (m). Low levels keep a rim's pinch within its wall: at 10 and 30 N a thin wall lifted and slid between
    the pads and a finger reached its closed stop (docs/performance.md "Sensors")."""

    low_force: float = 2.0
    high_force: float = 6.0
    encoder_std_m: float = 2e-6


#: The scale's own error with an ideal sensor (no noise): the simulated load differs from m·g by at most
#: this (bench/sensors.py, docs/performance.md "Sensors": 0.77 g on a rim-held wine glass, the most of any
#: catalog object and grasp).
SIMULATED_BIAS_G = 0.8
READING_SECONDS = 0.4  # the weigh primitive averages this long (shopvrb2.sim.primitives.WEIGH_SECONDS)
TARE_SECONDS = 0.5  # the empty-hand zero is averaged this long at the start of an episode
TOLERANCE_SIGMAS = 3.0


def weighing_sigma_g(truth_g: float, noise: ScaleNoise = ScaleNoise()) -> float:
    """Standard deviation (g) of one reading of ``truth_g`` grams: offset, gain, and the averaged sample
    noise of both the reading and the empty-hand tare it is taken against."""
    samples = READING_SECONDS * PHYSICS_HZ, TARE_SECONDS * PHYSICS_HZ
    averaged_g = [noise.sample_std_n / math.sqrt(n) / GRAVITY * 1000.0 for n in samples]
    return math.sqrt(noise.offset_std_g**2 + sum(a**2 for a in averaged_g) + (noise.gain_std * truth_g) ** 2)


def weight_tolerance_g(truth_g: float, noise: ScaleNoise = ScaleNoise()) -> float:
    """How far a weight answer may be from the truth: 3 σ of the default scale plus its simulated bias
    (6.2 g at 100 g, 1.6 % at 500 g)."""
    return TOLERANCE_SIGMAS * weighing_sigma_g(truth_g, noise) + SIMULATED_BIAS_G


class WristScale:
    """Turns wrist force samples into a mass: the vertical load minus the empty-hand tare, in grams."""

    def __init__(self, noise: ScaleNoise, rng: np.random.Generator) -> None:
        self.noise, self.rng = noise, rng
        self.offset_g = float(rng.normal(0.0, noise.offset_std_g)) if noise.offset_std_g else 0.0
        self.gain = 1.0 + (float(rng.normal(0.0, noise.gain_std)) if noise.gain_std else 0.0)
        self.tare_n = 0.0

    def _vertical_load(self, samples: np.ndarray) -> float:
        z = samples[:, 2]
        if self.noise.sample_std_n:
            z = z + self.rng.normal(0.0, self.noise.sample_std_n, size=z.shape)
        return float(z.mean())

    def tare(self, samples: np.ndarray) -> None:
        """Zero the scale on samples taken with the hand empty and still."""
        self.tare_n = self._vertical_load(samples)

    def grams(self, samples: np.ndarray) -> float:
        """The held mass (g) from samples taken while the arm holds still."""
        load = self._vertical_load(samples) - self.tare_n
        return round(self.gain * load / GRAVITY * 1000.0 + self.offset_g, 1)


def stiffness_from_squeeze(low_force: float, high_force: float, opening_low: float, opening_high: float) -> float:
    """Contact stiffness (N/m) from the finger openings at two grip forces: two contacts in series (one
    per pad), so the opening shrinks by 2·ΔF/k. Nothing of the object enters; the fingers' own compliance
    is nil (a rigid reference reads the capped spring within 3 %, tests/sim/test_squeeze.py)."""
    closure = opening_low - opening_high
    if closure <= 0:
        return float("inf")
    return 2.0 * (high_force - low_force) / closure
