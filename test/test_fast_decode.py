"""Fast raw-CDR decoders: bit-equal to typestore deserialize + adapter, errors, BagSamples."""
from __future__ import annotations

import math
import struct
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rosbags.rosbag2 import Writer

import msg_adapters as ma
from msg_adapters import convert
from msg_adapters.fast_decode import TWIST_STAMPED, decoder_for
from rudder_fd.bag import open_bag
from rudder_fd.bag.samples import BagSamples
from rudder_fd.bag.writer import DEFAULT_TOPICS
from rudder_fd.errors import BagError
from rudder_fd.samples import AhrsSample, DvlSample, FinCommandSample, FinCurrentSample, PropellerSample

T = convert.TYPESTORE.types
STORE = convert.TYPESTORE
ORIGIN = 1_767_225_600_000_000_000

# every float, NaN and inf included: both paths do the same arithmetic, so bits must match
anyfloat = st.floats(allow_nan=True, allow_infinity=True)
some_floats = st.one_of(st.floats(-1e3, 1e3), anyfloat)
texts = st.text(st.characters(codec='utf-8'), max_size=9)
frame_ids = st.one_of(
    st.sampled_from(['base_link', 'dvl_link', '', 'map', 'base_link_ned', 'dvl_frd', 'x_ned', 'ab']),
    texts,
    texts.map(lambda s: s + '_ned'),
    texts.map(lambda s: s + '_frd'))
secs = st.integers(-2**31, 2**31 - 1)
nanosecs = st.integers(0, 2**32 - 1)
origins = st.one_of(st.just(ORIGIN), st.just(0), st.integers(-2**63, 2**63 - 1))
STREAMS = ('thruster', 'rudder_command', 'rudder_current')


def bits(sample) -> tuple:
    """Type and the exact bits of every field of a sample (tuples flattened)."""
    out: list = [type(sample)]
    for name in sample.__slots__:
        value = getattr(sample, name)
        for v in (value if isinstance(value, tuple) else (value,)):
            out.append(struct.pack('<d', v))
    return tuple(out)


def reference(raw: bytes, msgtype: str, stream: str, origin: int):
    """(True, sample) of typestore deserialize + adapter, or (False, exception)."""
    adapt = {
        'ahrs': lambda m: ma.imu_to_ahrs(m, time_origin_ns=origin),
        'dvl': lambda m: ma.twist_to_dvl(m, time_origin_ns=origin),
        'thruster': lambda m: ma.joint_state_to_propeller(m, time_origin_ns=origin),
        'rudder_command': lambda m: ma.joint_state_to_fin_command(m, time_origin_ns=origin),
        'rudder_current': lambda m: ma.joint_state_to_fin_current(m, time_origin_ns=origin),
    }[stream]
    try:
        return True, adapt(STORE.deserialize_cdr(raw, msgtype))
    except Exception as exc:  # noqa: BLE001
        return False, exc


def header(sec: int, nanosec: int, frame_id: str):
    return T['std_msgs/msg/Header'](T['builtin_interfaces/msg/Time'](sec, nanosec), frame_id)


def vec(x: float, y: float, z: float):
    return T['geometry_msgs/msg/Vector3'](x, y, z)


def imu(h, v: list[float]):
    return T[ma.IMU](h, T['geometry_msgs/msg/Quaternion'](*v[0:4]), np.array(v[4:13]), vec(*v[13:16]),
                     np.array(v[16:25]), vec(*v[25:28]), np.array(v[28:37]))


def twist_cov(h, v: list[float]):
    twist = T['geometry_msgs/msg/Twist'](vec(*v[0:3]), vec(*v[3:6]))
    return T[ma.TWIST_COV_STAMPED](h, T['geometry_msgs/msg/TwistWithCovariance'](twist, np.array(v[6:42])))


def twist(h, v: list[float]):
    return T[TWIST_STAMPED](h, T['geometry_msgs/msg/Twist'](vec(*v[0:3]), vec(*v[3:6])))


def odometry(h, child: str, v: list[float]):
    pose = T['geometry_msgs/msg/Pose'](T['geometry_msgs/msg/Point'](*v[0:3]),
                                       T['geometry_msgs/msg/Quaternion'](*v[3:7]))
    tw = T['geometry_msgs/msg/Twist'](vec(*v[43:46]), vec(*v[46:49]))
    return T[ma.ODOMETRY](h, child, T['geometry_msgs/msg/PoseWithCovariance'](pose, np.array(v[7:43])),
                          T['geometry_msgs/msg/TwistWithCovariance'](tw, np.array(v[49:85])))


def joint_state(h, names: list[str], pos: list[float], vel: list[float], eff: list[float]):
    return T[ma.JOINT_STATE](h, names, np.array(pos, dtype=np.float64), np.array(vel, dtype=np.float64),
                             np.array(eff, dtype=np.float64))


def cdr(msg, msgtype: str) -> bytes:
    return bytes(STORE.serialize_cdr(msg, msgtype))


def check_pair(raw_a: bytes, raw_b: bytes, msgtype: str, stream: str, origin: int) -> None:
    """Cold decode of a, then b through the layout learnt from a: both as the reference."""
    decode = decoder_for(msgtype, stream, origin)
    assert decode is not None
    for raw in (raw_a, raw_b, memoryview(raw_b)):
        ok, want = reference(bytes(raw), msgtype, stream, origin)
        if ok:
            assert bits(decode(raw)) == bits(want)
        else:
            with pytest.raises(ma.AdapterError) as info:
                decode(raw)
            assert '\n' not in str(info.value)
    ok_a, _ = reference(raw_a, msgtype, stream, origin)
    ok_b, want_b = reference(raw_b, msgtype, stream, origin)
    if ok_a and ok_b:               # the struct path itself, not the fallback, gave b
        fast = decode.fast(raw_b)
        assert fast is not None
        assert bits(fast) == bits(want_b)


def floats(n: int):
    return st.lists(some_floats, min_size=n, max_size=n)


@settings(max_examples=300, deadline=None)
@given(frame_ids, secs, nanosecs, secs, nanosecs, floats(37), floats(37), origins)
def test_imu_bit_equal(frame_id, sec_a, ns_a, sec_b, ns_b, va, vb, origin) -> None:
    a = cdr(imu(header(sec_a, ns_a, frame_id), va), ma.IMU)
    b = cdr(imu(header(sec_b, ns_b, frame_id), vb), ma.IMU)
    check_pair(a, b, ma.IMU, 'ahrs', origin)


@settings(max_examples=200, deadline=None)
@given(frame_ids, secs, nanosecs, floats(42), floats(42), origins)
def test_twist_with_covariance_bit_equal(frame_id, sec, ns, va, vb, origin) -> None:
    a = cdr(twist_cov(header(sec, ns, frame_id), va), ma.TWIST_COV_STAMPED)
    b = cdr(twist_cov(header(sec, ns + 1 if ns < 2**32 - 1 else 0, frame_id), vb), ma.TWIST_COV_STAMPED)
    check_pair(a, b, ma.TWIST_COV_STAMPED, 'dvl', origin)


@settings(max_examples=100, deadline=None)
@given(frame_ids, secs, nanosecs, floats(6), floats(6), origins)
def test_twist_stamped_bit_equal(frame_id, sec, ns, va, vb, origin) -> None:
    a = cdr(twist(header(sec, ns, frame_id), va), TWIST_STAMPED)
    b = cdr(twist(header(sec, ns, frame_id), vb), TWIST_STAMPED)
    check_pair(a, b, TWIST_STAMPED, 'dvl', origin)


@settings(max_examples=100, deadline=None)
@given(frame_ids, frame_ids, secs, nanosecs, floats(85), floats(85), origins)
def test_odometry_as_dvl_bit_equal(frame_id, child, sec, ns, va, vb, origin) -> None:
    a = cdr(odometry(header(sec, ns, frame_id), child, va), ma.ODOMETRY)
    b = cdr(odometry(header(sec, ns, frame_id), child, vb), ma.ODOMETRY)
    check_pair(a, b, ma.ODOMETRY, 'dvl', origin)


joint_lists = st.one_of(
    st.permutations(list(ma.FIN_JOINTS)),
    st.permutations(list(ma.FIN_JOINTS) + ['fin_top']),             # duplicate: last one wins
    st.permutations(list(ma.FIN_JOINTS) + ['propeller']),           # unknown for the fins
    st.permutations(list(ma.FIN_JOINTS)[:3]),                       # a fin missing
    st.permutations(['propeller', 'p', 'xyz']),
    st.just(['propeller']),
    st.lists(st.one_of(texts, st.sampled_from(list(ma.FIN_JOINTS) + ['propeller'])), max_size=6))


@st.composite
def joint_states(draw):
    names = draw(joint_lists)
    n = len(names)
    lengths = [draw(st.one_of(st.just(n), st.just(n), st.just(0), st.integers(0, 7))) for _ in range(3)]
    h = (draw(frame_ids), draw(secs), draw(nanosecs))
    seqs = [(draw(floats(k)), draw(floats(k))) for k in lengths]
    return names, h, seqs


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(joint_states(), origins)
def test_joint_state_bit_equal_for_every_stream(js, origin) -> None:
    names, (frame_id, sec, ns), seqs = js
    a = cdr(joint_state(header(sec, ns, frame_id), names, *(s[0] for s in seqs)), ma.JOINT_STATE)
    b = cdr(joint_state(header(sec, ns ^ 1, frame_id), names, *(s[1] for s in seqs)), ma.JOINT_STATE)
    for stream in STREAMS:
        check_pair(a, b, ma.JOINT_STATE, stream, origin)


@settings(max_examples=100, deadline=None)
@given(st.lists(st.sampled_from(list(ma.FIN_JOINTS)), min_size=4, max_size=4, unique=True),
       st.tuples(*[st.floats(-1e3, 1e3)] * 4), st.floats(0.0, 1e5),
       st.integers(-2**31 * 10**9, (2**31 - 2 * 10**5) * 10**9))   # the stamp must fit int32 seconds
def test_adapter_built_messages(order, values, t, origin) -> None:
    """Messages as the writer builds them (convert.py sample -> message), joints reordered."""
    cmd = ma.fin_command_to_joint_state(FinCommandSample(t, values), origin, fin_joints=tuple(order))
    cur = ma.fin_current_to_joint_state(FinCurrentSample(t, values), origin, fin_joints=tuple(order))
    prop = ma.propeller_to_joint_state(PropellerSample(t, values[0]), origin)
    ahrs = ma.ahrs_to_imu(AhrsSample(t, *values[:3], *values[1:], *values[:3]), origin)
    dvl = ma.dvl_to_twist(DvlSample(t, *values[:3]), origin)
    for msg, msgtype, stream in ((cmd, ma.JOINT_STATE, 'rudder_command'), (cur, ma.JOINT_STATE, 'rudder_current'),
                                 (prop, ma.JOINT_STATE, 'thruster'), (ahrs, ma.IMU, 'ahrs'),
                                 (dvl, ma.TWIST_COV_STAMPED, 'dvl')):
        raw = cdr(msg, msgtype)
        check_pair(raw, raw, msgtype, stream, origin)


CASES = [
    (ma.IMU, 'ahrs', lambda: imu(header(5, 7, 'base_link'), [0.1] * 37)),
    (ma.IMU, 'ahrs', lambda: imu(header(5, 7, 'odd'), [0.0, 0.0, 0.0, 1.0] + [0.2] * 33)),
    (ma.TWIST_COV_STAMPED, 'dvl', lambda: twist_cov(header(5, 7, 'dvl_link'), [0.3] * 42)),
    (ma.JOINT_STATE, 'rudder_command',
     lambda: joint_state(header(5, 7, ''), list(ma.FIN_JOINTS), [0.1] * 4, [], [])),
    (ma.JOINT_STATE, 'rudder_current',
     lambda: joint_state(header(5, 7, 'a'), list(reversed(ma.FIN_JOINTS)), [], [], [0.5] * 4)),
    (ma.JOINT_STATE, 'thruster', lambda: joint_state(header(5, 7, 'abc'), ['x', 'propeller'], [], [1, 2], [])),
]


@settings(max_examples=300, deadline=None)
@given(st.sampled_from(range(len(CASES))), st.data())
def test_truncated_and_garbage_bytes(case, data) -> None:
    """Corrupted bytes: the sample the reference gives, else AdapterError -- nothing else."""
    msgtype, stream, build = CASES[case]
    good = cdr(build(), msgtype)
    kind = data.draw(st.sampled_from(['truncate', 'flip', 'extend', 'random', 'big_endian']))
    if kind == 'truncate':
        raw = good[:data.draw(st.integers(0, len(good) - 1))]
    elif kind == 'flip':
        raw = bytearray(good)
        for _ in range(data.draw(st.integers(1, 4))):
            raw[data.draw(st.integers(0, len(good) - 1))] = data.draw(st.integers(0, 255))
        raw = bytes(raw)
    elif kind == 'extend':
        raw = good + data.draw(st.binary(min_size=1, max_size=12))
    elif kind == 'random':
        raw = data.draw(st.binary(max_size=400))
    else:
        raw = b'\x00\x00' + good[2:]
    warm = decoder_for(msgtype, stream, ORIGIN)
    warm(good)                                   # knows the layout: the struct path is tried
    for decode in (decoder_for(msgtype, stream, ORIGIN), warm):
        ok, want = reference(raw, msgtype, stream, ORIGIN)
        if ok:
            assert bits(decode(raw)) == bits(want)
        else:
            with pytest.raises(ma.AdapterError) as info:
                decode(raw)
            assert '\n' not in str(info.value)


def test_zero_quaternion_is_an_adapter_error_on_both_paths() -> None:
    decode = decoder_for(ma.IMU, 'ahrs', 0)
    decode(cdr(imu(header(1, 2, 'base_link'), [0.1] * 37), ma.IMU))
    zero = cdr(imu(header(1, 2, 'base_link'), [0.0] * 37), ma.IMU)
    assert decode.fast is not None
    with pytest.raises(ma.AdapterError):
        decode(zero)
    with pytest.raises(ma.AdapterError):
        decoder_for(ma.IMU, 'ahrs', 0)(zero)


def test_no_fast_path_for_other_types_and_streams() -> None:
    assert decoder_for('nav_msgs/msg/Odometry', 'ahrs', 0) is None
    assert decoder_for(ma.IMU, 'dvl', 0) is None
    assert decoder_for(ma.JOINT_STATE, 'ahrs', 0) is None
    assert decoder_for('sensor_msgs/msg/NavSatFix', 'dvl', 0) is None
    assert decoder_for(ma.JOINT_STATE, 'rudder_command', 0, fin_joints=('a', 'b')) is None


def test_custom_joint_names() -> None:
    fins = ('t', 'b', 'p', 's')
    raw = cdr(joint_state(header(3, 0, ''), ['s', 'p', 'b', 't'], [1.0, 2.0, 3.0, 4.0], [], []), ma.JOINT_STATE)
    decode = decoder_for(ma.JOINT_STATE, 'rudder_command', 10**9, fin_joints=fins)
    assert decode(raw) == FinCommandSample(2.0, (4.0, 3.0, 2.0, 1.0))
    assert decode.fast(raw) == FinCommandSample(2.0, (4.0, 3.0, 2.0, 1.0))
    raw = cdr(joint_state(header(3, 0, ''), ['shaft'], [], [2 * math.pi], []), ma.JOINT_STATE)
    assert decoder_for(ma.JOINT_STATE, 'thruster', 0, propeller_joint='shaft')(raw) == PropellerSample(3.0, 1.0)
    with pytest.raises(ma.AdapterError, match='lacks joint'):
        decoder_for(ma.JOINT_STATE, 'thruster', 0)(raw)


# --- BagSamples: fast path gives what the reference path gave --------------------------

STREAM_TYPES = {'ahrs': ma.IMU, 'dvl': ma.TWIST_COV_STAMPED, 'thruster': ma.JOINT_STATE,
                'rudder_command': ma.JOINT_STATE, 'rudder_current': ma.JOINT_STATE}


def write_bag(path: Path, messages: list[tuple[str, int, bytes]], storage: str = 'mcap') -> None:
    from rosbags.rosbag2 import StoragePlugin
    plugin = StoragePlugin.MCAP if storage == 'mcap' else StoragePlugin.SQLITE3
    with Writer(path, version=8, storage_plugin=plugin) as writer:
        conns = {stream: writer.add_connection(DEFAULT_TOPICS[stream], msgtype, typestore=STORE)
                 for stream, msgtype in STREAM_TYPES.items()}
        for stream, t_ns, raw in messages:
            writer.write(conns[stream], t_ns, raw)


KIND_OF_STREAM = {'ahrs': 'ahrs', 'dvl': 'dvl', 'thruster': 'propeller', 'rudder_command': 'command',
                  'rudder_current': 'current'}


def reference_samples(bag) -> tuple[list, dict]:
    """The live node's path: deserialize every message, then the validating adapter."""
    from msg_adapters.validate import TimeBase
    from rudder_fd.bag.samples import default_inputs

    adapters = default_inputs().adapters(TimeBase())
    stream_of = {DEFAULT_TOPICS[s]: s for s in STREAM_TYPES}
    out = []
    for message in bag.messages(list(stream_of)):
        adapter = adapters[KIND_OF_STREAM[stream_of[message.topic]]]
        sample = adapter.convert(message.msg, message.t_ns)
        if sample is not None:
            out.append(sample)
    dropped = {k: sum(a.counters.dropped.values()) for k, a in adapters.items() if a.counters.dropped}
    return out, dropped


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_bag_samples_match_the_reference_path(tmp_path: Path, storage: str) -> None:
    rng = np.random.default_rng(3)
    messages = []
    for k in range(200):
        t = k * 10_000_000
        sec, ns = divmod(ORIGIN + t, 10**9)
        h = header(sec, ns, 'base_link' if k % 50 else 'base_link_ned')
        messages.append(('ahrs', ORIGIN + t, cdr(imu(h, list(rng.normal(size=37))), ma.IMU)))
        if k % 10 == 0:
            messages.append(('dvl', ORIGIN + t, cdr(twist_cov(h, list(rng.normal(size=42))), ma.TWIST_COV_STAMPED)))
        if k % 5 == 0:
            names = list(ma.FIN_JOINTS) if k % 40 else ['fin_top', 'fin_port', 'fin_bottom']   # bad every 40
            order = list(rng.permutation(names)) if k % 15 == 0 else names
            vals = list(rng.normal(size=len(order)))
            messages.append(('rudder_command', ORIGIN + t, cdr(joint_state(h, order, vals, [], []), ma.JOINT_STATE)))
            messages.append(('rudder_current', ORIGIN + t, cdr(joint_state(h, order, [], [], vals), ma.JOINT_STATE)))
            vel = [float(rng.normal())] if k % 35 else []                                       # bad length
            messages.append(('thruster', ORIGIN + t, cdr(joint_state(h, ['propeller'], [], vel, []), ma.JOINT_STATE)))
    write_bag(tmp_path / 'bag', messages, storage)
    with open_bag(tmp_path / 'bag') as bag:
        want, want_dropped = reference_samples(bag)
        samples = BagSamples(bag)
        got = list(samples)
    assert [bits(s) for s in got] == [bits(s) for s in want]
    assert dict(samples.dropped) == want_dropped
    assert set(want_dropped) == {'command', 'current', 'propeller'}


def test_bag_samples_undecodable_message_is_dropped_and_counted(tmp_path: Path) -> None:
    h = header(ORIGIN // 10**9, 0, 'base_link')
    good = cdr(imu(h, [0.1] * 37), ma.IMU)
    messages = [('ahrs', ORIGIN, good), ('ahrs', ORIGIN + 1, good[:40])]
    messages += [(s, ORIGIN, cdr(joint_state(h, ['propeller'], [], [1.0], []), ma.JOINT_STATE))
                 for s in ('thruster', 'rudder_command', 'rudder_current')]
    messages.append(('dvl', ORIGIN, cdr(twist_cov(h, [0.0] * 42), ma.TWIST_COV_STAMPED)))
    write_bag(tmp_path / 'bag', messages)
    with open_bag(tmp_path / 'bag') as bag:
        with pytest.raises(BagError, match='Could not deserialize'):
            list(bag.messages())
        samples = BagSamples(bag)
        got = list(samples)       # a broken record is a counted drop, as live, not the end of the bag
    assert sum(isinstance(s, AhrsSample) for s in got) == 1
    assert samples.dropped_by_reason()['ahrs'] == {'malformed': 1}


def test_bag_samples_missing_topic_is_named(tmp_path: Path) -> None:
    from rudder_fd.params import input_options, settings_from

    write_bag(tmp_path / 'bag', [])
    with open_bag(tmp_path / 'bag') as bag:
        with pytest.raises(BagError, match=r'/nope \(the AHRS, ahrs_topic'):
            BagSamples(bag, input_options(settings_from({'ahrs_topic': '/nope'})))
