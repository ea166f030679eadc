"""``rudder-fd evaluate``: the benchmark suite end to end."""
from __future__ import annotations

import argparse
from pathlib import Path

EPILOG = """\
examples:
  rudder-fd evaluate --quick --work build/eval-quick --out build/eval-quick
  rudder-fd evaluate --work build/eval --out docs        (the README's numbers; about an hour)

Simulates training and test missions, trains SVD-LSTM, LSTM and RLS, analyzes every test bag
and writes OUT/evaluation.json and OUT/evaluation.md (Table 5, detection rate and delay per
fault class, isolation accuracy, false alarms per hour, the paper's per-sample figure beside
the RLS 2-deg baseline, speed).
"""


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``evaluate`` parser to ``subparsers`` and return it."""
    p = subparsers.add_parser(
        'evaluate', help='run the benchmark suite: simulate, train, analyze, tabulate',
        description='Run the benchmark suite end to end and write evaluation.json / evaluation.md.',
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--quick', action='store_true', help='the small CI suite (a few minutes)')
    p.add_argument('--work', type=Path, default=Path('build/eval'), help='bags and models (default: %(default)s)')
    p.add_argument('--out', type=Path, default=Path('build/eval'), help='results directory (default: %(default)s)')
    p.add_argument('--workers', type=int, default=2, help='parallel analyses (default: %(default)s)')
    return p


def run(args: argparse.Namespace) -> int:
    """Run the suite and print where the results are."""
    from rudder_fd.errors import RudderFdError
    from rudder_fd.evaluation import full_suite, quick_suite, run_suite

    if args.workers < 1:
        raise RudderFdError(f'--workers must be >= 1, got {args.workers}')
    suite = quick_suite() if args.quick else full_suite()
    run_suite(suite, args.work, args.out, workers=args.workers, log=lambda line: print(line, flush=True))
    print(f'wrote {args.out / "evaluation.json"} and {args.out / "evaluation.md"}')
    return 0
