"""What the benchmark flies: vehicle variants, three disjoint sets of missions, and the fault runs.

Three sets, disjoint in mission families and in seeds (DESIGN.md, "How results are counted"):

* **train** -- the healthy missions a model is fitted on: the scenario library's healthy
  missions (``rudder-fd simulate --list``: seven scripted ones and six healthy_envelope_*
  drawn at random), seed :data:`TRAIN_SEED`;
* **dev** -- the development set, for tuning: :data:`DEV_FAMILIES`, seeds from
  :data:`DEV_SEED`;
* **locked** -- the locked test set, run to report and never to tune: :data:`LOCKED_FAMILIES`
  (other routes -- line tracking, undulation, shallow transects in beam seas -- speeds
  1.5-2.5 m/s, depths to 50 m, sea states to Hs 2.5 m and currents to 0.5 m/s), seeds from
  :data:`LOCKED_SEED`. When a change is made because of a locked result, the set is spent:
  draw a new one (change :data:`LOCKED_SEED` and the families) and say so in docs/evaluation.md.

Every mission is generated from its family and seed, so a run is reproducible and the cache
can key on them. Each vehicle variant (:data:`CONFIGS`: both presets, roll control off and
on) gets its own model, trained on its own healthy missions.
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Final

import numpy as np

from rudder_fd.fins import FINS

TRAIN_SEED: Final[int] = 101
DEV_SEED: Final[int] = 10_000
LOCKED_SEED: Final[int] = 210_000
"""The ninth locked set (families locked9_*: line tracking, undulation, shallow transects in beam
seas), drawn before any of its runs was analysed. The eighth (seed 190000, families locked8_*:
slaloms, surfacing for fixes, inspection by small corrections) was spent by moving its families
into the development set after its fifth run. The seventh (seed 170000, families
locked7_*: target pursuit, yo-yo profiles, S-turns) was spent by the revert that followed its
fourth run, its families moved into the development set. The sixth (seed 150000, families locked6_*: figure eights,
spirals, weaving) was spent by moving its families into the development set after its second run
(its weave failures traced and the isolator changed for them). The fifth (seed 130000, families
locked5_*: station orbits, speed work, long climbs and dives) was spent by the revert that
followed its fourth run. The first (seed 50000, families locked_*) was spent by the fix that
followed its fourth run, the second (seed 70000, families locked2_*) by the training missions
added after its first run, the third (seed 90000, families locked3_*: expanding squares, depth
yo-yos, stars) by the development family and pitch-alarm change that followed its fourth run,
the fourth (seed 110000, families locked4_*: racetracks, helices, terrain following) by moving
its families into the development set after its eighth run (docs/evaluation.md)."""

TRAIN_SCENARIOS: Final[tuple[str, ...]] = ('healthy_survey', 'healthy_turns', 'healthy_zigzag',
                                           'healthy_depth_changes', 'healthy_rough', 'healthy_combined', 'healthy_mixed',
                                           *(f'healthy_envelope_{k}' for k in range(1, 7)))
"""The healthy_envelope_* missions since the third locked set: the scripted seven show one
manoeuvre at a time, and the second locked set's false alarms came where hard turns, depth
changes, speed and waves came together, beyond anything the model had been trained on."""
TRAIN_DURATION_S: Final[float] = 900.0

WINDOW_S: Final[float] = 60.0
"""A diagnosis counts only within this long after the onset (deflection) or after the fault
becomes observable (jam, blade off)."""


@dataclass(frozen=True)
class Config:
    """A vehicle variant: plant preset and whether its autopilot holds roll."""

    name: str
    vehicle: str
    roll_control: bool


CONFIGS: Final[tuple[Config, ...]] = (
    Config('sailfish210', 'sailfish210', False),
    Config('sailfish210_roll', 'sailfish210', True),
    Config('remus100', 'remus100', False),
    Config('remus100_roll', 'remus100', True),
)
CONFIG_BY_NAME: Final[dict[str, Config]] = {c.name: c for c in CONFIGS}


@dataclass(frozen=True)
class Run:
    """One simulated mission of the benchmark.

    label : unique within its set and config
    family : mission family (a library scenario name for the training set)
    seed : seed of the mission draw and of the simulation
    duration_s : length (s)
    kind : 'healthy', 'deflection', 'loss_of_effectiveness', 'jam' or 'blade_off'
    fault : the ``--fault`` spec, or None
    degrees : deflection size (deg), or None
    """

    label: str
    family: str
    seed: int
    duration_s: float
    kind: str = 'healthy'
    fault: str | None = None
    degrees: float | None = None


# -- mission families ----------------------------------------------------------------------------

def _environment(rng: np.random.Generator, current: tuple[float, float], hs: tuple[float, float]) -> dict[str, Any]:
    return {'current': {'speed_mps': round(float(rng.uniform(*current)), 3),
                        'direction_deg': round(float(rng.uniform(0, 360)), 1),
                        'variation_mps': 0.05, 'period_s': round(float(rng.uniform(400, 1200)))},
            'waves': {'significant_height_m': round(float(rng.uniform(*hs)), 2),
                      'peak_period_s': round(float(rng.uniform(5, 10)), 1),
                      'direction_deg': round(float(rng.uniform(0, 360)), 1)}}


def _schedule_mission(points: list[dict[str, Any]]) -> dict[str, Any]:
    """A 'schedule' mission of setpoint ``points``, starting at the first one's speed, depth and heading."""
    first = points[0]
    return {'kind': 'schedule', 'speed_mps': first['speed_mps'], 'depth_m': first['depth_m'],
            'heading_deg': first['heading_deg'], 'schedule': points}


def _schedule(rng: np.random.Generator, duration: float, *, gap: tuple[float, float], turn: tuple[float, float],
              depth: tuple[float, float], speed: tuple[float, float], p_depth: float, p_speed: float,
              first: float) -> dict[str, Any]:
    heading = float(rng.uniform(0, 360))
    d0, s0 = float(rng.uniform(*depth)), float(rng.uniform(*speed))
    points = [{'t_s': 0.0, 'depth_m': round(d0, 1), 'heading_deg': round(heading, 1), 'speed_mps': round(s0, 2)}]
    t = first
    while t < duration:
        heading = (heading + float(rng.choice((-1, 1))) * float(rng.uniform(*turn))) % 360
        p = {'t_s': round(t, 1), 'heading_deg': round(heading, 1)}
        if rng.random() < p_depth:
            p['depth_m'] = round(float(rng.uniform(*depth)), 1)
        if rng.random() < p_speed:
            p['speed_mps'] = round(float(rng.uniform(*speed)), 2)
        points.append(p)
        t += float(rng.uniform(*gap))
    return _schedule_mission(points)


def _dev_schedule(rng, duration):
    return (_schedule(rng, duration, gap=(60, 150), turn=(30, 120), depth=(6, 25), speed=(1.6, 2.4),
                      p_depth=0.5, p_speed=0.3, first=float(rng.uniform(60, 120))),
            _environment(rng, (0.0, 0.3), (0.0, 1.5)))


def _dev_lawnmower(rng, duration):
    speed = round(float(rng.uniform(1.6, 2.4)), 2)
    mission = {'kind': 'lawnmower', 'speed_mps': speed, 'depth_m': round(float(rng.uniform(6, 25)), 1),
               'heading_deg': round(float(rng.uniform(0, 360)), 1),
               'leg_length_m': round(float(rng.uniform(150, 400))), 'spacing_m': round(float(rng.uniform(30, 60))),
               'legs': 8}
    return mission, _environment(rng, (0.0, 0.3), (0.0, 1.5))


def _zigzag(rng: np.random.Generator, *, speed: tuple[float, float], depth: tuple[float, float],
            leg: tuple[float, float], spacing: tuple[float, float], legs: int, amplitude: tuple[float, float],
            period: tuple[float, float]) -> dict[str, Any]:
    """A lawnmower of ``legs`` legs with a heading zigzag on top, drawn from the ranges given."""
    s = round(float(rng.uniform(*speed)), 2)
    return {'kind': 'lawnmower', 'speed_mps': s, 'depth_m': round(float(rng.uniform(*depth)), 1),
            'heading_deg': round(float(rng.uniform(0, 360)), 1),
            'leg_length_m': round(float(rng.uniform(*leg))), 'spacing_m': round(float(rng.uniform(*spacing))),
            'legs': legs,
            'zigzag': {'amplitude_deg': round(float(rng.uniform(*amplitude)), 1),
                       'period_s': round(float(rng.uniform(*period)))}}


def _dev_zigzag(rng, duration):
    return (_zigzag(rng, speed=(1.6, 2.4), depth=(5, 30), leg=(600, 1400), spacing=(60, 140), legs=4,
                    amplitude=(15, 30), period=(40, 90)),
            _environment(rng, (0.1, 0.4), (1.0, 2.2)))


def _dev_rough(rng, duration):
    return (_schedule(rng, duration, gap=(40, 100), turn=(90, 180), depth=(5, 35), speed=(1.7, 2.5),
                      p_depth=0.7, p_speed=0.5, first=float(rng.uniform(40, 100))),
            _environment(rng, (0.1, 0.4), (1.2, 2.4)))


def _dev_transit(rng, duration):
    """A transit along a random polygon of waypoints (legs 200-700 m, turns 20-160 deg), a new
    depth at each (4-50 m), in currents of 0.2-0.5 m/s: the envelope's edges (depth, current,
    slow and fast legs) that the other dev families leave out, on a route none of the sets flies."""
    speed = round(float(rng.uniform(1.5, 2.5)), 2)
    heading = float(rng.uniform(0, 2 * math.pi))
    north = east = 0.0
    points = []
    travelled = 0.0
    while travelled < speed * duration * 1.3:
        leg = float(rng.uniform(200, 700))
        north += leg * math.cos(heading)
        east += leg * math.sin(heading)
        travelled += leg
        points.append({'north_m': round(north, 1), 'east_m': round(east, 1),
                       'depth_m': round(float(rng.uniform(4, 50)), 1)})
        heading += float(rng.choice((-1, 1))) * math.radians(float(rng.uniform(20, 160)))
    mission = {'kind': 'waypoints', 'speed_mps': speed, 'depth_m': points[0]['depth_m'],
               'heading_deg': round(math.degrees(float(np.arctan2(points[0]['east_m'], points[0]['north_m']))) % 360, 1),
               'waypoints': points}
    return mission, _environment(rng, (0.2, 0.5), (0.0, 2.5))


def _dev_racetrack(rng, duration):
    """A racetrack: two parallel legs of 300-800 m joined by 180 deg turns (two 90 deg corners
    50-150 m apart), a new depth (4-50 m) at every corner, in a current of 0.1-0.5 m/s."""
    speed = round(float(rng.uniform(1.5, 2.5)), 2)
    length, width = float(rng.uniform(300, 800)), float(rng.uniform(50, 150))
    heading = float(rng.uniform(0, 2 * math.pi))
    side = float(rng.choice((-1, 1)))
    ahead = np.array([math.cos(heading), math.sin(heading)])
    across = side * np.array([-ahead[1], ahead[0]])
    corners = [length * ahead, length * ahead + width * across, width * across, np.zeros(2)]
    points, travelled = [], 0.0
    while travelled < speed * duration * 1.3:
        for c in corners:
            points.append({'north_m': round(float(c[0]), 1), 'east_m': round(float(c[1]), 1),
                           'depth_m': round(float(rng.uniform(4, 50)), 1)})
        travelled += 2 * (length + width)
    mission = {'kind': 'waypoints', 'speed_mps': speed, 'depth_m': points[0]['depth_m'],
               'heading_deg': round(math.degrees(heading) % 360, 1), 'waypoints': points}
    return mission, _environment(rng, (0.1, 0.5), (0.0, 2.5))


def _dev_helix(rng, duration):
    """A helix: heading steps of 30-90 deg every 20-50 s, always the same way round, while the
    depth alternates between 4-15 m and 30-50 m every second step (spiral climbs and dives)."""
    turn = float(rng.choice((-1, 1)))
    heading = float(rng.uniform(0, 360))
    s0 = round(float(rng.uniform(1.5, 2.5)), 2)
    points = [{'t_s': 0.0, 'depth_m': round(float(rng.uniform(4, 15)), 1), 'heading_deg': round(heading, 1),
               'speed_mps': s0}]
    t, k = float(rng.uniform(30, 60)), 0
    while t < duration:
        heading = (heading + turn * float(rng.uniform(30, 90))) % 360
        p = {'t_s': round(t, 1), 'heading_deg': round(heading, 1)}
        if k % 2 == 0:
            p['depth_m'] = round(float(rng.uniform(30, 50) if (k // 2) % 2 == 0 else rng.uniform(4, 15)), 1)
        if rng.random() < 0.2:
            p['speed_mps'] = round(float(rng.uniform(1.5, 2.5)), 2)
        points.append(p)
        t += float(rng.uniform(20, 50))
        k += 1
    mission = _schedule_mission(points)
    return mission, _environment(rng, (0.0, 0.4), (0.5, 2.5))


def _dev_terrain(rng, duration):
    """Terrain following: depth steps of 3-12 m every 20-60 s within 4-50 m on a near-constant
    heading (10-40 deg course changes every few minutes), some speed changes."""
    heading = float(rng.uniform(0, 360))
    depth = float(rng.uniform(10, 40))
    s0 = round(float(rng.uniform(1.5, 2.5)), 2)
    points = [{'t_s': 0.0, 'depth_m': round(depth, 1), 'heading_deg': round(heading, 1), 'speed_mps': s0}]
    t, next_turn = float(rng.uniform(20, 60)), float(rng.uniform(120, 300))
    while t < duration:
        depth = min(50.0, max(4.0, depth + float(rng.choice((-1, 1))) * float(rng.uniform(3, 12))))
        p = {'t_s': round(t, 1), 'depth_m': round(depth, 1)}
        if t >= next_turn:
            heading = (heading + float(rng.choice((-1, 1))) * float(rng.uniform(10, 40))) % 360
            p['heading_deg'] = round(heading, 1)
            next_turn = t + float(rng.uniform(120, 300))
        if rng.random() < 0.15:
            p['speed_mps'] = round(float(rng.uniform(1.5, 2.5)), 2)
        points.append(p)
        t += float(rng.uniform(20, 60))
    mission = _schedule_mission(points)
    return mission, _environment(rng, (0.0, 0.5), (0.0, 2.5))


def _route_mission(speed: float, points: list[dict[str, float]]) -> dict[str, Any]:
    """A 'waypoints' mission along ``points``, starting at the first one's depth, headed for it."""
    first = points[0]
    return {'kind': 'waypoints', 'speed_mps': speed, 'depth_m': first['depth_m'],
            'heading_deg': round(math.degrees(math.atan2(first['east_m'], first['north_m'])) % 360, 1),
            'waypoints': points}


def _dev_eight(rng, duration):
    """Figure eights: two circles of one radius (60-200 m) touching at the crossing, flown one
    each way round (12 waypoints a circle), 1-2 eights at a depth of their own (4-50 m), joined by
    transits of 200-500 m; route for the whole run at full speed in the strongest current."""
    speed = round(float(rng.uniform(1.5, 2.5)), 2)
    points: list[dict[str, float]] = []
    travelled, here = 0.0, np.zeros(2)
    while travelled < (speed + 0.5) * duration * 1.1:
        radius, axis = float(rng.uniform(60, 200)), float(rng.uniform(0, 2 * math.pi))
        depth = round(float(rng.uniform(4, 50)), 1)
        if points:
            leg, bearing = float(rng.uniform(200, 500)), float(rng.uniform(0, 2 * math.pi))
            here = here + leg * np.array([math.cos(bearing), math.sin(bearing)])
            points.append({'north_m': round(float(here[0]), 1), 'east_m': round(float(here[1]), 1), 'depth_m': depth})
            travelled += leg
        along = np.array([math.cos(axis), math.sin(axis)])
        for _ in range(int(rng.integers(1, 3))):
            for side in (1.0, -1.0):           # the first circle one way round, the second the other
                centre = here + side * radius * along
                start = axis + (math.pi if side > 0 else 0.0)
                for k in range(1, 13):
                    a = start - side * 2 * math.pi * k / 12
                    q = centre + radius * np.array([math.cos(a), math.sin(a)])
                    points.append({'north_m': round(float(q[0]), 1), 'east_m': round(float(q[1]), 1),
                                   'depth_m': depth})
                travelled += 24 * radius * math.sin(math.pi / 12)
        here = np.array([points[-1]['north_m'], points[-1]['east_m']])
    return _route_mission(speed, points), _environment(rng, (0.0, 0.5), (0.0, 2.5))


def _dev_spiral(rng, duration):
    """Spirals: out from a point and back in (radius 40 -> 250-400 m -> 40 m, 16 waypoints a
    turn, either way round), the depth gliding on a straight line from one end to the other of
    4-50 m over each half; the yaw rate falls and rises with the radius. Route for the whole run
    at full speed in the strongest current."""
    speed = round(float(rng.uniform(1.5, 2.5)), 2)
    points: list[dict[str, float]] = []
    travelled, centre = 0.0, np.zeros(2)
    while travelled < (speed + 0.5) * duration * 1.1:
        outer, turns = float(rng.uniform(250, 400)), int(rng.integers(3, 6))
        way, phase = float(rng.choice((-1, 1))), float(rng.uniform(0, 2 * math.pi))
        d0, d1 = float(rng.uniform(4, 50)), float(rng.uniform(4, 50))
        n = 16 * turns
        radii = [40.0 + (outer - 40.0) * k / n for k in range(n + 1)]
        for half, (rs, da, db) in enumerate(((radii, d0, d1), (radii[::-1][1:], d1, d0))):
            for k, r in enumerate(rs):
                a = phase + way * 2 * math.pi * (k if half == 0 else n + 1 + k) / 16
                q = centre + r * np.array([math.cos(a), math.sin(a)])
                points.append({'north_m': round(float(q[0]), 1), 'east_m': round(float(q[1]), 1),
                               'depth_m': round(da + (db - da) * k / max(1, len(rs) - 1), 1)})
        travelled += 2 * sum(2 * math.pi * r / 16 for r in radii)
        centre = centre + float(rng.uniform(300, 600)) * np.array([math.cos(phase), math.sin(phase)])
    return _route_mission(speed, points), _environment(rng, (0.0, 0.5), (0.0, 2.5))


def _dev_weave(rng, duration):
    """Weaving: heading and depth swing smoothly (setpoints every 5 s): the heading about a course
    that drifts 0-0.3 deg/s, by 10-45 deg with a period of 30-120 s, the depth about 10-40 m by
    2-10 m with a period of 40-200 s (held within 4-50 m); every 60-300 s a new speed
    (1.5-2.5 m/s), and each swing's amplitude and period drawn anew every 2-6 of its periods (the
    course and mean depth moved so the setpoints run on: the mean depth within 10-40 m)."""
    course, drift = float(rng.uniform(0, 360)), float(rng.uniform(-0.3, 0.3))
    mean_depth = float(rng.uniform(10, 40))

    def swing(amplitude, period):
        return float(rng.uniform(*amplitude)), float(rng.uniform(*period)), float(rng.uniform(0, 2 * math.pi))

    h_amp, h_per, h_ph = swing((10, 45), (30, 120))
    d_amp, d_per, d_ph = swing((2, 10), (40, 200))
    h_until, d_until = float(rng.integers(2, 7)) * h_per, float(rng.integers(2, 7)) * d_per
    next_speed = float(rng.uniform(60, 300))
    points: list[dict[str, Any]] = []
    t = 0.0
    while t < duration:
        if t >= h_until:            # a new swing, its course moved so that the heading runs on
            was = h_amp * math.sin(2 * math.pi * t / h_per + h_ph)
            h_amp, h_per, h_ph = swing((10, 45), (30, 120))
            course += was - h_amp * math.sin(2 * math.pi * t / h_per + h_ph)
            h_until = t + float(rng.integers(2, 7)) * h_per
        if t >= d_until:
            was = d_amp * math.sin(2 * math.pi * t / d_per + d_ph)
            d_amp, d_per, d_ph = swing((2, 10), (40, 200))
            mean_depth = min(40.0, max(10.0, mean_depth + was - d_amp * math.sin(2 * math.pi * t / d_per + d_ph)))
            d_until = t + float(rng.integers(2, 7)) * d_per
        heading = (course + drift * t + h_amp * math.sin(2 * math.pi * t / h_per + h_ph)) % 360
        depth = min(50.0, max(4.0, mean_depth + d_amp * math.sin(2 * math.pi * t / d_per + d_ph)))
        p: dict[str, Any] = {'t_s': round(t, 1), 'heading_deg': round(heading, 1), 'depth_m': round(depth, 1)}
        if not points:
            p['speed_mps'] = round(float(rng.uniform(1.5, 2.5)), 2)
        else:
            next_speed = _speed_change(rng, p, t, next_speed)
        points.append(p)
        t += 5.0
    return _schedule_mission(points), _environment(rng, (0.0, 0.5), (0.0, 2.5))


def _speed_change(rng: np.random.Generator, p: dict[str, Any], t: float, next_speed: float) -> float:
    """Give setpoint ``p`` a new speed (1.5-2.5 m/s) once ``t`` reaches ``next_speed``; return
    when the next change comes (60-300 s later)."""
    if t < next_speed:
        return next_speed
    p['speed_mps'] = round(float(rng.uniform(1.5, 2.5)), 2)
    return t + float(rng.uniform(60, 300))


def _ou(rng: np.random.Generator, x: float, sd: float, tau_s: float, dt_s: float) -> float:
    """One step of an Ornstein-Uhlenbeck process of stationary spread ``sd`` and correlation time ``tau_s``."""
    a = math.exp(-dt_s / tau_s)
    return a * x + sd * math.sqrt(1.0 - a * a) * float(rng.standard_normal())


def _dev_pursuit(rng, duration):
    """Pursuit of a moving target: heading and depth setpoints every 2 s follow a random walk (the
    heading rate an Ornstein-Uhlenbeck process of spread 1-4 deg/s and correlation time 10-60 s,
    the depth rate one of 0.1-0.4 m/s and 20-80 s, the depth held within 4-50 m); every 60-300 s
    a new speed (1.5-2.5 m/s)."""
    rate_sd, rate_tau = float(rng.uniform(1, 4)), float(rng.uniform(10, 60))
    dz_sd, dz_tau = float(rng.uniform(0.1, 0.4)), float(rng.uniform(20, 80))
    heading, depth = float(rng.uniform(0, 360)), float(rng.uniform(8, 40))
    rate = dz = 0.0
    next_speed = float(rng.uniform(60, 300))
    points: list[dict[str, Any]] = [{'t_s': 0.0, 'heading_deg': round(heading, 1), 'depth_m': round(depth, 1),
                                     'speed_mps': round(float(rng.uniform(1.5, 2.5)), 2)}]
    t = 2.0
    while t < duration:
        rate, dz = _ou(rng, rate, rate_sd, rate_tau, 2.0), _ou(rng, dz, dz_sd, dz_tau, 2.0)
        heading = (heading + 2.0 * rate) % 360
        depth += 2.0 * dz
        if not 4.0 <= depth <= 50.0:
            depth, dz = min(50.0, max(4.0, depth)), -dz
        p: dict[str, Any] = {'t_s': round(t, 1), 'heading_deg': round(heading, 1), 'depth_m': round(depth, 1)}
        next_speed = _speed_change(rng, p, t, next_speed)
        points.append(p)
        t += 2.0
    return _schedule_mission(points), _environment(rng, (0.0, 0.5), (0.0, 2.5))


def _dev_sawtooth(rng, duration):
    """A yo-yo profile: the depth setpoint ramped (every 1 s) at 0.1-0.4 m/s between a shallow
    turn point (4-15 m) and a deep one (25-50 m), drawn anew at each, on straight legs of 150-600 s
    joined by course changes of 20-120 deg; every 2-4 legs a new speed (1.5-2.5 m/s)."""
    heading, depth = float(rng.uniform(0, 360)), float(rng.uniform(4, 15))
    ramp, target = float(rng.uniform(0.1, 0.4)), float(rng.uniform(25, 50))
    leg_end, speed_legs = float(rng.uniform(150, 600)), int(rng.integers(2, 5))
    points: list[dict[str, Any]] = [{'t_s': 0.0, 'heading_deg': round(heading, 1), 'depth_m': round(depth, 1),
                                     'speed_mps': round(float(rng.uniform(1.5, 2.5)), 2)}]
    t = 1.0
    while t < duration:
        step = math.copysign(min(ramp, abs(target - depth)), target - depth)
        depth += step
        p: dict[str, Any] = {'t_s': round(t, 1), 'depth_m': round(depth, 1)}
        if abs(target - depth) < 1e-9:     # a turn point: the next one on the other side, another rate
            ramp = float(rng.uniform(0.1, 0.4))
            target = float(rng.uniform(4, 15) if target > 20 else rng.uniform(25, 50))
        if t >= leg_end:
            heading = (heading + float(rng.choice((-1, 1))) * float(rng.uniform(20, 120))) % 360
            p['heading_deg'] = round(heading, 1)
            leg_end = t + float(rng.uniform(150, 600))
            speed_legs -= 1
            if speed_legs == 0:
                p['speed_mps'] = round(float(rng.uniform(1.5, 2.5)), 2)
                speed_legs = int(rng.integers(2, 5))
        points.append(p)
        t += 1.0
    return _schedule_mission(points), _environment(rng, (0.0, 0.5), (0.0, 2.5))


def _dev_sturn(rng, duration):
    """S-turns: the heading setpoint ramped (every 1 s) at 2-8 deg/s through turns of 30-150 deg,
    each the other way round from the last, with straight runs of 20-120 s between them; a new
    depth (4-50 m) after every 2-5 turns and a new speed (1.5-2.5 m/s) after every 3-6."""
    heading, way = float(rng.uniform(0, 360)), float(rng.choice((-1, 1)))
    points: list[dict[str, Any]] = [{'t_s': 0.0, 'heading_deg': round(heading, 1),
                                     'depth_m': round(float(rng.uniform(4, 50)), 1),
                                     'speed_mps': round(float(rng.uniform(1.5, 2.5)), 2)}]
    t = float(rng.uniform(20, 120))
    depth_in, speed_in = int(rng.integers(2, 6)), int(rng.integers(3, 7))
    while t < duration:
        left, rate = float(rng.uniform(30, 150)), float(rng.uniform(2, 8))
        while left > 0 and t < duration:
            turn = min(rate, left)
            heading = (heading + way * turn) % 360
            left -= turn
            points.append({'t_s': round(t, 1), 'heading_deg': round(heading, 1)})
            t += 1.0
        way = -way
        depth_in, speed_in = depth_in - 1, speed_in - 1
        p: dict[str, Any] = {'t_s': round(t, 1)}
        if depth_in == 0:
            p['depth_m'] = round(float(rng.uniform(4, 50)), 1)
            depth_in = int(rng.integers(2, 6))
        if speed_in == 0:
            p['speed_mps'] = round(float(rng.uniform(1.5, 2.5)), 2)
            speed_in = int(rng.integers(3, 7))
        if len(p) > 1:
            points.append(p)
        t += float(rng.uniform(20, 120))
    return _schedule_mission(points), _environment(rng, (0.0, 0.5), (0.0, 2.5))


def _dev_slalom(rng, duration):
    """Slalom: bursts of 60-240 s in which the heading setpoint (every 1 s) swings about the
    course by 5-15 deg with a period of 15-40 s, between straight holds of 30-150 s; each burst
    on a course 0-60 deg from the last, a new depth (4-50 m) after every 2-4 bursts and a new
    speed (1.5-2.5 m/s) after every 2-5."""
    course = float(rng.uniform(0, 360))
    points: list[dict[str, Any]] = [{'t_s': 0.0, 'heading_deg': round(course, 1),
                                     'depth_m': round(float(rng.uniform(4, 50)), 1),
                                     'speed_mps': round(float(rng.uniform(1.5, 2.5)), 2)}]
    t = float(rng.uniform(30, 150))
    depth_in, speed_in = int(rng.integers(2, 5)), int(rng.integers(2, 6))
    while t < duration:
        course = (course + float(rng.uniform(-60, 60))) % 360
        amplitude, period = float(rng.uniform(5, 15)), float(rng.uniform(15, 40))
        length = period * max(1, round(float(rng.uniform(60, 240)) / period))    # whole swings: it ends on course
        start = t
        while t <= start + length and t < duration:
            heading = (course + amplitude * math.sin(2 * math.pi * (t - start) / period)) % 360
            points.append({'t_s': round(t, 1), 'heading_deg': round(heading, 1)})
            t += 1.0
        if t >= duration:
            break
        depth_in, speed_in = depth_in - 1, speed_in - 1
        p: dict[str, Any] = {'t_s': round(t, 1), 'heading_deg': round(course, 1)}
        if depth_in == 0:
            p['depth_m'] = round(float(rng.uniform(4, 50)), 1)
            depth_in = int(rng.integers(2, 5))
        if speed_in == 0:
            p['speed_mps'] = round(float(rng.uniform(1.5, 2.5)), 2)
            speed_in = int(rng.integers(2, 6))
        points.append(p)
        t += float(rng.uniform(30, 150))
    return _schedule_mission(points), _environment(rng, (0.0, 0.5), (0.0, 2.5))


def _dev_popup(rng, duration):
    """Surfacing for fixes: cruise at 20-50 m, every 150-500 s a climb (the depth setpoint ramped
    every 1 s at 0.2-0.5 m/s) to 4-6 m, a hold there of 30-120 s in the waves, a course change of
    20-120 deg, and a dive at 0.2-0.5 m/s to a new cruise depth; a new speed (1.5-2.5 m/s) at
    every surfacing."""
    heading, depth = float(rng.uniform(0, 360)), float(rng.uniform(20, 50))
    points: list[dict[str, Any]] = [{'t_s': 0.0, 'heading_deg': round(heading, 1), 'depth_m': round(depth, 1),
                                     'speed_mps': round(float(rng.uniform(1.5, 2.5)), 2)}]
    t = float(rng.uniform(150, 500))

    def ramp(t: float, depth: float, target: float) -> tuple[float, float]:
        rate = float(rng.uniform(0.2, 0.5))
        while abs(target - depth) > 1e-9 and t < duration:
            depth += math.copysign(min(rate, abs(target - depth)), target - depth)
            points.append({'t_s': round(t, 1), 'depth_m': round(depth, 1)})
            t += 1.0
        return t, depth

    while t < duration:
        t, depth = ramp(t, depth, float(rng.uniform(4, 6)))
        t += float(rng.uniform(30, 120))
        heading = (heading + float(rng.choice((-1, 1))) * float(rng.uniform(20, 120))) % 360
        points.append({'t_s': round(t, 1), 'heading_deg': round(heading, 1),
                       'speed_mps': round(float(rng.uniform(1.5, 2.5)), 2)})
        t, depth = ramp(t + 1.0, depth, float(rng.uniform(20, 50)))
        t += float(rng.uniform(150, 500))
    return _schedule_mission(points), _environment(rng, (0.0, 0.5), (0.0, 2.5))


def _dev_inspect(rng, duration):
    """Inspection by small corrections: heading steps of 3-25 deg and depth steps of 0.5-4 m
    (within 4-50 m), each at its own random times every 8-40 s; every 300-700 s a repositioning
    (a turn of 60-180 deg and a depth change of 10-30 m at once); every 60-300 s a new speed
    (1.5-2.5 m/s)."""
    heading, depth = float(rng.uniform(0, 360)), float(rng.uniform(8, 40))
    points: list[dict[str, Any]] = [{'t_s': 0.0, 'heading_deg': round(heading, 1), 'depth_m': round(depth, 1),
                                     'speed_mps': round(float(rng.uniform(1.5, 2.5)), 2)}]
    next_h, next_d = float(rng.uniform(8, 40)), float(rng.uniform(8, 40))
    next_move, next_speed = float(rng.uniform(300, 700)), float(rng.uniform(60, 300))
    t = 1.0
    while t < duration:
        p: dict[str, Any] = {'t_s': round(t, 1)}
        if t >= next_move:
            heading = (heading + float(rng.choice((-1, 1))) * float(rng.uniform(60, 180))) % 360
            away = float(rng.uniform(10, 30))
            depth = depth + away if depth + away <= 50 else depth - away if depth - away >= 4 else float(rng.uniform(4, 50))
            p['heading_deg'], p['depth_m'] = round(heading, 1), round(depth, 1)
            next_move = t + float(rng.uniform(300, 700))
            next_h, next_d = t + float(rng.uniform(8, 40)), t + float(rng.uniform(8, 40))
        else:
            if t >= next_h:
                heading = (heading + float(rng.choice((-1, 1))) * float(rng.uniform(3, 25))) % 360
                p['heading_deg'] = round(heading, 1)
                next_h = t + float(rng.uniform(8, 40))
            if t >= next_d:
                step = float(rng.choice((-1, 1))) * float(rng.uniform(0.5, 4))
                depth = depth + step if 4 <= depth + step <= 50 else depth - step
                p['depth_m'] = round(depth, 1)
                next_d = t + float(rng.uniform(8, 40))
        next_speed = _speed_change(rng, p, t, next_speed)
        if len(p) > 1:
            points.append(p)
        t += 1.0
    return _schedule_mission(points), _environment(rng, (0.0, 0.5), (0.0, 2.5))


def _sines(rng: np.random.Generator, n: int, spread: float, periods: tuple[float, float]) -> Callable[[float], float]:
    """A smooth random signal: ``n`` sines of random periods (s) and phases whose sum has the
    standard deviation ``spread``."""
    omega = 2 * math.pi / rng.uniform(*periods, size=n)
    phase = rng.uniform(0, 2 * math.pi, size=n)
    weight = rng.uniform(0.5, 1.0, size=n)
    amp = spread * math.sqrt(2.0) * weight / math.sqrt(float(weight @ weight))
    return lambda t: float(amp @ np.sin(omega * t + phase))


def _locked_track(rng, duration):
    """Line tracking (a pipeline or cable survey): the heading setpoint (every 1 s) follows a
    line whose bearing meanders about its course (a sum of sines of spread 2-6 deg, periods of
    20-120 s) and the depth setpoint follows the seabed at a fixed altitude (a sum of sines of
    spread 1-4 m, periods of 60-300 s, about 15-40 m; within 4-50 m), both at once; every
    400-900 s a new line (a turn of 90-180 deg), with a new speed (1.5-2.5 m/s)."""
    course, t = float(rng.uniform(0, 360)), 0.0
    points: list[dict[str, Any]] = []
    while t < duration:
        meander = _sines(rng, 3, float(rng.uniform(2, 6)), (20, 120))
        seabed = _sines(rng, 3, float(rng.uniform(1, 4)), (60, 300))
        mean_depth, end = float(rng.uniform(15, 40)), t + float(rng.uniform(400, 900))
        p: dict[str, Any] = {'t_s': round(t, 1), 'speed_mps': round(float(rng.uniform(1.5, 2.5)), 2)}
        while t < min(end, duration):
            p['heading_deg'] = round((course + meander(t)) % 360, 1)
            p['depth_m'] = round(min(50.0, max(4.0, mean_depth + seabed(t))), 1)
            points.append(p)
            t += 1.0
            p = {'t_s': round(t, 1)}
        course = (course + float(rng.choice((-1, 1))) * float(rng.uniform(90, 180))) % 360
    return _schedule_mission(points), _environment(rng, (0.0, 0.5), (0.0, 2.5))


def _locked_undulate(rng, duration):
    """Undulation (a towed-profiler's path): the depth setpoint (every 1 s) swings by 2-8 m
    with a period of 40-150 s about a mean depth of 10-40 m (and at least 4 m plus the swing),
    on straight legs of 200-600 s joined by course changes of 30-150 deg; each leg its own mean
    depth, swing and speed (1.5-2.5 m/s)."""
    heading, t = float(rng.uniform(0, 360)), 0.0
    points: list[dict[str, Any]] = []
    while t < duration:
        swing, period = float(rng.uniform(2, 8)), float(rng.uniform(40, 150))
        mean_depth = float(rng.uniform(max(10.0, 4.0 + swing), 40))
        start, end = t, t + float(rng.uniform(200, 600))
        p: dict[str, Any] = {'t_s': round(t, 1), 'heading_deg': round(heading, 1),
                             'speed_mps': round(float(rng.uniform(1.5, 2.5)), 2)}
        while t < min(end, duration):
            p['depth_m'] = round(mean_depth + swing * math.sin(2 * math.pi * (t - start) / period), 1)
            points.append(p)
            t += 1.0
            p = {'t_s': round(t, 1)}
        heading = (heading + float(rng.choice((-1, 1))) * float(rng.uniform(30, 150))) % 360
    return _schedule_mission(points), _environment(rng, (0.0, 0.5), (0.0, 2.5))


def _locked_beam(rng, duration):
    """Shallow transects in beam seas: straight lines of 150-500 s at 4-10 m depth, each flown
    back the other way (turns of 180 deg, alternately to port and starboard), with the waves
    (Hs 1-2.5 m) from abeam and a current of 0.2-0.5 m/s; each line a new depth and speed
    (1.5-2.5 m/s)."""
    course, way, t = float(rng.uniform(0, 360)), float(rng.choice((-1, 1))), 0.0
    points: list[dict[str, Any]] = []
    while t < duration:
        points.append({'t_s': round(t, 1), 'heading_deg': round(course, 1),
                       'depth_m': round(float(rng.uniform(4, 10)), 1),
                       'speed_mps': round(float(rng.uniform(1.5, 2.5)), 2)})
        t += float(rng.uniform(150, 500))
        course, way = (course + 180.0) % 360, -way
        points.append({'t_s': round(t, 1), 'heading_deg': round((course - way * 90.0) % 360, 1)})
        t += 20.0                          # the turn in two halves, so it goes round the chosen way
    environment = _environment(rng, (0.2, 0.5), (1.0, 2.5))
    environment['waves']['direction_deg'] = round((points[0]['heading_deg'] + float(rng.choice((-90, 90)))) % 360, 1)
    return _schedule_mission(points), environment


ENVELOPE_SEED: Final[int] = 20_000
"""healthy_envelope_k was drawn with seed ENVELOPE_SEED + k (:func:`envelope_scenario_yaml`)."""

_ENVELOPE_HEAD = """# healthy_envelope_{k}: hard manoeuvres combined, in waves -- one of six drawn at random (seed {seed})
# from the ranges of the operating envelope: heading changes of 20-180 deg every 40-150 s, half
# of them with a depth change (4-40 m), speed changes (1.5-2.5 m/s), current up to 0.4 m/s,
# Hs up to 2.5 m. The scripted missions above exercise one manoeuvre at a time; healthy data
# must also show them together (a 170 deg turn while climbing 15 m at 2.4 m/s in waves), or
# the predictor meets them first in a mission it monitors.
"""


def envelope_scenario_yaml(k: int) -> str:
    """The text of the library's ``healthy_envelope_{k}.yaml`` (k = 1..6), drawn from its seed.

    A training mission, not a benchmark family: drawn once and kept as a library file, so
    ``make model`` and ``rudder-fd simulate --scenario`` fly it like the scripted ones
    (``test_scenario.py`` checks the files are exactly this).
    """
    import yaml

    seed = ENVELOPE_SEED + k
    rng = np.random.default_rng([seed, 7])
    mission = _schedule(rng, 900.0, gap=(40, 150), turn=(20, 180), depth=(4, 40), speed=(1.5, 2.5),
                        p_depth=0.5, p_speed=0.4, first=float(rng.uniform(30, 90)))
    env = _environment(rng, (0.0, 0.4), (0.0, 2.5))
    speeds = [p['speed_mps'] for p in mission['schedule'] if 'speed_mps' in p]
    data = {'name': f'healthy_envelope_{k}',
            'description': f'Heading changes up to 180 deg with depth and speed changes, {min(speeds):g}-'
                           f'{max(speeds):g} m/s, Hs {env["waves"]["significant_height_m"]:g} m, current '
                           f'{env["current"]["speed_mps"]:g} m/s',
            'vehicle': 'sailfish210', 'duration_s': 900, 'start_depth_m': mission['depth_m'],
            'mission': mission, 'environment': env}
    return _ENVELOPE_HEAD.format(k=k, seed=seed) + yaml.safe_dump(data, sort_keys=False, default_flow_style=None,
                                                                  width=200)


Family = Callable[[np.random.Generator, float], tuple[dict[str, Any], dict[str, Any]]]

DEV_FAMILIES: Final[dict[str, Family]] = {'dev_schedule': _dev_schedule, 'dev_lawnmower': _dev_lawnmower,
                                          'dev_zigzag': _dev_zigzag, 'dev_rough': _dev_rough, 'dev_transit': _dev_transit,
                                          'dev_racetrack': _dev_racetrack, 'dev_helix': _dev_helix,
                                          'dev_terrain': _dev_terrain, 'dev_eight': _dev_eight,
                                          'dev_spiral': _dev_spiral, 'dev_weave': _dev_weave,
                                          'dev_pursuit': _dev_pursuit, 'dev_sawtooth': _dev_sawtooth,
                                          'dev_sturn': _dev_sturn, 'dev_slalom': _dev_slalom,
                                          'dev_popup': _dev_popup, 'dev_inspect': _dev_inspect}
"""dev_zigzag (rough-water zigzags) since the fourth run of the first locked set, dev_rough (hard
turns with depth and speed changes in waves) since the first run of the second: their false
alarms had no counterpart here; dev_transit (waypoint transits to 50 m depth in 0.2-0.5 m/s
currents) since the fourth run of the third, whose roll-held false alarms rose with the shift
detector while this set's did not (the envelope's deep and strong-current edge was missing here);
dev_racetrack, dev_helix and dev_terrain are the fourth locked set's families (locked4_*), spent
after its eighth run: there 4-7 of 64 15 deg deflections per variant were named on the wrong fin
or missed while this set named all of its own (24 of 24), so it had nothing left to tune on.
dev_eight, dev_spiral and dev_weave are the sixth locked set's (locked6_*), spent after its
second run for the same reason: of its failures (jams, lost blades and deflections), most were
in the weave (13-22 of its 58 runs per variant against 2-9 of 59 in each other family;
remus100_roll: 7 of 21 15 deg deflections never named, the commands never holding still long
enough for a baseline), which nothing here resembled. dev_pursuit, dev_sawtooth and dev_sturn are
the seventh locked set's (locked7_*), spent by the revert after its fourth run; moved here so its
failures (5 deg deflections in manoeuvres: 18-25 of 32 per variant against 12-14 of 16 here) can
be studied. dev_slalom, dev_popup and dev_inspect are the eighth locked set's (locked8_*), spent
after its fifth run by moving them here: there remus100 lost three 15 deg deflections to a wrong
fin in the inspection family's short steps on both axes, which no family here had, and a change
for them needs evidence of their kind. With them came two more rounds of 15 deg deflections (40 per
variant, two or three in each family) and one healthy hour for each of the 17 families."""
LOCKED_FAMILIES: Final[dict[str, Family]] = {'locked9_track': _locked_track, 'locked9_undulate': _locked_undulate,
                                             'locked9_beam': _locked_beam}
LOCKED_ROUTES: Final[str] = ('line tracking: the heading meandering about the line (2-6 deg) and the depth following '
                             'a seabed (1-4 m) at once, new lines every 400-900 s, '
                             'undulation: the depth swung by 2-8 m with periods of 40-150 s on straight legs, '
                             'shallow transects in beam seas: lines at 4-10 m flown back and forth, Hs 1-2.5 m '
                             'from abeam')
"""The locked families' routes, in words (docs/evaluation.md)."""
FAMILIES: Final[dict[str, Family]] = {**DEV_FAMILIES, **LOCKED_FAMILIES}


def scenario_data(run: Run, config: Config) -> dict[str, Any]:
    """The scenario (``scenario_from_dict`` form) of ``run`` on ``config``: deterministic in family and seed."""
    if run.family not in FAMILIES:
        raise ValueError(f'unknown mission family {run.family!r}')
    rng = np.random.default_rng([run.seed, 7])
    mission, environment = FAMILIES[run.family](rng, run.duration_s)
    data: dict[str, Any] = {'name': f'{run.family}_{run.seed}', 'description': f'{run.family}, seed {run.seed}',
                            'vehicle': config.vehicle, 'duration_s': run.duration_s,
                            'start_depth_m': mission['depth_m'], 'roll_control': config.roll_control,
                            'mission': mission, 'environment': environment}
    if run.fault is not None:
        from rudder_fd.sim.scenario import parse_fault

        data['faults'] = [parse_fault(run.fault).to_dict()]
    return data


# -- the sets --------------------------------------------------------------------------------------

@dataclass(frozen=True)
class SetPlan:
    """How many runs a set has of each kind (per vehicle variant)."""

    deflection: tuple[tuple[float, int], ...]     # (degrees, runs per fin and direction)
    loss: int                                      # loss-of-effectiveness runs per fin
    jam: int                                       # per fin
    blade_off: int                                 # per fin
    healthy_runs: int
    healthy_duration_s: float


FULL_PLANS: Final[dict[str, SetPlan]] = {
    'dev': SetPlan(((15.0, 5), (10.0, 2), (5.0, 2)), 2, 3, 3, 17, 3600.0),     # one healthy hour per family
    'locked': SetPlan(((15.0, 8), (10.0, 4), (5.0, 4)), 4, 6, 6, 10, 3600.0),
}
QUICK_PLANS: Final[dict[str, SetPlan]] = {
    'dev': SetPlan(((15.0, 1),), 0, 1, 1, 1, 600.0),
    'locked': SetPlan(((15.0, 1),), 0, 1, 1, 1, 600.0),
}

ONSET_RANGE_S: Final[tuple[float, float]] = (150.0, 300.0)
"""Fault onsets are drawn uniformly in this range (s after the start): past the warm-up, at
random phases of the mission, so some fall in turns and depth changes."""
AFTER_ONSET_S: Final[dict[str, float]] = {'deflection': WINDOW_S + 20.0, 'loss_of_effectiveness': 120.0,
                                          'jam': 180.0, 'blade_off': 180.0}
"""How long a fault run goes on after its onset (s)."""


def fault_runs(set_name: str, plan: SetPlan, fins: tuple[str, ...] = FINS) -> list[Run]:
    """The fault runs of a set: every fin and direction, sizes, types, random onsets and families."""
    base = DEV_SEED if set_name == 'dev' else LOCKED_SEED
    families = list(DEV_FAMILIES if set_name == 'dev' else LOCKED_FAMILIES)
    rng = np.random.default_rng([base, 1])
    runs: list[Run] = []
    seed = base + 1000
    # one family after another, each round of the fins and directions shifted so that a fin and
    # direction goes through every family round by round (with 8 families and no shift, each
    # would fly one family only; with 3, no shift is needed)
    round_ = [(fin, sign) for fin in fins for sign in (1, -1)]
    shift = next(s for s in range(len(families)) if math.gcd(len(round_) + s, len(families)) == 1)

    def add(kind: str, fault: str, label: str, degrees: float | None = None) -> None:
        nonlocal seed
        seed += 1
        onset = round(float(rng.uniform(*ONSET_RANGE_S)), 1)
        family = families[(len(runs) + shift * (len(runs) // len(round_))) % len(families)]
        runs.append(Run(label, family, seed, onset + AFTER_ONSET_S[kind], kind, fault.replace('@', f'@{onset:g}'),
                        degrees))

    for degrees, n in plan.deflection:
        for k in range(n):
            for fin in fins:
                for sign in (1, -1):
                    add('deflection', f'{fin}:deflection:{sign * degrees:g}@',
                        f'defl{degrees:g}_{fin}_{"p" if sign > 0 else "m"}_{k}', degrees)
    for k in range(plan.loss):
        for fin in fins:
            add('loss_of_effectiveness', f'{fin}:loss_of_effectiveness:0.5@', f'loe_{fin}_{k}')
    for kind, n in (('jam', plan.jam), ('blade_off', plan.blade_off)):
        for k in range(n):
            for fin in fins:
                add(kind, f'{fin}:{kind}@', f'{kind}_{fin}_{k}')
    return runs


def healthy_runs(set_name: str, plan: SetPlan) -> list[Run]:
    """The healthy missions false alarms are counted on."""
    base = DEV_SEED if set_name == 'dev' else LOCKED_SEED
    families = list(DEV_FAMILIES if set_name == 'dev' else LOCKED_FAMILIES)
    return [Run(f'healthy_{k}', families[k % len(families)], base + k, plan.healthy_duration_s)
            for k in range(plan.healthy_runs)]


def train_runs(quick: bool = False) -> list[Run]:
    """The training missions (library scenarios); quick: two short ones."""
    names = TRAIN_SCENARIOS[:2] if quick else TRAIN_SCENARIOS
    return [Run(f'train_{name}', name, TRAIN_SEED, 600.0 if quick else TRAIN_DURATION_S) for name in names]
