"""Which parts of VTGNet a model keeps: the full model (M0) and the paper's ablations M1-M3."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Variant:
    """``uncertainty``: the log-variance head and heteroscedastic loss; ``attention``: the softmax
    attention over the 12 steps; ``separate_lstms``: one LSTM for image features and one for motion."""

    uncertainty: bool = True
    attention: bool = True
    separate_lstms: bool = False


M0 = Variant()                                                        # VTGNet
M1 = Variant(uncertainty=False)                                       # no uncertainty
M2 = Variant(uncertainty=False, attention=False)                      # M1 without attention
M3 = Variant(uncertainty=False, attention=False, separate_lstms=True)  # M2 with two LSTMs
