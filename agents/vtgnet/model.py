"""VTGNet: three command branches, each a MobileNet-V2 frame encoder and a ``VTGNetGenerator``."""

from __future__ import annotations

from agents.trajectory.branched import BranchedTrajectoryModel
from agents.vtgnet.config import VTGNetConfig
from agents.vtgnet.generator import VTGNetGenerator
from agents.vtgnet.variant import M0, Variant


class VTGNet(BranchedTrajectoryModel):
    """``model(images[B,12,3,H,W], motions[B,12,3], command[B]) -> (trajectory[B,22,3],
    log_var[B,22,3], attention[B,12])``; the ablations (``variant``) return None for what they lack."""

    def __init__(self, cfg: VTGNetConfig | None = None, variant: Variant = M0):
        cfg = cfg or VTGNetConfig()
        super().__init__(cfg, lambda: VTGNetGenerator(cfg, variant))
        self.config = cfg
        self.variant = variant
