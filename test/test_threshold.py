"""Adaptive threshold (paper section 3.4, Algorithm 1, Eq. 13-16)."""
from __future__ import annotations

import json

import numpy as np
import pytest
from scipy import stats

from rudder_fd.chain.features import FEATURE_NAMES
from rudder_fd.errors import ModelError
from rudder_fd.chain.threshold import (CHANNELS, ThresholdCalibration, adaptive_threshold, calibrate, fit_growth,
                                      lilliefors, sensor_accuracy_term)


def test_lilliefors_accepts_normal_and_rejects_exponential():
    rng = np.random.default_rng(7)
    _, p_normal = lilliefors(rng.normal(3.0, 0.2, 400))
    _, p_exp = lilliefors(rng.exponential(1.0, 400))
    assert p_normal > 0.2
    assert p_exp < 0.005


def test_lilliefors_statistic_is_ks_distance_to_fitted_normal():
    x = np.random.default_rng(1).normal(0.0, 1.0, 300)
    stat, _ = lilliefors(x)
    ks = stats.kstest(x, 'norm', args=(x.mean(), x.std(ddof=1))).statistic
    assert stat == pytest.approx(ks, abs=1e-12)


def test_lilliefors_is_reproducible_and_subsamples_evenly():
    x = np.random.default_rng(2).normal(size=5000)
    assert lilliefors(x) == lilliefors(x)
    idx = np.linspace(0, x.size - 1, 1000).round().astype(int)
    assert lilliefors(x) == lilliefors(x[idx])


@pytest.mark.parametrize('bad, match', [(np.ones(10), 'constant'), (np.arange(4.0), 'at least 5'),
                                        (np.array([1.0, 2.0, np.nan, 3.0, 4.0, 5.0]), 'NaN'),
                                        (np.ones((3, 3)), 'one-dimensional')])
def test_lilliefors_validates_input(bad, match):
    with pytest.raises(ValueError, match=match):
        lilliefors(bad)


def _residuals(n: int = 2000) -> np.ndarray:
    rng = np.random.default_rng(11)
    return np.column_stack([rng.normal(0.01, 0.02, n), rng.normal(-0.003, 0.05, n),
                            rng.exponential(0.1, n), rng.normal(0.0, 0.004, n)])


def test_calibrate_numbers():
    r = _residuals()
    cal = calibrate(r)
    assert cal.channels == CHANNELS
    assert cal.n_samples == 2000
    assert cal.z == 1.96
    np.testing.assert_allclose(cal.mean, r.mean(axis=0), rtol=0, atol=1e-15)
    # Eq. 13: population standard deviation (divide by N)
    np.testing.assert_allclose(cal.sigma, np.sqrt(((r - r.mean(axis=0)) ** 2).sum(axis=0) / 2000), rtol=1e-12)
    assert cal.normal == (True, True, False, True)
    assert cal.lilliefors_p[2] < 0.01
    np.testing.assert_allclose(cal.model_band, 1.96 * np.array(cal.sigma))


def test_calibration_round_trips_through_json():
    cal = calibrate(_residuals(), z=2.5)
    back = ThresholdCalibration.from_dict(json.loads(json.dumps(cal.to_dict())))
    assert back == cal


def test_calibration_from_dict_reports_missing_key():
    data = calibrate(_residuals()).to_dict()
    del data['sigma']
    with pytest.raises(ModelError, match="missing key 'sigma'"):
        ThresholdCalibration.from_dict(data)
    data = calibrate(_residuals()).to_dict()
    data['mean'] = data['mean'][:3]
    with pytest.raises(ModelError, match='mean has 3 values for 4 channels'):
        ThresholdCalibration.from_dict(data)


@pytest.mark.parametrize('bad, match', [(np.zeros((10, 3)), r'shape \(N, 4\)'), (np.zeros((4, 4)), 'at least 5'),
                                        (np.full((10, 4), np.nan), 'NaN')])
def test_calibrate_validates_input(bad, match):
    with pytest.raises(ValueError, match=match):
        calibrate(bad)


def test_sensor_accuracy_term_is_eq15_plus_output_accuracy():
    sens = np.array([[1.0, -2.0, 0.0], [0.5, 0.5, 0.5], [0.0, 0.0, -4.0], [1.0, 1.0, 1.0]])
    kappa = np.array([0.1, 0.2, 0.3])
    kappa_out = np.array([0.01, 0.02, 0.03, 0.04])
    term = sensor_accuracy_term(sens, kappa, kappa_out)
    np.testing.assert_allclose(term, [0.1 + 0.4 + 0.01, 0.05 + 0.1 + 0.15 + 0.02, 1.2 + 0.03, 0.6 + 0.04])
    batch = sensor_accuracy_term(np.stack([sens, 2 * sens]), np.stack([kappa, kappa]), kappa_out)
    np.testing.assert_allclose(batch[0], term)
    np.testing.assert_allclose(batch[1], 2 * (term - kappa_out) + kappa_out)


def test_sensor_accuracy_term_validates():
    with pytest.raises(ValueError, match='kappa must have 3 features'):
        sensor_accuracy_term(np.zeros((4, 3)), np.zeros(2), np.zeros(4))
    with pytest.raises(ValueError, match='kappa_out must have shape'):
        sensor_accuracy_term(np.zeros((4, 3)), np.zeros(3), np.zeros(3))
    with pytest.raises(ValueError, match='>= 0'):
        sensor_accuracy_term(np.zeros((4, 3)), -np.ones(3), np.zeros(4))


def test_adaptive_threshold_is_eq16():
    cal = ThresholdCalibration(CHANNELS, (0.0,) * 4, (0.01, 0.02, 0.5, 0.03), 1.96, (0.5,) * 4, (True,) * 4, 100)
    term = np.array([0.001, 0.002, 0.003, 0.004])
    np.testing.assert_allclose(adaptive_threshold(cal, term), 1.96 * np.array([0.01, 0.02, 0.5, 0.03]) + term)
    with pytest.raises(ValueError, match='4 channels'):
        adaptive_threshold(cal, np.zeros(3))


# -- the model-error term that grows with the manoeuvre ------------------------------------------

def test_fit_growth_recovers_how_sigma_grows_with_activity():
    """sigma(t) = s0 + s1 a(t): the fit finds s1 from |e| of normal residuals, and 0 where there is no growth."""
    rng = np.random.default_rng(5)
    n = 40_000
    a = rng.uniform(0.0, 0.6, n)
    activity = np.column_stack([np.zeros(n), np.zeros(n), a, a])
    e = np.column_stack([rng.normal(0, 0.01, n), rng.normal(0, 0.02, n),
                         rng.normal(0, 1.0, n) * (0.02 + 0.3 * a),      # grows: s1 = 0.3
                         rng.normal(0, 0.01, n)])                          # does not grow
    rel = fit_growth(e, activity)[1]
    assert rel[0] == 0.0 and rel[1] == 0.0            # no activity on the channel: no term
    assert rel[2] == pytest.approx(0.3, rel=0.03)
    assert rel[3] == pytest.approx(0.0, abs=0.002)
    with pytest.raises(ValueError, match='same'):
        fit_growth(e, activity[:, :3])[1]
    s0, s1 = fit_growth(e, activity)
    assert s1 == rel
    assert s0[2] == pytest.approx(0.02, rel=0.05)        # sigma at rest, not the pooled one
    assert s0[0] == s0[1] == 0.0                        # no activity: the band keeps sigma
    assert s0[3] == 0.0 or s0[3] == pytest.approx(0.01, rel=0.05)   # no growth: a noise-level slope at most
    proportional = rng.normal(0, 1.0, n) * (0.3 * a)                 # sigma = s1 a: no positive intercept
    s0p, s1p = fit_growth(np.column_stack([proportional]), np.column_stack([a]))
    assert s0p == (0.0,) and s1p[0] == pytest.approx(0.3, rel=0.03)  # slope kept, base = pooled sigma
    assert fit_growth(np.column_stack([e[:, 2]]), np.full((n, 1), 0.4)) == ((0.0,), (0.0,))  # constant activity
    assert float(np.std(e[:, 2])) > 3 * s0[2]


def test_calibration_keeps_its_relative_term_and_reads_older_files_as_none():
    cal = calibrate(_residuals())
    assert cal.relative == (0.0,) * 4
    grown = ThresholdCalibration(**{**cal.__dict__, 'relative': (0.0, 0.0, 0.3, 0.12)})
    assert ThresholdCalibration.from_dict(json.loads(json.dumps(grown.to_dict()))) == grown
    older = grown.to_dict()
    del older['relative'], older['base']                # a model calibrated before the terms existed
    assert ThresholdCalibration.from_dict(older).relative == (0.0,) * 4
    assert ThresholdCalibration.from_dict(older).base == (0.0,) * 4
    based = ThresholdCalibration(**{**grown.__dict__, 'base': (0.0, 0.0, 0.004, 0.0)})
    assert ThresholdCalibration.from_dict(json.loads(json.dumps(based.to_dict()))) == based
    np.testing.assert_allclose(based.model_band, cal.z * np.array([*cal.sigma[:2], 0.004, cal.sigma[3]]))
    np.testing.assert_allclose(grown.model_band, cal.z * np.array(cal.sigma))
    with pytest.raises(ValueError, match='base must be finite and >= 0'):
        ThresholdCalibration(**{**grown.__dict__, 'base': (0.0, -1.0, 0.0, 0.0)})
    with pytest.raises(ValueError, match='a base only goes with a growth'):
        ThresholdCalibration(**{**grown.__dict__, 'base': (0.004, 0.0, 0.0, 0.0)})
    with pytest.raises(ValueError, match='relative must be finite and >= 0'):
        ThresholdCalibration(**{**cal.__dict__, 'relative': (0.0, 0.0, -0.1, 0.0)})
    with pytest.raises(ValueError, match='relative has 3 values'):
        ThresholdCalibration(**{**cal.__dict__, 'relative': (0.0, 0.0, 0.1)})


def test_the_engine_widens_the_band_by_z_s1_times_the_activity():
    """Yaw acceleration: + z s1 |predicted|; yaw rate (Eq. 21's 2 s sum): + z s1 sum |predicted| dt; roll: + z s1 |u r|."""
    from rudder_fd.chain.residuals import ResidualEngine

    class Fake:
        metadata: dict = {}

        def __init__(self):
            self.acc = 0.0

        def predict_window(self, x):
            return np.array([0.0, 0.0, self.acc])

        def sensitivity(self, x):
            return np.zeros((3, 27))

    cal = ThresholdCalibration(CHANNELS, (0.0,) * 4, (0.01, 0.02, 0.05, 0.03), 1.96, (0.5,) * 4, (True,) * 4,
                               100, relative=(0.0, 0.0, 0.3, 0.1))
    fake = Fake()
    engine = ResidualEngine(fake, cal, 10.0, 20, 2.0, 5.0, np.zeros(4))
    tick = type('T', (), {'x': np.zeros(27), 'kappa': np.zeros(27), 'y': np.zeros(3), 'r': 0.0})()
    i_ur = FEATURE_NAMES.index('ur')
    base = 1.96 * np.array(cal.sigma)
    for _ in range(30):                                 # straight flight: the paper's band
        *_, th = engine.push(tick)
    np.testing.assert_allclose(th, base)
    fake.acc = -0.4                                     # a hard turn: 1 s of -0.4 rad/s^2 predicted
    for _ in range(10):
        *_, th = engine.push(tick)
    np.testing.assert_allclose(th, base + 1.96 * np.array([0.0, 0.0, 0.3 * 0.4, 0.1 * 0.4 * 1.0]))
    for _ in range(20):                                 # 2 s later it has left the yaw-rate window
        fake.acc = 0.0
        *_, th = engine.push(tick)
    np.testing.assert_allclose(th, base, atol=1e-12)
    engine.reset()                                      # a restart forgets the yaw window too
    fake.acc = -0.4
    for _ in range(19):
        *_, th = engine.push(tick)
    assert np.all(np.isinf(th))                         # no threshold before the window is full
    *_, th = engine.push(tick)
    np.testing.assert_allclose(th, base + 1.96 * np.array([0.0, 0.0, 0.3 * 0.4, 0.1 * 0.4 * 2.0]))
    turning = type('T', (), {'x': np.zeros(27), 'kappa': np.zeros(27), 'y': np.zeros(3), 'r': 0.0})()
    turning.x[i_ur] = -0.8                              # roll: + z s1 |u r|, the turn's heel regressor
    rolled = ResidualEngine(fake, ThresholdCalibration(**{**cal.__dict__, 'relative': (0.0, 0.01, 0.0, 0.0)}),
                            10.0, 20, 2.0, 5.0, np.zeros(4))
    for _ in range(20):
        *_, th = rolled.push(turning)
    np.testing.assert_allclose(th, base + 1.96 * np.array([0.0, 0.01 * 0.8, 0.0, 0.0]))
    np.testing.assert_allclose(rolled.activity[1], 0.8)
    bare_cal = ThresholdCalibration(**{**cal.__dict__, 'relative': (0.0,) * 4})
    bare = ResidualEngine(fake, bare_cal, 10.0, 20, 2.0, 5.0, np.zeros(4))
    for _ in range(30):
        *_, th = bare.push(tick)
    np.testing.assert_allclose(th, base)                # no fitted term: the paper's constant band


def test_fit_growth_edges_and_a_bad_file():
    rng = np.random.default_rng(3)
    a = rng.uniform(0.0, 1.0, 2000)
    shrinking = rng.normal(0, 1.0, 2000) * (0.5 - 0.4 * a)          # sigma falls with activity
    assert fit_growth(np.column_stack([shrinking]), np.column_stack([a]))[1] == (0.0,)
    assert fit_growth(np.ones((4, 1)), np.ones((4, 1)))[1] == (0.0,)  # fewer than 5 ticks: no fit
    with pytest.raises(ValueError, match='same'):
        fit_growth(np.ones((10, 4)), np.ones((9, 4)))
    data = calibrate(_residuals()).to_dict()
    data['relative'] = [0.0, 0.0, float('nan'), 0.0]
    with pytest.raises(ModelError, match='relative must be finite'):
        ThresholdCalibration.from_dict(data)
    assert ThresholdCalibration(**{**calibrate(_residuals()).__dict__,
                                   'relative': np.array([0.0, 0.0, 0.2, 0.1])}).relative == (0.0, 0.0, 0.2, 0.1)
