"""VTGNet's trajectory generator (one per command branch), after the authors' released ``TrajGenerator``.

features f_i [B,12,512] and standardised motions m [B,12,3]:

1. balance module F_b: m -> f_m [B,12,128]
2. attention: FC 12*640 -> 1024 -> 512 -> 128 -> 12 (BN + ReLU between, BN + softmax last): a [B,12]
3. the attention scales the image features only: LSTM input <g a_k f_i^k, f_m^k> [B,12,640], with
   the gain g = ``attention_gain`` (1 in the paper)
4. 3-layer LSTM (256) -> outputs h [B,12,256]
5. trajectory head (FC 256-128-66) reads the last output h_12;
   log-variance head (same shape) reads the attention-weighted sum sum_k a_k h_k.

The ablations switch parts off (``Variant``): M1 drops the log-variance head, M2 also the attention
(the LSTM reads <f_i, f_m> directly), M3 feeds image and motion features to two separate LSTMs whose
last outputs are concatenated for the trajectory head.
"""

from __future__ import annotations

import torch
from torch import nn

from agents.trajectory.layers import balance_module, mlp
from agents.trajectory.output import TrajectoryOutput
from agents.trajectory.spec import FUTURE_POINTS, PAST_FRAMES, VALUES
from agents.vtgnet.config import VTGNetConfig
from agents.vtgnet.variant import Variant


class VTGNetGenerator(nn.Module):
    def __init__(self, cfg: VTGNetConfig, variant: Variant):
        super().__init__()
        self.variant = variant
        self.attention_gain = cfg.attention_gain
        fi, fm, hid = cfg.feature_dim, cfg.motion_dim, cfg.lstm_hidden
        out = FUTURE_POINTS * VALUES
        self.balance = balance_module(fm)
        self.attention = (mlp((fi + fm) * PAST_FRAMES, cfg.attention_widths, PAST_FRAMES, softmax=True)
                          if variant.attention else None)
        if variant.separate_lstms:
            self.lstm_image = nn.LSTM(fi, hid, num_layers=cfg.lstm_layers, batch_first=True)
            self.lstm_motion = nn.LSTM(fm, hid, num_layers=cfg.lstm_layers, batch_first=True)
            traj_in = 2 * hid
        else:
            self.lstm = nn.LSTM(fi + fm, hid, num_layers=cfg.lstm_layers, batch_first=True)
            traj_in = hid
        self.trajectory_head = mlp(traj_in, (cfg.head_hidden,), out)
        self.log_var_head = mlp(hid, (cfg.head_hidden,), out) if variant.uncertainty else None

    def output_layers(self) -> list[nn.Linear]:
        """The last Linear of each head (trajectory, log variance)."""
        heads = [self.trajectory_head] + ([self.log_var_head] if self.log_var_head is not None else [])
        return [h[-1] for h in heads]

    def forward(self, image_features: torch.Tensor, motions: torch.Tensor) -> TrajectoryOutput:  # noqa: D102
        b = image_features.shape[0]
        motion_features = self.balance(motions)
        attention = None
        if self.attention is not None:
            attention = self.attention(torch.cat([image_features, motion_features], dim=2).reshape(b, -1))
            image_features = (self.attention_gain * attention).unsqueeze(2) * image_features
        if self.variant.separate_lstms:
            h_img, _ = self.lstm_image(image_features)
            h_mot, _ = self.lstm_motion(motion_features)
            hidden = h_img
            last = torch.cat([h_img[:, -1], h_mot[:, -1]], dim=1)
        else:
            hidden, _ = self.lstm(torch.cat([image_features, motion_features], dim=2))
            last = hidden[:, -1]
        trajectory = self.trajectory_head(last).view(b, FUTURE_POINTS, VALUES)
        log_var = None
        if self.log_var_head is not None:
            pooled = (attention.unsqueeze(2) * hidden).sum(dim=1) if attention is not None else hidden.mean(dim=1)
            log_var = self.log_var_head(pooled).view(b, FUTURE_POINTS, VALUES)
        return TrajectoryOutput(trajectory, log_var, attention)
