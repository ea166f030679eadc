"""Adaptive threshold of the paper's section 3.4 (Algorithm 1, Eq. 13-16).

The paper's threshold of a residual channel has two parts:

* the prediction-model error, ``z * sigma`` with ``sigma`` the population standard deviation
  of the healthy residuals (Eq. 13) and ``z = 1.96`` for a 95 % confidence interval;
* the sensor-accuracy term, the first-order propagation of the input sensors' accuracies
  through the predictor, ``sum_i |dy/dx_i kappa_i|`` (Eq. 14-15), to which we add the accuracy
  of the measured output itself (see :func:`sensor_accuracy_term`).

``lambda_max = z sigma + sensor term`` (Eq. 16). Algorithm 1 checks with a Lilliefors test
that the healthy residuals are close to normal, which is what makes ``1.96 sigma`` a 95 % band;
the verdict is stored with the calibration so a user can see when it does not hold.

Beyond the paper, where training fits it, the model band grows with the manoeuvre: ``z (s0 +
s1 a(t))`` instead of ``z sigma`` (:func:`fit_growth`; ``s0`` and ``s1`` fitted on held-out
healthy residuals and stored in the model; ``a`` the channel's activity,
:attr:`~rudder_fd.chain.residuals.ResidualEngine.activity`: for roll the turn's ``|u r|``, for
the yaw channels the predicted yaw acceleration). A small LSTM misses a share of a hard
turn's yaw acceleration (on the healthy missions about a fifth) and of its heel, and nothing of
a straight leg's: one ``sigma`` pooled over turns and straight legs is too narrow in the turns
and too wide on the straight legs. Development data, roll-held REMUS 100 in rough zigzags:
107 false diagnoses in 4 h with the constant band, none with the growing one; with ``s0`` as
its base instead of the pooled sigma, the same variant's development faults were found as
before (58 of 88) after training on missions with harder manoeuvres had widened the pooled
sigma (measured with s0 floored at half the pooled sigma, which raised roll's base by 3 %;
the code uses s0 as fitted).

Residual channels, in this order everywhere: :data:`CHANNELS` -- pitch and roll (rad), yaw
angular acceleration (rad/s^2) and yaw rate (rad/s, the paper's Eq. 21), each measured minus
predicted.
"""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Final

import numpy as np
from scipy import stats

from rudder_fd.errors import ModelError

CHANNELS: Final[tuple[str, ...]] = ('pitch', 'roll', 'yaw_acc', 'yaw_rate')
"""Residual channels (measured minus predicted): rad, rad, rad/s^2, rad/s."""

Z_95: Final[float] = 1.96
"""Two-sided 95 % normal quantile, the paper's ``z`` (section 3.4)."""

NORMAL_P: Final[float] = 0.05
"""Algorithm 1: a channel is taken as normal when the Lilliefors test gives ``p > 0.05``."""

LILLIEFORS_MAX_SAMPLES: Final[int] = 1000
"""Samples the Lilliefors test looks at; longer series are subsampled evenly (deterministic)."""

LILLIEFORS_MC_SAMPLES: Final[int] = 999
"""Monte Carlo draws of the null distribution (p resolution 1 / 1000)."""

LILLIEFORS_SEED: Final[int] = 20230417
"""Seed of the Monte Carlo null distribution, so a calibration is reproducible bit for bit."""


def lilliefors(x: Sequence[float] | np.ndarray, *, max_samples: int = LILLIEFORS_MAX_SAMPLES,
               n_mc_samples: int = LILLIEFORS_MC_SAMPLES,
               seed: int = LILLIEFORS_SEED) -> tuple[float, float]:
    """Lilliefors test for normality with estimated mean and variance (MATLAB ``lillietest``).

    The statistic is the Kolmogorov-Smirnov distance between the empirical distribution of
    ``x`` and the normal distribution with its sample mean and sample standard deviation
    (``ddof=1``, as Lilliefors and MATLAB); its null distribution is drawn by Monte
    Carlo with the parameters re-fitted on every draw, which is exactly Lilliefors' test
    (``scipy.stats.goodness_of_fit(norm, x, statistic='ks')``), with a fixed seed.

    A series longer than ``max_samples`` is subsampled at evenly spaced indices. That keeps
    the test fast on hours of residuals, and spacing the samples out also thins the serial
    correlation of a residual time series, which the test assumes away (independent samples).

    Parameters
    ----------
    x : (N,) array_like, N >= 5, finite
    max_samples : largest number of samples tested
    n_mc_samples : Monte Carlo draws of the null distribution
    seed : seed of those draws

    Returns
    -------
    statistic : KS distance to the fitted normal, in [0, 1]
    p_value : in (0, 1]; small means "not normal"

    Raises
    ------
    ValueError
        ``x`` is not one-dimensional, has fewer than 5 samples, is not finite or is constant.
    """
    data = np.asarray(x, dtype=float)
    if data.ndim != 1:
        raise ValueError(f'lilliefors: x must be one-dimensional, got shape {data.shape}')
    if data.size < 5:
        raise ValueError(f'lilliefors: need at least 5 samples, got {data.size}')
    if not np.all(np.isfinite(data)):
        raise ValueError('lilliefors: x contains NaN or infinite values')
    if max_samples < 5:
        raise ValueError(f'lilliefors: max_samples must be >= 5, got {max_samples}')
    if np.ptp(data) == 0.0:
        raise ValueError('lilliefors: x is constant; normality is undefined')
    if data.size > max_samples:
        data = data[np.linspace(0, data.size - 1, max_samples).round().astype(int)]
    res = stats.goodness_of_fit(stats.norm, data, statistic='ks', n_mc_samples=n_mc_samples,
                                rng=np.random.default_rng(seed))
    return float(res.statistic), float(res.pvalue)


@dataclass(frozen=True)
class ThresholdCalibration:
    """Healthy-residual statistics per channel (Algorithm 1 and Eq. 13).

    Attributes
    ----------
    channels : channel names, :data:`CHANNELS` unless calibrated otherwise
    mean : (C,) mean healthy residual per channel (channel units)
    sigma : (C,) population standard deviation of the healthy residual, Eq. 13
    z : confidence multiplier of the model-error band (1.96 for 95 %)
    lilliefors_p : (C,) p-value of the Lilliefors test per channel
    normal : (C,) Algorithm 1's verdict per channel: ``h = 0 and p > 0.05``
    n_samples : number of residual rows the statistics were computed from
    relative : (C,) growth of the residual's sigma with the channel's activity (see
        :func:`fit_growth`); zeros: the paper's constant band
    base : (C,) where a growth is fitted, the residual's sigma at zero activity (the fit's
        intercept ``s0``); the band is then ``z (s0 + s1 a)`` instead of ``z sigma``. Zero
        (also every model calibrated before it): the pooled ``sigma``
    """

    channels: tuple[str, ...]
    mean: tuple[float, ...]
    sigma: tuple[float, ...]
    z: float
    lilliefors_p: tuple[float, ...]
    normal: tuple[bool, ...]
    n_samples: int
    relative: tuple[float, ...] = ()
    base: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        n = len(self.channels)
        for name in ('relative', 'base'):
            values = tuple(float(v) for v in getattr(self, name))
            object.__setattr__(self, name, values if values else (0.0,) * n)
            if any(not (math.isfinite(v) and v >= 0) for v in getattr(self, name)):
                raise ValueError(f'ThresholdCalibration: {name} must be finite and >= 0, got {getattr(self, name)}')
        for name in ('mean', 'sigma', 'lilliefors_p', 'normal', 'relative', 'base'):
            if len(getattr(self, name)) != n:
                raise ValueError(f'ThresholdCalibration: {name} has {len(getattr(self, name))} '
                                 f'values for {n} channels')
        if any(b > 0 and g == 0 for b, g in zip(self.base, self.relative)):
            raise ValueError(f'ThresholdCalibration: a base only goes with a growth (relative > 0), got base '
                             f'{self.base} and relative {self.relative}')
        if not (math.isfinite(self.z) and self.z > 0):
            raise ValueError(f'ThresholdCalibration: z must be > 0, got {self.z}')
        if any(not (math.isfinite(s) and s >= 0) for s in self.sigma):
            raise ValueError(f'ThresholdCalibration: sigma must be finite and >= 0, got {self.sigma}')

    @property
    def model_band(self) -> np.ndarray:
        """(C,) constant model-error part of the threshold (channel units): ``z * sigma``, or
        ``z * base`` where a base is fitted; the part that grows with the manoeuvre is
        ``z * relative * activity``, added per tick by the residual engine."""
        base = np.asarray(self.base)
        return self.z * np.where(base > 0, base, np.asarray(self.sigma))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready mapping (plain lists, floats, bools) for a model's metadata."""
        return {
            'channels': list(self.channels),
            'mean': [float(v) for v in self.mean],
            'sigma': [float(v) for v in self.sigma],
            'z': float(self.z),
            'lilliefors_p': [float(v) for v in self.lilliefors_p],
            'normal': [bool(v) for v in self.normal],
            'n_samples': int(self.n_samples),
            'relative': [float(v) for v in self.relative],
            'base': [float(v) for v in self.base],
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> ThresholdCalibration:
        """Inverse of :meth:`to_dict`.

        Raises
        ------
        ModelError
            a key is missing or a value has the wrong type or length.
        """
        try:
            return cls(channels=tuple(str(c) for c in data['channels']),
                       mean=tuple(float(v) for v in data['mean']),
                       sigma=tuple(float(v) for v in data['sigma']),
                       z=float(data['z']),
                       lilliefors_p=tuple(float(v) for v in data['lilliefors_p']),
                       normal=tuple(bool(v) for v in data['normal']),
                       n_samples=int(data['n_samples']),
                       relative=tuple(float(v) for v in data.get('relative', ())),
                       base=tuple(float(v) for v in data.get('base', ())))
        except KeyError as exc:
            raise ModelError(f'threshold calibration: missing key {exc.args[0]!r}') from None
        except (TypeError, ValueError) as exc:
            raise ModelError(f'threshold calibration: {exc}') from None


def calibrate(residuals: np.ndarray, z: float = Z_95,
              channels: Sequence[str] = CHANNELS) -> ThresholdCalibration:
    """Calibrate the model-error part of the threshold on healthy residuals.

    Parameters
    ----------
    residuals : (N, C) healthy residuals, measured minus predicted, channel units; N >= 5
    z : confidence multiplier (1.96: 95 %)
    channels : names of the C columns

    Returns
    -------
    ThresholdCalibration with per-channel mean, population sigma (Eq. 13) and the
    Lilliefors verdict of Algorithm 1.

    Raises
    ------
    ValueError
        wrong shape, fewer than 5 rows, non-finite values, or ``z <= 0``.
    """
    r = np.asarray(residuals, dtype=float)
    names = tuple(channels)
    if r.ndim != 2 or r.shape[1] != len(names):
        raise ValueError(f'calibrate: residuals must have shape (N, {len(names)}), got {r.shape}')
    if r.shape[0] < 5:
        raise ValueError(f'calibrate: need at least 5 residual rows, got {r.shape[0]}')
    if not np.all(np.isfinite(r)):
        raise ValueError('calibrate: residuals contain NaN or infinite values; drop those rows first')
    if not (math.isfinite(z) and z > 0):
        raise ValueError(f'calibrate: z must be > 0, got {z}')
    mean = r.mean(axis=0)
    sigma = r.std(axis=0, ddof=0)  # Eq. 13: population standard deviation (divide by N)
    p_values = []
    for c in range(len(names)):
        p_values.append(lilliefors(r[:, c])[1] if sigma[c] > 0 else 0.0)
    return ThresholdCalibration(channels=names, mean=tuple(float(v) for v in mean),
                                sigma=tuple(float(v) for v in sigma), z=float(z),
                                lilliefors_p=tuple(float(p) for p in p_values),
                                normal=tuple(bool(p > NORMAL_P) for p in p_values),
                                n_samples=int(r.shape[0]))


def sensor_accuracy_term(sensitivity: np.ndarray, kappa: np.ndarray,
                         kappa_out: np.ndarray) -> np.ndarray:
    """Sensor-accuracy part of the threshold, Eq. 15 plus the measured output's own accuracy.

    ``term[c] = sum_i |dy_c/dx_i * kappa_i| + kappa_out[c]``.

    The first part is the paper's Eq. 15: the worst-case first-order change of the predicted
    output when every input is off by its sensor accuracy. The ``kappa_out`` part is our
    addition: the residual is *measured minus predicted*, so the accuracy of the sensor that
    measures the output (the AHRS attitude for pitch and roll, the gyro for yaw rate, its
    derivative for yaw acceleration) bounds the measured side the same way and belongs in the
    band too.

    Parameters
    ----------
    sensitivity : (..., C, F) derivative of each predicted output with respect to each input
        feature, ``dy_c/dx_i`` (output units per input unit); leading batch axes allowed
    kappa : (..., F) accuracy of each input feature (input units, >= 0), e.g. 2 % of speed
        for DVL velocities; broadcast against ``sensitivity``'s batch axes
    kappa_out : (C,) accuracy of each measured output (output units, >= 0)

    Returns
    -------
    (..., C) array, output units
    """
    s = np.asarray(sensitivity, dtype=float)
    k = np.asarray(kappa, dtype=float)
    k_out = np.asarray(kappa_out, dtype=float)
    if s.ndim < 2:
        raise ValueError(f'sensor_accuracy_term: sensitivity must be (..., C, F), got shape {s.shape}')
    if k.ndim < 1 or k.shape[-1] != s.shape[-1]:
        raise ValueError(f'sensor_accuracy_term: kappa must have {s.shape[-1]} features '
                         f'(last axis), got shape {k.shape}')
    if k_out.shape != (s.shape[-2],):
        raise ValueError(f'sensor_accuracy_term: kappa_out must have shape ({s.shape[-2]},), '
                         f'got {k_out.shape}')
    if np.any(k < 0) or np.any(k_out < 0):
        raise ValueError('sensor_accuracy_term: accuracies kappa and kappa_out must be >= 0')
    return np.abs(s * k[..., None, :]).sum(axis=-1) + k_out


def fit_growth(residuals: np.ndarray, activity: np.ndarray) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Per channel, the healthy residual's sigma at rest and how it grows with the channel's activity.

    A predictor errs in proportion to what it predicts: it misses a share of a hard
    manoeuvre's acceleration, nothing of a straight leg's. Model ``sigma(t) = s0 + s1 a(t)``,
    ``a`` the channel's activity (:attr:`~rudder_fd.chain.residuals.ResidualEngine.activity`),
    fitted by least squares on ``|e| sqrt(pi / 2)`` (for a normal ``e``, ``E|e| = sigma
    sqrt(2 / pi)``). Returns ``(s0, s1)`` per channel: both 0 where the channel has no
    activity that varies or the fit does not grow with it (the band stays the paper's ``z
    sigma``); ``s0 = 0`` with ``s1 > 0`` where the intercept is not positive (the band is
    then ``z (sigma + s1 a)``: the pooled sigma as its base).

    residuals : (N, C) healthy residuals minus their mean
    activity : (N, C) the activity of each tick and channel (>= 0)
    """
    r = np.abs(np.asarray(residuals, dtype=float)) * math.sqrt(math.pi / 2.0)
    a = np.asarray(activity, dtype=float)
    if r.shape != a.shape or r.ndim != 2:
        raise ValueError(f'fit_growth: residuals {r.shape} and activity {a.shape} must be the same (N, C)')
    s0, s1 = [], []
    for c in range(r.shape[1]):
        ac = a[:, c]
        if r.shape[0] < 5 or not np.ptp(ac) > 0:       # no activity, or none that varies: nothing to fit
            s0.append(0.0)
            s1.append(0.0)
            continue
        design = np.stack([np.ones_like(ac), ac], axis=1)
        (intercept, slope), *_ = np.linalg.lstsq(design, r[:, c], rcond=None)
        s1.append(float(max(0.0, slope)))
        s0.append(float(intercept) if slope > 0 and intercept > 0 else 0.0)
    return tuple(s0), tuple(s1)


def adaptive_threshold(calib: ThresholdCalibration, sensor_term: np.ndarray) -> np.ndarray:
    """Adaptive threshold ``lambda_max = z sigma + sensor term`` (Eq. 16), per channel.

    Parameters
    ----------
    calib : healthy-residual calibration (C channels)
    sensor_term : (..., C) sensor-accuracy term from :func:`sensor_accuracy_term`, >= 0

    Returns
    -------
    (..., C) threshold, channel units; a residual ``r`` is outside when
    ``|r - mean| > threshold``.
    """
    term = np.asarray(sensor_term, dtype=float)
    if term.ndim < 1 or term.shape[-1] != len(calib.channels):
        raise ValueError(f'adaptive_threshold: sensor_term must end in {len(calib.channels)} '
                         f'channels, got shape {term.shape}')
    return calib.model_band + term
