"""Hankel / SSA SVD denoising (paper section 3.3, Eq. 11-12): batch and causal forms."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from rudder_fd.chain.denoise import RANK, WINDOW, CausalDenoiser, hankel_denoise

TOL = 1e-9


def two_sinusoids(n: int) -> np.ndarray:
    k = np.arange(n)
    return np.sin(2 * np.pi * k / 40.0) + 0.6 * np.sin(2 * np.pi * k / 13.0 + 0.7)


def three_sinusoids(n: int) -> np.ndarray:
    k = np.arange(n)
    return (np.sin(2 * np.pi * k / 37.0) + 0.5 * np.cos(2 * np.pi * k / 11.0 + 0.3)
            + 0.25 * np.sin(2 * np.pi * k / 5.3 + 1.1))


def reference_svd_gap(series: np.ndarray, window: int, rank: int) -> float:
    """Relative gap between the kept and the first dropped squared singular value (0 where
    every one is kept: the fast path works on their squares, so a kept one under rounding
    there is as ill-defined as a tie)."""
    traj = np.lib.stride_tricks.sliding_window_view(series, series.shape[0] - window + 1)
    s = np.linalg.svd(traj, compute_uv=False)
    if s[0] == 0.0:
        return np.inf
    s = s / s[0]
    kept = s[min(rank, s.shape[0]) - 1]
    dropped = s[rank] if rank < s.shape[0] else 0.0
    return kept ** 2 - dropped ** 2


def rms(a: np.ndarray) -> float:
    return float(np.sqrt(np.mean(a ** 2)))


# --- batch -----------------------------------------------------------------------------

def test_batch_matches_explicit_construction():
    rng = np.random.default_rng(1)
    x = rng.normal(size=30)
    L, R = 5, 2
    M = x.size - L + 1
    X = np.array([[x[i + j] for j in range(M)] for i in range(L)])            # Eq. 11
    u, s, vt = np.linalg.svd(X)
    XR = (u[:, :R] * s[:R]) @ vt[:R]
    expect = np.array([np.mean([XR[i, k - i] for i in range(L) if 0 <= k - i < M])
                       for k in range(x.size)])
    np.testing.assert_allclose(hankel_denoise(x, L, R), expect, atol=1e-12)


def test_batch_shapes_and_channels_are_independent():
    rng = np.random.default_rng(2)
    x = rng.normal(size=(50, 3))
    y = hankel_denoise(x)
    assert y.shape == x.shape
    for c in range(3):
        np.testing.assert_allclose(y[:, c], hankel_denoise(x[:, c]), atol=1e-12)


def test_full_rank_is_identity():
    x = np.random.default_rng(3).normal(size=40)
    np.testing.assert_allclose(hankel_denoise(x, 8, 8), x, atol=1e-12)


def test_sum_of_three_sinusoids_passes_unchanged_batch():
    x = three_sinusoids(200)
    np.testing.assert_allclose(hankel_denoise(x, WINDOW, RANK), x, atol=TOL)


def test_batch_reduces_noise():
    clean = two_sinusoids(600)
    noisy = clean + np.random.default_rng(4).normal(scale=0.3, size=clean.size)
    raw_error = rms(noisy - clean)
    batch_error = rms(hankel_denoise(noisy) - clean)
    assert raw_error == pytest.approx(0.3, rel=0.1)
    assert batch_error < 0.8 * raw_error


@pytest.mark.parametrize('kwargs, match', [
    ({'window': 12, 'rank': 0}, 'rank=0, window=12'),
    ({'window': 4, 'rank': 5}, 'rank=5, window=4'),
    ({'window': 30, 'rank': 6}, 'window=30 .* N=20'),
])
def test_batch_validation(kwargs, match):
    with pytest.raises(ValueError, match=match):
        hankel_denoise(np.zeros(20), **kwargs)


def test_batch_rejects_bad_shape_and_nonfinite():
    with pytest.raises(ValueError, match='shape'):
        hankel_denoise(np.zeros((20, 2, 2)))
    x = np.zeros(20)
    x[3] = np.nan
    with pytest.raises(ValueError, match='NaN'):
        hankel_denoise(x)


# --- causal ----------------------------------------------------------------------------

@pytest.mark.parametrize('fast', [True, False])
def test_causal_is_last_row_of_batch_on_the_buffer(fast):
    rng = np.random.default_rng(5)
    data = rng.normal(size=(120, 4)) + np.sin(np.arange(120) / 4.0)[:, None]
    den = CausalDenoiser(4, window=12, rank=6, span=36, fast=fast)
    for k, row in enumerate(data):
        y = den.push(row)
        n = k + 1
        if n < 12:
            np.testing.assert_array_equal(y, row)
            assert not den.filled
            continue
        expect = hankel_denoise(data[max(0, n - 36):n], 12, 6)[-1]
        np.testing.assert_allclose(y, expect, atol=TOL, rtol=0)
        assert den.filled == (n >= 36)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_fast_path_equals_batch_for_random_signals_and_shapes(data):
    window = data.draw(st.integers(2, 14), label='window')
    rank = data.draw(st.integers(1, window), label='rank')
    span = data.draw(st.integers(window, 3 * window + 5), label='span')
    channels = data.draw(st.integers(1, 5), label='channels')
    length = data.draw(st.integers(1, span + 20), label='length')
    series = data.draw(arrays(np.float64, (length, channels),
                              elements=st.floats(-10.0, 10.0, allow_subnormal=False)),
                       label='series')
    fast = CausalDenoiser(channels, window, rank, span)
    slow = CausalDenoiser(channels, window, rank, span, fast=False)
    for k, row in enumerate(series):
        y = fast.push(row)
        y_ref = slow.push(row)
        n = k + 1
        buffer = series[max(0, n - span):n]
        if n < window:
            np.testing.assert_array_equal(y, row)
            continue
        expect = hankel_denoise(buffer, window, rank)[-1]
        np.testing.assert_allclose(y_ref, expect, atol=1e-12, rtol=0)
        for c in range(channels):
            # At a tie between the R-th and (R+1)-th singular value the rank-R part is not
            # unique (e.g. a lone spike); compare only where it is well defined.
            if reference_svd_gap(buffer[:, c], window, rank) > 1e-6:
                assert abs(y[c] - expect[c]) <= TOL * max(1.0, np.abs(buffer[:, c]).max())


def test_sum_of_three_sinusoids_passes_unchanged_causal():
    x = three_sinusoids(300)
    den = CausalDenoiser(1)
    y = np.array([den.push(np.array([v]))[0] for v in x])
    np.testing.assert_allclose(y, x, atol=TOL)


def test_causal_reduces_noise():
    clean = two_sinusoids(2000)
    noisy = clean + np.random.default_rng(6).normal(scale=0.3, size=clean.size)
    den = CausalDenoiser(1)
    y = np.array([den.push(np.array([v]))[0] for v in noisy])
    settled = slice(36, None)
    raw_error = rms(noisy[settled] - clean[settled])
    causal_error = rms(y[settled] - clean[settled])
    # The newest sample is one element of X_R (no averaging), so the gain is small (~5 %).
    assert causal_error < 0.97 * raw_error


def test_reset_forgets_the_buffer():
    rng = np.random.default_rng(7)
    den = CausalDenoiser(2, span=20)
    for row in rng.normal(size=(30, 2)):
        den.push(row)
    assert den.filled
    den.reset()
    assert not den.filled
    row = np.array([1.0, -2.0])
    np.testing.assert_array_equal(den.push(row), row)


def test_all_zero_window_gives_zero():
    den = CausalDenoiser(2)
    for _ in range(40):
        y = den.push(np.zeros(2))
    np.testing.assert_array_equal(y, np.zeros(2))


def test_causal_rejects_nonfinite_without_changing_state():
    rng = np.random.default_rng(8)
    data = rng.normal(size=(20, 3))
    den = CausalDenoiser(3)
    for row in data[:15]:
        den.push(row)
    with pytest.raises(ValueError, match='NaN or inf'):
        den.push(np.array([0.0, np.inf, 0.0]))
    y = den.push(data[15])
    np.testing.assert_allclose(y, hankel_denoise(data[:16])[-1], atol=TOL)


@pytest.mark.parametrize('args, match', [
    ((0,), 'n_channels'),
    ((3, 12, 0), 'rank=0, window=12'),
    ((3, 4, 6), 'rank=6, window=4'),
    ((3, 12, 6, 10), 'span=10, window=12'),
])
def test_causal_validation(args, match):
    with pytest.raises(ValueError, match=match):
        CausalDenoiser(*args)


def test_causal_rejects_wrong_shape():
    with pytest.raises(ValueError, match=r'shape \(3,\)'):
        CausalDenoiser(3).push(np.zeros(4))
