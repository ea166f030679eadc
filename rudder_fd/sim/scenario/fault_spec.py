"""The ``--fault FIN:TYPE[:VALUE]@ONSET_S`` parser."""
from __future__ import annotations

import math
from collections.abc import Callable


from rudder_fd.errors import ScenarioError
from rudder_fd.faults import FaultType
from rudder_fd.fins import FINS
from rudder_fd.sim.scenario.records import FaultSpec
from rudder_fd.sim.scenario.validation import FAULT_SPEC_FORMAT, _FieldError, _describe, _did_you_mean


# --- --fault specs ---------------------------------------------------------------------------

def parse_fault(spec: str) -> FaultSpec:
    """Parse a ``--fault`` option, ``FIN:TYPE[:VALUE]@ONSET_S``.

    VALUE is the signed offset (deg) of a deflection and the fraction of lift lost of a
    loss_of_effectiveness fault, required for both; jam and blade_off take none. Examples:
    ``'starboard:deflection:-15@120'``, ``'top:jam@60'``, ``'port:blade_off@60'``,
    ``'bottom:loss_of_effectiveness:0.5@90'``. The onset is not checked against a scenario's
    duration here; :meth:`Scenario.with_faults` does that.

    Raises
    ------
    ScenarioError
        one line quoting the spec and saying what is wrong.
    """
    def fail(reason: str) -> ScenarioError:
        return ScenarioError(f'--fault {spec!r}: {reason}')

    if not isinstance(spec, str):
        raise ScenarioError(f'--fault: must be a string {FAULT_SPEC_FORMAT}, got {_describe(spec)}')
    head, at, onset_text = spec.strip().partition('@')
    if not at:
        raise fail(f"missing '@ONSET_S'; expected {FAULT_SPEC_FORMAT}, e.g. 'starboard:deflection:-15@120'")
    if '@' in onset_text:
        raise fail(f"more than one '@'; expected {FAULT_SPEC_FORMAT}")
    parts = [p.strip() for p in head.split(':')]
    if len(parts) not in (2, 3):
        raise fail(f'expected {FAULT_SPEC_FORMAT}, e.g. '
                   "'starboard:deflection:-15@120' or 'top:jam@60'")
    fin, type_text = parts[0], parts[1]
    value_text = parts[2] if len(parts) == 3 else None
    if fin not in FINS:
        raise fail(f'unknown fin {fin!r}; fins are {", ".join(FINS)}')
    try:
        kind = FaultType(type_text)
    except ValueError:
        raise fail(f'unknown fault type {type_text!r}{_did_you_mean(type_text, [t.value for t in FaultType])}; '
                   f'types are {", ".join(t.value for t in FaultType)}') from None
    onset = _parse_float(onset_text.strip(), 'onset_s', fail)
    offset = loss = None
    if kind is FaultType.DEFLECTION:
        if value_text is None:
            raise fail(f'a deflection needs its signed offset in degrees (value required), '
                       f"e.g. '{fin}:deflection:15@{onset_text.strip()}'")
        offset = _parse_float(value_text, 'offset_deg', fail)
    elif kind is FaultType.LOSS_OF_EFFECTIVENESS:
        if value_text is None:
            raise fail('a loss_of_effectiveness fault needs the fraction of lift lost (value required), '
                       f"e.g. '{fin}:loss_of_effectiveness:0.5@{onset_text.strip()}'")
        loss = _parse_float(value_text, 'loss', fail)
    elif value_text is not None:
        raise fail(f"a {kind.value} fault takes no value; write '{fin}:{kind.value}@{onset_text.strip()}'")
    try:
        return FaultSpec(fin=fin, type=kind, onset_s=onset, offset_deg=offset, loss=loss)
    except _FieldError as e:
        raise fail(f'{e.path} {e.reason}') from None


def _parse_float(text: str, name: str, fail: Callable[[str], ScenarioError]) -> float:
    try:
        value = float(text)
    except ValueError:
        raise fail(f'{name} {text!r} is not a number') from None
    if not math.isfinite(value):
        raise fail(f'{name} must be a finite number, got {text!r}')
    return value
