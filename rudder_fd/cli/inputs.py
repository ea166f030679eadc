"""Options the offline tools share with the node: the parameter file and the namespace."""
from __future__ import annotations

import argparse
from pathlib import Path

from rudder_fd.params import NODE_NAME, NodeSettings, offline_settings


def add_input_arguments(p: argparse.ArgumentParser) -> None:
    """``--params-file``, ``--node-name`` and ``--namespace``, as the node takes them."""
    p.add_argument('--params-file', type=Path, metavar='YAML',
                   help="the node's parameter file (config/rudder_fd.yaml keys; '/**:' or the node's name): "
                        'topics, types, joints, fin order and signs, frame, detector settings')
    p.add_argument('--node-name', default=NODE_NAME, metavar='NAME',
                   help="node name whose entry of --params-file applies (default: %(default)s)")
    p.add_argument('--namespace', default='/', metavar='NS',
                   help="the node's namespace: relative topic names resolve in it (default: /)")


def input_settings(args: argparse.Namespace) -> NodeSettings:
    """The checked settings of ``--params-file`` for ``--node-name`` (the defaults without one)."""
    return offline_settings(args.params_file, args.node_name)
