"""Model files: a TorchScript ``.pt`` and its ``.json`` metadata beside it.

``save_model`` scripts the predictor (LSTM or the RLS baseline as an affine module) and writes
``name.pt`` plus ``name.json``. The caller supplies the deployment metadata (vehicle, rate_hz,
method, threshold calibration, provenance ...); this module adds what it owns: format version,
architecture, normalization, feature and target names, window, torch version and the sha256 of
the ``.pt``. ``load_model`` checks all of that before a monitor uses the model and raises
:class:`~rudder_fd.errors.ModelError` with one line naming the file and the offending key.
"""
from __future__ import annotations

import copy
import hashlib
import io
import json
import os
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch

from rudder_fd.errors import ModelError
from rudder_fd.chain.predictor.dataset import TARGET_NAMES
from rudder_fd.chain.predictor.kernel import lstm_window
from rudder_fd.chain.predictor.lstm import TrainResult, WindowLSTM
from rudder_fd.chain.predictor.rls import RlsModel

FORMAT_VERSION = 1
"""Version of the .pt / .json layout written by :func:`save_model`."""
KNOWN_FORMAT_VERSIONS = (1,)
LSTM_METHODS = ('svd-lstm', 'lstm')
RLS_METHODS = ('rls',)
OWN_KEYS = ('format_version', 'architecture', 'normalization', 'feature_names', 'target_names',
            'window', 'torch_version', 'pt_sha256')
REQUIRED_KEYS = OWN_KEYS + ('method',)
_JIT_DEPRECATION = r'`torch\.jit\.\w+` is deprecated'


def _jsonable(value: Any) -> Any:
    """``value`` as it reads back from JSON (tuples -> lists, numpy -> python)."""
    def default(obj: Any) -> Any:
        if isinstance(obj, np.ndarray):
            return obj.tolist()
        if isinstance(obj, np.generic):
            return obj.item()
        raise TypeError(f'{type(obj).__name__} is not JSON serializable')
    return json.loads(json.dumps(value, default=default))


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _show(value: Any) -> str:
    return repr(tuple(value)) if isinstance(value, list) else repr(value)


def _mismatch(key: str, actual: Any, wanted: Any) -> str:
    """One-line description of ``metadata[key] != wanted`` (long lists: first difference)."""
    if isinstance(actual, list) and isinstance(wanted, list) and max(len(actual), len(wanted)) > 6:
        i = next((k for k, (a, b) in enumerate(zip(actual, wanted)) if a != b),
                 min(len(actual), len(wanted)))
        got = repr(actual[i]) if i < len(actual) else 'nothing'
        exp = repr(wanted[i]) if i < len(wanted) else 'nothing'
        return (f'{key} has {len(actual)} entries, expected {len(wanted)}; first difference at '
                f'index {i}: {got}, expected {exp}')
    return f'{key} is {_show(actual)}, expected {_show(wanted)}'


def _describe(obj: TrainResult | WindowLSTM | RlsModel,
              metadata: Mapping[str, Any]) -> tuple[torch.nn.Module, dict[str, Any]]:
    """Module to script and the metadata this module owns, for each kind of predictor."""
    if isinstance(obj, TrainResult):
        module: torch.nn.Module = obj.module
        names: Any = obj.feature_names
        extra: dict[str, Any] = {'training': {
            'config': obj.config.as_dict(), 'best_epoch': obj.best_epoch,
            'n_train_windows': obj.n_train_windows, 'n_val_windows': obj.n_val_windows,
            'val_metrics': {m.name: {'mae': m.mae, 'rmse': m.rmse} for m in obj.metrics},
            'warnings': list(obj.warnings), 'elapsed_s': obj.elapsed_s,
            'restart_val_loss': list(obj.restart_val_loss)}}
    elif isinstance(obj, WindowLSTM):
        module, names, extra = obj, metadata.get('feature_names'), {}
        if names is None:
            raise ValueError('saving a bare WindowLSTM needs metadata["feature_names"]')
    elif isinstance(obj, RlsModel):
        if not obj.fitted:
            raise ValueError('RlsModel is not fitted')
        module, names = obj.to_module(), obj.feature_names
        extra = {'rls': {'forgetting': obj.forgetting, 'delta': obj.delta,
                         'theta': obj.theta.tolist(), 'bias': obj.bias.tolist()}}
    else:
        raise TypeError(f'cannot save a {type(obj).__name__}; expected TrainResult, '
                        'WindowLSTM or RlsModel')
    method = metadata.get('method', 'rls' if isinstance(obj, RlsModel) else None)
    allowed = RLS_METHODS if isinstance(obj, RlsModel) else LSTM_METHODS
    if method not in allowed:
        raise ValueError(f'metadata["method"] is {method!r}, expected one of {allowed}')
    if isinstance(module, WindowLSTM):
        arch = {'type': 'lstm', 'input_size': module.n_features,
                'hidden_size': module.lstm.hidden_size, 'num_layers': module.lstm.num_layers,
                'output_size': len(TARGET_NAMES), 'dtype': 'float32'}
        norm = {k: getattr(module, k).tolist() for k in ('x_mean', 'x_std', 'y_mean', 'y_std')}
    else:
        arch = {'type': 'affine', 'input_size': module.n_features,
                'output_size': len(TARGET_NAMES), 'dtype': 'float64'}
        norm = None
    own = {'format_version': FORMAT_VERSION, 'method': method, 'architecture': arch,
           'normalization': norm, 'feature_names': list(names),
           'target_names': list(TARGET_NAMES), 'window': module.window,
           'torch_version': torch.__version__, **extra}
    if len(own['feature_names']) != module.n_features:
        raise ValueError(f'{len(own["feature_names"])} feature names for a model of '
                         f'{module.n_features} features')
    return module, own


def save_model(path: Path, result_or_module: TrainResult | WindowLSTM | RlsModel,
               metadata: Mapping[str, Any]) -> dict[str, Any]:
    """Write ``path`` (TorchScript) and ``path.with_suffix('.json')`` (metadata).

    Parameters
    ----------
    path : Path
        Target ``.pt`` file; its directory must exist. Both files are replaced atomically.
    result_or_module : TrainResult, WindowLSTM or RlsModel
        What to save; an RLS model is saved as an :class:`AffineModel`.
    metadata : mapping
        The caller's keys (JSON-serializable): at least ``method`` (``'svd-lstm'`` or
        ``'lstm'`` for an LSTM, ``'rls'`` for RLS, the default there), usually ``vehicle``,
        ``rate_hz``, threshold calibration and provenance. A key this function owns (see
        :data:`OWN_KEYS`) may be given only with the same value.

    Returns
    -------
    dict
        The metadata as written.

    Raises
    ------
    ValueError
        Unknown ``method``, conflicting keys, or a path ending in ``.json``.
    """
    path = Path(path)
    if path.suffix != '.pt':
        raise ValueError(f"model path must end in '.pt', got '{path}'")
    caller = _jsonable(dict(metadata))
    module, own = _describe(result_or_module, caller)
    own = _jsonable(own)
    for key, value in own.items():
        if key in caller and caller[key] != value:
            raise ValueError(f'metadata[{key!r}] is {_show(caller[key])}, but the model has '
                             f'{_show(value)}')
    scripted_source = copy.deepcopy(module).eval()
    buffer = io.BytesIO()
    with warnings.catch_warnings():
        warnings.filterwarnings('ignore', message=_JIT_DEPRECATION)
        torch.jit.save(torch.jit.script(scripted_source), buffer)
    data = buffer.getvalue()
    meta = {**caller, **own, 'pt_sha256': _sha256(data)}
    json_path = path.with_suffix('.json')
    for target, payload in ((path, data),
                            (json_path, (json.dumps(meta, indent=2) + '\n').encode('utf-8'))):
        tmp = target.with_name(target.name + '.tmp')
        tmp.write_bytes(payload)
        os.replace(tmp, target)
    return meta


class LoadedModel:
    """A verified model ready for the monitor (same interface for LSTM and RLS).

    Attributes
    ----------
    path : Path
    metadata : dict
        The parsed ``.json`` (JSON types: lists, not tuples).
    feature_names, target_names : tuple of str
    window : int
        ``W``; :meth:`predict_window` accepts 1..W rows.
    method : str
    """

    def __init__(self, path: Path, module: torch.jit.ScriptModule, metadata: dict[str, Any],
                 num_threads: int = 1) -> None:
        self.path = path
        self.metadata = metadata
        self.feature_names = tuple(metadata['feature_names'])
        self.target_names = tuple(metadata['target_names'])
        self.window = int(metadata['window'])
        self.method = str(metadata['method'])
        self._module = module
        self._threads = int(num_threads)
        self._dtype = torch.float64 if metadata['architecture'].get('dtype') == 'float64' \
            else torch.float32
        np_dtype = np.float64 if self._dtype == torch.float64 else np.float32
        n_feat = len(self.feature_names)
        self._buf = np.zeros((1, self.window, n_feat), dtype=np_dtype)
        self._tensor = torch.from_numpy(self._buf)
        self._views = [self._tensor[:, self.window - n:] for n in range(self.window + 1)]
        state = {k: v.detach().double().numpy().copy() for k, v in module.state_dict().items()}
        if metadata['architecture'].get('type') == 'lstm':
            self._lstm_args: tuple[np.ndarray, ...] | None = (
                state['x_mean'], state['x_std'], state['lstm.weight_ih_l0'],
                state['lstm.weight_hh_l0'], state['lstm.bias_ih_l0'] + state['lstm.bias_hh_l0'],
                state['head.weight'], state['head.bias'], state['y_mean'], state['y_std'])
            lstm_window(np.zeros((1, n_feat)), *self._lstm_args)
        else:
            self._lstm_args = None
            self._theta = state['theta']
            self._bias = state['bias']

    def _threads_ok(self) -> None:
        if torch.get_num_threads() != self._threads:
            torch.set_num_threads(self._threads)

    def _check_window(self, x: np.ndarray) -> int:
        if x.ndim != 2 or x.shape[1] != self._buf.shape[2] or not 1 <= x.shape[0] <= self.window:
            raise ValueError(f'window has shape {x.shape}, expected (1..{self.window}, '
                             f'{self._buf.shape[2]})')
        return x.shape[0]

    def predict_window(self, x: np.ndarray) -> np.ndarray:
        """Predict the targets at the last step of one window (the 10 Hz path).

        LSTM models run :func:`~rudder_fd.chain.predictor.kernel.lstm_window` (numba, float64, one
        thread) on the weights of the loaded TorchScript module; RLS models evaluate
        ``theta x_last + b``. :meth:`predict_window_torch` is the TorchScript reference.

        Parameters
        ----------
        x : (W', F) ndarray
            Feature rows in physical units, oldest first, ``1 <= W' <= W`` (shorter during
            warm-up). RLS models use the last row only.

        Returns
        -------
        (3,) float64 ndarray
            Pitch (rad), roll (rad), yaw angular acceleration (rad/s^2).
        """
        self._check_window(x)
        if self._lstm_args is None:
            return self._theta @ np.asarray(x[-1], dtype=np.float64) + self._bias
        return lstm_window(np.ascontiguousarray(x, dtype=np.float64), *self._lstm_args)

    def predict_window_torch(self, x: np.ndarray) -> np.ndarray:
        """:meth:`predict_window` through the TorchScript module (inference mode, 1 thread)."""
        n = self._check_window(x)
        self._buf[0, self.window - n:] = x
        self._threads_ok()
        with torch.inference_mode():
            out = self._module(self._views[n])
        return out.numpy()[0].astype(np.float64)

    def predict_batch(self, x: np.ndarray, chunk: int = 8192) -> np.ndarray:
        """Offline prediction of many windows.

        Parameters
        ----------
        x : (B, W', F) ndarray
            Windows of equal length ``1 <= W' <= W``.
        chunk : int
            Windows per forward pass (bounds memory).

        Returns
        -------
        (B, 3) float64 ndarray
        """
        x = np.asarray(x)
        if x.ndim != 3 or x.shape[2] != self._buf.shape[2] or not 1 <= x.shape[1] <= self.window:
            raise ValueError(f'windows have shape {x.shape}, expected (B, 1..{self.window}, '
                             f'{self._buf.shape[2]})')
        self._threads_ok()
        out = np.empty((x.shape[0], len(self.target_names)))
        with torch.inference_mode():
            for start in range(0, x.shape[0], chunk):
                xb = torch.from_numpy(np.ascontiguousarray(x[start:start + chunk])).to(self._dtype)
                out[start:start + xb.shape[0]] = self._module(xb).double().numpy()
        return out

    def sensitivity(self, x: np.ndarray) -> np.ndarray:
        """Jacobian of the outputs w.r.t. the last step's features, by autograd.

        Used for the sensor-accuracy term of the adaptive threshold (Eq. 14-16):
        ``Delta y_max = sum_i |d y / d x_i| kappa_i``.

        Parameters
        ----------
        x : (W', F) ndarray
            One window, physical units, as for :meth:`predict_window`.

        Returns
        -------
        (3, F) float64 ndarray
            ``J[k, i] = d y_k / d x_i`` at the last step (target units per feature unit).
        """
        self._check_window(x)
        self._threads_ok()
        n_out = len(self.target_names)
        # One backward pass: copy k of the window only feeds output k, so the gradient of
        # the diagonal's sum w.r.t. copy k is row k of the Jacobian.
        xt = torch.tensor(np.broadcast_to(np.asarray(x), (n_out,) + x.shape), dtype=self._dtype,
                          requires_grad=True)
        out = self._module(xt)
        (grad,) = torch.autograd.grad(out.diagonal().sum(), xt)
        return grad[:, -1].double().numpy()


def _fail(path: Path, what: str) -> ModelError:
    return ModelError(f"model '{path}': {what}")


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f'{type(exc).__name__}: {text[0] if text else ""}'


def load_model(path: Path, *, expect: Mapping[str, Any] | None = None,
               num_threads: int = 1) -> LoadedModel:
    """Load and verify a model written by :func:`save_model`.

    Parameters
    ----------
    path : Path
        The ``.pt`` file; its ``.json`` sits beside it.
    expect : mapping, optional
        Keys whose metadata value must equal the given one, e.g.
        ``{'feature_names': names, 'rate_hz': 10.0, 'vehicle': 'sailfish210'}``.
    num_threads : int
        torch intra-op threads the predictions run on (set process-wide on each call when it
        differs; 1 keeps the 10 Hz path cheap and leaves the other core alone).

    Returns
    -------
    LoadedModel

    Raises
    ------
    ModelError
        One line naming the file and what is wrong: missing file, unreadable JSON, missing
        keys, unknown format version, sha256 mismatch (corrupted or edited ``.pt``), an
        ``expect`` mismatch, or TorchScript that does not load.
    """
    path = Path(path)
    json_path = path.with_suffix('.json')
    if not path.is_file():
        raise _fail(path, 'file not found')
    if not json_path.is_file():
        raise _fail(path, f"metadata file '{json_path}' not found")
    try:
        meta = json.loads(json_path.read_text(encoding='utf-8'))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise _fail(path, f"metadata '{json_path}' unreadable ({_first_line(exc)})") from None
    if not isinstance(meta, dict):
        raise _fail(path, f"metadata '{json_path}' is not a JSON object")
    if 'format_version' in meta and meta['format_version'] not in KNOWN_FORMAT_VERSIONS:
        raise _fail(path, f"format_version is {meta['format_version']!r}, this rudder_fd reads "
                          f'{", ".join(map(str, KNOWN_FORMAT_VERSIONS))}')
    missing = [k for k in REQUIRED_KEYS if k not in meta]
    if missing:
        raise _fail(path, f"metadata lacks {', '.join(repr(k) for k in missing)}")
    arch = meta['architecture'].get('type') if isinstance(meta['architecture'], dict) else None
    methods = {'lstm': LSTM_METHODS, 'affine': RLS_METHODS}.get(arch)
    if methods is None:
        raise _fail(path, f"architecture type is {arch!r}, expected 'lstm' or 'affine'")
    if meta['method'] not in methods:
        raise _fail(path, f"method is {meta['method']!r}, expected one of {methods} for a "
                          f'{arch} model')
    data = path.read_bytes()
    digest = _sha256(data)
    if digest != meta['pt_sha256']:
        raise _fail(path, f"sha256 is {digest[:16]}..., metadata says {str(meta['pt_sha256'])[:16]}"
                          '... (file corrupted or replaced)')
    for key, wanted in (expect or {}).items():
        wanted_json = _jsonable(wanted)
        if key not in meta:
            raise _fail(path, f'metadata has no {key!r}, expected {_show(wanted_json)}')
        if meta[key] != wanted_json:
            raise _fail(path, _mismatch(key, meta[key], wanted_json))
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings('ignore', message=_JIT_DEPRECATION)
            module = torch.jit.load(io.BytesIO(data), map_location='cpu')
    except Exception as exc:  # torch raises RuntimeError and friends for bad archives
        raise _fail(path, f'TorchScript does not load ({_first_line(exc)})') from None
    module.eval()
    n_feat = int(module.n_features)
    if n_feat != len(meta['feature_names']) or int(module.window) != int(meta['window']):
        raise _fail(path, f"module has {n_feat} features and window {int(module.window)}, "
                          f"metadata {len(meta['feature_names'])} and {meta['window']}")
    return LoadedModel(path, module, meta, num_threads)
