"""Ocean current (slowly varying) and near-surface waves, drawn once per run from the seed."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rudder_fd.sim.scenario import Environment
from rudder_fd.sim.vehicle import G


@dataclass(frozen=True)
class WaveField:
    """Components of a long-crested-ish irregular sea, arrays of shape (K,).

    amplitude (m), omega (rad/s), wavenumber (rad/m, deep water k = omega^2 / g),
    direction (rad, toward which each component travels, clockwise from north), phase (rad).
    """

    amplitude: np.ndarray
    omega: np.ndarray
    wavenumber: np.ndarray
    direction: np.ndarray
    phase: np.ndarray

    @classmethod
    def calm(cls) -> WaveField:
        e = np.zeros(0)
        return cls(e, e, e, e, e)


def pierson_moskowitz(omega: np.ndarray, hs: float, tp: float) -> np.ndarray:
    """Bretschneider (two-parameter Pierson-Moskowitz) spectrum S(omega) (m^2 s)."""
    wp = 2.0 * math.pi / tp
    return 5.0 / 16.0 * hs ** 2 * wp ** 4 / omega ** 5 * np.exp(-1.25 * (wp / omega) ** 4)


def make_waves(env: Environment, rng: np.random.Generator) -> WaveField:
    """Discretize the spectrum into ``components`` waves with random phases and +-30 deg spread."""
    w = env.waves
    if w.significant_height_m <= 0.0 or w.components <= 0:
        return WaveField.calm()
    wp = 2.0 * math.pi / w.peak_period_s
    edges = np.linspace(0.6 * wp, 2.5 * wp, w.components + 1)
    omega = 0.5 * (edges[1:] + edges[:-1])
    amp = np.sqrt(2.0 * pierson_moskowitz(omega, w.significant_height_m, w.peak_period_s) * np.diff(edges))
    direction = math.radians(w.direction_deg) + rng.uniform(-math.pi / 6, math.pi / 6, omega.size)
    return WaveField(amp, omega, omega ** 2 / G, direction, rng.uniform(0.0, 2.0 * math.pi, omega.size))


class CurrentModel:
    """Mean current plus a slow variation: three sinusoids per horizontal axis, random phases."""

    def __init__(self, env: Environment, rng: np.random.Generator) -> None:
        c = env.current
        d = math.radians(c.direction_deg)
        self.mean = np.array([c.speed_mps * math.cos(d), c.speed_mps * math.sin(d), 0.0])
        self.amplitude = c.variation_mps / math.sqrt(3.0)
        self.periods = c.period_s * np.array([1.0, 0.63, 0.41])
        self.phases = rng.uniform(0.0, 2.0 * math.pi, (2, 3))

    def velocity(self, t: float) -> np.ndarray:
        """Current velocity (NED, m/s) at time ``t`` (s)."""
        if self.amplitude == 0.0:
            return self.mean
        arg = 2.0 * math.pi * t / self.periods
        var = self.amplitude * np.sin(arg + self.phases).sum(axis=1)
        return self.mean + np.array([var[0], var[1], 0.0])
