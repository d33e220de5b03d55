"""The paper's offline baselines (section IV-A), each with VTGNet's frame encoder and command branches:
CNN-FC (images -> FC), CNN-LSTM (images -> 3-layer LSTM -> FC), CNNState-FC (images + motion -> FC)."""

from agents.baselines.cnn_fc import CnnFc, CnnFcConfig
from agents.baselines.cnn_lstm import CnnLstm, CnnLstmConfig
from agents.baselines.cnnstate_fc import CnnStateFc, CnnStateFcConfig

__all__ = ["CnnFc", "CnnFcConfig", "CnnLstm", "CnnLstmConfig", "CnnStateFc", "CnnStateFcConfig"]
