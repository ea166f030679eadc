"""The benchmark suite behind ``rudder-fd evaluate``: simulate, train, analyze, count.

Everything is simulated from seeds, so a run is reproducible. The suite reports:

* Table 5: MAE / RMSE per channel on held-out healthy missions for SVD-LSTM, LSTM and RLS;
* deflection faults on every fin and direction at 15, 10 and 5 deg: detection rate,
  detection delay (onset to first event), right fin and direction, offset-estimate error,
  and the paper's per-sample figure (share of samples outside the threshold after the
  onset, Tables 6-7) beside the RLS-with-2-deg-threshold baseline;
* the paper's 5 s persistence rule beside our CUSUM on the 15 deg runs;
* jam and blade off on every fin (a zigzag mission keeps the fins moving);
* false alarms per hour on healthy missions with turns, depth changes, current and waves;
* speed: analysis time of a 1 h bag against just decoding it with rosbags, training time.
"""
from __future__ import annotations

import json
import math
import statistics
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path
from typing import Any

from rudder_fd.fins import FINS, VERTICAL

DEFLECTION_SIGNS = (1, -1)


@dataclass(frozen=True)
class Run:
    """One simulated bag: scenario, seed, duration and extra ``--fault`` specs."""

    label: str
    scenario: str
    seed: int
    duration_s: float
    faults: tuple[str, ...] = ()
    kind: str = 'healthy'          # 'healthy', 'deflection', 'current'
    degrees: float | None = None


@dataclass(frozen=True)
class Suite:
    """What to simulate, train on and analyze."""

    name: str
    train: tuple[Run, ...]
    healthy: tuple[Run, ...]
    faults: tuple[Run, ...]
    epochs: int
    speed_run: Run | None = None
    persistence_degrees: tuple[float, ...] = (15.0,)
    rls_baseline: tuple[str, ...] = ()      # labels of the fault runs that get the RLS 2-deg baseline


def _deflection_runs(degrees: float, seeds: tuple[int, ...], fins=FINS, onset=300.0) -> list[Run]:
    runs = []
    for seed in seeds:
        for fin in fins:
            for sign in DEFLECTION_SIGNS:
                off = sign * degrees
                runs.append(Run(f'defl_{fin}_{off:+g}_s{seed}', 'healthy_survey', seed, 600.0,
                                (f'{fin}:deflection:{off:g}@{onset:g}',), 'deflection', degrees))
    return runs


def _current_runs(seeds: tuple[int, ...], fins=FINS, onset=300.0) -> list[Run]:
    return [Run(f'{kind}_{fin}_s{seed}', 'healthy_zigzag', seed, 600.0, (f'{fin}:{kind}@{onset:g}',), 'current')
            for seed in seeds for fin in fins for kind in ('jam', 'blade_off')]


TRAIN_RUNS = tuple(Run(f'train_{s}', s, 101, 900.0) for s in
                   ('healthy_survey', 'healthy_turns', 'healthy_zigzag', 'healthy_depth_changes', 'healthy_rough',
                    'healthy_combined'))


def full_suite() -> Suite:
    """The README's benchmark: 2.5 h of healthy test missions, 48 fault runs."""
    faults = (_deflection_runs(15.0, (301, 302)) + _deflection_runs(10.0, (303,))
              + _deflection_runs(5.0, (304,)) + _current_runs((305,)))
    healthy = (Run('healthy_mixed_s201', 'healthy_mixed', 201, 3600.0),
               Run('healthy_mixed_s202', 'healthy_mixed', 202, 3600.0),
               Run('healthy_rough_s203', 'healthy_rough', 203, 900.0),
               Run('healthy_turns_s204', 'healthy_turns', 204, 900.0))
    return Suite('full', TRAIN_RUNS, healthy, tuple(faults), 500, healthy[0],
                 rls_baseline=('defl_starboard_-15_s301', 'defl_bottom_-15_s301'))


def quick_suite() -> Suite:
    """Small enough for CI: two fault classes per kind, few epochs."""
    train = (Run('train_healthy_survey', 'healthy_survey', 101, 600.0),
             Run('train_healthy_turns', 'healthy_turns', 101, 600.0))
    faults = (_deflection_runs(15.0, (301,), fins=('starboard',)) + _current_runs((305,), fins=('top',)))
    healthy = (Run('healthy_survey_s201', 'healthy_survey', 201, 600.0),)
    return Suite('quick', train, healthy, tuple(faults), 15, None,
                 rls_baseline=('defl_starboard_-15_s301',))


# -- steps ---------------------------------------------------------------------------------
def simulate_run(run: Run, bags: Path) -> Path:
    """Simulate ``run`` into ``bags/<label>`` (replacing an older one)."""
    from rudder_fd.sim.run import simulate_to_bag
    from rudder_fd.sim.scenario import load_scenario, parse_fault

    sc = load_scenario(run.scenario).with_duration(run.duration_s)
    if run.faults:
        sc = sc.with_faults([parse_fault(f) for f in run.faults])
    out = bags / run.label
    truth = out / 'truth.json'
    if truth.is_file():           # the same scenario and seed make the same bag: keep it
        old = json.loads(truth.read_text())
        if old.get('seed') == run.seed and old.get('scenario') == json.loads(json.dumps(sc.to_dict())):
            return out
    simulate_to_bag(sc, run.seed, out, overwrite=True)
    return out


def _analyze_task(args: tuple[str, str, str, str]) -> dict[str, Any]:
    """Worker: analyze one bag with one model and detector; return the report (plus timing)."""
    import warnings
    warnings.filterwarnings('ignore', message=r'.*TorchScript')
    warnings.filterwarnings('ignore', message=r'.*torch\.jit')
    from rudder_fd.analysis import analyze_bag
    from rudder_fd.chain.monitor import MonitorConfig

    bag, model, detector, label = args
    start = time.perf_counter()
    result = analyze_bag(Path(bag), Path(model), config=MonitorConfig(detector=detector), figures=False)
    report = result.report
    report['analyze_s'] = time.perf_counter() - start
    report['label'] = label
    if 'rls' in Path(model).name:
        res, t = result.ticks['residual'], result.ticks['t']
        onsets = sorted(f['onset_s'] for f in (report['truth'] or []))
        if onsets and res.shape[0]:
            after = t >= onsets[0]
            share = (abs(res[after]) > math.radians(2.0)).mean(axis=0)
            report['rls_2deg_outside_after_onset'] = dict(zip(('pitch', 'roll', 'yaw_acc', 'yaw_rate'),
                                                              map(float, share)))
    return report


def decode_seconds(bag: Path) -> float:
    """Time to decode every message of ``bag`` with rosbags (the speed goal's yardstick)."""
    from rosbags.highlevel import AnyReader

    from msg_adapters.convert import TYPESTORE
    start = time.perf_counter()
    with AnyReader([bag], default_typestore=TYPESTORE) as reader:
        for conn, _, raw in reader.messages():
            reader.deserialize(raw, conn.msgtype)
    return time.perf_counter() - start


# -- scoring -------------------------------------------------------------------------------
def score_fault_run(run: Run, report: dict[str, Any]) -> dict[str, Any]:
    """Detection, delay, isolation and offset error of one fault run."""
    truth = report['truth'][0]
    onset = truth['onset_s']
    early = [e for e in report['events'] if e['t_detect_s'] < onset]
    after = [e for e in report['events'] if e['t_detect_s'] >= onset]
    first = after[0] if after else None
    out: dict[str, Any] = {'label': run.label, 'fin': truth['fin'], 'type': truth['type'],
                           'direction': truth.get('direction'), 'degrees': run.degrees,
                           'false_alarms_before_onset': len(early), 'detected': first is not None}
    if first is not None:
        out['delay_s'] = first['t_detect_s'] - onset
        out['fin_ok'] = first['fin'] == truth['fin']
        out['type_ok'] = first['type'] == truth['type']
        out['direction_ok'] = out['fin_ok'] and first['direction'] == truth.get('direction')
        final = report['final']['fault'] or first
        est = final.get('offset_deg_est')
        if truth['type'] == 'deflection' and est is not None and out['fin_ok']:
            out['offset_error_deg'] = abs(est - truth['offset_deg'])
    typed = [e for e in after if e['type'] == truth['type']]
    out['right_type_detected'] = bool(typed)
    if typed:
        out['right_type_delay_s'] = typed[0]['t_detect_s'] - onset
        out['right_type_fin_ok'] = typed[0]['fin'] == truth['fin']
    out['outside_after_onset'] = {ch: report['channels'][ch]['outside_share_after_onset']
                                  for ch in ('pitch', 'roll', 'yaw_rate')}
    return out


def _paper_channels(fin: str) -> tuple[str, str]:
    """The two channels the paper reads for a fin: pitch and roll (horizontal), roll and yaw rate (vertical)."""
    return ('roll', 'yaw_rate') if fin in VERTICAL else ('pitch', 'roll')


def summarize(suite: Suite, reports: dict[tuple[str, str, str], dict[str, Any]],
              timings: dict[str, Any]) -> dict[str, Any]:
    """Aggregate every report into the results dictionary."""
    results: dict[str, Any] = {'suite': suite.name, 'epochs': suite.epochs, 'timings': timings}
    table5 = {}
    for method in ('svd-lstm', 'lstm', 'rls'):
        rows = [reports[(r.label, method, 'cusum')] for r in suite.healthy]
        ticks = [rep['ticks'] for rep in rows]
        table5[method] = {}
        for ch in ('pitch', 'roll', 'yaw_acc', 'yaw_rate'):
            mae = sum(rep['channels'][ch]['mae'] * n for rep, n in zip(rows, ticks)) / sum(ticks)
            rmse = math.sqrt(sum(rep['channels'][ch]['rmse'] ** 2 * n for rep, n in zip(rows, ticks)) / sum(ticks))
            table5[method][ch] = {'mae': mae, 'rmse': rmse, 'unit': rows[0]['channels'][ch]['unit']}
    results['table5'] = table5
    hours = sum(r.duration_s for r in suite.healthy) / 3600.0
    fa = {}
    for method, detector in (('svd-lstm', 'cusum'), ('svd-lstm', 'persistence'), ('lstm', 'cusum'), ('rls', 'cusum')):
        key = [(r.label, method, detector) for r in suite.healthy]
        if all(k in reports for k in key):
            n = sum(len(reports[k]['events']) for k in key)
            fa[f'{method}/{detector}'] = {'events': n, 'hours': hours, 'per_hour': n / hours,
                                         'by_bag': {k[0]: [e['type'] + ' ' + e['fin'] for e in reports[k]['events']]
                                                    for k in key}}
    results['false_alarms'] = fa
    groups: dict[str, list[dict[str, Any]]] = {}
    for run in suite.faults:
        for detector in ('cusum', 'persistence'):
            key = (run.label, 'svd-lstm', detector)
            if key in reports:
                name = (f'deflection {run.degrees:g} deg' if run.kind == 'deflection'
                        else reports[key]['truth'][0]['type'])
                groups.setdefault(f'{name}/{detector}', []).append(score_fault_run(run, reports[key]))
    results['faults'] = {name: _aggregate(rows) for name, rows in groups.items()}
    results['fault_runs'] = groups
    paper = []
    for label in suite.rls_baseline:
        ours = reports[(label, 'svd-lstm', 'cusum')]
        rls = reports.get((label, 'rls', 'cusum'))
        fin = ours['truth'][0]['fin']
        chans = _paper_channels(fin)
        paper.append({'label': label, 'fin': fin, 'direction': ours['truth'][0]['direction'],
                      'channels': list(chans),
                      'proposed': [ours['channels'][c]['outside_share_after_onset'] for c in chans],
                      'rls_2deg': [rls['rls_2deg_outside_after_onset'][c] for c in chans] if rls else None})
    results['paper_tables_6_7'] = paper
    return results


def _aggregate(rows: list[dict[str, Any]]) -> dict[str, Any]:
    det = [r for r in rows if r['detected']]
    delays = [r['delay_s'] for r in det]
    out = {'runs': len(rows), 'detected': len(det), 'detection_rate': len(det) / len(rows),
           'fin_ok': sum(r.get('fin_ok', False) for r in det),
           'direction_ok': sum(r.get('direction_ok', False) for r in det),
           'type_ok': sum(r.get('type_ok', False) for r in det),
           'false_alarms_before_onset': sum(r['false_alarms_before_onset'] for r in rows),
           'median_delay_s': statistics.median(delays) if delays else None,
           'max_delay_s': max(delays) if delays else None}
    typed = [r for r in rows if r.get('right_type_detected')]
    out['right_type_detected'] = len(typed)
    out['right_type_fin_ok'] = sum(r['right_type_fin_ok'] for r in typed)
    out['right_type_median_delay_s'] = (statistics.median(r['right_type_delay_s'] for r in typed)
                                        if typed else None)
    errs = [r['offset_error_deg'] for r in det if 'offset_error_deg' in r]
    out['offset_error_median_deg'] = statistics.median(errs) if errs else None
    shares = [r['outside_after_onset']['roll'] for r in rows if r['outside_after_onset']['roll'] is not None]
    out['roll_outside_after_onset_mean'] = sum(shares) / len(shares) if shares else None
    return out


# -- the whole thing -----------------------------------------------------------------------
def run_suite(suite: Suite, work: Path, out: Path, *, workers: int = 2,
              log: Callable[[str], None] = print) -> dict[str, Any]:
    """Simulate, train, analyze and summarize; write ``out/evaluation.json`` and ``.md``."""
    from rudder_fd.sim.vehicle import load_vehicle
    from rudder_fd.training import Method, train_model

    bags, models = work / 'bags', work / 'models'
    bags.mkdir(parents=True, exist_ok=True)
    models.mkdir(parents=True, exist_ok=True)
    out.mkdir(parents=True, exist_ok=True)
    timings: dict[str, Any] = {}
    start = time.perf_counter()
    all_runs = suite.train + suite.healthy + suite.faults
    for i, run in enumerate(all_runs, 1):
        simulate_run(run, bags)
        log(f'[simulate {i}/{len(all_runs)}] {run.label}')
    timings['simulate_s'] = time.perf_counter() - start
    vehicle = load_vehicle('sailfish210')
    train_bags = [bags / r.label for r in suite.train]
    model_paths: dict[str, Path] = {}
    summaries = {}
    for method in (Method.SVD_LSTM, Method.LSTM, Method.RLS):
        path = models / f'{method.value}.pt'
        log(f'[train] {method.value} ({suite.epochs} epochs)' if method is not Method.RLS else '[train] rls')
        s = train_model(train_bags, path, vehicle, method=method, epochs=suite.epochs, seed=0, progress=False)
        model_paths[method.value] = path
        summaries[method.value] = {'elapsed_s': s.elapsed_s, 'sigma': s.sigma, 'lilliefors_p': s.lilliefors_p,
                                   'validation': s.metrics}
    timings['train'] = summaries
    tasks = []
    for run in suite.healthy:
        for method in model_paths:
            tasks.append((run.label, method, 'cusum'))
        tasks.append((run.label, 'svd-lstm', 'persistence'))
    for run in suite.faults:
        tasks.append((run.label, 'svd-lstm', 'cusum'))
        if run.degrees in suite.persistence_degrees:
            tasks.append((run.label, 'svd-lstm', 'persistence'))
        if run.label in suite.rls_baseline:
            tasks.append((run.label, 'rls', 'cusum'))
    args = [(str(bags / label), str(model_paths[method]), detector, label) for label, method, detector in tasks]
    reports: dict[tuple[str, str, str], dict[str, Any]] = {}
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=workers, mp_context=get_context('spawn')) as pool:
        for i, (key, rep) in enumerate(zip(tasks, pool.map(_analyze_task, args)), 1):
            reports[key] = rep
            log(f'[analyze {i}/{len(tasks)}] {key[0]} {key[1]} {key[2]}: {len(rep["events"])} event(s)')
    timings['analyze_all_s'] = time.perf_counter() - t0
    if suite.speed_run is not None:
        bag = bags / suite.speed_run.label
        decode = min(decode_seconds(bag) for _ in range(2))
        single = _analyze_task((str(bag), str(model_paths['svd-lstm']), 'cusum', suite.speed_run.label))
        timings['speed'] = {'bag': suite.speed_run.label, 'bag_duration_s': single['duration_s'],
                            'rosbags_decode_s': decode, 'analyze_s': single['analyze_s'],
                            'ratio': single['analyze_s'] / decode}
    (work / 'reports.json').write_text(json.dumps([{'key': list(k), 'report': v} for k, v in reports.items()])
                                       + '\n', encoding='utf-8')
    results = summarize(suite, reports, timings)
    results['model_sha256'] = {m: json.loads(p.with_suffix('.json').read_text())['pt_sha256']
                               for m, p in model_paths.items()}
    (out / 'evaluation.json').write_text(json.dumps(results, indent=2) + '\n', encoding='utf-8')
    (out / 'evaluation.md').write_text(markdown(results), encoding='utf-8')
    return results


def _fmt(v: Any, spec: str = '.2f') -> str:
    return '-' if v is None else format(v, spec)


def markdown(r: dict[str, Any]) -> str:
    """The results as markdown tables (README links this file)."""
    lines = [f'# rudder_fd evaluation ({r["suite"]} suite)', '',
             f'Produced by `rudder-fd evaluate{" --quick" if r["suite"] == "quick" else ""}`; '
             f'models trained for {r["epochs"]} epochs on simulated healthy missions '
             '(Sailfish-210). All numbers below are what that run printed into evaluation.json.', '',
             '## Prediction on held-out healthy missions (the paper\'s Table 5)', '',
             '| method | pitch MAE | pitch RMSE | roll MAE | roll RMSE | yaw acc. MAE | yaw acc. RMSE | yaw rate MAE | yaw rate RMSE |',
             '|---|---|---|---|---|---|---|---|---|']
    for method, ch in r['table5'].items():
        cells = []
        for c in ('pitch', 'roll', 'yaw_acc', 'yaw_rate'):
            cells += [_fmt(ch[c]['mae'], '.3f'), _fmt(ch[c]['rmse'], '.3f')]
        lines.append(f'| {method} | ' + ' | '.join(cells) + ' |')
    lines += ['', 'Units: deg (pitch, roll), deg/s^2 (yaw acceleration), deg/s (yaw rate).', '',
              '## Fault detection (SVD-LSTM)', '',
              '| faults / detector | runs | detected | right fin | right fin and direction | right type | median delay (s) | max delay (s) | offset error median (deg) | alarms before onset | right type found (right fin) | its median delay (s) |',
              '|---|---|---|---|---|---|---|---|---|---|---|---|']
    for name, a in r['faults'].items():
        lines.append(f'| {name} | {a["runs"]} | {a["detected"]} | {a["fin_ok"]} | {a["direction_ok"]} | '
                     f'{a["type_ok"]} | {_fmt(a["median_delay_s"])} | {_fmt(a["max_delay_s"])} | '
                     f'{_fmt(a["offset_error_median_deg"], ".1f")} | {a["false_alarms_before_onset"]} | '
                     f'{a["right_type_detected"]} ({a["right_type_fin_ok"]}) | {_fmt(a["right_type_median_delay_s"])} |')
    lines += ['', 'Columns 3-9 judge the first event after the onset; the last two the first event of the true '
              'type (a lost blade first shows as a deflection, then its current gives it away). Delay: from '
              'the true onset. Deflection runs: healthy_survey, onset at 300 s; jam and blade off: '
              'healthy_zigzag, onset at 300 s.', '',
              '## False alarms on healthy missions', '', '| model / detector | events | hours | per hour |',
              '|---|---|---|---|']
    for name, f in r['false_alarms'].items():
        lines.append(f'| {name} | {f["events"]} | {f["hours"]:.2f} | {f["per_hour"]:.2f} |')
    lines += ['', '## The paper\'s per-sample figure (Tables 6-7)', '',
              'Share of samples after the onset whose residual is outside the threshold: ours (adaptive '
              'threshold) and RLS with the empirical 2 deg (2 deg/s) threshold.', '',
              '| run | channels | proposed | RLS, 2 deg |', '|---|---|---|---|']
    for p in r['paper_tables_6_7']:
        prop = ', '.join(_fmt(v, '.1%') for v in p['proposed'])
        rls = ', '.join(_fmt(v, '.1%') for v in p['rls_2deg']) if p['rls_2deg'] else '-'
        lines.append(f'| {p["label"]} ({p["fin"]} {p["direction"]}) | {", ".join(p["channels"])} | {prop} | {rls} |')
    t = r['timings']
    lines += ['', '## Speed', '']
    if 'speed' in t:
        s = t['speed']
        lines.append(f'- analyze of a {s["bag_duration_s"] / 3600:.1f} h bag: {s["analyze_s"]:.1f} s; decoding '
                     f'it with rosbags: {s["rosbags_decode_s"]:.1f} s; ratio {s["ratio"]:.2f} (goal <= 2).')
    for m, s in t['train'].items():
        lines.append(f'- training {m}: {s["elapsed_s"]:.0f} s')
    lines.append('')
    return '\n'.join(lines)
