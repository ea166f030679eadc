"""The streaming monitor: samples in, a diagnosis out, one tick at a time, no rclpy.

``Monitor.step(sample) -> Diagnosis`` runs the whole chain of the design notes:
synchronizer -> causal SVD denoising and features -> predictor -> residuals -> adaptive
threshold -> detectors -> isolation -> latched diagnosis. The ROS node and the offline
analyzer both drive this object sample by sample, so a bag replayed through the node and
the same bag analyzed offline give the same diagnoses. Nothing here reads a wall clock.

Residual channels (measured minus predicted): pitch and roll (rad), yaw acceleration
(rad/s^2) and yaw rate (rad/s). The yaw rate is the paper's Eq. 21 over a sliding window
anchored on the measured rate ``T`` seconds back: ``r_pred(t) = r(t - T) + sum r_dot_pred dt``,
so its residual is the yaw-acceleration residual integrated over the window.
"""
from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from enum import Enum
from typing import Any, Protocol

import numpy as np

from rudder_fd.chain.detectors import CurrentFaultDetector, CurrentLoadModel, CusumDetector, PersistenceDetector
from rudder_fd.chain.diagnosis import ACTION, LEVEL_OF, SEVERITY, DiagnosisLatch, FaultEvent, FaultLevel, FaultType
from rudder_fd.chain.features import FEATURE_NAMES, FeatureFrontEnd, TickFeatures
from rudder_fd.fins import FINS, direction_of
from rudder_fd.chain.isolation import estimate_offset_deg, isolate, polarity_table
from rudder_fd.samples import Sample
from rudder_fd.sim.autopilot import fin_effect_matrix
from rudder_fd.sim.vehicle import Vehicle
from rudder_fd.chain.synchronizer import Frame, Synchronizer
from rudder_fd.chain.threshold import ThresholdCalibration, adaptive_threshold, sensor_accuracy_term

CHANNELS = ('pitch', 'roll', 'yaw_acc', 'yaw_rate')
I_PITCH, I_ROLL, I_YAW_ACC, I_YAW_RATE = range(4)


class Predictor(Protocol):
    """What the monitor needs of a model (TorchScript LSTM or RLS)."""

    metadata: dict[str, Any]

    def predict_window(self, x: np.ndarray) -> np.ndarray: ...

    def sensitivity(self, x: np.ndarray) -> np.ndarray: ...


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
    """Monitor settings; defaults are the evaluated ones (see README)."""

    rate_hz: float = 10.0
    detector: DetectorKind = DetectorKind.CUSUM
    cusum_drift: float = 0.5
    cusum_h: float | None = None     # None: the model's calibrated values per channel (see training)
    persistence_window_s: float = 5.0
    persistence_fraction: float = 0.8
    yaw_rate_window_s: float = 2.0
    sensitivity_period_s: float = 5.0
    isolation_window_s: float = 1.5
    isolation_min_score: float = 1.0
    min_offset_deg: float = 3.0      # a smaller implied offset is within the model's error
    jam_hold_s: float = 1.0
    blade_off_hold_s: float = 1.5
    clear_s: float = 30.0
    timeouts_s: tuple[tuple[str, float], ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, 'detector', DetectorKind(self.detector))
        for name in ('rate_hz', 'yaw_rate_window_s', 'sensitivity_period_s', 'isolation_window_s',
                     'jam_hold_s', 'blade_off_hold_s', 'persistence_window_s'):
            if not getattr(self, name) > 0:
                raise ValueError(f'{name} must be > 0, got {getattr(self, name)}')
        if self.clear_s < 0:
            raise ValueError(f'clear_s must be >= 0, got {self.clear_s}')


@dataclass(frozen=True, slots=True)
class Diagnosis:
    """The monitor's verdict at time ``t``.

    status : OK, WARN (deflection / damage), ERROR (blade off, jam), STALE, WARMUP
    fault : the latched fault, or None
    stale : the inputs that are silent past their timeout
    residual, threshold : (4,) in CHANNELS order (NaN before the first prediction)
    """

    t: float
    status: Status
    fault: FaultEvent | None
    stale: tuple[str, ...]
    residual: tuple[float, float, float, float]
    threshold: tuple[float, float, float, float]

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


class ResidualEngine:
    """Predictor window, Eq. 21 yaw rate, residuals and the adaptive threshold, per tick."""

    def __init__(self, model: Predictor, calibration: ThresholdCalibration | None, rate_hz: float,
                 window: int, yaw_rate_window_s: float, sensitivity_period_s: float,
                 kappa_out: np.ndarray) -> None:
        self.model = model
        self.calibration = calibration
        self.window = window
        self.dt = 1.0 / rate_hz
        self._n_yaw = max(1, round(yaw_rate_window_s * rate_hz))
        self._sens_every = max(1, round(sensitivity_period_s * rate_hz))
        self._kappa_out = kappa_out
        self._x = np.zeros((window, len(FEATURE_NAMES)))
        self.reset()

    def reset(self) -> None:
        self._filled = 0
        self._yaw_res: deque[float] = deque(maxlen=self._n_yaw)
        self._sens_countdown = 0
        self._threshold = np.full(4, np.inf)

    @property
    def ready(self) -> bool:
        """True once the predictor window and the yaw-rate window are full."""
        return self._filled >= self.window and len(self._yaw_res) == self._n_yaw

    def push(self, tf: TickFeatures) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(measured, predicted, residual, threshold), each (4,), for one tick."""
        x = self._x
        x[:-1] = x[1:]
        x[-1] = tf.x
        self._filled = min(self._filled + 1, self.window)
        xw = x[self.window - self._filled:]
        pred3 = self.model.predict_window(xw)
        res3 = tf.y - pred3
        self._yaw_res.append(float(res3[2]))
        yaw_rate_res = self.dt * sum(self._yaw_res)
        measured = np.array([tf.y[0], tf.y[1], tf.y[2], tf.r])
        predicted = np.array([pred3[0], pred3[1], pred3[2], tf.r - yaw_rate_res])
        residual = measured - predicted
        if self._sens_countdown == 0 and self.calibration is not None:
            # the threshold only changes with the sensor term, every sensitivity period
            sens = self.model.sensitivity(xw)                      # (3, F)
            term3 = sensor_accuracy_term(sens, tf.kappa, np.zeros(3))
            term = np.array([term3[0], term3[1], term3[2], term3[2] * self._n_yaw * self.dt]) + self._kappa_out
            self._threshold = adaptive_threshold(self.calibration, term)
            self._sens_countdown = self._sens_every
        self._sens_countdown -= 1
        return measured, predicted, residual, self._threshold


class Monitor:
    """The whole detection chain for one vehicle and one model.

    Parameters
    ----------
    model : the loaded predictor; its metadata holds the threshold calibration, the current
        load model, the window and the feature names
    vehicle : the vehicle file the model was trained for (geometry, sensors, stall current)
    config : detector settings
    on_tick : called with every :class:`TickRecord` (reports, figures, node topics)
    """

    def __init__(self, model: Predictor, vehicle: Vehicle, config: MonitorConfig | None = None,
                 on_tick: Callable[[TickRecord], None] | None = None) -> None:
        self.config = cfg = config if config is not None else MonitorConfig()
        meta = model.metadata
        self.model = model
        self.vehicle = vehicle
        self.on_tick = on_tick
        self.sync = Synchronizer(cfg.rate_hz, dict(cfg.timeouts_s) or None)
        denoise = meta.get('denoise', True)
        self.front = FeatureFrontEnd(cfg.rate_hz, vehicle.sensors, denoise=denoise,
                                     fin_geometry=vehicle.fins.geometry())
        calib = meta.get('threshold')
        self.calibration = ThresholdCalibration.from_dict(calib) if calib else None
        self.engine = ResidualEngine(model, self.calibration, cfg.rate_hz, int(meta.get('window', 20)),
                                     cfg.yaw_rate_window_s, cfg.sensitivity_period_s, self.front.kappa_out)
        if cfg.detector is DetectorKind.CUSUM:
            cal = meta.get('cusum', {})
            h = cfg.cusum_h if cfg.cusum_h is not None else cal.get('h', 8.0)
            self.cusum_h = tuple(float(v) for v in np.broadcast_to(np.asarray(h, dtype=float), (4,)))
            drift, clip = float(cal.get('drift', cfg.cusum_drift)), float(cal.get('z_clip', 4.0))
            self._cusum = [CusumDetector(channels=1, drift=drift, h=hc, z_clip=clip) for hc in self.cusum_h]
            self._persist = None
        else:
            self._cusum = None
            self._persist = PersistenceDetector(cfg.rate_hz, cfg.persistence_window_s,
                                                cfg.persistence_fraction, channels=4)
        load = meta.get('current_model')
        b = fin_effect_matrix(vehicle)
        # fin-angle change (columns: a unit offset on each fin) with the same pitch and yaw
        # moment and no roll moment, spread like the autopilot allocates
        self._controlled = np.linalg.pinv(b) @ np.diag([0.0, 1.0, 1.0]) @ b
        self._current = CurrentFaultDetector(
            cfg.rate_hz, stall_a=vehicle.servo_current.stall_a, jam_hold_s=cfg.jam_hold_s,
            blade_off_hold_s=cfg.blade_off_hold_s,
            load_model=CurrentLoadModel.from_dict(load) if load else None,
            partners=pair_partners(self._controlled))
        self.polarity = polarity_table(vehicle)
        self.latch = DiagnosisLatch(clear_s=cfg.clear_s)
        n_iso = max(1, round(cfg.isolation_window_s * cfg.rate_hz))
        self._z_hist: deque[np.ndarray] = deque(maxlen=n_iso)
        self._roll_hist: deque[float] = deque(maxlen=n_iso)
        self._speed_hist: deque[float] = deque(maxlen=n_iso)
        self._iso_ticks = 0
        self._iso_choice: tuple[str, int] | None = None
        self._cmd_hist: deque[np.ndarray] = deque(maxlen=round(12.0 * cfg.rate_hz))
        self._base_gap = round(2.0 * cfg.rate_hz)     # baseline ends 2 s before the alarm
        self._cmd_base: np.ndarray | None = None
        nan4 = (math.nan,) * 4
        self.diagnosis = Diagnosis(0.0, Status.WARMUP, None, (), nan4, nan4)
        self.ticks = 0
        self.skipped_ticks = 0

    @property
    def events(self) -> list[FaultEvent]:
        """Every distinct fault latched so far."""
        return self.latch.events

    def reset(self) -> None:
        """Clear every window (a bag looped, an input came back after being stale)."""
        self.front.reset()
        self.engine.reset()
        for det in self._cusum or ():
            det.reset()
        if self._persist is not None:
            self._persist.reset()
        self._z_hist.clear()
        self._roll_hist.clear()
        self._speed_hist.clear()
        self._iso_ticks = 0
        self._iso_choice = None
        self._cmd_hist.clear()

    def step(self, sample: Sample) -> Diagnosis:
        """Take one sample; run every monitor tick it completes; return the current diagnosis.

        When the sample restarts the synchronizer's series (the clock jumped back, or a gap
        longer than its ``max_gap_s``), the previous verdict belongs to the old time base and is
        replaced at once by WARMUP, before the first tick of the new series.
        """
        counters = self.sync.counters
        resets = counters.resets
        frames = self.sync.push(sample)
        if counters.resets != resets:
            nan4 = (math.nan,) * 4
            self.diagnosis = Diagnosis(float(sample.t), Status.WARMUP, None, (), nan4, nan4)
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
                self._current.reset()
        if frame.stale:
            if self.diagnosis.status is not Status.STALE:
                self.reset()
            fault = self.latch.update(frame.t, None)
            self._publish(frame.t, Status.STALE, fault, frame.stale, None)
            return
        tf = self.front.push(frame)
        if tf is None:
            self.skipped_ticks += 1
            return
        measured, predicted, residual, threshold = self.engine.push(tf)
        latched = self.latch.latched
        offsets = tf.flow.copy()
        if latched is not None and latched.type is FaultType.DEFLECTION and latched.offset_deg_est is not None:
            offsets[FINS.index(latched.fin)] += math.radians(latched.offset_deg_est)
        evidence = self._current.update(frame.t, tf.currents, tf.commands, tf.speed, offsets)
        warm = self.front.warm and self.engine.ready
        alarm = (False,) * 4
        deflection: FaultEvent | None = None
        if warm:
            z = residual / threshold
            self._z_hist.append(z)
            self._roll_hist.append(float(residual[I_ROLL]))
            self._speed_hist.append(tf.speed)
            self._cmd_hist.append(tf.commands)
            alarm = self._alarms(z)
            if any(alarm[i] for i in (I_PITCH, I_ROLL, I_YAW_RATE)):
                deflection = self._isolate(frame.t)
            else:
                self._iso_ticks = 0
                self._iso_choice = None
        current_event = self._current_event(evidence)
        fault = self.latch.update(frame.t, current_event if current_event is not None else deflection)
        status = Status.WARMUP if not warm and fault is None else _status_of(fault)
        record = self._publish(frame.t, status, fault, (), (residual, threshold))
        if self.on_tick is not None:
            self.on_tick(TickRecord(frame.t, measured, predicted, residual, threshold, alarm, record))

    def _alarms(self, z: np.ndarray) -> tuple[bool, bool, bool, bool]:
        if self._cusum is not None:
            return tuple(bool(det.update((zc,))[0][0]) for det, zc in zip(self._cusum, z))
        return tuple(bool(a) for a in self._persist.update(np.abs(z) > 1.0))

    def _isolate(self, t: float) -> FaultEvent | None:
        """Which fin and direction, once the alarm has lasted ``isolation_window_s``.

        Roll is not controlled, so the sign of its residual is the sign of the fault's roll
        moment and the geometry's polarity table (the paper's Table 4) leaves four candidates,
        two per fin pair. Pitch and yaw are controlled: the autopilot cancels the fault's
        pitch or yaw moment with a command offset, and the sign with which that shows in the
        model's residuals depends on the gain the model learned from closed-loop data. So the
        controlled part is read from the commands instead: each candidate predicts a
        compensating command change (its controlled moment, spread over the fins like the
        allocation does, with the opposite sign); the candidate best aligned with the
        observed change of the commands since before the alarm wins. Without a significant
        roll residual the residual sign pattern alone decides
        (:func:`rudder_fd.chain.isolation.isolate`).
        """
        if self._iso_choice is not None:
            fin, sign = self._iso_choice
            offset = estimate_offset_deg(float(np.mean(self._roll_hist)), float(np.mean(self._speed_hist)),
                                         fin, self.vehicle)
            return FaultEvent.make(FaultType.DEFLECTION, fin, t, direction_of(fin, sign), offset)
        if self._iso_ticks == 0:
            n_base = len(self._cmd_hist) - self._base_gap
            self._cmd_base = (np.mean(np.array(list(self._cmd_hist)[:n_base]), axis=0)
                              if n_base > 0 else None)
        self._iso_ticks += 1
        if self._iso_ticks < self._z_hist.maxlen:
            return None
        zbar = np.mean(np.array(self._z_hist), axis=0)
        roll_res = float(np.mean(self._roll_hist))
        speed = float(np.mean(self._speed_hist))
        rolls = np.array(self._roll_hist)
        half = len(rolls) // 2
        if abs(zbar[I_ROLL]) > 1.0 and not _persistent(rolls, half):
            return None           # a manoeuvre transient swings or fades; a fault's residual stays
        if abs(zbar[I_ROLL]) <= 1.0 or self._cmd_base is None:
            iso = isolate({'roll': zbar[I_ROLL], 'pitch': zbar[I_PITCH], 'yaw': zbar[I_YAW_RATE]},
                          self.polarity)
            if iso is None or iso.score < self.config.isolation_min_score:
                return None
            fin, sign = iso.fin, iso.sign
        else:
            roll_sign = 1 if zbar[I_ROLL] > 0 else -1
            recent = np.mean(np.array(list(self._cmd_hist)[-self._z_hist.maxlen:]), axis=0)
            change = recent - self._cmd_base
            best = None
            for (cand, cand_sign), (k, _, _) in self.polarity.items():
                if k != roll_sign:
                    continue
                expected = -cand_sign * self._controlled[:, FINS.index(cand)]
                score = float(change @ expected / (expected @ expected))
                if best is None or score > best[0]:
                    best = (score, cand, cand_sign)
            _, fin, sign = best
        offset = estimate_offset_deg(roll_res, speed, fin, self.vehicle)
        if abs(offset) < self.config.min_offset_deg:
            return None
        self._iso_choice = (fin, sign)
        return FaultEvent.make(FaultType.DEFLECTION, fin, t, direction_of(fin, sign), offset)

    def _current_event(self, evidence) -> FaultEvent | None:
        """The most severe current-based finding of this tick (jam > blade off), or None."""
        best: FaultEvent | None = None
        for ev in evidence:
            if ev is not None and (best is None or SEVERITY[LEVEL_OF[ev.type]] > best.severity):
                best = FaultEvent.make(ev.type, ev.fin, ev.detect_s)
        return best

    def _publish(self, t: float, status: Status, fault: FaultEvent | None, stale: tuple[str, ...],
                 values: tuple[np.ndarray, np.ndarray] | None) -> Diagnosis:
        if values is None:
            residual = threshold = (math.nan,) * 4
        else:
            residual = tuple(float(v) for v in values[0])
            threshold = tuple(float(v) for v in values[1])
        self.diagnosis = Diagnosis(t, status, fault, stale, residual, threshold)
        return self.diagnosis


def _persistent(x: np.ndarray, half: int) -> bool:
    """A step-like residual: one sign throughout, and the later half not fading below half the earlier."""
    mean = float(np.mean(x))
    same = float(np.mean(np.sign(x) == np.sign(mean)))
    return same >= 0.9 and abs(float(np.mean(x[half:]))) >= 0.5 * abs(float(np.mean(x[:half])))


def pair_partners(controlled: np.ndarray) -> list[int]:
    """For each fin, the fin the allocation moves most like it (its pair: top-bottom, port-starboard)."""
    cols = controlled / np.maximum(np.linalg.norm(controlled, axis=0), 1e-12)
    sim = cols.T @ cols
    np.fill_diagonal(sim, -np.inf)
    return [int(j) for j in np.argmax(sim, axis=1)]


def _status_of(fault: FaultEvent | None) -> Status:
    if fault is None:
        return Status.OK
    return Status.WARN if fault.level is FaultLevel.SMALL else Status.ERROR
