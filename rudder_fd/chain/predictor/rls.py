"""Recursive least squares baseline of the paper's Table 5 ("RLS").

Per output channel ``k`` the model is linear in the features of the *current* step,

    y_k = theta_k^T x + b_k,

fitted by exponentially weighted recursive least squares with forgetting factor ``lambda``
over the last steps of the training windows, in time order, then frozen. The recursion runs
on z-scored features (numerical conditioning; the three channels share the gain because
``P`` depends on the regressors only) and ``theta``, ``b`` are converted back to physical
units. Features that are constant on the training data carry no information: their
coefficient is 0 and they are kept out of the recursion (no covariance wind-up).

    k = P phi / (lambda + phi^T P phi),   Theta <- Theta + k (y - Theta^T phi)^T,
    P <- (P - k phi^T P) / lambda,        phi = [z; 1],  P_0 = delta I.

With ``lambda = 1`` this is ridge-regularized least squares with penalty ``1 / delta``.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
import torch
from torch import Tensor, nn

from rudder_fd.chain.predictor.dataset import (
    TARGET_NAMES, ChannelMetrics, Segment, channel_metrics, check_segments, split_by_time,
    window_ends)
from rudder_fd.chain.predictor.lstm import STD_FLOOR


class AffineModel(nn.Module):
    """TorchScript-able ``y = theta x_last + b`` so RLS models load like the LSTM ones.

    Parameters
    ----------
    theta : (3, F) ndarray
        Coefficients, target units per feature unit.
    bias : (3,) ndarray
        Offsets, target units.
    window : int
        Window length the caller feeds; only the last step is used.
    """

    def __init__(self, theta: np.ndarray, bias: np.ndarray, window: int) -> None:
        super().__init__()
        self.window: int = int(window)
        self.n_features: int = int(theta.shape[1])
        self.register_buffer('theta', torch.as_tensor(np.asarray(theta, dtype=np.float64)))
        self.register_buffer('bias', torch.as_tensor(np.asarray(bias, dtype=np.float64)))

    def forward(self, x: Tensor) -> Tensor:
        """``x (B, W', F)`` float64 -> ``(B, 3)``, using ``x[:, -1]`` only."""
        return x[:, -1] @ self.theta.t() + self.bias


@dataclass(frozen=True)
class RlsFit:
    """Outcome of :meth:`RlsModel.fit`: Eq. 20 metrics on the validation steps, counts, notes."""

    metrics: tuple[ChannelMetrics, ...]
    n_train: int
    n_val: int
    warnings: tuple[str, ...]


class RlsModel:
    """RLS linear predictor of pitch, roll and yaw angular acceleration (Table 5 baseline).

    Parameters
    ----------
    feature_names : sequence of str
        ``F`` names, one per feature column.
    forgetting : float
        ``lambda`` in (0, 1]; 1 (default) weighs all samples equally. The model is frozen
        after fitting, so with ``lambda < 1`` it would mostly fit the last training mission
        (0.999 forgets within ~100 s at 10 Hz) and extrapolate badly to the others.
    delta : float
        Initial covariance ``P_0 = delta I`` (z-scored units).
    window : int
        The LSTM window ``W``: fitting uses the same window ends as :func:`train_lstm`, so
        both see the same samples; prediction uses the current step only.
    """

    def __init__(self, feature_names: Sequence[str], *, forgetting: float = 1.0,
                 delta: float = 1e6, window: int = 20) -> None:
        if not 0.0 < forgetting <= 1.0:
            raise ValueError(f'forgetting must be in (0, 1], got {forgetting}')
        if delta <= 0:
            raise ValueError(f'delta must be > 0, got {delta}')
        if window < 1:
            raise ValueError(f'window must be >= 1, got {window}')
        self.feature_names = tuple(str(n) for n in feature_names)
        self.target_names = TARGET_NAMES
        self.forgetting = float(forgetting)
        self.delta = float(delta)
        self.window: int = int(window)
        self.theta = np.zeros((len(TARGET_NAMES), len(self.feature_names)))
        self.bias = np.zeros(len(TARGET_NAMES))
        self.fitted = False

    def fit(self, segments: Sequence[Segment | tuple[np.ndarray, np.ndarray]], *,
            val_fraction: float = 0.2) -> RlsFit:
        """Run the recursion over the training steps (time order), then freeze.

        Parameters
        ----------
        segments : sequence of (x (N_i, F), y (N_i, 3))
            As for :func:`train_lstm`; split in time the same way.
        val_fraction : float
            Last share of each segment kept for the returned validation metrics.
        """
        segs = check_segments(segments, len(self.feature_names))
        split = split_by_time(segs, self.window, val_fraction)
        x, y, ends = window_ends(split.train, self.window)
        if ends.size == 0:
            raise ValueError(f'no training step: every segment is shorter than {self.window}')
        xs, ys = x[ends], y[ends]
        mean = xs.mean(axis=0)
        std = xs.std(axis=0)
        active = std >= STD_FLOOR
        z = (xs[:, active] - mean[active]) / std[active]
        phi = np.hstack([z, np.ones((z.shape[0], 1))])
        gain_theta = self._recursion(phi, ys)
        self.theta = np.zeros((len(TARGET_NAMES), len(self.feature_names)))
        self.theta[:, active] = (gain_theta[:-1] / std[active, None]).T
        self.bias = gain_theta[-1] - self.theta[:, active] @ mean[active]
        self.fitted = True
        xv, yv, ends_v = window_ends(split.val, self.window)
        notes = list(split.warnings)
        if ends_v.size == 0:
            notes.append('no validation step: metrics are on the training steps')
            metrics = channel_metrics(ys, self.predict_batch(xs))
        else:
            metrics = channel_metrics(yv[ends_v], self.predict_batch(xv[ends_v]))
        return RlsFit(metrics, int(ends.size), int(ends_v.size), tuple(notes))

    def _recursion(self, phi: np.ndarray, y: np.ndarray) -> np.ndarray:
        """RLS over rows of ``phi (N, D)`` and ``y (N, 3)``; returns ``Theta (D, 3)``."""
        lam = self.forgetting
        dim = phi.shape[1]
        p_mat = np.eye(dim) * self.delta
        theta = np.zeros((dim, y.shape[1]))
        for i in range(phi.shape[0]):
            f = phi[i]
            pf = p_mat @ f
            gain = pf / (lam + f @ pf)
            theta += np.outer(gain, y[i] - f @ theta)
            p_mat = (p_mat - np.outer(gain, pf)) / lam
            p_mat = 0.5 * (p_mat + p_mat.T)
        return theta

    def predict(self, x: np.ndarray) -> np.ndarray:
        """``x (F,)`` features of one step -> ``(3,)`` pitch (rad), roll (rad), yaw acc (rad/s^2)."""
        return self.theta @ np.asarray(x, dtype=np.float64) + self.bias

    def predict_batch(self, x: np.ndarray) -> np.ndarray:
        """``x (N, F)`` -> ``(N, 3)``."""
        return np.asarray(x, dtype=np.float64) @ self.theta.T + self.bias

    def sensitivity(self) -> np.ndarray:
        """``d y / d x`` = ``theta (3, F)``, constant (Eq. 14-16 sensor-accuracy term)."""
        return self.theta.copy()

    def to_module(self) -> AffineModel:
        """The frozen model as a scriptable module (float64) for :func:`save_model`."""
        return AffineModel(self.theta, self.bias, self.window)
