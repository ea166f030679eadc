"""Pieces the DDS test modules share: the CLI as a subprocess, a spinning listener base, the
monitor node as a process that must exit cleanly."""
from __future__ import annotations

import subprocess
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pytest
from rclpy.experimental import EventsExecutor


def cli(*args: str) -> list[str]:
    """``python -m rudder_fd ARGS`` as an argv."""
    return [sys.executable, '-m', 'rudder_fd', *args]


class SpinningNode:
    """An rclpy node on its own EventsExecutor, spun by the test until a condition holds."""

    def __init__(self, node: Any) -> None:
        self.node = node
        self.executor = EventsExecutor()
        self.executor.add_node(node)

    def spin_until(self, condition: Callable[[], Any], timeout_s: float, what: str) -> None:
        deadline = time.monotonic() + timeout_s
        while not condition():
            if time.monotonic() > deadline:
                pytest.fail(f'timed out after {timeout_s} s waiting for {what}')
            self.executor.spin_once(timeout_sec=0.05)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()


@contextmanager
def monitor_process(args: Sequence[str], log: Path, **popen: Any) -> Iterator[subprocess.Popen]:
    """``rudder-fd monitor ARGS`` for the block; stopped with SIGTERM after, which must give exit 0
    and no traceback in its log."""
    with log.open('w') as sink:
        proc = subprocess.Popen(cli('monitor', *args), stdout=sink, stderr=subprocess.STDOUT, **popen)
    try:
        yield proc
    finally:
        proc.terminate()
        try:
            code = proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            code = proc.wait()
        text = log.read_text()
        assert code == 0, f'monitor exited with {code}:\n{text[-3000:]}'
        assert 'Traceback' not in text, text[-3000:]


@contextmanager
def ros_session(make: Callable[[], SpinningNode]) -> Iterator[Any]:
    """rclpy started, ``make()``'s listener for the block; both shut down after."""
    import rclpy

    rclpy.init()
    listener = make()
    try:
        yield listener
    finally:
        listener.close()
        rclpy.try_shutdown()
