"""Training on a vehicle's own healthy bags: features, predictor, threshold and current model.

``train_model`` is what ``rudder-fd train`` does:

1. every bag is read through the same synchronizer and feature front end as the monitor
   (so training and monitoring see the same denoising, derivatives and regressors), cut
   into contiguous segments at resets and stale inputs;
2. the predictor is fitted: SVD-LSTM (denoised features, the paper's method), LSTM (raw
   features) or RLS (raw features, lambda = 1: fitted once and frozen); an LSTM is trained
   from :data:`RESTARTS` seeds and the one of lowest validation loss is kept;
3. the threshold is calibrated on held-out data, the tail of every 300 s block of every
   segment (:func:`holdout_blocks`; the predictor's validation data): residuals of all four
   channels through the monitor's own residual engine, 1.96 sigma (Eq. 13), Lilliefors check
   (Algorithm 1), and how sigma grows with the manoeuvre (:func:`~rudder_fd.chain.threshold.fit_growth`);
4. the CUSUM alarm levels are set on the same held-out residuals divided by the very
   threshold the monitor will use (model band, its growth with the manoeuvre, sensor term);
5. what the chain must not take from any simulator is fitted on all healthy ticks: the
   autopilot's allocation (:mod:`rudder_fd.chain.allocation`) and, with fin current sensors,
   the current load model;
6. model file (TorchScript) and metadata JSON are written; the metadata holds the whole
   detection vehicle record, so a model is self-contained.
"""
from __future__ import annotations

import dataclasses
import hashlib
import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from enum import Enum
from pathlib import Path
from typing import Any

import numpy as np

from rudder_fd import __version__
from rudder_fd.bag.reader import open_bag
from msg_adapters.validate import InputOptions
from rudder_fd.bag.samples import BagSamples, default_inputs
from rudder_fd.chain.allocation import command_transform, fit_allocation, roll_actuated_in_data
from rudder_fd.chain.current_model import fit_current_model
from rudder_fd.chain.detectors import CusumDetector
from rudder_fd.chain.features import FEATURE_NAMES, TARGETS, FeatureFrontEnd
from rudder_fd.chain.monitor import CHANNELS, MonitorConfig
from rudder_fd.chain.residuals import ResidualEngine
from rudder_fd.chain.synchronizer import INPUTS, Synchronizer
from rudder_fd.chain.threshold import ThresholdCalibration, calibrate, fit_growth
from rudder_fd.errors import BagError, RudderFdError
from rudder_fd.samples import Sample
from rudder_fd.vehicle import DetectionVehicle

class Method(str, Enum):
    """Predictor kinds of Table 5."""

    SVD_LSTM = 'svd-lstm'
    LSTM = 'lstm'
    RLS = 'rls'

    @property
    def denoise(self) -> bool:
        return self is Method.SVD_LSTM


@dataclass
class Segment:
    """A contiguous stretch of healthy ticks (arrays along time, FEATURE_NAMES / TARGETS order)."""

    t: np.ndarray          # (N,) s
    x: np.ndarray          # (N, F)
    kappa: np.ndarray      # (N, F)
    y: np.ndarray          # (N, 3)
    r: np.ndarray          # (N,) measured yaw rate
    speed: np.ndarray      # (N,)
    commands: np.ndarray   # (N, 4)
    currents: np.ndarray   # (N, 4)
    flow: np.ndarray       # (N, 4) inflow angle at each fin (rad)

    def __len__(self) -> int:
        return self.t.shape[0]

    def tail(self, start: int) -> Segment:
        return self.part(start, len(self))

    def part(self, start: int, stop: int) -> Segment:
        """Rows ``[start, stop)``."""
        return Segment(*(getattr(self, f)[start:stop] for f in
                         ('t', 'x', 'kappa', 'y', 'r', 'speed', 'commands', 'currents', 'flow')))


RESTARTS = 3
"""LSTM training runs (seeds ``seed`` to ``seed + 2``), the one of lowest validation loss kept. The
7-unit network lands in distinct minima by the seed alone: trained on the same thirteen healthy
missions of sailfish210 with roll control (500 epochs), seeds 0, 1 and 2 gave a validation yaw
acceleration RMSE of 0.026, 0.015 and 0.026 rad/s^2; seed 0's model gave 21 and 42 false alarms
in an hour each of development-set figure eights and spirals, seed 1's none. Which minimum one
seed finds also differs between machines (floating-point rounding)."""

HOLDOUT_BLOCK_S = 300.0
"""Segments are cut into blocks of this length (s) before the train / held-out split, so the
held-out tail of every block samples the whole mission (its turns, depth changes, sea state),
not only how each bag happens to end (often a straight leg home)."""


def holdout_blocks(segments: Sequence[Segment], block_ticks: int) -> list[Segment]:
    """Every segment cut into consecutive blocks; a remainder shorter than half a block stays
    with the block before it.

    Parameters
    ----------
    segments : contiguous healthy stretches
    block_ticks : rows per block (ticks, >= 1)

    Returns
    -------
    The blocks, in order; together they hold every row of every segment exactly once.
    """
    if block_ticks < 1:
        raise ValueError(f'block_ticks must be >= 1, got {block_ticks}')
    out: list[Segment] = []
    for seg in segments:
        n = len(seg)
        starts = list(range(0, n, block_ticks))
        if len(starts) > 1 and n - starts[-1] < block_ticks / 2:
            starts.pop()
        bounds = starts[1:] + [n]
        out.extend(seg.part(a, b) for a, b in zip(starts, bounds))
    return out


def extract_segments(samples: Iterable[Sample], vehicle: DetectionVehicle, *, rate_hz: float = 10.0,
                     denoise: bool = True, min_ticks: int = 50,
                     inputs: Sequence[str] = INPUTS) -> list[Segment]:
    """Run samples through the synchronizer and front end; cut at resets and stale inputs.

    Warm-up ticks after every cut are left out, and so are segments shorter than
    ``min_ticks``.
    """
    sync = Synchronizer(rate_hz, inputs=inputs)
    front = FeatureFrontEnd(rate_hz, vehicle.sensors, denoise=denoise, fin_geometry=vehicle.fins.geometry())
    segments: list[Segment] = []
    rows: list[Any] = []

    def close() -> None:
        if len(rows) >= min_ticks:
            segments.append(Segment(
                np.array([r.t for r in rows]), np.array([r.x for r in rows]),
                np.array([r.kappa for r in rows]), np.array([r.y for r in rows]),
                np.array([r.r for r in rows]), np.array([r.speed for r in rows]),
                np.array([r.commands for r in rows]), np.array([r.currents for r in rows]),
                np.array([r.flow for r in rows])))
        rows.clear()
        front.reset()

    for sample in samples:
        for frame in sync.push(sample):
            if frame.first_after_reset or frame.stale:
                close()
                if frame.stale:
                    continue
            tf = front.push(frame)
            if tf is not None and front.warm:
                rows.append(tf)
    close()
    return segments


def bag_segments(paths: Sequence[Path], vehicle: DetectionVehicle, *, rate_hz: float, denoise: bool,
                 options: InputOptions | None = None, namespace: str = '/') -> list[Segment]:
    """Segments of every bag in ``paths`` (each bag starts a new segment), read as the node reads topics."""
    options = options if options is not None else default_inputs()
    out: list[Segment] = []
    for path in paths:
        with open_bag(path) as bag:
            out.extend(extract_segments(BagSamples(bag, options, namespace), vehicle, rate_hz=rate_hz,
                                        denoise=denoise, inputs=options.inputs))
    return out


@dataclass(frozen=True)
class TrainSummary:
    """What ``rudder-fd train`` prints: per-channel validation MAE / RMSE, sigma, Lilliefors p."""

    path: Path
    method: Method
    n_train_ticks: int
    n_val_ticks: int
    metrics: dict[str, dict[str, float]]   # channel -> mae, rmse (rad, rad/s^2, rad/s)
    sigma: dict[str, float]
    lilliefors_p: dict[str, float]
    elapsed_s: float
    warnings: tuple[str, ...]


def _residuals(model: Any, calibration: ThresholdCalibration | None, segments: Sequence[Segment],
               rate_hz: float, window: int, kappa_out: np.ndarray) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Per segment, (N_i, 4) residuals, thresholds and activities of the monitor's residual engine
    (after its warm-up)."""
    out = []
    period = MonitorConfig().sensitivity_period_s if calibration is not None else 1e9
    for seg in segments:
        engine = ResidualEngine(model, calibration, rate_hz, window, MonitorConfig().yaw_rate_window_s, period,
                                kappa_out)
        res, thr, act = [], [], []
        for i in range(len(seg)):
            _, _, r, th = engine.push(_TickView(seg, i))
            if engine.ready:
                res.append(r)
                thr.append(th)
                act.append(engine.activity)
        if res:
            out.append((np.array(res), np.array(thr), np.array(act)))
    return out


def calibrate_thresholds(model: Any, segments: Sequence[Segment], rate_hz: float, window: int,
                         kappa_out: np.ndarray) -> tuple[ThresholdCalibration, dict[str, Any], np.ndarray]:
    """Threshold calibration, CUSUM levels and the first-pass residuals of held-out segments.

    First pass without a threshold: the residuals give mean, sigma (Eq. 13), the Lilliefors
    verdict and the growth of sigma with activity (:func:`~rudder_fd.chain.threshold.fit_growth`).
    Second pass with that threshold, exactly as the monitor runs: the CUSUM levels.
    """
    first = _residuals(model, None, segments, rate_hz, window, kappa_out)
    res = np.concatenate([r for r, _, _ in first]) if first else np.zeros((0, 4))
    if res.shape[0] < 100:
        raise RudderFdError(f'only {res.shape[0]} held-out ticks to calibrate the threshold; '
                            'give longer healthy bags')
    calib = calibrate(res)
    activity = np.concatenate([a for _, _, a in first])
    base, relative = fit_growth(res - np.asarray(calib.mean), activity)
    calib = dataclasses.replace(calib, relative=relative, base=base)
    second = _residuals(model, calib, segments, rate_hz, window, kappa_out)
    z = [(r - np.asarray(calib.mean)) / th for r, th, _ in second]
    cusum = calibrate_cusum(z)
    cusum['shift'] = calibrate_shift(z, SHIFT_WINDOW_S, rate_hz, z_clip=cusum['z_clip'])
    return calib, cusum, res


CUSUM_MARGIN = 1.5
"""The CUSUM alarm level is this many times the largest statistic seen on held-out healthy data."""


def calibrate_cusum(z_segments: Sequence[np.ndarray], *, drift: float = 0.5, z_clip: float = 8.0,
                    floor: float = 8.0) -> dict[str, Any]:
    """Alarm level h of the CUSUM, per channel, from held-out healthy ``residual / threshold``.

    ``z_segments`` are the normalized residuals exactly as the monitor forms them (the
    threshold with its growth term and its sensor term). The detector runs without an alarm level over every
    segment and ``h_c = max(floor, CUSUM_MARGIN * largest statistic of channel c)``: the
    healthy data seen in training then never alarms, with margin for what it did not show.
    Per channel, because the channels differ: pitch during depth changes is predicted far
    worse than roll.
    """
    peak = np.zeros(4)
    for seg in z_segments:
        det = CusumDetector(channels=4, drift=drift, h=1e12, z_clip=z_clip)   # never alarms or caps
        for row in seg:
            det.update(row)
            peak = np.maximum(peak, np.maximum(det.g_pos, det.g_neg))
    h = np.maximum(floor, CUSUM_MARGIN * peak)
    return {'h': [float(v) for v in h], 'drift': drift, 'z_clip': z_clip,
            'healthy_peak': [float(v) for v in peak],
            'margin': CUSUM_MARGIN, 'channels': list(CHANNELS)}


SHIFT_WINDOW_S = 20.0
"""Window of the slow shift detector (s). Chosen, not tuned: several wave periods (5-12 s) and
the settling of an autopilot's integrators, and well inside the held-out stretches (60 s)."""

SHIFT_FLOOR = 0.5
"""Lowest shift level (thresholds): held-out data too calm or too short cannot set it lower.
Chosen, not tuned: half the adaptive band."""


def calibrate_shift(z_segments: Sequence[np.ndarray], window_s: float, rate_hz: float, *, z_clip: float = 8.0,
                    floor: float = SHIFT_FLOOR) -> dict[str, Any]:
    """Alarm level of the :class:`~rudder_fd.chain.detectors.ShiftDetector`, per channel.

    As for the CUSUM: the detector's statistic (the mean of ``window`` clipped ticks) over
    every held-out segment, and ``level_c = max(floor, CUSUM_MARGIN * largest |mean| of channel c)``.
    Segments shorter than the window say nothing; with none long enough the detector is off
    (``level`` None).
    """
    window = max(1, round(window_s * rate_hz))
    peak = np.zeros(4)
    seen = False
    for seg in z_segments:
        z = np.clip(np.asarray(seg, dtype=float), -z_clip, z_clip)
        z = z[np.all(np.isfinite(z), axis=1)]
        if len(z) < window:
            continue
        seen = True
        c = np.cumsum(np.vstack([np.zeros((1, z.shape[1])), z]), axis=0)
        means = (c[window:] - c[:-window]) / window
        peak = np.maximum(peak, np.max(np.abs(means), axis=0))
    level = [float(v) for v in np.maximum(floor, CUSUM_MARGIN * peak)] if seen else None
    return {'window_s': float(window_s), 'level': level, 'healthy_peak': [float(v) for v in peak],
            'margin': CUSUM_MARGIN, 'floor': floor}


class _TickView:
    """A row of a segment seen as a TickFeatures (the residual engine reads these fields)."""

    __slots__ = ('t', 'x', 'kappa', 'y', 'r', 'speed', 'commands', 'currents', 'flow')

    def __init__(self, seg: Segment, i: int) -> None:
        self.t, self.x, self.kappa, self.y = seg.t[i], seg.x[i], seg.kappa[i], seg.y[i]
        self.r, self.speed, self.commands, self.currents = seg.r[i], seg.speed[i], seg.commands[i], seg.currents[i]
        self.flow = seg.flow[i]


def train_model(bags: Sequence[Path], out: Path, vehicle: DetectionVehicle, *, method: Method = Method.SVD_LSTM,
                epochs: int = 500, seed: int = 0, rate_hz: float = 10.0, window: int = 20,
                val_fraction: float = 0.2, progress: bool | Callable[..., None] = True,
                options: InputOptions | None = None, namespace: str = '/', threads: int = 2,
                restarts: int = RESTARTS) -> TrainSummary:
    """Fit, calibrate and save a model from healthy bags; see the module docstring."""
    import time

    from rudder_fd.chain.predictor import RlsModel, load_model, save_model, train_lstm

    start = time.perf_counter()
    if not bags:
        raise BagError('no --bag given: training needs at least one healthy bag')
    options = options if options is not None else default_inputs()
    inputs = options.inputs
    segments = bag_segments(bags, vehicle, rate_hz=rate_hz, denoise=method.denoise, options=options,
                            namespace=namespace)
    if not segments:
        raise BagError('the bags hold no usable stretch of data (all inputs present, none stale)')
    all_commands = np.concatenate([s.commands for s in segments])
    try:
        allocation = fit_allocation(all_commands, vehicle.fins.moment_directions(), controls_roll=vehicle.controls_roll)
    except ValueError as exc:
        raise RudderFdError(f'cannot fit the autopilot allocation: {exc}') from None
    transform = command_transform(allocation)
    if transform is not None:
        for seg in segments:
            _apply_command_transform(seg, transform, vehicle)
    blocks = holdout_blocks(segments, round(HOLDOUT_BLOCK_S * rate_hz))
    pairs = [(s.x, s.y) for s in blocks]
    if method is Method.RLS:
        trained: Any = RlsModel(FEATURE_NAMES, window=window)
        trained.fit(pairs, val_fraction=val_fraction)
        warnings: tuple[str, ...] = ()
    else:
        trained = train_lstm(pairs, FEATURE_NAMES, window=window, epochs=epochs, seed=seed,
                             val_fraction=val_fraction, progress=progress, max_threads=threads,
                             restarts=restarts)
        warnings = trained.warnings
    cut = [int(math.floor(len(s) * (1.0 - val_fraction))) for s in blocks]
    calib_segments = [s.tail(c) for s, c in zip(blocks, cut) if len(s) - c > window + 30]
    if roll_actuated_in_data(allocation) != vehicle.controls_roll:
        rms = [math.degrees(v) for v in allocation.demand_rms]
        warnings = warnings + (
            f'the vehicle file says autopilot.controls_roll: {str(vehicle.controls_roll).lower()}, but the healthy '
            f'commands {"barely move" if vehicle.controls_roll else "move"} the fins differentially (roll demand '
            f'RMS {rms[0]:.2f} deg against {max(rms):.2f} deg on the busiest axis); check the vehicle file',)
    meta: dict[str, Any] = {
        'method': method.value, 'vehicle': vehicle.to_dict(), 'rate_hz': rate_hz, 'window': window,
        'inputs': list(inputs),
        'command_transform': None if transform is None else transform.tolist(),
        'denoise': method.denoise, 'svd': {'window': 12, 'rank': 6, 'span': 36},
        'target_names': list(TARGETS), 'channels': list(CHANNELS),
        'provenance': {'rudder_fd': __version__, 'bags': [_bag_id(p) for p in bags],
                       'epochs': epochs if method is not Method.RLS else None, 'seed': seed,
                       'restarts': restarts if method is not Method.RLS else None,
                       'val_fraction': val_fraction, 'holdout_block_s': HOLDOUT_BLOCK_S},
    }
    out.parent.mkdir(parents=True, exist_ok=True)
    save_model(out, trained, meta)
    model = load_model(out)
    front = FeatureFrontEnd(rate_hz, vehicle.sensors, denoise=method.denoise)
    calib, meta['cusum'], res = calibrate_thresholds(model, calib_segments, rate_hz, window, front.kappa_out)
    meta['threshold'] = calib.to_dict()
    if meta['cusum']['shift']['level'] is None:
        warnings = warnings + (
            f'no held-out stretch is longer than the {SHIFT_WINDOW_S:g} s shift window: the slow roll-shift '
            'detector is off for this model; give longer healthy bags or a larger validation share',)
    meta['allocation'] = allocation.to_dict()
    all_currents = np.concatenate([s.currents for s in segments])
    if 'current' in inputs and np.isfinite(all_currents).any():
        current_model = fit_current_model(all_currents, all_commands,
                                          np.concatenate([s.speed for s in segments]), rate_hz=rate_hz,
                                          flow=np.concatenate([s.flow for s in segments]))
        meta['current_model'] = current_model.to_dict()
    else:
        meta['current_model'] = None
    metrics = {name: {'mae': float(np.mean(np.abs(res[:, i]))),
                      'rmse': float(np.sqrt(np.mean(res[:, i] ** 2)))} for i, name in enumerate(CHANNELS)}
    meta['validation'] = metrics
    save_model(out, trained, meta)
    return TrainSummary(out, method, sum(cut), sum(len(s) - c for s, c in zip(blocks, cut)), metrics,
                        dict(zip(CHANNELS, map(float, calib.sigma))),
                        dict(zip(CHANNELS, map(float, calib.lilliefors_p))),
                        time.perf_counter() - start, tuple(warnings))


def _apply_command_transform(seg: Segment, transform: np.ndarray, vehicle: DetectionVehicle) -> None:
    """Recompute a segment's V^2 delta features (and their kappa) from the transformed commands,
    exactly as :class:`~rudder_fd.chain.features.FeatureFrontEnd` forms them with the transform."""
    first = FEATURE_NAMES.index('V2_delta_top')
    v2 = seg.speed ** 2
    deltas = seg.commands @ transform.T
    seg.x[:, first:first + 4] = v2[:, None] * deltas
    k_v2 = 2.0 * seg.speed * vehicle.sensors.accuracy_dvl_fraction * seg.speed
    seg.kappa[:, first:first + 4] = k_v2[:, None] * np.abs(deltas)


def _bag_id(path: Path) -> dict[str, Any]:
    """A bag's name and the sha256 of its metadata.yaml (provenance without absolute paths)."""
    meta = Path(path) / 'metadata.yaml'
    digest = hashlib.sha256(meta.read_bytes()).hexdigest() if meta.is_file() else None
    return {'name': Path(path).name, 'metadata_sha256': digest}
