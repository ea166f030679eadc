"""rudder_fd: rudder (fin) fault detection for AUVs, after the Sailfish-210 SVD-LSTM method.

The package is laid out along the data flow of the design notes:
``fins`` and ``samples`` hold the conventions and plain records every stage shares,
``sim`` is the AUV simulator with fault injection, ``bag`` reads and writes rosbag2
bags, ``cli`` is the ``rudder-fd`` command.
"""
from __future__ import annotations

__version__ = '0.1.0'
