"""A misbehaving sensor driver: a flood of broken messages on one monitor input (issue 9).

Usage (from the repository root, beside a running monitor and a replay)::

    python -m rudder_fd.bench.hostile ahrs/imu --rate 2000 --duration 20
    python -m rudder_fd.bench.hostile rudder/command --type sensor_msgs/msg/JointState --use-sim-time

Publishes, at ``--rate`` messages per second of wall time for ``--duration`` s (or until
Ctrl-C), messages of the input's type that the monitor must refuse, in a seeded random mix:
NaN / inf values, a zero quaternion (Imu), joint names it does not know (JointState), a
nanosecond field out of range, and stamps a little back, 100 s back or 100 s ahead of the
node's clock (with ``--use-sim-time``, the replay's ``/clock``). The "a little back" ones carry
valid content (zeros): a slow input (a 5 Hz DVL in a dropout) may accept some, as it would a
real driver's, and the monitor must take them without harm. Best-effort sensor-data QoS, as a
driver would. At the end one line tells how many went out and at what rate.
"""
from __future__ import annotations

import argparse
import math
import random
import sys
import time
from collections.abc import Callable
from typing import Any, Final

KINDS: Final[tuple[str, ...]] = ('nan', 'inf', 'zero', 'names', 'nanosec', 'back', 'far_back', 'far_ahead')
"""What is wrong with a message: its content, or its stamp."""
_BATCH_S: Final[float] = 0.005          # publish in bursts of this much wall time
_STAMP_SHIFT_NS: Final[dict[str, int]] = {'back': -300_000_000, 'far_back': -100_000_000_000,
                                          'far_ahead': 100_000_000_000}


def _imu(kind: str) -> Any:
    from sensor_msgs.msg import Imu

    m = Imu()
    m.header.frame_id = 'base_link'
    m.orientation.w = 1.0
    m.linear_acceleration.z = 9.81
    if kind == 'nan':
        m.orientation.x = math.nan
    elif kind == 'inf':
        m.angular_velocity.y = math.inf
    elif kind == 'zero' or kind == 'names':
        m.orientation.w = 0.0
    return m


def _joint_state(kind: str) -> Any:
    from sensor_msgs.msg import JointState

    names = ['fin_top_joint', 'fin_bottom_joint', 'fin_port_joint', 'fin_starboard_joint', 'propeller_joint']
    m = JointState(name=names if kind != 'names' else ['a', 'b', 'c', 'd', 'e'],
                   position=[0.0] * 5, velocity=[0.0] * 5, effort=[0.0] * 5)
    if kind == 'nan' or kind == 'zero':
        m.position = [math.nan] * 5
        m.velocity = [math.nan] * 5
        m.effort = [math.nan] * 5
    elif kind == 'inf':
        m.position = [math.inf] * 5
        m.velocity = [-math.inf] * 5
        m.effort = [math.inf] * 5
    return m


def _twist(kind: str, cls: type) -> Any:
    m = cls()
    m.header.frame_id = 'dvl_link'
    twist = m.twist.twist if hasattr(m.twist, 'twist') else m.twist
    if kind in ('nan', 'zero', 'names'):
        twist.linear.x = math.nan
    elif kind == 'inf':
        twist.linear.y = math.inf
    return m


def message_factory(msg_type: str) -> Callable[[str], Any]:
    """``kind -> message`` for a ROS type name (Imu, JointState, the DVL types); ValueError if unknown."""
    if msg_type == 'sensor_msgs/msg/Imu':
        return _imu
    if msg_type == 'sensor_msgs/msg/JointState':
        return _joint_state
    if msg_type == 'geometry_msgs/msg/TwistWithCovarianceStamped':
        from geometry_msgs.msg import TwistWithCovarianceStamped
        return lambda kind: _twist(kind, TwistWithCovarianceStamped)
    if msg_type == 'geometry_msgs/msg/TwistStamped':
        from geometry_msgs.msg import TwistStamped
        return lambda kind: _twist(kind, TwistStamped)
    raise ValueError(f'no hostile messages for type {msg_type!r}; choices: sensor_msgs/msg/Imu, '
                     'sensor_msgs/msg/JointState, geometry_msgs/msg/TwistWithCovarianceStamped, '
                     'geometry_msgs/msg/TwistStamped')


class Flood:
    """Publishes hostile messages on ``topic`` from ``node`` at ``rate_hz`` while :meth:`run` runs.

    Parameters
    ----------
    node : an rclpy node (its clock stamps the messages)
    topic, msg_type : where and what (a ROS type name)
    rate_hz : messages per second of wall time
    seed : of the mix of :data:`KINDS`
    """

    def __init__(self, node: Any, topic: str, msg_type: str, rate_hz: float, seed: int = 0) -> None:
        from rclpy.qos import qos_profile_sensor_data

        make = message_factory(msg_type)
        rng = random.Random(seed)
        self.kinds = [rng.choice(KINDS) for _ in range(997)]
        self.messages = {kind: make(kind) for kind in KINDS}
        self.node = node
        self.rate_hz = float(rate_hz)
        self.pub = node.create_publisher(type(self.messages['nan']), topic, qos_profile_sensor_data)
        self.sent = 0

    def _publish_one(self) -> None:
        kind = self.kinds[self.sent % len(self.kinds)]
        msg = self.messages[kind]
        now = self.node.get_clock().now().nanoseconds
        stamp = now + _STAMP_SHIFT_NS.get(kind, 0)
        msg.header.stamp.sec, nanosec = divmod(max(stamp, 1), 1_000_000_000)
        msg.header.stamp.nanosec = 1_500_000_000 if kind == 'nanosec' else nanosec
        self.pub.publish(msg)
        self.sent += 1

    def run(self, duration_s: float, spin: Callable[[float], None] | None = None) -> float:
        """Flood for ``duration_s`` of wall time; ``spin(timeout)`` between bursts (e.g. for /clock).

        Returns the wall time it took (s).
        """
        start = time.monotonic()
        batch = max(1, round(self.rate_hz * _BATCH_S))
        while True:
            elapsed = time.monotonic() - start
            if elapsed >= duration_s:
                return elapsed
            due = min(int(elapsed * self.rate_hz) + batch, int(duration_s * self.rate_hz))
            while self.sent < due:
                self._publish_one()
            wait = (self.sent / self.rate_hz) - (time.monotonic() - start)
            if spin is not None:
                spin(max(wait, 0.0))
            elif wait > 0:
                time.sleep(wait)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog='python -m rudder_fd.bench.hostile', description=__doc__.split('\n\n')[0])
    parser.add_argument('topic', help='input topic to flood, e.g. ahrs/imu')
    parser.add_argument('--type', default='sensor_msgs/msg/Imu', help='message type (default: %(default)s)')
    parser.add_argument('--rate', type=float, default=2000.0, help='messages per second (default: %(default)s)')
    parser.add_argument('--duration', type=float, default=20.0, help='seconds of wall time (default: %(default)s)')
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--use-sim-time', action='store_true', help='stamp by /clock (a replayed bag)')
    args = parser.parse_args(argv)
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.experimental import EventsExecutor
    from rclpy.parameter import Parameter

    try:
        message_factory(args.type)
    except ValueError as exc:
        print(f'ERROR: {exc}', file=sys.stderr)
        return 2
    rclpy.init()
    node = rclpy.create_node('hostile_driver', parameter_overrides=[
        Parameter('use_sim_time', value=bool(args.use_sim_time))])
    executor = EventsExecutor()
    executor.add_node(node)
    flood = Flood(node, args.topic, args.type, args.rate, args.seed)
    code = 0
    took = 0.0
    try:
        took = flood.run(args.duration, spin=lambda timeout: executor.spin_once(timeout_sec=timeout))
    except (KeyboardInterrupt, ExternalShutdownException):
        code = 130
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    print(f'hostile: {flood.sent} messages on {args.topic} in {took:.1f} s '
          f'({flood.sent / took if took else 0:.0f}/s)')
    return code


if __name__ == '__main__':
    sys.exit(main())
