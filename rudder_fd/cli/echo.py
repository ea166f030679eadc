"""``rudder-fd echo``: print the monitor's verdicts, one readable line per change."""
from __future__ import annotations

import argparse
from pathlib import Path

EPILOG = """\
examples:
  rudder-fd echo                          # /rudder_fault, one line per change
  rudder-fd echo /auv1/rudder_fault --all
  rudder-fd echo --count 1 --timeout 30   # wait for the first verdict, then exit
  rudder-fd echo --json verdicts.jsonl    # also write every change as a JSON line

A line: the diagnosis time (UTC), the mission time (s since the monitor's time origin), the
level (OK / WARN / ERROR / STALE), and the fault: fin, direction, type, Table 1 level and
recovery action; or the silent inputs. Exits 0 on Ctrl-C or after --count lines, 1 when
--timeout passes first.
"""


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``echo`` parser to ``subparsers`` and return it."""
    p = subparsers.add_parser(
        'echo', help="print /rudder_fault one line per change",
        description="Print the rudder fault monitor's verdicts as readable lines.",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('topic', nargs='?', default='/rudder_fault', help='topic (default: %(default)s)')
    p.add_argument('--all', action='store_true', help='a line for every message, not only changes')
    p.add_argument('--count', type=int, default=0, metavar='N', help='exit after N lines')
    p.add_argument('--timeout', type=float, default=0.0, metavar='S',
                   help='exit with 1 if no (further) line comes for S seconds')
    p.add_argument('--json', type=Path, metavar='FILE', help='append each printed change as a JSON line')
    return p


def run(args: argparse.Namespace) -> int:
    """Subscribe and print until Ctrl-C, --count or --timeout."""
    from rudder_fd.ros.echo import echo

    return echo(args.topic, print_all=args.all, count=args.count, timeout_s=args.timeout, json_path=args.json)
