"""An inference-only copy of VTGNet for driving: the model's plans, in about half its time per step.

    fused = FusedVTGNet(model)          # a trained VTGNet (variant M0), any checkpoint
    planner = TrajectoryPlanner(model, fused=True)    # what the driving agent does

``FusedVTGNet`` has the model's ``encode(branch, frames)`` / ``decode(branch, features, motions)``
pair, so ``TrajectoryPlanner`` drives with either; its per-frame "features" carry one more part (see
below), so features of one never go into the other. Every change is exact algebra, so the plans
equal the model's up to float rounding (tests/test_fused_vtgnet.py checks 1e-4 m):

* the trunk: batch norms folded into the convolutions, channels-last, TorchScript
  (``agents.driving.fused_trunk``);
* the generator's batch norms folded into the Linear layers before them, and the heads' last Linear
  folded with the output scaling (metres, m/s);
* the motion standardiser and the balance module F_b (Linear 3-32-64-128 with no activation) are one
  affine map, composed further into the two layers that read F_b's output: the attention's first FC
  (12 x 128 of its 12 x 640 inputs) and the LSTM's first layer (128 of its 640 inputs);
* the LSTM's first-layer projection of a frame's image features, ``W f_k`` (512 -> 1024), is computed
  once per frame with its features: the rolling buffer keeps it, and a step scales it by the
  attention (``W (g a_k f_k) = g a_k (W f_k)``) instead of multiplying 12 x 640 inputs again;
* the LSTM's recurrence runs as a TorchScript loop over the 12 steps and 3 layers.

Only the full model (variant M0: attention, uncertainty, one LSTM) is fused; the ablations raise.
"""

from __future__ import annotations

from typing import List

import torch
from torch import nn

from agents.driving.fused_trunk import FusedFrameEncoder, quiet_torchscript
from agents.nn.fold import compose_linears, fold_linear_bn
from agents.trajectory.output import TrajectoryOutput
from agents.trajectory.spec import FUTURE_POINTS, PAST_FRAMES, VALUES
from agents.vtgnet.generator import VTGNetGenerator
from agents.vtgnet.model import VTGNet
from agents.vtgnet.variant import M0


def _mlp_affines(mlp: nn.Sequential) -> list[tuple[torch.Tensor, torch.Tensor]]:
    """(weight, bias) of each Linear of an ``agents.trajectory.layers.mlp``, its batch norm folded in."""
    layers = list(mlp)
    out = []
    for i, layer in enumerate(layers):
        if isinstance(layer, nn.Linear):
            bn = layers[i + 1] if i + 1 < len(layers) and isinstance(layers[i + 1], nn.BatchNorm1d) else None
            out.append(fold_linear_bn(layer, bn))
    return out


class _Generator(nn.Module):
    """One branch's fused generator: (features [B,12,D+4H], raw motions [B,12,3]) -> plan."""

    def __init__(self, gen: VTGNetGenerator, motion_mean: torch.Tensor, motion_std: torch.Tensor,
                 out_mean: torch.Tensor, out_std: torch.Tensor):
        super().__init__()
        lstm = gen.lstm
        hid, layers = lstm.hidden_size, lstm.num_layers
        fi = lstm.input_size - gen.balance[-1].out_features
        self.feature_dim, self.hidden, self.layers = fi, hid, layers
        self.gain = float(gen.attention_gain)
        self.points, self.values = FUTURE_POINTS, VALUES
        # motion standardiser + F_b: raw motion m -> f_m = B m + c
        w_b, b_b = compose_linears(list(gen.balance))
        inv_std = 1.0 / motion_std.float()
        b_raw = w_b * inv_std[None, :]
        c_raw = b_b - b_raw @ motion_mean.float()
        # attention: first FC split into the image block and the motion block (composed with F_b)
        att = _mlp_affines(gen.attention)
        w1, b1 = att[0]
        fm = w_b.shape[0]
        w1 = w1.view(w1.shape[0], PAST_FRAMES, fi + fm)
        w1_img, w1_mot = w1[:, :, :fi], w1[:, :, fi:]
        self.register_buffer("att_w1_img", w1_img.reshape(w1.shape[0], -1).contiguous())
        att_mot = torch.einsum("okm,mv->okv", w1_mot, b_raw)           # [1024, 12, 3]
        self.register_buffer("att_w1_mot", att_mot.reshape(w1.shape[0], -1).contiguous())
        self.register_buffer("att_b1", b1 + torch.einsum("okm,m->o", w1_mot, c_raw))
        self.att_w: List[torch.Tensor] = [w for w, _ in att[1:]]
        self.att_b: List[torch.Tensor] = [b for _, b in att[1:]]
        # LSTM: layer 0's input weight split into the image part (applied per frame, at encode time)
        # and the motion part (composed with F_b); both biases summed
        w_ih0 = lstm.weight_ih_l0.detach().float()
        self.register_buffer("ih0_img", w_ih0[:, :fi].contiguous())
        w_ih0_mot = w_ih0[:, fi:]
        self.register_buffer("ih0_mot", (w_ih0_mot @ b_raw).contiguous())
        bias0 = lstm.bias_ih_l0.detach().float() + lstm.bias_hh_l0.detach().float() + w_ih0_mot @ c_raw
        self.register_buffer("b0", bias0)
        param = lambda name: getattr(lstm, name).detach().float()  # noqa: E731
        self.w_ih: List[torch.Tensor] = [param(f"weight_ih_l{k}").clone() for k in range(1, layers)]
        self.w_hh: List[torch.Tensor] = [param(f"weight_hh_l{k}").clone() for k in range(layers)]
        self.b: List[torch.Tensor] = [param(f"bias_ih_l{k}") + param(f"bias_hh_l{k}") for k in range(1, layers)]
        # heads, with the output scaling (standardised -> metres, m/s) folded into their last Linear
        std, mean = out_std.float(), out_mean.float()
        (tw1, tb1), (tw2, tb2) = _mlp_affines(gen.trajectory_head)
        (lw1, lb1), (lw2, lb2) = _mlp_affines(gen.log_var_head)
        self.register_buffer("traj_w1", tw1)
        self.register_buffer("traj_b1", tb1)
        self.register_buffer("traj_w2", tw2 * std[:, None])
        self.register_buffer("traj_b2", tb2 * std + mean)
        self.register_buffer("lv_w1", lw1)
        self.register_buffer("lv_b1", lb1)
        self.register_buffer("lv_w2", lw2)
        self.register_buffer("lv_b2", lb2 + 2.0 * torch.log(std))

    @torch.jit.export
    def frame_part(self, features: torch.Tensor) -> torch.Tensor:
        """Per-frame features [F, D] -> [F, D + 4H]: the features and their LSTM input projection."""
        return torch.cat([features, features @ self.ih0_img.t()], dim=1)

    def _cell(self, gates: torch.Tensor, c: torch.Tensor) -> List[torch.Tensor]:
        i, f, g, o = gates.chunk(4, dim=1)
        c = torch.sigmoid(f) * c + torch.sigmoid(i) * torch.tanh(g)
        return [torch.sigmoid(o) * torch.tanh(c), c]

    def forward(self, frames: torch.Tensor, motions: torch.Tensor) -> List[torch.Tensor]:  # noqa: D102
        b, k = frames.shape[0], frames.shape[1]
        feats, proj = frames[:, :, :self.feature_dim], frames[:, :, self.feature_dim:]
        m = motions.reshape(b, -1)
        x = torch.relu(feats.reshape(b, -1) @ self.att_w1_img.t() + m @ self.att_w1_mot.t() + self.att_b1)
        n = len(self.att_w)
        for j in range(n):
            x = x @ self.att_w[j].t() + self.att_b[j]
            if j < n - 1:
                x = torch.relu(x)
        attention = torch.softmax(x, dim=1)                                    # [B, 12]
        inputs = (self.gain * attention).unsqueeze(2) * proj + motions @ self.ih0_mot.t() + self.b0
        h = torch.zeros(b, self.hidden)
        outs: List[torch.Tensor] = []
        for layer in range(self.layers):
            if layer > 0:
                below = torch.stack(outs, dim=1)
                inputs = below @ self.w_ih[layer - 1].t() + self.b[layer - 1]
            w_hh = self.w_hh[layer]
            h = torch.zeros(b, self.hidden)
            c = torch.zeros(b, self.hidden)
            outs = []
            for t in range(k):
                h, c = self._cell(inputs[:, t] + h @ w_hh.t(), c)
                outs.append(h)
        hidden = torch.stack(outs, dim=1)                                      # [B, 12, H]
        traj = torch.relu(h @ self.traj_w1.t() + self.traj_b1) @ self.traj_w2.t() + self.traj_b2
        pooled = (attention.unsqueeze(2) * hidden).sum(dim=1)
        log_var = torch.relu(pooled @ self.lv_w1.t() + self.lv_b1) @ self.lv_w2.t() + self.lv_b2
        return [traj.view(b, self.points, self.values), log_var.view(b, self.points, self.values), attention]


def can_fuse(model: torch.nn.Module) -> bool:
    """Whether ``FusedVTGNet`` takes ``model``: the full VTGNet (variant M0), not its ablations."""
    return isinstance(model, VTGNet) and getattr(model, "variant", None) == M0


class FusedVTGNet:
    """``encode(branch, frames)`` -> per-frame features [F, D + 4H]; ``decode(branch, features,
    motions)`` -> ``TrajectoryOutput`` in metres and m/s, as ``VTGNet.decode``. Inference only."""

    def __init__(self, model: VTGNet):
        variant = getattr(model, "variant", None)
        if not can_fuse(model):
            raise ValueError(f"only the full VTGNet (variant M0) can be fused, got {type(model).__name__}"
                             f"{'' if variant is None else f' variant {variant}'}: drive it unfused")
        self.config = model.config
        fitted = bool(model.output_scale.fitted)
        size = FUTURE_POINTS * VALUES
        out_mean = model.output_scale.mean.detach() if fitted else torch.zeros(size)
        out_std = model.output_scale.std.detach() if fitted else torch.ones(size)
        self.encoders, self.generators = [], []
        for branch in model.branches:
            self.encoders.append(FusedFrameEncoder(branch.encoder, model.image_norm, model.config.input_height,
                                                   model.config.input_width))
            gen = _Generator(branch.generator, model.motion_norm.mean.detach(), model.motion_norm.std.detach(),
                             out_mean, out_std).eval()
            with torch.no_grad(), quiet_torchscript():
                self.generators.append(torch.jit.freeze(torch.jit.script(gen), preserved_attrs=["frame_part"]))

    @torch.no_grad()
    def encode(self, branch: int, frames: torch.Tensor) -> torch.Tensor:
        """Frames [F,3,H,W] -> [F, D + 4H] (the features and their LSTM projection) of ``branch``."""
        return self.generators[branch].frame_part(self.encoders[branch](frames))

    @torch.no_grad()
    def decode(self, branch: int, features: torch.Tensor, motions: torch.Tensor) -> TrajectoryOutput:
        """``encode``'s features [B,12,D+4H] and raw motions [B,12,3] -> the plan of ``branch``."""
        traj, log_var, attention = self.generators[branch](features, motions.float())
        return TrajectoryOutput(traj, log_var, attention)
