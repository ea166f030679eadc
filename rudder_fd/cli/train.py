"""``rudder-fd train``: fit the predictor and calibrate the threshold on healthy bags."""
from __future__ import annotations

import argparse
import math
from pathlib import Path

EPILOG = """\
examples:
  rudder-fd train --bag bags/healthy_1 --bag bags/healthy_2 --out models/my_auv.pt
  rudder-fd train --bag bags/healthy_1 --out models/rls.pt --method rls
  rudder-fd train --bag bags/healthy_1 --out models/quick.pt --epochs 50 --seed 3

Bags must hold the five monitor inputs (AHRS, DVL, propeller, fin commands, fin currents) of
healthy missions only. The model (TorchScript) and MODEL.json (features, normalization,
threshold calibration, current model, provenance) are written side by side.
"""


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``train`` parser to ``subparsers`` and return it."""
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
    p.add_argument('--vehicle', default='sailfish210', metavar='NAME_OR_YAML',
                   help='vehicle file: sensor accuracies and geometry (default: %(default)s)')
    p.add_argument('--quiet', action='store_true', help='no progress bar')
    return p


def run(args: argparse.Namespace) -> int:
    """Train and print the summary."""
    from rudder_fd.errors import RudderFdError
    from rudder_fd.sim.vehicle import load_vehicle
    from rudder_fd.training import Method, train_model

    if args.epochs < 1:
        raise RudderFdError(f'--epochs must be >= 1, got {args.epochs}')
    vehicle = load_vehicle(args.vehicle)
    s = train_model(args.bag, args.out, vehicle, method=Method(args.method), epochs=args.epochs,
                    seed=args.seed, progress=not args.quiet)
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
