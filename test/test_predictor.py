"""Predictor: LSTM training, TorchScript export / load checks, the numba path, RLS baseline."""
from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pytest
import torch

from rudder_fd.errors import ModelError
from rudder_fd.chain.predictor import (
    TARGET_NAMES, LoadedModel, RlsModel, TrainResult, WindowLSTM, load_model, save_model,
    train_lstm)
from rudder_fd.chain.predictor.dataset import Segment, split_by_time, window_ends

N_FEAT = 6
NAMES = tuple(f'f{i}' for i in range(N_FEAT))
META = {'method': 'lstm', 'vehicle': 'sailfish210', 'rate_hz': 10.0}


def make_segment(rng: np.random.Generator, n: int, noise: float = 0.01) -> tuple[np.ndarray,
                                                                                  np.ndarray]:
    """AR(1) features; targets a known nonlinear function of current and lagged features."""
    e = rng.standard_normal((n, N_FEAT))
    x = np.empty((n, N_FEAT))
    x[0] = e[0]
    for t in range(1, n):
        x[t] = 0.8 * x[t - 1] + 0.6 * e[t]
    x[:, 5] *= 100.0
    lag2 = np.vstack([np.zeros((2, N_FEAT)), x[:-2]])
    lag3 = np.vstack([np.zeros((3, N_FEAT)), x[:-3]])
    y = np.stack([np.sin(lag2[:, 0]),
                  x[:, 1] + 0.5 * lag2[:, 2],
                  np.tanh(x[:, 3]) - 0.5 * lag3[:, 4] + 0.002 * x[:, 5]], axis=1)
    return x, y + noise * rng.standard_normal(y.shape)


@pytest.fixture(scope='module')
def segments() -> list[tuple[np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(1)
    return [make_segment(rng, 2500), make_segment(rng, 1500)]


@pytest.fixture(scope='module')
def trained(segments) -> TrainResult:
    # Faster settings than Table 3 so the test stays short; the defaults are benchmarked.
    return train_lstm(segments, NAMES, window=10, epochs=25, batch_size=64, lr=1e-2,
                      weight_decay=1e-4, seed=3, progress=False)


@pytest.fixture()
def saved(trained, tmp_path) -> Path:
    path = tmp_path / 'm.pt'
    save_model(path, trained, META)
    return path


def scripted(module: torch.nn.Module) -> torch.jit.ScriptModule:
    with warnings.catch_warnings():
        warnings.filterwarnings('ignore', message=r'`torch\.jit\.\w+` is deprecated')
        return torch.jit.script(module)


def test_training_learns_the_problem(trained):
    assert trained.n_train_windows == (2000 - 9) + (1200 - 9)
    assert trained.n_val_windows == (500 - 9) + (300 - 9)
    best = trained.val_loss[trained.best_epoch - 1]
    assert best == min(trained.val_loss)
    # z-scored targets: predicting the mean scores ~1; the trained net explains > 90 %.
    assert best < 0.1 and best < 0.25 * trained.val_loss[0]
    assert [m.name for m in trained.metrics] == list(TARGET_NAMES)
    stds = np.array([0.64, 1.05, 0.8])  # target stds of make_segment
    rmse = np.array([m.rmse for m in trained.metrics])
    mae = np.array([m.mae for m in trained.metrics])
    assert np.all(rmse < 0.4 * stds), rmse
    assert np.all(mae <= rmse)


def test_metrics_are_eq20_on_validation_windows(trained, segments):
    split = split_by_time([Segment(*s) for s in segments], 10, 0.2)
    x, y, ends = window_ends(split.val, 10)
    windows = np.stack([x[e - 9:e + 1] for e in ends])
    with torch.no_grad():
        pred = trained.module(torch.tensor(windows, dtype=torch.float32)).double().numpy()
    err = y[ends] - pred
    np.testing.assert_allclose([m.rmse for m in trained.metrics],
                               np.sqrt(np.mean(err ** 2, axis=0)), rtol=1e-5)
    np.testing.assert_allclose([m.mae for m in trained.metrics],
                               np.mean(np.abs(err), axis=0), rtol=1e-5)


def test_training_is_deterministic(segments):
    runs = [train_lstm(segments, NAMES, window=10, epochs=2, batch_size=128, seed=7,
                       progress=False) for _ in range(2)]
    a, b = (r.module.state_dict() for r in runs)
    assert a.keys() == b.keys()
    for key in a:
        assert torch.equal(a[key], b[key]), key
    assert runs[0].val_loss == runs[1].val_loss
    other = train_lstm(segments, NAMES, window=10, epochs=2, batch_size=128, seed=8,
                       progress=False)
    assert not torch.equal(other.module.state_dict()['head.weight'], a['head.weight'])


def test_restarts_keep_the_seed_of_lowest_validation_loss(segments):
    """Three runs from seeds 7, 8 and 9: the one returned is, weight for weight, the single run of
    the seed whose best validation loss was lowest, and its config names that seed."""
    single = {s: train_lstm(segments, NAMES, window=10, epochs=3, batch_size=128, seed=s, progress=False)
              for s in (7, 8, 9)}
    best = {s: min(r.val_loss) for s, r in single.items()}
    assert len(set(best.values())) == 3
    seen = []
    result = train_lstm(segments, NAMES, window=10, epochs=3, batch_size=128, seed=7, restarts=3,
                        progress=seen.append)
    pick = min(best, key=best.get)
    assert result.config.seed == pick and result.config.restarts == 3
    assert result.restart_val_loss == tuple(best[s] for s in (7, 8, 9))
    a, b = result.module.state_dict(), single[pick].module.state_dict()
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert result.metrics == single[pick].metrics and result.val_loss == single[pick].val_loss
    assert [(r.restart, r.epoch) for r in seen] == [(k, e) for k in (1, 2, 3) for e in (1, 2, 3)]
    assert all(r.restarts == 3 for r in seen)
    with pytest.raises(ValueError, match='restarts'):
        train_lstm(segments, NAMES, window=10, epochs=1, restarts=0, progress=False)


def test_progress_callback_and_stderr(segments, capsys):
    seen = []
    train_lstm(segments, NAMES, window=10, epochs=2, progress=seen.append)
    assert [r.epoch for r in seen] == [1, 2]
    assert all(r.epochs == 2 and np.isfinite(r.val_loss) for r in seen)
    train_lstm(segments, NAMES, window=10, epochs=2, progress=True)
    err = capsys.readouterr().err
    # not a terminal: plain lines, no carriage returns (a log file stays readable)
    assert '\r' not in err and err.splitlines()[-1].startswith('epoch    2/2') and err.endswith('\n')
    train_lstm(segments, NAMES, window=10, epochs=1, progress=False)
    assert capsys.readouterr().err == ''


def test_short_segments_are_skipped_with_a_warning(segments):
    rng = np.random.default_rng(5)
    short = make_segment(rng, 7)
    result = train_lstm([segments[1], short], NAMES, window=10, epochs=1, progress=False)
    assert result.n_train_windows == 1200 - 9
    assert any('segment 1 has 7 samples' in w for w in result.warnings)
    with pytest.raises(ValueError, match='no training window'):
        train_lstm([short], NAMES, window=10, epochs=1, progress=False)


def test_bad_input_is_rejected(segments):
    x, y = segments[0]
    with pytest.raises(ValueError, match=r'segment 0: x has shape'):
        train_lstm([(x[:, :3], y)], NAMES, epochs=1, progress=False)
    bad = x.copy()
    bad[3, 2] = np.nan
    with pytest.raises(ValueError, match='NaN'):
        train_lstm([(bad, y)], NAMES, epochs=1, progress=False)


def test_constant_feature_gets_unit_std(segments):
    x, y = segments[1]
    x = x.copy()
    x[:, 2] = 4.0
    result = train_lstm([(x, y)], NAMES, window=10, epochs=1, progress=False)
    assert float(result.module.x_std[2]) == 1.0
    assert float(result.module.x_mean[2]) == 4.0


def test_torchscript_equals_eager(trained):
    module = trained.module
    script = scripted(module)
    rng = np.random.default_rng(0)
    for length in (1, 4, 10, 15):
        x = torch.tensor(rng.standard_normal((8, length, N_FEAT)) * [1, 1, 1, 1, 1, 100],
                         dtype=torch.float32)
        with torch.no_grad():
            np.testing.assert_allclose(script(x).numpy(), module(x).numpy(), atol=1e-6, rtol=0)


def test_round_trip_gives_identical_predictions(trained, saved, segments):
    model = load_model(saved, expect={'feature_names': NAMES, 'rate_hz': 10.0,
                                      'vehicle': 'sailfish210', 'method': 'lstm'})
    assert isinstance(model, LoadedModel)
    assert model.feature_names == NAMES and model.target_names == TARGET_NAMES
    assert model.window == 10 and model.method == 'lstm'
    meta = model.metadata
    assert meta['format_version'] == 1 and meta['architecture']['hidden_size'] == 7
    assert meta['normalization']['x_std'][5] > 10.0
    assert meta['torch_version'] == torch.__version__
    x = segments[0][0]
    windows = np.stack([x[i:i + 10] for i in range(0, 400, 7)])
    with torch.no_grad():
        expected = scripted(trained.module)(torch.tensor(windows, dtype=torch.float32)).numpy()
    np.testing.assert_array_equal(model.predict_batch(windows), expected.astype(np.float64))
    for w in windows[:10]:
        np.testing.assert_array_equal(model.predict_window_torch(w),
                                      model.predict_batch(w[None])[0])
        np.testing.assert_allclose(model.predict_window(w), model.predict_window_torch(w),
                                   atol=1e-5, rtol=0)
    again = load_model(saved)
    np.testing.assert_array_equal(again.predict_batch(windows), model.predict_batch(windows))


def test_warm_up_windows_and_shape_checks(saved, segments):
    model = load_model(saved)
    x = segments[0][0][:10]
    for n in (1, 3, 9):
        np.testing.assert_allclose(model.predict_window(x[-n:]), model.predict_window_torch(x[-n:]),
                                   atol=1e-5, rtol=0)
    assert not np.allclose(model.predict_window(x[-3:]), model.predict_window(x))
    with pytest.raises(ValueError, match=r'expected \(1..10, 6\)'):
        model.predict_window(segments[0][0][:11])
    with pytest.raises(ValueError, match='expected'):
        model.predict_window(x[:, :5])


def test_no_torchscript_deprecation_warning_escapes(trained, tmp_path):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('always')
        save_model(tmp_path / 'w.pt', trained, META)
        load_model(tmp_path / 'w.pt')
    assert not [w for w in caught if 'deprecated' in str(w.message)]


def one_line_error(path: Path, **kwargs) -> str:
    with pytest.raises(ModelError) as info:
        load_model(path, **kwargs)
    msg = str(info.value)
    assert '\n' not in msg and f"'{path}'" in msg
    return msg


def test_expect_mismatch_names_key_and_values(saved):
    msg = one_line_error(saved, expect={'rate_hz': 5.0})
    assert 'rate_hz is 10.0, expected 5.0' in msg
    msg = one_line_error(saved, expect={'vehicle': 'remus100'})
    assert "vehicle is 'sailfish210', expected 'remus100'" in msg
    msg = one_line_error(saved, expect={'feature_names': NAMES[:3] + ('u',) + NAMES[4:] + ('z',)})
    assert 'feature_names' in msg and "index 3: 'f3', expected 'u'" in msg
    msg = one_line_error(saved, expect={'threshold': 1.0})
    assert "no 'threshold'" in msg


def test_corrupted_pt_is_refused(saved):
    data = bytearray(saved.read_bytes())
    data[len(data) // 2] ^= 0xFF
    saved.write_bytes(bytes(data))
    assert 'sha256' in one_line_error(saved)


def test_missing_or_broken_json_is_refused(saved):
    json_path = saved.with_suffix('.json')
    meta = json.loads(json_path.read_text())
    json_path.write_text('{"format_version": 1,')
    assert 'unreadable' in one_line_error(saved)
    json_path.write_text(json.dumps({k: v for k, v in meta.items() if k != 'window'}))
    assert "lacks 'window'" in one_line_error(saved)
    json_path.write_text(json.dumps({**meta, 'format_version': 99}))
    assert 'format_version is 99' in one_line_error(saved)
    json_path.write_text(json.dumps({**meta, 'method': 'rls'}))
    assert "method is 'rls'" in one_line_error(saved)
    json_path.unlink()
    assert 'metadata file' in one_line_error(saved)
    saved.unlink()
    assert 'file not found' in one_line_error(saved)


def test_save_validates_method_and_conflicts(trained, tmp_path):
    with pytest.raises(ValueError, match='method'):
        save_model(tmp_path / 'a.pt', trained, {'vehicle': 'x'})
    with pytest.raises(ValueError, match='method'):
        save_model(tmp_path / 'a.pt', trained, {'method': 'rls'})
    with pytest.raises(ValueError, match='window'):
        save_model(tmp_path / 'a.pt', trained, {'method': 'svd-lstm', 'window': 20})
    with pytest.raises(ValueError, match=r"\.pt"):
        save_model(tmp_path / 'a.json', trained, META)
    meta = save_model(tmp_path / 'b.pt', trained.module,
                      {'method': 'svd-lstm', 'feature_names': NAMES})
    assert meta['method'] == 'svd-lstm' and 'training' not in meta


def test_sensitivity_matches_finite_differences(saved, segments):
    model = load_model(saved)
    x = segments[0][0][200:210]
    jac = model.sensitivity(x)
    assert jac.shape == (3, N_FEAT)
    fd = np.empty_like(jac)
    for i in range(N_FEAT):
        h = 1e-4 * (100.0 if i == 5 else 1.0)
        up, down = x.copy(), x.copy()
        up[-1, i] += h
        down[-1, i] -= h
        fd[:, i] = (model.predict_window(up) - model.predict_window(down)) / (2 * h)
    np.testing.assert_allclose(jac, fd, rtol=1e-3, atol=1e-3 * np.abs(fd).max())
    assert np.abs(jac[2, 5]) > 0.0


def linear_segments(rng: np.random.Generator, theta: np.ndarray, bias: np.ndarray,
                    sizes: tuple[int, ...]) -> list[tuple[np.ndarray, np.ndarray]]:
    segs = []
    for n in sizes:
        x = rng.standard_normal((n, theta.shape[1])) * np.arange(1, theta.shape[1] + 1) + 3.0
        segs.append((x, x @ theta.T + bias))
    return segs


def test_rls_recovers_exact_linear_coefficients(tmp_path):
    rng = np.random.default_rng(2)
    theta = rng.standard_normal((3, N_FEAT))
    bias = np.array([0.3, -1.0, 2.0])
    segs = linear_segments(rng, theta, bias, (600, 400))
    rls = RlsModel(NAMES, forgetting=1.0, window=10)
    fit = rls.fit(segs)
    np.testing.assert_allclose(rls.theta, theta, atol=1e-6)
    np.testing.assert_allclose(rls.bias, bias, atol=1e-6)
    np.testing.assert_array_equal(rls.sensitivity(), rls.theta)
    assert fit.n_train == (480 - 9) + (320 - 9) and fit.n_val == (120 - 9) + (80 - 9)
    assert all(m.rmse < 1e-5 for m in fit.metrics)

    path = tmp_path / 'rls.pt'
    meta = save_model(path, rls, {'vehicle': 'sailfish210', 'rate_hz': 10.0})
    assert meta['method'] == 'rls' and meta['architecture']['type'] == 'affine'
    model = load_model(path, expect={'method': 'rls', 'feature_names': NAMES})
    window = segs[0][0][:10]
    np.testing.assert_allclose(model.predict_window(window), rls.predict(window[-1]), atol=1e-12)
    np.testing.assert_allclose(model.predict_window_torch(window), rls.predict(window[-1]),
                               atol=1e-12)
    np.testing.assert_allclose(model.predict_batch(window[None])[0], rls.predict(window[-1]),
                               atol=1e-12)
    np.testing.assert_allclose(model.sensitivity(window), rls.theta, atol=1e-12)
    np.testing.assert_allclose(rls.predict_batch(segs[1][0]), segs[1][1], atol=1e-5)


def test_rls_forgetting_tracks_a_change():
    rng = np.random.default_rng(4)
    theta_a = rng.standard_normal((3, N_FEAT))
    theta_b = theta_a + 1.0
    bias = np.zeros(3)
    first, = linear_segments(rng, theta_a, bias, (3000,))
    second, = linear_segments(rng, theta_b, bias, (3000,))
    seg = (np.vstack([first[0], second[0]]), np.vstack([first[1], second[1]]))
    slow = RlsModel(NAMES, forgetting=1.0, window=1)
    fast = RlsModel(NAMES, forgetting=0.99, window=1)
    slow.fit([seg], val_fraction=0.0)
    fast.fit([seg], val_fraction=0.0)
    assert np.abs(fast.theta - theta_b).max() < 1e-3
    assert np.abs(slow.theta - theta_b).max() > 0.2


def test_rls_constant_feature_has_zero_coefficient():
    rng = np.random.default_rng(6)
    theta = rng.standard_normal((3, N_FEAT))
    theta[:, 1] = 0.0
    (x, y), = linear_segments(rng, theta, np.zeros(3), (500,))
    x[:, 1] = 7.0
    rls = RlsModel(NAMES, forgetting=1.0, window=1)
    rls.fit([(x, x @ theta.T)])
    assert np.all(rls.theta[:, 1] == 0.0)
    np.testing.assert_allclose(rls.theta, theta, atol=1e-6)


def test_split_is_by_time_without_shared_samples():
    x = np.arange(100, dtype=float)[:, None] * np.ones((1, N_FEAT))
    y = np.zeros((100, 3))
    split = split_by_time([Segment(x, y)], 10, 0.2)
    assert split.train[0].x[-1, 0] == 79 and split.val[0].x[0, 0] == 80
    xv, _, ends = window_ends(split.val, 10)
    assert xv[ends[0] - 9, 0] == 80 and len(ends) == 11
    assert isinstance(WindowLSTM(N_FEAT).window, int)
