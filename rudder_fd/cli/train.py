"""``rudder-fd train``: fit the predictor and calibrate the threshold on healthy bags."""
from __future__ import annotations

import argparse
import dataclasses
import math
import os
from pathlib import Path

from rudder_fd.cli.inputs import add_input_arguments, input_settings

EPILOG = """\
examples:
  rudder-fd train --vehicle my_auv.yaml --bag bags/healthy_1 --bag bags/healthy_2 --out models/my_auv.pt
  rudder-fd train --vehicle my_auv.yaml --params-file my_auv_params.yaml --bag bags/h1 --out models/my_auv.pt
  rudder-fd train --vehicle sailfish210 --bag bags/healthy_1 --out models/rls.pt --method rls

Bags must hold healthy missions only, with the monitor inputs (AHRS, DVL, propeller, fin
commands and, if the vehicle has them, fin currents) on the topics of the parameter file
(--params-file: the node's YAML, same keys and checks; default: the node's defaults). The
vehicle file (--vehicle; 'rudder-fd vehicle template' prints one) is stored in the model.
The model (TorchScript) and MODEL.json (features, normalization, threshold calibration,
allocation, current model, vehicle, provenance) are written side by side.
"""


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``train`` parser to ``subparsers`` and return it."""
    from rudder_fd.training import RESTARTS

    p = subparsers.add_parser(
        'train', help='train the SVD-LSTM predictor and calibrate the threshold on healthy bags',
        description='Fit the predictor (SVD-LSTM by default, or the LSTM / RLS baselines) on '
                    'healthy bags, calibrate the adaptive threshold on held-out data and save the model.',
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--bag', action='append', type=Path, required=True, metavar='BAG',
                   help='healthy rosbag2 bag (repeatable)')
    p.add_argument('--out', type=Path, required=True, metavar='MODEL.pt', help='model file to write')
    p.add_argument('--method', choices=('svd-lstm', 'lstm', 'rls'), default='svd-lstm',
                   help='predictor (default: %(default)s)')
    p.add_argument('--epochs', type=int, default=500, help='training epochs (default: %(default)s, Table 3)')
    p.add_argument('--seed', type=int, default=0, help='seed of weights and batch order (default: 0)')
    p.add_argument('--restarts', type=int, default=RESTARTS, metavar='N',
                   help='LSTM training runs from seeds SEED, SEED+1, ...; the one of lowest validation loss is '
                        'kept (default: %(default)s; each costs a full training)')
    p.add_argument('--vehicle', required=True, metavar='YAML_OR_PRESET',
                   help="detection vehicle file ('rudder-fd vehicle template'), or a shipped preset "
                        '(sailfish210, remus100)')
    add_input_arguments(p)
    p.add_argument('--quiet', action='store_true', help='no progress bar')
    return p


def run(args: argparse.Namespace) -> int:
    """Train and print the summary."""
    from rudder_fd.cli.outputs import check_output_file
    from rudder_fd.errors import RudderFdError
    from rudder_fd.params import input_options
    from rudder_fd.training import Method, train_model
    from rudder_fd.vehicle import load_vehicle

    if args.epochs < 1:
        raise RudderFdError(f'--epochs must be >= 1, got {args.epochs}')
    if args.restarts < 1:
        raise RudderFdError(f'--restarts must be >= 1, got {args.restarts}')
    check_output_file(args.out, suffix='.pt')   # before a long training, not after
    vehicle = load_vehicle(args.vehicle)
    settings = input_settings(args)
    # trained under a scratch name and moved to --out only when done: a run that fails or is
    # stopped (calibration after the epochs, Ctrl-C) leaves a model already there as it was
    out = Path(args.out)
    scratch = out.with_name(f'.{out.stem}.training-{os.getpid()}.pt')
    try:
        s = train_model(args.bag, scratch, vehicle, method=Method(args.method), epochs=args.epochs,
                        seed=args.seed, restarts=args.restarts, progress=not args.quiet,
                        options=input_options(settings),
                        namespace=args.namespace)
        os.replace(scratch.with_suffix('.json'), out.with_suffix('.json'))
        os.replace(scratch, out)
    finally:
        for leftover in (scratch, scratch.with_suffix('.json')):
            leftover.unlink(missing_ok=True)
    s = dataclasses.replace(s, path=out)
    units = {'pitch': ('deg', 1.0), 'roll': ('deg', 1.0), 'yaw_acc': ('deg/s^2', 1.0), 'yaw_rate': ('deg/s', 1.0)}
    print(f'wrote {s.path} and {s.path.with_suffix(".json").name}: {s.method.value} on {vehicle.name}, '
          f'{s.n_train_ticks} training and {s.n_val_ticks} held-out ticks, {s.elapsed_s:.0f} s')
    print(f'{"channel":<9} {"MAE":>9} {"RMSE":>9} {"sigma":>9}  unit     Lilliefors p (normal if > 0.05)')
    for name, (unit, _) in units.items():
        m = s.metrics[name]
        print(f'{name:<9} {math.degrees(m["mae"]):9.4f} {math.degrees(m["rmse"]):9.4f} '
              f'{math.degrees(s.sigma[name]):9.4f}  {unit:<8} {s.lilliefors_p[name]:.3f}')
    for warning in s.warnings:
        print(f'warning: {warning}')
    return 0
