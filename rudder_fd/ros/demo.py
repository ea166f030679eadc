"""The DDS half of ``make demo``: monitor, replay and echo as three processes, then a summary.

    python -m rudder_fd.ros.demo BAG [--rate 20] [--out DIR]

Starts ``rudder-fd monitor --use-sim-time`` (its log in DIR/monitor.log) and
``rudder-fd echo`` (its lines on this terminal, and DIR/verdicts.jsonl), plays BAG with
``rudder-fd replay --rate R``, waits for the monitor to report every input silent, stops
the two, and prints what was found against the bag's truth.json: fault, fin, direction,
level, recovery action and the delay after the onset. The processes talk over DDS on a
random ROS_DOMAIN_ID limited to this machine, unless ROS_DOMAIN_ID is already set.
"""
from __future__ import annotations

import argparse
import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from rudder_fd.bag.reader import open_bag
from rudder_fd.errors import RudderFdError
from rudder_fd.chain.synchronizer import INPUTS

ALL_SILENT = ','.join(INPUTS)


def _cli(*args: str) -> list[str]:
    return [sys.executable, '-m', 'rudder_fd', *args]


def _stop(proc: subprocess.Popen, timeout_s: float = 15.0) -> int:
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    return proc.returncode


def _verdicts(path: Path) -> list[dict[str, Any]]:
    if not path.is_file():
        return []
    return [json.loads(line) for line in path.read_text(encoding='utf-8').splitlines() if line.strip()]


def summarize(verdicts: list[dict[str, Any]], truth: dict[str, Any] | None, origin_s: float) -> list[str]:
    """Lines of the final summary: what was injected, what was found, how long after the onset."""
    faults = (truth or {}).get('faults') or []
    lines = ['', 'summary']
    for f in faults:
        size = f' {f["offset_deg"]:+.0f} deg' if f.get('offset_deg') is not None else ''
        lines.append(f'  injected: {f["fin"]} {f["type"]}{size} at {f["onset_s"]:.1f} s')
    if not faults:
        lines.append('  injected: nothing (a healthy mission)')
    found = []
    for v in verdicts:
        if v.get('fault_type') and v.get('stale_inputs') != ALL_SILENT:
            key = (v['fault_type'], v['fin'], v['direction'], v['detect_stamp'])
            if key not in [k for k, _ in found]:
                found.append((key, v))
    if not found:
        lines.append('  found:    no fault')
    for (kind, fin, direction, stamp), v in found:
        t = float(stamp) - origin_s
        onsets = [f['onset_s'] for f in faults if f['onset_s'] <= t + 1.0]
        delay = f': {t - max(onsets):.1f} s after the onset' if onsets else ''
        direction_text = f', direction {direction}' if direction else ''
        offset = f', offset about {float(v["offset_deg"]):+.0f} deg' if v.get('offset_deg') else ''
        lines.append(f'  found:    {kind} on the {fin} fin{direction_text}{offset}, level {v["fault_level"]}, '
                     f'at {t:.1f} s{delay}')
        lines.append(f'  action:   {v["action"]}')
    return lines


def run(bag: Path, rate: float, out: Path) -> int:
    """Run the three processes over ``bag``; return 0 if all of them ended cleanly."""
    out.mkdir(parents=True, exist_ok=True)
    with open_bag(bag) as b:
        origin_s = b.time_origin_ns / 1e9
        truth = b.truth()
        inputs = [t for t in b.topics if not t.startswith('/sim/')]
    env = dict(os.environ)
    env.setdefault('ROS_DOMAIN_ID', str(random.SystemRandom().randint(1, 100)))
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    env.setdefault('PYTHONWARNINGS', 'ignore')
    jsonl = out / 'verdicts.jsonl'
    jsonl.unlink(missing_ok=True)
    print(f'demo: monitor, replay and echo over DDS (ROS_DOMAIN_ID={env["ROS_DOMAIN_ID"]}, localhost); '
          f'replaying {bag} at {rate:g}x; monitor log in {out / "monitor.log"}', flush=True)
    procs: list[subprocess.Popen] = []
    try:
        with (out / 'monitor.log').open('w') as log:
            monitor = subprocess.Popen(_cli('monitor', '--use-sim-time', '-p', 'reorder_window_s:=1.0'),
                                       stdout=log, stderr=subprocess.STDOUT, env=env)
        procs.append(monitor)
        echo = subprocess.Popen(_cli('echo', '--json', str(jsonl)), env=env, stderr=subprocess.DEVNULL)
        procs.append(echo)
        replay = subprocess.run(_cli('replay', str(bag), '--rate', str(rate), '--wait-for-subscribers', '120',
                                     '--topics', *inputs), env=env, check=False)
        if replay.returncode != 0:
            print('ERROR: the replay failed', file=sys.stderr)
            return 1
        deadline = time.monotonic() + 30.0
        seen = len(_verdicts(jsonl))
        while time.monotonic() < deadline and monitor.poll() is None:
            if any(v.get('stale_inputs') == ALL_SILENT for v in _verdicts(jsonl)[seen:]):
                break
            time.sleep(0.2)     # polling another process's file; nothing to spin here
        codes = [_stop(monitor), _stop(echo)]
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
                p.wait()
    for line in summarize(_verdicts(jsonl), truth, origin_s):
        print(line)
    if any(c != 0 for c in codes):
        print(f'ERROR: monitor / echo exited with {codes}; see {out / "monitor.log"}', file=sys.stderr)
        return 1
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog='python -m rudder_fd.ros.demo', description=__doc__.split('\n\n')[0])
    parser.add_argument('bag', type=Path, help='rosbag2 bag (e.g. from rudder-fd simulate)')
    parser.add_argument('--rate', type=float, default=20.0, help='replay speed (default: %(default)s)')
    parser.add_argument('--out', type=Path, default=Path('build/demo/dds'), help='logs and verdicts.jsonl')
    args = parser.parse_args(argv)
    try:
        return run(args.bag, args.rate, args.out)
    except RudderFdError as exc:
        print(f'ERROR: {exc}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == '__main__':
    sys.exit(main())
