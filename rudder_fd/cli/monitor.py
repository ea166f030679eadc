"""``rudder-fd monitor``: the ROS 2 monitor node (also ``ros2 run rudder_fd monitor``)."""
from __future__ import annotations

import argparse
from pathlib import Path

EPILOG = """\
examples:
  rudder-fd monitor                                    # shipped model, default topics
  rudder-fd monitor --params-file config/rudder_fd.yaml --use-sim-time
  rudder-fd monitor --model models/my_auv.pt --ros-args -r __ns:=/auv1 -p hardware_id:=auv1
  ros2 run rudder_fd monitor --ros-args --params-file install/rudder_fd/share/rudder_fd/config/rudder_fd.yaml

Subscribes to the AHRS, DVL, propeller, fin command and fin current topics (sensor-data QoS)
and publishes /rudder_fault (diagnostic_msgs/DiagnosticArray: a status per fin and an overall
one, at once on every change and at publish_rate_hz), /diagnostics ('<node>: Rudder fault
monitor') and ~/residual, ~/threshold, ~/prediction (geometry_msgs/Vector3Stamped: x roll,
y pitch, z yaw rate). Parameters: config/rudder_fd.yaml. Watch it with 'rudder-fd echo'.
Everything after --ros-args goes to ROS (remaps, -p name:=value, --params-file, --log-level);
--params-file and the options here are applied over it.
"""


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``monitor`` parser to ``subparsers`` and return it."""
    p = subparsers.add_parser(
        'monitor', help='run the ROS 2 fault monitor node on live or replayed topics',
        description='Run the rudder fault monitor as a ROS 2 node.',
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--params-file', type=Path, metavar='YAML',
                   help='ROS 2 parameter file (checked: unknown keys, types, ranges; see config/rudder_fd.yaml)')
    p.add_argument('--model', type=Path, metavar='MODEL.pt', help='model (default: the shipped one)')
    p.add_argument('--use-sim-time', action='store_true', help='follow /clock (a replayed bag)')
    p.add_argument('-p', '--param', action='append', default=[], metavar='NAME:=VALUE',
                   help='set a parameter (YAML value), repeatable')
    return p


def overrides(args: argparse.Namespace) -> dict:
    """Parameter values from --params-file, -p and the options, checked."""
    import yaml

    from rudder_fd.params import ParamError, check_values, load_params_file

    values: dict = {}
    if args.params_file is not None:
        values.update(load_params_file(args.params_file))
    for item in args.param:
        name, sep, text = item.partition(':=')
        if not sep or not name:
            raise ParamError(f'-p {item!r}: expected NAME:=VALUE')
        try:
            value = yaml.safe_load(text)
        except yaml.YAMLError:
            value = text
        values.update(check_values({name: '' if value is None else value}, f'-p {name}'))
    if args.model is not None:
        values['model'] = str(args.model)
    if args.use_sim_time:
        values['use_sim_time'] = True
    return values


def run(args: argparse.Namespace) -> int:
    """Run the node until Ctrl-C."""
    from rudder_fd.ros.monitor_node import run_node

    return run_node(overrides(args), getattr(args, 'ros_args', []))
