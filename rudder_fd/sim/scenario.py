"""Scenarios of the simulator: mission, environment, faults, topic rates and names.

A scenario is pure data. It says what the vehicle is asked to do (:class:`Mission`), in
what water (:class:`Environment`), which fins fail and when (:class:`FaultSpec`), and how
the bag is laid out (:class:`TopicRates`, :class:`TopicNames`). Guidance, physics and
fault injection live elsewhere in :mod:`rudder_fd.sim` and only read these records.

Scenarios come from YAML files whose schema is these dataclasses nested, with the unit in
every key name::

    name: my_survey
    description: one line shown by 'rudder-fd simulate --list'
    vehicle: sailfish210
    duration_s: 900
    mission: {kind: lawnmower, speed_mps: 2.0, depth_m: 10, leg_length_m: 300}
    environment:
      current: {speed_mps: 0.1, direction_deg: 45}
      waves: {significant_height_m: 0.5, peak_period_s: 7}
    faults:
      - {fin: starboard, type: deflection, onset_s: 300, offset_deg: -15}

Every record validates itself when it is built, and :func:`scenario_from_dict` rejects
unknown keys, wrong types and non-finite numbers, so a typo never falls back to a default.
Each error is one :class:`~rudder_fd.errors.ScenarioError` line naming the source and the
field path. The library is the YAML files in ``rudder_fd/data/scenarios`` plus fault
scenarios generated from :data:`DEFAULT_SCENARIO` (see :func:`list_scenarios`).

Fault offsets follow the sign convention of :mod:`rudder_fd.fins` (the paper's section 2.2):
vertical fins + = trailing edge to starboard, horizontal fins + = trailing edge up.
"""
from __future__ import annotations

import dataclasses
import difflib
import functools
import math
import numbers
import re
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path
from typing import Any, Final, TypeVar

import yaml

from rudder_fd.errors import ScenarioError
from rudder_fd.faults import FaultType
from rudder_fd.fins import FINS, Direction, direction_of, sign_of

SCENARIO_DIR: Final[Path] = Path(__file__).resolve().parent.parent / 'data' / 'scenarios'
"""Directory of the library's scenario files."""

LIBRARY_FILES: Final[tuple[str, ...]] = (
    'healthy_survey', 'healthy_turns', 'healthy_zigzag', 'healthy_depth_changes',
    'healthy_rough', 'healthy_combined', 'healthy_mixed')
"""Library scenario files (stems in :data:`SCENARIO_DIR`), in the order they are listed."""

DEFAULT_SCENARIO: Final[str] = 'healthy_survey'
"""Scenario ``rudder-fd simulate`` runs without ``--scenario``; base of the generated ones."""

GENERATED_ONSET_S: Final[float] = 300.0     # fault onset of the generated scenarios (s)
GENERATED_DURATION_S: Final[float] = 600.0  # duration of the generated scenarios (s)
GENERATED_OFFSET_DEG: Final[float] = 15.0   # deflection size of the generated scenarios (deg)
GENERATED_LOSS: Final[float] = 0.5          # lift lost in the generated LOE scenarios (fraction)

MAX_DURATION_S: Final[float] = 86400.0      # longest scenario (s), 24 h
MAX_DEPTH_M: Final[float] = 300.0           # deepest depth setpoint (m)
MAX_SPEED_MPS: Final[float] = 4.0           # fastest speed setpoint (m/s)
MAX_OFFSET_DEG: Final[float] = 40.0         # largest deflection fault, the rudder limit (deg), Table 2
MAX_RATE_HZ: Final[float] = 100.0           # fastest topic rate (Hz)
MAX_DISTANCE_M: Final[float] = 100_000.0    # largest leg, spacing or waypoint distance (m)

FAULT_SPEC_FORMAT: Final[str] = 'FIN:TYPE[:VALUE]@ONSET_S'

_E = TypeVar('_E', bound=Enum)
_R = TypeVar('_R')

_TOPIC_NAME: Final[re.Pattern[str]] = re.compile(r'/?[A-Za-z_][A-Za-z0-9_]*(?:/[A-Za-z_][A-Za-z0-9_]*)*')
"""ROS 2 topic name (rcl rules): '/' separated tokens of [A-Za-z0-9_], none starting with a
digit, no empty token, no trailing '/'; repeated underscores are checked separately."""


class MissionKind(str, Enum):
    """How a mission's guidance produces heading, depth and speed setpoints."""

    LAWNMOWER = 'lawnmower'
    """Back-and-forth legs of ``leg_length_m``, ``spacing_m`` apart, at ``depth_m``."""
    WAYPOINTS = 'waypoints'
    """Go to each waypoint in turn."""
    SCHEDULE = 'schedule'
    """Timed heading / depth / speed setpoints."""


class _FieldError(ScenarioError):
    """A :class:`ScenarioError` that knows the field path it is about, to be prefixed."""

    def __init__(self, path: str, reason: str) -> None:
        super().__init__(f'{path}: {reason}' if path else reason)
        self.path = path
        self.reason = reason

    def __reduce__(self) -> tuple[type[_FieldError], tuple[str, str]]:
        return type(self), (self.path, self.reason)

    def under(self, prefix: str) -> _FieldError:
        """The same error seen from the record that holds ``prefix``."""
        return _FieldError(_join(prefix, self.path), self.reason)


# --- value checks (raise _FieldError, return the normalised value) --------------------------

def _join(prefix: str, name: str) -> str:
    if not prefix or not name:
        return prefix or name
    return f'{prefix}{name}' if name.startswith('[') else f'{prefix}.{name}'


def _fmt(x: float) -> str:
    """A number as a user typed it: 300 not 300.0, and exact (repr) otherwise."""
    if isinstance(x, float) and x.is_integer() and abs(x) < 1e15:
        return str(int(x))
    return repr(x)


def _describe(value: object) -> str:
    """Short, one-line description of a value of the wrong kind (YAML words)."""
    if value is None:
        return 'null'
    if isinstance(value, bool):
        return f'{str(value).lower()} (a boolean)'
    if isinstance(value, str):
        text = value if len(value) <= 40 else value[:37] + '...'
        return f'{text!r} (a string)'
    if isinstance(value, Mapping):
        return 'a mapping'
    if isinstance(value, (list, tuple)):
        return 'a list'
    if isinstance(value, numbers.Real):
        return _fmt(float(value))
    return f'a {type(value).__name__}'


def _is_number(value: object) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def _number(value: object, path: str, *, gt: float | None = None, ge: float | None = None,
            lt: float | None = None, le: float | None = None) -> float:
    """A finite real number within the given bounds, as float."""
    if not _is_number(value):
        raise _FieldError(path, f'must be a number, got {_describe(value)}')
    x = float(value)  # type: ignore[arg-type]
    if not math.isfinite(x):
        raise _FieldError(path, f'must be a finite number, got {x!r}')
    bounds = [f'{op} {_fmt(float(b))}' for op, b in (('>', gt), ('>=', ge), ('<', lt), ('<=', le))
              if b is not None]
    if ((gt is not None and not x > gt) or (ge is not None and not x >= ge)
            or (lt is not None and not x < lt) or (le is not None and not x <= le)):
        raise _FieldError(path, f'must be {" and ".join(bounds)}, got {_fmt(x)}')
    return x


def _optional_number(value: object, path: str, **bounds: float) -> float | None:
    return None if value is None else _number(value, path, **bounds)


def _integer(value: object, path: str, *, ge: int, le: int) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise _FieldError(path, f'must be an integer, got {_describe(value)}')
    n = int(value)
    if not ge <= n <= le:
        raise _FieldError(path, f'must be >= {ge} and <= {le}, got {n}')
    return n


def _angle(value: object, path: str) -> float:
    return _number(value, path, ge=-360.0, le=360.0)


def _optional_angle(value: object, path: str) -> float | None:
    return None if value is None else _angle(value, path)


def _text(value: object, path: str, *, empty: bool = False) -> str:
    if not isinstance(value, str):
        raise _FieldError(path, f'must be a string, got {_describe(value)}')
    if '\n' in value.strip() or '\r' in value:
        raise _FieldError(path, 'must be a single line')
    if not empty and not value.strip():
        raise _FieldError(path, 'must not be empty')
    return value.strip()


def _enum(cls: type[_E], value: object, path: str, what: str) -> _E:
    if isinstance(value, cls):
        return value
    choices = ', '.join(m.value for m in cls)
    if not isinstance(value, str):
        raise _FieldError(path, f'must be one of {choices}, got {_describe(value)}')
    try:
        return cls(value)
    except ValueError:
        raise _FieldError(path, f'unknown {what} {value!r}{_did_you_mean(value, [m.value for m in cls])}; '
                                f'{what}s are {choices}') from None


def _fin(value: object, path: str) -> str:
    if not isinstance(value, str):
        raise _FieldError(path, f'must be a fin name ({", ".join(FINS)}), got {_describe(value)}')
    if value not in FINS:
        raise _FieldError(path, f'unknown fin {value!r}; fins are {", ".join(FINS)}')
    return value


def _did_you_mean(word: str, choices: Sequence[str]) -> str:
    close = difflib.get_close_matches(word, choices, n=2)
    return f' (did you mean {" or ".join(repr(c) for c in close)}?)' if close else ''


def _set(obj: object, name: str, value: object) -> None:
    """Normalise a field of a frozen dataclass in ``__post_init__``."""
    object.__setattr__(obj, name, value)


def _instance(value: object, cls: type, path: str) -> None:
    if not isinstance(value, cls):
        raise _FieldError(path, f'must be a {cls.__name__}, got {_describe(value)}')


# --- records ---------------------------------------------------------------------------------

@dataclass(frozen=True)
class FaultSpec:
    """One fin fault and its onset.

    Parameters
    ----------
    fin : str
        one of :data:`rudder_fd.fins.FINS`
    type : FaultType
        kind of fault (a plain string such as ``'jam'`` is converted)
    onset_s : float
        onset (s from the start of the bag), >= 0 and before the end of the scenario
    offset_deg : float or None
        DEFLECTION only: signed offset (deg) in the convention of :mod:`rudder_fd.fins`,
        0 < |offset_deg| <= 40
    loss : float or None
        LOSS_OF_EFFECTIVENESS only: fraction of the fin's lift lost, 0 < loss <= 1
    """

    fin: str
    type: FaultType
    onset_s: float
    offset_deg: float | None = None
    loss: float | None = None

    def __post_init__(self) -> None:
        _fin(self.fin, 'fin')
        kind = _enum(FaultType, self.type, 'type', 'fault type')
        _set(self, 'type', kind)
        _set(self, 'onset_s', _number(self.onset_s, 'onset_s', ge=0.0, le=MAX_DURATION_S))
        if kind is FaultType.DEFLECTION:
            if self.offset_deg is None:
                raise _FieldError('offset_deg', 'a deflection needs its signed offset (deg), '
                                                f'0 < |offset_deg| <= {_fmt(MAX_OFFSET_DEG)}')
            offset = _number(self.offset_deg, 'offset_deg', ge=-MAX_OFFSET_DEG, le=MAX_OFFSET_DEG)
            if offset == 0.0:
                raise _FieldError('offset_deg', f'must be nonzero, 0 < |offset_deg| <= {_fmt(MAX_OFFSET_DEG)}')
            _set(self, 'offset_deg', offset)
        elif self.offset_deg is not None:
            raise _FieldError('offset_deg', f'only a deflection has an offset, not a {kind.value} fault')
        if kind is FaultType.LOSS_OF_EFFECTIVENESS:
            if self.loss is None:
                raise _FieldError('loss', 'a loss_of_effectiveness fault needs the fraction of lift '
                                          'lost, 0 < loss <= 1')
            _set(self, 'loss', _number(self.loss, 'loss', gt=0.0, le=1.0))
        elif self.loss is not None:
            raise _FieldError('loss', f'only a loss_of_effectiveness fault has a loss, not a {kind.value} fault')

    @property
    def direction(self) -> Direction | None:
        """Direction of a deflection (where the trailing edge moves); None for other faults."""
        if self.type is FaultType.DEFLECTION and self.offset_deg is not None:
            return direction_of(self.fin, self.offset_deg)
        return None

    def to_truth(self) -> dict[str, Any]:
        """Ground-truth record for ``truth.json``: every key present, None where unused."""
        direction = self.direction
        return {'fin': self.fin, 'type': self.type.value, 'onset_s': self.onset_s,
                'offset_deg': self.offset_deg, 'loss': self.loss,
                'direction': None if direction is None else direction.value}

    def to_dict(self) -> dict[str, Any]:
        """Scenario-file form: only the keys this fault type uses."""
        out: dict[str, Any] = {'fin': self.fin, 'type': self.type.value, 'onset_s': self.onset_s}
        if self.offset_deg is not None:
            out['offset_deg'] = self.offset_deg
        if self.loss is not None:
            out['loss'] = self.loss
        return out

    def to_spec(self) -> str:
        """The ``--fault`` form, e.g. ``'starboard:deflection:-15@300'`` (inverse of :func:`parse_fault`)."""
        value = self.offset_deg if self.offset_deg is not None else self.loss
        middle = '' if value is None else f':{_fmt(value)}'
        return f'{self.fin}:{self.type.value}{middle}@{_fmt(self.onset_s)}'


@dataclass(frozen=True)
class Current:
    """Ocean current, uniform in depth.

    Parameters
    ----------
    speed_mps : float
        mean speed (m/s), 0 <= speed <= 3
    direction_deg : float
        direction the water flows toward (deg, clockwise from north), -360 .. 360
    variation_mps : float
        amplitude of a slow random variation of the speed (m/s), 0 .. 2
    period_s : float
        time scale of that variation (s), > 0
    """

    speed_mps: float = 0.0
    direction_deg: float = 0.0
    variation_mps: float = 0.0
    period_s: float = 600.0

    def __post_init__(self) -> None:
        _set(self, 'speed_mps', _number(self.speed_mps, 'speed_mps', ge=0.0, le=3.0))
        _set(self, 'direction_deg', _angle(self.direction_deg, 'direction_deg'))
        _set(self, 'variation_mps', _number(self.variation_mps, 'variation_mps', ge=0.0, le=2.0))
        _set(self, 'period_s', _number(self.period_s, 'period_s', gt=0.0, le=MAX_DURATION_S))


@dataclass(frozen=True)
class Waves:
    """Irregular long-crested waves, a sum of ``components`` sinusoids.

    Parameters
    ----------
    significant_height_m : float
        significant wave height Hs (m), 0 (calm) .. 15
    peak_period_s : float
        peak period Tp of the spectrum (s), > 0 and <= 30
    direction_deg : float
        direction the waves travel toward (deg, clockwise from north), -360 .. 360
    components : int
        number of sinusoids, 1 .. 256
    """

    significant_height_m: float = 0.0
    peak_period_s: float = 8.0
    direction_deg: float = 0.0
    components: int = 8

    def __post_init__(self) -> None:
        _set(self, 'significant_height_m',
             _number(self.significant_height_m, 'significant_height_m', ge=0.0, le=15.0))
        _set(self, 'peak_period_s', _number(self.peak_period_s, 'peak_period_s', gt=0.0, le=30.0))
        _set(self, 'direction_deg', _angle(self.direction_deg, 'direction_deg'))
        _set(self, 'components', _integer(self.components, 'components', ge=1, le=256))


@dataclass(frozen=True)
class Environment:
    """Water the mission runs in: current and waves (calm water by default)."""

    current: Current = field(default_factory=Current)
    waves: Waves = field(default_factory=Waves)

    def __post_init__(self) -> None:
        _instance(self.current, Current, 'current')
        _instance(self.waves, Waves, 'waves')


@dataclass(frozen=True)
class Setpoint:
    """One entry of a SCHEDULE mission; None keeps the previous value.

    Parameters
    ----------
    t_s : float
        time the setpoint takes effect (s from the start), >= 0
    depth_m : float or None
        depth setpoint (m), 0 .. 300
    heading_deg : float or None
        heading setpoint (deg, clockwise from north), -360 .. 360
    speed_mps : float or None
        speed setpoint (m/s), 0 < speed <= 4
    """

    t_s: float
    depth_m: float | None = None
    heading_deg: float | None = None
    speed_mps: float | None = None

    def __post_init__(self) -> None:
        _set(self, 't_s', _number(self.t_s, 't_s', ge=0.0, le=MAX_DURATION_S))
        _set(self, 'depth_m', _optional_number(self.depth_m, 'depth_m', ge=0.0, le=MAX_DEPTH_M))
        _set(self, 'heading_deg', _optional_angle(self.heading_deg, 'heading_deg'))
        _set(self, 'speed_mps', _optional_number(self.speed_mps, 'speed_mps', gt=0.0, le=MAX_SPEED_MPS))
        if self.depth_m is None and self.heading_deg is None and self.speed_mps is None:
            raise _FieldError('', 'a setpoint must set at least one of depth_m, heading_deg, speed_mps')


@dataclass(frozen=True)
class ZigZag:
    """Heading zigzag on top of the guidance heading.

    The heading setpoint is the guidance heading plus ``amplitude_deg`` for the first half
    of each period and minus ``amplitude_deg`` for the second half (a square wave).

    Parameters
    ----------
    amplitude_deg : float
        heading excursion either side (deg), 0 < amplitude <= 90
    period_s : float
        period of the square wave (s), > 0
    """

    amplitude_deg: float
    period_s: float

    def __post_init__(self) -> None:
        _set(self, 'amplitude_deg', _number(self.amplitude_deg, 'amplitude_deg', gt=0.0, le=90.0))
        _set(self, 'period_s', _number(self.period_s, 'period_s', gt=0.0, le=MAX_DURATION_S))


_MISSION_COMMON: Final[tuple[str, ...]] = (
    'kind', 'speed_mps', 'depth_m', 'heading_deg', 'zigzag', 'acceptance_radius_m')
_MISSION_KIND_FIELDS: Final[dict[MissionKind, tuple[str, ...]]] = {
    MissionKind.LAWNMOWER: ('leg_length_m', 'spacing_m', 'legs'),
    MissionKind.WAYPOINTS: ('waypoints',),
    MissionKind.SCHEDULE: ('schedule',),
}
_WAYPOINT_KEYS: Final[tuple[str, ...]] = ('north_m', 'east_m', 'depth_m')


@dataclass(frozen=True)
class Mission:
    """What the vehicle is asked to do; the simulator's guidance turns it into setpoints.

    Parameters
    ----------
    kind : MissionKind
        LAWNMOWER (back-and-forth legs), WAYPOINTS (go to each point in turn) or SCHEDULE
        (timed heading / depth / speed setpoints)
    speed_mps : float
        cruise speed setpoint (m/s), 0 < speed <= 4
    depth_m : float
        cruise depth (m), 0 .. 300
    heading_deg : float
        initial heading and, for LAWNMOWER, direction of the first leg (deg, clockwise from north)
    leg_length_m, spacing_m : float
        LAWNMOWER: length of each leg and distance between legs (m), > 0; turns alternate so
        the lanes advance to starboard of the first leg
    legs : int
        LAWNMOWER: legs in the pattern, >= 1; if the mission outlasts them the pattern is
        flown back along the same lanes
    waypoints : tuple of (north_m, east_m, depth_m)
        WAYPOINTS: points relative to the start (m), at least one
    schedule : tuple of Setpoint
        SCHEDULE: setpoints in time order, the first at t_s = 0
    zigzag : ZigZag or None
        heading zigzag about the guidance heading
    acceptance_radius_m : float
        distance at which a waypoint or leg end counts as reached (m), > 0
    """

    kind: MissionKind
    speed_mps: float
    depth_m: float
    heading_deg: float = 0.0
    leg_length_m: float = 300.0
    spacing_m: float = 40.0
    legs: int = 6
    waypoints: tuple[tuple[float, float, float], ...] = ()
    schedule: tuple[Setpoint, ...] = ()
    zigzag: ZigZag | None = None
    acceptance_radius_m: float = 10.0

    def __post_init__(self) -> None:
        kind = _enum(MissionKind, self.kind, 'kind', 'mission kind')
        _set(self, 'kind', kind)
        _set(self, 'speed_mps', _number(self.speed_mps, 'speed_mps', gt=0.0, le=MAX_SPEED_MPS))
        _set(self, 'depth_m', _number(self.depth_m, 'depth_m', ge=0.0, le=MAX_DEPTH_M))
        _set(self, 'heading_deg', _angle(self.heading_deg, 'heading_deg'))
        _set(self, 'leg_length_m', _number(self.leg_length_m, 'leg_length_m', gt=0.0, le=MAX_DISTANCE_M))
        _set(self, 'spacing_m', _number(self.spacing_m, 'spacing_m', gt=0.0, le=MAX_DISTANCE_M))
        _set(self, 'legs', _integer(self.legs, 'legs', ge=1, le=10_000))
        _set(self, 'acceptance_radius_m',
             _number(self.acceptance_radius_m, 'acceptance_radius_m', gt=0.0, le=1000.0))
        if self.zigzag is not None:
            _instance(self.zigzag, ZigZag, 'zigzag')
        _set(self, 'waypoints', tuple(_waypoint(p, f'waypoints[{i}]') for i, p in enumerate(self.waypoints)))
        _set(self, 'schedule', tuple(self.schedule))
        for i, setpoint in enumerate(self.schedule):
            _instance(setpoint, Setpoint, f'schedule[{i}]')
            if i == 0 and setpoint.t_s != 0.0:
                raise _FieldError('schedule[0].t_s', f'the first setpoint must be at 0, got {_fmt(setpoint.t_s)}')
            if i > 0 and setpoint.t_s <= self.schedule[i - 1].t_s:
                raise _FieldError(f'schedule[{i}].t_s', f'must be after schedule[{i - 1}] '
                                  f'({_fmt(self.schedule[i - 1].t_s)} s), got {_fmt(setpoint.t_s)}')
        if kind is MissionKind.WAYPOINTS and not self.waypoints:
            raise _FieldError('waypoints', 'a waypoints mission needs at least one waypoint')
        if kind is not MissionKind.WAYPOINTS and self.waypoints:
            raise _FieldError('waypoints', f"only used when kind is 'waypoints', not {kind.value!r}")
        if kind is MissionKind.SCHEDULE and not self.schedule:
            raise _FieldError('schedule', 'a schedule mission needs at least one setpoint (the first at t_s 0)')
        if kind is not MissionKind.SCHEDULE and self.schedule:
            raise _FieldError('schedule', f"only used when kind is 'schedule', not {kind.value!r}")

    def to_dict(self) -> dict[str, Any]:
        """Scenario-file form: the common keys and those of this mission's kind."""
        out: dict[str, Any] = {}
        for name in _MISSION_COMMON + _MISSION_KIND_FIELDS[self.kind]:
            value = getattr(self, name)
            if name == 'kind':
                value = self.kind.value
            elif name == 'zigzag':
                value = None if self.zigzag is None else dataclasses.asdict(self.zigzag)
            elif name == 'waypoints':
                value = [dict(zip(_WAYPOINT_KEYS, p)) for p in self.waypoints]
            elif name == 'schedule':
                value = [dataclasses.asdict(s) for s in self.schedule]
            out[name] = value
        return out


def _waypoint(point: object, path: str) -> tuple[float, float, float]:
    if not isinstance(point, (tuple, list)) or len(point) != 3:
        raise _FieldError(path, f'must be (north_m, east_m, depth_m), got {_describe(point)}')
    north = _number(point[0], _join(path, 'north_m'), ge=-MAX_DISTANCE_M, le=MAX_DISTANCE_M)
    east = _number(point[1], _join(path, 'east_m'), ge=-MAX_DISTANCE_M, le=MAX_DISTANCE_M)
    depth = _number(point[2], _join(path, 'depth_m'), ge=0.0, le=MAX_DEPTH_M)
    return north, east, depth


@dataclass(frozen=True)
class TopicRates:
    """Publication rate of each simulated topic (Hz), each 0 < rate <= 100."""

    ahrs_hz: float = 50.0
    dvl_hz: float = 5.0
    thruster_hz: float = 10.0
    rudder_command_hz: float = 10.0
    rudder_current_hz: float = 20.0
    truth_hz: float = 10.0

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            _set(self, f.name, _number(getattr(self, f.name), f.name, gt=0.0, le=MAX_RATE_HZ))


@dataclass(frozen=True)
class TopicNames:
    """Name of each simulated topic; valid, distinct ROS 2 topic names.

    ``truth`` carries the vehicle's true state and ``truth_fins`` the true fin angles
    (including faults); the monitor never reads them.
    """

    ahrs: str = '/ahrs/imu'
    dvl: str = '/dvl/twist'
    thruster: str = '/thruster/state'
    rudder_command: str = '/rudder/command'
    rudder_current: str = '/rudder/current'
    truth: str = '/sim/ground_truth'
    truth_fins: str = '/sim/rudder/angle'

    def __post_init__(self) -> None:
        seen: dict[str, str] = {}
        for f in dataclasses.fields(self):
            name = getattr(self, f.name)
            check_topic_name(name, f.name)
            if name in seen:
                raise _FieldError(f.name, f'{name!r} is already the topic of {seen[name]}; topics must differ')
            seen[name] = f.name


def check_topic_name(name: object, path: str = 'topic') -> str:
    """Return ``name`` if it is a valid ROS 2 topic name, else raise ScenarioError naming ``path``.

    Rules (rcl): tokens of ``[A-Za-z0-9_]`` separated by single ``/``, optionally a leading
    ``/``; no token starts with a digit; no ``__``; no trailing ``/``.
    """
    if not isinstance(name, str):
        raise _FieldError(path, f'must be a topic name (a string), got {_describe(name)}')
    if not _TOPIC_NAME.fullmatch(name) or '__' in name:
        raise _FieldError(path, f'{name!r} is not a valid ROS 2 topic name (tokens of letters, digits '
                                "and '_' separated by '/', not starting with a digit, no '__', "
                                "no trailing '/')")
    return name


@dataclass(frozen=True)
class Scenario:
    """A complete simulator run: vehicle, mission, environment, faults and bag layout.

    Parameters
    ----------
    name : str
        scenario name (library name or the file's)
    description : str
        one line
    vehicle : str
        vehicle preset name (``'sailfish210'``, ``'remus100'``) or path of a vehicle YAML;
        resolved by the simulator, not here
    duration_s : float
        length of the run (s), 0 < duration <= 86400
    mission : Mission
    environment : Environment
    faults : tuple of FaultSpec
        at most one per fin, each onset before the end
    rates : TopicRates
    topics : TopicNames
    start_depth_m : float or None
        initial depth (m), None = start at the mission depth
    roll_control : bool or None
        switch the autopilot's roll loop on (true) or off (false); None = as the vehicle file says
    """

    name: str
    description: str
    vehicle: str
    duration_s: float
    mission: Mission
    environment: Environment = field(default_factory=Environment)
    faults: tuple[FaultSpec, ...] = ()
    rates: TopicRates = field(default_factory=TopicRates)
    topics: TopicNames = field(default_factory=TopicNames)
    start_depth_m: float | None = None
    roll_control: bool | None = None

    def __post_init__(self) -> None:
        _set(self, 'name', _text(self.name, 'name'))
        _set(self, 'description', _text(self.description, 'description', empty=True))
        _set(self, 'vehicle', _text(self.vehicle, 'vehicle'))
        _set(self, 'duration_s', _number(self.duration_s, 'duration_s', gt=0.0, le=MAX_DURATION_S))
        _instance(self.mission, Mission, 'mission')
        _instance(self.environment, Environment, 'environment')
        _instance(self.rates, TopicRates, 'rates')
        _instance(self.topics, TopicNames, 'topics')
        _set(self, 'start_depth_m', _optional_number(self.start_depth_m, 'start_depth_m', ge=0.0, le=MAX_DEPTH_M))
        if self.roll_control is not None and not isinstance(self.roll_control, bool):
            raise _FieldError('roll_control', f'must be true, false or null, got {_describe(self.roll_control)}')
        if isinstance(self.faults, (str, Mapping)) or not isinstance(self.faults, Iterable):
            raise _FieldError('faults', f'must be a list of faults, got {_describe(self.faults)}')
        _set(self, 'faults', tuple(self.faults))
        first_on: dict[str, int] = {}
        for i, fault in enumerate(self.faults):
            _instance(fault, FaultSpec, f'faults[{i}]')
            if fault.onset_s >= self.duration_s:
                when = 'at' if fault.onset_s == self.duration_s else 'after'
                raise _FieldError(f'faults[{i}].onset_s', f'{_fmt(fault.onset_s)} is {when} the end of the '
                                                          f'mission ({_fmt(self.duration_s)} s)')
            if fault.fin in first_on:
                raise _FieldError(f'faults[{i}].fin', f'a second fault on fin {fault.fin!r} (first in '
                                                      f'faults[{first_on[fault.fin]}]); at most one fault per fin')
            first_on[fault.fin] = i

    def with_duration(self, duration_s: float) -> Scenario:
        """The same scenario run for ``duration_s`` (s); fault onsets are checked again."""
        return self._replace(duration_s=duration_s)

    def with_faults(self, faults: Iterable[FaultSpec]) -> Scenario:
        """The scenario with ``faults`` appended (e.g. from ``--fault``); all faults checked again."""
        return self._replace(faults=self.faults + tuple(faults))

    def with_roll_control(self, on: bool | None) -> Scenario:
        """The scenario with the autopilot's roll loop switched on / off (None: the vehicle file's)."""
        return self._replace(roll_control=on)

    def _replace(self, **changes: Any) -> Scenario:
        try:
            return dataclasses.replace(self, **changes)
        except _FieldError as e:
            raise ScenarioError(f'scenario {self.name!r}: {e}') from None

    def to_dict(self) -> dict[str, Any]:
        """JSON- and YAML-ready form; :func:`scenario_from_dict` turns it back into an equal scenario."""
        return {
            'name': self.name,
            'description': self.description,
            'vehicle': self.vehicle,
            'duration_s': self.duration_s,
            'start_depth_m': self.start_depth_m,
            'roll_control': self.roll_control,
            'mission': self.mission.to_dict(),
            'environment': dataclasses.asdict(self.environment),
            'faults': [f.to_dict() for f in self.faults],
            'rates': dataclasses.asdict(self.rates),
            'topics': dataclasses.asdict(self.topics),
        }


# --- --fault specs ---------------------------------------------------------------------------

def parse_fault(spec: str) -> FaultSpec:
    """Parse a ``--fault`` option, ``FIN:TYPE[:VALUE]@ONSET_S``.

    VALUE is the signed offset (deg) of a deflection and the fraction of lift lost of a
    loss_of_effectiveness fault, required for both; jam and blade_off take none. Examples:
    ``'starboard:deflection:-15@120'``, ``'top:jam@60'``, ``'port:blade_off@60'``,
    ``'bottom:loss_of_effectiveness:0.5@90'``. The onset is not checked against a scenario's
    duration here; :meth:`Scenario.with_faults` does that.

    Raises
    ------
    ScenarioError
        one line quoting the spec and saying what is wrong.
    """
    def fail(reason: str) -> ScenarioError:
        return ScenarioError(f'--fault {spec!r}: {reason}')

    if not isinstance(spec, str):
        raise ScenarioError(f'--fault: must be a string {FAULT_SPEC_FORMAT}, got {_describe(spec)}')
    head, at, onset_text = spec.strip().partition('@')
    if not at:
        raise fail(f"missing '@ONSET_S'; expected {FAULT_SPEC_FORMAT}, e.g. 'starboard:deflection:-15@120'")
    if '@' in onset_text:
        raise fail(f"more than one '@'; expected {FAULT_SPEC_FORMAT}")
    parts = [p.strip() for p in head.split(':')]
    if len(parts) not in (2, 3):
        raise fail(f'expected {FAULT_SPEC_FORMAT}, e.g. '
                   "'starboard:deflection:-15@120' or 'top:jam@60'")
    fin, type_text = parts[0], parts[1]
    value_text = parts[2] if len(parts) == 3 else None
    if fin not in FINS:
        raise fail(f'unknown fin {fin!r}; fins are {", ".join(FINS)}')
    try:
        kind = FaultType(type_text)
    except ValueError:
        raise fail(f'unknown fault type {type_text!r}{_did_you_mean(type_text, [t.value for t in FaultType])}; '
                   f'types are {", ".join(t.value for t in FaultType)}') from None
    onset = _parse_float(onset_text.strip(), 'onset_s', fail)
    offset = loss = None
    if kind is FaultType.DEFLECTION:
        if value_text is None:
            raise fail(f'a deflection needs its signed offset in degrees (value required), '
                       f"e.g. '{fin}:deflection:15@{onset_text.strip()}'")
        offset = _parse_float(value_text, 'offset_deg', fail)
    elif kind is FaultType.LOSS_OF_EFFECTIVENESS:
        if value_text is None:
            raise fail('a loss_of_effectiveness fault needs the fraction of lift lost (value required), '
                       f"e.g. '{fin}:loss_of_effectiveness:0.5@{onset_text.strip()}'")
        loss = _parse_float(value_text, 'loss', fail)
    elif value_text is not None:
        raise fail(f"a {kind.value} fault takes no value; write '{fin}:{kind.value}@{onset_text.strip()}'")
    try:
        return FaultSpec(fin=fin, type=kind, onset_s=onset, offset_deg=offset, loss=loss)
    except _FieldError as e:
        raise fail(f'{e.path} {e.reason}') from None


def _parse_float(text: str, name: str, fail: Callable[[str], ScenarioError]) -> float:
    try:
        value = float(text)
    except ValueError:
        raise fail(f'{name} {text!r} is not a number') from None
    if not math.isfinite(value):
        raise fail(f'{name} must be a finite number, got {text!r}')
    return value


# --- dicts and files -------------------------------------------------------------------------

def scenario_from_dict(data: object, source: str) -> Scenario:
    """Build and validate a :class:`Scenario` from parsed YAML or :meth:`Scenario.to_dict`.

    Parameters
    ----------
    data : mapping
        the scenario schema (see the module docstring); ``duration_s`` and ``mission`` are
        required, ``name`` defaults to the stem of ``source``
    source : str
        where the data came from (file path or library name), quoted in every error

    Raises
    ------
    ScenarioError
        ``scenario '<source>': <field path>: <what is wrong and what is allowed>``, one line.
    """
    try:
        top = _mapping(data, '')
        _check_keys(top, [f.name for f in dataclasses.fields(Scenario)], ('duration_s', 'mission'), '')
        kwargs: dict[str, Any] = dict(top)
        kwargs.setdefault('name', Path(source).stem)
        kwargs.setdefault('description', '')
        kwargs.setdefault('vehicle', 'sailfish210')
        kwargs['mission'] = _mission_from_dict(top['mission'], 'mission')
        if 'environment' in top:
            kwargs['environment'] = _environment_from_dict(top['environment'], 'environment')
        if 'faults' in top:
            raw = top['faults']
            if not isinstance(raw, (list, tuple)):
                raise _FieldError('faults', f'must be a list of faults, got {_describe(raw)}')
            kwargs['faults'] = tuple(_record(FaultSpec, item, f'faults[{i}]') for i, item in enumerate(raw))
        if 'rates' in top:
            kwargs['rates'] = _record(TopicRates, top['rates'], 'rates')
        if 'topics' in top:
            kwargs['topics'] = _record(TopicNames, top['topics'], 'topics')
        return Scenario(**kwargs)
    except _FieldError as e:
        raise ScenarioError(f'scenario {source!r}: {e}') from None


def _mapping(data: object, path: str) -> Mapping[str, Any]:
    if not isinstance(data, Mapping):
        where = '' if path else 'the top level '
        raise _FieldError(path, f'{where}must be a mapping of keys to values, got {_describe(data)}')
    for key in data:
        if not isinstance(key, str):
            raise _FieldError(_join(path, str(key)), 'keys must be strings')
    return data


def _check_keys(data: Mapping[str, Any], known: Sequence[str], required: Sequence[str], path: str) -> None:
    for key in data:
        if key not in known:
            raise _FieldError(_join(path, key), f'unknown key{_did_you_mean(key, known)}; '
                                                f'known keys are {", ".join(known)}')
    for key in required:
        if key not in data:
            raise _FieldError(_join(path, key), 'required key is missing')


def _record(cls: type[_R], data: object, path: str) -> _R:
    """A flat record from a mapping whose keys are its field names."""
    mapping = _mapping(data, path)
    fs = dataclasses.fields(cls)  # type: ignore[arg-type]
    required = [f.name for f in fs if f.default is dataclasses.MISSING
                and f.default_factory is dataclasses.MISSING]
    _check_keys(mapping, [f.name for f in fs], required, path)
    try:
        return cls(**mapping)
    except _FieldError as e:
        raise e.under(path) from None


def _environment_from_dict(data: object, path: str) -> Environment:
    mapping = _mapping(data, path)
    _check_keys(mapping, ('current', 'waves'), (), path)
    parts: dict[str, Any] = {}
    if 'current' in mapping:
        parts['current'] = _record(Current, mapping['current'], _join(path, 'current'))
    if 'waves' in mapping:
        parts['waves'] = _record(Waves, mapping['waves'], _join(path, 'waves'))
    return Environment(**parts)


def _mission_from_dict(data: object, path: str) -> Mission:
    mapping = _mapping(data, path)
    every = [f.name for f in dataclasses.fields(Mission)]
    _check_keys(mapping, every, ('kind', 'speed_mps', 'depth_m'), path)
    try:
        kind = _enum(MissionKind, mapping['kind'], 'kind', 'mission kind')
    except _FieldError as e:
        raise e.under(path) from None
    allowed = _MISSION_COMMON + _MISSION_KIND_FIELDS[kind]
    for key in mapping:
        if key not in allowed:
            users = next(k.value for k, names in _MISSION_KIND_FIELDS.items() if key in names)
            raise _FieldError(_join(path, key), f'only used when kind is {users!r}, not {kind.value!r}')
    kwargs: dict[str, Any] = dict(mapping)
    if mapping.get('zigzag') is not None:
        kwargs['zigzag'] = _record(ZigZag, mapping['zigzag'], _join(path, 'zigzag'))
    if 'waypoints' in mapping:
        kwargs['waypoints'] = tuple(_waypoint_from_dict(item, _join(path, f'waypoints[{i}]'))
                                    for i, item in enumerate(_list(mapping['waypoints'], _join(path, 'waypoints'))))
    if 'schedule' in mapping:
        kwargs['schedule'] = tuple(_record(Setpoint, item, _join(path, f'schedule[{i}]'))
                                   for i, item in enumerate(_list(mapping['schedule'], _join(path, 'schedule'))))
    try:
        return Mission(**kwargs)
    except _FieldError as e:
        raise e.under(path) from None


def _list(value: object, path: str) -> Sequence[Any]:
    if not isinstance(value, (list, tuple)):
        raise _FieldError(path, f'must be a list, got {_describe(value)}')
    return value


def _waypoint_from_dict(data: object, path: str) -> tuple[float, float, float]:
    mapping = _mapping(data, path)
    _check_keys(mapping, _WAYPOINT_KEYS, _WAYPOINT_KEYS, path)
    return _waypoint(tuple(mapping[k] for k in _WAYPOINT_KEYS), path)


class _Loader(yaml.SafeLoader):
    """Safe YAML loader that rejects duplicate keys and reads ``1e3`` as a number."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: set[object] = set()
        for key_node, _ in node.value:
            if not isinstance(key_node, yaml.ScalarNode) or key_node.tag == 'tag:yaml.org,2002:merge':
                continue
            key = self.construct_object(key_node, deep=deep)
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f'duplicate key {key!r}', key_node.start_mark)
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


# YAML 1.1 (PyYAML) needs a dot in a float; YAML 1.2 and people write 1e3 too.
_Loader.add_implicit_resolver(
    'tag:yaml.org,2002:float',
    re.compile(r'^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$'),
    list('-+0123456789'))


def _load_file(path: Path, source: str) -> Scenario:
    if not path.exists():
        raise ScenarioError(f'scenario file {source!r} does not exist')
    if not path.is_file():
        raise ScenarioError(f'scenario file {source!r} is not a file')
    if path.suffix not in ('.yaml', '.yml'):
        raise ScenarioError(f'scenario file {source!r}: must be a .yaml or .yml file')
    try:
        text = path.read_text(encoding='utf-8')
    except (OSError, UnicodeDecodeError) as e:
        reason = str(e).replace('\n', ' ')
        raise ScenarioError(f'scenario file {source!r}: cannot be read: {reason}') from None
    try:
        data = yaml.load(text, Loader=_Loader)  # noqa: S506 - _Loader is a SafeLoader
    except yaml.YAMLError as e:
        raise ScenarioError(f'scenario {source!r}: {_yaml_reason(e)}') from None
    if data is None:
        raise ScenarioError(f'scenario {source!r}: the file is empty')
    return scenario_from_dict(data, source)


def _yaml_reason(error: yaml.YAMLError) -> str:
    mark = getattr(error, 'problem_mark', None) or getattr(error, 'context_mark', None)
    problem = getattr(error, 'problem', None) or str(error)
    where = f' at line {mark.line + 1}, column {mark.column + 1}' if mark is not None else ''
    return ' '.join(f'invalid YAML{where}: {problem}'.split())


# --- the library -----------------------------------------------------------------------------

def _deflection_directions(fin: str) -> tuple[Direction, Direction]:
    """(+ direction, - direction) of ``fin``."""
    return direction_of(fin, 1.0), direction_of(fin, -1.0)


@functools.cache
def _generated() -> dict[str, tuple[str, FaultSpec]]:
    """Fault scenarios built from the default one: name -> (description, fault)."""
    onset = GENERATED_ONSET_S
    out: dict[str, tuple[str, FaultSpec]] = {}
    for fin in FINS:
        for direction in _deflection_directions(fin):
            offset = GENERATED_OFFSET_DEG * sign_of(fin, direction)
            out[f'deflection_{fin}_{direction.value}'] = (
                f'{DEFAULT_SCENARIO} with the {fin} fin deflected {_fmt(GENERATED_OFFSET_DEG)} deg '
                f'{direction.value} (offset {offset:+g} deg) from {_fmt(onset)} s',
                FaultSpec(fin, FaultType.DEFLECTION, onset, offset_deg=offset))
    for fin in FINS:
        out[f'jam_{fin}'] = (f'{DEFAULT_SCENARIO} with the {fin} fin jammed from {_fmt(onset)} s',
                             FaultSpec(fin, FaultType.JAM, onset))
    for fin in FINS:
        out[f'blade_off_{fin}'] = (f'{DEFAULT_SCENARIO} with the {fin} fin blade lost at {_fmt(onset)} s',
                                   FaultSpec(fin, FaultType.BLADE_OFF, onset))
    for fin in FINS:
        out[f'loe_{fin}'] = (
            f'{DEFAULT_SCENARIO} with the {fin} fin losing {_fmt(100 * GENERATED_LOSS)} % of its lift '
            f'from {_fmt(onset)} s',
            FaultSpec(fin, FaultType.LOSS_OF_EFFECTIVENESS, onset, loss=GENERATED_LOSS))
    return out


@functools.cache
def _library_scenario(name: str) -> Scenario:
    if name in LIBRARY_FILES:
        return _load_file(SCENARIO_DIR / f'{name}.yaml', name)
    description, fault = _generated()[name]
    base = _library_scenario(DEFAULT_SCENARIO)
    return dataclasses.replace(base, name=name, description=description,
                               duration_s=GENERATED_DURATION_S, faults=(fault,))


def scenario_names() -> list[str]:
    """Names of the library scenarios: the files, then the generated fault scenarios."""
    return [*LIBRARY_FILES, *_generated()]


def list_scenarios() -> list[tuple[str, str]]:
    """(name, one-line description) of every library scenario, files first, then generated ones."""
    return [(name, _library_scenario(name).description) for name in scenario_names()]


def load_scenario(name_or_path: str | Path) -> Scenario:
    """A library scenario by name, or a scenario file by path (``.yaml`` / ``.yml``).

    A string is a path if it ends in ``.yaml`` / ``.yml`` or contains a ``/``; a
    :class:`~pathlib.Path` always is.

    Raises
    ------
    ScenarioError
        one line: unknown name (with close matches), missing file, bad YAML or a bad field.
    """
    if isinstance(name_or_path, str):
        text = name_or_path
        if text in scenario_names():
            return _library_scenario(text)
        if Path(text).suffix not in ('.yaml', '.yml') and '/' not in text:
            raise ScenarioError(f'unknown scenario {text!r}{_did_you_mean(text, scenario_names())}; '
                                "run 'rudder-fd simulate --list' for the library")
        return _load_file(Path(text), text)
    return _load_file(Path(name_or_path), str(name_or_path))
