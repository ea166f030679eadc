"""``rudder-fd evaluate --quick`` end to end: the CI-sized benchmark writes its tables."""
from __future__ import annotations

import json

from rudder_fd.cli import main


def test_quick_evaluation_writes_results(tmp_path, capsys):
    assert main(['evaluate', '--quick', '--work', str(tmp_path / 'work'), '--out', str(tmp_path / 'out'),
                 '--workers', '1']) == 0
    results = json.loads((tmp_path / 'out' / 'evaluation.json').read_text())
    assert set(results['table5']) == {'svd-lstm', 'lstm', 'rls'}
    for method in results['table5'].values():
        assert set(method) == {'pitch', 'roll', 'yaw_acc', 'yaw_rate'}
        assert all(v['mae'] > 0 and v['rmse'] >= v['mae'] for v in method.values())
    faults = results['faults']
    assert faults['deflection 15 deg/cusum']['runs'] == 2
    assert 'jam/cusum' in faults and 'blade_off/cusum' in faults
    assert results['false_alarms']['svd-lstm/cusum']['hours'] > 0
    assert len(results['paper_tables_6_7']) == 1
    md = (tmp_path / 'out' / 'evaluation.md').read_text()
    assert "Table 5" in md and 'False alarms' in md
