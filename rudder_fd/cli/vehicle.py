"""``rudder-fd vehicle``: a vehicle model's key figures, its fault-moment table and turning circle."""
from __future__ import annotations

import argparse

EPILOG = """\
examples:
  rudder-fd vehicle                         the default sailfish210
  rudder-fd vehicle remus100 --speed 1.5
  rudder-fd vehicle my_auv.yaml --offset 10 --turn 20

The fault-moment table is our version of the paper's Table 4: the roll (fK), pitch (fM)
and yaw (fN) moment a fin offset adds in straight, level cruise, evaluated on the plant.
Signs: vertical fins + = trailing edge to starboard, horizontal fins + = trailing edge up.
"""


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``vehicle`` parser to ``subparsers`` and return it."""
    p = subparsers.add_parser(
        'vehicle', help="print a vehicle model's figures, fault-moment table (Table 4) and turning circle",
        description='Load a vehicle file and print what follows from it: cruise figures, the '
                    'fault-moment table and the turning circle.',
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('vehicle', nargs='?', default='sailfish210', metavar='NAME_OR_YAML',
                   help='preset (sailfish210, remus100) or vehicle .yaml (default: %(default)s)')
    p.add_argument('--speed', type=float, metavar='M/S', help='cruise speed (default: the vehicle\'s)')
    p.add_argument('--offset', type=float, default=15.0, metavar='DEG',
                   help='fin offset of the fault-moment table (default: %(default)s)')
    p.add_argument('--turn', type=float, default=15.0, metavar='DEG',
                   help='vertical-fin angle of the turning circle (default: %(default)s)')
    return p


def run(args: argparse.Namespace) -> int:
    """Print the vehicle summary."""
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
