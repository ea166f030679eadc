"""docs/evaluation.md from evaluation.json: the development and locked sets side by side."""
from __future__ import annotations

from typing import Any

from rudder_fd.evaluation.suite import DEV_FAMILIES, LOCKED_FAMILIES, LOCKED_ROUTES, TRAIN_SCENARIOS, WINDOW_S
from rudder_fd.training import RESTARTS

GOALS = {
    'deflection 15 deg': (0.98, 2.0), 'deflection 10 deg': (0.95, None), 'deflection 5 deg': (0.90, None),
    'jam': (0.95, 2.5), 'blade_off': (0.95, 2.5),
}
"""Fault class -> (correct rate, median delay in s) goals of issue 8; wrong action <= 2 %, false alarms <= 0.1 / h."""


def _pct(v: float | None) -> str:
    return '-' if v is None else f'{100 * v:.1f} %'


def _ci(ci: Any) -> str:
    lo, hi = ci
    return '-' if lo != lo else f'[{100 * lo:.0f}, {100 * hi:.0f}]'


def _s(v: float | None) -> str:
    return '-' if v is None else f'{v:.2f}'


def markdown(r: dict[str, Any]) -> str:
    """The results as markdown (README links this file)."""
    sets = r['sets']
    lines = [f'# rudder_fd evaluation ({r["suite"]} suite)', '',
             f'Produced by `rudder-fd evaluate{" --quick" if r["suite"] == "quick" else ""} --set '
             f'{" --set ".join(sets)}`; simulator code {r["sim_code"]}, chain code {r["chain_code"]}'
             + (f', suite code {r["suite_code"]}' if 'suite_code' in r else '') + '. Every number '
             'below is what that run wrote into evaluation.json.', '',
             '## How it is counted', '',
             f'- Three disjoint sets. **Training**: the scenario library\'s healthy missions '
             f'({", ".join(TRAIN_SCENARIOS)}; 900 s each, one seed), one model per vehicle variant, {r["epochs"]} '
             f'epochs (an LSTM: the best of {RESTARTS} seeds by validation loss). **Development** (for tuning): '
             f'mission families {", ".join(DEV_FAMILIES)}. **Locked test '
             f'set** (run to report, never to tune): families {", ".join(LOCKED_FAMILIES)}: other routes '
             f'({LOCKED_ROUTES}), speeds 1.5-2.5 m/s, depths 4-50 m, '
             'sea states up to Hs 2.5 m, currents up to 0.5 m/s; seeds '
             'disjoint from the other sets. A change made because of a locked result spends the set.',
             '- Vehicle variants: Sailfish-210 and REMUS 100, each with its autopilot\'s roll loop off and on '
             '(a PD loop adding differential fin commands); each trained on its own healthy missions.',
             '- Faults at random onsets (150-300 s into a mission, so some in turns and depth changes): '
             'deflections of 15, 10 and 5 deg on every fin and direction, blade damage (half the lift lost), '
             'blade off and jam on every fin.',
             f'- **Correct**: the first diagnosis after the onset that names a type comes within {WINDOW_S:g} s and '
             'has the right type, fin and (deflection) direction; blade damage counts with a Small '
             'deflection or damage verdict on the right fin. **Wrong action**: that first diagnosis recommends '
             'another Table 1 action than the fault\'s. A verdict "fin known, type unresolved" names no type '
             'and counts neither way. Delay: from the onset; for jam and blade off from when the fault becomes '
             'observable (the fin commanded 3 deg or more from where it stuck, or from zero). 95 % Wilson '
             'intervals in brackets; false alarms: every diagnosis on healthy missions, with the exact Poisson '
             'interval.', '']
    configs = sorted({c for s in sets.values() for c in s['configs']}, key=_config_order)
    set_names = list(sets)
    for c in configs:
        lines += [f'## {c}', '']
        head = '| fault | ' + ' | '.join(f'{s}: runs | {s}: correct | {s}: wrong action | {s}: median delay (s)'
                                         for s in set_names) + ' | goal |'
        lines += [head, '|' + '---|' * (2 + 4 * len(set_names))]
        names = []
        for s in set_names:
            for name in sets[s]['configs'].get(c, {}).get('faults', {}):
                if name not in names:
                    names.append(name)
        for name in names:
            cells = []
            for s in set_names:
                a = sets[s]['configs'].get(c, {}).get('faults', {}).get(name)
                if a is None:
                    cells += ['-'] * 4
                    continue
                extra = f' ({a["not_observable"]} not observable)' if a['not_observable'] else ''
                cells += [f'{a["judged"]}{extra}', f'{_pct(a["correct_rate"])} {_ci(a["correct_ci"])}',
                          f'{_pct(a["wrong_action_rate"])} {_ci(a["wrong_action_ci"])}', _s(a['median_delay_s'])]
            goal = GOALS.get(name)
            goal_text = '-' if goal is None else f'>= {100 * goal[0]:.0f} %' + (f', <= {goal[1]:g} s' if goal[1] else '')
            lines.append(f'| {name} | ' + ' | '.join(cells) + f' | {goal_text} |')
        cells = []
        for s in set_names:
            a = sets[s]['configs'].get(c, {}).get('all_faults')
            cells += (['-'] * 4 if a is None else
                      [str(a['judged']), f'{_pct(a["correct_rate"])} {_ci(a["correct_ci"])}',
                       f'{_pct(a["wrong_action_rate"])} {_ci(a["wrong_action_ci"])}', _s(a['median_delay_s'])])
        lines.append('| all faults | ' + ' | '.join(cells) + ' | wrong action <= 2 % |')
        lines.append('')
        for s in set_names:
            fa = sets[s]['configs'].get(c, {}).get('false_alarms')
            if fa:
                lo, hi = fa['per_hour_ci']
                lines.append(f'- false alarms, {s}: {fa["events"]} in {fa["hours"]:.1f} h of healthy missions = '
                             f'{fa["per_hour"]:.3f} / h [{lo:.3f}, {hi:.3f}] (goal <= 0.1 / h)'
                             + (f': {"; ".join(fa["list"][:6])}' if fa['list'] else ''))
        for s in set_names:
            p = sets[s]['configs'].get(c, {}).get('persistence_15deg')
            if p:
                lines.append(f'- the paper\'s 5 s persistence rule instead of the CUSUM, 15 deg, {s}: '
                             f'{_pct(p["correct_rate"])} correct, median delay {_s(p["median_delay_s"])} s')
        for s in set_names:
            for name, a in sets[s]['configs'].get(c, {}).get('faults', {}).items():
                if a['failures']:
                    lines.append(f'- {s}, {name}, not correct: ' + '; '.join(a['failures'][:8])
                                 + (' ...' if len(a['failures']) > 8 else ''))
        lines.append('')
    for s in set_names:
        for c, entry in sets[s]['configs'].items():
            if 'table5' in entry:
                lines += [f'## Prediction on healthy {s} missions, {c} (the paper\'s Table 5)', '',
                          '| method | pitch MAE | pitch RMSE | roll MAE | roll RMSE | yaw acc. MAE | yaw acc. RMSE | '
                          'yaw rate MAE | yaw rate RMSE |', '|---|---|---|---|---|---|---|---|---|']
                for method, ch in entry['table5'].items():
                    cells = []
                    for name in ('pitch', 'roll', 'yaw_acc', 'yaw_rate'):
                        cells += [f'{ch[name]["mae"]:.3f}', f'{ch[name]["rmse"]:.3f}']
                    lines.append(f'| {method} | ' + ' | '.join(cells) + ' |')
                lines += ['', 'Units: deg (pitch, roll), deg/s^2 (yaw acceleration), deg/s (yaw rate).', '']
    history = r.get('locked_history') or []
    if history:
        lines += ['## Locked runs', '', 'Each run of the locked test set, dated (it is run to report, never to tune):', '']
        lines += [f'- {h["date"]}: chain code {h["chain_code"]}, simulator code {h["sim_code"]}'
                  + (f', suite code {h["suite_code"]}' if 'suite_code' in h else '')
                  + f', variants {", ".join(h["configs"])}'
                  + (f'; locked set: seed {h["locked_seed"]}, families {", ".join(h["locked_families"])}'
                     if 'locked_seed' in h else '') for h in history]
        lines.append('')
    lines += ['## Training', '']
    for t in r['training']:
        val = t.get('validation') or {}
        lines.append(f'- {t["config"]} {t["method"]}: {t["elapsed_s"]:.0f} s'
                     + (f'; validation RMSE pitch {val["pitch"]["rmse"]:.4f} rad, roll {val["roll"]["rmse"]:.4f} rad, '
                        f'yaw acceleration {val["yaw_acc"]["rmse"]:.4f} rad/s^2'
                        if all(k in val for k in ('pitch', 'roll', 'yaw_acc')) else '')
                     + (f'; warnings: {"; ".join(t["warnings"])}' if t['warnings'] else ''))
    lines.append('')
    return '\n'.join(lines)


def _config_order(name: str) -> tuple[str, bool]:
    return (name.replace('_roll', ''), name.endswith('_roll'))
