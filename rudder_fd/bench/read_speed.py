"""Time reading a bag: rosbags' own decoding vs :class:`~rudder_fd.bag.samples.BagSamples`.

Usage::

    rudder-fd simulate --duration 3600 --seed 1 --out /tmp/fastbag
    python -m rudder_fd.bench.read_speed /tmp/fastbag
    python -m rudder_fd.bench.read_speed /tmp/fastbag --repeats 3 --reference

Prints seconds and microseconds per message (best of ``--repeats``) for

(a) ``rosbags`` AnyReader decoding every message of the bag (``reader.deserialize``), the
    baseline of the goal "analyze takes at most 2x decoding the bag";
(b) BagSamples: the five monitor inputs as samples (fast CDR decoders);
(c) BagSamples feeding a :class:`~rudder_fd.chain.synchronizer.Synchronizer`;
(r) with ``--reference``: the live node's path, ``Bag.messages`` (typestore) + the validating
    adapters' ``convert`` (what BagSamples' fast decoders must equal).
"""
from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from pathlib import Path

from rosbags.highlevel import AnyReader

from msg_adapters.convert import TYPESTORE
from rudder_fd.bag.reader import open_bag
from msg_adapters.validate import TimeBase
from rudder_fd.bag.samples import BagSamples, default_inputs
from rudder_fd.chain.synchronizer import Synchronizer


def anyreader_decode(path: Path) -> int:
    """Decode every message with rosbags AnyReader; returns the message count."""
    count = 0
    with AnyReader([path], default_typestore=TYPESTORE) as reader:
        deserialize = reader.deserialize
        for conn, _, raw in reader.messages():
            deserialize(raw, conn.msgtype)
            count += 1
    return count


def bag_samples(path: Path) -> int:
    """Iterate BagSamples; returns the sample count."""
    count = 0
    with open_bag(path) as bag:
        for _ in BagSamples(bag):
            count += 1
    return count


def bag_samples_sync(path: Path) -> int:
    """BagSamples into a Synchronizer (10 Hz); returns the sample count."""
    count = 0
    sync = Synchronizer()
    push = sync.push
    with open_bag(path) as bag:
        for sample in BagSamples(bag):
            push(sample)
            count += 1
    return count


def reference_path(path: Path) -> int:
    """The typestore + validating adapters, as the node converts rclpy messages."""
    count = 0
    with open_bag(path) as bag:
        samples = BagSamples(bag)
        adapters = default_inputs().adapters(TimeBase())
        by_topic = {topic: adapters[kind] for kind, topic in samples.topics.items()}
        for message in bag.messages(list(by_topic)):
            by_topic[message.topic].convert(message.msg, message.t_ns)
            count += 1
    return count


def best_time(fn: Callable[[Path], int], path: Path, repeats: int) -> tuple[float, int]:
    """Best wall time (s) of ``fn(path)`` over ``repeats`` runs and its count."""
    best, count = float('inf'), 0
    for _ in range(repeats):
        start = time.perf_counter()
        count = fn(path)
        best = min(best, time.perf_counter() - start)
    return best, count


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print seconds and us per message; returns 0."""
    parser = argparse.ArgumentParser(
        description=__doc__.split('\n\n')[0],
        epilog='example: python -m rudder_fd.bench.read_speed /tmp/fastbag --repeats 3')
    parser.add_argument('bag', type=Path, help='rosbag2 bag directory')
    parser.add_argument('--repeats', type=int, default=1, help='runs per case, best is shown (default 1)')
    parser.add_argument('--reference', action='store_true',
                        help='also time the old typestore + adapter path (slow)')
    args = parser.parse_args(argv)
    with open_bag(args.bag) as bag:
        total = bag.message_count
        print(f'{args.bag}: {total} messages, {bag.duration_s:.0f} s, {bag.storage}')
    cases: list[tuple[str, Callable[[Path], int]]] = [
        ('(a) rosbags AnyReader + deserialize, all messages', anyreader_decode),
        ('(b) BagSamples (fast decoders)', bag_samples),
        ('(c) BagSamples + Synchronizer.push', bag_samples_sync)]
    if args.reference:
        cases.append(('(r) Bag.messages + adapters (the node\'s path)', reference_path))
    baseline = None
    for label, fn in cases:
        seconds, count = best_time(fn, args.bag, max(1, args.repeats))
        baseline = seconds if baseline is None else baseline
        print(f'{label:52s} {seconds:7.2f} s  {count:7d} msgs  {seconds / max(count, 1) * 1e6:6.2f} us/msg  '
              f'{seconds / baseline:5.2f}x (a)')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
