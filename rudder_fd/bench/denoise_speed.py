"""Time :meth:`rudder_fd.chain.denoise.CausalDenoiser.push` at the detector's shape.

Usage::

    python -m rudder_fd.bench.denoise_speed            # C = 13, span = 36, 20000 calls
    python -m rudder_fd.bench.denoise_speed --channels 4 --calls 5000

Prints microseconds per call (best of several repeats) for the numba fast path and the
pure-numpy reference path. The per-tick budget of the whole detector is about 100 us, and
the target for this stage is 40 us for 13 channels.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from rudder_fd.chain.denoise import RANK, WINDOW, CausalDenoiser


def signals(n_samples: int, n_channels: int, seed: int = 0) -> np.ndarray:
    """Sinusoids of random frequency and phase plus white noise (sigma 0.3), (n, C)."""
    rng = np.random.default_rng(seed)
    k = np.arange(n_samples)[:, None]
    freq = rng.uniform(0.005, 0.1, size=(2, n_channels))            # cycles per sample
    phase = rng.uniform(0.0, 2 * np.pi, size=(2, n_channels))
    clean = (np.sin(2 * np.pi * freq[0] * k + phase[0])
             + 0.5 * np.sin(2 * np.pi * freq[1] * k + phase[1]))
    return clean + rng.normal(scale=0.3, size=clean.shape)


def time_push(denoiser: CausalDenoiser, data: np.ndarray, repeats: int) -> float:
    """Best mean time per ``push`` (us) over ``repeats`` passes through ``data``."""
    for row in data[:denoiser.span + 1]:                            # warm up, fill, compile
        denoiser.push(row)
    best = np.inf
    for _ in range(repeats):
        start = time.perf_counter()
        for row in data:
            denoiser.push(row)
        best = min(best, (time.perf_counter() - start) / data.shape[0])
    return best * 1e6


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print us per call; returns 0."""
    parser = argparse.ArgumentParser(
        description=__doc__.split('\n\n')[0],
        epilog='example: python -m rudder_fd.bench.denoise_speed --calls 5000')
    parser.add_argument('--channels', type=int, default=13)
    parser.add_argument('--span', type=int, default=3 * WINDOW)
    parser.add_argument('--calls', type=int, default=20000)
    parser.add_argument('--repeats', type=int, default=5)
    args = parser.parse_args(argv)
    data = signals(args.calls, args.channels)
    fast = time_push(CausalDenoiser(args.channels, WINDOW, RANK, args.span), data, args.repeats)
    ref_data = data[:max(args.span + 1, args.calls // 20)]
    ref = time_push(CausalDenoiser(args.channels, WINDOW, RANK, args.span, fast=False),
                    ref_data, max(1, args.repeats // 2))
    print(f'CausalDenoiser.push, C={args.channels}, L={WINDOW}, R={RANK}, span={args.span}')
    print(f'  numba fast path:     {fast:8.1f} us/call')
    print(f'  numpy reference:     {ref:8.1f} us/call')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
