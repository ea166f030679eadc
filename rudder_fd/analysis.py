"""Offline analysis of a bag: the streaming monitor over every sample, then a report.

The same :class:`~rudder_fd.chain.monitor.Monitor` the ROS node runs is driven sample by sample, so
the events here are the events the node would publish for the same bag.
"""
from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rudder_fd.bag.reader import open_bag
from msg_adapters.validate import InputOptions
from rudder_fd.bag.samples import BagSamples, default_inputs
from rudder_fd.errors import ModelError, VehicleError
from rudder_fd.chain.features import FEATURE_NAMES, TARGETS
from rudder_fd.chain.monitor import Monitor, MonitorConfig
from rudder_fd.report import REPORT_FORMAT, TickLog, channel_stats, write_figures, write_report
from rudder_fd.vehicle import DetectionVehicle, vehicle_from_dict

DEFAULT_MODEL_NAME = 'sailfish210.pt'


def default_model_path() -> Path:
    """The shipped default model.

    Looked up in the package's share directory (``share/rudder_fd/models``, found through the
    ament index as ``get_package_share_directory`` does), then in ``models/`` of the source
    tree (an editable install has no share directory), then under ``sys.prefix``.
    """
    candidates = []
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
    except ImportError:
        pass
    else:
        try:
            candidates.append(Path(get_package_share_directory('rudder_fd')) / 'models' / DEFAULT_MODEL_NAME)
        except (PackageNotFoundError, ValueError, OSError):   # OSError: AMENT_PREFIX_PATH unset
            pass
    candidates.append(Path(__file__).resolve().parent.parent / 'models' / DEFAULT_MODEL_NAME)
    candidates.append(Path(sys.prefix) / 'share' / 'rudder_fd' / 'models' / DEFAULT_MODEL_NAME)
    return next((c for c in candidates if c.is_file()), candidates[-1])


def load_monitor_model(path: Path | None, rate_hz: float = 10.0):
    """Load a model (default: the shipped one), checking it fits this monitor; return (model, vehicle).

    The vehicle is the detection vehicle record stored in the model at training.
    """
    from rudder_fd.chain.predictor import load_model

    path = default_model_path() if path is None else Path(path)
    if not path.is_file():
        raise ModelError(f"model {str(path)!r} does not exist (train one with 'rudder-fd train')")
    model = load_model(path, expect={'rate_hz': rate_hz, 'feature_names': list(FEATURE_NAMES),
                                     'target_names': list(TARGETS)})
    for key in ('threshold', 'cusum', 'allocation', 'vehicle'):
        if key not in model.metadata:
            raise ModelError(f"model {str(path)!r}: metadata has no {key!r}; it was not made by this "
                             "rudder_fd's 'rudder-fd train' (retrain it)")
    return model, model_vehicle(model.metadata, path)


def model_vehicle(metadata: dict[str, Any], path: Path | str) -> DetectionVehicle:
    """The detection vehicle record a model stores; ModelError when it is missing or broken."""
    data = metadata.get('vehicle')
    if not isinstance(data, dict):
        raise ModelError(f"model {str(path)!r}: its metadata names the vehicle {data!r} but not its record; "
                         "it was made by an older rudder_fd (retrain it with 'rudder-fd train --vehicle FILE')")
    try:
        return vehicle_from_dict(data, f'{Path(path).name} (stored vehicle)')
    except VehicleError as exc:
        raise ModelError(f'model {str(path)!r}: {exc}') from None


@dataclass(frozen=True)
class AnalysisResult:
    """A report (the report.json content) and the tick arrays behind it."""

    report: dict[str, Any]
    ticks: dict[str, Any]


def analyze_bag(bag_path: Path, model_path: Path | None = None, *, config: MonitorConfig | None = None,
                out_dir: Path | None = None, figures: bool = True, model: Any = None,
                options: InputOptions | None = None, namespace: str = '/') -> AnalysisResult:
    """Run the monitor over ``bag_path``; write report.json (and figures) into ``out_dir`` if given.

    ``options`` / ``namespace``: the inputs as the node reads them (default: its default
    parameters); ``config`` defaults to the monitor settings of those parameters.
    """
    options = options if options is not None else default_inputs()
    config = config if config is not None else MonitorConfig(inputs=options.inputs)
    if set(config.inputs) != set(options.inputs):
        raise ValueError('analyze_bag: config.inputs and the input options disagree')
    if model is None:
        model, vehicle = load_monitor_model(model_path, config.rate_hz)
    else:
        vehicle = model_vehicle(model.metadata, getattr(model, 'path', ''))
    log = TickLog()
    monitor = Monitor(model, vehicle, config, on_tick=log.append)
    trained_inputs = model.metadata.get('inputs', list(config.inputs))
    if 'current' in config.inputs and 'current' not in trained_inputs:
        raise ModelError(f"model {Path(getattr(model, 'path', model_path or '')).name!r} was trained without fin "
                         'currents; set current_topic: "" in the parameter file')
    with open_bag(bag_path) as bag:
        samples = BagSamples(bag, options, namespace)
        step = monitor.step
        for sample in samples:
            step(sample)
        truth = bag.truth()
        duration = bag.duration_s
        damage = bag.damage
        dropped = dict(samples.dropped)
        dropped_by_reason = samples.dropped_by_reason()
    arrays = log.arrays()
    faults = (truth or {}).get('faults') or []
    onsets = sorted(f['onset_s'] for f in faults if 'onset_s' in f)
    events = [e.to_dict() for e in monitor.events]
    final = monitor.diagnosis
    counters = monitor.sync.counters
    report: dict[str, Any] = {
        'format': REPORT_FORMAT,
        'bag': Path(bag_path).name,
        'model': Path(getattr(model, 'path', model_path or '')).name,
        'method': model.metadata.get('method'),
        'detector': config.detector.value,
        'duration_s': duration,
        'rate_hz': config.rate_hz,
        'ticks': int(arrays['t'].size),
        'channels': channel_stats(arrays, onsets[0] if onsets else None),
        'events': events,
        'final': {'status': final.status.value, 'level': final.level.value, 'action': final.action,
                  'fault': final.fault.to_dict() if final.fault is not None else None,
                  'stale': list(final.stale)},
        'stale_ticks': int((arrays['status'] == 'STALE').sum()) if arrays['t'].size else 0,
        'warmup_ticks': int((arrays['status'] == 'WARMUP').sum()) if arrays['t'].size else 0,
        'inputs': list(config.inputs),
        'checks_off': list(monitor.checks_off),
        'dropped_messages': dropped,
        'dropped_by_reason': dropped_by_reason,
        'rejected_nonfinite': dict(counters.rejected_nonfinite),
        'truth': faults if truth is not None else None,
        'bag_damage': damage,
    }
    if out_dir is not None:
        out_dir = Path(out_dir)
        out_dir.mkdir(parents=True, exist_ok=True)
        write_report(out_dir / 'report.json', report)
        if figures:
            write_figures(out_dir, arrays, events, onsets, Path(bag_path).name)
    return AnalysisResult(report, arrays)
