"""The scenario records: faults, current, waves, environment, mission, topic rates and names, the scenario."""
from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from enum import Enum
from typing import Any, Final


from rudder_fd.errors import ScenarioError
from rudder_fd.faults import FaultType
from rudder_fd.fins import Direction, direction_of
from rudder_fd.sim.scenario.validation import (
    MAX_DEPTH_M,
    MAX_DISTANCE_M,
    MAX_DURATION_S,
    MAX_OFFSET_DEG,
    MAX_RATE_HZ,
    MAX_SPEED_MPS,
    _FieldError,
    _TOPIC_NAME,
    _angle,
    _describe,
    _enum,
    _fin,
    _fmt,
    _instance,
    _integer,
    _join,
    _number,
    _optional_angle,
    _optional_number,
    _set,
    _text,
)


class MissionKind(str, Enum):
    """How a mission's guidance produces heading, depth and speed setpoints."""

    LAWNMOWER = 'lawnmower'
    """Back-and-forth legs of ``leg_length_m``, ``spacing_m`` apart, at ``depth_m``."""
    WAYPOINTS = 'waypoints'
    """Go to each waypoint in turn."""
    SCHEDULE = 'schedule'
    """Timed heading / depth / speed setpoints."""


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
