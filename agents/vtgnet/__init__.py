"""VTGNet (paper section III-A) and its ablations M1-M3."""

from agents.trajectory.losses import heteroscedastic_loss
from agents.vtgnet.config import VTGNetConfig
from agents.vtgnet.model import VTGNet
from agents.vtgnet.variant import M0, M1, M2, M3, Variant

__all__ = ["VTGNet", "VTGNetConfig", "Variant", "M0", "M1", "M2", "M3", "heteroscedastic_loss"]
