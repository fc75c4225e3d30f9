"""DAIML's hyperparameters (:class:`DAIMLConfig`), each with where it comes from: Neural-Fly's
code, the HMAC paper, or a difference kept on purpose. Chapter 3, 'Three ways to train a
representation', gives the reasons; :mod:`hmac_mini.learning.daiml` trains with them.
"""

from __future__ import annotations

from dataclasses import dataclass

from hmac_mini.learning.features import PHI_M_CONSTANT, PHI_M_DIM, PHI_M_HIDDEN, SPECTRAL_BOUND
from hmac_mini.learning.lstsq import DEFAULT_RIDGE

CLASSES = ("condition", "flight")


@dataclass(frozen=True)
class DAIMLConfig:
    """DAIML's hyperparameters, with where each one comes from.

    NF = Neural-Fly's training notebook and ``mlmodel.py``; paper = HMAC paper Sec. IV-C.
    "ours" marks a difference from Neural-Fly kept on purpose (chapter 3 gives the reasons).
    """

    epochs: int = 200  # the most epochs; NF: the released model is the epoch-200 checkpoint
    adapt_batch: int = 32  # NF: K-shot adaptation batch
    train_batch: int = 256  # NF: training batch
    alpha: float = 0.01  # NF: weight of the discriminator loss in eq. (3)
    gamma: float = 10.0  # NF: Frobenius-norm clip of a (Alg. 1 lines 12-13)
    spectral_bound: float = SPECTRAL_BOUND  # NF: SN = 2
    lr_phi: float = 5e-4  # NF: Adam
    lr_h: float = 5e-4  # NF: Adam
    h_update_probability: float = 0.5  # NF: frequency_h = 2
    discriminator_hidden: tuple[int, ...] = (20,)  # NF: H_Net_CrossEntropy dim_a -> 20 -> K
    phi_hidden: tuple[int, ...] = PHI_M_HIDDEN  # paper: 30-40-30 (NF: 50-60-50)
    dim_a: int = PHI_M_DIM  # paper and NF: 3, the constant included
    constant_feature: bool = PHI_M_CONSTANT  # NF: dim_a - 1 learned features and a constant 1
    classes: str = "condition"  # h's classes: eq. (3)'s condition k, or NF's one per "flight"
    ridge: float = DEFAULT_RIDGE  # ours: per-feature relative ridge (NF: plain inverse)
    normalise_targets: bool = True  # ours: loss and clip on y / RMS(y) (NF: raw newtons)
    validate_every: int = 5  # ours: epochs between two validation checks
    patience: int | None = 20  # ours: checks without improvement before stopping (None: never)
    validation_draws: int = 8  # ours: fixed batch pairs per flight for each check

    def __post_init__(self) -> None:
        if self.epochs < 0 or self.adapt_batch < 1 or self.train_batch < 1:
            raise ValueError(
                f"DAIMLConfig needs epochs >= 0 and batch sizes >= 1; got epochs={self.epochs}, "
                f"adapt_batch={self.adapt_batch}, train_batch={self.train_batch}."
            )
        if not 0.0 <= self.h_update_probability <= 1.0:
            raise ValueError("h_update_probability is a probability: choose it in [0, 1].")
        if self.classes not in CLASSES:
            raise ValueError(f"classes must be one of {CLASSES}; got {self.classes!r}.")
        if (
            self.validate_every < 1
            or self.validation_draws < 1
            or (self.patience is not None and self.patience < 1)
        ):
            raise ValueError("validate_every, validation_draws and patience must be >= 1.")

    @property
    def samples_per_flight(self) -> int:
        """The fewest samples a training flight needs: one adaptation and one training batch."""
        return self.adapt_batch + self.train_batch
