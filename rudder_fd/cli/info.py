"""``rudder-fd info``: a human (or JSON) summary of a rosbag2 bag.

From the metadata: storage, start time, duration, per topic its type, message count, mean
rate and offered QoS. From truth.json (simulated bags): the injected faults. From the
messages, through the package's message adapters: depth range and mean (truth odometry), mean
speed and dropouts of the DVL, per fin the maximum and median servo current and the largest
command.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import asdict, dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np

DROPOUT_PERIODS = 2.0
"""A DVL gap longer than this many median sample periods counts as a dropout."""

EPILOG = """\
examples:
  rudder-fd info bags/starboard_down_15
  rudder-fd info bags/starboard_down_15 --json > summary.json
"""


@dataclass(frozen=True, slots=True)
class TopicLine:
    """One topic: type, message count, mean rate (Hz), offered QoS profiles."""

    name: str
    msgtype: str
    count: int
    rate_hz: float
    qos: list[str]


@dataclass(frozen=True, slots=True)
class FinLine:
    """Per fin: servo current (A, max and median) and largest |command| (deg)."""

    fin: str
    max_current_a: float | None
    median_current_a: float | None
    max_abs_command_deg: float | None


@dataclass(frozen=True, slots=True)
class DvlStats:
    """Mean speed over ground (m/s) and gaps longer than DROPOUT_PERIODS sample periods."""

    samples: int
    mean_speed_mps: float
    period_s: float
    dropouts: int
    longest_gap_s: float


@dataclass(frozen=True, slots=True)
class DepthStats:
    """Depth (m, positive down) from the truth odometry."""

    min_m: float
    max_m: float
    mean_m: float


@dataclass(frozen=True, slots=True)
class BagInfo:
    """Everything ``rudder-fd info`` reports about one bag."""

    path: str
    storage: str
    metadata_version: int
    start: str
    duration_s: float
    message_count: int
    topics: list[TopicLine]
    faults: list[dict[str, Any]] | None
    depth: DepthStats | None
    dvl: DvlStats | None
    fins: list[FinLine]
    damage: str | None = None
    """None for a sound bag; else what is wrong and where its readable part ends (a bag cut short)."""


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``info`` parser to ``subparsers`` and return it."""
    parser = subparsers.add_parser(
        'info',
        help='summarize a rosbag2 bag (topics, duration, injected faults, sensor statistics)',
        description=__doc__.split('\n\n', 1)[1].strip(),
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument('bag', type=Path, metavar='BAG_DIR', help='rosbag2 bag directory')
    parser.add_argument('--json', action='store_true', help='print the summary as JSON')
    return parser


def run(args: argparse.Namespace) -> int:
    """Print the summary of ``args.bag``; return 0. Raises BagError for a path that is no bag."""
    info = summarize(args.bag)
    if info.damage:
        print(f'WARNING: {args.bag} is cut short, summarized to its readable end: {info.damage}', file=sys.stderr)
    if args.json:
        print(json.dumps(asdict(info), indent=2, sort_keys=True, default=str))
    else:
        print(format_text(info))
    return 0


def summarize(path: Path) -> BagInfo:
    """Read the bag at ``path`` and compute its :class:`BagInfo`."""
    import msg_adapters
    from rudder_fd.bag.reader import open_bag
    from rudder_fd.fins import FINS

    with open_bag(path) as bag:
        duration = bag.duration_s
        topics = [TopicLine(t.name, t.msgtype, t.count,
                            (t.count - 1) / duration if duration > 0 and t.count > 1 else 0.0,
                            [str(q) for q in t.qos])
                  for t in bag.topics.values()]
        streams = {s: t for s, t in bag.stream_topics.items() if t in bag.topics}
        stream_of = {t: s for s, t in streams.items()}
        origin = bag.time_origin_ns
        depth: list[float] = []
        dvl_t: list[float] = []
        speed: list[float] = []
        currents: list[tuple[float, ...]] = []
        commands: list[tuple[float, ...]] = []
        wanted = [streams[s] for s in ('truth', 'dvl', 'rudder_current', 'rudder_command') if s in streams]
        for topic, _, msg in bag.messages(wanted):
            stream = stream_of[topic]
            if stream == 'truth':
                depth.append(msg_adapters.odometry_to_truth(msg, time_origin_ns=origin).z)
            elif stream == 'dvl':
                d = msg_adapters.twist_to_dvl(msg, time_origin_ns=origin)
                dvl_t.append(d.t)
                speed.append(math.sqrt(d.u * d.u + d.v * d.v + d.w * d.w))
            elif stream == 'rudder_current':
                currents.append(msg_adapters.joint_state_to_fin_current(msg).currents)
            else:
                commands.append(msg_adapters.joint_state_to_fin_command(msg).angles)
        truth = bag.truth()
        start = datetime.fromtimestamp(bag.start_ns / 1e9, tz=timezone.utc).isoformat()
        info = BagInfo(
            path=str(bag.path), storage=bag.storage, metadata_version=bag.version, start=start,
            duration_s=duration, message_count=bag.message_count, topics=topics,
            faults=None if truth is None else list(truth.get('faults', [])),
            depth=DepthStats(min(depth), max(depth), float(np.mean(depth))) if depth else None,
            dvl=_dvl_stats(np.asarray(dvl_t), np.asarray(speed)) if dvl_t else None,
            fins=_fin_lines(FINS, np.asarray(currents), np.asarray(commands)),
            damage=bag.damage,
        )
    return info


def _dvl_stats(t: np.ndarray, speed: np.ndarray) -> DvlStats:
    """Mean speed and dropouts: gaps > DROPOUT_PERIODS x the median sample period."""
    gaps = np.diff(t)
    period = float(np.median(gaps)) if gaps.size else 0.0
    long_gaps = gaps[gaps > DROPOUT_PERIODS * period] if period > 0 else gaps[:0]
    return DvlStats(int(t.size), float(speed.mean()), period, int(long_gaps.size),
                    float(long_gaps.max()) if long_gaps.size else 0.0)


def _fin_lines(fins: tuple[str, ...], currents: np.ndarray, commands: np.ndarray) -> list[FinLine]:
    """Per-fin current and command statistics; None where a stream is absent."""
    lines = []
    for i, fin in enumerate(fins):
        cur = currents[:, i] if currents.size else None
        cmd = commands[:, i] if commands.size else None
        lines.append(FinLine(
            fin,
            None if cur is None else float(cur.max()),
            None if cur is None else float(np.median(cur)),
            None if cmd is None else float(np.degrees(np.abs(cmd).max()))))
    return lines


def _num(value: float | None, fmt: str) -> str:
    return '-' if value is None else format(value, fmt)


def format_text(info: BagInfo) -> str:
    """The human-readable summary printed by ``rudder-fd info``."""
    out = [
        f'bag:       {info.path}',
        f'storage:   {info.storage} (rosbag2 metadata version {info.metadata_version})',
        f'start:     {info.start}',
        f'duration:  {info.duration_s:.3f} s',
        f'messages:  {info.message_count}',
    ]
    if info.damage:
        out.append(f'damage:    cut short: {info.damage}')
    out += ['', 'topics:']
    width = max((len(t.name) for t in info.topics), default=5)
    twidth = max((len(t.msgtype) for t in info.topics), default=4)
    for t in info.topics:
        qos = '; '.join(t.qos) or 'no QoS recorded'
        out.append(f'  {t.name:<{width}}  {t.msgtype:<{twidth}}  {t.count:>8}  {t.rate_hz:8.2f} Hz  {qos}')
    out += ['', 'faults (truth.json):']
    if info.faults is None:
        out.append('  no truth.json')
    elif not info.faults:
        out.append('  none (healthy)')
    for fault in info.faults or []:
        keys = ['fin', 'type', 'onset', 'magnitude']
        keys += sorted(k for k in fault if k not in keys)
        out.append('  ' + '  '.join(f'{k}={fault[k]}' for k in keys if k in fault))
    out += ['', 'data:']
    if info.depth is not None:
        d = info.depth
        out.append(f'  depth:  {d.min_m:.2f} .. {d.max_m:.2f} m, mean {d.mean_m:.2f} m (truth)')
    if info.dvl is not None:
        v = info.dvl
        out.append(f'  DVL:    mean speed {v.mean_speed_mps:.3f} m/s, period {v.period_s:.3f} s, '
                   f'{v.dropouts} dropouts (longest gap {v.longest_gap_s:.3f} s)')
    out.append(f'  {"fin":<10} {"max I (A)":>10} {"median I (A)":>13} {"max |cmd| (deg)":>16}')
    for f in info.fins:
        out.append(f'  {f.fin:<10} {_num(f.max_current_a, ".3f"):>10} {_num(f.median_current_a, ".3f"):>13} '
                   f'{_num(f.max_abs_command_deg, ".2f"):>16}')
    return '\n'.join(out)
