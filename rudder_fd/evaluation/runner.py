"""Running the benchmark: train per vehicle variant, simulate and analyze every run, on all cores,
resumable.

Every result is cached under ``WORK/results`` with a key of the code version (a hash of the
simulator's and of the detection chain's sources), the run (family, seed, fault, duration),
the scenario it flies, the vehicle variant and the model's hash: an interrupted evaluation
resumes where it stopped, and a change of the code, a mission or the model recomputes exactly
what it affects (a family added to ``suite.py`` re-runs the set it joins, and retrains nothing).
Fault and healthy bags are deleted once analyzed (``keep_bags`` keeps them); the training bags
are kept. The results name the code that made them: simulator, chain and the suite's missions.
"""
from __future__ import annotations

import dataclasses
import functools
import hashlib
import inspect
import json
import math
import os
import shutil
import time
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from datetime import datetime, timezone
from multiprocessing import get_context
from pathlib import Path
from typing import Any

from rudder_fd.evaluation import scoring
from rudder_fd.evaluation.suite import (CONFIG_BY_NAME, FAMILIES, FULL_PLANS, LOCKED_FAMILIES, LOCKED_SEED, QUICK_PLANS,
                                        WINDOW_S, Config, Run, fault_runs, healthy_runs, scenario_data, train_runs)

PACKAGE = Path(__file__).resolve().parent.parent
SIM_SOURCES = ('sim', 'vehicle.py', 'fins.py', 'faults.py', 'samples.py', 'bag/writer.py', 'data',
               '../msg_adapters/convert.py')
"""The simulator's code. ``evaluation/suite.py`` is not in it: what a run flies is keyed by its
scenario itself (:func:`run_scenario`), so a new mission family does not retrain the models."""
CHAIN_SOURCES = ('chain', 'training.py', 'analysis.py', 'report.py', 'bag/samples.py', 'bag/reader.py',
                 'bag/salvage.py', 'params.py',
                 'vehicle.py', 'faults.py', 'fins.py', 'samples.py', '../msg_adapters')
TRAIN_SOURCES = ('chain/synchronizer.py', 'chain/denoise.py', 'chain/features.py', 'chain/predictor',
                 'chain/residuals.py', 'chain/threshold.py', 'chain/allocation.py', 'chain/detectors.py',
                 'chain/current_model.py',
                 'training.py', 'bag/samples.py', 'bag/reader.py', 'bag/salvage.py', 'params.py', 'vehicle.py',
                 '../msg_adapters')
"""What a trained model depends on (a change of isolation or diagnosis logic does not retrain);
with :func:`_training_defaults`, the monitor settings training reads."""
SUITE_SOURCES = ('evaluation/suite.py',)
"""The missions of the sets (named in the results and the locked history, in no cache key: the
keys hold the scenarios themselves)."""


def _training_defaults() -> dict[str, Any]:
    """The monitor settings and channels training calibrates with (``training.py`` reads them
    from ``chain/monitor.py``, which is not in :data:`TRAIN_SOURCES`: a change of its isolation
    code does not retrain, a change of these does)."""
    from rudder_fd.chain.monitor import CHANNELS, MonitorConfig

    config = MonitorConfig()
    return {'sensitivity_period_s': config.sensitivity_period_s, 'yaw_rate_window_s': config.yaw_rate_window_s,
            'channels': list(CHANNELS)}


def _relative(path: str, work: Path) -> str:
    """``path`` relative to the work directory (the results name no directory of this machine)."""
    try:
        return str(Path(path).resolve().relative_to(Path(work).resolve()))
    except ValueError:
        return Path(path).name


def source_hash(parts: Sequence[str]) -> str:
    """sha256 over the files of ``parts`` (paths relative to the package), for cache keys."""
    h = hashlib.sha256()
    for part in parts:
        path = (PACKAGE / part).resolve()
        files = sorted(p for p in path.rglob('*') if p.suffix in ('.py', '.yaml')) if path.is_dir() else [path]
        for f in files:
            h.update(f.relative_to(PACKAGE.parent).as_posix().encode())
            h.update(f.read_bytes())
    return h.hexdigest()[:16]


def _run_code() -> str:
    """Hash of what a cached run's result holds beyond the chain's and the simulator's code: the
    worker that simulates, analyzes and reads the commands (:func:`run_task`, :func:`simulate`,
    :func:`_monitor_setup`) and the observability rule whose time it stores
    (:func:`~rudder_fd.evaluation.scoring.observable_time`). The rest of scoring runs on every
    summary, from the cached events, and is in no key: a new scoring rule re-scores at once."""
    h = hashlib.sha256()
    for fn in (run_task, simulate, _monitor_setup, scoring.observable_time):
        h.update(inspect.getsource(fn).encode())
    h.update(repr(scoring.OBSERVABLE_DEG).encode())
    return h.hexdigest()[:16]


def _key(*parts: Any) -> str:
    return hashlib.sha256(json.dumps(parts, sort_keys=True, default=str).encode()).hexdigest()[:20]


def _run_key(codes: tuple[str, str, str], run: Run, config: Config, analyses: Sequence[tuple[str, str]],
             model_shas: dict[str, str], params_key: str | None) -> str:
    """Cache key of one run's result: the simulator's, the chain's and the worker's code
    (:func:`_run_code`), the run, the scenario it flies, its analyses, their models and the
    parameter file."""
    sim_hash, chain_hash, run_code = codes
    return _key('run', sim_hash, chain_hash, run_code, config.name, dataclasses.asdict(run),
                _scenario_key(run, config), list(analyses), model_shas, params_key)


def _cached(path: Path, key: str) -> dict[str, Any] | None:
    try:
        data = json.loads(path.read_text(encoding='utf-8'))
    except (OSError, ValueError):
        return None
    return data if data.get('key') == key else None


def _write_json(path: Path, data: dict[str, Any]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + '.tmp')
    tmp.write_text(json.dumps(data, indent=1) + '\n', encoding='utf-8')
    os.replace(tmp, path)


def _quiet_worker() -> None:
    import warnings

    warnings.filterwarnings('ignore', message=r'.*TorchScript')
    warnings.filterwarnings('ignore', message=r'.*torch\.jit')
    try:
        import torch
        torch.set_num_threads(1)
    except ImportError:
        pass


# -- tasks (run in worker processes) ----------------------------------------------------------------

SIM_STAMP = 'sim_code'
"""File beside a simulated bag's ``truth.json``: the simulator's code hash that made it."""


@functools.lru_cache(maxsize=1)
def _sim_code() -> str:
    return source_hash(SIM_SOURCES)


def run_scenario(run: Run, config: Config):
    """The scenario ``run`` flies on ``config`` (a benchmark family's draw, or a library mission)."""
    from rudder_fd.sim.scenario import load_scenario, scenario_from_dict

    if run.family in FAMILIES:
        return scenario_from_dict(scenario_data(run, config), run.label)
    scenario = load_scenario(run.family).with_duration(run.duration_s).with_roll_control(config.roll_control)
    return dataclasses.replace(scenario, vehicle=config.vehicle)


def _scenario_key(run: Run, config: Config) -> dict[str, Any]:
    """What a cache key holds of the mission a run flies: its seed and its whole scenario."""
    return {'seed': run.seed, 'scenario': run_scenario(run, config).to_dict()}


def simulate(run: Run, config: Config, out: Path) -> Path:
    """Simulate ``run`` on ``config`` into ``out``; a bag already there is kept only if it holds
    this very run (scenario and seed) and was made by this simulator code (:data:`SIM_STAMP`)."""
    from rudder_fd.sim.run import simulate_to_bag

    scenario = run_scenario(run, config)
    truth, stamp = out / 'truth.json', out / SIM_STAMP
    try:
        old = json.loads(truth.read_text())
        made_by = stamp.read_text().strip()
    except (OSError, ValueError):
        old, made_by = {}, None
    if (made_by == _sim_code() and old.get('seed') == run.seed
            and old.get('scenario') == json.loads(json.dumps(scenario.to_dict()))):
        return out
    simulate_to_bag(scenario, run.seed, out, overwrite=True)
    stamp.write_text(_sim_code() + '\n')
    return out



def detection_vehicle(config: Config):
    """The detection vehicle file of a variant: the preset's, with its roll control."""
    from rudder_fd.vehicle import load_vehicle

    v = load_vehicle(config.vehicle)
    return dataclasses.replace(v, controls_roll=config.roll_control,
                               name=config.name if config.roll_control else v.name)


def train_bags_task(args: tuple[str, str, bool]) -> dict[str, Any]:
    """Worker: simulate the training missions of a variant (before any model of it is trained)."""
    config_name, work, quick = args
    config = CONFIG_BY_NAME[config_name]
    bags = [str(simulate(r, config, Path(work) / 'train_bags' / config.name / r.label)) for r in train_runs(quick)]
    return {'config': config_name, 'bags': bags}


def train_task(args: tuple[str, str, bool, str, int]) -> dict[str, Any]:
    """Worker: train one model of a variant on its training missions; return its summary."""
    _quiet_worker()
    from rudder_fd.training import Method, train_model

    config_name, work, quick, method, epochs = args
    config = CONFIG_BY_NAME[config_name]
    work_dir = Path(work)
    bags = [simulate(r, config, work_dir / 'train_bags' / config.name / r.label) for r in train_runs(quick)]
    path = work_dir / 'models' / config.name / f'{method}.pt'
    path.parent.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    s = train_model(bags, path, detection_vehicle(config), method=Method(method), epochs=epochs, seed=0,
                    progress=False, threads=1)      # one thread per worker: the workers fill the cores
    return {'config': config.name, 'method': method, 'path': str(path), 'elapsed_s': time.perf_counter() - start,
            'sigma': s.sigma, 'validation': s.metrics, 'warnings': list(s.warnings)}


def _monitor_setup(params_file: str | None, detector: str):
    """The input options and monitor config of a parameter file (the node's defaults without one)."""
    from rudder_fd.params import input_options, monitor_config, offline_settings

    settings = offline_settings(None if params_file is None else Path(params_file))
    return input_options(settings), monitor_config(settings, detector=detector)


def run_task(args: tuple[Run, str, str, str, dict[str, str], tuple[tuple[str, str], ...], bool, str | None]
             ) -> dict[str, Any]:
    """Worker: simulate one run, analyze it with each (method, detector), score inputs; delete the bag."""
    _quiet_worker()
    import numpy as np

    from rudder_fd.analysis import analyze_bag
    from rudder_fd.bag.reader import open_bag
    from rudder_fd.bag.samples import BagSamples
    from rudder_fd.samples import FinCommandSample

    run, config_name, set_name, work, models, analyses, keep, params_file = args
    config = CONFIG_BY_NAME[config_name]
    bag = Path(work) / 'bags' / set_name / config.name / run.label
    simulate(run, config, bag)
    out: dict[str, Any] = {'label': run.label, 'set': set_name, 'config': config.name, 'run': dataclasses.asdict(run),
                           'analyses': {}}
    try:
        for method, detector in analyses:
            start = time.perf_counter()
            options, monitor_config = _monitor_setup(params_file, detector)
            result = analyze_bag(bag, Path(models[method]), config=monitor_config, options=options, figures=False)
            rep = result.report
            out['analyses'][f'{method}/{detector}'] = {
                'events': rep['events'], 'channels': rep['channels'], 'ticks': rep['ticks'],
                'stale_ticks': rep['stale_ticks'], 'analyze_s': time.perf_counter() - start}
            out['duration_s'] = rep['duration_s']
            out['truth'] = rep['truth']
        truth = (out.get('truth') or [None])[0]
        if truth is not None and truth['type'] in ('jam', 'blade_off'):
            with open_bag(bag) as b:
                options, _ = _monitor_setup(params_file, 'cusum')
                cmds = [(s.t, *s.angles) for s in BagSamples(b, options) if isinstance(s, FinCommandSample)]
            arr = np.array(cmds)
            out['observable_s'] = scoring.observable_time(truth, arr[:, 0], arr[:, 1:])
        elif truth is not None:
            out['observable_s'] = float(truth['onset_s'])
    finally:
        if not keep:
            shutil.rmtree(bag, ignore_errors=True)
    return out


# -- the evaluation -------------------------------------------------------------------------------

@dataclasses.dataclass
class Options:
    """What ``rudder-fd evaluate`` was asked."""

    sets: tuple[str, ...] = ('dev',)
    configs: tuple[str, ...] = tuple(CONFIG_BY_NAME)
    quick: bool = False
    workers: int = 2
    keep_bags: bool = False
    params_file: Path | None = None


def _pool(workers: int) -> ProcessPoolExecutor:
    return ProcessPoolExecutor(max_workers=workers, mp_context=get_context('spawn'))


def _run_all(tasks: list[tuple[Callable[..., Any], Any, Path, str]], workers: int,
             log: Callable[[str], None]) -> list[dict[str, Any]]:
    """Run (function, args, cache path, key) tasks on the pool, skipping cached ones; results in order."""
    results: list[dict[str, Any] | None] = [None] * len(tasks)
    todo = []
    for i, (_, _, path, key) in enumerate(tasks):
        hit = _cached(path, key)
        if hit is not None:
            results[i] = hit['result']
        else:
            todo.append(i)
    if todo:
        log(f'  {len(tasks) - len(todo)} cached, {len(todo)} to run on {workers} worker(s)')
    done = 0
    pool = _pool(workers)
    try:
        pending = {pool.submit(tasks[i][0], tasks[i][1]): i for i in todo}
        while pending:
            finished, _ = wait(pending, return_when=FIRST_COMPLETED)
            for fut in finished:
                i = pending.pop(fut)
                result = fut.result()
                _write_json(tasks[i][2], {'key': tasks[i][3], 'result': result})
                results[i] = result
                done += 1
                if done % 10 == 0 or not pending:
                    log(f'  [{done}/{len(todo)}] {result.get("label", result.get("config"))}')
    except BaseException:
        # interrupted (Ctrl-C, SIGTERM) or a task failed: stop the workers now, keep what is cached
        for proc in list(getattr(pool, '_processes', {}).values()):
            proc.terminate()
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown()
    return [r for r in results if r is not None]


def evaluate(options: Options, work: Path, out: Path, log: Callable[[str], None] = print) -> dict[str, Any]:
    """Train, simulate, analyze, score; write ``out/evaluation.json`` and ``out/evaluation.md``."""
    from rudder_fd.evaluation.markdown import markdown

    import signal

    def _terminate(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt

    if signal.getsignal(signal.SIGTERM) in (signal.SIG_DFL, None):
        signal.signal(signal.SIGTERM, _terminate)        # SIGTERM stops the workers as Ctrl-C does
    work, out = Path(work), Path(out)
    for d in (work, out):
        d.mkdir(parents=True, exist_ok=True)
    sim_hash, chain_hash, train_hash = source_hash(SIM_SOURCES), source_hash(CHAIN_SOURCES), source_hash(TRAIN_SOURCES)
    run_code = _run_code()
    params_file = None if options.params_file is None else str(Path(options.params_file).resolve())
    if params_file is not None:
        from rudder_fd.params import offline_settings

        offline_settings(Path(params_file))                     # checked now: one line, before any work
        params_key = hashlib.sha256(Path(params_file).read_bytes()).hexdigest()[:16]
    else:
        params_key = None
    plans = QUICK_PLANS if options.quick else FULL_PLANS
    epochs = 15 if options.quick else 500
    configs = [CONFIG_BY_NAME[c] for c in options.configs]
    methods = ('svd-lstm', 'lstm', 'rls') if not options.quick else ('svd-lstm', 'rls')
    table5_config = configs[0].name
    log(f'[train] {len(configs)} vehicle variant(s), {epochs} epochs')
    bag_tasks = [(train_bags_task, (c.name, str(work), options.quick),
                  work / 'results' / 'train_bags' / f'{c.name}.json',
                  # SIM_STAMP: bags made before the stamp existed are made (stamped) here, once
                  _key('train bags', sim_hash, SIM_STAMP, c.name, options.quick,
                       [_scenario_key(r, c) for r in train_runs(options.quick)])) for c in configs]
    _run_all(bag_tasks, options.workers, log)       # first, so no two trainings simulate the same bag
    train_tasks = []
    for c in configs:
        for method in (methods if c.name == table5_config else ('svd-lstm',)):
            key = _key('train', sim_hash, train_hash, _training_defaults(), c.name, method, epochs, options.quick,
                       [dataclasses.asdict(r) for r in train_runs(options.quick)],
                       [_scenario_key(r, c) for r in train_runs(options.quick)])
            train_tasks.append((train_task, (c.name, str(work), options.quick, method, epochs),
                                work / 'results' / 'train' / c.name / f'{method}.json', key))
    trained = _run_all(train_tasks, options.workers, log)
    models: dict[str, dict[str, str]] = {}
    model_sha: dict[str, dict[str, str]] = {}
    for t in trained:
        models.setdefault(t['config'], {})[t['method']] = t['path']
        meta = json.loads(Path(t['path']).with_suffix('.json').read_text())
        model_sha.setdefault(t['config'], {})[t['method']] = meta['pt_sha256']
    results: dict[str, Any] = {'suite': 'quick' if options.quick else 'full', 'epochs': epochs,
                               'window_s': WINDOW_S, 'sim_code': sim_hash, 'chain_code': chain_hash,
                               'run_code': run_code,
                               'suite_code': source_hash(SUITE_SOURCES),
                               'training': [{**t, 'path': _relative(t['path'], work)} for t in trained],
                               'sets': {}}
    for set_name in options.sets:
        plan = plans[set_name]
        tasks = []
        for c in configs:
            for run in fault_runs(set_name, plan) + healthy_runs(set_name, plan):
                analyses: list[tuple[str, str]] = [('svd-lstm', 'cusum')]
                if c.name == table5_config and run.kind == 'healthy':
                    analyses += [(m, 'cusum') for m in methods if m != 'svd-lstm']
                if c.name == table5_config and run.kind == 'deflection' and run.degrees == 15.0:
                    analyses.append(('svd-lstm', 'persistence'))
                key = _run_key((sim_hash, chain_hash, run_code), run, c, analyses,
                               {m: model_sha[c.name][m] for m, _ in analyses}, params_key)
                tasks.append((run_task, (run, c.name, set_name, str(work), models[c.name], tuple(analyses),
                                         options.keep_bags, params_file),
                              work / 'results' / set_name / c.name / f'{run.label}.json', key))
        log(f'[{set_name}] {len(tasks)} runs on {len(configs)} vehicle variant(s)')
        done = _run_all(tasks, options.workers, log)
        results['sets'][set_name] = summarize_set(set_name, done, configs, table5_config)
        results['sets'][set_name]['run_date'] = datetime.now(timezone.utc).strftime('%Y-%m-%d')
    history_path = out / 'evaluation.json'
    results['locked_history'] = _locked_history(history_path, results, options, log)
    _write_json(history_path, results)
    (out / 'evaluation.md').write_text(markdown(results), encoding='utf-8')
    return results


def _locked_history(path: Path, results: dict[str, Any], options: Options,
                    log: Callable[[str], None] = print) -> list[dict[str, Any]]:
    """Every dated locked run so far (the locked set is run to report; each run is recorded).

    The list lives in the report ``path`` (``OUT/evaluation.json``) it extends: a locked run
    written where there is none, or an unreadable one, starts a new list, and says so."""
    try:
        history = list(json.loads(path.read_text(encoding='utf-8')).get('locked_history', []))
        found = True
    except (OSError, ValueError):
        history, found = [], False
    if 'locked' in results['sets'] and not options.quick:
        if not found:
            log(f'[locked] warning: no readable earlier report at {path}: its list of locked runs '
                f'starts with this one (write to the folder of the previous report to extend it)')
        history.append({'date': results['sets']['locked']['run_date'], 'chain_code': results['chain_code'],
                        'sim_code': results['sim_code'], 'suite_code': results['suite_code'],
                        'configs': list(options.configs),
                        'locked_seed': LOCKED_SEED, 'locked_families': list(LOCKED_FAMILIES)})
    return history


def summarize_set(set_name: str, done: list[dict[str, Any]], configs: Sequence[Config],
                  table5_config: str) -> dict[str, Any]:
    """Scores of one set, per vehicle variant and fault class."""
    out: dict[str, Any] = {'configs': {}}
    for c in configs:
        mine = [d for d in done if d['config'] == c.name]
        groups: dict[str, list[dict[str, Any]]] = {}
        persistence: list[dict[str, Any]] = []
        for d in mine:
            run = Run(**d['run'])
            if run.kind == 'healthy':
                continue
            truth = d['truth'][0]
            ours = d['analyses']['svd-lstm/cusum']
            row = scoring.score_fault_run(run, truth, ours['events'], d.get('observable_s'), WINDOW_S)
            name = f'deflection {run.degrees:g} deg' if run.kind == 'deflection' else run.kind
            groups.setdefault(name, []).append(row)
            if 'svd-lstm/persistence' in d['analyses']:
                persistence.append(scoring.score_fault_run(run, truth, d['analyses']['svd-lstm/persistence']['events'],
                                                           d.get('observable_s'), WINDOW_S))
        faults = {name: scoring.aggregate(rows) for name, rows in sorted(groups.items(), key=lambda kv: _order(kv[0]))}
        every = [r for rows in groups.values() for r in rows]
        healthy = [{'label': d['label'], 'duration_s': d['duration_s'],
                    'events': d['analyses']['svd-lstm/cusum']['events']} for d in mine if d['run']['kind'] == 'healthy']
        entry: dict[str, Any] = {'faults': faults, 'all_faults': scoring.aggregate(every),
                                 'false_alarms': scoring.false_alarms(healthy)}
        if persistence:
            entry['persistence_15deg'] = scoring.aggregate(persistence)
        if c.name == table5_config:
            entry['table5'] = _table5([d for d in mine if d['run']['kind'] == 'healthy'])
        out['configs'][c.name] = entry
    return out


def _order(name: str) -> tuple[int, float]:
    if name.startswith('deflection'):
        return (0, -float(name.split()[1]))
    return ({'loss_of_effectiveness': 1, 'blade_off': 2, 'jam': 3}.get(name, 4), 0.0)


def _table5(healthy: list[dict[str, Any]]) -> dict[str, Any]:
    """MAE / RMSE per channel on the healthy missions for every method analyzed (the paper's Table 5)."""
    table: dict[str, Any] = {}
    keys = sorted({k for d in healthy for k in d['analyses']})
    for key in keys:
        rows = [d['analyses'][key] for d in healthy if key in d['analyses']]
        ticks = [r['ticks'] for r in rows]
        method = key.split('/')[0]
        table[method] = {}
        for ch in ('pitch', 'roll', 'yaw_acc', 'yaw_rate'):
            n = sum(ticks)
            mae = sum(r['channels'][ch]['mae'] * t for r, t in zip(rows, ticks)) / n
            rmse = math.sqrt(sum(r['channels'][ch]['rmse'] ** 2 * t for r, t in zip(rows, ticks)) / n)
            table[method][ch] = {'mae': mae, 'rmse': rmse, 'unit': rows[0]['channels'][ch]['unit']}
    return table
