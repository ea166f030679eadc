"""``rudder-fd vehicle``: detection vehicle files (template, check) and the simulator's plant figures."""
from __future__ import annotations

import argparse
import sys

EPILOG = """\
examples:
  rudder-fd vehicle template > my_auv.yaml        a commented detection vehicle file to edit
  rudder-fd vehicle template sailfish210          the detection part of a shipped vehicle
  rudder-fd vehicle check my_auv.yaml             validate one: every problem, one line each
  rudder-fd vehicle show remus100 --speed 1.5     plant figures, Table 4, turning circle
  rudder-fd vehicle sailfish210                   the same as 'show sailfish210'

A detection vehicle file is what the fault monitor knows of a vehicle (fin layout and
positions, mass and metacentric height, optional fin lift and stall current, sensor
accuracies, whether the autopilot holds roll); 'rudder-fd train --vehicle FILE' stores it in
the model. 'show' evaluates a simulator plant file (a detection file plus hydrodynamics): the
fault-moment table is our version of the paper's Table 4, the roll (fK), pitch (fM) and yaw
(fN) moment a fin offset adds in straight, level cruise. Signs: vertical fins + = trailing
edge to starboard, horizontal fins + = trailing edge up.
"""

ACTIONS = ('show', 'template', 'check')


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``vehicle`` parser to ``subparsers`` and return it."""
    p = subparsers.add_parser(
        'vehicle', help="print a vehicle model's figures, fault-moment table (Table 4) and turning circle",
        description='Load a vehicle file and print what follows from it: cruise figures, the '
                    'fault-moment table and the turning circle.',
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('action', nargs='?', default='show', metavar='ACTION',
                   help='show (default), template or check; a vehicle name here means show')
    p.add_argument('vehicle', nargs='?', default=None, metavar='NAME_OR_YAML',
                   help='preset (sailfish210, remus100) or .yaml; show: default sailfish210; template: '
                        'optional; check: required')
    p.add_argument('--speed', type=float, metavar='M/S', help='cruise speed (default: the vehicle\'s)')
    p.add_argument('--offset', type=float, default=15.0, metavar='DEG',
                   help='fin offset of the fault-moment table (default: %(default)s)')
    p.add_argument('--turn', type=float, default=15.0, metavar='DEG',
                   help='vertical-fin angle of the turning circle (default: %(default)s)')
    return p


def run(args: argparse.Namespace) -> int:
    """Dispatch to show, template or check."""
    from rudder_fd.errors import VehicleError

    action, name = args.action, args.vehicle
    if action not in ACTIONS:
        if name is not None:
            raise VehicleError(f'unknown action {action!r}; actions are {", ".join(ACTIONS)}')
        action, name = 'show', action
    if action == 'template':
        return _template(name)
    if action == 'check':
        if name is None:
            raise VehicleError('vehicle check: give the file to check')
        return _check(name)
    args.vehicle = name or 'sailfish210'
    return _show(args)


def _template(name: str | None) -> int:
    from rudder_fd.vehicle import load_vehicle, template

    sys.stdout.write(template(None if name is None else load_vehicle(name)))
    return 0


def _check(path: str) -> int:
    from rudder_fd.errors import VehicleError
    from rudder_fd.vehicle import load_vehicle

    try:
        v = load_vehicle(path)
    except VehicleError as exc:
        for line in exc.errors:
            print(f'ERROR: {path}: {line}', file=sys.stderr)
        return 2
    lift = (f'fin lift {v.fin_lift_coefficient():.2f} kg/m (offset estimates in deg)' if v.has_lift
            else 'no fin area / lift slope: offset estimates unknown')
    stall = (f'stall current {v.stall_current_a:g} A' if v.stall_current_a is not None
             else 'no stall current: the jam level is fitted from the healthy bags')
    print(f'{path}: ok: {v.name}, {v.fins.layout} fins, limit {v.fins.max_deg:g} deg; roll restoring W GM = '
          f'{v.hull.restoring_nm_per_rad:.2f} N m/rad; {lift}; {stall}; autopilot '
          f'{"holds" if v.controls_roll else "does not hold"} roll')
    return 0


def _show(args: argparse.Namespace) -> int:
    """Print the plant summary."""
    from rudder_fd.errors import VehicleError
    from rudder_fd.sim.autopilot import cruise_shaft_speed
    from rudder_fd.sim.checks import cruise_speed, fault_moment_table, format_fault_moment_table, turning_circle
    from rudder_fd.sim.vehicle import load_vehicle

    v = load_vehicle(args.vehicle)
    speed = cruise_speed(v) if args.speed is None else args.speed
    if not 0.2 <= speed <= 4.0:
        raise VehicleError(f'--speed: must be in [0.2, 4] m/s, got {speed}')
    if not 0 < abs(args.offset) <= v.fins.max_deg:
        raise VehicleError(f'--offset: must be in (0, {v.fins.max_deg:g}] deg, got {args.offset}')
    h, a = v.hull, v.added_mass
    pair = 2 * v.fin_lift_coefficient()
    munk = -(a.Z_wdot - a.X_udot)
    m_uw = v.damping.M_uw + munk + pair * v.fins.x_m
    print(f'{v.name}: {v.description}')
    print(f'  source: {v.source}')
    print(f'  L = {h.length_m} m, d = {h.diameter_m} m, m = {h.mass_kg} kg, W = {h.weight_n:.1f} N, '
          f'B = {h.buoyancy_n} N, fins: {v.fins.layout}, limit {v.fins.max_deg:g} deg')
    print(f'  fin pair lift rho S C_La = {pair:.2f} kg/m; total M_uw (body lift + Munk + fins) = {m_uw:+.1f} kg')
    print(f'  cruise {speed:g} m/s at n = {cruise_shaft_speed(v, speed):.2f} rev/s')
    print()
    print(f'fault-moment table at {speed:g} m/s, offset {abs(args.offset):g} deg (N m):')
    print(format_fault_moment_table(fault_moment_table(v, speed, abs(args.offset))))
    print()
    for angle in (args.turn, -args.turn):
        turn = turning_circle(v, angle, speed)
        side = 'starboard' if turn.yaw_rate_deg_s > 0 else 'port'
        print(f'turning circle, vertical fins at {angle:+g} deg: diameter {turn.diameter_m:.1f} m '
              f'({turn.diameter_m / h.length_m:.1f} L) to {side}, yaw rate {turn.yaw_rate_deg_s:+.2f} deg/s, '
              f'speed {turn.speed_mps:.2f} m/s, roll {turn.roll_deg:+.1f} deg')
    return 0
