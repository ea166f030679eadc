"""``rudder-fd echo``: subscribe to ``/rudder_fault`` and print one line per change."""
from __future__ import annotations

import json
import math
import sys
import time
from datetime import datetime, timezone
from pathlib import Path
from typing import TextIO

from rudder_fd.ros.status import FaultReport, read_fault_array


def format_report(report: FaultReport) -> str:
    """One line: UTC time of the diagnosis, mission time, level and the status message."""
    if report.stamp_s > 0:
        when = datetime.fromtimestamp(report.stamp_s, tz=timezone.utc).strftime('%Y-%m-%d %H:%M:%S.%f')[:-5]
    else:                       # a sim-time node before the first /clock: no time yet
        when = '(no time yet)'.ljust(21)
    try:
        mission = float(report.values.get('mission_time_s', 'nan'))
    except ValueError:
        mission = math.nan
    mission_text = f'{mission:+9.1f} s' if math.isfinite(mission) else ' ' * 11
    return f'{when}  {mission_text}  {report.level_name:<5}  {report.message}'


def echo(topic: str = '/rudder_fault', *, print_all: bool = False, count: int = 0, timeout_s: float = 0.0,
         json_path: Path | None = None, out: TextIO = sys.stdout) -> int:
    """Print the verdicts on ``topic`` until Ctrl-C, ``count`` lines or ``timeout_s`` without one.

    Returns 0, or 1 when the timeout passed first.
    """
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.executors import ExternalShutdownException
    from rclpy.experimental import EventsExecutor

    from rudder_fd.ros.monitor_node import FAULT_QOS

    rclpy.init(args=['rudder-fd-echo'])
    node = rclpy.create_node('rudder_fd_echo')
    executor = EventsExecutor()
    executor.add_node(node)
    state = {'lines': 0, 'key': None, 'last': time.monotonic()}
    sink = json_path.open('a', encoding='utf-8') if json_path is not None else None

    def on_msg(msg: DiagnosticArray) -> None:
        report = read_fault_array(msg)
        if report is None:
            return
        key = report.key()
        if not print_all and key == state['key']:
            return
        state['key'] = key
        print(format_report(report), file=out, flush=True)
        if sink is not None:
            sink.write(json.dumps(report.to_dict()) + '\n')
            sink.flush()
        state['lines'] += 1
        state['last'] = time.monotonic()

    node.create_subscription(DiagnosticArray, topic, on_msg, FAULT_QOS)
    print(f'listening on {topic}', file=sys.stderr, flush=True)
    code = 0
    try:
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
            if count and state['lines'] >= count:
                break
            if timeout_s and time.monotonic() - state['last'] > timeout_s:
                code = 1
                break
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
        if sink is not None:
            sink.close()
    return code
