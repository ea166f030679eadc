"""Speed of the monitor node over real DDS: replay rate, latency, CPU and memory (issue 4).

Usage (from the repository root)::

    python -m rudder_fd.bench.node_speed                  # the full run, about 35 min
    python -m rudder_fd.bench.node_speed --quick          # about 6 min
    python -m rudder_fd.bench.node_speed --rss-minutes 60 --json build/bench/node_speed_60.json

The bag is a 1 h healthy survey, ``rudder-fd simulate --duration 3600 --seed 1 --out
build/bench/h1`` (made in about 10 s when missing, then kept). Every case starts a fresh node,
``python -m rudder_fd monitor --use-sim-time`` with default parameters, plays the bag into it
with ``rudder-fd replay`` (without the truth topics ``/sim/ground_truth`` and
``/sim/rudder/angle``), and listens to it from this process (rclpy, EventsExecutor). All
three processes run on a random ``ROS_DOMAIN_ID`` with localhost discovery. The node is
stopped with SIGINT and must exit 0.

1. Highest replay rate with no dropped input and no late tick: 600 s of the bag at 10, 20,
   40, 80 and 160x (``--quick``: 10, 20, 40), stopping at the first rate that fails. After
   the replay the benchmark waits until the node is idle (its watchdog reports every input
   STALE) and reads its last ``/diagnostics``. Dropped input = per input, messages the replay
   published minus those the node's subscription got (``<input>.received``), plus those the
   adapters refused (``<input>.dropped``). Lag of a tick = the newest ``/clock`` time this
   process had received when the tick's ``~/residual`` arrived minus the tick's stamp, in bag
   seconds; a tick is late when its lag exceeds 1.0 s of bag time. This process may match
   the replay's /clock only some seconds after the replay began (DDS discovery); a case whose
   first ticks came before any /clock has them unmeasured and is run again (up to 3 times).
2. Latency from an input's subscription callback to the end of its ``/rudder_fault``
   publications, as the node itself measures it (``latency_ms_*`` of ``/diagnostics``), at 1x
   (from case 3) and at 20x (from case 1). It leaves out the time a message waits in the
   node's DDS queue; a node that falls behind shows up as lag in case 1 instead.
3. CPU share of one core at 1x: the node's utime + stime (``/proc/<pid>/stat``) over a 120 s
   (``--quick``: 60 s) replay, divided by the wall time from the first ``/clock`` message to
   the end of the replay (the node's start-up is not counted).
4. Resident memory at 20x: the whole bag with ``--loop`` for ``--rss-minutes`` of wall time
   (default 30, ``--quick`` 3), ``VmRSS`` of ``/proc/<pid>/status`` every 10 s. Flat means
   ``|slope| < 5 MB/h`` (least squares over the samples after the first minute) and
   ``end - (value at 1 min) < 10 MB``.

Prints a table per case and a summary block for the README, and writes everything as JSON
(``--json``, default ``build/bench/node_speed.json``). The logs of the node and replay
processes and the replay statistics go to ``build/bench/node_speed_logs/``. Exit code 0 when
every measurement was taken (goals that are missed are shown, not an error), 2 with one
``ERROR: ...`` line when the benchmark could not run, 130 when interrupted.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import random
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any, Final

import numpy as np

from rudder_fd.errors import RudderFdError
from rudder_fd.params import NODE_NAME, defaults
from rudder_fd.chain.synchronizer import INPUTS

CACHE: Final[Path] = Path('build/bench')
BAG: Final[Path] = CACHE / 'h1'
BAG_ARGS: Final[tuple[str, ...]] = ('--duration', '3600', '--seed', '1')
LOGS: Final[Path] = CACHE / 'node_speed_logs'
TRUTH_TOPICS: Final[tuple[str, ...]] = ('/sim/ground_truth', '/sim/rudder/angle')
RATES: Final[tuple[float, ...]] = (10.0, 20.0, 40.0, 80.0, 160.0)
QUICK_RATES: Final[tuple[float, ...]] = (10.0, 20.0, 40.0)
SEGMENT_S: Final[float] = 600.0           # bag s played per rate
LATE_S: Final[float] = 1.0                # a tick is late past this lag (bag s)
TICK_HZ: Final[float] = 10.0              # monitor ticks per bag second
LATENCY_RATE: Final[float] = 20.0         # second latency case (x real time)
RSS_RATE: Final[float] = 20.0
RSS_PERIOD_S: Final[float] = 10.0         # wall s between RSS samples
RSS_SETTLE_S: Final[float] = 60.0         # samples before this (wall s) are not fitted
FLAT_SLOPE_MB_H: Final[float] = 5.0
FLAT_GROWTH_MB: Final[float] = 10.0
GOAL_RATE: Final[float] = 20.0
GOAL_P99_MS: Final[float] = 5.0
GOAL_CPU: Final[float] = 0.10             # share of one core
ALL_SILENT: Final[str] = ','.join(INPUTS)
RESIDUAL_TOPIC: Final[str] = f'/{NODE_NAME}/residual'
NODE_READY_S: Final[float] = 120.0        # node start-up (torch, model) on a busy machine
IDLE_S: Final[float] = 60.0               # replay end -> the watchdog's all-STALE
STOP_S: Final[float] = 30.0               # SIGINT -> exit


class BenchError(RudderFdError):
    """The benchmark could not run (a process failed, a wait timed out); the message says which."""


# --- plain helpers (no ROS) ------------------------------------------------------------------

def input_topics() -> dict[str, str]:
    """Input kind -> topic of the node's default parameters."""
    values = defaults()
    return {kind: values[f'{kind}_topic'] for kind in INPUTS}


def ros_environment(domain_id: int, base: Mapping[str, str] | None = None) -> dict[str, str]:
    """Environment of every DDS process of the benchmark: private domain, localhost only."""
    if not 1 <= domain_id <= 100:
        raise ValueError(f'domain id must be in 1..100, got {domain_id}')
    env = dict(os.environ if base is None else base)
    env.update(ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               ROS_PYTHON_CHECK_FIELDS='1', AMENT_PREFIX_PATH=sys.prefix, PYTHONWARNINGS='ignore')
    return env


def cdr_stamp_ns(raw: bytes) -> int:
    """The first ``builtin_interfaces/Time`` of a serialized message (ns).

    That is ``clock`` of a ``rosgraph_msgs/msg/Clock`` and ``header.stamp`` of any stamped
    message: after the 4-byte CDR encapsulation header, int32 sec and uint32 nanosec.
    """
    if len(raw) < 12:
        raise ValueError(f'a serialized stamp needs 12 bytes, got {len(raw)}')
    order = 'little' if raw[1] & 1 else 'big'
    sec = int.from_bytes(raw[4:8], order, signed=True)
    nanosec = int.from_bytes(raw[8:12], order)
    return sec * 1_000_000_000 + nanosec


def parse_cpu_s(stat: str, ticks_per_s: float) -> float:
    """utime + stime (s) from the text of ``/proc/<pid>/stat`` (fields 14 and 15)."""
    fields = stat[stat.rindex(')') + 2:].split()
    return (int(fields[11]) + int(fields[12])) / ticks_per_s


def parse_rss_mb(status: str) -> float:
    """``VmRSS`` (MB, 10^6 bytes) from the text of ``/proc/<pid>/status``."""
    for line in status.splitlines():
        if line.startswith('VmRSS:'):
            return int(line.split()[1]) * 1024 / 1e6
    raise ValueError('no VmRSS line (the process is a zombie?)')


def cpu_s(pid: int) -> float:
    """CPU time (user + system, s) of process ``pid`` so far."""
    return parse_cpu_s(Path(f'/proc/{pid}/stat').read_text(), os.sysconf('SC_CLK_TCK'))


def rss_mb(pid: int) -> float:
    """Resident memory of process ``pid`` (MB)."""
    return parse_rss_mb(Path(f'/proc/{pid}/status').read_text())


@dataclass(frozen=True, slots=True)
class LagStats:
    """Lags of the monitor ticks behind /clock (bag s).

    ticks : residual messages with a lag (a /clock had been received before them)
    late : ticks whose lag exceeds ``limit_s``
    p99_s, max_s : 99th percentile and largest lag (nan without ticks)
    limit_s : the lateness limit (bag s)
    late_at_s : bag time of the first late ticks (at most :data:`LATE_SHOWN`), s after the first tick
    """

    ticks: int
    late: int
    p99_s: float
    max_s: float
    limit_s: float
    late_at_s: tuple[float, ...] = ()


LATE_SHOWN: Final[int] = 20


def lag_stats(lags_s: Sequence[float], limit_s: float = LATE_S, ticks_s: Sequence[float] = ()) -> LagStats:
    """Summary of tick lags ``lags_s`` (bag s); ``ticks_s`` are the ticks' stamps (s), to say where."""
    if not len(lags_s):
        return LagStats(0, 0, math.nan, math.nan, limit_s)
    lag = np.asarray(lags_s, dtype=float)
    late = np.flatnonzero(lag > limit_s)
    at: tuple[float, ...] = ()
    if len(ticks_s) == lag.size and late.size:
        t = np.asarray(ticks_s, dtype=float)
        at = tuple(round(float(x), 2) for x in t[late[:LATE_SHOWN]] - t[0])
    return LagStats(int(lag.size), int(late.size), float(np.percentile(lag, 99)), float(lag.max()), limit_s, at)


def diag_int(values: Mapping[str, str], key: str) -> int:
    """An integer value of the node's /diagnostics (0 when absent)."""
    text = values.get(key, '')
    return int(float(text)) if text else 0


def diag_float(values: Mapping[str, str], key: str) -> float:
    """A float value of the node's /diagnostics (nan when absent)."""
    text = values.get(key, '')
    return float(text) if text else math.nan


@dataclass(frozen=True, slots=True)
class InputCount:
    """One input over a replay: published, received by the node's subscription, refused by its adapter."""

    published: int
    received: int
    refused: int

    @property
    def lost(self) -> int:
        """Published but never handed to the node's callback (DDS queue overflow, not delivered)."""
        return self.published - self.received

    @property
    def dropped(self) -> int:
        """Inputs the monitor did not get: lost plus refused."""
        return self.lost + self.refused


def input_counts(published: Mapping[str, int], values: Mapping[str, str],
                 topics: Mapping[str, str]) -> dict[str, InputCount]:
    """Per input kind, the replay's published count (by topic) against the node's counters."""
    return {kind: InputCount(int(published.get(topic, 0)), diag_int(values, f'{kind}.received'),
                             diag_int(values, f'{kind}.dropped'))
            for kind, topic in topics.items()}


@dataclass(frozen=True, slots=True)
class Latency:
    """The node's own latency figures (ms): input callback -> end of its /rudder_fault publications."""

    p50_ms: float
    p99_ms: float
    max_ms: float
    samples: int


def latency_of(values: Mapping[str, str]) -> Latency:
    """The ``latency_ms_*`` values of the node's /diagnostics."""
    return Latency(diag_float(values, 'latency_ms_p50'), diag_float(values, 'latency_ms_p99'),
                   diag_float(values, 'latency_ms_max'), diag_int(values, 'latency_samples'))


def slope_per_hour(t_s: Sequence[float], y: Sequence[float]) -> float:
    """Slope of the least-squares line through ``(t_s, y)``, per hour (nan with < 2 points)."""
    t = np.asarray(t_s, dtype=float)
    if t.size < 2 or np.ptp(t) == 0:
        return math.nan
    return float(np.polyfit(t / 3600.0, np.asarray(y, dtype=float), 1)[0])


@dataclass(frozen=True, slots=True)
class RateRun:
    """One replay into a fresh node.

    rate : requested rate (x real time); achieved : bag s played per wall s
    bag_s, wall_s : bag time played and the replay's own wall time (s)
    inputs : per input kind
    residuals : ~/residual messages received; expected_ticks : 10 per bag second
    node_ticks : the node's ``ticks`` counter (it publishes no residual on a STALE tick, e.g.
        in a DVL dropout, nor while its windows fill, so ``residuals`` is a little smaller)
    no_clock : residuals that came before any /clock (no lag)
    lag : lags of the ticks behind /clock
    latency : the node's latency figures
    cpu_s, cpu_wall_s : node CPU time over the wall time from the first /clock to the replay's end
    attempts : runs made to get one whose every tick had a /clock before it
    """

    rate: float
    achieved: float
    bag_s: float
    wall_s: float
    inputs: dict[str, InputCount]
    residuals: int
    expected_ticks: int
    node_ticks: int
    no_clock: int
    lag: LagStats
    latency: Latency
    cpu_s: float
    cpu_wall_s: float
    attempts: int = 1

    @property
    def dropped(self) -> int:
        return sum(c.dropped for c in self.inputs.values())

    @property
    def passed(self) -> bool:
        """No input dropped and no late tick."""
        return self.dropped == 0 and self.lag.late == 0 and self.lag.ticks > 0

    @property
    def cpu_share(self) -> float:
        return self.cpu_s / self.cpu_wall_s if self.cpu_wall_s > 0 else math.nan

    def failure(self) -> str:
        """Why the rate failed, e.g. ``312 ahrs, 4 current messages dropped; 35 late ticks``."""
        parts = []
        drops = [f'{c.dropped} {kind}' for kind, c in self.inputs.items() if c.dropped]
        if drops:
            single = len(drops) == 1 and self.dropped == 1
            parts.append(', '.join(drops) + (' message dropped' if single else ' messages dropped'))
        if self.lag.late:
            parts.append(f'{self.lag.late} late ticks (max lag {self.lag.max_s:.2f} s)')
        if not self.lag.ticks:
            parts.append('no tick measured')
        return '; '.join(parts) or 'passed'


@dataclass(frozen=True, slots=True)
class RssRun:
    """The long run at 20x: RSS samples and the node's counters at the end.

    samples : (wall s since the replay's first /clock, RSS MB)
    """

    minutes: float
    rate: float
    samples: tuple[tuple[float, float], ...]
    loops: int
    bag_s: float
    resets: int
    inputs: dict[str, InputCount]
    node_ticks: int
    latency: Latency

    def at(self, t_s: float) -> float:
        """The first sample at or after ``t_s`` (the last one if none)."""
        return next((mb for t, mb in self.samples if t >= t_s), self.samples[-1][1])

    @property
    def start_mb(self) -> float:
        return self.at(RSS_SETTLE_S)

    @property
    def end_mb(self) -> float:
        return self.samples[-1][1]

    @property
    def max_mb(self) -> float:
        return max(mb for _, mb in self.samples)

    @property
    def slope_mb_h(self) -> float:
        kept = [(t, mb) for t, mb in self.samples if t >= RSS_SETTLE_S]
        return slope_per_hour([t for t, _ in kept], [mb for _, mb in kept])

    @property
    def flat(self) -> bool:
        return (abs(self.slope_mb_h) < FLAT_SLOPE_MB_H
                and self.end_mb - self.start_mb < FLAT_GROWTH_MB)


def max_passing_rate(runs: Sequence[RateRun]) -> tuple[RateRun | None, RateRun | None]:
    """The highest run that passed with every slower one passing too, and the first failure."""
    best = None
    for run in runs:
        if not run.passed:
            return best, run
        best = run
    return best, None


def _close(replay: Any, node: Any, listener: Any) -> None:
    """Stop a case's processes (whichever were started) and the /clock subscription."""
    if replay is not None:
        replay.close()
    if node is not None:
        node.close()
    listener.listen_clock(False)


def _x(rate: float) -> str:
    return f'{rate:g}x'


def _rate_note(run: RateRun) -> str:
    return '' if run.achieved >= 0.9 * run.rate else f', the replay reached only {run.achieved:.0f}x'


def _latency_text(lat: Latency) -> str:
    return f'p50 {lat.p50_ms:.2g} ms p99 {lat.p99_ms:.2g} ms max {lat.max_ms:.2g} ms'


def summary_text(*, vehicle: str, cores: int, runs: Sequence[RateRun], latency_1x: Latency,
                 latency_fast: Latency, fast_rate: float, cpu: RateRun, rss: RssRun,
                 retried: Sequence[RateRun] = ()) -> str:
    """The summary block the README quotes; ``retried``: failed first attempts, each run once more."""
    best, failed = max_passing_rate(runs)
    if best is None:
        rate = 'none'
    else:
        rate = _x(best.rate) + _rate_note(best)
    if failed is not None:
        rate += f' ({_x(failed.rate)}: {failed.failure()}{_rate_note(failed)})'
    elif best is not None:
        rate += ' (the highest rate tried)'
    for first in retried:
        rate += f'; {_x(first.rate)} passed only on its second run (first: {first.failure()})' \
            if any(r.rate == first.rate and r.passed for r in runs) else ''
    data_h = rss.bag_s / 3600.0
    lines = [
        f'node benchmark ({vehicle}, 1 h healthy survey bag, {cores} cores):',
        f'  max replay rate without dropped input or late tick (lag > {LATE_S:g} s of bag time): {rate}',
        f'  latency input -> /rudder_fault, in the node: 1x {_latency_text(latency_1x)}; '
        f'{_x(fast_rate)} {_latency_text(latency_fast)}',
        f'  CPU at 1x: {100 * cpu.cpu_share:.1f} % of one core',
        f'  RSS over {rss.minutes:g} min at {_x(rss.rate)} ({data_h:.1f} h of data, {rss.loops} loops): '
        f'{rss.start_mb:.0f} -> {rss.end_mb:.0f} MB, max {rss.max_mb:.0f} MB, '
        f'slope {rss.slope_mb_h:+.1f} MB/h: {"flat" if rss.flat else "NOT flat"}',
    ]
    return '\n'.join(lines)


def to_json(obj: Any) -> Any:
    """Records as JSON-ready values (dataclasses with their properties, nan as None)."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        out = {f.name: to_json(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
        for name in dir(type(obj)):
            if isinstance(getattr(type(obj), name, None), property):
                out[name] = to_json(getattr(obj, name))
        return out
    if isinstance(obj, Mapping):
        return {str(k): to_json(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_json(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


# --- processes --------------------------------------------------------------------------------

def _cli(*args: str) -> list[str]:
    return [sys.executable, '-m', 'rudder_fd', *args]


def _sigint_default() -> None:
    """In the child before exec: SIGINT back to its default. A benchmark started in the background
    (``nohup ... &``) inherits SIGINT ignored, and so would its children: then the SIGINT that
    stops them does nothing (the "did not exit within 30 s of SIGINT" of earlier runs)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


class Child:
    """A subprocess with its output in a log file; :meth:`close` never leaves it running."""

    def __init__(self, name: str, args: Sequence[str], env: Mapping[str, str], log: Path) -> None:
        self.name = name
        self.log = log
        self._sink: IO[str] = log.open('w', encoding='utf-8')
        try:
            self.proc = subprocess.Popen(list(args), env=dict(env), stdout=self._sink, stderr=subprocess.STDOUT,
                                         stdin=subprocess.DEVNULL, preexec_fn=_sigint_default)
        except OSError as exc:
            self._sink.close()
            raise BenchError(f'cannot start the {name}: {exc}') from None

    @property
    def pid(self) -> int:
        return self.proc.pid

    def running(self) -> bool:
        return self.proc.poll() is None

    def tail(self, lines: int = 8) -> str:
        """The last lines of the log, on one line."""
        self._sink.flush()
        try:
            text = self.log.read_text(encoding='utf-8', errors='replace').strip().splitlines()
        except OSError:
            return ''
        return ' | '.join(text[-lines:])

    def died(self) -> BenchError:
        return BenchError(f'the {self.name} exited with {self.proc.returncode}: {self.tail()} (log {self.log})')

    def stop(self, timeout_s: float = STOP_S) -> int:
        """SIGINT, wait; the exit code. BenchError if it does not exit in time (then it is killed)."""
        if self.running():
            self.proc.send_signal(signal.SIGINT)
        try:
            return self.proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            self.close()
            raise BenchError(f'the {self.name} did not exit within {timeout_s:g} s of SIGINT '
                             f'(killed; log {self.log})') from None

    def close(self) -> None:
        """Make sure the process is gone: SIGINT, then SIGKILL after 10 s."""
        try:
            if self.running():
                self.proc.send_signal(signal.SIGINT)
                try:
                    self.proc.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    self.proc.kill()
                    self.proc.wait()
        finally:
            self._sink.close()


def ensure_bag(path: Path = BAG, args: Sequence[str] = BAG_ARGS) -> Path:
    """The bench bag (default the 1 h healthy one, ``args`` of ``rudder-fd simulate``), simulated
    into ``path`` when it is not there yet."""
    if (path / 'metadata.yaml').is_file():
        return path
    if path.exists():
        shutil.rmtree(path)        # an interrupted simulation: our own cache
    path.parent.mkdir(parents=True, exist_ok=True)
    print(f'simulating {" ".join(args)} into {path} ...', flush=True)
    done = subprocess.run(_cli('simulate', *args, '--out', str(path)), capture_output=True, text=True,
                          check=False)
    if done.returncode != 0 or not (path / 'metadata.yaml').is_file():
        shutil.rmtree(path, ignore_errors=True)
        last = (done.stderr or done.stdout).strip().splitlines()
        raise BenchError(f'rudder-fd simulate failed ({done.returncode}): {last[-1] if last else "no output"}')
    return path


def bag_vehicle(path: Path) -> str:
    """Vehicle name of a simulated bag (truth.json), or ``unknown vehicle``."""
    try:
        return str(json.loads((path / 'truth.json').read_text(encoding='utf-8')).get('vehicle', 'unknown vehicle'))
    except (OSError, ValueError):
        return 'unknown vehicle'


# --- the listener (ROS) ---------------------------------------------------------------------

class Listener:
    """This process on DDS: /rudder_fault, /diagnostics, and while timing ticks /clock and ~/residual."""

    def __init__(self, domain_id: int) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.context import Context
        from rclpy.experimental import EventsExecutor
        from rclpy.signals import SignalHandlerOptions

        from rudder_fd.ros.monitor_node import FAULT_QOS
        from rudder_fd.ros.status import DIAGNOSTIC_TASK, read_fault_array

        self._rclpy = rclpy
        self._read_fault_array = read_fault_array
        self._status_name = f'{NODE_NAME}: {DIAGNOSTIC_TASK}'      # the node's status in /diagnostics
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node('rudder_fd_node_bench', context=self.context)
        self.executor = EventsExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.reports: list[tuple[float, dict[str, str]]] = []        # (monotonic s, values)
        self.diagnostics: list[tuple[float, dict[str, str]]] = []
        self._clock_sub = self._residual_sub = None
        self.node.create_subscription(DiagnosticArray, '/rudder_fault', self._on_fault, FAULT_QOS)
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics, 10)
        self.reset()

    def reset(self) -> None:
        """Forget what was heard (a new case)."""
        self.reports.clear()
        self.diagnostics.clear()
        self.clock_ns: int | None = None
        self.first_clock: float | None = None      # monotonic s
        self.lags_s: list[float] = []
        self.ticks_s: list[float] = []             # stamps of the ticks in lags_s (s)
        self.residuals = 0
        self.no_clock = 0

    # subscriptions
    def _on_fault(self, msg: Any) -> None:
        report = self._read_fault_array(msg)
        if report is not None:
            self.reports.append((time.monotonic(), report.values))

    def _on_diagnostics(self, msg: Any) -> None:
        for status in msg.status:
            if status.name == self._status_name:
                self.diagnostics.append((time.monotonic(), {kv.key: kv.value for kv in status.values}))

    def _on_clock(self, raw: bytes) -> None:
        self.clock_ns = cdr_stamp_ns(raw)
        if self.first_clock is None:
            self.first_clock = time.monotonic()

    def _on_residual(self, raw: bytes) -> None:
        self.residuals += 1
        if self.clock_ns is None:
            self.no_clock += 1
        else:
            stamp = cdr_stamp_ns(raw)
            self.lags_s.append((self.clock_ns - stamp) * 1e-9)
            self.ticks_s.append(stamp * 1e-9)

    def listen_clock(self, on: bool) -> None:
        """Subscribe to /clock (raw, best effort, depth 1000: in order even if this process stalls), or stop."""
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
        from rosgraph_msgs.msg import Clock

        if on and self._clock_sub is None:
            qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                             reliability=ReliabilityPolicy.BEST_EFFORT)
            self._clock_sub = self.node.create_subscription(Clock, '/clock', self._on_clock, qos, raw=True)
        elif not on and self._clock_sub is not None:
            self.node.destroy_subscription(self._clock_sub)
            self._clock_sub = None

    def listen_residual(self, on: bool) -> None:
        """Subscribe to the node's ~/residual (raw, reliable, depth 1000), or stop."""
        from geometry_msgs.msg import Vector3Stamped
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

        if on and self._residual_sub is None:
            qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE)
            self._residual_sub = self.node.create_subscription(Vector3Stamped, RESIDUAL_TOPIC, self._on_residual,
                                                               qos, raw=True)
        elif not on and self._residual_sub is not None:
            self.node.destroy_subscription(self._residual_sub)
            self._residual_sub = None

    def residual_matched(self) -> bool:
        """The node's ~/residual publisher is matched (True when not listening to it)."""
        return self._residual_sub is None or self._residual_sub.get_publisher_count() > 0

    # waiting
    def spin_until(self, condition: Callable[[], bool], timeout_s: float, what: str,
                   watch: Sequence[Child] = ()) -> None:
        """Spin until ``condition()``; BenchError after ``timeout_s`` or when a watched process exits."""
        deadline = time.monotonic() + timeout_s
        spin_once = self.executor.spin_once
        while not condition():
            for child in watch:
                if not child.running():
                    raise child.died()
            if time.monotonic() > deadline:
                raise BenchError(f'timed out after {timeout_s:g} s waiting for {what}')
            spin_once(timeout_sec=0.05)

    def spin_for(self, seconds: float, watch: Sequence[Child] = ()) -> None:
        """Spin for ``seconds`` of wall time; BenchError when a watched process exits."""
        end = time.monotonic() + seconds
        self.spin_until(lambda: time.monotonic() >= end, seconds + 5.0, 'the end of a pause', watch)

    def idle_values(self, after: float, watch: Sequence[Child]) -> dict[str, str]:
        """The node's /diagnostics once its watchdog reported every input STALE after ``after``."""
        def stale_report() -> float | None:
            return next((t for t, v in self.reports if t > after and v.get('stale_inputs') == ALL_SILENT), None)

        self.spin_until(lambda: stale_report() is not None, IDLE_S,
                        'the node to report every input STALE after the replay', watch)
        since = stale_report()
        self.spin_until(lambda: any(t > since and v.get('stale_inputs') == ALL_SILENT for t, v in self.diagnostics),
                        IDLE_S, 'the /diagnostics after the STALE report', watch)
        return next(v for t, v in reversed(self.diagnostics) if t > since)

    def close(self) -> None:
        try:
            self.executor.shutdown()
            self.node.destroy_node()
        finally:
            self._rclpy.try_shutdown(context=self.context)


# --- the cases ------------------------------------------------------------------------------

@dataclass
class Bench:
    """One benchmark run: the bag, the environment, the listener; it starts and stops the processes."""

    bag: Path
    env: dict[str, str]
    listener: Listener
    topics: dict[str, str] = field(default_factory=input_topics)

    def start(self, name: str, rate: float, *extra: str) -> tuple[Child, Child, Path]:
        """A fresh node with default parameters, then a replay of the bag at ``rate``: (node, replay, stats file).

        The node is ready first (its /diagnostics heard, its ~/residual matched), so the
        replay, which waits for the node's subscriptions, finds it spinning.
        """
        listener = self.listener
        listener.reset()
        node = Child('monitor node', _cli('monitor', '--use-sim-time'), self.env, LOGS / f'{name}_node.log')
        try:
            started = time.monotonic()
            listener.spin_until(lambda: any(t > started for t, _ in listener.diagnostics)
                                and listener.residual_matched(), NODE_READY_S, 'the monitor node to start', [node])
            stats = LOGS / f'{name}_replay_stats.json'
            stats.unlink(missing_ok=True)
            args = _cli('replay', str(self.bag), '--rate', f'{rate:g}', '--wait-for-subscribers', '60',
                        '--stats', str(stats), *extra, '--exclude', *TRUTH_TOPICS)
            replay = Child('replay', args, self.env, LOGS / f'{name}_replay.log')
        except BaseException:
            node.close()
            raise
        return node, replay, stats

    @staticmethod
    def stop_node(node: Child) -> None:
        code = node.stop()
        if code != 0:
            raise node.died()

    @staticmethod
    def read_stats(replay: Child, stats: Path, ok: tuple[int, ...] = (0,)) -> dict[str, Any]:
        if replay.proc.returncode not in ok:
            raise replay.died()
        try:
            return json.loads(stats.read_text(encoding='utf-8'))
        except (OSError, ValueError) as exc:
            raise BenchError(f'cannot read the replay statistics {stats}: {exc}') from None

    def rate_run(self, name: str, rate: float, duration_s: float, start_s: float = 0.0) -> RateRun:
        """Play ``duration_s`` of the bag at ``rate`` into a fresh node; counts, lags, latency, CPU."""
        listener = self.listener
        listener.listen_clock(True)
        listener.listen_residual(True)
        node = replay = None
        try:
            node, replay, stats_path = self.start(name, rate, '--start', f'{start_s:g}', '--duration',
                                                  f'{duration_s:g}')
            timeout = duration_s / rate * 3 + 120.0
            listener.spin_until(lambda: listener.first_clock is not None or not replay.running(),
                                NODE_READY_S + 60.0, 'the replay to start playing', [node])
            cpu0, wall0 = cpu_s(node.pid), time.monotonic()
            listener.spin_until(lambda: not replay.running(), timeout, f'the replay at {_x(rate)} to end', [node])
            cpu1, wall1 = cpu_s(node.pid), time.monotonic()
            stats = self.read_stats(replay, stats_path)
            values = listener.idle_values(wall1, [node])
            self.stop_node(node)
        finally:
            _close(replay, node, listener)
            listener.listen_residual(False)
        bag_s, wall_s = float(stats['bag_s']), float(stats['wall_s'])
        return RateRun(rate=rate, achieved=bag_s / wall_s if wall_s > 0 else math.nan, bag_s=bag_s, wall_s=wall_s,
                       inputs=input_counts(stats['topics'], values, self.topics), residuals=listener.residuals,
                       expected_ticks=round(TICK_HZ * bag_s), node_ticks=diag_int(values, 'ticks'),
                       no_clock=listener.no_clock, lag=lag_stats(listener.lags_s, ticks_s=listener.ticks_s),
                       latency=latency_of(values), cpu_s=cpu1 - cpu0, cpu_wall_s=wall1 - wall0)

    def rate_case(self, name: str, rate: float, duration_s: float, attempts: int = 3) -> RateRun:
        """:meth:`rate_run`, again (up to ``attempts`` times) while ticks came before any /clock.

        This process may match the replay's /clock a few seconds after the replay starts (DDS
        discovery); the ticks of that time have no lag, and at 160x that is most of the bag.
        """
        for attempt in range(1, attempts + 1):
            run = dataclasses.replace(self.rate_run(name, rate, duration_s), attempts=attempt)
            if run.no_clock == 0:
                break
            print(f'  ({_x(rate)}: {run.no_clock} ticks arrived before the first /clock; DDS discovery was late'
                  + ('; again)' if attempt < attempts else ')'), flush=True)
        return run

    def rss_run(self, minutes: float, rate: float = RSS_RATE) -> RssRun:
        """Loop the bag at ``rate`` for ``minutes`` of wall time, sampling the node's RSS."""
        listener = self.listener
        listener.listen_clock(True)
        node = replay = None
        samples: list[tuple[float, float]] = []
        try:
            node, replay, stats_path = self.start('rss', rate, '--loop')
            listener.spin_until(lambda: listener.first_clock is not None, NODE_READY_S + 60.0,
                                'the replay to start playing', [node, replay])
            listener.listen_clock(False)          # spare the CPU: only the start was needed
            t0 = listener.first_clock
            end = t0 + minutes * 60.0
            next_t = t0
            while next_t <= end + 1e-6:
                listener.spin_until(lambda: time.monotonic() >= next_t, RSS_PERIOD_S + 30.0, 'the next RSS sample',
                                    [node, replay])
                samples.append((round(time.monotonic() - t0, 2), rss_mb(node.pid)))
                done = len(samples)
                if done % 6 == 1:
                    print(f'    {samples[-1][0]:7.0f} s  RSS {samples[-1][1]:6.1f} MB', flush=True)
                next_t = t0 + done * RSS_PERIOD_S
            replay.stop()
            stopped = time.monotonic()
            stats = self.read_stats(replay, stats_path, ok=(0, 130))
            values = listener.idle_values(stopped, [node])
            self.stop_node(node)
        finally:
            _close(replay, node, listener)
        return RssRun(minutes=minutes, rate=rate, samples=tuple(samples), loops=int(stats['loops']),
                      bag_s=float(stats['bag_s']), resets=diag_int(values, 'resets'),
                      inputs=input_counts(stats['topics'], values, self.topics), node_ticks=diag_int(values, 'ticks'),
                      latency=latency_of(values))


# --- output ---------------------------------------------------------------------------------

def print_rate_header() -> None:
    print(f'{"rate":>6} {"reached":>8} {"dropped input":>28} {"ticks rx/exp":>13} {"late":>5} '
          f'{"lag p99":>8} {"lag max":>8}  {"latency p50/p99/max (ms)":>24}  verdict', flush=True)


def print_rate_row(run: RateRun) -> None:
    drops = ', '.join(f'{kind} {c.dropped}' for kind, c in run.inputs.items() if c.dropped) or 'none'
    lat = run.latency
    print(f'{_x(run.rate):>6} {run.achieved:7.1f}x {drops:>28} {run.residuals:6d}/{run.expected_ticks:<6d} '
          f'{run.lag.late:5d} {run.lag.p99_s:7.3f}s {run.lag.max_s:7.3f}s  '
          f'{lat.p50_ms:7.3f} /{lat.p99_ms:7.3f} /{lat.max_ms:7.2f}  {"pass" if run.passed else "FAIL"}', flush=True)
    notes = []
    if run.lag.late_at_s:
        notes.append('late ticks at ' + ', '.join(f'{t:g}' for t in run.lag.late_at_s[:8])
                     + (' ...' if run.lag.late > 8 else '') + ' s of bag time')
    if run.residuals < 0.99 * run.node_ticks:    # none on STALE ticks (a DVL dropout) and while filling windows
        notes.append(f'this process got only {run.residuals} residuals for {run.node_ticks} node ticks')
    if run.no_clock:
        notes.append(f'{run.no_clock} ticks before the first /clock (no lag)')
    if notes:
        print('        (' + '; '.join(notes) + ')', flush=True)


def _goal(ok: bool) -> str:
    return 'met' if ok else 'MISSED'


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; 0 when done, 2 with an ERROR line, 130 when interrupted."""
    parser = argparse.ArgumentParser(
        description=__doc__.split('\n\n')[0],
        epilog='example: python -m rudder_fd.bench.node_speed --quick   (about 6 min; the full run about 35 min)')
    parser.add_argument('--quick', action='store_true',
                        help='rates 10-40x, 60 s at 1x, RSS for 3 min unless --rss-minutes')
    parser.add_argument('--rss-minutes', type=float, default=None, metavar='M',
                        help='wall minutes of the 20x memory run (default 30, --quick 3)')
    parser.add_argument('--json', type=Path, default=CACHE / 'node_speed.json', metavar='FILE',
                        help='write the results here (default: %(default)s)')
    args = parser.parse_args(argv)
    minutes = args.rss_minutes if args.rss_minutes is not None else (3.0 if args.quick else 30.0)
    if not (math.isfinite(minutes) and minutes >= 1.5):
        parser.error(f'--rss-minutes must be at least 1.5 (samples after the first minute are fitted), got {minutes:g}')
    previous = signal.signal(signal.SIGTERM, signal.default_int_handler)   # SIGTERM unwinds like Ctrl-C
    try:
        return _run(args.quick, minutes, args.json)
    except RudderFdError as exc:
        print(f'ERROR: {exc}', file=sys.stderr, flush=True)
        return 2
    except KeyboardInterrupt:
        print('ERROR: interrupted', file=sys.stderr, flush=True)
        return 130
    finally:
        signal.signal(signal.SIGTERM, previous)


def _run(quick: bool, minutes: float, json_path: Path) -> int:
    rates = QUICK_RATES if quick else RATES
    cpu_s_played = 60.0 if quick else 120.0
    if not json_path.parent.is_dir():
        raise BenchError(f'cannot write {json_path}: {json_path.parent} is not a directory')
    bag = ensure_bag()
    LOGS.mkdir(parents=True, exist_ok=True)
    domain_id = random.SystemRandom().randint(1, 100)
    env = ros_environment(domain_id)
    os.environ.update({k: env[k] for k in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE',
                                           'ROS_PYTHON_CHECK_FIELDS', 'AMENT_PREFIX_PATH')})
    cores = os.cpu_count() or 1
    vehicle = bag_vehicle(bag)
    started = time.monotonic()
    print(f'node benchmark: bag {bag} ({vehicle}), ROS_DOMAIN_ID {domain_id}, {cores} cores, '
          f'load average {os.getloadavg()[0]:.2f}; logs in {LOGS}', flush=True)
    listener = Listener(domain_id)
    try:
        bench = Bench(bag, env, listener)
        print(f'\n1. replay rates ({SEGMENT_S:g} s of the bag each, fresh node, default parameters; a tick is late '
              f'when ~/residual arrives more than {LATE_S:g} s of bag time behind /clock):', flush=True)
        print_rate_header()
        runs: list[RateRun] = []
        retried: list[RateRun] = []      # first attempts that failed: a rate gets one more run
        for rate in rates:
            run = bench.rate_case(f'rate{rate:g}', rate, SEGMENT_S)
            print_rate_row(run)
            if not run.passed:
                retried.append(run)
                print(f'        (once more at {_x(rate)})', flush=True)
                run = bench.rate_case(f'rate{rate:g}_again', rate, SEGMENT_S)
                print_rate_row(run)
            runs.append(run)
            if not run.passed:
                break
        fast = next((r for r in runs if r.rate == LATENCY_RATE), None)
        if fast is None:
            fast = bench.rate_case(f'rate{LATENCY_RATE:g}', LATENCY_RATE, SEGMENT_S)
            print_rate_row(fast)
        best, failed = max_passing_rate(runs)
        print(f'   highest passing rate: {_x(best.rate) if best else "none"}'
              + (f'; {_x(failed.rate)}: {failed.failure()}' if failed else '')
              + f'  (goal >= {_x(GOAL_RATE)}: {_goal(best is not None and best.rate >= GOAL_RATE)})', flush=True)

        print(f'\n3. CPU at 1x ({cpu_s_played:g} s of the bag, fresh node) ...', flush=True)
        cpu = bench.rate_case('cpu1x', 1.0, cpu_s_played, attempts=1)
        print_rate_header()
        print_rate_row(cpu)
        print(f'   node CPU {cpu.cpu_s:.2f} s over {cpu.cpu_wall_s:.1f} s wall: {100 * cpu.cpu_share:.1f} % of one '
              f'core (goal <= {100 * GOAL_CPU:.0f} %: {_goal(cpu.cpu_share <= GOAL_CPU)})', flush=True)

        print('\n2. latency input -> /rudder_fault, measured inside the node (subscription callback to the end of '
              'its /rudder_fault publications, per input that completes a monitor tick):', flush=True)
        for label, run in (('1x', cpu), (_x(fast.rate), fast)):
            print(f'   {label:>4}: {_latency_text(run.latency)} over {run.latency.samples} ticks '
                  f'(goal p99 <= {GOAL_P99_MS:g} ms: {_goal(run.latency.p99_ms <= GOAL_P99_MS)})', flush=True)

        print(f'\n4. RSS at {_x(RSS_RATE)}, the whole bag looped for {minutes:g} min, sampled every '
              f'{RSS_PERIOD_S:g} s ...', flush=True)
        rss = bench.rss_run(minutes)
        print(f'   RSS at 1 min {rss.start_mb:.1f} MB, end {rss.end_mb:.1f} MB, max {rss.max_mb:.1f} MB, '
              f'slope {rss.slope_mb_h:+.2f} MB/h after the first minute; {rss.loops} loops, '
              f'{rss.bag_s / 3600:.1f} h of data, node resets {rss.resets}, dropped input '
              f'{sum(c.dropped for c in rss.inputs.values())}', flush=True)
        print(f'   flat = |slope| < {FLAT_SLOPE_MB_H:g} MB/h and end - (1 min) < {FLAT_GROWTH_MB:g} MB: '
              f'{"flat" if rss.flat else "NOT flat"}', flush=True)
    finally:
        listener.close()

    summary = summary_text(vehicle=vehicle, cores=cores, runs=runs, retried=retried, latency_1x=cpu.latency,
                           latency_fast=fast.latency, fast_rate=fast.rate, cpu=cpu, rss=rss)
    result = {
        'machine': {'cores': cores, 'cpu': _cpu_model(), 'load_average_at_start': os.getloadavg()[0]},
        'bag': str(bag), 'vehicle': vehicle, 'quick': quick, 'segment_s': SEGMENT_S, 'late_s': LATE_S,
        'rates': to_json(runs), 'retried': to_json(retried), 'max_rate': best.rate if best else None, 'latency_fast': to_json(fast),
        'cpu_1x': to_json(cpu), 'rss': to_json(rss),
        'criteria': {'flat_slope_mb_h': FLAT_SLOPE_MB_H, 'flat_growth_mb': FLAT_GROWTH_MB,
                     'goal_rate': GOAL_RATE, 'goal_p99_ms': GOAL_P99_MS, 'goal_cpu_share': GOAL_CPU},
        'wall_s': time.monotonic() - started, 'summary': summary,
    }
    try:
        json_path.write_text(json.dumps(result, indent=2) + '\n', encoding='utf-8')
    except OSError as exc:
        raise BenchError(f'cannot write {json_path}: {exc.strerror or exc}') from None
    print(f'\n{summary}\n\n(results in {json_path}; {(time.monotonic() - started) / 60:.1f} min)', flush=True)
    return 0


def _cpu_model() -> str:
    try:
        for line in Path('/proc/cpuinfo').read_text().splitlines():
            if line.startswith('model name'):
                return line.split(':', 1)[1].strip()
    except OSError:
        pass
    return 'unknown'


if __name__ == '__main__':
    raise SystemExit(main())
