"""Configuration of MEDIRL training; the defaults are the paper's (implementation details)."""

from __future__ import annotations

from pydantic import Field

from medirl.config.base import StrictModel


class ScheduleConfig(StrictModel):
    """Learning rate: linear warm-up, then step decay (paper: 1.5e-4 -> 5e-4 over 10 epochs, x0.25 every 3)."""

    lr_start: float = Field(1.5e-4, gt=0.0, description="learning rate of the first epoch")
    lr_peak: float = Field(5e-4, gt=0.0, description="learning rate reached at the end of warm-up")
    warmup_epochs: int = Field(10, ge=0, description="epochs of linear warm-up")
    decay_factor: float = Field(0.25, gt=0.0, le=1.0, description="multiplier applied every decay_every epochs after warm-up")
    decay_every: int = Field(3, ge=1, description="epochs between decays")


class TrainConfig(StrictModel):
    """Optimiser, schedule, sampling and bookkeeping of `medirl train`."""

    epochs: int = Field(36, ge=1)
    batch_sequences: int = Field(20, ge=1, description="sequences of important frames per batch")
    seed: int = Field(0)
    beta1: float = Field(0.9, ge=0.0, lt=1.0)
    beta2: float = Field(0.99, ge=0.0, lt=1.0)
    weight_decay: float = Field(0.0, ge=0.0)
    schedule: ScheduleConfig = Field(default_factory=ScheduleConfig)
    early_stopping_patience: int | None = Field(None, ge=1, description="stop after this many epochs without validation improvement")
