"""The residual stage: predictor window, the paper's Eq. 21 yaw rate, residuals and the threshold.

Residual channels (measured minus predicted, :data:`~rudder_fd.chain.threshold.CHANNELS`):
pitch and roll (rad), yaw acceleration (rad/s^2) and yaw rate (rad/s). The yaw rate is the
paper's Eq. 21 over a sliding window anchored on the measured rate ``T`` seconds back,
``r_pred(t) = r(t - T) + sum r_dot_pred dt``, so its residual is the yaw-acceleration residual
integrated over the window.

The threshold is Eq. 16, ``1.96 sigma + sensor term``, where training fitted it with a
model band that grows with the manoeuvre, ``1.96 (s0 + s1 a(t))`` (:func:`~rudder_fd.chain.threshold.fit_growth`,
``a`` the :attr:`ResidualEngine.activity`): the sensor term (Eq. 14-15 plus the
measured outputs' own accuracy) needs the predictor's Jacobian, computed by autograd once the
window is full and then every ``sensitivity_period_s``; before the window is full there is
no threshold (inf), so no tick before that can alarm.
"""
from __future__ import annotations

from collections import deque
from typing import Any, Protocol

import numpy as np

from rudder_fd.chain.features import FEATURE_NAMES, TickFeatures
from rudder_fd.chain.threshold import ThresholdCalibration, adaptive_threshold, sensor_accuracy_term


class Predictor(Protocol):
    """What the residual stage needs of a model (TorchScript LSTM or RLS)."""

    metadata: dict[str, Any]

    def predict_window(self, x: np.ndarray) -> np.ndarray: ...

    def sensitivity(self, x: np.ndarray) -> np.ndarray: ...


class ResidualEngine:
    """Per tick: (measured, predicted, residual, threshold), each (4,) in CHANNELS order.

    Parameters
    ----------
    model : the predictor
    calibration : healthy-residual statistics, or None (threshold inf: training's first pass)
    rate_hz : monitor rate
    window : predictor window (ticks)
    yaw_rate_window_s : the T of Eq. 21 (s)
    sensitivity_period_s : how often the sensor term is recomputed (s)
    kappa_out : (4,) accuracy of the measured pitch, roll, yaw acceleration and yaw rate
    """

    def __init__(self, model: Predictor, calibration: ThresholdCalibration | None, rate_hz: float,
                 window: int, yaw_rate_window_s: float, sensitivity_period_s: float,
                 kappa_out: np.ndarray) -> None:
        self.model = model
        self.calibration = calibration
        self.window = window
        self.dt = 1.0 / rate_hz
        self._n_yaw = max(1, round(yaw_rate_window_s * rate_hz))
        self._sens_every = max(1, round(sensitivity_period_s * rate_hz))
        self._kappa_out = np.asarray(kappa_out, dtype=float)
        rel = None if calibration is None else calibration.z * np.asarray(calibration.relative, dtype=float)
        self._relative = rel if rel is not None and np.any(rel > 0) else None
        self._x = np.zeros((window, len(FEATURE_NAMES)))
        self._i_ur = FEATURE_NAMES.index('ur')
        self.reset()

    def reset(self) -> None:
        """Forget the windows; no threshold until the predictor window is full again."""
        self._filled = 0
        self._yaw_res: deque[float] = deque(maxlen=self._n_yaw)
        self._yaw_pred: deque[float] = deque(maxlen=self._n_yaw)
        self.activity = np.zeros(4)
        """The last tick's activity per channel: 0 for pitch; for roll the turn's ``|u r|``
        (m/s * rad/s, the regressor that drives a turn's heel); ``|predicted yaw acceleration|``
        (rad/s^2) and its integral over the yaw-rate window (rad/s)."""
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
        acc = abs(float(pred3[2]))
        self._yaw_pred.append(acc)
        yaw_rate_res = self.dt * sum(self._yaw_res)
        self.activity = np.array([0.0, abs(float(tf.x[self._i_ur])), acc, self.dt * sum(self._yaw_pred)])
        measured = np.array([tf.y[0], tf.y[1], tf.y[2], tf.r])
        predicted = np.array([pred3[0], pred3[1], pred3[2], tf.r - yaw_rate_res])
        residual = measured - predicted
        if self.calibration is not None and self._filled >= self.window:
            if self._sens_countdown == 0:
                # the threshold only changes with the sensor term, every sensitivity period
                self._threshold = adaptive_threshold(self.calibration, self.sensor_term(xw, tf.kappa))
                self._sens_countdown = self._sens_every
            self._sens_countdown -= 1
            if self._relative is not None:
                return measured, predicted, residual, self._threshold + self._relative * self.activity
        return measured, predicted, residual, self._threshold

    def sensor_term(self, xw: np.ndarray, kappa: np.ndarray) -> np.ndarray:
        """(4,) sensor part of the threshold for a full window ``xw`` (Eq. 14-15 plus kappa_out)."""
        sens = self.model.sensitivity(xw)                      # (3, F)
        term3 = sensor_accuracy_term(sens, kappa, np.zeros(3))
        return np.array([term3[0], term3[1], term3[2], term3[2] * self._n_yaw * self.dt]) + self._kappa_out
