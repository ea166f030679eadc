"""``rudder-fd simulate``: an AUV mission with optional fin faults, written as a rosbag2 bag."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

EPILOG = """\
examples:
  rudder-fd simulate --list
  rudder-fd simulate --scenario healthy_survey --duration 600 --seed 1 --out bags/healthy
  rudder-fd simulate --duration 600 --seed 2 --fault starboard:deflection:-15@300 --out bags/stbd_down
  rudder-fd simulate --scenario jam_top --seed 3 --out bags/jam_top --storage sqlite3
  rudder-fd simulate --scenario my_mission.yaml --fault top:jam@60 --fault port:blade_off@90 --out bags/two
  rudder-fd simulate --scenario healthy_turns --roll-control on --seed 4 --out bags/turns_roll

fault specs (--fault FIN:TYPE[:VALUE]@ONSET_S, repeatable):
  FIN    top | bottom | port | starboard
  TYPE   deflection:DEG                 blade sits DEG away from its command; vertical fins
                                        + = trailing edge to starboard, - = port;
                                        horizontal fins + = up, - = down (the paper's 2.2)
         loss_of_effectiveness:FRACTION fraction of the fin's lift lost (0 < FRACTION <= 1)
         jam                            stuck at its angle at the onset
         blade_off                      no lift, almost no load current
  ONSET  seconds from the start of the bag

The bag (mcap by default) holds /ahrs/imu (sensor_msgs/Imu), /dvl/twist
(geometry_msgs/TwistWithCovarianceStamped), /thruster/state, /rudder/command and
/rudder/current (sensor_msgs/JointState), ground truth on /sim/ground_truth
(nav_msgs/Odometry) and /sim/rudder/angle, and BAG_DIR/truth.json with every fault.
"""


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``simulate`` parser to ``subparsers`` and return it."""
    p = subparsers.add_parser(
        'simulate', help='simulate an AUV mission with optional fin faults into a rosbag2 bag',
        description='Simulate a Sailfish-210 (or other) AUV mission with the closed-loop autopilot, '
                    'sensors and fin faults, and write a rosbag2 bag plus truth.json.',
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--scenario', default='healthy_survey', metavar='NAME_OR_YAML',
                   help='library scenario name (see --list) or a scenario .yaml (default: %(default)s)')
    p.add_argument('--duration', type=float, metavar='SECONDS',
                   help="simulated time (s); default: the scenario's")
    p.add_argument('--seed', type=int, default=0, help='seed of all noise and disturbances (default: 0)')
    p.add_argument('--out', type=Path, metavar='BAG_DIR', help='bag directory to create')
    p.add_argument('--storage', choices=('mcap', 'sqlite3'), default='mcap', help='bag storage (default: mcap)')
    p.add_argument('--fault', action='append', default=[], metavar='FIN:TYPE[:VALUE]@ONSET_S',
                   help='add a fault (repeatable), e.g. starboard:deflection:-15@120')
    p.add_argument('--vehicle', metavar='NAME_OR_YAML',
                   help="vehicle preset (sailfish210, remus100) or file; default: the scenario's")
    p.add_argument('--roll-control', choices=('on', 'off'),
                   help="switch the autopilot's PD roll loop (differential fin commands); default: the "
                        "scenario's, else the vehicle file's")
    p.add_argument('--force', action='store_true', help='replace BAG_DIR if it exists')
    p.add_argument('--list', action='store_true', help='list the scenario library and exit')
    return p


def run(args: argparse.Namespace) -> int:
    """Validate everything, simulate, write the bag; print a one-line summary."""
    from rudder_fd.errors import ScenarioError
    from rudder_fd.sim import scenario as sc
    from rudder_fd.sim.run import simulate_to_bag
    from rudder_fd.sim.vehicle import load_vehicle

    if args.list:
        rows = sc.list_scenarios()
        width = max(len(name) for name, _ in rows)
        for name, description in rows:
            print(f'{name:<{width}}  {description}')
        return 0
    if args.out is None:
        raise ScenarioError('--out BAG_DIR is required (or use --list)')
    from rudder_fd.cli.outputs import check_output_dir

    check_output_dir(args.out, may_exist=False)
    scenario = sc.load_scenario(args.scenario)
    if args.duration is not None:
        scenario = scenario.with_duration(args.duration)
    if args.fault:
        scenario = scenario.with_faults([sc.parse_fault(spec) for spec in args.fault])
    if args.roll_control is not None:
        scenario = scenario.with_roll_control(args.roll_control == 'on')
    vehicle = load_vehicle(args.vehicle if args.vehicle else scenario.vehicle)
    from rudder_fd.cli.signals import sigterm_as_interrupt

    with sigterm_as_interrupt():           # killed by a process manager: no partial bag left
        summary = simulate_to_bag(scenario, args.seed, args.out, storage=args.storage,
                                  overwrite=args.force, vehicle=vehicle)
    faults = ', '.join(f.to_spec() for f in scenario.faults) or 'none'
    print(f'wrote {summary.out_dir} ({args.storage}): {scenario.name} on {vehicle.name}, '
          f'{summary.sim_seconds:.0f} s simulated, {summary.samples} samples, faults: {faults}; '
          f'{summary.wall_seconds:.1f} s wall, {summary.real_time_factor:.0f}x real time', file=sys.stdout)
    return 0
