"""Bags cut short (issue 9, item 4): analyzed to their readable end with one warning; offline
stale ticks counted like live ones."""
from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from rudder_fd.bag.reader import open_bag
from rudder_fd.errors import BagError


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, '-m', 'rudder_fd', *args], capture_output=True, text=True, timeout=300)


@pytest.fixture(scope='module')
def bags(tmp_path_factory):
    root = tmp_path_factory.mktemp('broken')
    for storage in ('mcap', 'sqlite3'):
        proc = _cli('simulate', '--duration', '120', '--seed', '4', '--fault', 'port:deflection:15@40',
                    '--storage', storage, '--out', str(root / storage))
        assert proc.returncode == 0, proc.stderr
    return root


def _copy(bags: Path, storage: str, name: str) -> tuple[Path, Path]:
    dst = bags / name
    shutil.rmtree(dst, ignore_errors=True)
    shutil.copytree(bags / storage, dst)
    return dst, next(p for p in dst.iterdir() if p.suffix in ('.mcap', '.db3'))


def _cut(file: Path, keep: int) -> None:
    with file.open('r+b') as fh:
        fh.truncate(keep)


def _analyze(bag: Path, out: Path) -> tuple[subprocess.CompletedProcess, dict]:
    proc = _cli('analyze', '--bag', str(bag), '--out', str(out), '--no-figures')
    report = json.loads((out / 'report.json').read_text()) if (out / 'report.json').exists() else {}
    return proc, report


def _warnings(stderr: str) -> list[str]:
    return [line for line in stderr.splitlines() if line.startswith('WARNING:')]


def test_an_mcap_without_footer_is_analyzed_to_where_it_ends(bags, tmp_path):
    full_proc, full = _analyze(bags / 'mcap', tmp_path / 'full')
    assert full_proc.returncode == 0 and full['bag_damage'] is None and not _warnings(full_proc.stderr)
    bag, file = _copy(bags, 'mcap', 'cut')
    _cut(file, int(file.stat().st_size * 0.7))          # power lost: no summary, no footer
    proc, report = _analyze(bag, tmp_path / 'cut')
    assert proc.returncode == 0, proc.stderr
    (warning,) = _warnings(proc.stderr)
    assert 'cut short' in warning and 'no mcap summary / footer' in warning and 'Traceback' not in proc.stderr
    assert report['bag_damage'] and 'readable' in report['bag_damage']
    assert 0.5 * full['ticks'] < report['ticks'] < 0.9 * full['ticks']
    # the same diagnosis as the whole bag up to the cut: the port deflection found after 40 s
    assert [(e['type'], e['fin'], e['direction']) for e in report['events']] == \
        [(e['type'], e['fin'], e['direction']) for e in full['events']] == [('deflection', 'port', 'up')]
    assert report['events'][0]['t_detect_s'] == full['events'][0]['t_detect_s']
    info = _cli('info', str(bag))
    assert info.returncode == 0 and len(_warnings(info.stderr)) == 1 and 'damage:    cut short' in info.stdout
    assert json.loads(_cli('info', str(bag), '--json').stdout)['damage'] == report['bag_damage']


def test_an_mcap_without_metadata_yaml_is_read(bags):
    bag, file = _copy(bags, 'mcap', 'no_metadata')
    _cut(file, int(file.stat().st_size * 0.5))
    (bag / 'metadata.yaml').unlink()                    # the recorder never closed the bag
    with open_bag(bag) as b:
        assert b.damage and 'no metadata.yaml' in b.damage and b.storage == 'mcap'
        assert set(b.topics) >= {'/ahrs/imu', '/dvl/twist'} and b.message_count > 1000
        n = sum(1 for _ in b.raw_messages(['/ahrs/imu']))
        assert n == b.topics['/ahrs/imu'].count


def test_an_sqlite3_bag_with_a_torn_last_page_is_read(bags, tmp_path):
    bag, file = _copy(bags, 'sqlite3', 'torn')
    with open_bag(bags / 'sqlite3') as b:
        whole = b.message_count
    _cut(file, file.stat().st_size - 5000)               # the last page and a bit more, half written
    proc, report = _analyze(bag, tmp_path / 'torn')
    assert proc.returncode == 0, proc.stderr
    assert len(_warnings(proc.stderr)) == 1 and 'torn last page' in report['bag_damage']
    with open_bag(bag) as b:
        assert 0.95 * whole <= b.message_count <= whole
    assert [e['fin'] for e in report['events']] == ['port']


@pytest.mark.parametrize('cut', [1, 300, 4095])
def test_an_sqlite3_tear_within_the_last_page_is_found(bags, cut):
    """SQLite reads a short last page as zeros and calls the file sound: the size says otherwise."""
    bag, file = _copy(bags, 'sqlite3', f'torn_{cut}')
    with open_bag(bags / 'sqlite3') as b:
        assert b.damage is None
    _cut(file, file.stat().st_size - cut)
    with open_bag(bag) as b:
        assert b.damage and 'torn last page' in b.damage and b.message_count > 1000


@pytest.mark.parametrize('storage, keep', [('mcap', 300), ('sqlite3', 100)])
def test_a_bag_with_nothing_readable_is_one_error_line(bags, tmp_path, storage, keep):
    bag, file = _copy(bags, storage, f'empty_{storage}')
    _cut(file, keep)
    proc, _ = _analyze(bag, tmp_path / 'out')
    assert proc.returncode == 2 and proc.stderr.count('\n') == 1 and proc.stderr.startswith('ERROR: ')
    assert 'cut short' in proc.stderr and not (tmp_path / 'out' / 'report.json').exists()
    with pytest.raises(BagError, match='cut short'):
        open_bag(bag)


def test_a_dvl_gap_is_stale_ticks_offline_as_live(bags):
    """Every tick of a gap is in the report (STALE), none missing: offline counts as the node does."""
    from rudder_fd.analysis import load_monitor_model
    from rudder_fd.bag.samples import BagSamples
    from rudder_fd.chain.monitor import Monitor
    from rudder_fd.report import TickLog
    from rudder_fd.samples import DvlSample

    model, vehicle = load_monitor_model(None)
    log = TickLog()
    mon = Monitor(model, vehicle, on_tick=log.append)
    with open_bag(bags / 'mcap') as b:
        for s in BagSamples(b):
            if not (isinstance(s, DvlSample) and 60.0 < s.t < 69.4):     # a 9.4 s DVL gap
                mon.step(s)
    a = log.arrays()
    t = a['t'][a['t'] > 10.0]
    assert np.allclose(np.diff(t), 0.1)                        # no tick missing
    stale = a['t'][a['status'] == 'STALE']
    stale = stale[stale > 10.0]
    assert stale.size == pytest.approx(44, abs=2)             # 9.4 s minus the 5 s DVL timeout
    assert 65.0 < stale.min() < 65.3 and stale.max() < 69.6
    assert np.isnan(a['residual'][a['status'] == 'STALE']).all()


def test_a_wrong_type_on_an_input_is_one_error_naming_topic_and_types(tmp_path):
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    String = store.types['std_msgs/msg/String']
    bag = tmp_path / 'wrong_type'
    with Writer(bag, version=8, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection('/ahrs/imu', String.__msgtype__, typestore=store)
        writer.write(conn, 1_000_000_000, store.serialize_cdr(String(data='hello'), String.__msgtype__))
    proc = _cli('analyze', '--bag', str(bag), '--out', str(tmp_path / 'out'), '--no-figures')
    assert proc.returncode == 2 and 'Traceback' not in proc.stderr
    (line,) = proc.stderr.strip().splitlines()
    assert line.startswith('ERROR:') and '/ahrs/imu' in line and 'std_msgs/msg/String' in line
    assert 'sensor_msgs/msg/Imu' in line and 'ahrs_type' not in line     # the AHRS has one type: no such setting
    assert not (tmp_path / 'out').exists()
