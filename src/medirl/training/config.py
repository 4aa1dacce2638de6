"""Configuration of MEDIRL training."""

from __future__ import annotations

from pydantic import Field

from medirl.config.base import StrictModel


class TrainConfig(StrictModel):
    """Optimiser and schedule; defaults are the paper's."""

    epochs: int = Field(36, ge=1)
    batch_sequences: int = Field(20, ge=1, description="sequences of important frames per batch")
    seed: int = Field(0)
