"""``rudder-fd replay``: play a bag into ROS 2 with /clock, like ``ros2 bag play --clock``."""
from __future__ import annotations

import argparse
import json
from pathlib import Path

EPILOG = """\
examples:
  rudder-fd replay bags/stbd_down
  rudder-fd replay bags/stbd_down --rate 10 --wait-for-subscribers 5
  rudder-fd replay bags/stbd_down --topics /ahrs/imu /rudder/command --start 60 --duration 30
  rudder-fd replay bags/stbd_down --exclude /rudder/current --loop
  rudder-fd replay bags/stbd_down --with-truth
  rudder-fd replay bags/stbd_down --remap /ahrs/imu:=/vehicle/imu --rate 1000 --stats stats.json

Publishes every topic of the bag (or the --topics, minus --exclude) but the simulator's
truth (/sim/ground_truth and /sim/rudder/angle of a rudder_fd bag; --with-truth plays them
too), so that --wait-for-subscribers waits for the topics a monitor reads. Each goes out
with the QoS the bag stored for it (the first offered profile; reliable, volatile, keep
last 10 if none), as the raw bytes of the bag, paced by the log times divided by --rate.
/clock carries the bag time (rosgraph_msgs/Clock, best effort, keep last 1, as ros2 bag
play --clock) in steps of --clock-period of bag time (default: 100 per second of wall time,
i.e. 0.01 s x rate), before the messages of that time; nodes that should follow the bag run
with use_sim_time. With --loop the clock jumps back to the bag start at every pass. At the
end (or on Ctrl-C or SIGTERM, exit code 130) one line tells how many messages went out and
the real-time factor reached; --stats writes the same as JSON
({"topics": {topic: count}, "bag_s", "wall_s", "rate", "loops", "clock", "interrupted"}).
--topics and --exclude take several names: put BAG before them (as in the examples).
"""


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``replay`` parser to ``subparsers`` and return it."""
    p = subparsers.add_parser(
        'replay', help='play a bag into ROS 2 with /clock (like ros2 bag play --clock)',
        description='Publish the messages of a rosbag2 bag with their stored QoS, paced by their '
                    'log times, and the bag time on /clock.',
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('bag', type=Path, metavar='BAG', help='rosbag2 bag directory')
    p.add_argument('--rate', type=float, default=1.0, metavar='R',
                   help='playback speed, bag seconds per wall second, > 0 (default: %(default)s)')
    p.add_argument('--loop', action='store_true', help='play again from the start until interrupted')
    p.add_argument('--topics', nargs='+', action='extend', metavar='T', help='play only these bag topics')
    p.add_argument('--exclude', nargs='+', action='extend', default=[], metavar='T',
                   help='do not play these bag topics (repeatable)')
    p.add_argument('--with-truth', action='store_true',
                   help="also play the simulator's truth topics (/sim/ground_truth, /sim/rudder/angle)")
    p.add_argument('--remap', action='append', default=[], metavar='FROM:=TO',
                   help='publish bag topic FROM (or /clock) as TO (repeatable)')
    p.add_argument('--start', type=float, default=0.0, metavar='S',
                   help='skip the first S seconds of the bag (default: %(default)s)')
    p.add_argument('--duration', type=float, metavar='S',
                   help='play S seconds of bag time from --start (default: to the end)')
    p.add_argument('--clock-period', type=float, default=None, metavar='S',
                   help='step of bag time between two /clock messages (s, default: 0.01 x rate, '
                        'i.e. 100 Hz of wall time)')
    p.add_argument('--no-clock', action='store_true', help='do not publish /clock')
    p.add_argument('--wait-for-subscribers', type=float, default=0.0, metavar='SECONDS',
                   help='before playing, wait up to SECONDS until every topic but /clock has a '
                        'subscriber; fail if not (default: 0, do not wait)')
    p.add_argument('--stats', type=Path, metavar='FILE', help='write the per-topic counts and timing as JSON')
    return p


def run(args: argparse.Namespace) -> int:
    """Replay, print the summary line, write --stats; 130 if interrupted."""
    from rudder_fd.cli import EXIT_INTERRUPTED
    from rudder_fd.ros.replay import ReplayError, ReplayOptions, ReplayStats, parse_remap, replay

    if args.stats is not None and not args.stats.parent.is_dir():
        raise ReplayError(f'cannot write stats {args.stats}: {args.stats.parent} is not a directory')
    options = ReplayOptions(
        rate=args.rate, topics=args.topics, exclude=tuple(args.exclude), truth=args.with_truth,
        remap=dict(parse_remap(spec) for spec in args.remap), clock=not args.no_clock,
        clock_period_s=args.clock_period, start_s=args.start, duration_s=args.duration,
        loop=args.loop, wait_for_subscribers_s=args.wait_for_subscribers)
    from rudder_fd.cli.signals import exit_deadline, sigterm_as_interrupt

    live: list[ReplayStats] = []

    def forced() -> int:
        # the DDS teardown (or a publish) did not return: report what went out, then exit anyway
        if live:
            live[0].interrupted = True
            _report(live[0], args.stats, note=f' (exit forced {EXIT_DEADLINE_S:g} s after the signal)')
        return EXIT_INTERRUPTED

    with sigterm_as_interrupt(), exit_deadline(EXIT_DEADLINE_S, forced):
        stats = replay(args.bag, options, on_start=live.append)
    _report(stats, args.stats)
    return EXIT_INTERRUPTED if stats.interrupted else 0


EXIT_DEADLINE_S = 1.5
"""After Ctrl-C / SIGTERM the replay exits within this long (s), clean-up finished or not."""


def _report(stats, path: Path | None, note: str = '') -> None:
    """The summary line, and the --stats JSON."""
    from rudder_fd.ros.replay import ReplayError

    print(stats.summary() + note, flush=True)
    if path is not None:
        try:
            path.write_text(json.dumps(stats.to_json(), indent=2) + '\n', encoding='utf-8')
        except OSError as exc:
            raise ReplayError(f'cannot write stats {path}: {exc.strerror or exc}') from None
