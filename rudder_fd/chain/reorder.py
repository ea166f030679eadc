"""Put samples of several live topics back into stamp order before the synchronizer.

A bag is read in log-time order, so offline analysis sees the five inputs interleaved by
their stamps. Live topics (or a bag replayed faster than real time) arrive through
separate DDS readers, and a busy machine can deliver one topic some tens of milliseconds
after the others; at 20x real time that is a second of sample time, enough for the
synchronizer to call the late input stale. :class:`ReorderBuffer` holds each sample until
every active input has delivered a sample at least as new, or until it is ``window_s``
older than the newest stamp seen, then releases it in stamp order. With ``window_s = 0``
every sample passes straight through (the node's default: least latency).

An input is active while its newest stamp is within ``window_s`` of the newest stamp of
any input, so a silent input holds nothing back for longer than the window. A sample more
than ``jump_back_s`` older than the previous one of its own input is a clock jump (a looped
bag): everything held is released first, then the new series starts.
"""
from __future__ import annotations

import heapq
import math
from itertools import count
from typing import Any


class ReorderBuffer:
    """Stamp-order release of samples from several inputs.

    Parameters
    ----------
    window_s : longest time (s, sample time) a sample is held waiting for slower inputs;
        0 disables the buffer
    jump_back_s : a sample older than its own input's previous one by more than this (s)
        is a clock jump
    """

    def __init__(self, window_s: float, jump_back_s: float = 1.0) -> None:
        if not (math.isfinite(window_s) and window_s >= 0):
            raise ValueError(f'window_s must be a finite number >= 0, got {window_s!r}')
        if not (math.isfinite(jump_back_s) and jump_back_s > 0):
            raise ValueError(f'jump_back_s must be a finite number > 0, got {jump_back_s!r}')
        self.window_s = float(window_s)
        self.jump_back_s = float(jump_back_s)
        self._heap: list[tuple[float, int, Any]] = []
        self._newest: dict[type, float] = {}
        self._seq = count()

    def __len__(self) -> int:
        return len(self._heap)

    def push(self, sample: Any) -> list[Any]:
        """Take one sample; return the samples now due, oldest first."""
        t = sample.t
        if self.window_s == 0.0 or not math.isfinite(t):
            return [sample]                   # nothing to wait for / the synchronizer counts it
        kind = type(sample)
        out: list[Any] = []
        prev = self._newest.get(kind)
        if prev is not None and t < prev - self.jump_back_s:
            out = self.flush()
        self._newest[kind] = t if prev is None or out else max(prev, t)
        heapq.heappush(self._heap, (t, next(self._seq), sample))
        newest = max(self._newest.values())
        bound = min(v for v in self._newest.values() if v >= newest - self.window_s)
        heap = self._heap
        while heap and heap[0][0] <= bound:
            out.append(heapq.heappop(heap)[2])
        return out

    def flush(self) -> list[Any]:
        """Release everything held, in stamp order, and forget the inputs' stamps."""
        out = [item[2] for item in sorted(self._heap)]
        self._heap.clear()
        self._newest.clear()
        return out
