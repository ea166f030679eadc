"""Scenarios from parsed YAML and from files: every key checked, one error line naming the field."""
from __future__ import annotations

import dataclasses
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml

from rudder_fd.errors import ScenarioError
from rudder_fd.sim.scenario.records import (
    Current,
    Environment,
    FaultSpec,
    Mission,
    MissionKind,
    Scenario,
    Setpoint,
    TopicNames,
    TopicRates,
    Waves,
    ZigZag,
    _MISSION_COMMON,
    _MISSION_KIND_FIELDS,
    _WAYPOINT_KEYS,
    _waypoint,
)
from rudder_fd.sim.scenario.validation import _FieldError, _R, _describe, _did_you_mean, _enum, _join


# --- dicts and files -------------------------------------------------------------------------

def scenario_from_dict(data: object, source: str) -> Scenario:
    """Build and validate a :class:`Scenario` from parsed YAML or :meth:`Scenario.to_dict`.

    Parameters
    ----------
    data : mapping
        the scenario schema (see the module docstring); ``duration_s`` and ``mission`` are
        required, ``name`` defaults to the stem of ``source``
    source : str
        where the data came from (file path or library name), quoted in every error

    Raises
    ------
    ScenarioError
        ``scenario '<source>': <field path>: <what is wrong and what is allowed>``, one line.
    """
    try:
        top = _mapping(data, '')
        _check_keys(top, [f.name for f in dataclasses.fields(Scenario)], ('duration_s', 'mission'), '')
        kwargs: dict[str, Any] = dict(top)
        kwargs.setdefault('name', Path(source).stem)
        kwargs.setdefault('description', '')
        kwargs.setdefault('vehicle', 'sailfish210')
        kwargs['mission'] = _mission_from_dict(top['mission'], 'mission')
        if 'environment' in top:
            kwargs['environment'] = _environment_from_dict(top['environment'], 'environment')
        if 'faults' in top:
            raw = top['faults']
            if not isinstance(raw, (list, tuple)):
                raise _FieldError('faults', f'must be a list of faults, got {_describe(raw)}')
            kwargs['faults'] = tuple(_record(FaultSpec, item, f'faults[{i}]') for i, item in enumerate(raw))
        if 'rates' in top:
            kwargs['rates'] = _record(TopicRates, top['rates'], 'rates')
        if 'topics' in top:
            kwargs['topics'] = _record(TopicNames, top['topics'], 'topics')
        return Scenario(**kwargs)
    except _FieldError as e:
        raise ScenarioError(f'scenario {source!r}: {e}') from None


def _mapping(data: object, path: str) -> Mapping[str, Any]:
    if not isinstance(data, Mapping):
        where = '' if path else 'the top level '
        raise _FieldError(path, f'{where}must be a mapping of keys to values, got {_describe(data)}')
    for key in data:
        if not isinstance(key, str):
            raise _FieldError(_join(path, str(key)), 'keys must be strings')
    return data


def _check_keys(data: Mapping[str, Any], known: Sequence[str], required: Sequence[str], path: str) -> None:
    for key in data:
        if key not in known:
            raise _FieldError(_join(path, key), f'unknown key{_did_you_mean(key, known)}; '
                                                f'known keys are {", ".join(known)}')
    for key in required:
        if key not in data:
            raise _FieldError(_join(path, key), 'required key is missing')


def _record(cls: type[_R], data: object, path: str) -> _R:
    """A flat record from a mapping whose keys are its field names."""
    mapping = _mapping(data, path)
    fs = dataclasses.fields(cls)  # type: ignore[arg-type]
    required = [f.name for f in fs if f.default is dataclasses.MISSING
                and f.default_factory is dataclasses.MISSING]
    _check_keys(mapping, [f.name for f in fs], required, path)
    try:
        return cls(**mapping)
    except _FieldError as e:
        raise e.under(path) from None


def _environment_from_dict(data: object, path: str) -> Environment:
    mapping = _mapping(data, path)
    _check_keys(mapping, ('current', 'waves'), (), path)
    parts: dict[str, Any] = {}
    if 'current' in mapping:
        parts['current'] = _record(Current, mapping['current'], _join(path, 'current'))
    if 'waves' in mapping:
        parts['waves'] = _record(Waves, mapping['waves'], _join(path, 'waves'))
    return Environment(**parts)


def _mission_from_dict(data: object, path: str) -> Mission:
    mapping = _mapping(data, path)
    every = [f.name for f in dataclasses.fields(Mission)]
    _check_keys(mapping, every, ('kind', 'speed_mps', 'depth_m'), path)
    try:
        kind = _enum(MissionKind, mapping['kind'], 'kind', 'mission kind')
    except _FieldError as e:
        raise e.under(path) from None
    allowed = _MISSION_COMMON + _MISSION_KIND_FIELDS[kind]
    for key in mapping:
        if key not in allowed:
            users = next(k.value for k, names in _MISSION_KIND_FIELDS.items() if key in names)
            raise _FieldError(_join(path, key), f'only used when kind is {users!r}, not {kind.value!r}')
    kwargs: dict[str, Any] = dict(mapping)
    if mapping.get('zigzag') is not None:
        kwargs['zigzag'] = _record(ZigZag, mapping['zigzag'], _join(path, 'zigzag'))
    if 'waypoints' in mapping:
        kwargs['waypoints'] = tuple(_waypoint_from_dict(item, _join(path, f'waypoints[{i}]'))
                                    for i, item in enumerate(_list(mapping['waypoints'], _join(path, 'waypoints'))))
    if 'schedule' in mapping:
        kwargs['schedule'] = tuple(_record(Setpoint, item, _join(path, f'schedule[{i}]'))
                                   for i, item in enumerate(_list(mapping['schedule'], _join(path, 'schedule'))))
    try:
        return Mission(**kwargs)
    except _FieldError as e:
        raise e.under(path) from None


def _list(value: object, path: str) -> Sequence[Any]:
    if not isinstance(value, (list, tuple)):
        raise _FieldError(path, f'must be a list, got {_describe(value)}')
    return value


def _waypoint_from_dict(data: object, path: str) -> tuple[float, float, float]:
    mapping = _mapping(data, path)
    _check_keys(mapping, _WAYPOINT_KEYS, _WAYPOINT_KEYS, path)
    return _waypoint(tuple(mapping[k] for k in _WAYPOINT_KEYS), path)


class _Loader(yaml.SafeLoader):
    """Safe YAML loader that rejects duplicate keys and reads ``1e3`` as a number."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: set[object] = set()
        for key_node, _ in node.value:
            if not isinstance(key_node, yaml.ScalarNode) or key_node.tag == 'tag:yaml.org,2002:merge':
                continue
            key = self.construct_object(key_node, deep=deep)
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f'duplicate key {key!r}', key_node.start_mark)
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


# YAML 1.1 (PyYAML) needs a dot in a float; YAML 1.2 and people write 1e3 too.
_Loader.add_implicit_resolver(
    'tag:yaml.org,2002:float',
    re.compile(r'^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$'),
    list('-+0123456789'))


def _load_file(path: Path, source: str) -> Scenario:
    if not path.exists():
        raise ScenarioError(f'scenario file {source!r} does not exist')
    if not path.is_file():
        raise ScenarioError(f'scenario file {source!r} is not a file')
    if path.suffix not in ('.yaml', '.yml'):
        raise ScenarioError(f'scenario file {source!r}: must be a .yaml or .yml file')
    try:
        text = path.read_text(encoding='utf-8')
    except (OSError, UnicodeDecodeError) as e:
        reason = str(e).replace('\n', ' ')
        raise ScenarioError(f'scenario file {source!r}: cannot be read: {reason}') from None
    try:
        data = yaml.load(text, Loader=_Loader)  # noqa: S506 - _Loader is a SafeLoader
    except yaml.YAMLError as e:
        raise ScenarioError(f'scenario {source!r}: {_yaml_reason(e)}') from None
    if data is None:
        raise ScenarioError(f'scenario {source!r}: the file is empty')
    return scenario_from_dict(data, source)


def _yaml_reason(error: yaml.YAMLError) -> str:
    mark = getattr(error, 'problem_mark', None) or getattr(error, 'context_mark', None)
    problem = getattr(error, 'problem', None) or str(error)
    where = f' at line {mark.line + 1}, column {mark.column + 1}' if mark is not None else ''
    return ' '.join(f'invalid YAML{where}: {problem}'.split())
