"""Parameters of the monitor node: one table, read by the node, the YAML loader and the docs.

Every parameter has a type (that of its default), a description, and a range or a list of
choices; rclpy checks the ranges and the node's on-set callback the choices, so a bad value
is refused whether it comes from a parameter file, ``--ros-args -p`` or ``ros2 param set``
at run time. ``read_only`` parameters (topics, types, the model) are fixed at start-up.
``config/rudder_fd.yaml`` holds the defaults with their documentation; a test checks it
matches this table.

:func:`load_params_file` reads a ROS 2 parameter file (``/**:`` or ``<node name>:`` with
``ros__parameters:``) and checks every key, type and value against the table, so a typo or a
value out of range stops the node at start with one line naming the file and the key.

The offline tools (``train``, ``analyze``, ``evaluate``) read the same file with the same
checks: :func:`input_options` and :func:`monitor_config` turn settings into what both the
node and the bag reader use, so a bag analyzed offline is read exactly as the node reads the
live topics. Topic names are relative by default (``ahrs/imu`` ...): ``-r __ns:=/auv1`` moves
every input and ``rudder_fault``; ``/diagnostics`` stays absolute, by convention.
"""
from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

import yaml

from msg_adapters.convert import FIN_JOINTS, FRAMES
from msg_adapters.validate import INPUT_TYPES, AdapterError, AdapterOptions, InputOptions
from rudder_fd.errors import RudderFdError
from rudder_fd.fins import FINS

NODE_NAME: Final[str] = 'rudder_fd_monitor'
DIAGNOSTICS_TOPIC: Final[str] = '/diagnostics'
FAULT_TOPIC: Final[str] = 'rudder_fault'
"""Relative: it moves with the node's namespace, as the inputs do."""

_TOPIC_TOKEN: Final = re.compile(r'[A-Za-z_][A-Za-z0-9_]*')


class ParamError(RudderFdError, ValueError):
    """A parameter file or value is invalid; the message names the file and the parameter."""


@dataclass(frozen=True, slots=True)
class ParamSpec:
    """One node parameter.

    name : parameter name
    default : default value; its type is the parameter's type (bool, int, float, str, or a
        list of str / float)
    description : one line for the descriptor and the docs
    low, high : inclusive range of an int / float parameter, or None
    choices : allowed values of a str parameter (or of each element of a str list), or ()
    read_only : fixed after start-up
    """

    name: str
    default: Any
    description: str
    low: float | None = None
    high: float | None = None
    choices: tuple[str, ...] = ()
    read_only: bool = True

    def check(self, value: Any) -> Any:
        """The value, coerced to the parameter's type (int -> float); ValueError naming the problem."""
        d = self.default
        if isinstance(d, bool):
            if not isinstance(value, bool):
                raise ValueError(f'{self.name} must be true or false, got {value!r}')
            return value
        if isinstance(d, (int, float)):
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f'{self.name} must be a number, got {value!r}')
            if isinstance(d, int) and not isinstance(value, int):
                raise ValueError(f'{self.name} must be an integer, got {value!r}')
            value = type(d)(value)
            if not math.isfinite(value):
                raise ValueError(f'{self.name} must be finite, got {value!r}')
            if (self.low is not None and value < self.low) or (self.high is not None and value > self.high):
                raise ValueError(f'{self.name} must be in [{self.low}, {self.high}], got {value!r}')
            return value
        if isinstance(d, str):
            if not isinstance(value, str):
                raise ValueError(f'{self.name} must be a string, got {value!r}')
            if self.choices and value not in self.choices:
                raise ValueError(f'{self.name} must be one of {", ".join(self.choices)}; got {value!r}')
            return value
        # lists
        if not isinstance(value, (list, tuple)) or len(value) != len(d):
            raise ValueError(f'{self.name} must be a list of {len(d)} values, got {value!r}')
        if isinstance(d[0], str):
            if not all(isinstance(v, str) and v for v in value):
                raise ValueError(f'{self.name} must be a list of {len(d)} non-empty strings, got {value!r}')
            if self.choices and sorted(value) != sorted(self.choices):
                raise ValueError(f'{self.name} must name each of {", ".join(self.choices)} once, got {value!r}')
            if len(set(value)) != len(value):
                raise ValueError(f'{self.name} has duplicates: {value!r}')
            return [str(v) for v in value]
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
            raise ValueError(f'{self.name} must be a list of {len(d)} numbers, got {value!r}')
        value = [float(v) for v in value]
        if self.choices and not all(format(v, 'g') in self.choices for v in value):
            raise ValueError(f'{self.name}: each value must be one of {", ".join(self.choices)}, got {value!r}')
        return value


def _timeout(name: str, default: float) -> ParamSpec:
    return ParamSpec(f'timeout_{name}_s', default,
                     f'{name} is stale when its newest stamp is older than this (s, sample time)', 0.05, 600.0)


SPECS: Final[tuple[ParamSpec, ...]] = (
    ParamSpec('model', '', "TorchScript model from 'rudder-fd train'; empty: the shipped sailfish210 model "
              '(share/rudder_fd/models)'),
    ParamSpec('hardware_id', 'auv', 'hardware_id of the published diagnostic statuses', read_only=False),
    ParamSpec('detector', 'cusum', "deflection rule: 'cusum' (ours) or 'persistence' (the paper's 5 s window)",
              choices=('cusum', 'persistence')),
    ParamSpec('shift_detector', True, "with 'cusum', also alarm on a weak, lasting roll residual (its 20 s mean "
              "beyond the model's calibrated level): a small fin offset that a roll-holding autopilot mostly "
              'cancels; a model trained without the level (older) runs the CUSUM alone'),
    ParamSpec('frame', 'auto', "frames of the AHRS and DVL messages: 'auto' (REP-103 unless the frame id ends "
              "in _ned / _frd), 'rep103' or 'ned'", choices=FRAMES),
    ParamSpec('ahrs_topic', 'ahrs/imu', 'AHRS input (sensor_msgs/msg/Imu); relative names resolve in the '
              "node's namespace"),
    ParamSpec('dvl_topic', 'dvl/twist', 'DVL input: body velocity over ground'),
    ParamSpec('dvl_type', INPUT_TYPES['dvl'][0], 'message type of dvl_topic', choices=INPUT_TYPES['dvl']),
    ParamSpec('propeller_topic', 'thruster/state', 'propeller shaft speed input (rad/s)'),
    ParamSpec('propeller_type', INPUT_TYPES['propeller'][0], 'message type of propeller_topic',
              choices=INPUT_TYPES['propeller']),
    ParamSpec('propeller_joint', 'propeller', 'joint name of the propeller in a JointState'),
    ParamSpec('command_topic', 'rudder/command', 'fin angle commands input (rad)'),
    ParamSpec('command_type', INPUT_TYPES['command'][0], 'message type of command_topic',
              choices=INPUT_TYPES['command']),
    ParamSpec('current_topic', 'rudder/current', 'fin servo currents input (A); "" if the vehicle has no '
              'fin current sensors (jam and blade off from the currents are then off)'),
    ParamSpec('current_type', INPUT_TYPES['current'][0], 'message type of current_topic',
              choices=INPUT_TYPES['current']),
    ParamSpec('fin_joints', list(FIN_JOINTS), 'JointState joint names of the top, bottom, port and starboard fins'),
    ParamSpec('fin_order', list(FINS), 'fin of each element of a Float64MultiArray (Stonefish style)',
              choices=FINS),
    ParamSpec('fin_signs', [1.0, 1.0, 1.0, 1.0], 'per fin (top, bottom, port, starboard): -1 where the '
              "vehicle's command sign is opposite to rudder_fd's (vertical + = trailing edge to starboard, "
              'horizontal + = up)', choices=('1', '-1')),
    _timeout('ahrs', 0.5),
    _timeout('dvl', 5.0),
    _timeout('propeller', 1.0),
    _timeout('command', 1.0),
    _timeout('current', 1.0),
    ParamSpec('silence_timeout_s', 2.0, 'no input at all for this long (s, wall clock): STALE even if the '
              'clock stopped (a paused bag)', 0.1, 600.0, read_only=False),
    ParamSpec('publish_rate_hz', 1.0, 'rate of /diagnostics and of the /rudder_fault heartbeat (Hz, wall '
              'clock); /rudder_fault is also published at once on every change', 0.1, 50.0, read_only=False),
    ParamSpec('publish_signals', True, 'publish ~/residual, ~/threshold and ~/prediction every monitor tick',
              read_only=False),
    ParamSpec('diagnostics_fins', True, "also put one status per fin ('<node name>: fin top', ...) in "
              '/diagnostics, for diagnostic_aggregator and rqt_robot_monitor (config/diagnostic_analyzers.yaml)',
              read_only=False),
    ParamSpec('reorder_window_s', 0.0, 'hold samples up to this long (s, sample time) to feed them in stamp '
              'order, as a bag is read offline; 0 = at once (least latency). Set about 1 when replaying faster '
              'than real time, so a topic the scheduler delays does not look stale', 0.0, 10.0),
    ParamSpec('qos_depth', 1000, 'subscription history depth of the inputs (sensor-data QoS, best effort); '
              '1000 holds 1 s of a 50 Hz AHRS replayed at 20x while the node is busy', 1, 100000),
    ParamSpec('clear_s', 30.0, 'a latched fault clears after this long without evidence (s)', 1.0, 86400.0),
    ParamSpec('jam_hold_s', 1.0, 'stall current held this long is a jam (s)', 0.1, 30.0),
    ParamSpec('blade_off_hold_s', 1.5, 'near-zero load current held this long is a lost blade (s)', 0.1, 30.0),
    ParamSpec('isolation_window_s', 1.5, 'residual window that decides the fin and direction (s)', 0.2, 30.0),
)
"""Every parameter of the node, in the order of ``config/rudder_fd.yaml``."""

SPEC_BY_NAME: Final[dict[str, ParamSpec]] = {s.name: s for s in SPECS}
ROS_BUILTIN: Final[frozenset[str]] = frozenset({'use_sim_time', 'start_type_description_service'})
"""Parameters rclpy declares itself; accepted in a file, not checked here."""


def check_values(values: Mapping[str, Any], source: str) -> dict[str, Any]:
    """Check parameter values against :data:`SPECS`; return them coerced. ParamError on the first bad one."""
    out: dict[str, Any] = {}
    for name, value in values.items():
        if name in ROS_BUILTIN:
            out[name] = value
            continue
        spec = SPEC_BY_NAME.get(name)
        if spec is None:
            raise ParamError(f'{source}: unknown parameter {name!r}; known: {", ".join(SPEC_BY_NAME)}')
        try:
            out[name] = spec.check(value)
        except ValueError as exc:
            raise ParamError(f'{source}: {exc}') from None
    return out


def load_params_file(path: Path | str, node_name: str = NODE_NAME) -> dict[str, Any]:
    """Parameters for ``node_name`` in a ROS 2 parameter file, checked; ParamError in one line.

    Entries for ``/**``, ``node_name`` and ``/node_name`` (any namespace) apply, in file order.
    """
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text(encoding='utf-8'))
    except OSError as exc:
        raise ParamError(f'parameter file {str(path)!r}: {exc.strerror or exc}') from None
    except yaml.YAMLError as exc:
        raise ParamError(f'parameter file {str(path)!r} is not valid YAML: {" ".join(str(exc).split())}') from None
    if not isinstance(data, dict) or not data:
        raise ParamError(f"parameter file {str(path)!r}: expected '<node name or /**>: ros__parameters: ...'")
    values: dict[str, Any] = {}
    matched = False
    for key, entry in data.items():
        key = str(key)
        if not (key == '/**' or key.rstrip('/').split('/')[-1] in (node_name, '*', '**')):
            continue
        if not isinstance(entry, dict) or not isinstance(entry.get('ros__parameters'), dict):
            raise ParamError(f"parameter file {str(path)!r}: {key!r} has no 'ros__parameters' mapping")
        matched = True
        values.update(_flatten(entry['ros__parameters']))
    if not matched:
        raise ParamError(f'parameter file {str(path)!r} has no entry for node {node_name!r} or /**; '
                         f'it has {", ".join(map(str, data))}')
    return check_values(values, f'parameter file {str(path)!r}')


def _flatten(tree: Mapping[str, Any], prefix: str = '') -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in tree.items():
        name = f'{prefix}{k}'
        if isinstance(v, dict):
            out.update(_flatten(v, name + '.'))
        else:
            out[name] = v
    return out


def defaults() -> dict[str, Any]:
    """Every parameter's default value."""
    return {s.name: (list(s.default) if isinstance(s.default, list) else s.default) for s in SPECS}


@dataclass(frozen=True)
class NodeSettings:
    """The node's parameters as plain values (checked)."""

    values: Mapping[str, Any]

    def __getitem__(self, name: str) -> Any:
        return self.values[name]

    def timeouts(self) -> tuple[tuple[str, float], ...]:
        from rudder_fd.chain.synchronizer import INPUTS

        return tuple((name, float(self.values[f'timeout_{name}_s'])) for name in INPUTS)

    def topics(self) -> dict[str, tuple[str, str]]:
        """Input kind -> (topic, message type)."""
        v = self.values
        return {'ahrs': (v['ahrs_topic'], INPUT_TYPES['ahrs'][0]),
                'dvl': (v['dvl_topic'], v['dvl_type']),
                'propeller': (v['propeller_topic'], v['propeller_type']),
                'command': (v['command_topic'], v['command_type']),
                'current': (v['current_topic'], v['current_type'])}


def settings_from(values: Mapping[str, Any]) -> NodeSettings:
    """Settings from (possibly partial) values over the defaults, checked."""
    merged = defaults()
    merged.update(check_values(values, 'parameters'))
    topics = [merged[f'{k}_topic'] for k in ('ahrs', 'dvl', 'propeller', 'command', 'current')]
    for kind, topic in zip(('ahrs', 'dvl', 'propeller', 'command', 'current'), topics):
        if not topic and kind != 'current':
            raise ParamError(f'parameters: {kind}_topic must name a topic (only current_topic may be "")')
        if topic and not _valid_topic(topic):
            raise ParamError(f'parameters: {kind}_topic {topic!r} is not a valid ROS 2 topic name (tokens of '
                             "letters, digits and '_' separated by '/', optionally starting with '/' or '~/')")
    named = [t for t in topics if t]
    dupes = sorted({t for t in named if named.count(t) > 1})
    if dupes:
        raise ParamError(f'parameters: two inputs on the same topic {", ".join(dupes)}')
    return NodeSettings(merged)


def _valid_topic(name: str) -> bool:
    body = name[2:] if name.startswith('~/') else name[1:] if name.startswith('/') else name
    return bool(body) and '__' not in body and all(_TOPIC_TOKEN.fullmatch(t) for t in body.split('/'))


def input_options(settings: NodeSettings) -> InputOptions:
    """What the node subscribes to and the offline tools read, from the settings."""
    v = settings.values
    try:
        adapter = AdapterOptions(frame=v['frame'], fin_joints=tuple(v['fin_joints']), fin_order=tuple(v['fin_order']),
                                 fin_signs=tuple(v['fin_signs']), propeller_joint=v['propeller_joint'])
        return InputOptions(topics=tuple((k, t) for k, (t, _) in settings.topics().items()),
                            types=tuple((k, ty) for k, (_, ty) in settings.topics().items()), adapter=adapter)
    except AdapterError as exc:
        raise ParamError(f'parameters: {exc}') from None


def monitor_config(settings: NodeSettings, **changes: Any):
    """The :class:`~rudder_fd.chain.monitor.MonitorConfig` of the settings (the node's and offline's)."""
    from rudder_fd.chain.isolation import IsolationConfig
    from rudder_fd.chain.monitor import MonitorConfig

    v = settings.values
    values = dict(detector=v['detector'], shift_detector=v['shift_detector'], clear_s=v['clear_s'], jam_hold_s=v['jam_hold_s'],
                  blade_off_hold_s=v['blade_off_hold_s'],
                  isolation=IsolationConfig(window_s=v['isolation_window_s']),
                  timeouts_s=settings.timeouts(), inputs=input_options(settings).inputs)
    values.update(changes)
    return MonitorConfig(**values)


def offline_settings(params_file: Path | None, node_name: str = NODE_NAME) -> NodeSettings:
    """Settings for the offline tools: a parameter file's entries for the node (or the defaults)."""
    values = load_params_file(params_file, node_name) if params_file is not None else {}
    values = {k: v for k, v in values.items() if k not in ROS_BUILTIN}
    return settings_from(values)


def yaml_text(specs: Sequence[ParamSpec] = SPECS, node_name: str = NODE_NAME) -> str:
    """The documented default parameter file (``config/rudder_fd.yaml``)."""
    lines = [
        '# Parameters of the rudder_fd monitor node (rudder-fd monitor / ros2 run rudder_fd monitor).',
        '# Defaults shown; every value is checked at start-up (type, range, choices) and a bad one',
        '# stops the node with one line. Generated from rudder_fd/params.py; a test keeps them equal.',
        '#   rudder-fd monitor --params-file config/rudder_fd.yaml',
        '#   ros2 run rudder_fd monitor --ros-args --params-file config/rudder_fd.yaml',
        f'# /**/{node_name}: this node in any namespace (a bare "{node_name}:" reaches it only',
        '# in the root namespace: rcl would ignore it under -r __ns:=/auv1 or a launch namespace).',
        f'/**/{node_name}:',
        '  ros__parameters:',
    ]
    for s in specs:
        extra = []
        if s.low is not None:
            extra.append(f'range [{s.low:g}, {s.high:g}]')
        if s.choices:
            extra.append('one of: ' + ', '.join(s.choices))
        if not s.read_only:
            extra.append('settable at run time')
        lines.append(f'    # {s.description}' + (f' ({"; ".join(extra)})' if extra else ''))
        lines.append(f'    {s.name}: {_yaml_value(s.default)}')
    return '\n'.join(lines) + '\n'


def _yaml_value(v: Any) -> str:
    if isinstance(v, bool):
        return 'true' if v else 'false'
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, list):
        return '[' + ', '.join(_yaml_value(x) for x in v) + ']'
    return str(v)
