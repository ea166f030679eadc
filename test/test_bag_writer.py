"""BagWriter / reader round trips in mcap and sqlite3, atomicity, and ``rudder-fd info``."""
from __future__ import annotations

import argparse
import json
import math
import sqlite3
from pathlib import Path

import numpy as np
import pytest
import yaml
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

import msg_adapters as ma
from rudder_fd.bag import DEFAULT_START_NS, DEFAULT_TOPICS, BagWriter, open_bag, read_truth
from rudder_fd.bag.writer import STREAM_TYPES
from rudder_fd.cli import info
from rudder_fd.errors import BagError
from rudder_fd.samples import (
    AhrsSample,
    DvlSample,
    FinCommandSample,
    FinCurrentSample,
    PropellerSample,
    TruthSample,
)

TRUTH = {'seed': 7, 'faults': [{'fin': 'starboard', 'type': 'deflection', 'onset': 1.0, 'magnitude': -15.0}]}
N_STEPS = 200
DT = 0.02  # s, AHRS period; DVL every 4th step with a gap, the rest every 2nd


def synthetic_samples(n: int = N_STEPS, seed: int = 0) -> list:
    """A time-ordered stream of every sample type (seeded)."""
    rng = np.random.default_rng(seed)
    out: list = []
    for i in range(n):
        t = i * DT
        a = rng.normal(size=12)
        out.append(AhrsSample(t, 0.1 * a[0], 0.1 * a[1], a[2], *a[3:6], a[6], a[7], -9.81 + a[8]))
        if i % 2 == 0:
            out.append(FinCommandSample(t, tuple(0.1 * rng.normal(size=4))))
            out.append(FinCurrentSample(t, tuple(np.abs(rng.normal(size=4)))))
            out.append(PropellerSample(t, 20.0 + a[9]))
            out.append(TruthSample(t, t, 0.5 * t, 5.0 + 0.01 * i, *(0.1 * a[:3]), 1.5, 0.0, 0.01,
                                   *(0.01 * a[3:6]), tuple(0.1 * rng.normal(size=4))))
        if i % 4 == 0 and not 100 <= i < 120:
            out.append(DvlSample(t, 1.5 + 0.01 * a[10], 0.01 * a[11], 0.0))
    return out


def expected_counts(samples: list) -> dict[str, int]:
    kinds = {AhrsSample: 'ahrs', DvlSample: 'dvl', PropellerSample: 'thruster',
             FinCommandSample: 'rudder_command', FinCurrentSample: 'rudder_current', TruthSample: 'truth'}
    counts = dict.fromkeys(DEFAULT_TOPICS.values(), 0)
    for s in samples:
        counts[DEFAULT_TOPICS[kinds[type(s)]]] += 1
        if isinstance(s, TruthSample):
            counts[DEFAULT_TOPICS['truth_fins']] += 1
    return counts


def write_bag(out: Path, samples: list, storage: str = 'mcap', **kwargs) -> Path:
    with BagWriter(out, storage=storage, **kwargs) as bag:
        for s in samples:
            bag.write(s)
        return bag.finish(TRUTH)


@pytest.fixture(scope='module')
def samples() -> list:
    return synthetic_samples()


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_round_trip(tmp_path: Path, samples: list, storage: str) -> None:
    out = write_bag(tmp_path / 'run', samples, storage)
    assert sorted(p.name for p in out.iterdir()) == sorted(
        ['metadata.yaml', 'truth.json', f'run.{"mcap" if storage == "mcap" else "db3"}'])
    assert not list(tmp_path.glob('.run.partial-*'))
    assert json.loads((out / 'truth.json').read_text()) == TRUTH
    assert (out / 'truth.json').read_text() == json.dumps(TRUTH, indent=2, sort_keys=True) + '\n'

    meta = yaml.safe_load((out / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['version'] == 9
    assert meta['storage_identifier'] == storage
    assert meta['starting_time']['nanoseconds_since_epoch'] == DEFAULT_START_NS
    topics = {t['topic_metadata']['name']: t for t in meta['topics_with_message_count']}
    for stream, name in DEFAULT_TOPICS.items():
        qos = topics[name]['topic_metadata']['offered_qos_profiles']
        assert len(qos) == 1
        if stream in ('truth', 'truth_fins', 'rudder_command'):
            assert (qos[0]['reliability'], qos[0]['durability'], qos[0]['history'], qos[0]['depth']) == (
                'reliable', 'volatile', 'keep_last', 10)
        else:
            assert (qos[0]['reliability'], qos[0]['durability'], qos[0]['history'], qos[0]['depth']) == (
                'best_effort', 'volatile', 'keep_last', 5)
        assert qos[0]['deadline'] == {'sec': 9223372036, 'nsec': 854775807}
        assert topics[name]['topic_metadata']['type_description_hash'].startswith('RIHS01_')

    counts = expected_counts(samples)
    with Reader(out) as reader:
        assert {c.topic: c.msgtype for c in reader.connections} == {
            DEFAULT_TOPICS[s]: t for s, t in STREAM_TYPES.items()}
        assert {c.topic: c.msgcount for c in reader.connections} == counts
        for conn in reader.connections:
            assert conn.msgdef.data, conn.topic  # ros2msg definition stored in the bag
            assert conn.digest == ma.TYPESTORE.hash_rihs01(conn.msgtype)
        assert reader.message_count == sum(counts.values())

    # AnyReader builds its typestore from the bag's own message definitions
    seen: dict[str, list] = {}
    with AnyReader([out]) as reader:
        for conn, t_ns, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            assert t_ns == msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
            seen.setdefault(conn.topic, []).append(msg)
    ahrs = [s for s in samples if isinstance(s, AhrsSample)]
    got = [ma.imu_to_ahrs(m, time_origin_ns=DEFAULT_START_NS) for m in seen['/ahrs/imu']]
    assert len(got) == len(ahrs)
    for a, b in zip(got, ahrs):
        assert a.t == pytest.approx(b.t, abs=1e-9)
        assert (a.p, a.q, a.r, a.az) == pytest.approx((b.p, b.q, b.r, b.az), abs=1e-12)
    truths = [s for s in samples if isinstance(s, TruthSample)]
    got_truth = [ma.odometry_to_truth(o, f, time_origin_ns=DEFAULT_START_NS)
                 for o, f in zip(seen['/sim/ground_truth'], seen['/sim/rudder/angle'])]
    assert [g.z for g in got_truth] == pytest.approx([s.z for s in truths], abs=1e-12)
    assert [g.fin_angles for g in got_truth] == [s.fin_angles for s in truths]


def test_mcap_has_ros2msg_schemas(tmp_path: Path, samples: list) -> None:
    data = (write_bag(tmp_path / 'run', samples) / 'run.mcap').read_bytes()
    assert data.startswith(b'\x89MCAP0\r\n')
    for msgtype in set(STREAM_TYPES.values()):
        assert msgtype.encode() in data
    assert data.count(b'ros2msg') >= len(set(STREAM_TYPES.values()))
    assert b'offered_qos_profiles' in data


def test_sqlite3_has_message_definitions(tmp_path: Path, samples: list) -> None:
    out = write_bag(tmp_path / 'run', samples, 'sqlite3')
    with sqlite3.connect(out / 'run.db3') as db:
        rows = db.execute('SELECT topic_type, encoding, encoded_message_definition, type_description_hash '
                          'FROM message_definitions').fetchall()
        topics = db.execute('SELECT name, offered_qos_profiles, type_description_hash FROM topics').fetchall()
        version = db.execute('SELECT metadata_version FROM metadata').fetchone()[0]
    assert {r[0] for r in rows} == set(STREAM_TYPES.values())
    assert all(r[1] == 'ros2msg' and r[2] and r[3].startswith('RIHS01_') for r in rows)
    assert {t[0] for t in topics} == set(DEFAULT_TOPICS.values())
    assert all('best_effort' in t[1] or 'reliable' in t[1] for t in topics)
    assert version == 9


def test_type_hashes_match_jazzy_interfaces() -> None:
    """rosbags' RIHS01 hashes equal the ones shipped with the Jazzy interface packages."""
    share = Path(__import__('sys').prefix) / 'share'
    checked = 0
    for msgtype in set(STREAM_TYPES.values()):
        path = share / (msgtype + '.json')
        if not path.is_file():
            continue
        hashes = {h['type_name']: h['hash_string'] for h in json.loads(path.read_text())['type_hashes']}
        assert ma.TYPESTORE.hash_rihs01(msgtype) == hashes[msgtype]
        checked += 1
    if not checked:
        pytest.skip('no Jazzy interface descriptions installed')


def test_reader_helpers(tmp_path: Path, samples: list) -> None:
    out = write_bag(tmp_path / 'run', samples, 'sqlite3')
    with open_bag(out) as bag:
        assert bag.storage == 'sqlite3' and bag.version == 9
        assert bag.time_origin_ns == DEFAULT_START_NS == bag.start_ns
        assert bag.stream_topics == dict(DEFAULT_TOPICS)
        assert bag.end_ns == DEFAULT_START_NS + round((N_STEPS - 1) * DT * 1e9)
        dvl = [m for m in bag.messages(['/dvl/twist'])]
        assert [m.topic for m in dvl] == ['/dvl/twist'] * len(dvl)
        assert all(m.t_ns == m.msg.header.stamp.sec * 10**9 + m.msg.header.stamp.nanosec for m in dvl)
        assert [m.t_ns for m in dvl] == sorted(m.t_ns for m in dvl)
        assert str(bag.topics['/ahrs/imu'].qos[0]) == 'best_effort, volatile, keep_last 5'
        with pytest.raises(BagError, match='has no topic'):
            next(bag.messages(['/nope']))
        assert bag.truth() == TRUTH
    assert read_truth(tmp_path) is None


def test_not_a_bag(tmp_path: Path) -> None:
    with pytest.raises(BagError, match=f'{tmp_path} is not a rosbag2 bag'):
        open_bag(tmp_path)
    (tmp_path / 'metadata.yaml').write_text('rosbag2_bagfile_information: {version: 9}\n')
    with pytest.raises(BagError, match='is not a readable rosbag2 bag') as err:
        open_bag(tmp_path)
    assert '\n' not in str(err.value)


def test_existing_out_dir_refused_before_writing(tmp_path: Path) -> None:
    out = tmp_path / 'run'
    out.mkdir()
    (out / 'keep').write_text('x')
    with pytest.raises(BagError, match='run exists; pass --force to overwrite'):
        BagWriter(out)
    assert [p.name for p in tmp_path.iterdir()] == ['run']
    assert [p.name for p in out.iterdir()] == ['keep']


def test_overwrite_replaces_at_the_end(tmp_path: Path, samples: list) -> None:
    out = tmp_path / 'run'
    out.mkdir()
    (out / 'old').write_text('x')
    with BagWriter(out, overwrite=True) as bag:
        bag.write(samples[0])
        assert (out / 'old').exists()  # still the old bag while writing
        bag.finish({})
    assert sorted(p.name for p in out.iterdir()) == ['metadata.yaml', 'run.mcap', 'truth.json']
    assert [p.name for p in tmp_path.iterdir()] == ['run']


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_exception_leaves_nothing(tmp_path: Path, samples: list, storage: str) -> None:
    out = tmp_path / 'run'
    with pytest.raises(RuntimeError, match='boom'), BagWriter(out, storage=storage) as bag:
        for s in samples[:50]:
            bag.write(s)
        raise RuntimeError('boom')
    assert list(tmp_path.iterdir()) == []


def test_missing_finish_discards_and_says_so(tmp_path: Path, samples: list) -> None:
    with pytest.raises(BagError, match=r'finish\(\) was not called'), BagWriter(tmp_path / 'run') as bag:
        bag.write(samples[0])
    assert list(tmp_path.iterdir()) == []


def test_bad_arguments(tmp_path: Path) -> None:
    with pytest.raises(BagError, match="unknown bag storage 'rosbag1'; choices are mcap, sqlite3"):
        BagWriter(tmp_path / 'a', storage='rosbag1')
    with pytest.raises(BagError, match='unknown stream name'):
        BagWriter(tmp_path / 'a', topics={'imu': '/x'})
    with BagWriter(tmp_path / 'a') as bag:
        with pytest.raises(BagError, match='cannot write str'):
            bag.write('not a sample')  # type: ignore[arg-type]
        with pytest.raises(BagError, match='not plain JSON'):
            bag.finish({'x': math.nan})
        bag.finish({})
    with pytest.raises(BagError, match='not open'):
        bag.write(synthetic_samples(1)[0])
    assert list(tmp_path.iterdir()) == [tmp_path / 'a']


def test_custom_topics_and_start(tmp_path: Path, samples: list) -> None:
    out = tmp_path / 'run'
    with BagWriter(out, topics={'ahrs': '/imu/data'}, start_ns=5 * 10**9) as bag:
        for s in samples[:20]:
            bag.write(s)
        bag.finish({})
    with open_bag(out) as bag:
        assert '/imu/data' in bag.topics and '/ahrs/imu' not in bag.topics
        assert bag.stream_topics['ahrs'] == '/imu/data'
        assert bag.time_origin_ns == bag.start_ns == 5 * 10**9


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_deterministic(tmp_path: Path, samples: list, storage: str) -> None:
    a = write_bag(tmp_path / 'a' / 'run', samples, storage)
    b = write_bag(tmp_path / 'b' / 'run', samples, storage)
    with open_bag(a) as ra, open_bag(b) as rb:
        for x, y in zip(ra.messages(), rb.messages(), strict=True):
            assert (x.topic, x.t_ns) == (y.topic, y.t_ns)
            assert bytes(ma.TYPESTORE.serialize_cdr(x.msg, x.msg.__msgtype__)) == bytes(
                ma.TYPESTORE.serialize_cdr(y.msg, y.msg.__msgtype__))
    assert (a / 'metadata.yaml').read_bytes() == (b / 'metadata.yaml').read_bytes()
    if storage == 'mcap':
        assert (a / 'run.mcap').read_bytes() == (b / 'run.mcap').read_bytes()


def test_info_text_and_json(tmp_path: Path, samples: list, capsys: pytest.CaptureFixture[str]) -> None:
    out = write_bag(tmp_path / 'run', samples)
    parser = argparse.ArgumentParser()
    sub = parser.add_subparsers()
    assert info.register(sub).prog.endswith('info')
    assert info.run(parser.parse_args(['info', str(out)])) == 0
    text = capsys.readouterr().out
    assert 'storage:   mcap (rosbag2 metadata version 9)' in text
    assert '2026-01-01T00:00:00+00:00' in text
    assert 'fin=starboard  type=deflection  onset=1.0  magnitude=-15.0' in text
    assert 'best_effort, volatile, keep_last 5' in text

    assert info.run(parser.parse_args(['info', str(out), '--json'])) == 0
    data = json.loads(capsys.readouterr().out)
    assert data['duration_s'] == pytest.approx((N_STEPS - 1) * DT)
    topics = {t['name']: t for t in data['topics']}
    assert topics['/ahrs/imu']['count'] == N_STEPS
    assert topics['/ahrs/imu']['rate_hz'] == pytest.approx(1 / DT)
    truths = [s for s in samples if isinstance(s, TruthSample)]
    assert data['depth']['min_m'] == pytest.approx(min(s.z for s in truths))
    assert data['depth']['max_m'] == pytest.approx(max(s.z for s in truths))
    assert data['dvl']['dropouts'] == 1
    assert data['dvl']['longest_gap_s'] == pytest.approx(24 * DT)
    assert data['dvl']['mean_speed_mps'] == pytest.approx(1.5, abs=0.01)
    currents = np.array([s.currents for s in samples if isinstance(s, FinCurrentSample)])
    commands = np.array([s.angles for s in samples if isinstance(s, FinCommandSample)])
    fins = {f['fin']: f for f in data['fins']}
    assert fins['port']['max_current_a'] == pytest.approx(currents[:, 2].max())
    assert fins['port']['median_current_a'] == pytest.approx(np.median(currents[:, 2]))
    assert fins['top']['max_abs_command_deg'] == pytest.approx(np.degrees(np.abs(commands[:, 0]).max()))
    assert data['faults'] == TRUTH['faults']


def test_info_through_main(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from rudder_fd.cli import main
    assert main(['info', str(tmp_path / 'nothing')]) == 2
    err = capsys.readouterr().err
    assert err.startswith('ERROR: ') and 'nothing is not a rosbag2 bag' in err and err.count('\n') == 1


def test_typestore_is_jazzy() -> None:
    assert ma.TYPESTORE.hash_rihs01(ma.IMU) == get_typestore(Stores.ROS2_JAZZY).hash_rihs01(ma.IMU)
