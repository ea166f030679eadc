"""Latest-value hold of the five sensor / command inputs onto a fixed monitor rate.

The first stage of the streaming core (DESIGN.md, data flow). Samples from the message
adapters arrive one by one, roughly in time order (a bag) or with small disorder between
topics (live). :class:`Synchronizer` turns them into :class:`Frame` s on the tick instants
``t_k = k / rate_hz``; each frame holds, per input, the latest sample stamped ``<= t_k``
and says which inputs are stale and which were refreshed since the previous tick.

No wall clock is read: time is the samples' own stamps, so a bag replayed through the
live node and the same bag analysed offline give the same frames.

Rules of :meth:`Synchronizer.push`, in order:

1. Samples that are not one of the five input types (e.g. :class:`~rudder_fd.samples.TruthSample`)
   are ignored: nothing is counted, no frame is emitted.
2. A sample with a NaN / inf in any field (tuple elements included) is counted in
   ``rejected_nonfinite`` and dropped.
3. A sample more than ``jump_back_s`` older than the previous sample *of its own input*
   means the clock jumped backwards (a looped bag, a restarted simulator): everything is
   reset, ``resets`` is counted, and the sample starts a new series. Only an input's own
   stamps decide: one input lagging behind the others (a reliable topic catching up, a
   slow driver) is not a jump; its samples are held from the next tick and it shows as
   stale while it lags more than its timeout.
4. A sample older than the latest one of its own input (by at most ``jump_back_s``) is
   counted in ``out_of_order`` and dropped (equal stamps replace the held value). So is,
   after a jump, a sample of an input that has not jumped yet and still carries the old
   series' time (more than ``jump_back_s`` ahead of the new series, not past the old one's
   newest stamp): a straggler of the old series still in flight.
5. Every tick ``t_k`` with ``t_last < t_k < sample.t`` is emitted, then the sample is stored.
   A sample stamped exactly ``t_k`` therefore belongs to tick ``t_k``, which is emitted when a
   later sample (of any input) arrives. A sample that arrives after ticks past its stamp have
   been emitted (disorder between topics) is held from the next tick on.
6. If step 5 would emit more than ``max_gap_s`` worth of ticks (a silent hour), no frames are
   emitted for the gap: it is treated as a reset (counted in ``resets``) and the sample starts
   a new series. Every held value would be stale over such a gap anyway.

The first tick of a series is the first multiple of ``1 / rate_hz`` at or after its first
sample, and the first frame of every series (after construction, :meth:`Synchronizer.reset`,
a backwards jump or an over-long gap) has ``first_after_reset=True``: the caller resets its
denoiser and predictor windows when it sees it.
"""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from operator import attrgetter
from typing import Final, cast

from rudder_fd.samples import (
    AhrsSample,
    DvlSample,
    FinCommandSample,
    FinCurrentSample,
    PropellerSample,
)

INPUTS: Final[tuple[str, ...]] = ('ahrs', 'dvl', 'propeller', 'command', 'current')
"""Input names, in the order used by :attr:`Frame.stale`, :attr:`Frame.fresh` and diagnostics."""

DEFAULT_TIMEOUTS_S: Final[Mapping[str, float]] = {
    'ahrs': 0.5, 'dvl': 5.0, 'propeller': 1.0, 'command': 1.0, 'current': 1.0}
"""Per-input staleness timeout (s): an input is stale when its latest stamp is older than this."""

DEFAULT_MAX_GAP_S: Final[float] = 600.0
"""Longest gap (s) bridged by emitting frames; a longer silence restarts the series."""

_NAME_OF_TYPE: Final[dict[type, str]] = {
    AhrsSample: 'ahrs',
    DvlSample: 'dvl',
    PropellerSample: 'propeller',
    FinCommandSample: 'command',
    FinCurrentSample: 'current',
}
_FIELDS_OF_TYPE: Final[dict[type, tuple[str, ...]]] = {
    cls: tuple(f.name for f in dataclasses.fields(cls)) for cls in _NAME_OF_TYPE}

InputSample = AhrsSample | DvlSample | PropellerSample | FinCommandSample | FinCurrentSample


@dataclass(frozen=True, slots=True)
class Frame:
    """The inputs held at one monitor tick.

    Attributes
    ----------
    t : tick time (s), exactly ``k / rate_hz``
    ahrs, dvl, propeller, command, current : latest sample of that input stamped ``<= t``,
        or None if none was received since the start of the series
    stale : names of the inputs whose latest stamp is older than ``t - timeout`` or that
        were never received, in :data:`INPUTS` order
    fresh : names of the inputs that received a new sample since the previous tick, in
        :data:`INPUTS` order
    first_after_reset : True on the first frame of a series (after construction, a reset,
        a backwards time jump or an over-long gap): windows downstream must be restarted
    """

    t: float
    ahrs: AhrsSample | None
    dvl: DvlSample | None
    propeller: PropellerSample | None
    command: FinCommandSample | None
    current: FinCurrentSample | None
    stale: tuple[str, ...]
    fresh: tuple[str, ...]
    first_after_reset: bool = False


def _zero_per_input() -> dict[str, int]:
    return dict.fromkeys(INPUTS, 0)


@dataclass
class SyncCounters:
    """Running counts of what the synchronizer saw; kept across resets (for diagnostics).

    Mutable on purpose: the synchronizer updates it in place. Use
    :func:`dataclasses.replace` or :func:`copy.deepcopy` for a snapshot.

    Attributes
    ----------
    received : per input, every sample of that input passed to ``push`` (before any check)
    rejected_nonfinite : per input, samples dropped for a NaN / inf field
    out_of_order : per input, samples dropped for a stamp older than that input's latest
    resets : automatic restarts: backwards time jumps and gaps longer than ``max_gap_s``
    ticks : frames emitted
    """

    received: dict[str, int] = field(default_factory=_zero_per_input)
    rejected_nonfinite: dict[str, int] = field(default_factory=_zero_per_input)
    out_of_order: dict[str, int] = field(default_factory=_zero_per_input)
    resets: int = 0
    ticks: int = 0


def _all_finite(sample: InputSample) -> bool:
    """True if every float field of ``sample`` (tuple elements included) is finite."""
    for name in _FIELDS_OF_TYPE[type(sample)]:
        value = getattr(sample, name)
        if isinstance(value, tuple):
            if not all(math.isfinite(v) for v in value):
                return False
        elif not math.isfinite(value):
            return False
    return True


def _field_sum(cls: type) -> Callable[[InputSample], float]:
    """``sample -> sum of its fields`` (tuple fields summed element-wise) for ``cls``."""
    fields = dataclasses.fields(cls)
    scalars = tuple(f.name for f in fields if not str(f.type).startswith('tuple'))
    tuples = tuple(f.name for f in fields if str(f.type).startswith('tuple'))

    def getter(names: tuple[str, ...]) -> Callable[[object], tuple[object, ...]]:
        if len(names) == 1:
            return lambda sample, name=names[0]: (getattr(sample, name),)
        return attrgetter(*names)

    get_scalars = getter(scalars)
    if not tuples:
        return lambda sample: sum(get_scalars(sample))  # type: ignore[arg-type]
    get_tuples = getter(tuples)
    return lambda sample: (sum(get_scalars(sample))  # type: ignore[arg-type]
                           + sum(map(_tuple_sum, get_tuples(sample))))


def _tuple_sum(value: object) -> float:
    """Sum of a tuple; NaN (-> the exact check decides) for anything else, e.g. a list."""
    return sum(value) if isinstance(value, tuple) else math.nan  # type: ignore[arg-type]


_SUM_OF_TYPE: Final[dict[type, Callable[[InputSample], float]]] = {
    cls: _field_sum(cls) for cls in _NAME_OF_TYPE}
_isfinite: Final = math.isfinite


def _is_finite(sample: InputSample) -> bool:
    """True if every float field of ``sample`` (tuple elements included) is finite.

    Fast path: a sum of floats is finite only if every term is (NaN and inf propagate), so
    a finite sum settles it in one call. A non-finite sum (which may also be an overflow of
    finite values) or an odd field type is decided by the field-by-field check.
    """
    try:
        if _isfinite(_SUM_OF_TYPE[type(sample)](sample)):
            return True
    except Exception:  # noqa: BLE001 -- odd field types: the exact check raises as it always did
        pass
    return _all_finite(sample)


def _positive_finite(name: str, value: float) -> float:
    value = float(value)
    if not (math.isfinite(value) and value > 0.0):
        raise ValueError(f'{name} must be a finite number > 0, got {value!r}')
    return value


class Synchronizer:
    """Latest-value hold of the five inputs onto ticks ``k / rate_hz``, with staleness.

    Parameters
    ----------
    rate_hz : monitor rate (Hz), > 0
    timeouts_s : per-input staleness timeout (s), > 0; names from :data:`INPUTS`; inputs not
        given keep :data:`DEFAULT_TIMEOUTS_S`
    jump_back_s : a sample older than the newest accepted stamp by more than this (s)
        restarts the series (a looped bag)
    max_gap_s : longest gap (s) bridged by emitting frames; longer gaps restart the series
    inputs : the inputs this vehicle has (default all five); samples of another input are
        ignored like non-input samples, and only these can be stale (a vehicle without fin
        current sensors leaves out ``'current'``)

    Raises
    ------
    ValueError
        On a non-positive or non-finite number or an unknown input name.
    """

    def __init__(self, rate_hz: float = 10.0, timeouts_s: Mapping[str, float] | None = None,
                 jump_back_s: float = 1.0, max_gap_s: float = DEFAULT_MAX_GAP_S,
                 inputs: Sequence[str] = INPUTS) -> None:
        unknown = [n for n in inputs if n not in INPUTS]
        if unknown or not inputs:
            raise ValueError(f'unknown input(s) {", ".join(unknown) or "(none given)"}; inputs are {", ".join(INPUTS)}')
        self.inputs: tuple[str, ...] = tuple(n for n in INPUTS if n in inputs)
        self.rate_hz = _positive_finite('rate_hz', rate_hz)
        self.jump_back_s = _positive_finite('jump_back_s', jump_back_s)
        self.max_gap_s = _positive_finite('max_gap_s', max_gap_s)
        timeouts = dict(DEFAULT_TIMEOUTS_S)
        for name, value in (timeouts_s or {}).items():
            if name not in INPUTS:
                raise ValueError(
                    f'unknown input {name!r} in timeouts_s; inputs are {", ".join(INPUTS)}')
            timeouts[name] = _positive_finite(f'timeouts_s[{name!r}]', value)
        self.timeouts_s: Mapping[str, float] = timeouts
        self._max_gap_ticks = int(self.max_gap_s * self.rate_hz)
        self.counters = SyncCounters()
        self._latest: dict[str, InputSample | None] = dict.fromkeys(INPUTS)
        self._fresh: set[str] = set()
        self._newest_t = -math.inf
        self._next_k: int | None = None
        self._series_start = True
        self._own_last: dict[str, float] = {}        # per input, last stamp before the latest auto reset
        self._old_newest: float | None = None       # newest stamp of the series before a jump
        self._not_jumped: set[str] = set()          # inputs still on the old series after a jump

    def reset(self) -> None:
        """Forget held values and the tick clock; the next frame has ``first_after_reset``.

        Counters are kept; a reset asked for by the caller is not counted in ``resets``.
        """
        self._latest = dict.fromkeys(INPUTS)
        self._fresh = set()
        self._newest_t = -math.inf
        self._next_k = None
        self._series_start = True
        self._own_last = {}
        self._old_newest = None
        self._not_jumped = set()

    def push(self, sample: object) -> list[Frame]:
        """Take one sample; return the frames of the ticks it completes (often none).

        Parameters
        ----------
        sample : any sample; only the five input types of :mod:`rudder_fd.samples` are used

        Returns
        -------
        frames : the frames of every tick ``t_k`` with ``t_last < t_k < sample.t``, oldest first
        """
        name = _NAME_OF_TYPE.get(type(sample))
        if name is None or name not in self.inputs:
            return []
        sample = cast(InputSample, sample)
        self.counters.received[name] += 1
        if not _is_finite(sample):
            self.counters.rejected_nonfinite[name] += 1
            return []
        t = float(sample.t)
        latest = self._latest[name]
        if latest is None:             # first sample of this input in the series
            if self._not_jumped and name in self._not_jumped:
                if self._newest_t + self.jump_back_s < t <= self._old_newest + self.jump_back_s:
                    self.counters.out_of_order[name] += 1      # a straggler of the old series
                    return []
                self._not_jumped.discard(name)                 # it joined the new series
            elif t < self._own_last.get(name, -math.inf) - self.jump_back_s:
                self._jump(name)
        elif t < latest.t:
            if t >= latest.t - self.jump_back_s:
                self.counters.out_of_order[name] += 1
                return []
            self._jump(name)
        next_k = self._next_k
        if next_k is not None and t <= next_k / self.rate_hz:
            # Fast path (most samples): tick next_k is at or after t, so no tick lies before t
            # and the gap check cannot fire; same outcome as the general path below.
            self._latest[name] = sample
            self._fresh.add(name)
            self._newest_t = max(self._newest_t, t)
            return []
        if self._next_k is None:
            self._next_k = self._first_tick_at_or_after(t)
        last_k = self._last_tick_before(t)
        if last_k - self._next_k + 1 > self._max_gap_ticks:
            self._auto_reset()
            self._next_k = self._first_tick_at_or_after(t)
            last_k = self._last_tick_before(t)
        frames = [self._frame(k) for k in range(self._next_k, last_k + 1)]
        self._next_k = max(self._next_k, last_k + 1)
        self._latest[name] = sample
        self._fresh.add(name)
        self._newest_t = max(self._newest_t, t)
        return frames

    def _auto_reset(self) -> None:
        # the inputs' own last stamps survive, to tell a later jump of theirs from a lag
        own_last = {**self._own_last, **{n: s.t for n, s in self._latest.items() if s is not None}}
        self.reset()
        self._own_last = own_last
        self.counters.resets += 1

    def _jump(self, name: str) -> None:
        """Input ``name`` jumped back: a new series; inputs still on the old one are watched for stragglers."""
        old_newest = self._newest_t
        self._auto_reset()
        self._old_newest = old_newest
        self._not_jumped = set(self._own_last) - {name}

    def _first_tick_at_or_after(self, t: float) -> int:
        """Smallest k with ``k / rate_hz >= t`` (checked in the same arithmetic as the ticks)."""
        k = math.ceil(t * self.rate_hz)
        while (k - 1) / self.rate_hz >= t:
            k -= 1
        while k / self.rate_hz < t:
            k += 1
        return k

    def _last_tick_before(self, t: float) -> int:
        """Largest k with ``k / rate_hz < t``."""
        return self._first_tick_at_or_after(t) - 1

    def _frame(self, k: int) -> Frame:
        t = k / self.rate_hz
        latest = self._latest
        stale = tuple(n for n in self.inputs
                      if latest[n] is None or latest[n].t < t - self.timeouts_s[n])
        fresh = tuple(n for n in INPUTS if n in self._fresh)
        frame = Frame(t=t, ahrs=latest['ahrs'], dvl=latest['dvl'], propeller=latest['propeller'],
                      command=latest['command'], current=latest['current'],
                      stale=stale, fresh=fresh, first_after_reset=self._series_start)
        self._fresh = set()
        self._series_start = False
        self.counters.ticks += 1
        return frame
