"""``rudder-fd evaluate``: the benchmark end to end (train, simulate, analyze, score)."""
from __future__ import annotations

import argparse
import os
from pathlib import Path

EPILOG = """\
examples:
  rudder-fd evaluate --quick --work build/eval-quick --out build/eval-quick
  rudder-fd evaluate --set dev                      tune on the development set
  rudder-fd evaluate --set dev --set locked --work build/eval --out docs    the README's numbers
  rudder-fd evaluate --set dev --config sailfish210_roll --workers 2

Trains one model per vehicle variant (sailfish210, remus100, each with the autopilot's roll
loop off and on) on the library's healthy missions, simulates the fault and healthy runs of
each set, analyzes them and scores strictly: correct = right type, fin and direction within
60 s; wrong action; delay from onset (jam, blade off: from when observable); false alarms
per hour; 95 % intervals. The development set is for tuning; the locked test set is run to
report, never to tune (each locked run is dated in evaluation.md). Results are cached in
WORK (keyed on code version, run and model): an interrupted evaluation resumes. Writes
OUT/evaluation.json and OUT/evaluation.md.
"""


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``evaluate`` parser to ``subparsers`` and return it."""
    from rudder_fd.evaluation.suite import CONFIG_BY_NAME

    p = subparsers.add_parser(
        'evaluate', help='run the benchmark: train per vehicle, simulate, analyze, score (dev / locked sets)',
        description='Run the benchmark end to end and write evaluation.json / evaluation.md.',
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--set', dest='sets', action='append', choices=('dev', 'locked'),
                   help='which set(s) to run (repeatable; default: dev)')
    p.add_argument('--config', dest='configs', action='append', choices=tuple(CONFIG_BY_NAME),
                   help='vehicle variant(s) (repeatable; default: all four)')
    p.add_argument('--quick', action='store_true', help='a small suite for CI (a few minutes)')
    p.add_argument('--work', type=Path, default=Path('build/eval'), help='bags, models, cache (default: %(default)s)')
    p.add_argument('--out', type=Path, default=Path('build/eval'), help='results directory (default: %(default)s)')
    p.add_argument('--workers', type=int, default=os.cpu_count() or 1,
                   help='parallel simulations / analyses (default: the core count, %(default)s)')
    p.add_argument('--keep-bags', action='store_true', help='keep the fault and healthy bags (several GB)')
    p.add_argument('--params-file', type=Path, metavar='YAML',
                   help="the node's parameter file: detector settings (and inputs) the analyses use, as the node "
                        'would (the simulated bags have the default topics)')
    return p


def run(args: argparse.Namespace) -> int:
    """Run the suite and print where the results are."""
    from rudder_fd.errors import RudderFdError
    from rudder_fd.evaluation.runner import Options, evaluate
    from rudder_fd.evaluation.suite import CONFIG_BY_NAME

    if args.workers < 1:
        raise RudderFdError(f'--workers must be >= 1, got {args.workers}')
    from rudder_fd.cli.outputs import check_output_dir

    check_output_dir(args.out)
    check_output_dir(args.work, '--work')
    options = Options(sets=tuple(dict.fromkeys(args.sets or ['dev'])),
                      configs=tuple(dict.fromkeys(args.configs or list(CONFIG_BY_NAME))),
                      quick=args.quick, workers=args.workers, keep_bags=args.keep_bags, params_file=args.params_file)
    evaluate(options, args.work, args.out, log=lambda line: print(line, flush=True))
    print(f'wrote {args.out / "evaluation.json"} and {args.out / "evaluation.md"}')
    return 0
