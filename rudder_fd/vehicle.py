"""The detection vehicle file: the little the detection chain must know of a vehicle.

The chain (synchronizer to diagnosis, ``train``, ``analyze`` and the node) knows a vehicle
only through this record and what training fits from healthy bags (DESIGN.md, "The vehicle
is the user's"). A detection vehicle file is short YAML::

    name: my_auv
    hull:       mass_kg, rho_kgm3, and metacentric_height_m or cg_m (+ cb_m)
    fins:       layout, x_m, radius_m (or per-fin positions), max_deg,
                area_m2 and lift_slope_per_rad (optional)
    servo:      stall_current_a (optional)
    sensors:    the datasheet accuracies, the kappa of the paper's Eq. 14-16
    autopilot:  controls_roll

What each value is used for:

* fin layout and positions: the moment polarity of a fin offset (the paper's Table 4) and
  the local inflow angle at each fin;
* mass and metacentric height: the hydrostatic roll restoring moment ``W GM sin(phi)``,
  which balances a fault's roll moment (the offset estimate);
* fin area and lift slope: the lift per radian of a fin, ``1/2 rho S C_La V^2``; without
  them the chain still detects and isolates, but the offset estimate is "unknown";
* stall current: the jam rule; without it the jam level is fitted from the healthy bags
  (a current well above anything a healthy servo drew);
* sensor accuracies: the sensor part of the adaptive threshold (Eq. 14-16);
* ``controls_roll``: whether the vehicle's autopilot holds roll (differential fin
  commands). The chain then reads a fault's roll moment from the compensation the autopilot
  adds to the commands as well as from the roll angle.

The simulator's plant file (``rudder_fd/data/vehicles``) extends this file with what only a
simulator needs (added mass, damping, propeller curve, servo dynamics, sensor noise,
autopilot gains); :mod:`rudder_fd.sim.vehicle` reads it through :func:`vehicle_from_dict`
here, never the reverse. ``rudder-fd vehicle template`` prints a commented file,
``rudder-fd vehicle check FILE`` validates one.
"""
from __future__ import annotations

import math
from collections.abc import Collection, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

import numpy as np
import yaml

from rudder_fd.errors import VehicleError
from rudder_fd.fins import FINS, LAYOUT_OFFSET_DEG, fin_geometry

G: Final[float] = 9.81
"""Gravity (m/s^2)."""

PRESET_DIR: Final[Path] = Path(__file__).resolve().parent / 'data' / 'vehicles'
"""Where the shipped vehicle files live (the simulator's plant files, which extend this one)."""


@dataclass(frozen=True)
class FinPosition:
    """Where one fin's centre of pressure sits: axial position and radial arm (m)."""

    x_m: float          # along the body x axis from the centre of buoyancy (m, < 0 aft)
    radius_m: float     # distance from the body x axis (m, > 0)


@dataclass(frozen=True)
class FinSet:
    """The four fins: layout, positions, limit and (optionally) their lift.

    Attributes
    ----------
    layout : 'cross' (top, bottom, port, starboard on the axes) or 'x' (each 45 deg on)
    positions : per fin in FINS order
    max_deg : fin angle limit (deg), the paper's Eq. 8
    area_m2 : planform area of one fin (m^2), or None
    lift_slope_per_rad : dC_L / d alpha of one fin (1/rad), or None
    """

    layout: str
    positions: tuple[FinPosition, FinPosition, FinPosition, FinPosition]
    max_deg: float
    area_m2: float | None = None
    lift_slope_per_rad: float | None = None

    def geometry(self) -> tuple[np.ndarray, np.ndarray]:
        """Centres of pressure and + trailing-edge directions, (4, 3) each, FINS order, body frame."""
        rs, ts = zip(*(fin_geometry(f, self.layout, p.x_m, p.radius_m) for f, p in zip(FINS, self.positions)))
        return np.array(rs), np.array(ts)

    def moment_directions(self) -> np.ndarray:
        """(4, 3) moment (K, M, N) per unit lift of a + deflection, ``r x (-t)`` (m), FINS order.

        A + deflection moves the trailing edge toward ``t``, so the lift on the fin points along
        ``-t`` and acts at ``r`` (see :mod:`rudder_fd.fins`).
        """
        r, t = self.geometry()
        return np.cross(r, -t)


@dataclass(frozen=True)
class HullStatics:
    """What sets the hydrostatic roll restoring moment, and the water density."""

    mass_kg: float
    metacentric_height_m: float     # centre of gravity below the centre of buoyancy (m, > 0)
    rho_kgm3: float = 1025.0

    @property
    def weight_n(self) -> float:
        return self.mass_kg * G

    @property
    def restoring_nm_per_rad(self) -> float:
        """``W GM``: roll restoring moment per radian of roll, small angles (N m / rad)."""
        return self.weight_n * self.metacentric_height_m


@dataclass(frozen=True)
class SensorAccuracy:
    """Datasheet accuracies of the inputs, the kappa of the paper's Eq. 14-16 (1 sigma or bound)."""

    accuracy_attitude_deg: float        # AHRS roll and pitch (deg)
    accuracy_heading_deg: float         # AHRS heading (deg)
    accuracy_gyro_deg_s: float          # AHRS body rates (deg/s)
    accuracy_accel_mps2: float          # AHRS specific force (m/s^2)
    accuracy_dvl_fraction: float        # DVL velocity, fraction of speed
    accuracy_propeller_fraction: float  # propeller shaft speed, fraction of it


@dataclass(frozen=True)
class DetectionVehicle:
    """A detection vehicle file (see the module docstring); build with :func:`load_vehicle`."""

    name: str
    hull: HullStatics
    fins: FinSet
    sensors: SensorAccuracy
    controls_roll: bool
    stall_current_a: float | None = None
    description: str = ''
    source: str = ''

    @property
    def has_lift(self) -> bool:
        """True when fin area and lift slope are known (the offset estimate needs them)."""
        return self.fins.area_m2 is not None and self.fins.lift_slope_per_rad is not None

    def fin_lift_coefficient(self) -> float | None:
        """``1/2 rho S C_La`` of one fin (kg/m): lift per (m/s)^2 per radian; None without lift data."""
        if not self.has_lift:
            return None
        return 0.5 * self.hull.rho_kgm3 * self.fins.area_m2 * self.fins.lift_slope_per_rad

    def to_dict(self) -> dict[str, Any]:
        """The file form (plain YAML / JSON types), as stored in a model's metadata."""
        f = self.fins
        same = len({(p.x_m, p.radius_m) for p in f.positions}) == 1
        fins: dict[str, Any] = {'layout': f.layout}
        if same:
            fins.update(x_m=f.positions[0].x_m, radius_m=f.positions[0].radius_m)
        else:
            fins['positions'] = {fin: {'x_m': p.x_m, 'radius_m': p.radius_m} for fin, p in zip(FINS, f.positions)}
        fins['max_deg'] = f.max_deg
        if f.area_m2 is not None:
            fins['area_m2'] = f.area_m2
        if f.lift_slope_per_rad is not None:
            fins['lift_slope_per_rad'] = f.lift_slope_per_rad
        out: dict[str, Any] = {'name': self.name}
        if self.description:
            out['description'] = self.description
        if self.source:
            out['source'] = self.source
        out['hull'] = {'mass_kg': self.hull.mass_kg, 'rho_kgm3': self.hull.rho_kgm3,
                       'metacentric_height_m': self.hull.metacentric_height_m}
        out['fins'] = fins
        out['servo'] = {} if self.stall_current_a is None else {'stall_current_a': self.stall_current_a}
        out['sensors'] = {name: getattr(self.sensors, name) for name in _SENSOR_KEYS}
        out['autopilot'] = {'controls_roll': self.controls_roll}
        return out


# -- the schema -------------------------------------------------------------------------------

_SENSOR_KEYS: Final[tuple[str, ...]] = tuple(SensorAccuracy.__dataclass_fields__)

SCHEMA: Final[dict[str, dict[str, str]]] = {
    'hull': {
        'mass_kg': 'vehicle mass (kg), > 0',
        'rho_kgm3': 'water density (kg/m^3), default 1025',
        'metacentric_height_m': 'centre of gravity below the centre of buoyancy (m), > 0; or give cg_m and cb_m',
        'cg_m': 'centre of gravity [x, y, z] (m, body frame, z down); with cb_m instead of metacentric_height_m',
        'cb_m': 'centre of buoyancy [x, y, z] (m); default [0, 0, 0]',
    },
    'fins': {
        'layout': "'cross' (fins on the body axes) or 'x' (each 45 deg on)",
        'x_m': "axial position of the fins' centre of pressure (m from the centre of buoyancy, < 0 aft)",
        'radius_m': "radial distance of a fin's centre of pressure from the body axis (m), > 0",
        'positions': 'optional, per fin: {top: {x_m: .., radius_m: ..}, ...} (instead of x_m / radius_m)',
        'max_deg': 'fin angle limit (deg), in (0, 60]',
        'area_m2': 'planform area of one fin (m^2), optional: without it the offset estimate is unknown',
        'lift_slope_per_rad': 'lift slope dC_L/d alpha of one fin (1/rad), optional, as area_m2',
    },
    'servo': {
        'stall_current_a': 'locked-rotor (stall) current of a fin servo (A), optional: without it the '
                           'jam level is fitted from the healthy bags',
    },
    'sensors': {
        'accuracy_attitude_deg': 'AHRS roll and pitch accuracy (deg)',
        'accuracy_heading_deg': 'AHRS heading accuracy (deg)',
        'accuracy_gyro_deg_s': 'AHRS body-rate accuracy (deg/s)',
        'accuracy_accel_mps2': 'AHRS specific-force accuracy (m/s^2)',
        'accuracy_dvl_fraction': 'DVL velocity accuracy as a fraction of speed (0.02 = 2 %)',
        'accuracy_propeller_fraction': 'propeller shaft-speed accuracy as a fraction of it',
    },
    'autopilot': {
        'controls_roll': 'true if the autopilot holds roll with differential fin commands, else false',
    },
}
"""Section -> key -> what it means (the template's comments and ``vehicle check``'s vocabulary)."""

TOP_KEYS: Final[tuple[str, ...]] = ('name', 'description', 'source', *SCHEMA)
_REQUIRED_SECTIONS: Final[tuple[str, ...]] = ('hull', 'fins', 'sensors', 'autopilot')


class _Errors:
    """Collects one line per problem, each naming its key."""

    def __init__(self, source: str) -> None:
        self.source = source
        self.lines: list[str] = []

    def add(self, key: str, why: str) -> None:
        self.lines.append(f'{key}: {why}')

    def raise_if_any(self) -> None:
        if self.lines:
            raise VehicleError(f'vehicle {self.source!r}: ' + self.lines[0]
                               + (f' (and {len(self.lines) - 1} more; rudder-fd vehicle check lists them)'
                                  if len(self.lines) > 1 else ''), errors=tuple(self.lines))


def _did_you_mean(word: str, choices: Collection[str]) -> str:
    import difflib

    close = difflib.get_close_matches(word, list(choices), n=1)
    return f" (did you mean '{close[0]}'?)" if close else ''


def _number(value: Any, key: str, errors: _Errors, *, gt: float | None = None, ge: float | None = None,
            lt: float | None = None, le: float | None = None) -> float | None:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        errors.add(key, f'must be a number, got {value!r}')
        return None
    v = float(value)
    if not math.isfinite(v):
        errors.add(key, f'must be finite, got {value!r}')
        return None
    for bound, ok, text in ((gt, lambda b: v > b, '>'), (ge, lambda b: v >= b, '>='),
                            (lt, lambda b: v < b, '<'), (le, lambda b: v <= b, '<=')):
        if bound is not None and not ok(bound):
            errors.add(key, f'must be {text} {bound:g}, got {v:g}')
            return None
    return v


def _vector3(value: Any, key: str, errors: _Errors) -> tuple[float, float, float] | None:
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        errors.add(key, f'must be a list of 3 numbers [x, y, z] (m), got {value!r}')
        return None
    out = [_number(v, f'{key}[{i}]', errors) for i, v in enumerate(value)]
    return None if any(v is None for v in out) else (out[0], out[1], out[2])


def vehicle_from_dict(data: Any, source: str, *, extra: Mapping[str, Collection[str]] | None = None,
                      lenient: bool = False) -> DetectionVehicle:
    """Build and validate a :class:`DetectionVehicle` from parsed YAML.

    Parameters
    ----------
    data : the parsed file (a mapping)
    source : file name for messages
    extra : keys another reader owns, per section (a section name mapped to ``'*'`` owns the
        whole section): the simulator's plant file passes its own keys here
    lenient : ignore every unknown key (a shipped preset, read for its detection part)

    Raises
    ------
    VehicleError
        one line naming the first bad key; ``errors`` holds one line per problem found.
    """
    errors = _Errors(source)
    extra = extra or {}
    if not isinstance(data, Mapping):
        errors.add('(file)', 'must be a mapping of sections (name:, hull:, fins:, sensors:, autopilot:)')
        errors.raise_if_any()
    known_top = set(TOP_KEYS) | {k for k, v in extra.items() if v == '*'}
    for key in data:
        if str(key) not in known_top and not lenient:
            errors.add(str(key), 'unknown key' + _did_you_mean(str(key), known_top)
                       + f'; known: {", ".join(TOP_KEYS)}')
    name = data.get('name')
    if not isinstance(name, str) or not name.strip():
        errors.add('name', f'must be a non-empty string, got {name!r}')
    for key in ('description', 'source'):
        if key in data and not isinstance(data[key], str):
            errors.add(key, f'must be a string, got {data[key]!r}')
    sections: dict[str, Mapping[str, Any]] = {}
    missing_sections: set[str] = set()
    for section, keys in SCHEMA.items():
        raw = data.get(section, {} if section == 'servo' else None)
        if raw is None:
            errors.add(section, f'missing section; keys: {", ".join(keys)}')
            missing_sections.add(section)
            raw = {}
        elif not isinstance(raw, Mapping):
            errors.add(section, f'must be a mapping, got {raw!r}')
            raw = {}
        owned = set(extra.get(section, ()))
        for key in raw:
            if str(key) not in keys and str(key) not in owned and not lenient:
                errors.add(f'{section}.{key}', 'unknown key' + _did_you_mean(str(key), keys)
                           + f'; known: {", ".join(keys)}')
        sections[section] = raw

    def need(section: str, key: str) -> Any:
        if key not in sections[section]:
            if section not in missing_sections:
                errors.add(f'{section}.{key}', f'missing: {SCHEMA[section][key]}')
            return None
        return sections[section][key]

    hull = sections['hull']
    mass = need('hull', 'mass_kg')
    mass = _number(mass, 'hull.mass_kg', errors, gt=0) if mass is not None else None
    rho = _number(hull.get('rho_kgm3', 1025.0), 'hull.rho_kgm3', errors, gt=0)
    gm = None
    if 'metacentric_height_m' in hull:
        if 'cg_m' in hull or 'cb_m' in hull:
            errors.add('hull.metacentric_height_m', 'give either metacentric_height_m or cg_m / cb_m, not both')
        gm = _number(hull['metacentric_height_m'], 'hull.metacentric_height_m', errors, gt=0)
    elif 'cg_m' in hull:
        cg = _vector3(hull['cg_m'], 'hull.cg_m', errors)
        cb = _vector3(hull.get('cb_m', [0.0, 0.0, 0.0]), 'hull.cb_m', errors)
        if cg is not None and cb is not None:
            gm = cg[2] - cb[2]
            if not gm > 0:
                errors.add('hull.cg_m', f'the centre of gravity must lie below the centre of buoyancy '
                                        f'(cg_m[2] > cb_m[2]) for roll to be restored; got GM = {gm:g} m')
                gm = None
    elif 'hull' not in missing_sections:
        errors.add('hull.metacentric_height_m', f'missing: {SCHEMA["hull"]["metacentric_height_m"]}')

    fins = sections['fins']
    layout = need('fins', 'layout')
    if layout is not None and layout not in LAYOUT_OFFSET_DEG:
        errors.add('fins.layout', f'must be one of {", ".join(LAYOUT_OFFSET_DEG)}, got {layout!r}')
        layout = None
    positions: list[FinPosition | None] = []
    if 'positions' in fins:
        per = fins['positions']
        if not isinstance(per, Mapping):
            errors.add('fins.positions', f'must be a mapping fin -> {{x_m, radius_m}}, got {per!r}')
            per = {}
        for key in per:
            if key not in FINS:
                errors.add(f'fins.positions.{key}', f'unknown fin; fins are {", ".join(FINS)}')
        for fin in FINS:
            entry = per.get(fin, {}) if isinstance(per, Mapping) else {}
            x = entry.get('x_m', fins.get('x_m')) if isinstance(entry, Mapping) else None
            rad = entry.get('radius_m', fins.get('radius_m')) if isinstance(entry, Mapping) else None
            if x is None or rad is None:
                errors.add(f'fins.positions.{fin}', 'needs x_m and radius_m (or fins.x_m / fins.radius_m)')
                positions.append(None)
                continue
            positions.append(_position(x, rad, f'fins.positions.{fin}', errors))
    else:
        x, rad = need('fins', 'x_m'), need('fins', 'radius_m')
        pos = _position(x, rad, 'fins', errors) if x is not None and rad is not None else None
        positions = [pos] * 4
    max_deg = need('fins', 'max_deg')
    max_deg = _number(max_deg, 'fins.max_deg', errors, gt=0, le=60) if max_deg is not None else None
    area = _number(fins['area_m2'], 'fins.area_m2', errors, gt=0) if fins.get('area_m2') is not None else None
    slope = (_number(fins['lift_slope_per_rad'], 'fins.lift_slope_per_rad', errors, gt=0)
             if fins.get('lift_slope_per_rad') is not None else None)
    if (fins.get('area_m2') is None) != (fins.get('lift_slope_per_rad') is None):
        errors.add('fins.area_m2' if fins.get('area_m2') is None else 'fins.lift_slope_per_rad',
                   'give both area_m2 and lift_slope_per_rad, or neither')

    servo = sections['servo']
    stall = (_number(servo['stall_current_a'], 'servo.stall_current_a', errors, gt=0)
             if servo.get('stall_current_a') is not None else None)


    accuracies = {}
    for key in _SENSOR_KEYS:
        value = need('sensors', key)
        accuracies[key] = _number(value, f'sensors.{key}', errors, ge=0) if value is not None else None


    roll = need('autopilot', 'controls_roll')
    if roll is not None and not isinstance(roll, bool):
        errors.add('autopilot.controls_roll', f'must be true or false, got {roll!r}')

    errors.raise_if_any()
    return DetectionVehicle(
        name=str(name).strip(),
        hull=HullStatics(mass_kg=mass, metacentric_height_m=gm, rho_kgm3=rho),
        fins=FinSet(layout=layout, positions=tuple(positions), max_deg=max_deg, area_m2=area,
                    lift_slope_per_rad=slope),
        sensors=SensorAccuracy(**accuracies), controls_roll=bool(roll), stall_current_a=stall,
        description=str(data.get('description', '')), source=str(data.get('source', '')))


def _position(x: Any, radius: Any, key: str, errors: _Errors) -> FinPosition | None:
    xv = _number(x, f'{key}.x_m', errors, lt=0)
    rv = _number(radius, f'{key}.radius_m', errors, gt=0)
    if xv is None or rv is None:
        if xv is None and isinstance(x, (int, float)) and not isinstance(x, bool) and x >= 0:
            errors.lines[-1] += ' (fins sit aft of the centre of buoyancy)'
        return None
    return FinPosition(xv, rv)


# -- files and presets ------------------------------------------------------------------------

def preset_names() -> list[str]:
    """Names of the shipped vehicles (``sailfish210``, ``remus100``)."""
    return sorted(p.stem for p in PRESET_DIR.glob('*.yaml'))


def read_yaml(path: Path, what: str = 'vehicle') -> Any:
    """Parse a YAML file; VehicleError naming the file (and line) when it cannot."""
    try:
        text = path.read_text(encoding='utf-8')
    except OSError as exc:
        raise VehicleError(f'{what} file {str(path)!r}: {exc.strerror or exc}') from None
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, 'problem_mark', None)
        where = f' at line {mark.line + 1}' if mark is not None else ''
        raise VehicleError(f'{what} file {path.name!r}: not valid YAML{where}') from None


def preset_path(name: str) -> Path:
    """The file of a shipped vehicle; VehicleError listing the presets for an unknown name."""
    if name not in preset_names():
        raise VehicleError(f'unknown vehicle {name!r}; presets are {", ".join(preset_names())} '
                           'or give the path of a vehicle .yaml')
    return PRESET_DIR / f'{name}.yaml'


def load_vehicle(name_or_path: str | Path) -> DetectionVehicle:
    """A detection vehicle file by path, or the detection part of a shipped preset by name.

    Raises
    ------
    VehicleError
        unknown preset, missing or unreadable file, or a bad value (the message names the key).
    """
    text = str(name_or_path)
    path = Path(text)
    if path.suffix not in ('.yaml', '.yml'):
        return vehicle_from_dict(read_yaml(preset_path(text)), f'{text}.yaml', lenient=True)
    if not path.is_file():
        raise VehicleError(f'vehicle file {text!r} does not exist')
    return vehicle_from_dict(read_yaml(path), path.name)


def template(vehicle: DetectionVehicle | None = None) -> str:
    """A commented detection vehicle file: ``vehicle``'s values, or an example to edit."""
    example = vehicle is None
    if vehicle is None:
        vehicle = DetectionVehicle(
            name='my_auv', hull=HullStatics(70.0, 0.02, 1025.0),
            fins=FinSet('cross', (FinPosition(-1.35, 0.15),) * 4, 35.0, 0.017, 1.4),
            sensors=SensorAccuracy(0.2, 0.5, 0.1, 0.02, 0.02, 0.01), controls_roll=False, stall_current_a=2.5,
            description='replace every value with your vehicle\'s')
    data = vehicle.to_dict()
    lines = ['# rudder_fd detection vehicle file: what the fault monitor must know of the vehicle.',
             '# Check it with: rudder-fd vehicle check FILE. Units are in the key names.']
    if example:
        lines.append('# An example: replace every value with your vehicle\'s.')
    else:
        lines.append(f'# The detection part of the shipped {vehicle.name} vehicle.')
    for key in ('name', 'description', 'source'):
        if key in data:
            lines.append(f'{key}: {_scalar(data[key])}')
    for section, keys in SCHEMA.items():
        lines.append(f'{section}:')
        values = data.get(section, {})
        for key, doc in keys.items():
            if key == 'positions' and key in values:
                lines.append(f'  # {doc}')
                lines.append('  positions:')
                for fin, pos in values['positions'].items():
                    lines.append(f'    {fin}: {{x_m: {_scalar(pos["x_m"])}, radius_m: {_scalar(pos["radius_m"])}}}')
                continue
            if key in values:
                lines.append(f'  # {doc}')
                lines.append(f'  {key}: {_scalar(values[key])}')
            elif key in ('area_m2', 'lift_slope_per_rad', 'stall_current_a'):
                lines.append(f'  # {doc}')
                lines.append(f'  # {key}: ')
    return '\n'.join(lines) + '\n'


def _scalar(value: Any) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, str):
        return yaml.safe_dump(value, default_style=None).strip().removesuffix('...').strip()
    if isinstance(value, float):
        return repr(round(value, 10))
    return str(value)
