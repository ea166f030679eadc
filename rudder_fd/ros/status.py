"""The ``/rudder_fault`` and ``/diagnostics`` messages of the monitor, built and read back.

One module writes and reads the layout, so the node, ``rudder-fd echo`` and the tests agree.

``/rudder_fault`` is a ``diagnostic_msgs/msg/DiagnosticArray`` whose header stamp is the
time of the diagnosis (the ROS time of the monitor tick) and whose statuses are, in order:

================  ==========================================================================
name              content
================  ==========================================================================
``rudder_fault``  the overall state; level OK (all fins healthy), WARN (a Small fault:
                  deflection or blade damage), ERROR (Middle or Large: blade off, jam) or
                  STALE (an input is silent, or the windows are still filling)
``fin/top`` ...   one per fin (``top``, ``bottom``, ``port``, ``starboard``): the faulty fin
                  has the overall level, the others OK; all STALE when the overall is STALE
================  ==========================================================================

Each status's ``message`` is one readable sentence (fault type, fin, direction and the
Table 1 recovery action); ``hardware_id`` is the node's ``hardware_id`` parameter. Values
(all strings, as diagnostic_msgs wants) of the overall status:

``state`` (OK / WARN / ERROR / STALE / WARMUP), ``fault_level`` (Table 1: Normal, Small,
Middle, Large), ``fault_type`` (``deflection``, ``blade_off``, ``jam`` or empty), ``fin``,
``direction`` (``port`` / ``starboard`` / ``up`` / ``down`` or empty), ``offset_deg``
(estimate, or empty), ``action`` (Table 1), ``t_detect_s`` (detection time, s since the
monitor's time origin, i.e. the first input's stamp floored to a whole second; for a
rudder_fd bag, seconds from the bag start as in ``rudder-fd analyze``), ``detect_stamp``
(the same as ROS time, s since the epoch), ``mission_time_s`` (time of this diagnosis, same
origin), ``stale_inputs`` (comma-separated names of the silent inputs), ``rechecking``
(``true`` while a fault latched before a restart of time awaits fresh evidence),
``verdict_seq`` (from the node: how many verdict changes it has published; a subscriber that
sees it skip a number has missed a change), and
``residual_<channel>`` / ``threshold_<channel>`` for ``pitch`` (rad), ``roll`` (rad),
``yaw_acc`` (rad/s^2), ``yaw_rate`` (rad/s) (``nan`` before the first prediction).
A fin's status carries ``fault_level``, ``fault_type``, ``direction``, ``offset_deg`` and
``action`` for that fin.
"""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Final

from rudder_fd.chain.diagnosis import ACTION, FaultLevel
from rudder_fd.fins import FINS
from rudder_fd.chain.monitor import CHANNELS, Diagnosis, Status

OVERALL_NAME: Final[str] = 'rudder_fault'
FIN_PREFIX: Final[str] = 'fin/'
DIAGNOSTIC_TASK: Final[str] = 'Rudder fault monitor'
"""Task name in ``/diagnostics``: the status is named ``<node name>: Rudder fault monitor``."""

OK, WARN, ERROR, STALE = 0, 1, 2, 3
"""diagnostic_msgs/DiagnosticStatus levels (bytes in rclpy: ``bytes([level])``)."""

LEVEL_NAMES: Final[dict[int, str]] = {OK: 'OK', WARN: 'WARN', ERROR: 'ERROR', STALE: 'STALE'}

_LEVEL_OF_STATUS: Final[dict[Status, int]] = {
    Status.OK: OK, Status.WARN: WARN, Status.ERROR: ERROR, Status.STALE: STALE,
    # Warming up is not a verdict on the fins: shown like missing data, not as healthy.
    Status.WARMUP: STALE,
}


@dataclass(frozen=True, slots=True)
class StatusRecord:
    """A DiagnosticStatus as plain values: name, level (0-3), message, hardware id, key/values."""

    name: str
    level: int
    message: str
    hardware_id: str
    values: tuple[tuple[str, str], ...]


def _num(x: float | None, fmt: str = '.6g') -> str:
    if x is None:
        return ''
    return 'nan' if not math.isfinite(x) else format(x, fmt)


def describe(diag: Diagnosis, topics: Mapping[str, str] | None = None) -> str:
    """One sentence for a diagnosis: what is wrong (or why there is no verdict) and what to do.

    ``topics`` (input name -> topic) adds the topic of each silent input.
    """
    fault = diag.fault
    if diag.status is Status.STALE:
        names = [f'{n} ({topics[n]})' if topics and n in topics else n for n in diag.stale]
        silent = ', '.join(names) or 'inputs'
        head = f'no data from {silent}'
        if fault is None:
            return f'{head}: no diagnosis'
        return f'{head}; last fault: {_fault_text(fault)}'
    if diag.status is Status.WARMUP:
        return 'warming up: filling the monitor windows, no diagnosis yet'
    if fault is None:
        return f'all fins healthy: {ACTION[FaultLevel.NORMAL]}'
    if diag.rechecking:
        return f'{_fault_text(fault)} (re-checking after a restart of time)'
    return _fault_text(fault)


_WHAT = {'deflection': 'deflected', 'loss_of_effectiveness': 'lost part of its lift (blade damage)',
         'blade_off': 'lost its blade', 'jam': 'jammed'}
_SHORT = {'deflection': 'a stuck offset', 'loss_of_effectiveness': 'blade damage', 'blade_off': 'a lost blade',
          'jam': 'a jam'}


def _fault_text(fault: Any) -> str:
    if fault.type is None:
        options = ' or '.join(_SHORT[c.value] for c in fault.candidates)
        return (f'{fault.fin} fin faulty, type not yet known ({options}); acting on the worst '
                f'({fault.level.value} fault): {fault.action}')
    what = _WHAT[fault.type.value]
    direction = f' {fault.direction.value}' if fault.direction is not None else ''
    offset = (f' about {abs(fault.offset_deg_est):.0f} deg'
              if fault.offset_deg_est is not None and math.isfinite(fault.offset_deg_est) else '')
    return f'{fault.fin} fin {what}{offset}{direction} ({fault.level.value} fault): {fault.action}'


def _type_value(fault: Any) -> str:
    return 'unresolved' if fault.type is None else fault.type.value


def fault_records(diag: Diagnosis, *, hardware_id: str, stamp_of: Any,
                  topics: Mapping[str, str] | None = None, sequence: int | None = None) -> list[StatusRecord]:
    """The statuses of one ``/rudder_fault`` message (overall first, then one per fin).

    Parameters
    ----------
    diag : the monitor's diagnosis
    hardware_id : the vehicle's name, copied into every status
    stamp_of : ``t -> ROS time (s since the epoch)`` of monitor time ``t`` (s)
    topics : input name -> topic, named in the message of a STALE verdict
    sequence : the number of verdict changes published so far (the node's ``verdict_seq``)
    """
    fault = diag.fault
    level = _LEVEL_OF_STATUS[diag.status]
    values: list[tuple[str, str]] = [
        ('state', diag.status.value),
        ('fault_level', diag.level.value),
        ('fault_type', _type_value(fault) if fault else ''),
        ('fault_candidates', ','.join(c.value for c in fault.candidates) if fault else ''),
        ('fin', fault.fin if fault else ''),
        ('direction', fault.direction.value if fault and fault.direction else ''),
        ('offset_deg', _num(fault.offset_deg_est, '.2f') if fault else ''),
        ('action', diag.action),
        ('t_detect_s', _num(fault.t_detect_s, '.3f') if fault else ''),
        ('detect_stamp', _num(stamp_of(fault.t_detect_s), '.3f') if fault else ''),
        ('mission_time_s', _num(diag.t, '.3f')),
        ('stale_inputs', ','.join(diag.stale)),
        ('rechecking', 'true' if diag.rechecking else 'false'),
    ]
    if sequence is not None:
        values.append(('verdict_seq', str(sequence)))
    values += [(f'residual_{c}', _num(v)) for c, v in zip(CHANNELS, diag.residual)]
    values += [(f'threshold_{c}', _num(v)) for c, v in zip(CHANNELS, diag.threshold)]
    text = describe(diag, topics)
    records = [StatusRecord(OVERALL_NAME, level, text, hardware_id, tuple(values))]
    for fin in FINS:
        mine = fault is not None and fault.fin == fin
        if level == STALE:
            fin_level, message = STALE, 'no diagnosis' if diag.status is Status.WARMUP else text
        elif mine:
            fin_level, message = level, _fault_text(fault)
        else:
            fin_level, message = OK, 'healthy'
        fin_values = (
            ('fault_level', fault.level.value if mine else FaultLevel.NORMAL.value),
            ('fault_type', _type_value(fault) if mine else ''),
            ('direction', fault.direction.value if mine and fault.direction else ''),
            ('offset_deg', _num(fault.offset_deg_est, '.2f') if mine else ''),
            ('action', fault.action if mine else ACTION[FaultLevel.NORMAL]),
        )
        records.append(StatusRecord(FIN_PREFIX + fin, fin_level, message, hardware_id, fin_values))
    return records


FIN_DIAGNOSTIC: Final[str] = 'fin {fin}'
"""Name of a fin's status in ``/diagnostics``, after ``<node name>: ``."""


def fin_diagnostics(node_name: str, fin_records: Sequence[StatusRecord]) -> list[StatusRecord]:
    """The per-fin statuses of ``/rudder_fault`` renamed for ``/diagnostics`` (``<node>: fin top`` ...)."""
    return [dataclasses.replace(r, name=f'{node_name}: ' + FIN_DIAGNOSTIC.format(fin=r.name[len(FIN_PREFIX):]))
            for r in fin_records]


def diagnostic_status(record: StatusRecord) -> Any:
    """``diagnostic_msgs/msg/DiagnosticStatus`` of a record."""
    from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

    return DiagnosticStatus(level=bytes([record.level]), name=record.name, message=record.message,
                            hardware_id=record.hardware_id,
                            values=[KeyValue(key=k, value=v) for k, v in record.values])


def diagnostic_array(records: Iterable[StatusRecord], stamp: Any) -> Any:
    """``diagnostic_msgs/msg/DiagnosticArray`` of records, header stamp ``stamp`` (a Time msg)."""
    from diagnostic_msgs.msg import DiagnosticArray

    msg = DiagnosticArray(status=[diagnostic_status(r) for r in records])
    msg.header.stamp = stamp
    return msg


# --- reading it back ------------------------------------------------------------------

@dataclass(frozen=True, slots=True)
class FaultReport:
    """The overall status of one ``/rudder_fault`` message, read back (what ``echo`` prints)."""

    stamp_s: float
    level: int
    message: str
    values: dict[str, str]

    @property
    def level_name(self) -> str:
        return LEVEL_NAMES.get(self.level, str(self.level))

    def key(self) -> tuple[str, ...]:
        """What identifies a change worth a line: state, fault type, fin, direction, stale inputs."""
        v = self.values
        return (v.get('state', ''), v.get('fault_type', ''), v.get('fin', ''), v.get('direction', ''),
                v.get('stale_inputs', ''))

    def to_dict(self) -> dict[str, Any]:
        return {'stamp_s': self.stamp_s, 'level': self.level_name, 'message': self.message, **self.values}


def read_fault_array(msg: Any) -> FaultReport | None:
    """The overall status of a ``/rudder_fault`` DiagnosticArray, or None if it has none."""
    for status in msg.status:
        if status.name == OVERALL_NAME:
            level = status.level
            level = level[0] if isinstance(level, (bytes, bytearray)) and level else int(level or 0)
            stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
            return FaultReport(stamp, level, status.message, {kv.key: kv.value for kv in status.values})
    return None


def status_values(pairs: Sequence[tuple[str, Any]]) -> tuple[tuple[str, str], ...]:
    """Key / value pairs with every value turned into a string (floats with 6 significant digits)."""
    return tuple((k, _num(v) if isinstance(v, float) else str(v)) for k, v in pairs)
