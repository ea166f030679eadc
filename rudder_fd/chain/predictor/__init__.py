"""Predictor of pitch, roll and yaw angular acceleration from the moment-equation regressors.

The paper's SVD-LSTM (section 3.2, Table 3) and its Table 5 baselines: the same LSTM on raw
features and recursive least squares. All three save to a TorchScript ``.pt`` plus ``.json``
pair and load into one :class:`LoadedModel` interface the monitor uses.
"""
from __future__ import annotations

from rudder_fd.chain.predictor.dataset import TARGET_NAMES, ChannelMetrics, Segment
from rudder_fd.chain.predictor.lstm import EpochReport, LstmConfig, TrainResult, WindowLSTM, train_lstm
from rudder_fd.chain.predictor.model_file import FORMAT_VERSION, LoadedModel, load_model, save_model
from rudder_fd.chain.predictor.rls import AffineModel, RlsFit, RlsModel

__all__ = [
    'AffineModel', 'ChannelMetrics', 'EpochReport', 'FORMAT_VERSION', 'LoadedModel',
    'LstmConfig', 'RlsFit', 'RlsModel', 'Segment', 'TARGET_NAMES', 'TrainResult', 'WindowLSTM',
    'load_model', 'save_model', 'train_lstm',
]
