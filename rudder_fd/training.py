"""Training on a vehicle's own healthy bags: features, predictor, threshold and current model.

``train_model`` is what ``rudder-fd train`` does:

1. every bag is read through the same synchronizer and feature front end as the monitor
   (so training and monitoring see the same denoising, derivatives and regressors), cut
   into contiguous segments at resets and stale inputs;
2. the predictor is fitted: SVD-LSTM (denoised features, the paper's method), LSTM (raw
   features) or RLS (raw features, forgetting factor);
3. the threshold is calibrated on the held-out tail of every segment (the predictor's
   validation data): residuals of all four channels through the monitor's own residual
   engine, 1.96 sigma (Eq. 13), Lilliefors check (Algorithm 1);
4. the fin-current load model is fitted on all healthy ticks;
5. model file (TorchScript) and metadata JSON are written.
"""
from __future__ import annotations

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
from rudder_fd.bag.samples import BagSamples
from rudder_fd.chain.detectors import fit_current_model
from rudder_fd.errors import BagError, RudderFdError
from rudder_fd.chain.features import FEATURE_NAMES, TARGETS, FeatureFrontEnd
from rudder_fd.chain.monitor import CHANNELS, MonitorConfig, ResidualEngine
from rudder_fd.samples import Sample
from rudder_fd.sim.vehicle import Vehicle
from rudder_fd.chain.synchronizer import Synchronizer
from rudder_fd.chain.threshold import calibrate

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

    def __len__(self) -> int:
        return self.t.shape[0]

    def tail(self, start: int) -> Segment:
        return Segment(*(getattr(self, f)[start:] for f in
                         ('t', 'x', 'kappa', 'y', 'r', 'speed', 'commands', 'currents')))


def extract_segments(samples: Iterable[Sample], vehicle: Vehicle, *, rate_hz: float = 10.0,
                     denoise: bool = True, min_ticks: int = 50) -> list[Segment]:
    """Run samples through the synchronizer and front end; cut at resets and stale inputs.

    Warm-up ticks after every cut are left out, and so are segments shorter than
    ``min_ticks``.
    """
    sync = Synchronizer(rate_hz)
    front = FeatureFrontEnd(rate_hz, vehicle.sensors, denoise=denoise)
    segments: list[Segment] = []
    rows: list[Any] = []

    def close() -> None:
        if len(rows) >= min_ticks:
            segments.append(Segment(
                np.array([r.t for r in rows]), np.array([r.x for r in rows]),
                np.array([r.kappa for r in rows]), np.array([r.y for r in rows]),
                np.array([r.r for r in rows]), np.array([r.speed for r in rows]),
                np.array([r.commands for r in rows]), np.array([r.currents for r in rows])))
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


def bag_segments(paths: Sequence[Path], vehicle: Vehicle, *, rate_hz: float, denoise: bool) -> list[Segment]:
    """Segments of every bag in ``paths`` (each bag starts a new segment)."""
    out: list[Segment] = []
    for path in paths:
        with open_bag(path) as bag:
            out.extend(extract_segments(BagSamples(bag), vehicle, rate_hz=rate_hz, denoise=denoise))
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


def _residuals(model: Any, calibration_segments: Sequence[Segment], rate_hz: float, window: int,
               kappa_out: np.ndarray) -> list[np.ndarray]:
    """Per segment, (N_i, 4) residuals of the monitor's residual engine (after its warm-up)."""
    out = []
    for seg in calibration_segments:
        engine = ResidualEngine(model, None, rate_hz, window, MonitorConfig().yaw_rate_window_s, 1e9,
                                kappa_out)
        rows = []
        for i in range(len(seg)):
            _, _, res, _ = engine.push(_TickView(seg, i))
            if engine.ready:
                rows.append(res)
        if rows:
            out.append(np.array(rows))
    return out


CUSUM_MARGIN = 1.5
"""The CUSUM alarm level is this many times the largest statistic seen on held-out healthy data."""


def calibrate_cusum(residuals: Sequence[np.ndarray], band: np.ndarray, *, drift: float = 0.5,
                    z_clip: float = 8.0, floor: float = 8.0) -> dict[str, Any]:
    """Alarm level h of the CUSUM, per channel, from held-out healthy residuals.

    Runs the detector without an alarm level over ``residual / band`` of every segment and
    sets ``h_c = max(floor, CUSUM_MARGIN * largest statistic of channel c)``: the healthy data
    seen in training then never alarms, with margin for what it did not show. Per channel,
    because the channels differ: pitch during depth changes is predicted far worse than roll.
    """
    from rudder_fd.chain.detectors import CusumDetector

    peak = np.zeros(4)
    for seg in residuals:
        det = CusumDetector(channels=4, drift=drift, h=1e12, z_clip=z_clip)   # never alarms or caps
        for row in seg / band:
            det.update(row)
            peak = np.maximum(peak, np.maximum(det.g_pos, det.g_neg))
    h = np.maximum(floor, CUSUM_MARGIN * peak)
    return {'h': [float(v) for v in h], 'drift': drift, 'z_clip': z_clip,
            'healthy_peak': [float(v) for v in peak],
            'margin': CUSUM_MARGIN, 'channels': list(CHANNELS)}


class _TickView:
    """A row of a segment seen as a TickFeatures (the residual engine reads these fields)."""

    __slots__ = ('t', 'x', 'kappa', 'y', 'r', 'speed', 'commands', 'currents', 'flow')

    def __init__(self, seg: Segment, i: int) -> None:
        self.t, self.x, self.kappa, self.y = seg.t[i], seg.x[i], seg.kappa[i], seg.y[i]
        self.r, self.speed, self.commands, self.currents = seg.r[i], seg.speed[i], seg.commands[i], seg.currents[i]
        self.flow = np.zeros(4)


def train_model(bags: Sequence[Path], out: Path, vehicle: Vehicle, *, method: Method = Method.SVD_LSTM,
                epochs: int = 500, seed: int = 0, rate_hz: float = 10.0, window: int = 20,
                val_fraction: float = 0.2, progress: bool | Callable[..., None] = True) -> TrainSummary:
    """Fit, calibrate and save a model from healthy bags; see the module docstring."""
    import time

    from rudder_fd.chain.predictor import RlsModel, load_model, save_model, train_lstm
    from rudder_fd.chain.threshold import ThresholdCalibration

    start = time.perf_counter()
    if not bags:
        raise BagError('no --bag given: training needs at least one healthy bag')
    segments = bag_segments(bags, vehicle, rate_hz=rate_hz, denoise=method.denoise)
    if not segments:
        raise BagError('the bags hold no usable stretch of data (all inputs present, none stale)')
    pairs = [(s.x, s.y) for s in segments]
    if method is Method.RLS:
        trained: Any = RlsModel(FEATURE_NAMES, window=window)
        trained.fit(pairs, val_fraction=val_fraction)
        warnings: tuple[str, ...] = ()
    else:
        trained = train_lstm(pairs, FEATURE_NAMES, window=window, epochs=epochs, seed=seed,
                             val_fraction=val_fraction, progress=progress)
        warnings = trained.warnings
    cut = [int(math.floor(len(s) * (1.0 - val_fraction))) for s in segments]
    calib_segments = [s.tail(c) for s, c in zip(segments, cut) if len(s) - c > window + 30]
    meta: dict[str, Any] = {
        'method': method.value, 'vehicle': vehicle.name, 'rate_hz': rate_hz, 'window': window,
        'denoise': method.denoise, 'svd': {'window': 12, 'rank': 6, 'span': 36},
        'target_names': list(TARGETS), 'channels': list(CHANNELS),
        'provenance': {'rudder_fd': __version__, 'bags': [_bag_id(p) for p in bags],
                       'epochs': epochs if method is not Method.RLS else None, 'seed': seed,
                       'val_fraction': val_fraction},
    }
    out.parent.mkdir(parents=True, exist_ok=True)
    save_model(out, trained, meta)
    model = load_model(out)
    front = FeatureFrontEnd(rate_hz, vehicle.sensors, denoise=method.denoise)
    per_segment = _residuals(model, calib_segments, rate_hz, window, front.kappa_out)
    res = np.concatenate(per_segment) if per_segment else np.zeros((0, 4))
    if res.shape[0] < 100:
        raise RudderFdError(f'only {res.shape[0]} held-out ticks to calibrate the threshold; '
                            'give longer healthy bags')
    calib: ThresholdCalibration = calibrate(res)
    all_currents = np.concatenate([s.currents for s in segments])
    current_model = fit_current_model(all_currents, np.concatenate([s.commands for s in segments]),
                                      np.concatenate([s.speed for s in segments]), rate_hz=rate_hz)
    meta['threshold'] = calib.to_dict()
    meta['cusum'] = calibrate_cusum(per_segment, 1.96 * np.asarray(calib.sigma) + front.kappa_out)
    meta['current_model'] = current_model.to_dict()
    metrics = {name: {'mae': float(np.mean(np.abs(res[:, i]))),
                      'rmse': float(np.sqrt(np.mean(res[:, i] ** 2)))} for i, name in enumerate(CHANNELS)}
    meta['validation'] = metrics
    save_model(out, trained, meta)
    return TrainSummary(out, method, sum(cut), sum(len(s) - c for s, c in zip(segments, cut)), metrics,
                        dict(zip(CHANNELS, map(float, calib.sigma))),
                        dict(zip(CHANNELS, map(float, calib.lilliefors_p))),
                        time.perf_counter() - start, tuple(warnings))


def _bag_id(path: Path) -> dict[str, Any]:
    """A bag's name and the sha256 of its metadata.yaml (provenance without absolute paths)."""
    meta = Path(path) / 'metadata.yaml'
    digest = hashlib.sha256(meta.read_bytes()).hexdigest() if meta.is_file() else None
    return {'name': Path(path).name, 'metadata_sha256': digest}
