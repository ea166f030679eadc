"""Speed of the predictor: ``predict_window`` per call and LSTM training time.

Usage::

    python -m rudder_fd.bench.predictor_speed                  # 20 epochs, extrapolated to 500
    python -m rudder_fd.bench.predictor_speed --epochs 500     # the full Table 3 run
    python -m rudder_fd.bench.predictor_speed --batch-sizes 256 512 1024

The training problem is synthetic: ``F = 30`` AR(1) features at 10 Hz, targets a nonlinear
function of current and lagged features, 5 segments of 10 000 samples (about 40 k training and
10 k validation windows of ``W = 20``), i.e. some 1.4 h of data.
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path
from typing import Callable, Sequence

import numpy as np
import torch

from rudder_fd.chain.predictor import RlsModel, load_model, save_model, train_lstm

N_FEAT = 30
WINDOW = 20


def synthetic_segments(n_segments: int = 5, n: int = 10_000,
                       seed: int = 0) -> list[tuple[np.ndarray, np.ndarray]]:
    """AR(1) features ``(n, 30)``; targets ``(n, 3)`` from current and 2-step-lagged rows."""
    rng = np.random.default_rng(seed)
    mix = rng.standard_normal((3, N_FEAT)) / np.sqrt(N_FEAT)
    segs = []
    for _ in range(n_segments):
        e = rng.standard_normal((n, N_FEAT))
        x = np.empty((n, N_FEAT))
        x[0] = e[0]
        for t in range(1, n):
            x[t] = 0.9 * x[t - 1] + 0.44 * e[t]
        lag = np.vstack([np.zeros((2, N_FEAT)), x[:-2]])
        y = np.stack([np.tanh(lag @ mix[0]), x @ mix[1] + 0.3 * x[:, 0] * x[:, 1],
                      np.sin(x @ mix[2])], axis=1)
        segs.append((x, y + 0.02 * rng.standard_normal(y.shape)))
    return segs


def per_call_us(fn: Callable[[], object], calls: int, warmup: int = 200) -> float:
    """Median over 5 repeats of the mean wall time of ``fn()`` (microseconds)."""
    for _ in range(warmup):
        fn()
    runs = []
    for _ in range(5):
        start = time.perf_counter()
        for _ in range(calls):
            fn()
        runs.append((time.perf_counter() - start) / calls * 1e6)
    return float(np.median(runs))


def main(argv: Sequence[str] | None = None) -> int:
    """Print predict_window us/call and training time; return 0."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--epochs', type=int, default=20,
                        help='epochs to run; the time is extrapolated to 500 (default 20)')
    parser.add_argument('--batch-sizes', type=int, nargs='+', default=[256])
    parser.add_argument('--calls', type=int, default=5000, help='calls per timing repeat')
    args = parser.parse_args(argv)

    segs = synthetic_segments()
    names = tuple(f'f{i}' for i in range(N_FEAT))
    print(f'torch {torch.__version__}, threads for training 2, for inference 1')
    result = None
    for batch in args.batch_sizes:
        start = time.perf_counter()
        result = train_lstm(segs, names, window=WINDOW, epochs=args.epochs, batch_size=batch,
                            progress=False)
        total = time.perf_counter() - start
        per_epoch = result.elapsed_s / args.epochs
        rmse = ', '.join(f'{m.name} {m.rmse:.4f}' for m in result.metrics)
        print(f'train: batch {batch}: {result.n_train_windows} train / {result.n_val_windows} '
              f'val windows, {args.epochs} epochs in {total:.1f} s ({per_epoch:.3f} s/epoch, '
              f'500 epochs ~ {per_epoch * 500 / 60:.1f} min); best val loss '
              f'{min(result.val_loss):.4f} @ {result.best_epoch}; val RMSE {rmse}')
    assert result is not None
    rls = RlsModel(names, window=WINDOW)
    start = time.perf_counter()
    fit = rls.fit(segs)
    print(f'rls fit: {fit.n_train} steps in {time.perf_counter() - start:.2f} s; val RMSE '
          + ', '.join(f'{m.name} {m.rmse:.4f}' for m in fit.metrics))

    with tempfile.TemporaryDirectory() as tmp:
        lstm_path = Path(tmp) / 'lstm.pt'
        rls_path = Path(tmp) / 'rls.pt'
        save_model(lstm_path, result, {'method': 'lstm'})
        save_model(rls_path, rls, {'method': 'rls'})
        model = load_model(lstm_path)
        rls_model = load_model(rls_path)
    torch.set_num_threads(1)
    window = segs[0][0][:WINDOW]
    rows = [
        ('predict_window (numba), W=20', lambda: model.predict_window(window)),
        ('predict_window (numba), W=5', lambda: model.predict_window(window[-5:])),
        ('predict_window_torch, W=20', lambda: model.predict_window_torch(window)),
        ('predict_window_torch, W=5', lambda: model.predict_window_torch(window[-5:])),
        ('sensitivity, W=20', lambda: model.sensitivity(window)),
        ('rls predict_window', lambda: rls_model.predict_window(window)),
    ]
    for label, fn in rows:
        calls = args.calls if 'sensitivity' not in label else max(args.calls // 10, 100)
        print(f'{label:32s} {per_call_us(fn, calls):8.1f} us/call')
    x = segs[0][0]
    batch = np.stack([x[i:i + WINDOW] for i in range(len(x) - WINDOW + 1)])
    start = time.perf_counter()
    model.predict_batch(batch)
    elapsed = time.perf_counter() - start
    print(f'predict_batch: {len(batch)} windows in {elapsed * 1e3:.0f} ms '
          f'({elapsed / len(batch) * 1e6:.1f} us/window)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
