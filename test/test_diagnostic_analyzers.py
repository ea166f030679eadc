"""config/diagnostic_analyzers.yaml groups exactly the statuses the node puts in /diagnostics."""
from __future__ import annotations

import math
from pathlib import Path

import yaml

from rudder_fd.chain.monitor import Diagnosis, Status
from rudder_fd.fins import FINS
from rudder_fd.params import NODE_NAME, defaults
from rudder_fd.ros import status as st

CONFIG = Path(__file__).resolve().parents[1] / 'config' / 'diagnostic_analyzers.yaml'


def _as_list(value) -> list[str]:
    return [value] if isinstance(value, str) else list(value)


def _matches(analyzer: dict, name: str) -> bool:
    prefixes = _as_list(analyzer.get('startswith', [])) + _as_list(analyzer.get('find_and_remove_prefix', []))
    return any(name.startswith(p) for p in prefixes)


def _shown(analyzer: dict, name: str) -> str:
    for prefix in _as_list(analyzer.get('remove_prefix', [])) + _as_list(analyzer.get('find_and_remove_prefix', [])):
        if name.startswith(prefix):
            return name[len(prefix):]
    return name


def test_the_analyzers_group_the_node_and_its_four_fins():
    params = yaml.safe_load(CONFIG.read_text(encoding='utf-8'))['analyzers']['ros__parameters']
    group = params['rudders']
    assert group['type'] == 'diagnostic_aggregator/AnalyzerGroup' and group['path'] == 'Rudders'
    monitor, fins = group['analyzers']['monitor'], group['analyzers']['fins']
    assert {monitor['type'], fins['type']} == {'diagnostic_aggregator/GenericAnalyzer'}
    nan4 = (math.nan,) * 4
    records = st.fault_records(Diagnosis(1.0, Status.OK, None, (), nan4, nan4), hardware_id='auv',
                               stamp_of=lambda t: t)
    names = [f'{NODE_NAME}: {st.DIAGNOSTIC_TASK}'] + [r.name for r in st.fin_diagnostics(NODE_NAME, records[1:])]
    assert [n for n in names if _matches(monitor, n)] == names[:1]
    assert [n for n in names if _matches(fins, n)] == names[1:]
    assert fins['num_items'] == len(FINS) and monitor['num_items'] == 1
    assert [_shown(fins, n) for n in names[1:]] == list(FINS)
    assert _shown(monitor, names[0]) == st.DIAGNOSTIC_TASK
    assert defaults()['diagnostics_fins'] is True
