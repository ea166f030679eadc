"""The LSTM predictor of the paper (section 3.2, Eq. 10, Table 3) and its training.

The network sees the last ``W`` feature vectors (the Eq. 5 / Eq. 9 regressors, optionally
SVD-denoised by the caller) and predicts pitch angle, roll angle and yaw angular acceleration at
the last step: ``LSTM(F -> 7)`` -> last hidden state -> ``Linear(7 -> 3)`` (Table 3: one hidden
layer of 7 units, output size 3). Inputs and outputs are z-scored with training statistics and
the normalization is part of the module (buffers), so the module maps physical units to
physical units and survives ``torch.jit.script`` unchanged.

Training follows Table 3: Adam, learning rate 0.001, L2 regularization 0.01, 500 epochs, MSE on
normalized outputs. The L2 term is Adam's (coupled) ``weight_decay``, i.e. ``0.01 w`` added to
the gradient of every weight matrix, the same as a ``0.005 |w|^2`` loss term. Biases and the
normalization buffers are not decayed; Table 3's option names match MATLAB's
``trainingOptions``, whose LSTM layers default to ``BiasL2Factor = 0``.

Beyond Table 3, training can restart from several seeds and keep the run of lowest validation
loss (``restarts``): a 7-unit network lands in one of distinct minima by the seed alone (and by a
machine's floating-point rounding), and which one shows on held-out healthy data.
"""
from __future__ import annotations

import copy
import math
import sys
import time
from dataclasses import asdict, dataclass
from typing import Any, Callable, Sequence

import numpy as np
import torch
from torch import Tensor, nn

from rudder_fd.chain.predictor.dataset import (
    TARGET_NAMES, ChannelMetrics, Segment, channel_metrics, check_segments, split_by_time,
    window_ends)

STD_FLOOR = 1e-9
"""Smallest standard deviation used for z-scoring; a constant column gets std 1 instead."""


class WindowLSTM(nn.Module):
    """LSTM window regressor with baked-in normalization (physical units in and out).

    Parameters
    ----------
    n_features : int
        ``F``, features per time step.
    hidden : int
        LSTM units (Table 3: 7).
    window : int
        ``W``, the window the model was trained on (samples). Kept as an attribute only;
        :meth:`forward` accepts any window length >= 1 (warm-up).
    """

    def __init__(self, n_features: int, hidden: int = 7, window: int = 20) -> None:
        super().__init__()
        self.window: int = int(window)
        self.n_features: int = int(n_features)
        self.lstm = nn.LSTM(n_features, hidden, num_layers=1, batch_first=True)
        self.head = nn.Linear(hidden, len(TARGET_NAMES))
        self.register_buffer('x_mean', torch.zeros(n_features))
        self.register_buffer('x_std', torch.ones(n_features))
        self.register_buffer('y_mean', torch.zeros(len(TARGET_NAMES)))
        self.register_buffer('y_std', torch.ones(len(TARGET_NAMES)))

    def set_normalization(self, x_mean: np.ndarray, x_std: np.ndarray,
                          y_mean: np.ndarray, y_std: np.ndarray) -> None:
        """Store z-score statistics: ``x_* (F,)`` feature units, ``y_* (3,)`` target units."""
        for name, value in (('x_mean', x_mean), ('x_std', x_std),
                            ('y_mean', y_mean), ('y_std', y_std)):
            buf = getattr(self, name)
            buf.copy_(torch.as_tensor(np.asarray(value), dtype=buf.dtype))

    def forward_normalized(self, z: Tensor) -> Tensor:
        """Map z-scored windows ``(B, W, F)`` to z-scored targets ``(B, 3)``."""
        _, (h, _) = self.lstm(z)
        return self.head(h[-1])

    def forward(self, x: Tensor) -> Tensor:
        """Predict targets at the last step of each window.

        Parameters
        ----------
        x : (B, W', F) float32 Tensor
            Feature windows in physical units, oldest step first; any ``W' >= 1``.

        Returns
        -------
        (B, 3) Tensor
            Pitch (rad), roll (rad), yaw angular acceleration (rad/s^2).
        """
        z = (x - self.x_mean) / self.x_std
        return self.forward_normalized(z) * self.y_std + self.y_mean


@dataclass(frozen=True)
class LstmConfig:
    """Hyper-parameters of one training run (defaults: the paper's Table 3, W = 2 s at 10 Hz)."""

    window: int = 20
    hidden: int = 7
    epochs: int = 500
    lr: float = 1e-3
    weight_decay: float = 0.01
    batch_size: int = 256
    seed: int = 0
    val_fraction: float = 0.2
    restarts: int = 1

    def as_dict(self) -> dict[str, Any]:
        """Plain dict (JSON-ready) of the fields."""
        return asdict(self)


@dataclass(frozen=True)
class EpochReport:
    """What a progress callback receives after each epoch (losses: MSE of z-scored outputs)."""

    epoch: int
    epochs: int
    train_loss: float
    val_loss: float
    best_epoch: int
    elapsed_s: float
    restart: int = 1
    restarts: int = 1


@dataclass(frozen=True)
class TrainResult:
    """Outcome of :func:`train_lstm`.

    Attributes
    ----------
    module : WindowLSTM
        Eager module holding the best-validation weights, in eval mode.
    feature_names, target_names : tuple of str
    config : LstmConfig
        ``seed`` is that of the run kept (of ``restarts``).
    best_epoch : int
        1-based epoch whose weights were kept.
    train_loss, val_loss : tuple of float
        Per-epoch MSE of the z-scored outputs (``val_loss`` is NaN without validation windows).
    metrics : tuple of ChannelMetrics
        MAE and RMSE per channel on the validation windows, physical units (Eq. 20).
    n_train_windows, n_val_windows : int
    warnings : tuple of str
        Skipped segments and other things a user should know.
    elapsed_s : float
        Wall time of the training loops (s).
    restart_val_loss : tuple of float
        Each restart's best validation loss (training loss without validation), seed by seed.
    """

    module: WindowLSTM
    feature_names: tuple[str, ...]
    target_names: tuple[str, ...]
    config: LstmConfig
    best_epoch: int
    train_loss: tuple[float, ...]
    val_loss: tuple[float, ...]
    metrics: tuple[ChannelMetrics, ...]
    n_train_windows: int
    n_val_windows: int
    warnings: tuple[str, ...]
    elapsed_s: float
    restart_val_loss: tuple[float, ...] = ()


def zscore_stats(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Column mean and std of ``rows (N, C)``; std below :data:`STD_FLOOR` becomes 1."""
    mean = rows.mean(axis=0)
    std = rows.std(axis=0)
    std = np.where(std < STD_FLOOR, 1.0, std)
    return mean, std


class _Windows:
    """Z-scored rows and window ends of one split part; gathers ``(B, W, F)`` batches."""

    def __init__(self, parts: Sequence[Segment], window: int, x_mean: np.ndarray,
                 x_std: np.ndarray, y_mean: np.ndarray, y_std: np.ndarray) -> None:
        x, y, ends = window_ends(parts, window)
        self.rows = torch.from_numpy(((x - x_mean) / x_std).astype(np.float32))
        self.ends = torch.from_numpy(ends)
        self.targets = torch.from_numpy(((y[ends] - y_mean) / y_std).astype(np.float32))
        self.targets_phys = y[ends]
        self.offsets = torch.arange(1 - window, 1, dtype=torch.int64)

    def __len__(self) -> int:
        return int(self.ends.shape[0])

    def batch(self, idx: Tensor) -> tuple[Tensor, Tensor]:
        """Windows ``(B, W, F)`` and targets ``(B, 3)`` (both z-scored) of window indices."""
        rows = self.ends[idx].unsqueeze(1) + self.offsets
        return self.rows[rows], self.targets[idx]


def _predict_normalized(model: WindowLSTM, data: _Windows, chunk: int = 4096) -> Tensor:
    out = []
    with torch.no_grad():
        for start in range(0, len(data), chunk):
            idx = torch.arange(start, min(start + chunk, len(data)))
            out.append(model.forward_normalized(data.batch(idx)[0]))
    return torch.cat(out) if out else torch.zeros(0, len(TARGET_NAMES))


def _stderr_progress(report: EpochReport) -> None:
    """A progress bar on a terminal; on a file or pipe a plain line every 10 % (no carriage returns)."""
    line = (f'epoch {report.epoch:>4d}/{report.epochs}  train {report.train_loss:.4f}  '
            f'val {report.val_loss:.4f}  best @{report.best_epoch}  {report.elapsed_s:6.1f} s')
    if report.restarts > 1:
        line = f'run {report.restart}/{report.restarts}  ' + line
    last = report.epoch == report.epochs
    if sys.stderr.isatty():
        sys.stderr.write('\r' + line + ('\n' if last else ''))
    elif last or report.epoch == 1 or report.epoch % max(1, report.epochs // 10) == 0:
        sys.stderr.write(line + '\n')
    else:
        return
    sys.stderr.flush()


def train_lstm(segments: Sequence[Segment | tuple[np.ndarray, np.ndarray]],
               feature_names: Sequence[str], *, window: int = 20, hidden: int = 7,
               epochs: int = 500, lr: float = 1e-3, weight_decay: float = 0.01,
               batch_size: int = 256, seed: int = 0, val_fraction: float = 0.2,
               progress: bool | Callable[[EpochReport], None] = True,
               max_threads: int = 2, restarts: int = 1) -> TrainResult:
    """Train the window LSTM on healthy data (paper section 3.2, Table 3).

    Parameters
    ----------
    segments : sequence of (x (N_i, F), y (N_i, 3))
        Contiguous stretches at the monitor rate; features in physical units, targets in the
        order ``('pitch', 'roll', 'yaw_acc')`` (rad, rad, rad/s^2). Windows never cross a
        segment boundary; a segment shorter than ``window`` is skipped (see ``warnings``).
    feature_names : sequence of str
        ``F`` names, one per column of ``x``.
    window : int
        ``W``, samples per window (20 = 2 s at 10 Hz).
    hidden, epochs, lr, weight_decay : Table 3 (7, 500, 0.001, 0.01).
    batch_size : int
        Windows per Adam step.
    seed : int
        Seeds weight init (``torch.manual_seed``) and the batch order (numpy ``Generator``);
        two runs with the same seed, data and thread count give the same weights.
    val_fraction : float
        Last share of every segment held out for validation (split in time, see
        :mod:`rudder_fd.chain.predictor.dataset`). The weights of the epoch with the lowest
        validation loss are kept; with ``val_fraction = 0`` the training loss decides and the
        metrics are on the training windows (noted in ``warnings``).
    progress : bool or callable
        ``True``: one carriage-return line on stderr per epoch; ``False``: silent; a callable
        receives an :class:`EpochReport` after each epoch.
    max_threads : int
        torch intra-op threads during training (restored afterwards).
    restarts : int
        Training runs, with seeds ``seed``, ``seed + 1``, ...; the one whose kept epoch has the
        lowest validation loss is returned (each run costs a full training).

    Returns
    -------
    TrainResult

    Raises
    ------
    ValueError
        Bad shapes, non-finite data, or no training window at all.
    """
    names = tuple(str(n) for n in feature_names)
    if epochs < 1 or batch_size < 1 or hidden < 1 or restarts < 1:
        raise ValueError('epochs, batch_size, hidden and restarts must be >= 1')
    segs = check_segments(segments, len(names))
    split = split_by_time(segs, window, val_fraction)
    notes = list(split.warnings)
    train_parts = [p for p in split.train if p.x.shape[0] >= window]
    if not train_parts:
        raise ValueError(f'no training window: every segment is shorter than {window} samples')
    train_rows = np.concatenate([p.x for p in train_parts])
    train_targets = np.concatenate([p.y[window - 1:] for p in train_parts])
    x_mean, x_std = zscore_stats(train_rows)
    y_mean, y_std = zscore_stats(train_targets)

    previous_threads = torch.get_num_threads()
    torch.set_num_threads(max(1, int(max_threads)))
    try:
        train = _Windows(train_parts, window, x_mean, x_std, y_mean, y_std)
        val = _Windows(split.val, window, x_mean, x_std, y_mean, y_std)
        has_val = len(val) > 0
        if not has_val:
            notes.append('no validation window: best epoch chosen on the training loss, '
                         'metrics are on the training windows')
        report: Callable[[EpochReport], None] | None
        report = _stderr_progress if progress is True else (progress or None)
        runs = []
        started = time.perf_counter()
        for k in range(restarts):
            runs.append(_fit_once(train, val, len(names), hidden, window, (x_mean, x_std, y_mean, y_std), epochs,
                                  lr, weight_decay, batch_size, seed + k, report, (k + 1, restarts)))
        elapsed = time.perf_counter() - started
        pick = min(range(restarts), key=lambda k: runs[k][0])
        _, best_epoch, model, train_hist, val_hist = runs[pick]
        scored = val if has_val else train
        pred_phys = _predict_normalized(model, scored).double().numpy() * y_std + y_mean
        metrics = channel_metrics(scored.targets_phys, pred_phys)
    finally:
        torch.set_num_threads(previous_threads)
    config = LstmConfig(window=window, hidden=hidden, epochs=epochs, lr=lr,
                        weight_decay=weight_decay, batch_size=batch_size, seed=seed + pick,
                        val_fraction=val_fraction, restarts=restarts)
    return TrainResult(module=model, feature_names=names, target_names=TARGET_NAMES,
                       config=config, best_epoch=best_epoch, train_loss=tuple(train_hist),
                       val_loss=tuple(val_hist), metrics=metrics, n_train_windows=len(train),
                       n_val_windows=len(val), warnings=tuple(notes), elapsed_s=elapsed,
                       restart_val_loss=tuple(r[0] for r in runs))


def _fit_once(train: _Windows, val: _Windows, n_features: int, hidden: int, window: int,
              norm: tuple[np.ndarray, ...], epochs: int, lr: float, weight_decay: float, batch_size: int,
              seed: int, report: Callable[[EpochReport], None] | None, restart: tuple[int, int]
              ) -> tuple[float, int, WindowLSTM, list[float], list[float]]:
    """One training run from ``seed``: (best score, its 1-based epoch, the module holding its
    weights in eval mode, training and validation loss per epoch)."""
    has_val = len(val) > 0
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    model = WindowLSTM(n_features, hidden, window)
    model.set_normalization(*norm)
    decay = [p for n, p in model.named_parameters() if 'weight' in n]
    no_decay = [p for n, p in model.named_parameters() if 'weight' not in n]
    optimizer = torch.optim.Adam([{'params': decay, 'weight_decay': weight_decay},
                                  {'params': no_decay, 'weight_decay': 0.0}],
                                 lr=lr, foreach=True)
    train_hist: list[float] = []
    val_hist: list[float] = []
    best = (math.inf, 0, copy.deepcopy(model.state_dict()))
    started = time.perf_counter()
    n = len(train)
    for epoch in range(1, epochs + 1):
        model.train()
        order = torch.from_numpy(rng.permutation(n))
        total = 0.0
        for start in range(0, n, batch_size):
            xb, yb = train.batch(order[start:start + batch_size])
            loss = torch.mean((model.forward_normalized(xb) - yb) ** 2)
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            optimizer.step()
            total += loss.item() * xb.shape[0]
        model.eval()
        train_hist.append(total / n)
        if has_val:
            pred = _predict_normalized(model, val)
            val_hist.append(float(torch.mean((pred - val.targets) ** 2)))
        else:
            val_hist.append(math.nan)
        score = val_hist[-1] if has_val else train_hist[-1]
        if score < best[0]:
            best = (score, epoch, copy.deepcopy(model.state_dict()))
        if report is not None:
            report(EpochReport(epoch, epochs, train_hist[-1], val_hist[-1], best[1],
                               time.perf_counter() - started, *restart))
    model.load_state_dict(best[2])
    model.eval()
    return best[0], best[1], model, train_hist, val_hist
