"""Soak of the monitor node over real DDS: hours of data at 20x, hostile bursts, a looped bag (issue 9).

Usage (from the repository root)::

    python -m rudder_fd.bench.soak                     # 25 min of wall time: 8.3 h of data at 20x
    python -m rudder_fd.bench.soak --minutes 3         # a short look

The bag is a 30 min survey whose starboard fin deflects 15 deg down after 10 min,
``rudder-fd simulate --duration 1800 --seed 3 --fault starboard:deflection:-15@600 --out
build/bench/soak_bag`` (made when missing, then kept), played by ``rudder-fd replay --loop
--rate 20`` into a fresh ``rudder-fd monitor --use-sim-time`` pinned to one core; this
process listens to ``/rudder_fault`` and ``/diagnostics`` and, every ``--burst-every`` s of
wall time, plays a misbehaving driver (:mod:`rudder_fd.bench.hostile`: 2 kHz of broken
messages for 10 s) on one input after the other. Every pass of the bag is a clock jump back
for the node (a looped bag). Measured:

- the node's resident memory (``VmRSS``) every 10 s; growth = least-squares slope after the
  first 2 min, per hour of *data* (wall slope / rate); goal < 1 MB per hour of data;
- lost ``/rudder_fault`` changes: the node numbers every verdict change (``verdict_seq``); a
  number this process never saw is a lost change (reliable, transient local QoS); goal 0;
- the longest gap between two ``/diagnostics`` messages (wall); goal < 2.5 s;
- how long the replay takes to exit after SIGINT at the end; goal < 2 s.

Prints a summary for the README and writes everything as JSON (``--json``, default
``build/bench/soak.json``); logs in ``build/bench/soak_logs/``. Exit code 0 when the soak ran
(goals missed are shown, not an error), 2 with one ``ERROR:`` line when it could not run.
"""
from __future__ import annotations

import argparse
import json
import os
import random
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Final

from rudder_fd.bench.node_speed import (
    CACHE,
    BenchError,
    Child,
    Listener,
    _cli,
    ensure_bag,
    rss_mb,
    ros_environment,
    slope_per_hour,
)

BAG: Final[Path] = CACHE / 'soak_bag'
BAG_ARGS: Final[tuple[str, ...]] = ('--duration', '1800', '--seed', '3', '--fault', 'starboard:deflection:-15@600')
LOGS: Final[Path] = CACHE / 'soak_logs'
RATE: Final[float] = 20.0
BURST_S: Final[float] = 10.0
BURST_HZ: Final[float] = 2000.0
RSS_PERIOD_S: Final[float] = 10.0
WARM_UP_S: Final[float] = 120.0
BURST_INPUTS: Final[tuple[tuple[str, str], ...]] = (
    ('ahrs/imu', 'sensor_msgs/msg/Imu'), ('rudder/command', 'sensor_msgs/msg/JointState'),
    ('dvl/twist', 'geometry_msgs/msg/TwistWithCovarianceStamped'), ('rudder/current', 'sensor_msgs/msg/JointState'),
    ('thruster/state', 'sensor_msgs/msg/JointState'))
"""Flooded in turn (topic relative to the node's namespace, type)."""
GOALS: Final[dict[str, float]] = {'rss_mb_per_data_hour': 1.0, 'lost_changes': 0, 'max_diagnostics_gap_s': 2.5,
                                  'replay_exit_s': 2.0}


@dataclass
class SoakResult:
    """What one soak measured (see the module doc)."""

    minutes: float
    data_hours: float = 0.0
    loops: int = 0
    bursts: list[str] = field(default_factory=list)
    hostile_sent: int = 0
    rss: list[tuple[float, float]] = field(default_factory=list)     # (wall s, MB)
    rss_mb_per_data_hour: float = float('nan')
    changes_seen: int = 0
    lost_changes: int = 0
    max_diagnostics_gap_s: float = float('nan')
    replay_exit_s: float = float('nan')
    replay_line: str = ''
    node_exit: int | None = None
    final_values: dict[str, str] = field(default_factory=dict)

    def passed(self) -> dict[str, bool]:
        return {'rss_mb_per_data_hour': self.rss_mb_per_data_hour < GOALS['rss_mb_per_data_hour'],
                'lost_changes': self.lost_changes == 0,
                'max_diagnostics_gap_s': self.max_diagnostics_gap_s < GOALS['max_diagnostics_gap_s'],
                'replay_exit_s': self.replay_exit_s < GOALS['replay_exit_s']}

    def summary(self) -> str:
        ok = self.passed()
        mark = {k: 'met' if v else 'MISSED' for k, v in ok.items()}
        start = self.rss[0][1] if self.rss else float('nan')
        end = self.rss[-1][1] if self.rss else float('nan')
        return '\n'.join([
            f'soak: {self.minutes:g} min wall, {self.data_hours:.1f} h of data at {RATE:g}x, {self.loops} passes '
            f'of a 30 min bag, {len(self.bursts)} hostile bursts ({self.hostile_sent} messages at {BURST_HZ:g}/s)',
            f'  node RSS {start:.1f} -> {end:.1f} MB; growth after warm-up {self.rss_mb_per_data_hour:+.2f} MB '
            f'per hour of data (goal < {GOALS["rss_mb_per_data_hour"]:g}: {mark["rss_mb_per_data_hour"]})',
            f'  /rudder_fault changes seen {self.changes_seen}, lost {self.lost_changes} '
            f'(goal 0: {mark["lost_changes"]})',
            f'  longest /diagnostics gap {self.max_diagnostics_gap_s:.2f} s (goal < 2.5 s: '
            f'{mark["max_diagnostics_gap_s"]})',
            f'  replay exit after SIGINT {self.replay_exit_s:.2f} s (goal < 2 s: {mark["replay_exit_s"]}); '
            f'node exit code {self.node_exit}',
            f'  replay said: {self.replay_line}',
        ])


def lost_changes(sequence: list[int]) -> tuple[int, int]:
    """(distinct numbers seen, numbers skipped) of a stream of ``verdict_seq`` values in arrival order."""
    seen = sorted(set(sequence))
    if not seen:
        return 0, 0
    return len(seen), (seen[-1] - seen[0] + 1) - len(seen)


def _pin(cpu: int) -> list[str]:
    return ['taskset', '-c', str(cpu)] if len(os.sched_getaffinity(0)) > 1 else []


def soak(minutes: float, burst_every_s: float, seed: int = 0) -> SoakResult:
    """Run the soak for ``minutes`` of wall time (see the module doc)."""
    import rclpy
    from rclpy.parameter import Parameter

    from rudder_fd.bench.hostile import Flood

    bag = ensure_bag(BAG, BAG_ARGS)
    LOGS.mkdir(parents=True, exist_ok=True)
    domain = random.SystemRandom().randint(1, 100)
    env = ros_environment(domain)
    cpus = sorted(os.sched_getaffinity(0))
    node = Child('monitor node', [*_pin(cpus[0]), *_cli('monitor', '--use-sim-time')], env, LOGS / 'monitor.log')
    listener = replay = None
    result = SoakResult(minutes=minutes)
    try:
        listener = Listener(domain)
        driver = rclpy.create_node('soak_hostile_driver', context=listener.context,
                                   parameter_overrides=[Parameter('use_sim_time', value=True)])
        listener.executor.add_node(driver)
        listener.spin_until(lambda: bool(listener.diagnostics), 60, "the node's first /diagnostics", [node])
        replay = Child('replay', [*_pin(cpus[-1]), *_cli('replay', str(bag), '--rate', str(RATE), '--loop',
                                                          '--stats', str(LOGS / 'replay_stats.json'))],
                       env, LOGS / 'replay.log')
        start = time.monotonic()
        end = start + minutes * 60.0
        next_rss = start
        next_burst = start + min(burst_every_s, 60.0)
        k = 0
        while time.monotonic() < end:
            now = time.monotonic()
            if now >= next_rss:
                result.rss.append((now - start, rss_mb(node.pid)))
                next_rss += RSS_PERIOD_S
            if now >= next_burst and now + BURST_S < end:
                topic, msg_type = BURST_INPUTS[k % len(BURST_INPUTS)]
                flood = Flood(driver, topic, msg_type, BURST_HZ, seed=seed + k)
                flood.run(BURST_S, spin=lambda timeout: listener.executor.spin_once(timeout_sec=timeout))
                driver.destroy_publisher(flood.pub)
                result.bursts.append(topic)
                result.hostile_sent += flood.sent
                k += 1
                next_burst += burst_every_s
            for child in (node, replay):
                if not child.running():
                    raise child.died()
            listener.executor.spin_once(timeout_sec=0.05)
        t0 = time.monotonic()
        replay.stop(timeout_s=30.0)
        result.replay_exit_s = time.monotonic() - t0
        result.replay_line = replay.tail(1)
        listener.spin_for(3.0, [node])
        wall = time.monotonic() - start
        result.data_hours = wall * RATE / 3600.0
        try:
            stats = json.loads((LOGS / 'replay_stats.json').read_text(encoding='utf-8'))
            result.loops = int(stats.get('loops', 0))
        except (OSError, ValueError):
            pass
        late = [(t, mb) for t, mb in result.rss if t >= WARM_UP_S]
        if len(late) >= 3:
            result.rss_mb_per_data_hour = slope_per_hour([t for t, _ in late], [mb for _, mb in late]) / RATE
        arrivals = [t for t, _ in listener.diagnostics if t >= start]
        result.max_diagnostics_gap_s = max((b - a for a, b in zip(arrivals, arrivals[1:])), default=float('nan'))
        seq = [int(v['verdict_seq']) for _, v in listener.reports if 'verdict_seq' in v]
        result.changes_seen, result.lost_changes = lost_changes(seq)
        result.final_values = dict(listener.diagnostics[-1][1]) if listener.diagnostics else {}
        result.node_exit = node.stop()
    finally:
        if replay is not None:
            replay.close()
        node.close()
        if listener is not None:
            listener.close()
    return result


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog='python -m rudder_fd.bench.soak', description=__doc__.split('\n\n')[0])
    parser.add_argument('--minutes', type=float, default=25.0, help='wall time (default: %(default)s)')
    parser.add_argument('--burst-every', type=float, default=180.0, metavar='S',
                        help='a hostile burst every S s of wall time (default: %(default)s)')
    parser.add_argument('--json', type=Path, default=CACHE / 'soak.json', help='where to write the results')
    args = parser.parse_args(argv)
    try:
        result = soak(args.minutes, args.burst_every)
    except BenchError as exc:
        print(f'ERROR: {exc}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    print(result.summary())
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps({**asdict(result), 'passed': result.passed()}, indent=2) + '\n', encoding='utf-8')
    return 0


if __name__ == '__main__':
    sys.exit(main())
