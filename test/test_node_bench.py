"""The plain helpers of the node benchmark (rudder_fd.bench.node_speed); no DDS, no processes."""
from __future__ import annotations

import dataclasses
import math
import struct

import pytest

from rudder_fd.bench import node_speed as ns


def _run(rate: float, *, ahrs_lost: int = 0, late: int = 0, max_lag: float = 0.2) -> ns.RateRun:
    inputs = {kind: ns.InputCount(100, 100, 0) for kind in ns.INPUTS}
    inputs['ahrs'] = ns.InputCount(100, 100 - ahrs_lost, 0)
    return ns.RateRun(rate=rate, achieved=rate, bag_s=600.0, wall_s=600.0 / rate, inputs=inputs, residuals=6000,
                      expected_ticks=6000, node_ticks=6000, no_clock=0,
                      lag=ns.LagStats(6000, late, 0.1, max_lag, 1.0), latency=ns.Latency(0.2, 0.9, 3.0, 6000),
                      cpu_s=3.0, cpu_wall_s=100.0)


def test_cdr_stamp_of_clock_and_header():
    assert ns.cdr_stamp_ns(b'\x00\x01\x00\x00' + struct.pack('<iI', 1767225600, 250_000_000)) == \
        1767225600_250_000_000
    stamped = b'\x00\x01\x00\x00' + struct.pack('<iI', 12, 5) + struct.pack('<I', 4) + b'abc\x00'
    assert ns.cdr_stamp_ns(stamped) == 12_000_000_005
    assert ns.cdr_stamp_ns(b'\x00\x00\x00\x00' + struct.pack('>iI', 3, 7)) == 3_000_000_007
    with pytest.raises(ValueError, match='12 bytes'):
        ns.cdr_stamp_ns(b'\x00\x01\x00\x00')


def test_proc_parsers():
    stat = '4242 (python -m (x)) S 1 2 3 4 5 6 7 8 9 10 250 50 0 0 20 0 9 0 100 1000 200'
    assert ns.parse_cpu_s(stat, 100.0) == pytest.approx(3.0)
    assert ns.parse_rss_mb('Name:\tpython\nVmRSS:\t  204800 kB\nThreads: 9\n') == pytest.approx(209.7152)
    with pytest.raises(ValueError, match='VmRSS'):
        ns.parse_rss_mb('Name:\tpython\n')


def test_lag_stats_counts_late_ticks():
    lags = [0.1] * 98 + [1.5, 2.0]
    stats = ns.lag_stats(lags, limit_s=1.0)
    assert (stats.ticks, stats.late, stats.max_s) == (100, 2, 2.0)
    assert 1.0 < stats.p99_s <= 2.0
    assert ns.lag_stats([]).ticks == 0 and math.isnan(ns.lag_stats([]).max_s)


def test_input_counts_from_diagnostics():
    topics = {'ahrs': '/ahrs/imu', 'dvl': '/dvl/twist'}
    values = {'ahrs.received': '95', 'ahrs.dropped': '2', 'dvl.received': '10', 'dvl.dropped': '0'}
    counts = ns.input_counts({'/ahrs/imu': 100, '/dvl/twist': 10}, values, topics)
    assert (counts['ahrs'].lost, counts['ahrs'].refused, counts['ahrs'].dropped) == (5, 2, 7)
    assert counts['dvl'].dropped == 0


def test_slope_per_hour_and_flatness():
    t = [60.0 + 10 * i for i in range(100)]
    assert ns.slope_per_hour(t, [400 + 2.0 * x / 3600 for x in t]) == pytest.approx(2.0)
    assert math.isnan(ns.slope_per_hour([1.0], [2.0]))
    samples = tuple((float(x), 400.0) for x in range(0, 1800, 10))
    rss = ns.RssRun(minutes=30, rate=20, samples=samples, loops=10, bag_s=36000, resets=9,
                    inputs={}, node_ticks=0, latency=ns.Latency(0, 0, 0, 0))
    assert rss.flat and rss.start_mb == 400.0
    growing = dataclasses.replace(rss, samples=tuple((t, 400.0 + t / 60) for t, _ in samples))
    assert not growing.flat and growing.slope_mb_h == pytest.approx(60.0)


def test_max_passing_rate_and_summary():
    runs = [_run(10), _run(20), _run(40, ahrs_lost=312, late=3, max_lag=2.5)]
    best, failed = ns.max_passing_rate(runs)
    assert best.rate == 20 and failed.rate == 40
    assert failed.failure() == '312 ahrs messages dropped; 3 late ticks (max lag 2.50 s)'
    rss = ns.RssRun(minutes=30, rate=20, samples=((0.0, 450.0), (60.0, 452.0), (1800.0, 453.0)), loops=10,
                    bag_s=36000, resets=9, inputs={}, node_ticks=0, latency=ns.Latency(0, 0, 0, 0))
    text = ns.summary_text(vehicle='sailfish210', cores=2, runs=runs, latency_1x=runs[0].latency,
                           latency_fast=runs[1].latency, fast_rate=20, cpu=runs[0], rss=rss)
    assert text.splitlines()[0] == 'node benchmark (sailfish210, 1 h healthy survey bag, 2 cores):'
    assert '20x (40x: 312 ahrs messages dropped' in text
    assert 'CPU at 1x: 3.0 % of one core' in text
    assert '452 -> 453 MB, max 453 MB' in text and text.endswith(': flat')


def test_environment_and_json():
    env = ns.ros_environment(7, base={'PATH': '/bin'})
    assert env['ROS_DOMAIN_ID'] == '7' and env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    assert env['PATH'] == '/bin' and env['PYTHONWARNINGS'] == 'ignore'
    with pytest.raises(ValueError, match='1..100'):
        ns.ros_environment(0)
    out = ns.to_json(_run(10))
    assert out['passed'] is True and out['inputs']['ahrs']['dropped'] == 0 and out['lag']['late'] == 0
    assert ns.to_json(math.nan) is None


def test_lag_stats_says_where_ticks_were_late():
    ticks = [100.0 + 0.1 * i for i in range(50)]
    lags = [0.05] * 50
    lags[30] = lags[31] = 1.2
    assert ns.lag_stats(lags, 1.0, ticks).late_at_s == (3.0, 3.1)


def test_failure_of_one_lost_message():
    assert ns.max_passing_rate([_run(10, ahrs_lost=1)])[1].failure() == '1 ahrs message dropped'
