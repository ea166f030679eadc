"""Single-window LSTM forward pass compiled with numba, for the 10 Hz monitor path.

At batch size 1 the cost of ``torch.nn.LSTM`` is call overhead (about 75-85 us for 20 steps
on this project's 2-core CPU, 200 us without oneDNN), not arithmetic: 20 steps of a 7-unit cell
are some 25 k multiply-adds. This kernel evaluates the same network, Eq. 10 of the paper
with PyTorch's gate order (input, forget, cell, output), in float64 on the weights read from
the loaded TorchScript module, in a few microseconds. The TorchScript module stays the
reference: tests hold the two to 1e-5.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, fastmath={'reassoc', 'contract'})
def lstm_window(x: np.ndarray, x_mean: np.ndarray, x_std: np.ndarray, w_ih: np.ndarray,
                w_hh: np.ndarray, bias: np.ndarray, w_out: np.ndarray, b_out: np.ndarray,
                y_mean: np.ndarray, y_std: np.ndarray) -> np.ndarray:  # pragma: no cover
    """Targets at the last step of one window (physical units in and out).

    Parameters
    ----------
    x : (W', F) float64
        Feature rows, oldest first.
    x_mean, x_std : (F,) float64
        Input z-score statistics.
    w_ih : (4H, F), w_hh : (4H, H), bias : (4H,) float64
        LSTM weights, rows ordered (i, f, g, o); ``bias = b_ih + b_hh``.
    w_out : (3, H), b_out : (3,) float64
        Output layer.
    y_mean, y_std : (3,) float64
        Output z-score statistics.

    Returns
    -------
    (3,) float64
    """
    n_steps, n_feat = x.shape
    n_gate = w_ih.shape[0]
    hid = n_gate // 4
    h = np.zeros(hid)
    c = np.zeros(hid)
    gates = np.empty(n_gate)
    z = np.empty(n_feat)
    for t in range(n_steps):
        for j in range(n_feat):
            z[j] = (x[t, j] - x_mean[j]) / x_std[j]
        for k in range(n_gate):
            acc = bias[k]
            for j in range(n_feat):
                acc += w_ih[k, j] * z[j]
            for j in range(hid):
                acc += w_hh[k, j] * h[j]
            gates[k] = acc
        for j in range(hid):
            i_gate = 1.0 / (1.0 + math.exp(-gates[j]))
            f_gate = 1.0 / (1.0 + math.exp(-gates[hid + j]))
            g_cell = math.tanh(gates[2 * hid + j])
            o_gate = 1.0 / (1.0 + math.exp(-gates[3 * hid + j]))
            c[j] = f_gate * c[j] + i_gate * g_cell
            h[j] = o_gate * math.tanh(c[j])
    out = np.empty(w_out.shape[0])
    for k in range(w_out.shape[0]):
        acc = b_out[k]
        for j in range(hid):
            acc += w_out[k, j] * h[j]
        out[k] = acc * y_std[k] + y_mean[k]
    return out
