"""``rudder-fd analyze``: the monitor over a bag, offline; report.json and figures."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from rudder_fd.cli.inputs import add_input_arguments, input_settings

EPILOG = """\
examples:
  rudder-fd analyze --bag bags/stbd_down --out results/stbd_down
  rudder-fd analyze --bag bags/stbd_down --model models/my_auv.pt --out results/x --detector persistence
  rudder-fd analyze --bag bags/auv1_dive --model models/my_auv.pt --params-file my_auv_params.yaml \
      --namespace /auv1 --out results/auv1_dive

Writes DIR/report.json (per channel MAE, RMSE, share outside the threshold; the detected
events with type, fin, direction, level, action, detection time and offset estimate; the
final state) and DIR/prediction.png, residuals.png, timeline.png (cf. the paper's Figs. 10,
14, 16). Without --model the shipped models/sailfish210.pt is used. Topics, types, joint
names, fin order and signs, frame and the detector settings come from --params-file (the
node's YAML, the same keys and checks) as the node would apply them.
"""


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``analyze`` parser to ``subparsers`` and return it."""
    p = subparsers.add_parser(
        'analyze', help='run the fault monitor over a bag offline: report.json and figures',
        description='Run the streaming fault monitor over every message of a bag and write a report.',
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--bag', type=Path, required=True, metavar='BAG', help='rosbag2 bag directory')
    p.add_argument('--model', type=Path, metavar='MODEL.pt', help='model (default: the shipped one)')
    p.add_argument('--out', type=Path, required=True, metavar='DIR', help='directory for report.json and figures')
    p.add_argument('--detector', choices=('cusum', 'persistence'), default=None,
                   help="deflection rule: ours (cusum) or the paper's 5 s persistence (default: the parameter "
                        "file's, else cusum)")
    p.add_argument('--no-figures', action='store_true', help='write report.json only')
    add_input_arguments(p)
    return p


def run(args: argparse.Namespace) -> int:
    """Analyze and print the events."""
    from rudder_fd.analysis import analyze_bag
    from rudder_fd.cli.outputs import check_output_dir
    from rudder_fd.params import input_options, monitor_config

    check_output_dir(args.out)
    settings = input_settings(args)
    config = monitor_config(settings, **({} if args.detector is None else {'detector': args.detector}))
    result = analyze_bag(args.bag, args.model, config=config, out_dir=args.out, figures=not args.no_figures,
                         options=input_options(settings), namespace=args.namespace)
    r = result.report
    if r['bag_damage']:
        print(f'WARNING: {args.bag} is cut short, analyzed to its readable end: {r["bag_damage"]}',
              file=sys.stderr)
    print(f'{r["bag"]}: {r["duration_s"]:.0f} s, {r["ticks"]} ticks, {len(r["events"])} event(s); '
          f'final {r["final"]["status"]} ({r["final"]["level"]}); report in {args.out / "report.json"}')
    for e in r['events']:
        offset = f', offset {e["offset_deg_est"]:+.1f} deg' if e['offset_deg_est'] is not None else ''
        direction = f' {e["direction"]}' if e['direction'] else ''
        print(f'  t = {e["t_detect_s"]:8.1f} s  {e["fin"]}{direction} {e["type"]}{offset}: '
              f'{e["level"]} fault, {e["action"]}')
    return 0
