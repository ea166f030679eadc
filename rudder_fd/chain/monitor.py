"""The streaming monitor: samples in, a diagnosis out, one tick at a time, no rclpy.

``Monitor.step(sample) -> Diagnosis`` composes the stages of the design notes:

* :class:`~rudder_fd.chain.synchronizer.Synchronizer` -- latest-value hold onto the monitor rate;
* :class:`~rudder_fd.chain.features.FeatureFrontEnd` -- causal SVD denoising and regressors;
* :class:`~rudder_fd.chain.residuals.ResidualEngine` -- predictor, residuals, adaptive threshold;
* :class:`DeflectionAlarm` -- CUSUM and its slow shift companion (or the paper's persistence
  rule) on residual / threshold;
* :class:`~rudder_fd.chain.isolation.Isolator` -- fin and direction;
* :class:`~rudder_fd.chain.detectors.CurrentFaultDetector` -- jam and blade off;
* :class:`~rudder_fd.chain.diagnosis.DiagnosisLatch` -- the latched verdict.

The ROS node and the offline analyzer both drive this object sample by sample, so a bag
replayed through the node and the same bag analyzed offline give the same diagnoses.
Nothing here reads a wall clock. What the monitor knows of the vehicle is the detection
vehicle file and what training fitted and stored in the model (threshold, CUSUM levels,
current model, the autopilot's allocation).
"""
from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from enum import Enum
from typing import Any

import numpy as np

from rudder_fd.chain.allocation import Allocation
from rudder_fd.chain.current import CurrentFaultDetector
from rudder_fd.chain.current_model import CurrentLoadModel
from rudder_fd.chain.detectors import CusumDetector, PersistenceDetector, ShiftDetector
from rudder_fd.chain.diagnosis import ACTION, LEVEL_OF, SEVERITY, DiagnosisLatch, FaultEvent, FaultLevel, FaultType
from rudder_fd.chain.features import FeatureFrontEnd
from rudder_fd.chain.isolation import I_ROLL, I_YAW_RATE, IsolationConfig, Isolator, OffsetHold
from rudder_fd.chain.residuals import Predictor, ResidualEngine
from rudder_fd.chain.resolution import (BladeLoadEvidence, ResidualEvidence, TypeResolver, UnloadedLevelEvidence,
                                      degrees4)
from rudder_fd.chain.synchronizer import Frame, Synchronizer
from rudder_fd.chain.threshold import CHANNELS, ThresholdCalibration
from rudder_fd.errors import ModelError
from rudder_fd.fins import FINS, direction_of
from rudder_fd.samples import Sample
from rudder_fd.vehicle import DetectionVehicle

DEFLECTION_CHANNELS = (I_ROLL, I_YAW_RATE)
"""Channels whose alarm starts isolation. Not yaw acceleration: too noisy on its own. Not pitch:
in a long climb or dive the vehicle flies its pitch limit with trimmed fins and a body-frame
state (u, w, q) like level flight's, so the moment equations' regressors do not say which
pitch it holds and the prediction falls back towards level flight's (development set, a 40 s
climb at 19 deg: predicted -1.6 deg, 4 thresholds off for 25 s). Every fin has a roll arm, so
roll and yaw rate see every single-fin fault; the pitch residual and threshold are still
computed and published. Set on the development set: without the pitch alarm the roll-held
Sailfish-210 went from 61 to 64 of its 87 judged fault runs correct (one 5 deg deflection only the pitch
alarm had found is lost, four others gained; the other variants unchanged), its healthy false
alarms from 3 to 1 in 10 h, and from 5 to 1 in 4 h of extra dev_transit missions (roll-held
Remus 100: 4 to 0)."""
SHIFT_CHANNELS = (I_ROLL,)
"""Channels the slow shift detector alarms on. Roll only: every single-fin offset rolls the
vehicle, and where the autopilot holds roll a small offset leaves just a weak lasting roll
shift; on pitch and yaw the mean residual drifts as far as that in long healthy manoeuvres
(development set: 18 such 20 s episodes of yaw rate in one healthy hour)."""
_NAN4 = np.full(4, np.nan)
_NAN4.flags.writeable = False

__all__ = ['CHANNELS', 'DetectorKind', 'Diagnosis', 'DeflectionAlarm', 'Monitor', 'MonitorConfig', 'Predictor',
           'ResidualEngine', 'Status', 'TickRecord']


class DetectorKind(str, Enum):
    """Which rule turns residuals into a deflection alarm."""

    CUSUM = 'cusum'              # ours: two-sided CUSUM on residual / threshold
    PERSISTENCE = 'persistence'  # the paper's: outside the band for most of a 5 s window


class Status(str, Enum):
    """Overall state of a diagnosis (maps to diagnostic_msgs levels in the node)."""

    OK = 'OK'
    WARN = 'WARN'
    ERROR = 'ERROR'
    STALE = 'STALE'
    WARMUP = 'WARMUP'


@dataclass(frozen=True)
class MonitorConfig:
    """Monitor settings; defaults are the evaluated ones (see README).

    rate_hz : monitor rate (Hz)
    detector : deflection rule
    cusum_drift, cusum_h : CUSUM allowance and alarm level; None: the model's calibrated ones
    shift_detector : with the CUSUM, also alarm on a weak lasting shift (the mean residual over
        the model's shift window beyond its calibrated level); off for models without one
    persistence_window_s, persistence_fraction : the paper's rule
    yaw_rate_window_s : the T of Eq. 21 (s)
    sensitivity_period_s : how often the threshold's sensor term is recomputed (s)
    isolation : the isolator's constants
    jam_hold_s, blade_off_hold_s : how long the current evidence must hold (s)
    clear_s : a latched fault clears after this long without evidence (s)
    timeouts_s : per-input staleness timeouts (s), over the synchronizer's defaults
    inputs : the inputs the vehicle has (``current`` left out: no fin current sensors)
    """

    rate_hz: float = 10.0
    detector: DetectorKind = DetectorKind.CUSUM
    cusum_drift: float = 0.5
    cusum_h: float | None = None
    shift_detector: bool = True
    persistence_window_s: float = 5.0
    persistence_fraction: float = 0.8
    yaw_rate_window_s: float = 2.0
    sensitivity_period_s: float = 5.0
    isolation: IsolationConfig = IsolationConfig()
    jam_hold_s: float = 1.0
    blade_off_hold_s: float = 1.5
    clear_s: float = 30.0
    timeouts_s: tuple[tuple[str, float], ...] = ()
    inputs: tuple[str, ...] = ('ahrs', 'dvl', 'propeller', 'command', 'current')

    def __post_init__(self) -> None:
        object.__setattr__(self, 'detector', DetectorKind(self.detector))
        for name in ('rate_hz', 'yaw_rate_window_s', 'sensitivity_period_s', 'jam_hold_s', 'blade_off_hold_s',
                     'persistence_window_s', 'clear_s'):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f'MonitorConfig.{name} must be a finite number > 0, got {value!r}')
        if not isinstance(self.isolation, IsolationConfig):
            raise ValueError(f'MonitorConfig.isolation must be an IsolationConfig, got {self.isolation!r}')
        required = {'ahrs', 'dvl', 'propeller', 'command'}
        if not required <= set(self.inputs) or not set(self.inputs) <= required | {'current'}:
            raise ValueError(f'MonitorConfig.inputs must be ahrs, dvl, propeller, command and optionally '
                             f'current, got {self.inputs!r}')

    @property
    def has_current(self) -> bool:
        """True when the vehicle has fin current sensors."""
        return 'current' in self.inputs


@dataclass(frozen=True, slots=True)
class Diagnosis:
    """The monitor's verdict at time ``t``.

    status : OK, WARN (deflection / damage), ERROR (blade off, jam), STALE, WARMUP
    fault : the latched fault, or None
    stale : the inputs that are silent past their timeout
    residual, threshold : (4,) in CHANNELS order (NaN before the first prediction)
    rechecking : True while the fault was latched before a restart of time (a looped bag, a
        restarted simulator) and no fresh evidence has confirmed or cleared it yet
    """

    t: float
    status: Status
    fault: FaultEvent | None
    stale: tuple[str, ...]
    residual: tuple[float, float, float, float]
    threshold: tuple[float, float, float, float]
    rechecking: bool = False

    @property
    def level(self) -> FaultLevel:
        return self.fault.level if self.fault is not None else FaultLevel.NORMAL

    @property
    def action(self) -> str:
        return ACTION[self.level]


@dataclass(frozen=True, slots=True)
class TickRecord:
    """Everything one tick computed, for reports, figures and the node's topics."""

    t: float
    measured: np.ndarray     # (4,)
    predicted: np.ndarray    # (4,)
    residual: np.ndarray     # (4,)
    threshold: np.ndarray    # (4,)
    alarm: tuple[bool, bool, bool, bool]
    diagnosis: Diagnosis


class DeflectionAlarm:
    """Residual / threshold in, one alarm flag per channel out: CUSUM per channel (with the slow
    :class:`~rudder_fd.chain.detectors.ShiftDetector` beside it) or persistence.

    Parameters
    ----------
    config : the monitor settings (detector kind, CUSUM drift and level, persistence rule)
    calibration : the model's CUSUM calibration (``metadata['cusum']``, its shift level under
        ``'shift'``), needed for CUSUM unless ``config.cusum_h`` is given

    Attributes
    ----------
    prompt : after :meth:`update`, the CUSUM (or persistence rule) alarms on a deflection channel
    shift_ticks : after :meth:`update`, for how many ticks on end the shift detector has
        alarmed (on :data:`SHIFT_CHANNELS`; 0: it does not now)
    shift_window_s : the shift detector's window (s), or None without one
    """

    def __init__(self, config: MonitorConfig, calibration: dict[str, Any] | None) -> None:
        self._shift: ShiftDetector | None = None
        self.shift_window_s: float | None = None
        self.shift_ticks = 0
        self.prompt = False
        self._runs = [(0, 0)] * 4
        self._sides = (0,) * 4
        self._rate_hz = float(config.rate_hz)
        if config.detector is DetectorKind.CUSUM:
            if config.cusum_h is None and not calibration:
                raise ModelError("the model has no CUSUM calibration ('cusum' in its metadata): retrain it "
                                 "with 'rudder-fd train' or choose the persistence detector")
            cal = calibration or {}
            h = config.cusum_h if config.cusum_h is not None else cal['h']
            self.h = tuple(float(v) for v in np.broadcast_to(np.asarray(h, dtype=float), (4,)))
            drift = float(cal.get('drift', config.cusum_drift))
            clip = float(cal.get('z_clip', 4.0))
            self._cusum: list[CusumDetector] | None = [CusumDetector(1, drift, hc, clip) for hc in self.h]
            self._persist: PersistenceDetector | None = None
            shift = cal.get('shift') or {}
            if config.shift_detector and shift.get('level') is not None:
                self._shift, self.shift_window_s = _shift_detector(shift, config.rate_hz, clip)
        else:
            self._cusum = None
            self._persist = PersistenceDetector(config.rate_hz, config.persistence_window_s,
                                                config.persistence_fraction, channels=4)

    def reset(self) -> None:
        for det in self._cusum or ():
            det.reset()
        if self._shift is not None:
            self._shift.reset()
        if self._persist is not None:
            self._persist.reset()
        self.shift_ticks = 0
        self.prompt = False
        self._runs = [(0, 0)] * 4
        self._sides = (0,) * 4

    def update(self, z: np.ndarray) -> tuple[bool, bool, bool, bool]:
        """One tick of ``residual / threshold`` (4,) -> alarm per channel."""
        if self._cusum is None:
            fast = tuple(bool(a) for a in self._persist.update(np.abs(z) > 1.0))
        else:
            outs = [det.update((zc,))[0] for det, zc in zip(self._cusum, z)]
            fast = tuple(bool(o.alarm) for o in outs)
            for i, det in enumerate(self._cusum):         # ticks since each statistic left zero
                self._runs[i] = (self._runs[i][0] + 1 if det.g_pos[0] > 0 else 0,
                                 self._runs[i][1] + 1 if det.g_neg[0] > 0 else 0)
            self._sides = tuple(o.sign for o in outs)     # 0: no alarm on that channel
        self.prompt = any(fast[i] for i in DEFLECTION_CHANNELS)
        if self._shift is None:
            return fast
        shifted = self._shift.update([z[i] for i in SHIFT_CHANNELS])
        self.shift_ticks = self.shift_ticks + 1 if any(out.alarm for out in shifted) else 0
        out = list(fast)
        for i, s in zip(SHIFT_CHANNELS, shifted):
            out[i] = out[i] or s.alarm
        return tuple(out)

    def change_s(self) -> float | None:
        """How long ago (s) the CUSUM puts the start of the change it alarms on, or None where it
        does not alarm (or the persistence rule runs): Page's estimate, the last tick the alarming
        statistic stood at zero, the earliest of the alarming deflection channels'. A small
        fault's residual can take seconds to build a CUSUM alarm, while the autopilot's
        compensation, the isolator's evidence, builds from the start."""
        if self._cusum is None or not self.prompt:
            return None
        runs = [self._runs[i][0 if self._sides[i] > 0 else 1] for i in DEFLECTION_CHANNELS if self._sides[i]]
        return max(runs) / self._rate_hz if runs else None

    def fault_window_s(self) -> float | None:
        """How far back the fault may have begun where only the shift detector alarms (s): its
        window before its alarm began. None where it does not, or the CUSUM alarms too (its
        alarm is prompt: the decision it started keeps its own baseline)."""
        if self.prompt or not self.shift_ticks or self.shift_window_s is None:
            return None
        return self.shift_window_s + self.shift_ticks / self._rate_hz


def _shift_detector(shift: dict[str, Any], rate_hz: float, z_clip: float) -> tuple[ShiftDetector, float]:
    """The shift detector of a model's ``cusum.shift`` calibration (its window in s), on
    :data:`SHIFT_CHANNELS` only; ModelError, in one line, for a malformed one."""
    bad = ModelError("the model's shift calibration ('cusum.shift' in its metadata) is malformed: "
                     "retrain it with 'rudder-fd train', or set shift_detector: false")
    try:
        window_s = float(shift['window_s'])
        level = [float(v) for v in shift['level']]
    except (KeyError, TypeError, ValueError):
        raise bad from None
    if not (math.isfinite(window_s) and window_s > 0) or len(level) != len(CHANNELS) or not all(v > 0 for v in level):
        raise bad
    return ShiftDetector(max(1, round(window_s * rate_hz)), [level[i] for i in SHIFT_CHANNELS], z_clip), window_s


def model_allocation(metadata: dict[str, Any]) -> Allocation:
    """The autopilot allocation a model was trained with; ModelError for a model without one."""
    data = metadata.get('allocation')
    if not data:
        raise ModelError("the model has no fitted allocation ('allocation' in its metadata): it was made by an "
                         "older rudder_fd; retrain it with 'rudder-fd train'")
    return Allocation.from_dict(data)


class Monitor:
    """The whole detection chain for one vehicle and one model.

    Parameters
    ----------
    model : the loaded predictor; its metadata holds the threshold and CUSUM calibration, the
        current load model, the fitted allocation, the window and the feature names
    vehicle : the detection vehicle the model was trained with (stored in the model)
    config : detector settings
    on_tick : called with every :class:`TickRecord` (reports, figures, node topics)
    """

    def __init__(self, model: Predictor, vehicle: DetectionVehicle, config: MonitorConfig | None = None,
                 on_tick: Callable[[TickRecord], None] | None = None) -> None:
        self.config = cfg = config if config is not None else MonitorConfig()
        meta = model.metadata
        self.model = model
        self.vehicle = vehicle
        self.on_tick = on_tick
        self.sync = Synchronizer(cfg.rate_hz, dict(cfg.timeouts_s) or None, inputs=cfg.inputs)
        transform = meta.get('command_transform')
        self.front = FeatureFrontEnd(cfg.rate_hz, vehicle.sensors, denoise=meta.get('denoise', True),
                                     fin_geometry=vehicle.fins.geometry(),
                                     command_transform=None if transform is None else np.asarray(transform))
        calib = meta.get('threshold')
        if not calib:
            raise ModelError("the model has no threshold calibration ('threshold' in its metadata)")
        self.calibration = ThresholdCalibration.from_dict(calib)
        self._mean = np.asarray(self.calibration.mean)
        self.engine = ResidualEngine(model, self.calibration, cfg.rate_hz, int(meta['window']),
                                     cfg.yaw_rate_window_s, cfg.sensitivity_period_s, self.front.kappa_out)
        self.alarm = DeflectionAlarm(cfg, meta.get('cusum'))
        self.allocation = model_allocation(meta)
        self.isolator = Isolator(vehicle, self.allocation, cfg.rate_hz, cfg.isolation)
        load = meta.get('current_model')
        load_model = CurrentLoadModel.from_dict(load) if load else None
        self._current = CurrentFaultDetector(
            cfg.rate_hz, stall_a=vehicle.stall_current_a, fin_max_deg=vehicle.fins.max_deg, jam_hold_s=cfg.jam_hold_s,
            blade_off_hold_s=cfg.blade_off_hold_s,
            load_model=load_model,
            partners=self.allocation.partners()) if cfg.has_current else None
        self.resolver = TypeResolver(cfg.rate_hz, has_current=cfg.has_current,
                                     offset_follows_motion=not self.allocation.active[0] and vehicle.has_lift,
                                     leverage=self.allocation.leverage())
        self.latch = DiagnosisLatch(clear_s=cfg.clear_s)
        self._hold = OffsetHold(cfg.isolation, self.isolator.withdraw)
        self._blade = BladeLoadEvidence(cfg.rate_hz)
        self._unloaded = (UnloadedLevelEvidence(cfg.rate_hz, min(load_model.idle_a), load_model.noise_a)
                          if self._current is not None and load_model is not None else None)
        # the same test for a latched verdict still open after its alarm dropped
        self._unloaded_open = (UnloadedLevelEvidence(cfg.rate_hz, min(load_model.idle_a), load_model.noise_a)
                               if self._unloaded is not None else None)
        # (t, fin currents) of the last window of ticks: the currents since a change the alarm dates
        self._currents: deque[tuple[float, tuple[float, ...]]] = deque(
            maxlen=self._unloaded.ticks if self._unloaded is not None else 1)
        # ((fin, onset), offset (deg)): where the current rules' unresolved finding put a stuck blade
        self._stuck: tuple[tuple[str, float], float] | None = None
        # [(fin, onset), its roll-residual test, the test's verdict]: the same finding's type by motion
        self._stuck_residual: list[Any] | None = None
        nan4 = (math.nan,) * 4
        self.diagnosis = Diagnosis(0.0, Status.WARMUP, None, (), nan4, nan4)
        self.ticks = 0
        self.skipped_ticks = 0

    @property
    def events(self) -> list[FaultEvent]:
        """Every distinct fault latched so far."""
        return self.latch.events

    @property
    def checks_off(self) -> tuple[str, ...]:
        """Checks this monitor cannot run with its inputs or model (for reports and /diagnostics)."""
        off = []
        if not self.config.has_current:
            off.append('jam and blade off from the fin currents (no current sensors)')
        if (self.config.detector is DetectorKind.CUSUM and self.config.shift_detector
                and self.alarm.shift_window_s is None):
            off.append('the slow roll-shift detector (the model has no shift level: retrain it)')
        return tuple(off)

    def reset(self) -> None:
        """Clear every window (a restart of time: a bag looped, a gap past ``max_gap_s``)."""
        self._suspend()
        self.isolator.reset()
        self.resolver.reset()
        self._hold.clear()
        self._reset_blade_evidence()
        self._currents.clear()
        if self._unloaded_open is not None:
            self._unloaded_open.reset()

    def _suspend(self) -> None:
        """An input went stale: the residual stages restart (their windows need unbroken series),
        the evidence about the fins stays: the isolator's command history (a fault's trim before
        it), an open verdict's type evidence, the current rules. A DVL dropout of a few seconds
        (several an hour in the simulator's sensor model) must not erase a fault's evidence."""
        self.front.reset()
        self.engine.reset()
        self.alarm.reset()
        self.isolator.suspend()

    def step(self, sample: Sample) -> Diagnosis:
        """Take one sample; run every monitor tick it completes; return the current diagnosis.

        When the sample restarts the synchronizer's series (the clock jumped back, or a gap
        longer than its ``max_gap_s``), the windows restart at once: the verdict is WARMUP, or
        the latched fault marked ``rechecking`` (a reset alone never clears a fault).
        """
        counters = self.sync.counters
        resets = counters.resets
        frames = self.sync.push(sample)
        if counters.resets != resets:
            nan4 = (math.nan,) * 4
            fault = self.latch.latched
            status = Status.WARMUP if fault is None else _status_of(fault)
            self.diagnosis = Diagnosis(float(sample.t), status, fault, (), nan4, nan4, fault is not None)
        for frame in frames:
            self._tick(frame)
        return self.diagnosis

    # -- one tick -----------------------------------------------------------------------
    def _tick(self, frame: Frame) -> None:
        self.ticks += 1
        if frame.first_after_reset:
            self.reset()
            if self.ticks > 1:          # the clock jumped (a looped bag): a new time base
                self.latch.restart()
                if self._current is not None:
                    self._current.reset()
                self._stuck = None      # with the current rules' findings it belongs to
                self._stuck_residual = None
        if frame.stale:
            if self.diagnosis.status is not Status.STALE:
                self._suspend()
            fault = self.latch.update(frame.t, None, judged=False)
            self._no_verdict(self._publish(frame.t, Status.STALE, fault, frame.stale, None))
            return
        tf = self.front.push(frame)
        if tf is None:                          # the front end's first frame after a restart
            self.skipped_ticks += 1
            fault = self.latch.update(frame.t, None, judged=False)
            status = Status.WARMUP if fault is None else _status_of(fault)
            self._no_verdict(self._publish(frame.t, status, fault, (), None))
            return
        measured, predicted, residual, threshold = self.engine.push(tf)
        warm = self.front.warm and self.engine.ready
        centred = residual - self._mean
        roll = float(centred[I_ROLL]) if warm else None
        current_event = self._current_event(frame.t, tf, roll) if self._current is not None else None
        alarm = (False,) * 4
        deflection: FaultEvent | None = None
        if warm:
            z = centred / threshold
            self.isolator.observe(z, roll, tf.speed, tf.commands, float(tf.y[1]), tf.flow)
            self.resolver.observe(degrees4(tf.commands), degrees4(tf.flow), roll)
            alarm = self.alarm.update(z)
            if any(alarm[i] for i in DEFLECTION_CHANNELS):
                change_s = self.alarm.change_s()
                found = self.isolator.isolate(self.alarm.fault_window_s(), change_s)
                if (found is not None and found.attack_range_deg is not None
                        and not self.resolver.beyond_lost_blade(found.fin, found.offset_deg, found.attack_range_deg)):
                    # decided while the commands still move: only an offset no lost blade at the
                    # fin's angles of attack could show is named now, the rest once they hold still
                    self.isolator.withdraw()
                    found = None
                latched = self.latch.latched
                if found is not None and not self._hold.admit(frame.t, found, None if latched is None else latched.fin):
                    found = None
                if found is not None:
                    deflection = self._typed(frame.t, found, tf, change_s)
            else:
                self._hold.clear()
                self.isolator.release()
                self.resolver.release()
                self._reset_blade_evidence()
                deflection = self._blade_seen_since(frame.t, tf)
        if self._unloaded is not None:
            self._currents.append((frame.t, tuple(float(c) for c in tf.currents)))
        event = current_event
        if event is None or (not event.resolved and deflection is not None and deflection.fin == event.fin):
            event = deflection        # the isolator's verdict on that fin knows more than "unloaded"
        fault = self.latch.update(frame.t, event, judged=warm)
        status = Status.WARMUP if not warm and fault is None else _status_of(fault)
        record = self._publish(frame.t, status, fault, (), (residual, threshold))
        if self.on_tick is not None:
            self.on_tick(TickRecord(frame.t, measured, predicted, residual, threshold, alarm, record))

    def _no_verdict(self, record: Diagnosis) -> None:
        """A tick without residuals (stale inputs, a restart) is still a tick of the report: no
        tick goes missing, so a gap is STALE ticks offline as live."""
        if self.on_tick is not None:
            self.on_tick(TickRecord(record.t, _NAN4, _NAN4, _NAN4, _NAN4, (False,) * 4, record))

    def _typed(self, t: float, found: Any, tf: Any, change_s: float | None = None) -> FaultEvent:
        """The isolator's verdict with its fault type, or unresolved among the types the evidence
        allows; ``change_s``: how long ago the alarm dates the change (None: not dated)."""
        i = FINS.index(found.fin)
        before = self.isolator.attack_before
        latched = self.latch.latched
        same = latched is not None and latched.fin == found.fin
        if same and not latched.resolved and FaultType.BLADE_OFF in latched.candidates:
            before = None     # this alarm's baseline lies inside the open fault: no angle "before" it
        cands = self.resolver.decide(t, found.fin, found.sign, found.offset_deg, math.degrees(tf.commands[i]),
                                     math.degrees(tf.flow[i]), self._blade_carries(t, found, tf, change_s),
                                     None if before is None else math.degrees(float(before[i])))
        if (len(cands) > 1 and same and latched.resolved and latched.type in cands
                and (latched.type is not FaultType.DEFLECTION or latched.direction == found.direction)):
            # a new alarm on a fin whose fault is latched and resolved: its baseline lies inside
            # that fault, so it cannot reopen what the evidence at the fault's onset settled
            return latched
        if len(cands) > 1:
            return FaultEvent.unresolved(cands, found.fin, t, found.direction, found.offset_deg)
        if cands[0] is FaultType.DEFLECTION:
            return FaultEvent.make(FaultType.DEFLECTION, found.fin, t, found.direction, found.offset_deg)
        return FaultEvent.make(cands[0], found.fin, t)

    def _blade_seen_since(self, t: float, tf: Any) -> FaultEvent | None:
        """The latched verdict, open between a stuck offset and a lost blade, settled as a stuck
        offset after its alarm dropped: the fin's servo, its command held still, draws clearly
        more than an unloaded one (:class:`~rudder_fd.chain.resolution.UnloadedLevelEvidence`),
        so its blade is there. A deflected blade the autopilot held near zero lift carries a load
        once a manoeuvre moves it; a lost one never does (the current rules' span test tells
        that). None while nothing settles it, and while the verdict is re-checked after a restart
        of time: a blade loaded after the clock jumped (another bag, a looped one) says nothing
        of the verdict before it."""
        latched = self.latch.latched
        if (self._unloaded_open is None or latched is None or latched.direction is None or self.latch.rechecking
                or set(latched.candidates) != {FaultType.BLADE_OFF, FaultType.DEFLECTION}):
            if self._unloaded_open is not None and self._unloaded_open.fin is not None:
                self._unloaded_open.reset()          # only once: this runs on every quiet tick
            return None
        i = FINS.index(latched.fin)
        if not self.resolver.held_still(i):
            return None
        if not self._unloaded_open.update(latched.fin, float(tf.currents[i])):
            return None
        return FaultEvent.make(FaultType.DEFLECTION, latched.fin, t, latched.direction, latched.offset_deg_est)

    def _reset_blade_evidence(self) -> None:
        self._blade.reset()
        if self._unloaded is not None:
            self._unloaded.reset()

    def _blade_carries(self, t: float, found: Any, tf: Any, change_s: float | None = None) -> bool:
        """The fin's current shows its blade there: it draws clearly more than an unloaded servo
        (:class:`~rudder_fd.chain.resolution.UnloadedLevelEvidence`; a new decision starts it
        from the currents since the change the alarm dates, ``change_s`` ago, where it dates one)
        or carries the load of a deflected blade (:class:`~rudder_fd.chain.resolution.BladeLoadEvidence`)."""
        i = FINS.index(found.fin)
        if self._unloaded is not None:
            if self._unloaded.fin != found.fin:
                since = () if change_s is None else [c[i] for s, c in self._currents if t - change_s < s < t]
                self._unloaded.start(found.fin, since)
            if self._unloaded.update(found.fin, float(tf.currents[i])):
                return True
        pair = self._current.pair_evidence(found.fin) if self._current is not None else None
        if pair is None or found.offset_deg is None:
            return self._blade.present
        measured, per_rad, floor, noise = pair
        predicted = per_rad * abs(self._current.load_angle(i, tf.commands[i], tf.flow) + math.radians(found.offset_deg))
        return self._blade.update(found.fin, measured, predicted, floor, noise)

    def _current_event(self, t: float, tf: Any, roll_residual: float | None = None) -> FaultEvent | None:
        """The most severe current-based finding of this tick (jam > blade off), or None.

        A diagnosed stuck offset tells the current rules where its blade sits. A lost-blade
        finding on a fin whose diagnosed offset puts its blade near zero angle of attack is
        explained by both: it stays unresolved. An offset still open between a stuck offset and a
        lost blade is not fed back: it is the isolator's estimate of where a lost blade's zero
        lift lies, so it put the blade at zero lift at the very commands the autopilot held, and
        the current rules could only judge it once the command moved far from there (sailfish210,
        development families: lost elevator blades stayed open 20 s and more while the partner
        drew four times their current). The current rules' span test tells a blade stuck at zero
        lift from a lost one without it, and so does the roll residual
        (:class:`~rudder_fd.chain.resolution.ResidualEvidence`, ``roll_residual``: the
        predictor's, less its healthy mean; None on a tick without one): it stays while the
        fin's angle swings if the blade is there, and follows the angle if it is lost.
        """
        latched = self.latch.latched
        known = np.zeros(len(FINS))
        offset = None
        # only a resolved stuck offset is fed back: an open one (against a lost blade, the
        # isolator's or the current rules' own unresolved finding) would put the blade at zero lift
        if (latched is not None and latched.resolved and FaultType.DEFLECTION in latched.candidates
                and latched.offset_deg_est is not None):
            offset = latched.offset_deg_est
            known[FINS.index(latched.fin)] = math.radians(offset)
        # a fault latched before a restart of time is re-checked: its offset is not confirmed, and
        # the load model alone must not judge a blade by it
        evidence = self._current.update(t, tf.currents, tf.commands, tf.speed, tf.flow, known,
                                        model_alone=not (self.latch.rechecking and known.any()))
        event = _most_severe(evidence)
        if event is None or event.type is not FaultType.BLADE_OFF:
            return event
        i = FINS.index(event.fin)
        if not evidence[i].resolved:
            # unloaded at one command only: lost, or stuck where it made no lift when found (an
            # offset of minus its angle of attack then). A stuck blade keeps that offset as the
            # command moves on; taken afresh each tick, it would follow the command, put the
            # blade at zero lift at every command and keep the current rules from ever seeing
            # the span that tells a lost blade (remus100_roll dev: a lost starboard blade swung
            # 0-30 deg for 60 s and stayed unresolved)
            found = (event.fin, evidence[i].onset_s)
            stuck = -math.degrees(tf.commands[i] + tf.flow[i])
            if self._stuck is not None and self._stuck[0] == found:
                stuck = self._stuck[1]
            elif math.isfinite(stuck):
                self._stuck = (found, stuck)
            direction = direction_of(event.fin, 1 if stuck > 0 else -1)
            follows = self._stuck_follows(found, i, tf, roll_residual)
            if follows is True:
                return FaultEvent.make(FaultType.BLADE_OFF, event.fin, t)
            if follows is False and math.isfinite(stuck):
                return FaultEvent.make(FaultType.DEFLECTION, event.fin, t, direction, stuck)
            return FaultEvent.unresolved((FaultType.BLADE_OFF, FaultType.DEFLECTION), event.fin, t, direction, stuck)
        if offset is not None and event.fin == latched.fin:
            if self.resolver.fits_lost_blade(offset, math.degrees(tf.commands[i]), math.degrees(tf.flow[i])):
                return FaultEvent.unresolved((FaultType.BLADE_OFF, FaultType.DEFLECTION), event.fin, t,
                                             latched.direction, offset)
        return event

    def _stuck_follows(self, found: tuple[str, float], i: int, tf: Any, roll_residual: float | None) -> bool | None:
        """The roll-residual test of the current rules' open finding ``found`` (fin, onset) on fin
        ``i``: True, its residual follows the fin's angle (lost); False, it stays (stuck); None,
        not known yet. Once known, the verdict holds for that finding."""
        rec = self._stuck_residual
        if rec is None or rec[0] != found:
            rec = self._stuck_residual = [found, ResidualEvidence(self.config.rate_hz, self.resolver.config), None]
        if rec[2] is None and roll_residual is not None:
            if self.resolver.held_still(i):
                rec[1].update(math.degrees(float(tf.commands[i] + tf.flow[i])), roll_residual)
            rec[2] = rec[1].follows()
        return rec[2]

    def _publish(self, t: float, status: Status, fault: FaultEvent | None, stale: tuple[str, ...],
                 values: tuple[np.ndarray, np.ndarray] | None) -> Diagnosis:
        if values is None:
            residual = threshold = (math.nan,) * 4
        else:
            residual = tuple(float(v) for v in values[0])
            threshold = tuple(float(v) for v in values[1])
        self.diagnosis = Diagnosis(t, status, fault, stale, residual, threshold, self.latch.rechecking)
        return self.diagnosis


def _most_severe(evidence: Sequence[Any]) -> FaultEvent | None:
    best: FaultEvent | None = None
    for ev in evidence:
        if ev is not None and (best is None or SEVERITY[LEVEL_OF[ev.type]] > best.severity):
            best = FaultEvent.make(ev.type, ev.fin, ev.detect_s)
    return best


def _status_of(fault: FaultEvent | None) -> Status:
    if fault is None:
        return Status.OK
    return Status.WARN if fault.level is FaultLevel.SMALL else Status.ERROR
