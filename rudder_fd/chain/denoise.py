"""Hankel (SSA) SVD denoising of the paper's section 3.3, Eq. 11-12: window L = 12, R = 6.

A series ``f_1 .. f_N`` is embedded in the ``L x M`` trajectory (Hankel) matrix of Eq. 11,
``X[i, j] = f[i + j]`` with ``M = N - L + 1``; its ``R`` largest singular triplets are the
trend of Eq. 12 and the rest is noise. The rank-R matrix ``X_R`` is turned back into a series
by averaging each anti-diagonal ``i + j = n`` (diagonal averaging of SSA).

Two forms share the method:

* :func:`hankel_denoise` -- batch, for training and offline analysis (uses future samples);
* :class:`CausalDenoiser` -- online, one value per tick: the last element of
  :func:`hankel_denoise` applied to the last ``span`` samples, so it uses only the past.

For the last sample the anti-diagonal ``i + j = N - 1`` has a single element,
``X_R[L-1, M-1]``. With ``X = U S V^T``, ``X_R = U_R U_R^T X``, so that element is
``e_{L-1}^T U_R U_R^T x_last`` with ``x_last = X[:, M-1]`` the last ``L`` samples; ``U_R``
are the top-R eigenvectors of the lag-covariance (Gram) matrix ``G = X X^T`` (``L x L``).
The fast path computes exactly this with a numba kernel: Householder tridiagonalisation of
``G`` and implicit QL iterations to machine precision, carrying only the two row vectors
``e_{L-1}^T U`` and ``x_last^T U`` instead of the full eigenvector matrix. The pure-numpy
path (``fast=False``) calls :func:`hankel_denoise` on the buffer and is the reference the
tests check the fast path against; the fast path falls back to it if the QL iterations ever
fail to converge. ``python -m rudder_fd.bench.denoise_speed`` times both.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

WINDOW: int = 12
"""Window length L of Eq. 11 (samples), the paper's value."""
RANK: int = 6
"""Number R of singular values kept in Eq. 12, the paper's value."""

_EPS = 2.220446049250313e-16   # double precision machine epsilon
_QL_MAX_ITER = 60              # implicit QL iterations allowed per eigenvalue
_FMA = {'contract'}            # numba fastmath flag: fused multiply-add only, no reordering

# Workspace of the numba kernel, per channel.
_N_ROWS = 6        # length L: 0 e_{L-1}^T U, 1 x_last^T U, 2 diag, 3 off-diag, 4 v, 5 p
_N_SCALARS = 5     # 0 scale, 1 s, 2 c, 3 p, 4 g (QL rotation state)
_N_STATE = 5       # 0 l, 1 m, 2 i, 3 iterations, 4 phase: 0 find m, 1 rotate, 2 done, 3 failed


def _work_size(n_channels: int, window: int) -> int:
    """Length of the float workspace of :func:`_push_kernel`."""
    return n_channels * (window * window + _N_ROWS * window + _N_SCALARS)


def _check_window_rank(window: int, rank: int) -> None:
    if not 1 <= rank <= window:
        raise ValueError(f'need 1 <= rank <= window, got rank={rank}, window={window}')


def hankel_denoise(x: np.ndarray, window: int = WINDOW, rank: int = RANK) -> np.ndarray:
    """Denoise series by rank-R truncation of their Hankel trajectory matrix (Eq. 11-12).

    Parameters
    ----------
    x : (N,) or (N, C) array_like, finite; C independent channels sampled on the same ticks
    window : window length L (samples), ``1 <= rank <= window <= N``
    rank : number R of largest singular triplets kept

    Returns
    -------
    y : array of the shape of ``x`` (float64), the diagonal averages of ``X_R`` per channel

    Raises
    ------
    ValueError
        On a bad shape, non-finite values or window / rank out of range.
    """
    data = np.asarray(x, dtype=np.float64)
    if data.ndim not in (1, 2):
        raise ValueError(f'x must have shape (N,) or (N, C), got {data.shape}')
    _check_window_rank(window, rank)
    n = data.shape[0]
    if n < window:
        raise ValueError(f'need at least window={window} samples, got N={n}')
    if not np.isfinite(data).all():
        raise ValueError('x contains NaN or inf')
    columns = data.reshape(n, -1)
    out = np.empty_like(columns)
    for c in range(columns.shape[1]):
        out[:, c] = _denoise_channel(columns[:, c], window, rank)
    return out.reshape(data.shape)


def _denoise_channel(f: np.ndarray, window: int, rank: int) -> np.ndarray:
    """One channel of :func:`hankel_denoise`: (N,) -> (N,)."""
    n = f.shape[0]
    m = n - window + 1
    traj = np.lib.stride_tricks.sliding_window_view(f, m)         # (L, M), X[i, j] = f[i + j]
    u, s, vt = np.linalg.svd(traj, full_matrices=False)
    r = min(rank, s.shape[0])
    low_rank = (u[:, :r] * s[:r]) @ vt[:r]                         # X_R of Eq. 12
    total = np.zeros(n)
    count = np.zeros(n)
    for i in range(window):                                        # anti-diagonal averaging
        total[i:i + m] += low_rank[i]
        count[i:i + m] += 1.0
    return total / count


class CausalDenoiser:
    """Causal sliding-window form of :func:`hankel_denoise`, one multichannel sample per call.

    Parameters
    ----------
    n_channels : number C of channels (>= 1)
    window : window length L (samples)
    rank : number R of singular values kept, ``1 <= rank <= window``
    span : samples kept per channel (>= window), default ``3 * window``
    fast : True for the numba kernel, False for the pure-numpy reference path

    Notes
    -----
    ``push`` returns, per channel, the last element of ``hankel_denoise(buffer)`` where
    ``buffer`` is the last ``span`` samples (fewer while filling, raw values while fewer than
    ``window``). The estimate at the newest sample comes from a single element of ``X_R``,
    so it is noisier than the batch estimate in the middle of a series.
    """

    def __init__(self, n_channels: int, window: int = WINDOW, rank: int = RANK,
                 span: int | None = None, *, fast: bool = True) -> None:
        if n_channels < 1:
            raise ValueError(f'n_channels must be >= 1, got {n_channels}')
        _check_window_rank(window, rank)
        span = 3 * window if span is None else span
        if span < window:
            raise ValueError(f'span must be >= window, got span={span}, window={window}')
        self.n_channels = int(n_channels)
        self.window = int(window)
        self.rank = int(rank)
        self.span = int(span)
        self.fast = bool(fast)
        self._buffer = np.zeros((self.n_channels, self.span))      # oldest first, [:, :count]
        self._count = 0
        self._work = np.zeros(_work_size(self.n_channels, self.window))
        self._state = np.zeros((_N_STATE, self.n_channels), dtype=np.int64)

    @property
    def filled(self) -> bool:
        """True once ``span`` samples are buffered."""
        return self._count >= self.span

    def reset(self) -> None:
        """Forget every buffered sample (after a synchronizer reset)."""
        self._count = 0

    def push(self, values: np.ndarray) -> np.ndarray:
        """Add one sample per channel and return the denoised newest sample.

        Parameters
        ----------
        values : (C,) array_like, finite, the newest sample of each channel

        Returns
        -------
        y : (C,) float64, denoised value at the newest sample (raw while fewer than
            ``window`` samples are buffered)

        Raises
        ------
        ValueError
            On a wrong shape or non-finite values (the buffer is left unchanged).
        """
        v = np.asarray(values, dtype=np.float64)
        if v.shape != (self.n_channels,):
            raise ValueError(f'values must have shape ({self.n_channels},), got {v.shape}')
        if self.fast:
            out = np.empty(self.n_channels)
            count, converged = _push_kernel(self._buffer, self._count, v, self.window,
                                            self.rank, self._work, self._state, out)
            if count < 0:
                raise ValueError('values contain NaN or inf')
            self._count = count
            return out if converged else self._reference()
        if not np.isfinite(v).all():
            raise ValueError('values contain NaN or inf')
        if self._count < self.span:
            self._buffer[:, self._count] = v
            self._count += 1
        else:
            self._buffer[:, :-1] = self._buffer[:, 1:]
            self._buffer[:, -1] = v
        if self._count < self.window:
            return v.copy()
        return self._reference()

    def _reference(self) -> np.ndarray:
        """Pure-numpy value at the newest sample: last row of :func:`hankel_denoise`."""
        return hankel_denoise(self._buffer[:, :self._count].T, self.window, self.rank)[-1]


@njit(cache=True)
def _push_kernel(buffer, count, values, window, rank, work, state, out):
    """Append ``values`` to ``buffer``; write the denoised newest sample of each channel.

    For each channel: Gram matrix ``G = X X^T`` of the buffered series (Eq. 11), scaled to
    max |G| = 1; Householder tridiagonalisation ``G = Q T Q^T`` and implicit QL with
    Wilkinson shifts, ``T = S D S^T`` (Numerical Recipes ``tred2`` / ``tqli``). Every
    transformation is applied to the two row vectors ``e_{L-1}^T`` and ``x_last^T`` only,
    which end as ``e_{L-1}^T U`` and ``x_last^T U`` with ``U = Q S``; the result
    ``e_{L-1}^T U_R U_R^T x_last = X_R[L-1, M-1]`` (Eq. 12) is their product summed over the
    R largest eigenvalues. The QL stage advances every unfinished channel by one rotation
    per pass, so the serial dependency chains of the channels overlap.

    Parameters
    ----------
    buffer : (C, span) float64, samples oldest first in ``[:, :count]``; updated in place
    count : number of valid samples in ``buffer``
    values : (C,) float64, newest sample per channel
    window, rank : L and R
    work : float64 scratch of :func:`_work_size` elements; state : (5, C) int64 scratch
    out : (C,) float64, result

    Returns
    -------
    count : new number of valid samples, or -1 if ``values`` is not finite (nothing changed)
    converged : False if the QL iterations failed on some channel (``out`` is then invalid)
    """
    nc, span = buffer.shape
    n = window
    for c in range(nc):
        if not math.isfinite(values[c]):
            return -1, True
    if count < span:
        for c in range(nc):
            buffer[c, count] = values[c]
        count += 1
    else:
        for c in range(nc):
            for j in range(span - 1):
                buffer[c, j] = buffer[c, j + 1]
            buffer[c, span - 1] = values[c]
    if count < window:
        for c in range(nc):
            out[c] = values[c]
        return count, True
    mats = work[:nc * n * n].reshape((nc, n, n))
    rows = work[nc * n * n:nc * (n * n + _N_ROWS * n)].reshape((nc, _N_ROWS, n))
    sc = work[nc * (n * n + _N_ROWS * n):].reshape((_N_SCALARS, nc))
    for c in range(nc):
        sc[0, c] = _tridiagonalize(buffer[c, :count], mats[c], rows[c])
    _ql_round_robin(rows, sc, state)
    converged = True
    for c in range(nc):
        if state[4, c] == 3:
            converged = False
        if sc[0, c] == 0.0:                                       # all-zero window
            out[c] = 0.0
            continue
        z1 = rows[c, 0]
        z2 = rows[c, 1]
        d = rows[c, 2]
        e = rows[c, 3]
        total = 0.0                                               # R largest eigenvalues
        for _ in range(min(rank, n)):
            best = -1
            for i in range(n):
                if not math.isnan(e[i]) and (best < 0 or d[i] > d[best]):
                    best = i
            total += z1[best] * z2[best]
            e[best] = math.nan                                    # taken
        out[c] = total
    return count, converged


@njit(cache=True, fastmath=_FMA)
def _tridiagonalize(x, a, rows):
    """Gram matrix of one series and its Householder tridiagonalisation.

    Parameters
    ----------
    x : (N,) series, N >= L
    a : (L, L) scratch, overwritten (the lower triangle is used)
    rows : (6, L) out: 0 ``Q^T e_{L-1}``, 1 ``Q^T x_last``, 2 diagonal and 3 off-diagonal
        of ``T`` (scaled), 4, 5 scratch

    Returns
    -------
    scale : 1 / max |G| (0 if G = 0); ``T`` is that of ``scale * G``
    """
    n = a.shape[0]
    m_cols = x.shape[0] - n + 1
    z1 = rows[0]
    z2 = rows[1]
    d = rows[2]
    e = rows[3]
    v = rows[4]
    p = rows[5]
    # G[i, i - lag] = sum_t x[t] x[t - lag], t = i .. i + M - 1: a sliding sum along each
    # diagonal (recomputed every call, so rounding does not accumulate across calls).
    for lag in range(n):
        acc = 0.0
        for t in range(lag, lag + m_cols):
            acc += x[t] * x[t - lag]
        a[lag, 0] = acc
        for i in range(lag + 1, n):
            acc += x[i + m_cols - 1] * x[i + m_cols - 1 - lag] - x[i - 1] * x[i - 1 - lag]
            a[i, i - lag] = acc
    big = 0.0
    for i in range(n):
        big = max(big, a[i, i])                                   # max |G| is on the diagonal
    if big == 0.0:
        return 0.0
    scale = 1.0 / big
    for i in range(n):
        for j in range(i + 1):
            a[i, j] *= scale
    for i in range(n):
        z1[i] = 0.0
        z2[i] = x[m_cols - 1 + i]
    z1[n - 1] = 1.0
    # Householder on the lower triangle, column k: H = I - beta v v^T on k+1..n-1 maps
    # a[k+1:, k] to alpha e_1; a <- H a H on the trailing block; z <- H z (z ends as Q^T z).
    for k in range(n - 2):
        sig = 0.0
        for j in range(k + 1, n):
            sig += a[j, k] * a[j, k]
        if sig == 0.0:
            continue
        sigma = math.sqrt(sig)
        x0 = a[k + 1, k]
        alpha = -math.copysign(sigma, x0)
        beta = 1.0 / (sigma * (sigma + abs(x0)))                  # 2 / (v^T v)
        for j in range(k + 1, n):
            v[j] = a[j, k]
            p[j] = 0.0
        v[k + 1] = x0 - alpha
        for i in range(k + 1, n):                                 # p = A v (symmetric)
            vi = v[i]
            acc = a[i, i] * vi
            for j in range(k + 1, i):
                aij = a[i, j]
                acc += aij * v[j]
                p[j] += aij * vi
            p[i] += acc
        kk = 0.0
        for i in range(k + 1, n):
            p[i] *= beta                                          # p = beta A v
            kk += v[i] * p[i]
        kk *= 0.5 * beta                                          # K = beta / 2 v^T p
        for i in range(k + 1, n):
            p[i] -= kk * v[i]                                     # q = p - K v
        for i in range(k + 1, n):                                 # a <- a - v q^T - q v^T
            vi = v[i]
            pi = p[i]
            for j in range(k + 1, i + 1):
                a[i, j] -= vi * p[j] + pi * v[j]
        a[k + 1, k] = alpha
        s1 = 0.0
        s2 = 0.0
        for i in range(k + 1, n):
            s1 += v[i] * z1[i]
            s2 += v[i] * z2[i]
        s1 *= beta
        s2 *= beta
        for i in range(k + 1, n):
            z1[i] -= s1 * v[i]
            z2[i] -= s2 * v[i]
    for i in range(n - 1):
        d[i] = a[i, i]
        e[i] = a[i + 1, i]
    d[n - 1] = a[n - 1, n - 1]
    e[n - 1] = 0.0
    return scale


@njit(cache=True, fastmath=_FMA)
def _ql_round_robin(rows, sc, state):
    """Implicit QL with Wilkinson shifts (``tqli``) on every channel's tridiagonal ``T``.

    Each pass advances every unfinished channel by one step (a deflation test or one plane
    rotation), so the serial dependency chains of the channels overlap. Rotations act on
    the columns of ``S`` and hence on the carried rows 0 and 1.

    Parameters
    ----------
    rows : (C, 6, L): 0, 1 carried rows, 2 diagonal (-> eigenvalues), 3 off-diagonal
    sc : (5, C) float scratch (row 0, the scale, is read: 0 means skip the channel)
    state : (5, C) int scratch; ``state[4, c] == 3`` on return if channel c failed
    """
    nc = rows.shape[0]
    n = rows.shape[2]
    active = 0
    for c in range(nc):
        state[0, c] = 0
        state[3, c] = 0
        state[4, c] = 0 if sc[0, c] > 0.0 else 2
        if sc[0, c] > 0.0:
            active += 1
    while active > 0:
        for c in range(nc):
            phase = state[4, c]
            if phase >= 2:
                continue
            d = rows[c, 2]
            e = rows[c, 3]
            lo = state[0, c]
            if phase == 0:
                m = lo
                while m < n - 1:
                    dd = abs(d[m]) + abs(d[m + 1])
                    if abs(e[m]) <= _EPS * dd or abs(e[m]) <= _EPS:
                        break
                    m += 1
                if m == lo:
                    state[0, c] = lo + 1
                    state[3, c] = 0
                    if lo + 1 == n:
                        state[4, c] = 2
                        active -= 1
                    continue
                state[3, c] += 1
                if state[3, c] > _QL_MAX_ITER:
                    state[4, c] = 3
                    active -= 1
                    continue
                g = (d[lo + 1] - d[lo]) / (2.0 * e[lo])
                r = math.sqrt(g * g + 1.0)
                sc[4, c] = d[m] - d[lo] + e[lo] / (g + math.copysign(r, g))
                sc[1, c] = 1.0
                sc[2, c] = 1.0
                sc[3, c] = 0.0
                state[1, c] = m
                state[2, c] = m - 1
                state[4, c] = 1
                continue
            z1 = rows[c, 0]
            z2 = rows[c, 1]
            m = state[1, c]
            i = state[2, c]
            s = sc[1, c]
            co = sc[2, c]
            shift = sc[3, c]
            g = sc[4, c]
            f = s * e[i]
            b = co * e[i]
            r = math.sqrt(f * f + g * g)
            e[i + 1] = r
            if r == 0.0:                                          # underflow: deflate here
                d[i + 1] -= shift
                e[m] = 0.0
                state[4, c] = 0
                continue
            inv = 1.0 / r
            s = f * inv
            co = g * inv
            g = d[i + 1] - shift
            r = (d[i] - g) * s + 2.0 * co * b
            shift = s * r
            d[i + 1] = g + shift
            g = co * r - b
            f = z1[i + 1]
            z1[i + 1] = s * z1[i] + co * f
            z1[i] = co * z1[i] - s * f
            f = z2[i + 1]
            z2[i + 1] = s * z2[i] + co * f
            z2[i] = co * z2[i] - s * f
            if i == lo:
                d[lo] -= shift
                e[lo] = g
                e[m] = 0.0
                state[4, c] = 0
            else:
                sc[1, c] = s
                sc[2, c] = co
                sc[3, c] = shift
                sc[4, c] = g
                state[2, c] = i - 1
