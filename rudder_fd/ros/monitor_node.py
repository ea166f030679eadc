"""The ROS 2 monitor node: five input topics in, ``/rudder_fault`` and ``/diagnostics`` out.

A thin shell around :class:`rudder_fd.chain.monitor.Monitor` (the same streaming core as
``rudder-fd analyze``): each subscription takes its messages as raw CDR bytes (no Python
message is built) and a validating adapter of :mod:`msg_adapters.validate` turns them into
samples with the decoders ``analyze`` uses for bags (bad messages dropped and counted, one
warning per input per 10 s), then steps the monitor; a flood of bad messages therefore costs
a few microseconds each and starves neither the valid inputs nor the timer. Every
``/diagnostics`` period reports each input's message rate and drops, and names an input
whose messages are mostly refused as misbehaving (WARN). Every monitor tick publishes the
residual, threshold and prediction topics, and a change of the diagnosis publishes ``/rudder_fault`` at once. A wall-clock
timer publishes ``/rudder_fault`` and ``/diagnostics`` at ``publish_rate_hz`` and marks the
diagnosis STALE when no input arrived for ``silence_timeout_s`` (a stopped bag, a dead
driver), since then no sample stamps advance the monitor's own clock.

Topics (names relative to the node's namespace where not absolute):

- ``/rudder_fault`` (diagnostic_msgs/DiagnosticArray, reliable, transient local, depth 10):
  the layout of :mod:`rudder_fd.ros.status`;
- ``/diagnostics`` (diagnostic_msgs/DiagnosticArray): one status named
  ``<node name>: Rudder fault monitor`` with the overall verdict, the input counters and the
  node's processing latency, as diagnostic_updater publishes it, and (``diagnostics_fins``)
  one per fin, ``<node name>: fin top`` ..., for diagnostic_aggregator
  (``config/diagnostic_analyzers.yaml`` groups them);
- ``~/residual``, ``~/threshold``, ``~/prediction`` (geometry_msgs/Vector3Stamped, frame
  ``base_link_frd``): x roll (rad), y pitch (rad), z yaw rate (rad/s), in the SNAME / FRD
  sense of the core (pitch nose up +, yaw rate to starboard +).
"""
from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Mapping
from typing import Any

import numpy as np
import rclpy
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Vector3Stamped
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from msg_adapters.validate import InputAdapter, TimeBase
from rudder_fd.chain.monitor import Diagnosis, Monitor, Status, TickRecord
from rudder_fd.chain.reorder import ReorderBuffer
from rudder_fd.ros import status as st
from rudder_fd.params import (
    DIAGNOSTICS_TOPIC,
    FAULT_TOPIC,
    NODE_NAME,
    ROS_BUILTIN,
    SPEC_BY_NAME,
    SPECS,
    NodeSettings,
    ParamError,
    ParamSpec,
    input_options,
    monitor_config,
    settings_from,
)

FAULT_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""/rudder_fault: reliable, and transient local so a late subscriber gets the current verdict."""

_LATENCY_WINDOW = 20000
DROP_LOG_PERIOD_S = 10.0
"""At most one warning per input per this many seconds (wall) about its dropped messages."""
MISBEHAVING_SHARE = 0.5
MISBEHAVING_MIN_DROPS = 10
"""An input is misbehaving when, over one /diagnostics period, more than this share of its
messages and at least this many were dropped."""


def _descriptor(spec: ParamSpec) -> ParameterDescriptor:
    d = ParameterDescriptor(description=spec.description, read_only=spec.read_only)
    if spec.choices:
        d.additional_constraints = 'one of: ' + ', '.join(spec.choices)
    if spec.low is not None and isinstance(spec.default, float):
        d.floating_point_range = [FloatingPointRange(from_value=float(spec.low), to_value=float(spec.high),
                                                     step=0.0)]
    elif spec.low is not None and isinstance(spec.default, int) and not isinstance(spec.default, bool):
        d.integer_range = [IntegerRange(from_value=int(spec.low), to_value=int(spec.high), step=1)]
    return d


def _plain(value: Any) -> Any:
    """A parameter value as plain Python (rclpy gives array.array for number arrays)."""
    if isinstance(value, (list, tuple)) or type(value).__name__ == 'array':
        return list(value)
    return value


class MonitorNode(Node):
    """The monitor node. Raises RudderFdError (ParamError, ModelError) at construction on bad setup.

    Parameters
    ----------
    overrides : parameter values applied over ``--ros-args`` (from ``--params-file`` / options)
    node_name : node name (``--ros-args -r __node:=...`` renames it too)
    """

    def __init__(self, overrides: Mapping[str, Any] | None = None, *, node_name: str = NODE_NAME) -> None:
        super().__init__(node_name, parameter_overrides=[Parameter(k, value=v) for k, v in (overrides or {}).items()])
        self.add_on_set_parameters_callback(self._on_set_parameters)
        for spec in SPECS:
            self.declare_parameter(spec.name, spec.default, _descriptor(spec))
        unknown = sorted(name for name in getattr(self, '_parameter_overrides', {})
                         if name not in SPEC_BY_NAME and name not in ROS_BUILTIN
                         and not name.startswith('qos_overrides.'))
        if unknown:
            raise ParamError(f'unknown parameter(s) {", ".join(unknown)} for node {self.get_name()!r}; '
                             f'known: {", ".join(s.name for s in SPECS)}')
        self.settings: NodeSettings = settings_from(
            {s.name: _plain(self.get_parameter(s.name).value) for s in SPECS})
        self._build()

    # -- set-up ------------------------------------------------------------------------------
    def _build(self) -> None:
        from rudder_fd.analysis import load_monitor_model

        s = self.settings
        model_path = s['model'] or None
        model, vehicle = load_monitor_model(model_path)
        self.model_name = getattr(model, 'path', None)
        self.inputs = inputs = input_options(s)
        if 'current' in inputs.inputs and 'current' not in model.metadata.get('inputs', inputs.inputs):
            raise ParamError(f'model {self.model_name}: trained without fin currents; set current_topic: ""')
        config = monitor_config(s)
        self.monitor = Monitor(model, vehicle, config, on_tick=self._on_tick)
        _warm_up(model)
        self.reorder = ReorderBuffer(s['reorder_window_s'])
        self.time_base = TimeBase()
        self.adapters: dict[str, InputAdapter] = inputs.adapters(self.time_base)
        ns, name = self.get_namespace(), self.get_name()
        self._topic_names = {kind: inputs.topic(kind, ns, name) for kind in inputs.inputs}
        self.topics = {kind: (self._topic_names[kind], inputs.msg_type(kind)) for kind in inputs.inputs}
        input_qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=s['qos_depth'],
                               reliability=ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE)
        self._subs = []
        for kind, adapter in self.adapters.items():
            topic, msg_type = self.topics[kind]
            cls = _message_class(msg_type)
            self._subs.append(self.create_subscription(
                cls, topic, lambda raw, a=adapter: self._on_input(a, raw), input_qos, raw=True))
        self._fault_pub = self.create_publisher(DiagnosticArray, FAULT_TOPIC, FAULT_QOS)
        self._diag_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, 10)
        self._signal_pubs = tuple(self.create_publisher(Vector3Stamped, f'~/{name}', 10)
                                  for name in ('residual', 'threshold', 'prediction'))
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._last_arrival = dict.fromkeys(self.adapters, -math.inf)   # steady s, per input
        self._published_key: tuple | None = None
        self._verdict_seq = 0              # verdict changes published (verdict_seq on /rudder_fault)
        self._internal_errors = 0
        self._internal_errors_mark = 0
        self._last_internal_error = ''
        self._next_error_log = -math.inf
        self._diag_override: Diagnosis | None = None
        self._latency_ms: deque[float] = deque(maxlen=_LATENCY_WINDOW)
        self._next_drop_log = dict.fromkeys(self.adapters, -math.inf)
        self._rate_mark = (time.monotonic(), {k: (0, 0) for k in self.adapters})   # (received, dropped)
        self._timer = None
        self._make_timer()
        off = '; checks off: ' + '; '.join(self.monitor.checks_off) if self.monitor.checks_off else ''
        self.get_logger().info(
            f'monitoring {vehicle.name} with {self.model_name} ({s["detector"]}); inputs '
            + ', '.join(f'{k} {t}' for k, (t, _) in self.topics.items())
            + f'; verdicts on {self._fault_pub.topic_name}{off}')

    def _make_timer(self) -> None:
        if self._timer is not None:
            self.destroy_timer(self._timer)
        self._timer = self.create_timer(1.0 / self.settings['publish_rate_hz'], self._on_timer,
                                        clock=self._steady)

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        """Check choices and types of every set (ranges are rclpy's); apply run-time ones."""
        values = {}
        for p in params:
            spec = SPEC_BY_NAME.get(p.name)
            if spec is None:
                continue
            try:
                values[p.name] = spec.check(_plain(p.value))
            except ValueError as exc:
                return SetParametersResult(successful=False, reason=str(exc))
        if hasattr(self, 'settings') and values:
            merged = dict(self.settings.values)
            merged.update(values)
            self.settings = NodeSettings(merged)
            if 'publish_rate_hz' in values:
                self._make_timer()
        return SetParametersResult(successful=True)

    # -- inputs ------------------------------------------------------------------------------
    def _on_input(self, adapter: InputAdapter, raw: bytes) -> None:
        t0 = time.perf_counter()
        sample = adapter.convert_raw(raw, self.get_clock().now().nanoseconds)
        if sample is None:
            # rclpy's throttle_duration_sec costs ~0.35 ms a call: a flood would starve the node
            now = time.monotonic()
            if now >= self._next_drop_log[adapter.kind]:
                self._next_drop_log[adapter.kind] = now + DROP_LOG_PERIOD_S
                self.get_logger().warning(f'dropped a {adapter.kind} message: {adapter.last_error}')
            return
        self._last_arrival[adapter.kind] = time.monotonic()
        self._diag_override = None
        self._step(self.reorder.push(sample), t0)

    def _step(self, samples: list, t0: float) -> None:
        monitor = self.monitor
        ticks = monitor.ticks
        for sample in samples:
            try:
                diag = monitor.step(sample)
            except Exception as exc:  # noqa: BLE001 -- a bug in the chain must not blind the vehicle
                self._internal_error(exc)
                continue
            if monitor.ticks != ticks:
                self._maybe_publish_fault(diag)
        if monitor.ticks != ticks:
            self._latency_ms.append((time.perf_counter() - t0) * 1e3)

    def _internal_error(self, exc: Exception) -> None:
        """Count and log (once per DROP_LOG_PERIOD_S) an exception of the monitor; restart its windows."""
        self._internal_errors += 1
        self._last_internal_error = f'{type(exc).__name__}: {" ".join(str(exc).split())}'[:300]
        now = time.monotonic()
        if now >= self._next_error_log:
            self._next_error_log = now + DROP_LOG_PERIOD_S
            self.get_logger().error(f'internal error in the monitor, windows restarted (a bug: please report '
                                    f'it): {self._last_internal_error}')
        self.monitor.reset()

    def _on_tick(self, rec: TickRecord) -> None:
        if not self.settings['publish_signals'] or math.isnan(rec.residual[0]):
            return                  # a tick without residuals (stale inputs, windows restarting)
        stamp = self._stamp(rec.t)
        for pub, v in zip(self._signal_pubs, (rec.residual, rec.threshold, rec.predicted)):
            m = Vector3Stamped()
            m.header.stamp = stamp
            m.header.frame_id = 'base_link_frd'
            m.vector.x, m.vector.y, m.vector.z = float(v[1]), float(v[0]), float(v[3])
            pub.publish(m)

    # -- outputs -----------------------------------------------------------------------------
    def _stamp(self, t: float) -> Time:
        ns = self.time_base.stamp_ns_of(t) if self.time_base.origin_ns is not None else 0
        return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)

    def _stamp_s(self, t: float) -> float:
        origin = self.time_base.origin_ns
        return math.nan if origin is None else origin / 1e9 + t

    @property
    def diagnosis(self) -> Diagnosis:
        """The current verdict (the watchdog's STALE while every input is silent)."""
        return self._diag_override if self._diag_override is not None else self.monitor.diagnosis

    @staticmethod
    def _key(diag: Diagnosis) -> tuple:
        f = diag.fault
        return (diag.status, diag.stale, None if f is None else (f.type, f.fin, f.direction))

    def _maybe_publish_fault(self, diag: Diagnosis) -> None:
        key = self._key(diag)
        if key != self._published_key:
            self._publish_fault(diag)
            self._log_change(diag)

    def _publish_fault(self, diag: Diagnosis) -> None:
        if self._key(diag) != self._published_key:      # a change, whoever publishes it
            self._verdict_seq += 1
        records = st.fault_records(diag, hardware_id=self.settings['hardware_id'], stamp_of=self._stamp_s,
                                   topics=self._topic_names, sequence=self._verdict_seq)
        stamp = self._stamp(diag.t) if self.time_base.origin_ns is not None else self.get_clock().now().to_msg()
        self._fault_pub.publish(st.diagnostic_array(records, stamp))
        self._published_key = self._key(diag)

    def _log_change(self, diag: Diagnosis) -> None:
        text = st.describe(diag, self._topic_names)
        log = self.get_logger()
        if diag.status is Status.ERROR:
            log.error(text)
        elif diag.status in (Status.WARN, Status.STALE):
            log.warning(text)
        else:
            log.info(text)

    def _on_timer(self) -> None:
        now = time.monotonic()
        silence = self.settings['silence_timeout_s']
        silent = tuple(k for k in self.adapters if now - self._last_arrival[k] > silence)
        if len(silent) == len(self.adapters):
            if len(self.reorder):
                self._step(self.reorder.flush(), time.perf_counter())
            base = self.monitor.diagnosis
            nan4 = (math.nan,) * 4
            override = Diagnosis(base.t, Status.STALE, base.fault, silent, nan4, nan4, base.rechecking)
            if self._diag_override is None or self._key(override) != self._key(self._diag_override):
                self._diag_override = override
                self._maybe_publish_fault(override)
        self._publish_fault(self.diagnosis)
        self._publish_diagnostics()

    def _publish_diagnostics(self) -> None:
        diag = self.diagnosis
        records = st.fault_records(diag, hardware_id=self.settings['hardware_id'], stamp_of=self._stamp_s,
                                   topics=self._topic_names)
        overall = records[0]
        pairs: list[tuple[str, Any]] = list(overall.values)
        now = time.monotonic()
        mark_t, marks = self._rate_mark
        period = max(now - mark_t, 1e-3)
        misbehaving = []
        for kind, adapter in self.adapters.items():
            c = adapter.counters
            dropped = sum(c.dropped.values())
            received_d, dropped_d = c.received - marks[kind][0], dropped - marks[kind][1]
            marks[kind] = (c.received, dropped)
            if dropped_d >= MISBEHAVING_MIN_DROPS and dropped_d > MISBEHAVING_SHARE * received_d:
                misbehaving.append(f'{kind} ({self.topics[kind][0]}): {received_d / period:.0f} msg/s, '
                                   f'{100.0 * dropped_d / received_d:.0f} % refused')
            pairs += [(f'{kind}.topic', self.topics[kind][0]), (f'{kind}.received', c.received),
                      (f'{kind}.dropped', dropped), (f'{kind}.rate_hz', received_d / period),
                      (f'{kind}.drop_rate_hz', dropped_d / period)]
            pairs += [(f'{kind}.dropped.{reason}', n) for reason, n in sorted(c.dropped.items()) if n]
            if c.time_jumps:
                pairs.append((f'{kind}.time_jumps', c.time_jumps))
        self._rate_mark = (now, marks)
        counters = self.monitor.sync.counters
        pairs += [('misbehaving_inputs', ', '.join(m.split(' ', 1)[0] for m in misbehaving)),
                  ('checks_off', '; '.join(self.monitor.checks_off) or 'none'),
                  ('ticks', self.monitor.ticks), ('resets', counters.resets), ('verdict_seq', self._verdict_seq),
                  ('events', len(self.monitor.events)), ('model', str(self.model_name)),
                  ('detector', self.settings['detector'])]
        if self._latency_ms:
            lat = np.asarray(self._latency_ms)
            pairs += [('latency_ms_p50', float(np.percentile(lat, 50))),
                      ('latency_ms_p99', float(np.percentile(lat, 99))),
                      ('latency_ms_max', float(lat.max())), ('latency_samples', lat.size)]
        level, message = overall.level, overall.message
        if misbehaving:     # the node's own health: a driver sending mostly garbage
            level = max(level, st.WARN)
            message += '; misbehaving input ' + '; '.join(misbehaving)
        if self._internal_errors != self._internal_errors_mark:
            level = max(level, st.WARN)
            message += f'; internal error in the monitor: {self._last_internal_error}'
            self._internal_errors_mark = self._internal_errors
        pairs.append(('internal_errors', self._internal_errors))
        record = st.StatusRecord(f'{self.get_name()}: {st.DIAGNOSTIC_TASK}', level, message,
                                 self.settings['hardware_id'], st.status_values(pairs))
        statuses = [record]
        if self.settings['diagnostics_fins']:
            statuses += st.fin_diagnostics(self.get_name(), records[1:])
        self._diag_pub.publish(st.diagnostic_array(statuses, self.get_clock().now().to_msg()))


def _warm_up(model: Any) -> None:
    """Run the predictor on zeros: its first calls compile, allocate and (TorchScript's
    profiling executor) optimise, about 70 ms, better spent before the first message."""
    meta = model.metadata
    x = np.zeros((int(meta.get('window', 20)), len(meta.get('feature_names', ())) or 27))
    for _ in range(3):
        model.predict_window(x)
        model.sensitivity(x)


def _message_class(msg_type: str) -> type:
    """The rclpy message class of a type name like ``sensor_msgs/msg/Imu``."""
    import importlib

    package, _, name = msg_type.split('/')
    return getattr(importlib.import_module(f'{package}.msg'), name)


def run_node(overrides: Mapping[str, Any] | None = None, ros_args: list[str] | None = None) -> int:
    """Start rclpy, run the node until Ctrl-C / shutdown; return the exit code.

    Bad parameters or a bad model raise RudderFdError (printed as one line by the CLI) after
    rclpy is shut down again.
    """
    from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException, ParameterException
    from rclpy.executors import ExternalShutdownException
    from rclpy.experimental import EventsExecutor

    try:
        rclpy.init(args=['rudder-fd', *(ros_args or [])])
    except Exception as exc:  # noqa: BLE001 -- rcl's argument / parameter-file errors
        raise ParamError(f'bad ROS arguments: {" ".join(str(exc).split())}') from None
    node = None
    executor = None
    try:
        try:
            node = MonitorNode(overrides)
        except (InvalidParameterValueException, InvalidParameterTypeException, ParameterException) as exc:
            raise ParamError(' '.join(str(exc).split())) from None
        executor = EventsExecutor()
        executor.add_node(node)
        # EventsExecutor.spin() does not return when a signal shuts the context down (Jazzy);
        # spinning in slices does, and costs nothing measurable.
        while rclpy.ok():
            try:
                executor.spin_once(timeout_sec=0.5)
            except Exception:  # noqa: BLE001 -- rcl's RCLError from a callback
                if rclpy.ok():
                    raise
                break       # a timer callback ran as a signal shut the context down: publishing failed, a clean stop
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if executor is not None:
            executor.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


def main(args: list[str] | None = None) -> int:
    """``ros2 run rudder_fd monitor [--params-file F] [--ros-args ...]``: the CLI's ``monitor``."""
    import sys

    from rudder_fd.cli import main as cli_main

    argv = list(sys.argv[1:] if args is None else args)
    return cli_main(['monitor', *argv])


__all__ = ['MonitorNode', 'main', 'run_node']
