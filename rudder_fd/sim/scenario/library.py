"""The scenario library: the YAML files of ``rudder_fd/data/scenarios`` and the generated fault scenarios."""
from __future__ import annotations

import dataclasses
import functools
from pathlib import Path
from typing import Final


from rudder_fd.errors import ScenarioError
from rudder_fd.faults import FaultType
from rudder_fd.fins import FINS, Direction, direction_of, sign_of
from rudder_fd.sim.scenario.files import _load_file
from rudder_fd.sim.scenario.records import FaultSpec, Scenario
from rudder_fd.sim.scenario.validation import _did_you_mean, _fmt


SCENARIO_DIR: Final[Path] = Path(__file__).resolve().parent.parent.parent / 'data' / 'scenarios'
"""Directory of the library's scenario files."""

LIBRARY_FILES: Final[tuple[str, ...]] = (
    'healthy_survey', 'healthy_turns', 'healthy_zigzag', 'healthy_depth_changes',
    'healthy_rough', 'healthy_combined', 'healthy_mixed', *(f'healthy_envelope_{k}' for k in range(1, 7)))
"""Library scenario files (stems in :data:`SCENARIO_DIR`), in the order they are listed."""

DEFAULT_SCENARIO: Final[str] = 'healthy_survey'
"""Scenario ``rudder-fd simulate`` runs without ``--scenario``; base of the generated ones."""

GENERATED_ONSET_S: Final[float] = 300.0     # fault onset of the generated scenarios (s)
GENERATED_DURATION_S: Final[float] = 600.0  # duration of the generated scenarios (s)
GENERATED_OFFSET_DEG: Final[float] = 15.0   # deflection size of the generated scenarios (deg)
GENERATED_LOSS: Final[float] = 0.5          # lift lost in the generated LOE scenarios (fraction)


# --- the library -----------------------------------------------------------------------------

def _deflection_directions(fin: str) -> tuple[Direction, Direction]:
    """(+ direction, - direction) of ``fin``."""
    return direction_of(fin, 1.0), direction_of(fin, -1.0)


@functools.cache
def _generated() -> dict[str, tuple[str, FaultSpec]]:
    """Fault scenarios built from the default one: name -> (description, fault)."""
    onset = GENERATED_ONSET_S
    out: dict[str, tuple[str, FaultSpec]] = {}
    for fin in FINS:
        for direction in _deflection_directions(fin):
            offset = GENERATED_OFFSET_DEG * sign_of(fin, direction)
            out[f'deflection_{fin}_{direction.value}'] = (
                f'{DEFAULT_SCENARIO} with the {fin} fin deflected {_fmt(GENERATED_OFFSET_DEG)} deg '
                f'{direction.value} (offset {offset:+g} deg) from {_fmt(onset)} s',
                FaultSpec(fin, FaultType.DEFLECTION, onset, offset_deg=offset))
    for fin in FINS:
        out[f'jam_{fin}'] = (f'{DEFAULT_SCENARIO} with the {fin} fin jammed from {_fmt(onset)} s',
                             FaultSpec(fin, FaultType.JAM, onset))
    for fin in FINS:
        out[f'blade_off_{fin}'] = (f'{DEFAULT_SCENARIO} with the {fin} fin blade lost at {_fmt(onset)} s',
                                   FaultSpec(fin, FaultType.BLADE_OFF, onset))
    for fin in FINS:
        out[f'loe_{fin}'] = (
            f'{DEFAULT_SCENARIO} with the {fin} fin losing {_fmt(100 * GENERATED_LOSS)} % of its lift '
            f'from {_fmt(onset)} s',
            FaultSpec(fin, FaultType.LOSS_OF_EFFECTIVENESS, onset, loss=GENERATED_LOSS))
    return out


@functools.cache
def _library_scenario(name: str) -> Scenario:
    if name in LIBRARY_FILES:
        return _load_file(SCENARIO_DIR / f'{name}.yaml', name)
    description, fault = _generated()[name]
    base = _library_scenario(DEFAULT_SCENARIO)
    return dataclasses.replace(base, name=name, description=description,
                               duration_s=GENERATED_DURATION_S, faults=(fault,))


def scenario_names() -> list[str]:
    """Names of the library scenarios: the files, then the generated fault scenarios."""
    return [*LIBRARY_FILES, *_generated()]


def list_scenarios() -> list[tuple[str, str]]:
    """(name, one-line description) of every library scenario, files first, then generated ones."""
    return [(name, _library_scenario(name).description) for name in scenario_names()]


def load_scenario(name_or_path: str | Path) -> Scenario:
    """A library scenario by name, or a scenario file by path (``.yaml`` / ``.yml``).

    A string is a path if it ends in ``.yaml`` / ``.yml`` or contains a ``/``; a
    :class:`~pathlib.Path` always is.

    Raises
    ------
    ScenarioError
        one line: unknown name (with close matches), missing file, bad YAML or a bad field.
    """
    if isinstance(name_or_path, str):
        text = name_or_path
        if text in scenario_names():
            return _library_scenario(text)
        if Path(text).suffix not in ('.yaml', '.yml') and '/' not in text:
            raise ScenarioError(f'unknown scenario {text!r}{_did_you_mean(text, scenario_names())}; '
                                "run 'rudder-fd simulate --list' for the library")
        return _load_file(Path(text), text)
    return _load_file(Path(name_or_path), str(name_or_path))
