"""Configuration of VTGNet and of its ablations M1-M3 (the same fields; the variant is in the name)."""

from __future__ import annotations

from dataclasses import dataclass

from agents.nn.frame_encoder import FrameEncoderConfig
from vtg_gym.strict import finite


@dataclass
class VTGNetConfig(FrameEncoderConfig):
    """VTGNet sizes (defaults: the paper and the authors' released model, except the frame encoder's
    input size and width, which default small enough to train on a 2-core CPU)."""

    motion_dim: int = 128
    """Output width of the balance module F_b (motion 3 -> motion_dim)."""
    lstm_hidden: int = 256
    """Hidden size of the LSTM (its output is the spatiotemporal feature f_st)."""
    lstm_layers: int = 3
    """Number of stacked LSTM layers."""
    attention_widths: tuple[int, ...] = (1024, 512, 128)
    """Hidden widths of the attention FC layers (then a 12-way softmax)."""
    head_hidden: int = 128
    """Hidden width of the trajectory and log-variance heads (each FC-BN-ReLU-FC to 22x3)."""
    attention_gain: float = 1.0
    """Factor on the attention weights where they scale the image features (1: the paper's, whose
    softmax over 12 steps shrinks every image feature to about 1/12 of its size beside the motion
    features; 12: uniform attention leaves the image features as they are)."""

    def __post_init__(self) -> None:
        super().__post_init__()
        for name in ("motion_dim", "lstm_hidden", "lstm_layers", "head_hidden"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)}")
        finite(self.attention_gain, "attention_gain", above=0.0)
        if any(w < 1 for w in self.attention_widths):
            raise ValueError(f"attention_widths must be positive, got {self.attention_widths}")
