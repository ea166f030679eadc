"""Training data of the predictor: segments, the time split, windows and the Eq. 20 metrics.

The lead hands the predictor plain arrays: a list of contiguous *segments* (separate missions
or stretches sampled at one fixed rate), each with features ``x (N_i, F)`` and targets
``y (N_i, 3)`` in the order of :data:`TARGET_NAMES`. A window never crosses a segment boundary.

Split (the same for the LSTM and the RLS baseline, so Table 5 compares like with like): each
segment is cut in time at ``s = N_i - round(val_fraction * N_i)``; rows ``[0, s)`` train,
rows ``[s, N_i)`` validate, and each part is windowed on its own. Validation windows therefore
share no input sample with training windows (the ``W - 1`` windows that would straddle the cut
are dropped), and the validation data are always *later* than the training data of the same
mission, as they would be for a model used on the next mission. A random split of overlapping
stride-1 windows would leak almost identical windows into validation and flatter the metrics.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple, Sequence

import numpy as np

TARGET_NAMES: tuple[str, str, str] = ('pitch', 'roll', 'yaw_acc')
"""Predicted channels: pitch angle (rad), roll angle (rad), yaw angular acceleration (rad/s^2)."""


class Segment(NamedTuple):
    """One contiguous stretch of healthy data at the monitor rate.

    Attributes
    ----------
    x : (N, F) ndarray
        Feature rows (physical units), one per sample.
    y : (N, 3) ndarray
        Targets in the order of :data:`TARGET_NAMES`.
    """

    x: np.ndarray
    y: np.ndarray


@dataclass(frozen=True)
class ChannelMetrics:
    """Prediction error of one output channel (Eq. 20), physical units of the channel."""

    name: str
    mae: float
    rmse: float


@dataclass(frozen=True)
class Split:
    """Segments cut in time into a training and a validation part (see the module docstring).

    Attributes
    ----------
    train, val : tuple of Segment
        Parts of every segment; a part may have fewer rows than a window.
    warnings : tuple of str
        Human-readable notes (segments or parts too short to give a window).
    """

    train: tuple[Segment, ...]
    val: tuple[Segment, ...]
    warnings: tuple[str, ...]


def check_segments(segments: Sequence[Segment | tuple[np.ndarray, np.ndarray]],
                   n_features: int) -> tuple[Segment, ...]:
    """Validate shapes and finiteness; return float64 :class:`Segment` s.

    Parameters
    ----------
    segments : sequence of (x (N_i, F), y (N_i, 3))
    n_features : int
        ``F``, the length of ``feature_names``.

    Raises
    ------
    ValueError
        Empty list, wrong shapes, or non-finite values; the message names the segment.
    """
    if len(segments) == 0:
        raise ValueError('no training segments')
    out = []
    for i, seg in enumerate(segments):
        x = np.asarray(seg[0], dtype=np.float64)
        y = np.asarray(seg[1], dtype=np.float64)
        if x.ndim != 2 or x.shape[1] != n_features:
            raise ValueError(f'segment {i}: x has shape {x.shape}, expected (N, {n_features})')
        if y.shape != (x.shape[0], len(TARGET_NAMES)):
            raise ValueError(f'segment {i}: y has shape {y.shape}, expected ({x.shape[0]}, 3)')
        if not (np.isfinite(x).all() and np.isfinite(y).all()):
            raise ValueError(f'segment {i}: x or y has NaN or inf values')
        out.append(Segment(x, y))
    return tuple(out)


def split_by_time(segments: Sequence[Segment], window: int, val_fraction: float) -> Split:
    """Cut every segment into a training head and a validation tail (module docstring).

    Parameters
    ----------
    segments : sequence of Segment
    window : int
        ``W``, samples per window; parts shorter than ``W`` give no window (noted in warnings).
    val_fraction : float
        Share of each segment's rows kept for validation, ``0 <= val_fraction < 1``.
    """
    if window < 1:
        raise ValueError(f'window must be >= 1, got {window}')
    if not 0.0 <= val_fraction < 1.0:
        raise ValueError(f'val_fraction must be in [0, 1), got {val_fraction}')
    train, val, notes = [], [], []
    for i, seg in enumerate(segments):
        n = seg.x.shape[0]
        if n < window:
            notes.append(f'segment {i} has {n} samples, fewer than the window of {window}: skipped')
            continue
        cut = n - int(round(val_fraction * n))
        train.append(Segment(seg.x[:cut], seg.y[:cut]))
        val.append(Segment(seg.x[cut:], seg.y[cut:]))
        if cut < window:
            notes.append(f'segment {i}: training part has {cut} samples (< window {window}), '
                         'no training window')
        if val_fraction > 0 and n - cut < window:
            notes.append(f'segment {i}: validation part has {n - cut} samples '
                         f'(< window {window}), no validation window')
    return Split(tuple(train), tuple(val), tuple(notes))


def window_ends(parts: Sequence[Segment], window: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Concatenate parts and index every stride-1 window inside a part.

    Returns
    -------
    x : (T, F) ndarray
        Rows of all parts, concatenated.
    y : (T, 3) ndarray
    ends : (N_w,) int64 ndarray
        Row index (into ``x``) of the last step of each window; the window is
        ``x[end - W + 1 : end + 1]`` and its target ``y[end]``.
    """
    xs = [p.x for p in parts]
    ys = [p.y for p in parts]
    ends = []
    offset = 0
    for p in parts:
        n = p.x.shape[0]
        if n >= window:
            ends.append(np.arange(offset + window - 1, offset + n, dtype=np.int64))
        offset += n
    n_feat = parts[0].x.shape[1] if parts else 0
    x = np.concatenate(xs) if xs else np.zeros((0, n_feat))
    y = np.concatenate(ys) if ys else np.zeros((0, len(TARGET_NAMES)))
    idx = np.concatenate(ends) if ends else np.zeros(0, dtype=np.int64)
    return x, y, idx


def channel_metrics(y_true: np.ndarray, y_pred: np.ndarray) -> tuple[ChannelMetrics, ...]:
    """MAE and RMSE per channel, Eq. 20 of the paper.

    Parameters
    ----------
    y_true, y_pred : (N, 3) ndarray
        Measured and predicted targets (physical units, order of :data:`TARGET_NAMES`).
    """
    err = np.asarray(y_true, dtype=np.float64) - np.asarray(y_pred, dtype=np.float64)
    if err.shape[0] == 0:
        return tuple(ChannelMetrics(n, float('nan'), float('nan')) for n in TARGET_NAMES)
    mae = np.mean(np.abs(err), axis=0)
    rmse = np.sqrt(np.mean(err ** 2, axis=0))
    return tuple(ChannelMetrics(n, float(a), float(r)) for n, a, r in zip(TARGET_NAMES, mae, rmse))
